"""benchmark.py's bookkeeping (no timings: those are the benchmark's to print)."""
import importlib.util

import numpy as np
import pytest

from reproduce.speed import benchmark


def test_interleaved_calls_each_timer_once_per_round_in_turn():
    calls = []
    timers = [lambda name=name: calls.append(name) or len(calls) for name in "abc"]
    out = benchmark.interleaved(timers, 3)
    assert calls == list("abcabcabc")
    assert out == [[1, 4, 7], [2, 5, 8], [3, 6, 9]]


def test_speedup_is_the_median_of_per_round_ratios():
    # round 2 is a slow spell for both timers: the per-round ratio ignores it
    one, two = [0.10, 0.30, 0.12], [0.05, 0.15, 0.08]
    assert benchmark.speedup(one, two) == 2.0
    assert np.median(one) / np.median(two) != 2.0


def test_timed_module_times_one_function_and_passes_the_rest_through():
    import math
    clock = benchmark.Clock()
    stand_in = benchmark.timed_module(math, "sqrt", clock)
    assert stand_in.sqrt(9.0) == 3.0 and clock.seconds > 0.0
    assert stand_in.cos is math.cos and math.sqrt(4.0) == 2.0      # the module itself untouched
    before = clock.seconds
    stand_in.cos(0.0)
    assert clock.seconds == before


def test_bad_arguments_are_one_line_before_any_timing(capsys):
    cases = [(["--rounds", "0"], "--rounds must be a positive integer, got 0"),
             (["--workers", "2", "0"], "--workers must be positive integers, got 2 0")]
    if importlib.util.find_spec("ray") is None:
        cases.append((["--ray", "halfcheetah"], "--ray needs Ray: pip install -r requirements-ray.txt"))
    for argv, says in cases:
        with pytest.raises(SystemExit) as stop:
            benchmark.main(argv)
        assert stop.value.code == 2 and capsys.readouterr().err == f"benchmark.py: error: {says}\n"


def test_the_arithmetic_limit_does_the_environments_geometry():
    """reproduce.speed.limit's vectorised slab test refuses exactly the moves ObstacleNav refuses
    inside the box (pymunk's segment query), and its bare generation runs every instance."""
    import envs_nav
    from reproduce.speed import limit
    env = envs_nav.make(2)
    task = np.array([0.04, -0.07])
    env.set_task(task)
    rng = np.random.default_rng(3)
    p = rng.uniform(-0.6, 0.6, (4000, 2))
    q = p + rng.uniform(-0.1, 0.1, (4000, 2))
    inside = np.all(np.abs(p - task) < 0.3, axis=1)                 # a start inside the square: never reached
    fast = limit.square_blocks(p, q, task - 0.3, task + 0.3)
    slow = np.array([env.blocked(*a, *b) for a, b in zip(p, q)])
    assert np.array_equal(fast[~inside], slow[~inside]) and fast[~inside].sum() > 100
    layers = limit.stacked_layers(5, 2, 2, rng)
    for case in (1, 2):
        total = limit.bare_generation(case, layers, task, envs_nav.CASES[case].start)
        assert total.shape == (5,) and np.all(total < 0)


def test_the_limit_command_prints_its_ratios():
    from reproduce.speed import limit
    import contextlib
    import io
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert limit.main(["--cases", "1", "--workers", "1", "--generations", "1", "--rounds", "1"]) == 0
    (row,) = [line.split() for line in out.getvalue().splitlines()[1:]]
    assert row[:2] == ["1", "1"]                  # the ratio of the printed, rounded times (4 decimals)
    assert float(row[4]) == pytest.approx(float(row[2]) / float(row[3]), rel=0.03, abs=0.01)


def test_the_split_arithmetic_times_every_share_at_once():
    """limit.SplitTimer: W forked processes, each the largest share of the m + 1 episodes,
    timed after a barrier; the slowest's seconds per generation, and no process left."""
    import multiprocessing
    from reproduce.speed import limit
    timer = limit.SplitTimer(1, 1, 2)
    assert timer.K == 9                                    # 17 episodes over 2 processes: 9 and 8
    seconds, _ = timer()
    assert 0 < seconds < 60 and not multiprocessing.active_children()


def test_against_times_two_trees_in_turn_and_refuses_an_unknown_commit(capsys):
    """reproduce.speed.against HEAD: HEAD's files unpacked beside this checkout, both timed
    in turn; one row per case and worker count whose ratio is of its own printed times."""
    from reproduce.speed import against
    assert against.main(["HEAD", "--workers", "1", "--generations", "1", "--rounds", "1"]) == 0
    row = capsys.readouterr().out.splitlines()[-1].split()
    assert row[:2] == ["1", "1"] and float(row[4]) == pytest.approx(float(row[2]) / float(row[3]), rel=0.05, abs=0.02)
    with pytest.raises(SystemExit) as stop:
        against.main(["no-such-commit"])
    assert stop.value.code == 2 and "no commit 'no-such-commit'" in capsys.readouterr().err
