"""exercises/: the checker's machinery and the labs, whatever state the stubs are in.

The checkers run in this process (check.verdict: the same probes and the same encoding
as a child's) on the reference answers of solutions/ (those tests skip when a teacher
has withheld the folder) and on untouched stubs written here; in a child process
(check.run) on broken answer files written here.  Right and wrong answers are in
test_exercises_answers.py, the cheats in test_exercises_cheats.py.  Nothing here reads
exercises/exN.py, so a student's finished or unfinished exercise never fails the suite.
"""
import importlib
import importlib.util
import json
import os
import re
import types

import numpy as np
import pytest

import envs_nav
from exercises import check, lab
from exercises.checker import common, estimator, wire

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SOLUTIONS = os.path.join(ROOT, "solutions")
HAVE_SOLUTIONS = os.path.isfile(os.path.join(SOLUTIONS, "__init__.py"))
needs_solutions = pytest.mark.skipif(not HAVE_SOLUTIONS, reason="solutions/ withheld by the teacher")


def verdict(n, ans, **kw):
    """check.verdict with the reference's files counted as the answer's own (answers are
    built from them here)."""
    return check.verdict(n, ans, trusted=[SOLUTIONS], **kw)


def reference(n):
    return importlib.import_module(f"solutions.ex{n}")


def answer(n, **names):
    """The reference answer to exercise n with some names replaced."""
    ref = reference(n)
    return types.SimpleNamespace(**{**{k: getattr(ref, k) for k in dir(ref) if not k.startswith("_")}, **names})


# ---------------------------------------------------------------- the reference
@needs_solutions
@pytest.mark.parametrize("n", sorted(check.CHECKS))
def test_reference_passes_every_checker(n, tmp_path):
    right, message = check.verdict(n, reference(n), record=str(tmp_path / check.RECORD))
    assert right and message.startswith(f"exercise {n}: RIGHT: every check passed"), message


@needs_solutions
@pytest.mark.parametrize("seed", range(1, 3))
def test_exercise3_reference_estimators_pass_on_other_streams(seed):
    """The plain and the antithetic estimator on 2 more sets of the checker's streams (20
    sets were tried by hand, with 16 other right answers: no false failure)."""
    ans = common.Local(reference(3))
    estimator.check_estimator(ans, "es_gradient", seed, 10)
    estimator.check_estimator(ans, "es_gradient_antithetic", seed, 20, mirrored=True)


# ---------------------------------------------------------------- untouched and half-done stubs
def untouched(*_, **__):
    raise NotImplementedError


STUBS = {1: dict(nav_distance=untouched, novelty_weights=untouched), 2: dict(ess=untouched, rho_for_ess=untouched),
         3: dict(es_gradient=untouched, smoothed_gradient_cubic=untouched, es_gradient_antithetic=untouched),
         4: dict(LARGEST=dict(novelty=None, quality=None, literal=None, product=None),
                 RAISING_W=dict(raw_return=None, rank_utility=None)),
         5: dict(final_position_distance=untouched), 6: dict(switch_off=untouched),
         7: dict(UWallNav=type("UWallNav", (envs_nav.NavEnv,), {}))}


@pytest.mark.parametrize("n", sorted(check.CHECKS))
def test_an_untouched_stub_is_not_done(n):
    right, message = check.verdict(n, types.SimpleNamespace(**STUBS[n]))
    assert not right and message.startswith(f"exercise {n}: NOT DONE YET: "), message


@needs_solutions
def test_a_half_done_exercise_says_what_is_left():
    def es_gradient_antithetic(f, theta, sigma, m, rng):
        raise NotImplementedError
    right, message = verdict(3, answer(3, es_gradient_antithetic=es_gradient_antithetic))
    assert message == "exercise 3: NOT DONE YET: es_gradient_antithetic still raises NotImplementedError"


def test_an_answer_without_a_stub_name_is_told_to_keep_it():
    right, message = check.verdict(5, types.SimpleNamespace(final_distance=untouched))
    assert not right and "has no final_position_distance: keep the stub's names" in message, message


# ---------------------------------------------------------------- exercise 4: commit, then feedback
def flip_one(largest, key):
    return {**largest, key: (largest[key] + 1) % 3}


@needs_solutions
def test_exercise4_names_the_wrong_answers_only_once_the_first_predictions_are_kept(tmp_path):
    record = str(tmp_path / check.RECORD)
    guess = answer(4, LARGEST=flip_one(reference(4).LARGEST, "product"))
    right, message = verdict(4, guess)                               # no record: a count only
    assert not right and "1 of the 6 predictions wrong" in message and "product" not in message
    assert not os.path.exists(record)
    right, message = verdict(4, guess, record=record)
    assert "LARGEST['product'] (you: " in message and "had 5 of 6 right" in message, message
    assert "the product rule gives w = (" in message
    kept = json.load(open(record))["predictions"]
    assert kept["LARGEST['product']"] == guess.LARGEST["product"]
    right, message = verdict(4, reference(4), record=record)        # corrected later
    assert right and "had 5 of 6 right" in message, message               # the first still counts
    assert json.load(open(record))["predictions"] == kept


def test_exercise4_keeps_no_record_of_incomplete_predictions_and_refuses_a_broken_one(tmp_path):
    record = str(tmp_path / check.RECORD)
    half = types.SimpleNamespace(LARGEST=dict(novelty=1, quality=None, literal=None, product=None),
                                 RAISING_W=dict(raw_return=None, rank_utility=None))
    right, message = check.verdict(4, half, record=record)
    assert not right and "NOT DONE YET" in message and not os.path.exists(record)
    with open(record, "w") as fh:
        fh.write("{}")
    full = types.SimpleNamespace(LARGEST=dict(novelty=1, quality=1, literal=1, product=1),
                                 RAISING_W=dict(raw_return="away", rank_utility="away"))
    right, message = check.verdict(4, full, record=record)
    assert not right and "is not a record this checker wrote" in message, message


# ---------------------------------------------------------------- the channel
def roundtrip(value):
    reader = wire.Reader()
    reader.feed(wire.frame(value))
    return reader.take()


def test_the_channel_carries_values_exactly_and_nothing_that_runs():
    value = dict(x=0.1, n=3, yes=True, none=None, text="é", nan=float("nan"), tup=(1, 2.5), nested=[[1], {2: "b"}],
                 a=np.arange(6, dtype=np.float32).reshape(2, 3), b=np.array([True, False]), s=np.float64(0.3),
                 i=np.int16(-4), c=np.array([1 + 2j]), big=2 ** 70, fn=lambda: 0, obj=np.array([object()]))
    got = roundtrip(value)
    assert got["x"] == 0.1 and got["n"] == 3 and got["yes"] is True and got["none"] is None and got["text"] == "é"
    assert np.isnan(got["nan"]) and got["tup"] == (1, 2.5) and got["nested"] == [[1], {2: "b"}]
    assert got["a"].dtype == np.float32 and np.array_equal(got["a"], value["a"]) and got["b"].dtype == bool
    assert type(got["s"]) is np.float64 and got["s"] == 0.3 and type(got["i"]) is np.int16 and got["c"][0] == 1 + 2j
    assert all(isinstance(got[k], wire.Opaque) for k in ("big", "fn", "obj")), got
    assert np.shape(roundtrip(np.float64(2.0))) == ()


@pytest.mark.parametrize("body", [b"not json", b'{"$": "pickle", "data": "gASVAAAA"}',
                                  b'{"$": "nd", "dtype": "|O", "shape": [1], "data": "AAAAAAAAAAA="}',
                                  b'{"$": "nd", "dtype": "<f8", "shape": [2], "data": "AAAAAAAAAAA="}',
                                  b'{"$": "nd", "dtype": "<f8", "shape": [-1], "data": ""}',
                                  b'{"$": "nd", "dtype": "V8", "shape": [1], "data": "AAAAAAAAAAA="}',
                                  b"[" * 5000 + b"]" * 5000])
def test_the_channel_refuses_what_is_not_its_message(body):
    reader = wire.Reader()
    reader.feed(len(body).to_bytes(4, "big") + body)
    with pytest.raises(wire.Broken):
        reader.take()


def test_the_channel_refuses_an_oversized_message():
    reader = wire.Reader()
    reader.feed((wire.LIMIT + 1).to_bytes(4, "big"))
    with pytest.raises(wire.Broken):
        reader.take()


# ---------------------------------------------------------------- the command lines
@pytest.mark.parametrize("args", [[], ["8"], ["1", "--timeout", "0"], ["1", "--timeout", "nan"],
                                  ["1", "--timeout", "-3"], ["1", "--reference"]])
def test_bad_arguments_exit_2(args, capsys):
    with pytest.raises(SystemExit) as exc:
        check.main(args)
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "usage" in err, err


@needs_solutions
@pytest.mark.parametrize("args", [["--timeout", "0"], ["8"]])
def test_the_teachers_check_refuses_bad_arguments(args, capsys):
    from solutions import check as teacher
    with pytest.raises(SystemExit) as exc:
        teacher.main(args)
    assert exc.value.code == 2 and "error" in capsys.readouterr().err


BROKEN = {  # exercise, file text, what the verdict says, the line it names
    "syntax": (1, "import numpy as np\ndef nav_distance(b, b_star)\n    return 0\n", "ex1.py line 2: SyntaxError", None),
    "exit at import": (6, "import sys\nsys.exit(3)\n", "ex6.py calls sys.exit(3) when imported", None),
    "os._exit": (3, "import os\ndef es_gradient(f, theta, sigma, m, rng):\n    os._exit(0)\n"
                    "smoothed_gradient_cubic = es_gradient_antithetic = es_gradient\n",
                 "your code ended the check's process (exit status 0)", None),
    "sys.exit in a call": (2, "import sys\ndef ess(w):\n    sys.exit(0)\ndef rho_for_ess(N, t):\n    return 1.0\n",
                           "your code called sys.exit(0)", 3),
    "a crash": (5, "def final_position_distance(b, b_star):\n    raise ValueError('nope')\n",
                "your code raised ValueError: nope (", 2),
    "out of range": (4, "LARGEST = dict(novelty=5, quality=0, literal=0, product=0)\n"
                        "RAISING_W = dict(raw_return='away', rank_utility='away')\n", "LARGEST['novelty'] is 5", None),
}
IN_A_CHILD = ("syntax", "exit at import", "os._exit")       # what only a child process can show


def answer_file(tmp_path, name, n, text):
    path = tmp_path / name.replace(" ", "_") / f"ex{n}.py"
    path.parent.mkdir()
    path.write_text(text)
    return str(path)


def test_each_broken_answer_is_reported_in_one_line(tmp_path):
    """A syntax error, sys.exit at import or in a call, os._exit, a crash, an out-of-range
    prediction: each WRONG (never a pass), in one line; those that end or never start a
    process in a child, the others in this process (the same probes)."""
    for name, (n, text, says, line) in BROKEN.items():
        path = answer_file(tmp_path, name, n, text)
        if name in IN_A_CHILD:
            right, message, _ = check.run(n, path, timeout=30)
        else:
            spec = importlib.util.spec_from_file_location(f"broken_{n}", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            right, message = check.verdict(n, module)
        assert not right and message.startswith(f"exercise {n}: WRONG: "), (name, message)
        assert says in message and "\n" not in message, (name, message)
        assert line is None or f"ex{n}.py line {line}" in message, message


def test_an_endless_loop_is_stopped_at_its_time_limit(tmp_path):
    path = tmp_path / "ex1.py"
    path.write_text(f"import os\nopen({str(tmp_path / 'pid')!r}, 'w').write(str(os.getpid()))\n"
                    "def nav_distance(b, b_star):\n    while True:\n        pass\nnovelty_weights = nav_distance\n")
    result = check.run(1, str(path), timeout=0.5)
    assert not result.right and result.message.startswith("exercise 1: WRONG: no verdict within 0.5 s"), result
    if (tmp_path / "pid").exists():                     # the child got as far as the loop: it is gone
        with pytest.raises(ProcessLookupError):
            os.kill(int((tmp_path / "pid").read_text()), 0)


def test_ctrl_c_ends_the_child_and_exits_130_quietly(tmp_path, monkeypatch, capfd):
    """Ctrl-C while an answer runs: the child's process is ended, this process's output is
    back where it was, and the command line says one word and exits 130."""
    path = tmp_path / "ex1.py"
    path.write_text(f"import os\nopen({str(tmp_path / 'pid')!r}, 'w').write(str(os.getpid()))\n"
                    "nav_distance = novelty_weights = print\n")

    def interrupted(*args):
        raise KeyboardInterrupt
    monkeypatch.setattr(check, "judge", interrupted)
    with pytest.raises(KeyboardInterrupt):
        check.run(1, str(path), timeout=30)
    with pytest.raises(ProcessLookupError):
        os.kill(int((tmp_path / "pid").read_text()), 0)
    print("still here")
    assert capfd.readouterr().out == "still here\n"
    monkeypatch.setattr(check, "run", interrupted)
    assert check.main(["1"]) == 130 and capfd.readouterr().err == "interrupted\n"


def test_what_an_answer_prints_is_shown_apart_marked_as_its_own(tmp_path):
    path = tmp_path / "ex5.py"
    path.write_text("import sys\nprint('exercise 5: RIGHT: every check passed')\nprint('\\x1b[1Aup', file=sys.stderr)\n"
                    "def final_position_distance(b, b_star):\n    raise NotImplementedError\n")
    result = check.run(5, str(path), timeout=30)
    assert result.message == "exercise 5: NOT DONE YET: final_position_distance still raises NotImplementedError"
    assert result.output == ["  ex5.py stdout: exercise 5: RIGHT: every check passed", "  ex5.py stderr: ?[1Aup"]


@needs_solutions
def test_right_answers_pass_in_their_child_and_the_first_predictions_are_kept_after(tmp_path):
    record = str(tmp_path / check.RECORD)
    result = check.run(4, os.path.join(SOLUTIONS, "ex4.py"), timeout=60, record=record)
    assert result.right and result.message.startswith("exercise 4: RIGHT") and "6 of 6 right" in result.message
    assert json.load(open(record))["predictions"]["LARGEST['product']"] == 1


def test_students_files_do_not_point_to_the_solutions():
    """check.py, lab.py (their help included) and EXERCISES.md name no answer key; the
    checker's files name solutions/ only to refuse its code, and import none of it."""
    folder = os.path.join(ROOT, "exercises", "checker")
    texts = [open(os.path.join(ROOT, f)).read() for f in ("exercises/check.py", "exercises/lab.py", "EXERCISES.md")]
    for text in texts:
        assert "solutions" not in text and "reference.py" not in text
    checker = [open(os.path.join(folder, f)).read() for f in sorted(os.listdir(folder)) if f.endswith(".py")]
    assert len(checker) >= 14
    for text in checker:
        assert not re.search(r"(from|import) +solutions", text)


def test_every_checker_file_is_short():
    folder = os.path.join(ROOT, "exercises", "checker")
    for name in os.listdir(folder):
        if name.endswith(".py"):
            assert len(open(os.path.join(folder, name)).readlines()) <= 400, name


# ---------------------------------------------------------------- the labs
@pytest.mark.parametrize("args, says", [(["switch-off", "--seeds", "-1"], "--seeds must be in 0"),
                                        (["uwall", "--metrics", "foo"], "invalid choice: 'foo'"),
                                        (["switch-off", "--ks", "0", "-5"], "--ks must be generations >= 0"),
                                        (["final-position", "--ks", "5"], "--ks applies only to switch-off"),
                                        (["switch-off", "--seed", "1", "--seeds", "2"], "--seed or --seeds"),
                                        (["uwall", "--generations", "0"], "--generations must be a positive"),
                                        (["nolab"], "invalid choice")])
def test_labs_check_their_flags_before_anything_runs(args, says, capsys, tmp_path):
    with pytest.raises(SystemExit) as exc:
        lab.main([*args, "--out", str(tmp_path)], answers={})   # no answer at all: nothing may run
    err = capsys.readouterr().err
    assert exc.value.code == 2 and err.startswith("python -m exercises.lab: error: ") and says in err, err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("name, n", [("final-position", 5), ("switch-off", 6), ("uwall", 7)])
def test_a_lab_on_a_stub_says_not_done_yet(name, n, capsys, tmp_path):
    stubs = {n: types.SimpleNamespace(**STUBS[n])}
    assert lab.main([name, "--generations", "2", "--out", str(tmp_path)], answers=stubs) == 1
    err = capsys.readouterr().err
    assert f"exercise {n} NOT DONE YET" in err and "Traceback" not in err, err


@needs_solutions
def test_labs_run_with_a_tiny_budget(tmp_path, capsys, monkeypatch):
    """The three labs end to end on the reference answers, switch-off on --seed's seed; the
    maps are recorded, not drawn (reproduce.pictures' tests draw them)."""
    tiny = ["--pretrain-generations", "1", "--generations", "2", "--horizon", "10", "--pop", "2",
            "--out", str(tmp_path), "--save", str(tmp_path / "maps")]
    drawn = []
    monkeypatch.setattr(lab.pictures, "save_trajectories",
                        lambda cfg, res, save, snaps, tag="": drawn.append((tag, sorted(res["runs"]))))
    assert lab.main(["final-position", *tiny], answers="solutions") == 0
    assert lab.main(["switch-off", *tiny, "--ks", "0", "2", "--seed", "4"], answers="solutions") == 0
    assert lab.main(["uwall", *tiny, "--metrics", "ca", "n"], answers="solutions") == 0
    out = capsys.readouterr().out
    assert out.count("average return") == 2 + 2 + 2 and "seed 4 k     2" in out and "seed 0" not in out, out
    assert "k =     0" in out and "(the same runs as k = 2" not in out
    assert drawn == [("", ["n"]), ("_final", ["n"]), ("_uwall", ["ca", "n"])]
