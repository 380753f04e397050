"""run.py: the real command line with tiny budgets, bad input, determinism, caching, Ctrl-C."""
import glob
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import subprocess_cli
from machinery import results

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def load(out, case, metric, change=1, seed=0):
    with open(os.path.join(out, f"case{case}_{metric}_change{change}_seed{seed}.json")) as fh:
        return json.load(fh)


@pytest.mark.parametrize("args", [
    ["--case", "4"], ["--metric", "xyz"], ["--pop", "7"], ["--pop", "0"], ["--pop", "-2"],
    ["--sigma", "0"], ["--sigma", "-0.1"], ["--sigma", "nan"], ["--rho-n", "0"],
    ["--rho-q", "-1"], ["--lr", "0"], ["--generations", "0"], ["--workers", "0"],
    ["--horizon", "0"], ["--changes", "0"], ["--decay-n", "1.5"], ["--delta-rho-q", "-1"],
    ["--sigma", "abc"], ["--no-such-flag"], ["--seed", "-1"], ["--env-seed", "-3"],
    ["--baseline", "ppo"], ["--case", "2", "--discrepancy"], ["--metric", "none"],
    ["--runs", "0"], ["--seeds", "1000"], ["--table", "8"], ["--figure", "6"],
    ["--case", "hopper", "--baseline", "robust", "--train-velocities", "0.9,0.8"],
    ["--case", "hopper", "--baseline", "robust", "--train-velocities", "0.5"],
    ["--case", "1", "--baseline", "robust", "--train-velocities", "0,1"], ["--case", "hopper", "--baseline", "robust", "--train-velocities", "paper"],
    ["--case", "1", "--episode-start", "fixed"], ["--case", "hopper", "--tasks", "authors"],
    ["--case", "2", "--puddle-rule", "point"], ["--case", "1", "--discrepancy", "--tasks", "authors"],
    ["--case", "3", "--puddle-rule", "edge"],
    ["--case", "1", "--baseline", "robust", "--universal-generations", "0"], ["--case", "1", "--universal-generations", "5"],
])
def test_bad_input_one_line_and_exit_2(args, tmp_path, run_py):
    bad_input_is_one_line_and_exit_2(run_py(*args, "--out", str(tmp_path)), tmp_path)


def bad_input_is_one_line_and_exit_2(p, tmp_path):
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and p.stderr.startswith("run.py: error:"), p.stderr
    assert p.stdout == "" and not os.listdir(tmp_path)               # no work was done


def test_bad_input_on_the_real_command_line_is_one_line_and_exit_2(tmp_path):
    """The cases above run run.main in the test's process; this one, python run.py itself."""
    bad_input_is_one_line_and_exit_2(subprocess_cli("--case", "4", "--out", str(tmp_path), timeout=30), tmp_path)


@pytest.mark.parametrize("args", [
    ["--table", "4", "--train-velocities", "0,1"], ["--table", "4", "--episode-start", "fixed"],
    ["--table", "7", "--tasks", "authors"], ["--table", "4", "--puddle-rule", "point"],
    ["--case", "1", "--metric", "qu", "--runs", "2", "--universal-generations", "5"],
])
def test_protocol_flags_that_apply_to_none_of_its_columns_are_refused(args, tmp_path, run_py):
    applies_to_none_of_its_columns(run_py(*args, "--out", str(tmp_path)))


def applies_to_none_of_its_columns(p):
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "applies only to" in p.stderr, p.stderr


def test_a_protocol_flag_of_none_of_its_columns_on_the_real_command_line(tmp_path):
    applies_to_none_of_its_columns(subprocess_cli("--table", "4", "--puddle-rule", "point", "--out", str(tmp_path),
                                                  timeout=30))




def test_command_line_adapts_and_saves_results(tmp_path, run_py):
    out = str(tmp_path)
    p = run_py("--case", "1", "--metric", "qu", "--lr", "1e-2", "--workers", "2",
            "--pretrain-generations", "50", "--generations", "40", "--out", out)
    assert p.returncode == 0, p.stderr
    r = load(out, 1, "qu")
    for key in ("case", "metric", "seed", "config", "tasks", "returns", "average_return"):
        assert key in r
    assert r["case"] == "1" and r["metric"] == "qu" and len(r["returns"]) == 40
    assert r["config"]["sigma"] == 0.05 and len(r["tasks"]) == 2
    assert r["average_return"] == pytest.approx(sum(r["returns"]) / 40)
    first5, last5 = sum(r["returns"][:5]) / 5, sum(r["returns"][-5:]) / 5
    assert last5 > first5 + 10 and last5 > -15, (first5, last5)    # it reached the new goal
    assert os.path.getsize(os.path.join(out, "case1_qu_seed0.png")) > 1000
    assert "Average return" in p.stdout and "pre-train" in p.stdout
    ca = load(out, 1, "ca")                      # the comparison: CA on the same theta* and change
    assert ca["tasks"] == r["tasks"] and ca["returns"][0] == r["returns"][0]   # same theta* to start
    table = p.stdout[p.stdout.index("Average return"):]
    assert "CA " in table and "IW-IES-Qu" in table and "python run.py --table 4" in table
    from reproduce.reading import resultset, stats            # beside it, the committed protocol's mean of the same case
    rs = resultset.load(os.path.join(ROOT, "results", "protocol", "case1"), changes=range(10), seeds=3)
    qu = "IW-IES-Qu %.2f +- %.2f" % stats.mean_se(stats.per_run(rs, "qu")[0])
    assert "Our protocol on the same case (10 changes x 3 seeds" in table and qu in table


def test_help_shows_every_default(run_py):
    p = run_py("--help", timeout=30)
    options = p.stdout[p.stdout.index("options:"):].split("\n  -")[2:]    # after -h
    assert len(options) > 30 and all("default" in o for o in options), \
        [o.split()[0] for o in options if "default" not in o]


def test_no_reference_outside_the_repository():
    """A user's clone has only this repository: no file a user sees points to ../shared."""
    here = os.path.basename(__file__)
    hits = [os.path.relpath(os.path.join(d, f), ROOT)
            for d, _, fs in os.walk(ROOT) if ".git" not in d
            for f in fs if f.endswith((".py", ".md", ".sh", ".txt")) and f != here
            and "../shared" in open(os.path.join(d, f), errors="replace").read()]
    assert not hits, hits


def test_same_seed_same_returns_any_worker_count_and_cache_reuse(tmp_path, run_py):
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    args = ["--case", "2", "--metric", "mix", "--pretrain-generations", "3", "--generations", "3", "--pop", "4",
            "--horizon", "20", "--quiet"]
    assert run_py(*args, "--workers", "1", "--out", a).returncode == 0
    assert run_py(*args, "--workers", "2", "--out", b).returncode == 0
    assert load(a, 2, "mix")["returns"] == load(b, 2, "mix")["returns"]
    p = run_py(*args[:-1], "--metric", "n", "--workers", "2", "--out", b)   # second metric
    assert "pre-trained theta* loaded" in p.stdout and " pre-train " not in p.stdout
    p = run_py(*args, "--workers", "1", "--seed", "1", "--out", a)
    assert load(a, 2, "mix", seed=1)["returns"] != load(a, 2, "mix")["returns"]


def test_all_metrics_and_a_chain_of_changes(tmp_path, run_py):
    out = str(tmp_path)
    p = run_py("--case", "3", "--metric", "all", "--changes", "2", "--pretrain-generations", "3",
            "--generations", "3", "--pop", "4", "--quiet", "--out", out)
    assert p.returncode == 0, p.stderr
    for metric in ("fs", "ca", "n", "qu", "mix"):
        assert metric in p.stdout or metric.upper() in p.stdout
        first, second = load(out, 3, metric, 1), load(out, 3, metric, 2)
        assert first["tasks"][1] == second["tasks"][0]                # M_2 is shared
        assert len(second["tasks"][1]) == 8
    assert "IW-IES-Mix" in p.stdout


def test_ctrl_c_stops_cleanly_leaving_no_worker(tmp_path):
    out = str(tmp_path)
    proc = subprocess.Popen([sys.executable, "run.py", "--case", "1", "--pretrain-generations",
                             "100000", "--workers", "2", "--log-every", "1", "--out", out],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            # a shell's background jobs ignore SIGINT, and children inherit that
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    proc.stdout.readline()                                   # the first generation has run
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, (proc.returncode, err)
    for _ in range(50):      # a worker the same Ctrl-C reached may take a moment to die on a loaded machine
        left = subprocess.run(["pgrep", "-af", out], capture_output=True, text=True).stdout
        if not left:
            break
        time.sleep(0.1)
    assert left == "", left


BASELINE_TINY = ["--generations", "3", "--pop", "4", "--horizon", "20", "--quiet"]


@pytest.mark.parametrize("case", ["1", "2", "3"])
def test_every_baseline_end_to_end_beside_iw_ies(case, tmp_path, run_py):
    out = str(tmp_path)
    p = run_py("--case", case, "--baseline", "all", "--metric", "mix", "--pretrain-generations", "3",
            *BASELINE_TINY, "--out", out)
    assert p.returncode == 0, p.stderr
    for name, label in [("robust", "Robust"), ("so-cma", "SO-CMA"), ("hist", "Hist"),
                        ("es-maml", "ES-MAML"), ("mix", "IW-IES-Mix")]:
        r = load(out, case, name)
        assert r["metric"] == name and len(r["returns"]) == 3 and label in p.stdout
        assert r["tasks"] == load(out, case, "mix")["tasks"]       # the same new environment
    assert os.path.getsize(os.path.join(out, f"case{case}_mix+baseline-all_seed0.png")) > 1000


def test_baselines_same_returns_on_any_worker_count_and_cached_universal_policy(tmp_path, run_py):
    a, b = str(tmp_path / "a"), str(tmp_path / "b")
    args = ["--case", "1", "--baseline", "all", *BASELINE_TINY]
    assert run_py(*args, "--workers", "1", "--out", a).returncode == 0
    assert run_py(*args, "--workers", "2", "--out", b).returncode == 0
    for name in ("robust", "so-cma", "hist", "es-maml"):
        assert load(a, 1, name)["returns"] == load(b, 1, name)["returns"]
    assert not os.path.exists(os.path.join(a, "case1_qu_change1_seed0.json"))   # baselines only
    assert os.path.exists(os.path.join(a, "case1_baseline-all_seed0.png"))
    p = run_py(*args[:-1], "--baseline", "hist", "--out", a)
    assert "Hist's universal policy loaded" in p.stdout and "pre-train" not in p.stdout


def test_discrepancy_trains_first_quadrant_and_tests_third(tmp_path, run_py):
    out = str(tmp_path)
    p = run_py("--case", "1", "--discrepancy", "--baseline", "robust", "--metric", "mix", "--changes",
            "2", "--pretrain-generations", "3", *BASELINE_TINY, "--out", out)
    assert p.returncode == 0, p.stderr
    for name in ("robust", "mix"):
        r = load(out, "1-disc", name, change=2)
        assert r["discrepancy"] and min(r["tasks"][1]) >= -0.5 and max(r["tasks"][1]) <= 0
    assert min(load(out, "1-disc", "mix")["tasks"][0]) >= 0                # M_1: first quadrant
    assert "-42.38" in p.stdout                                            # Table III's Robust


def test_protocol_killed_then_resumed_recomputes_nothing_finished(tmp_path, run_py):
    out = str(tmp_path)
    results = os.path.join(out, "quick")
    args = [sys.executable, "run.py", "--table", "4", "--quick", "--workers", "1", "--out", out]

    def finished():
        return {p: (os.stat(p).st_mtime_ns, open(p).read())
                for d in ("case1", "case2") for p in glob.glob(os.path.join(results, d, "*.json"))}
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 60
    while len(finished()) < 3 and time.time() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)                       # no clean-up: a hard kill
    proc.wait()
    before = finished()
    assert 3 <= len(before) < 20, len(before)                  # it stopped part-way
    p = run_py(*args[2:])                                      # the resume: in this process
    assert p.returncode == 0, p.stderr
    after = finished()
    assert len(after) == 20                                    # 2 cases x 2 runs x 5 metrics
    assert all(after[path] == before[path] for path in before)  # untouched
    assert "already done" in p.stdout and "(2x1)" in p.stdout and "IW-IES-Mix" in p.stdout
    assert os.path.exists(os.path.join(results, "table4.md"))
    again = run_py(*args[2:])
    assert "4 jobs, 4 already done" in again.stdout and finished() == after


def test_protocol_on_a_ray_pool_equals_multiprocessing(tmp_path, run_py, ray_session):
    outs = {}
    for pool in ("ray", "mp"):
        out = str(tmp_path / pool)
        p = run_py("--case", "1", "--runs", "2", "--metric", "qu", "--quick", "--horizon", "20", "--workers", "2",
                   "--pool", pool, "--out", out)
        assert p.returncode == 0, p.stderr
        outs[pool] = sorted((os.path.basename(f), json.load(open(f))["returns"])
                            for f in glob.glob(os.path.join(out, "quick", "case1", "*.json")))
    assert len(outs["ray"]) == 2 and outs["ray"] == outs["mp"]


def test_novelty_ref_new_runs_is_recorded_and_old_files_stay_valid(tmp_path, run_py):
    """--novelty-ref new: one flag away, in the results' settings; a file written before the
    flag existed (no novelty_ref in its settings) counts as 'old', the paper's."""
    out = str(tmp_path)
    args = ["--case", "2", "--metric", "n", "--compare", "none", "--pretrain-generations", "5",
            "--generations", "4", "--pop", "4", "--horizon", "30", "--workers", "1", "--quiet", "--out", out]
    p = run_py(*args, "--novelty-ref", "new")
    assert p.returncode == 0, p.stderr
    new = load(out, 2, "n")
    assert new["settings"]["novelty_ref"] == "new"
    p = run_py(*args, "--resume")                           # the default, old: a different file
    assert "novelty_ref: new -> old" in p.stderr and p.returncode == 2
    r = dict(new, settings={k: v for k, v in new["settings"].items() if k != "novelty_ref"})
    assert results.saved_settings(r)["novelty_ref"] == "old"
    p = run_py("--case", "2", "--metric", "qu", "--novelty-ref", "new")
    assert p.returncode == 2 and "--novelty-ref applies only to -N and -Mix" in p.stderr


def test_every_command_in_the_docs_exists_and_answers_help():
    """README, EXERCISES.md and docs/ name commands a reader types: each script exists, and
    each Python command answers --help with exit status 0 (its arguments checked, no work),
    each in a process of its own (HELP_EACH)."""
    import re
    texts = [open(os.path.join(ROOT, f)).read() for f in
             ["README.md", "EXERCISES.md", *glob.glob("docs/*.md", root_dir=ROOT)]]
    found = set(re.findall(r"python3? (-m [A-Za-z_][\w.]*|[\w/]+\.py)|bash ([\w/.]+\.sh)", "\n".join(texts)))
    modules = sorted({m[3:] for m, _ in found if m.startswith("-m ")} - {"pytest"})
    if not os.path.isdir(os.path.join(ROOT, "solutions")):      # a teacher deleted the answers
        modules = [m for m in modules if not m.startswith("solutions.")]
    scripts = sorted({s for _, s in found if s} | {m for m, _ in found if m.endswith(".py")})
    assert "reproduce.reading.tables" in modules and "exercises.check" in modules and "run.py" in scripts
    missing = [s for s in scripts if not os.path.isfile(os.path.join(ROOT, s))]
    assert not missing, missing
    commands = modules + [s for s in scripts if s.endswith(".py")]
    p = subprocess.run([sys.executable, "-c", HELP_EACH, *commands], cwd=ROOT, capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    statuses = dict(line.split(" ", 1)[::-1] for line in p.stdout.splitlines() if line.strip())
    assert sorted(statuses) == sorted(commands), p.stdout
    failed = {m: status for m, status in statuses.items() if status != "0"}
    assert not failed, (failed, p.stderr[-2000:])


# Each command of the docs with --help, in a process of its own forked from one that has
# imported the libraries most of them import (numpy, matplotlib): each child runs the
# command as `python -m NAME --help` (or `python FILE --help`) would, from its own
# imports of this project's modules, without paying the interpreter's start 17 times.
# One after another; prints "STATUS NAME" per command; the children's output goes to stderr.
HELP_EACH = """
import os, runpy, sys, traceback
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot, numpy  # noqa: F401
for name in sys.argv[1:]:
    sys.stdout.flush(); sys.stderr.flush()
    pid = os.fork()
    if pid == 0:
        os.dup2(2, 1)
        sys.argv = [name, "--help"]
        try:
            if name.endswith(".py"):
                sys.path[0] = os.path.dirname(os.path.abspath(name))
                runpy.run_path(name, run_name="__main__")
            else:
                runpy.run_module(name, run_name="__main__", alter_sys=True)
            code = 0
        except SystemExit as stop:
            code = stop.code if isinstance(stop.code, int) else 0 if stop.code is None else 1
        except BaseException:
            traceback.print_exc()
            code = 1
        sys.stdout.flush(); sys.stderr.flush()
        os._exit(code)
    print(os.waitstatus_to_exitcode(os.waitpid(pid, 0)[1]), name, flush=True)
"""


def test_the_python_snippets_in_the_docs_run_on_the_committed_results():
    """docs/ show `python -c` snippets that read results through the project's modules
    (resultset, stats): each fenced bash block that has one runs, as a reader pastes it,
    and exits 0 (a renamed or moved function fails here, not in a reader's terminal)."""
    import re
    import textwrap
    blocks = []
    for f in sorted(glob.glob("docs/*.md", root_dir=ROOT)):
        text = open(os.path.join(ROOT, f)).read()
        blocks += [(f, text[:m.start()].count("\n") + 1, textwrap.dedent(m.group(1)))
                   for m in re.finditer(r"```bash\n(.*?)```", text, re.S)
                   if "python -c" in m.group(1) and "from reproduce" in m.group(1)]
    assert len(blocks) >= 5
    env = dict(os.environ, PATH=os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", ""))
    where = {}                                 # a block two docs show alike runs once, for both
    for f, line, block in blocks:
        where.setdefault(block, []).append((f, line))
    procs = {block: subprocess.Popen(["bash", "-c", block], cwd=ROOT, stdout=subprocess.PIPE, env=env,
                                     stderr=subprocess.PIPE, text=True) for block in where}
    errors = {block: p.communicate(timeout=300)[1][-300:] for block, p in procs.items()}
    failed = [(f, line, errors[block]) for block, p in procs.items() if p.returncode != 0 for f, line in where[block]]
    assert not failed, failed


def test_a_protocol_of_another_size_names_its_table_by_it(tmp_path, run_py):
    """--runs/--seeds other than the table's own: the table file says R x S, so the paper-size
    table beside it is not overwritten."""
    p = run_py("--table", "4", "--quick", "--runs", "1", "--horizon", "20", "--workers", "1", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    assert os.path.exists(tmp_path / "quick" / "table4-1x1.md")
    assert not os.path.exists(tmp_path / "quick" / "table4.md")
