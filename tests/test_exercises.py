"""exercises/: the checkers judge what EXERCISES.md asks, whatever state the stubs are in.

The checkers run on the teacher's reference answers (solutions/; those tests skip when a
teacher has withheld the folder), on wrong answers built here (from the reference where
a wrong answer would otherwise be most of a right one), and on untouched stubs written
here.  The command line runs on answer files in a temporary copy of the repository
without solutions/.  Nothing here reads exercises/exN.py, so a student's finished or
unfinished exercise never fails the suite.
"""
import importlib
import json
import os
import shutil
import subprocess
import sys
import types

import numpy as np
import pytest

import envs_nav
import weights
from exercises import check, checks, lab

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
HAVE_SOLUTIONS = os.path.isfile(os.path.join(ROOT, "solutions", "__init__.py"))
if HAVE_SOLUTIONS:
    from solutions import variants
    SOL = {n: importlib.import_module(f"solutions.ex{n}") for n in checks.CHECKS}
needs_solutions = pytest.mark.skipif(not HAVE_SOLUTIONS, reason="solutions/ withheld by the teacher")


def answer(n, **names):
    """The reference answer to exercise n with some names replaced."""
    ref = SOL[n]
    ns = types.SimpleNamespace(**{k: getattr(ref, k) for k in dir(ref) if not k.startswith("_")})
    ns.__dict__.update(names)
    return ns


# ---------------------------------------------------------------- the reference and right variants
@needs_solutions
@pytest.mark.parametrize("n", sorted(checks.CHECKS))
def test_reference_passes_every_checker(n, tmp_path):
    right, message = check.verdict(n, SOL[n], record=str(tmp_path / check.RECORD))
    assert right and message.startswith(f"exercise {n}: RIGHT: every check passed"), message


@needs_solutions
@pytest.mark.parametrize("seed", range(1, 6))
def test_exercise3_plain_and_antithetic_estimators_pass_on_every_stream(seed):
    """The plain i.i.d. eq. (8) (m draws, fit @ eps / (m sigma)) and antithetic pairs, each
    as es_gradient, on 5 other sets of the checker's streams (100 were tried by hand: the
    worst mean error was a third of the limit)."""
    for est in (SOL[3].es_gradient, SOL[3].es_gradient_antithetic):
        checks.check_estimator(est, "es_gradient", seed, 10)
    checks.check_estimator(SOL[3].es_gradient_antithetic, "es_gradient_antithetic", seed, 20, mirrored=True)


@needs_solutions
@pytest.mark.parametrize("wall", [cls.__name__ for cls in variants.RIGHT] if HAVE_SOLUTIONS else [])
def test_exercise7_walls_within_the_text_pass(wall):
    """Outside the rectangle, astride its sides, rounded segments: every reading the text allows."""
    right, message = check.verdict(7, types.SimpleNamespace(UWallNav=getattr(variants, wall)))
    assert right, message


# ---------------------------------------------------------------- wrong answers
def naive_softmax(N, rho):
    z = np.exp(np.asarray(N) / rho)
    return len(z) * z / z.sum()


def plain_ess(w):
    return np.sum(w) ** 2 / np.sum(np.square(w))


class Draws:
    """An rng for the reference estimator whose standard normal draws are replaced."""

    def __init__(self, rng, how):
        self.rng, self.how = rng, how

    def standard_normal(self, size):
        return self.how(self.rng, size)


def with_draws(how, est="es_gradient"):
    return lambda f, th, s, m, rng: getattr(SOL[3], est)(f, th, s, m, Draws(rng, how))


def scaled(factor):
    return lambda f, th, s, m, rng: SOL[3].es_gradient(f, th, s, m, rng) * factor(m, s)


def with_baseline(f, th, s, m, rng):
    f0 = f(th)
    return SOL[3].es_gradient(lambda x: f(x) - f0, th, s, m, rng)


def one_eps(rng, size):                  # one eps for every instance
    return np.repeat(rng.standard_normal((1, size[1])), size[0], axis=0)


def flip_one(largest, key):
    return {**largest, key: (largest[key] + 1) % 3}


WRONG_ALONE = [                          # (exercise, names, what the message must say)
    (1, dict(nav_distance=weights.trace_l2_distance, novelty_weights=weights.novelty_weights), "3 right and 4 up"),
    (1, dict(nav_distance=lambda b, s: np.abs(np.asarray(b) - s).sum(-1).mean(-1),
             novelty_weights=weights.novelty_weights), "3 right and 4 up"),
    (1, dict(nav_distance=weights.nav_distance, novelty_weights=lambda N, rho: naive_softmax(N, rho) / len(N)),
     "factor m"),
    (1, dict(nav_distance=weights.nav_distance, novelty_weights=naive_softmax), "overflows"),
    (1, dict(nav_distance=weights.nav_distance,
             novelty_weights=lambda N, rho: weights.softmax_weights(-np.asarray(N), rho)), "more novel"),
    (2, dict(ess=lambda w: np.sum(np.square(w)) / np.sum(w) ** 2), "ess("),
    (2, dict(ess=lambda w: float(len(w))), "ess("),
    (2, dict(ess=plain_ess, rho_for_ess=lambda N, target: 1.0), "whose weights have ESS"),
    (3, dict(es_gradient=lambda f, th, s, m, rng: np.zeros(2)), "shape"),
    (3, dict(es_gradient=lambda f, th, s, m, rng: np.zeros(4)), "never evaluated f"),
    (3, dict(es_gradient=lambda f, th, s, m, rng: f(np.zeros((m, 4)))), "one point"),
    (4, dict(LARGEST=dict(novelty=3, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="away",
             rank_utility="away")), "LARGEST['novelty'] is 3: an instance index is 0, 1 or 2"),
    (4, dict(LARGEST=dict(novelty=True, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="away",
             rank_utility="away")), "an instance index is 0, 1 or 2"),
    (4, dict(LARGEST=dict(novelty=1, quality=0, literal=0, product=0), RAISING_W=dict(raw_return="up",
             rank_utility=None)), 'write "towards" or "away"'),
    (4, dict(LARGEST=dict(novelty=1, quality=0, literal=0), RAISING_W=dict(raw_return="away",
             rank_utility="away")), "LARGEST should be a dict with the keys"),
    (5, dict(final_position_distance=weights.nav_distance), "the same end as b*"),
    (6, dict(switch_off=lambda fn, k: fn), "every weight is 1"),
    (7, dict(UWallNav=envs_nav.ObstacleNav), "the original environment has the U at (0.6, 0.6)"),
    (7, dict(UWallNav=dict), "subclass envs_nav.NavEnv"),
]

WRONG_FROM_REFERENCE = [
    (2, lambda: dict(rho_for_ess=lambda N, t: SOL[2].rho_for_ess(N, t) * 1.5), "whose weights have ESS"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: m / (m - 1))), "eq. (8) divides by m sigma, not (m - 1) sigma"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: 1.04)), "is 1.04 times eq. (8)"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: s)), "is sigma times eq. (8)"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: -1.0)), "the sign is flipped"),
    (3, lambda: dict(es_gradient=scaled(lambda m, s: 1 / s)), "divides by sigma once, not twice"),
    (3, lambda: dict(es_gradient=with_baseline), "a baseline"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: r.uniform(-3 ** 0.5, 3 ** 0.5, size))), "fourth moment 1."),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: 1.3 * r.standard_normal(size))), "eps ~ N(0, I)"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: r.standard_normal(size) + 0.2)), "eps ~ N(0, I)"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: np.random.default_rng(0).standard_normal(size))),
     "two different rng streams"),
    (3, lambda: dict(es_gradient=with_draws(lambda r, size: np.random.default_rng().standard_normal(size))),
     "the same rng stream gave two different estimates"),
    (3, lambda: dict(es_gradient=with_draws(one_eps)), "evaluated f at 1 points"),
    (3, lambda: dict(smoothed_gradient_cubic=lambda th, s: 3 * th ** 2), "smoothed_gradient_cubic"),
    (3, lambda: dict(smoothed_gradient_cubic=lambda th, s: 3 * th ** 2 + s ** 2), "smoothed_gradient_cubic"),
    (3, lambda: dict(es_gradient_antithetic=SOL[3].es_gradient), "no mirror image"),
    (3, lambda: dict(es_gradient_antithetic=lambda f, th, s, m, rng: 2 * SOL[3].es_gradient_antithetic(
        f, th, s, m, rng)), "is 2 times eq. (8)"),
    (4, lambda: dict(LARGEST=flip_one(SOL[4].LARGEST, "literal")), "1 of the 6 predictions wrong"),
    (4, lambda: dict(RAISING_W={"raw_return": "towards", "rank_utility": "towards"}), "1 of the 6"),
    (5, lambda: dict(final_position_distance=lambda b, s: SOL[5].final_position_distance(
        np.asarray(b)[..., ::-1, :], s[::-1])), "0.3 right and 0.4 up"),
    (5, lambda: dict(final_position_distance=lambda b, s: sum(       # |dx| + |dy|: the L1 distance
        SOL[5].final_position_distance(np.asarray(b) * e, s * e) for e in ([1, 0], [0, 1]))),
     "0.3 right and 0.4 up"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(0, f, b), k)),
     "weights of generation 0"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(g + 1, f, b), k)),
     "call weight_fn with the generation g"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(fn, k + 1)), "from generation k on every weight is 1"),
    (6, lambda: dict(switch_off=lambda fn, k: lambda g, f, b: SOL[6].switch_off(fn, k)(g, f, b) * (g < k)),
     "every weight is 1"),
    (6, lambda: dict(switch_off=lambda fn, k: SOL[6].switch_off(lambda g, f, b: fn(g, -np.asarray(f), b), k)),
     "pass g, f and b through unchanged"),
]

WALLS = {"Gaps": "top corner", "Slits": "top corner", "NoTop": "through its top side",
         "NoLeft": "through its left side", "Box": "the side facing the start is open",
         "TooFar": "only further out", "Thick": "at most 0.05 thick",
         "Fixed": "straight path to the goal should be free", "WideSample": "within +-0.1",
         "NarrowSample": "uniformly within +-0.1", "InThePath": "U at (0.6, 0.6)"}


def expect_wrong(n, ans, says, **kw):
    right, message = check.verdict(n, ans, **kw)
    assert not right and message.startswith(f"exercise {n}: WRONG: ") and says in message, message
    assert "\n" not in message
    return message


@pytest.mark.parametrize("n, names, says", WRONG_ALONE, ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(WRONG_ALONE)])
def test_wrong_answers_fail_with_a_message_on_their_kind_of_mistake(n, names, says):
    expect_wrong(n, types.SimpleNamespace(**names), says)


@needs_solutions
@pytest.mark.parametrize("n, names, says", WRONG_FROM_REFERENCE,
                         ids=[f"{n}-{i}" for i, (n, _, _) in enumerate(WRONG_FROM_REFERENCE)])
def test_wrong_answers_built_on_the_reference_fail_with_a_message(n, names, says):
    expect_wrong(n, answer(n, **names()), says)


@needs_solutions
@pytest.mark.parametrize("wall", sorted(WALLS))
def test_exercise7_walls_that_break_the_text_fail(wall):
    assert getattr(variants, wall) in variants.WRONG
    expect_wrong(7, types.SimpleNamespace(UWallNav=getattr(variants, wall)), WALLS[wall])


@needs_solutions
def test_exercise3_wrong_estimators_fail_on_every_stream():
    """The (m - 1) sigma and 1.04 x estimators fail on each set of streams, exactly."""
    for factor in (lambda m, s: m / (m - 1), lambda m, s: 1.04):
        for seed in range(20):
            assert not check.verdict(3, answer(3, es_gradient=scaled(factor)), seed=seed)[0]


# ---------------------------------------------------------------- exercise 4: commit, then feedback
@needs_solutions
def test_exercise4_names_the_wrong_answers_only_once_the_first_predictions_are_kept(tmp_path):
    record = str(tmp_path / check.RECORD)
    guess = answer(4, LARGEST=flip_one(SOL[4].LARGEST, "product"))
    message = expect_wrong(4, guess, "1 of the 6 predictions wrong")       # no record: a count only
    assert "product" not in message and not os.path.exists(record)
    message = expect_wrong(4, guess, "LARGEST['product'] (you: ", record=record)
    assert "had 5 of 6 right" in message and "the product rule gives w = (" in message
    kept = json.load(open(record))["predictions"]
    assert kept["LARGEST['product']"] == guess.LARGEST["product"]
    right, message = check.verdict(4, SOL[4], record=record)              # corrected later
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
    expect_wrong(4, full, "is not a record this checker wrote", record=record)


# ---------------------------------------------------------------- untouched stubs
def untouched(*_, **__):
    raise NotImplementedError


STUBS = {1: dict(nav_distance=untouched, novelty_weights=untouched), 2: dict(ess=untouched, rho_for_ess=untouched),
         3: dict(es_gradient=untouched, smoothed_gradient_cubic=untouched, es_gradient_antithetic=untouched),
         4: dict(LARGEST=dict(novelty=None, quality=None, literal=None, product=None),
                 RAISING_W=dict(raw_return=None, rank_utility=None)),
         5: dict(final_position_distance=untouched), 6: dict(switch_off=untouched),
         7: dict(UWallNav=type("UWallNav", (envs_nav.NavEnv,), {}))}


@pytest.mark.parametrize("n", sorted(checks.CHECKS))
def test_an_untouched_stub_is_not_done(n):
    right, message = check.verdict(n, types.SimpleNamespace(**STUBS[n]))
    assert not right and message.startswith(f"exercise {n}: NOT DONE YET: "), message


@needs_solutions
def test_a_half_done_exercise_says_what_is_left():
    def es_gradient_antithetic(f, theta, sigma, m, rng):
        raise NotImplementedError
    right, message = check.verdict(3, answer(3, es_gradient_antithetic=es_gradient_antithetic))
    assert message == "exercise 3: NOT DONE YET: es_gradient_antithetic still raises NotImplementedError"


# ---------------------------------------------------------------- the command line
def clone(tmp_path, answers):
    """A copy of the repository's code without solutions/: the top-level modules,
    machinery/, and exercises/ with the answer files `answers` {n: text}."""
    dst = tmp_path / "clone"
    dst.mkdir()
    for name in os.listdir(ROOT):
        if name.endswith(".py"):
            shutil.copy(os.path.join(ROOT, name), dst)
    skip = shutil.ignore_patterns("__pycache__", "ex[0-9].py", "ex4_predictions.json")
    for folder in ("machinery", "exercises"):
        shutil.copytree(os.path.join(ROOT, folder), dst / folder, ignore=skip)
    for n, text in answers.items():
        (dst / "exercises" / f"ex{n}.py").write_text(text)
    assert not (dst / "solutions").exists()
    return dst


def command(where, *args, timeout=300):
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "exercises.check", *args], cwd=where, env=env,
                          capture_output=True, text=True, timeout=timeout)


BROKEN = {
    1: "import numpy as np\ndef nav_distance(b, b_star)\n    return 0\n",                   # syntax error, line 2
    2: "import sys\ndef ess(w):\n    sys.exit(0)\ndef rho_for_ess(N, t):\n    return 1.0\n",
    3: "import os\ndef es_gradient(f, theta, sigma, m, rng):\n    os._exit(0)\n",
    4: "LARGEST = dict(novelty=5, quality=0, literal=0, product=0)\n"
       "RAISING_W = dict(raw_return='away', rank_utility='away')\n",
    5: "def final_position_distance(b, b_star):\n    raise ValueError('nope')\n",
    6: "import sys\nsys.exit(3)\n",
    7: "import envs_nav\n\nclass UWallNav(envs_nav.NavEnv):\n    pass\n",
}


def test_checker_reports_each_broken_answer_in_one_line_and_goes_on(tmp_path):
    """A syntax error, sys.exit() in an answer or at its import, os._exit(0), a crash, an
    out-of-range prediction: each is WRONG (never a pass), and `all` checks every exercise."""
    p = command(clone(tmp_path, BROKEN), "all")
    lines = p.stdout.splitlines()
    assert p.returncode == 1 and len(lines) == 7, p.stdout + p.stderr
    says = {1: "WRONG: exercises/ex1.py line 2: SyntaxError", 2: "WRONG: your code called sys.exit(0)",
            3: "WRONG: your code ended the check's process (exit status 0)",
            4: "WRONG: LARGEST['novelty'] is 5", 5: "WRONG: your code raised ValueError: nope (exercises/ex5.py line 2)",
            6: "WRONG: exercises/ex6.py calls sys.exit(3) when imported", 7: "NOT DONE YET"}
    for n, line in enumerate(lines, 1):
        assert line.startswith(f"exercise {n}: ") and says[n] in line, line
    assert p.stderr == ""


def test_checker_stops_an_endless_loop_at_its_time_limit(tmp_path):
    where = clone(tmp_path, {1: "import os\ndef nav_distance(b, b_star):\n"
                                "    open('pid', 'w').write(str(os.getpid()))\n    while True:\n        pass\n"})
    p = command(where, "1", "--timeout", "3", timeout=120)
    assert p.returncode == 1 and p.stdout.startswith("exercise 1: WRONG: no verdict within 3 s"), p.stdout
    if (where / "pid").exists():                        # the child got as far as the loop: it is gone
        with pytest.raises(ProcessLookupError):
            os.kill(int((where / "pid").read_text()), 0)


def test_bad_arguments_exit_2(tmp_path):
    where = clone(tmp_path, {})
    for args in ([], ["8"], ["1", "--timeout", "0"], ["1", "--timeout", "nan"], ["1", "--reference"]):
        p = command(where, *args, timeout=60)
        assert p.returncode == 2 and p.stdout == "" and "usage" in p.stderr, (args, p.stderr)


@needs_solutions
def test_a_solved_clone_without_solutions_passes_every_checker(tmp_path):
    """Every exercise solved as the reference does, solutions/ deleted: all RIGHT, exit 0."""
    solved = {n: open(os.path.join(ROOT, "solutions", f"ex{n}.py")).read() for n in checks.CHECKS}
    p = command(clone(tmp_path, solved), "all")
    assert p.returncode == 0 and p.stdout.count(": RIGHT: every check passed") == 7, p.stdout + p.stderr


def test_students_files_do_not_point_to_the_solutions():
    """check.py, the checkers (checks*.py) and lab.py (their help included) and EXERCISES.md
    name no answer key."""
    files = ["check.py", "lab.py", "__init__.py",
             *sorted(f for f in os.listdir(os.path.join(ROOT, "exercises")) if f.startswith("checks"))]
    assert len(files) >= 8                    # checks.py and its four parts among them
    texts = [open(os.path.join(ROOT, "exercises", f)).read() for f in files if f.endswith(".py")]
    texts.append(open(os.path.join(ROOT, "EXERCISES.md")).read())
    for text in texts:
        assert "solutions" not in text and "reference.py" not in text and "--reference" not in text


# ---------------------------------------------------------------- the labs
@needs_solutions
def test_labs_run_with_a_tiny_budget(tmp_path, capsys):
    tiny = ["--pretrain-generations", "2", "--generations", "3", "--horizon", "15",
            "--pop", "4", "--out", str(tmp_path), "--save", str(tmp_path / "maps")]
    assert lab.main(["final-position", *tiny], answers="solutions") == 0
    assert lab.main(["switch-off", *tiny, "--ks", "0", "3", "--seeds", "0"], answers="solutions") == 0
    assert lab.main(["uwall", *tiny, "--metrics", "ca", "n"], answers="solutions") == 0
    out = capsys.readouterr().out
    assert out.count("average return") == 2 + 2 + 2 and "k =     3" in out
    assert sorted(os.listdir(tmp_path / "maps")) == [
        "case2_map_ca_uwall_seed0.png", "case2_map_n_final_seed0.png", "case2_map_n_seed0.png",
        "case2_map_n_uwall_seed0.png"]
