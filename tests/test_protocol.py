"""protocol.scheduled: which job may start when (no real runs; a thread pool stands in)."""
import concurrent.futures
import threading
import time

from reproduce import protocol


def _job(column, run, seed, baselines=True):
    return ["--out", column, "--env-seed", str(run), "--seed", str(run + 1000 * seed),
            *(["--universal-seed", str(seed)] if baselines else [])]


def _run(todo, n=2):
    """Run todo through protocol.scheduled on n threads; (results, {(start|end, job): index})."""
    log, lock = [], threading.Lock()

    def job(args):
        with lock:
            log.append(("start", tuple(args)))
        time.sleep(0.3 if protocol.value(args, "--env-seed") == "0" else 0.05)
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
