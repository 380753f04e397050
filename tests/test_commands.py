"""Every command ends in one line and the right exit status (issue 28, item 5): a full or
closed standard output, a closed pipe, Ctrl-C, a file that is no results file, a selection
or a set that cannot be read as one, and a summary beside runs of other settings."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import run
from machinery import config, lock, results, store
from reproduce.reading import claims, selection, summary, tables, verdicts
from reproduce import protocol
from test_tables import _result

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TINY = ["--case", "1", "--metric", "ca", "--generations", "2", "--pretrain-generations", "2", "--pop", "4",
        "--horizon", "10", "--workers", "1"]


def command(*argv, stdout=subprocess.PIPE, timeout=120):
    """python ARGV... in the repository, stderr captured."""
    return subprocess.run([sys.executable, *argv], cwd=ROOT, stdout=stdout, stderr=subprocess.PIPE,
                          text=True, timeout=timeout)


def one_line(err, starts):
    assert err.count("\n") == 1 and err.startswith(starts) and "Traceback" not in err, err
    return err


def a_set(folder, n=3):
    """n changes of CA and -Qu on Case I, seed 0 each."""
    os.makedirs(folder, exist_ok=True)
    for s in range(n):
        _result(folder, "qu", s, s, [-10.0 - s, -12.0])
        _result(folder, "ca", s, s, [-20.0 - s, -22.0])
    return str(folder)


# ---------------------------------------------------------------- standard output
@pytest.mark.parametrize("argv", [["-m", "reproduce.reading.tables", "{d}"], ["-m", "reproduce.reading.claims", "1={d}"],
                                  ["-m", "exercises.check", "1"], ["run.py", "--help"],
                                  ["-m", "reproduce.reading.tables", "--help"], ["-m", "reproduce.reading.verdicts", "--help"]])
def test_a_full_standard_output_is_one_warning_and_exit_1(argv, tmp_path):
    d = a_set(tmp_path)
    with open("/dev/full", "w") as full:
        p = command(*[a.format(d=d) for a in argv], stdout=full)
    assert p.returncode == 1, (p.returncode, p.stderr)
    one_line(p.stderr, f"{'run.py' if argv[0] == 'run.py' else 'python ' + ' '.join(argv[:2])}: warning: "
                       "cannot write to standard output (No space left on device)")


def test_a_run_with_its_standard_output_closed_runs_to_the_end(tmp_path):
    p = subprocess.run(["bash", "-c", f"{sys.executable} run.py {' '.join(TINY)} --out {tmp_path} >&-"],
                       cwd=ROOT, close_fds=True, capture_output=True, text=True, timeout=120)
    assert p.returncode == 1, p.stderr
    one_line(p.stderr, "run.py: warning: cannot write to standard output (it is closed); going on without it")
    assert results.read(str(tmp_path / "case1_ca_change1_seed0.json")) is not None
    assert (tmp_path / "case1_ca_seed0.png").exists()


def test_a_console_keeps_a_closed_stdout_filled_so_that_no_file_takes_its_descriptor():
    code = ("import os; from machinery import console; console.install('x'); "
            "os.write(2, str(os.open(os.devnull, os.O_RDONLY)).encode())")
    p = subprocess.run([sys.executable, "-c", code], cwd=ROOT, preexec_fn=lambda: os.close(1),
                       capture_output=False, stderr=subprocess.PIPE, text=True, timeout=60)
    assert p.stderr.startswith("x: warning: cannot write to standard output (it is closed)"), p.stderr
    assert int(p.stderr.splitlines()[-1]) > 2, p.stderr


# ---------------------------------------------------------------- run.py
def test_the_summary_says_when_the_run_has_other_settings_than_the_numbers_beside_it(tmp_path, monkeypatch, capsys):
    root = tmp_path / "protocol"
    (root / "case1").mkdir(parents=True)
    for r in range(10):                      # the committed protocol's layout: 10 changes x 3 seeds
        for s in range(3):
            cfg = config.make(case="1", metric="ca", seed=r + 1000 * s, env_seed=r)
            results.write(results.path(str(root / "case1"), "1", "ca", 1, cfg.seed),
                          results.record(cfg, "ca", 1, [[0.0, 0.0], [0.1, 0.1]], [-20.0 - r] * 200, 1.0, {}, {}))
    monkeypatch.setattr(summary, "PROTOCOL", str(root))
    summary.print_table(config.make(case="1", metric="ca"), {"ca": [-21.0]})
    out = capsys.readouterr().out
    assert "Our protocol on the same case" in out and "CA -24.50 +- 0.96" in out and "other settings" not in out, out
    summary.print_table(config.make(case="1", metric="ca", horizon=50, pop=4), {"ca": [-21.0]})
    out = capsys.readouterr().out
    assert "(paper: the paper's numbers, at other settings than this run's: horizon: 100 vs 50; pop: 16 vs 4)" in out
    assert "CA -24.50 +- 0.96 (other settings than this run's: horizon: 100 vs 50; pop: 16 vs 4)" in out, out


def test_ctrl_c_of_a_protocol_says_to_rerun_the_same_command(tmp_path, monkeypatch, capsys):
    def interrupted(cfg, log):
        raise KeyboardInterrupt
    monkeypatch.setattr(protocol, "main", interrupted)
    assert run.main(["--runs", "1", "--case", "1", "--metric", "ca", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "interrupted: finished results are saved" in err and err.rstrip().endswith(
        "rerun the same command to go on") and "--resume" not in err, err


@pytest.mark.parametrize("argv, says", [
    (["--case", "2", "--horizon", "1"], "--horizon 1: Case II needs episodes of at least 20 steps"),
    (["--table", "4", "--horizon", "19"], "--horizon 19: Case II needs episodes of at least 20 steps"),
    (["--lr", "-inf"], "--lr must be a positive number, got -inf"),
    (["--sigma", "-1e-3"], "--sigma must be a positive number, got -0.001"),
])
def test_flags_refused_at_once_name_what_is_wrong(argv, says, tmp_path, monkeypatch, capsys):
    for module, name in ((run.experiment, "run"), (protocol, "main")):
        monkeypatch.setattr(module, name, lambda *a: pytest.fail("a run started"))
    with pytest.raises(SystemExit) as stop:
        run.main([*argv, "--out", str(tmp_path / "out")])
    assert stop.value.code == 2 and says in one_line(capsys.readouterr().err, "run.py: error: ")
    assert not (tmp_path / "out").exists()


def test_a_case_1_run_at_a_short_horizon_is_not_refused(tmp_path):
    cfg = config.parse_config(["--case", "1", "--horizon", "10"])
    run.check_horizon(cfg)                  # Case I has no escape level: nothing to refuse
    assert run.cases_of(config.parse_config(["--figure", "3"])) == {"1", "2"}


def test_a_lock_that_is_a_directory_is_one_line(tmp_path, capsys):
    (tmp_path / lock.PROTOCOL).mkdir()
    with pytest.raises(SystemExit) as stop:
        lock.hold(str(tmp_path), {"generations": 2})
    assert stop.value.code == 2
    one_line(capsys.readouterr().err, f"run.py: error: {tmp_path / lock.PROTOCOL}: cannot use it as the folder's lock")


def test_a_fifo_named_as_a_result_hangs_neither_tables_nor_a_resume(tmp_path):
    d = a_set(tmp_path / "set")
    os.mkfifo(os.path.join(d, "case1_n_change1_seed0.json"))
    p = command("-m", "reproduce.reading.tables", d, timeout=60)
    assert p.returncode == 0 and "| IW-IES-Qu |" in p.stdout, p.stderr
    one_line(p.stderr, f"warning: {d}/case1_n_change1_seed0.json is a FIFO, not a results file; skipped")
    out = tmp_path / "run"
    out.mkdir()
    os.mkfifo(out / "case1_ca_change1_seed0.json")
    p = command("run.py", *TINY, "--out", str(out), "--resume", "--quiet", timeout=60)
    assert p.returncode == 0 and "is a FIFO, not a results file" in p.stderr, p.stderr
    assert results.read(str(out / "case1_ca_change1_seed0.json")) is not None


def test_a_worker_ended_by_sigterm_stops_the_run_within_a_second(tmp_path):
    from test_faults import children, pretrained, wait_for
    p = subprocess.Popen([sys.executable, "run.py", "--case", "1", "--metric", "ca", "--generations", "100000",
                          "--pretrain-generations", "3", "--horizon", "20", "--workers", "2", "--out", str(tmp_path)],
                         cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert wait_for(lambda: children(p.pid), 60), "the pool did not start"
        assert wait_for(lambda: pretrained(tmp_path), 60), "the pre-training did not finish"
        time.sleep(0.1)                                       # adapting, on the pool
        worker = children(p.pid)[0]
        os.kill(worker, signal.SIGTERM)
        start = time.time()
        _, err = p.communicate(timeout=30)
        took = time.time() - start
    finally:
        p.kill()
        p.communicate()
    print(f"stopped {took:.2f} s after the worker's SIGTERM")
    assert p.returncode == 1 and f"worker process {worker} died (killed by SIGTERM)" in err, err
    assert took < 1.0


# ---------------------------------------------------------------- tables, claims, selection
def test_a_dangling_link_named_as_a_result_is_named_once(tmp_path, capsys):
    d = a_set(tmp_path)
    os.symlink(tmp_path / "gone", tmp_path / "case1_n_change1_seed0.json")
    assert tables.main(["--table", "4", f"1={d}"]) == 0
    err = capsys.readouterr().err
    one_line(err, f"warning: {tmp_path / 'case1_n_change1_seed0.json'} is a symbolic link to nothing")


def test_a_selection_that_matches_nothing_is_named(tmp_path, capsys):
    d = a_set(tmp_path)
    for argv in (["--changes", "100-200", d], ["--table", "4", "--changes", "100-200", f"1={d}"],
                 ["--figure", "5", str(tmp_path / "f.png"), "--seeds", "1", "--changes", "7-8", f"1={d}"]):
        assert tables.main(argv) == 2
        err = one_line(capsys.readouterr().err, "python -m reproduce.reading.tables: refused: ")
        assert f"none of the 6 files named as results in {d} is of --changes" in err, err
    assert not (tmp_path / "f.png").exists()


def test_a_figure_that_cannot_be_written_is_one_line_and_exit_1(tmp_path, capsys):
    d = a_set(tmp_path)
    assert tables.main(["--figure", "5", str(tmp_path / "none" / "f.png"), f"1={d}"]) == 1
    one_line(capsys.readouterr().err, f"python -m reproduce.reading.tables: cannot write {tmp_path / 'none' / 'f.png'}: "
                                      "No such file or directory")


@pytest.mark.parametrize("seconds, says", [(None, "its seconds (None) are no time"),
                                           (0, "its seconds (0) are no time")])
def test_table_5_timings_that_are_no_time_are_one_line(seconds, says, tmp_path, capsys):
    d = a_set(tmp_path / "case1")
    for w in (1, 2):
        (tmp_path / "t5" / f"workers{w}").mkdir(parents=True)
        _result(tmp_path / "t5" / f"workers{w}", "ca", 0, 0, [-1.0, -2.0])
    (tmp_path / "t5" / "workers_old").mkdir()
    (tmp_path / "t5" / "workers_old" / "case1_ca_change1_seed0.json").write_text("{}")   # no worker count: ignored
    assert claims.main([f"1={d}", f"table5={tmp_path / 't5'}"]) == 0
    assert "Table V" in capsys.readouterr().out
    path = tmp_path / "t5" / "workers2" / "case1_ca_change1_seed0.json"
    r = json.loads(path.read_text())
    path.write_text(json.dumps(dict(r, seconds=seconds)))
    assert claims.main([f"1={d}", f"table5={tmp_path / 't5'}"]) == 2
    assert says in one_line(capsys.readouterr().err, f"python -m reproduce.reading.claims: refused: {path}")


def test_selection_without_files_of_its_picking_method_is_one_line(tmp_path, capsys):
    d = a_set(tmp_path)                      # CA and -Qu: Case I's changes are picked by -Mix
    assert selection.main([f"1={d}"]) == 2
    one_line(capsys.readouterr().err, f"python -m reproduce.reading.selection: refused: {d}: no results files of "
                                      "IW-IES-Mix (seed 0), the method that picks Case 1's changes")


@pytest.mark.parametrize("module", ["reading.stats", "reading.resultset", "studies.escape.tables"])
def test_a_library_run_as_a_command_says_so(module):
    p = command("-m", f"reproduce.{module}", timeout=60)
    assert p.returncode == 2 and p.stdout == ""
    one_line(p.stderr, f"python -m reproduce.{module}: error: this module is a library, not a command: ")


# ---------------------------------------------------------------- verdicts
def _verdicts_root(tmp_path, monkeypatch, folder):
    """verdicts on a root of its own: two sets reading one folder, README.md and docs/report.md."""
    (tmp_path / "docs").mkdir()
    for name in ("README.md", "docs/report.md"):
        (tmp_path / name).write_text(f"text\n{verdicts.BEGIN}\nold\n{verdicts.END}\n")
    monkeypatch.setattr(verdicts, "ROOT", str(tmp_path))
    monkeypatch.setattr(verdicts, "SETS", [
        ("one", "navigation", "one", ["--changes", "0-1", "--seeds", "1", f"1={folder}"]),
        ("two", "navigation", "two", ["--changes", "2-2", "--seeds", "1", f"1={folder}"])])


def test_verdicts_name_a_bad_file_once_and_refuse_a_mixed_set_in_one_line(tmp_path, monkeypatch, capsys):
    a_set(tmp_path / "set")
    os.symlink(tmp_path / "gone", tmp_path / "set" / "case1_mix_change1_seed0.json")
    _verdicts_root(tmp_path, monkeypatch, "set")
    assert verdicts.main(["--check"]) == 1                     # the blocks are not written yet
    err = capsys.readouterr().err
    assert err.count("is a symbolic link to nothing") == 1, err
    assert verdicts.main(["--write"]) == 0 and verdicts.main(["--check"]) == 0
    capsys.readouterr()
    _result(tmp_path / "set", "ca", 0, 0, [-1.0, -2.0, -3.0])    # another length beside the others
    monkeypatch.setattr(verdicts, "SETS", [("three", "navigation", "three", ["--changes", "0-0", f"1={'set'}"])])
    assert verdicts.main([]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "Traceback" not in err, err     # the link once, then the set refused
    assert err.splitlines()[-1].startswith("python -m reproduce.reading.verdicts: refused: python -m reproduce.reading.claims "
                                           "--changes 0-0 1=set: set/case1_ca_change1_seed0.json and "
                                           "set/case1_qu_change1_seed0.json are results of other problems "
                                           "(generations: 3 vs 2)"), err


def test_a_set_in_progress_says_so_in_the_readme_line_too(tmp_path, monkeypatch):
    a_set(tmp_path / "set")
    _verdicts_root(tmp_path, monkeypatch, "set")
    monkeypatch.setattr(verdicts, "SETS", [
        ("whole", "navigation", "whole", ["--changes", "0-2", "--seeds", "1", "1=set"]),
        ("half", "navigation", "half", ["--changes", "0-2", "--seeds", "1", "1=set", "3=not-yet"])])
    whole, half = [line for line in verdicts.summary().splitlines() if line.startswith("- ")]
    assert whole.endswith("cells agree with the paper's"), whole
    assert half.endswith("cells agree with the paper's (incomplete (a run in progress?): Case 3 not run yet)"), half


def test_verdicts_interrupted_is_one_line_and_exit_130(monkeypatch, capsys):
    def interrupted():
        raise KeyboardInterrupt
    monkeypatch.setattr(verdicts, "block", interrupted)
    try:
        status = verdicts.main([])
    except KeyboardInterrupt:
        pytest.fail("Ctrl-C came through as a traceback")
    assert status == 130
    assert capsys.readouterr().err == "python -m reproduce.reading.verdicts: interrupted\n"


# ---------------------------------------------------------------- the labs
@pytest.mark.parametrize("args, says", [
    (["uwall", "--table", "4"], "--table does not apply to python -m exercises.lab"),
    (["switch-off", "--case", "2"], "--case does not apply to python -m exercises.lab (switch-off runs case 1)"),
    (["final-position", "--changes", "2"], "--changes does not apply"),
    (["uwall", "--save", "{file}/maps"], "--save {file}/maps: cannot write there")])
def test_labs_refuse_flags_that_do_not_apply_before_anything_runs(args, says, tmp_path, capsys):
    from exercises import lab
    (tmp_path / "file").write_text("")
    with pytest.raises(SystemExit) as stop:
        lab.main([*(a.format(file=tmp_path / "file") for a in args), "--out", str(tmp_path)], answers={})
    err = one_line(capsys.readouterr().err, "python -m exercises.lab: error: ")
    assert stop.value.code == 2 and says.format(file=tmp_path / "file") in err, err


def test_console_run_turns_each_end_into_its_status(capsys):
    from machinery import console
    def broken(argv):
        raise BrokenPipeError
    assert console.run(broken, [], "x") == 141
    assert console.run(lambda argv: 3, [], "x") == 3
    with pytest.raises(SystemExit) as stop:
        console.run(lambda argv: config.fail("bad"), [], "x")
    assert stop.value.code == 2 and capsys.readouterr().err == "run.py: error: bad\n"
    with console.warnings_once():
        for _ in range(3):
            store.warn("the same")
    assert capsys.readouterr().err == "warning: the same\n"
