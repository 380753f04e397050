"""protocol.scheduled: which job may start when (no real runs; a thread pool stands in);
machinery/lock.py: one protocol's settings per output folder; the jobs are Configs."""
import concurrent.futures
import json
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from conftest import in_process
from machinery import lock
from reproduce import protocol

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class _Job(tuple):
    """What protocol.scheduled looks at in a job's Config, hashable for the tests' logs."""
    out = property(lambda self: self[0])
    env_seed = property(lambda self: self[1])
    seed = property(lambda self: self[2])
    universal_seed = property(lambda self: self[3])
    baseline = property(lambda self: "all" if self[3] is not None else None)


def _job(column, run, seed, baselines=True):
    return _Job((column, run, run + 1000 * seed, seed if baselines else None))


def _run(todo, n=2):
    """Run todo through protocol.scheduled on n threads; (results, {(start|end, job): index})."""
    log, lock = [], threading.Lock()

    def job(args):
        with lock:
            log.append(("start", tuple(args)))
        time.sleep(0.3 if args.env_seed == 0 else 0.05)
        with lock:
            log.append(("end", tuple(args)))
        return args
    with concurrent.futures.ThreadPoolExecutor(n) as workers:
        done = list(protocol.scheduled(todo, workers, "mp", n, job))
    return done, {(kind, a): i for i, (kind, a) in enumerate(log)}


def test_a_later_run_waits_for_run_0_of_its_seed_only():
    todo = [_job("A", r, s) for r in range(3) for s in range(3)]          # 3 seeds on 2 workers
    done, when = _run(todo)
    assert sorted(map(tuple, done)) == sorted(map(tuple, todo))          # every job once
    for r in (1, 2):
        for s in range(3):
            assert when["start", tuple(_job("A", r, s))] > when["end", tuple(_job("A", 0, s))]
    # run 1 of seed 0 starts while run 0 of seed 2 still trains (no barrier after all of run 0)
    assert when["start", tuple(_job("A", 1, 0))] < when["end", tuple(_job("A", 0, 2))]


def test_a_job_without_baselines_waits_for_nothing():
    todo = [_job("A", 0, 0), _job("A", 1, 0), _job("B", 1, 0, baselines=False)]
    _, when = _run(todo)
    assert when["start", tuple(todo[2])] < when["end", tuple(todo[0])]
    assert when["start", tuple(todo[1])] > when["end", tuple(todo[0])]


def test_one_at_a_time_runs_go_run_by_run_with_the_columns_in_order():
    todo = [_job("A", 2, 0), _job("A", 1, 0), _job("A", 0, 0),
            _job("B", 2, 0, False), _job("B", 1, 0, False), _job("B", 0, 0, False)]
    order = list(protocol.scheduled(todo, None, "mp", 1, job=lambda a: a))
    assert order == [todo[2], todo[5], todo[1], todo[4], todo[0], todo[3]]


# ---------------------------------------------------------------- one protocol per folder
HOLD = ("import sys, time\nfrom machinery import lock\nfrom reproduce import protocol\n"
        "lock.hold(sys.argv[1], protocol.locked({'generations': 8, 'start_method': 'fork'}))\n"
        "print('held', flush=True)\ntime.sleep(120)\n")


def test_a_protocol_of_other_settings_on_the_same_folder_is_refused(tmp_path, capsys):
    root = str(tmp_path / "protocol")
    holder = subprocess.Popen([sys.executable, "-c", HOLD, root], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline() == "held\n"
        # the same settings share the folder (start_method changes no number)
        fd = lock.hold(root, protocol.locked({"generations": 8, "start_method": "spawn"}))
        assert json.load(open(os.path.join(root, lock.PROTOCOL)))["pids"] == [holder.pid, os.getpid()]
        lock.release(root, fd)
        assert json.load(open(os.path.join(root, lock.PROTOCOL)))["pids"] == [holder.pid]
        with pytest.raises(SystemExit) as stop:
            lock.hold(root, protocol.locked({"generations": 5, "horizon": 20}))
        err = capsys.readouterr().err
        assert stop.value.code == 2 and err.count("\n") == 1
        assert f"another protocol (pid {holder.pid}) is using protocol/ with other settings " \
               "(generations: 8 -> 5; horizon: default -> 20)" in err
        # run.py's protocol is refused before any work, in one line
        p = in_process("--runs", "1", "--case", "1", "--metric", "ca", "--generations", "5", "--out", str(tmp_path))
        assert p.returncode == 2 and p.stderr.count("\n") == 1 and "generations: 8 -> 5" in p.stderr, p.stderr
        assert p.stdout == "" and not os.path.exists(os.path.join(root, "case1"))
    finally:
        holder.send_signal(signal.SIGKILL)               # killed: the kernel drops its lock
        holder.wait()
    fd = lock.hold(root, {"generations": 5})             # no stale lock left
    assert json.load(open(os.path.join(root, lock.PROTOCOL))) == {"settings": {"generations": 5},
                                                                  "pids": [os.getpid()]}
    lock.release(root, fd)


def test_a_setting_reaches_only_the_jobs_it_applies_to(tmp_path):
    """--novelty-ref goes to the jobs that run -N or -Mix, --goal-velocities to the robots';
    every job is a checked Config (config.make refuses a field that does not apply)."""
    from machinery.config import parse_config
    cfg = parse_config(["--table", "2", "--novelty-ref", "new", "--out", str(tmp_path)])
    jobs = protocol.protocol_jobs(cfg, protocol.columns_of(cfg), str(tmp_path))
    assert jobs and all(job.novelty_ref == "new" and "novelty_ref" in job.given for job in jobs)  # each runs -Mix
    assert protocol.applicable({"novelty_ref": "new", "goal_velocities": "paper"}, "1", "ca") == {}
    assert protocol.applicable({"novelty_ref": "new", "goal_velocities": "paper"}, "hopper", "all") == \
        {"novelty_ref": "new", "goal_velocities": "paper"}
    cfg = parse_config(["--table", "7", "--goal-velocities", "authors", "--novelty-ref", "new", "--quick",
                        "--out", str(tmp_path)])
    columns = [(tag, ["fs", "robust"]) for tag, _ in protocol.columns_of(cfg)]     # no -N, no -Mix
    for job in protocol.protocol_jobs(cfg, columns, str(tmp_path)):
        assert "novelty_ref" not in job.given and job.goal_velocities == "authors"
    p = in_process("--table", "4", "--goal-velocities", "paper", "--out", str(tmp_path))      # run.py, in this process
    assert p.returncode == 2 and "--goal-velocities applies only to the robots" in p.stderr, p.stderr
    assert not os.path.exists(tmp_path / "protocol" / "case1")


def test_the_time_left_is_the_pace_so_far_times_the_jobs_to_go():
    assert protocol.left(600.0, 2, 10) == ", about 0:40 left"        # 300 s a job, 8 to go
    assert protocol.left(3600.0, 1, 3) == ", about 2:00 left"
    assert protocol.left(100.0, 5, 5) == ""
