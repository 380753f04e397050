"""envs_mujoco.py: the Gymnasium API, sizes, the reward formula, termination, behaviour."""
import functools
import json
import os
import re
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs_mujoco
import nes
from machinery import pool

SIZES = {"swimmer": (8, 2), "hopper": (11, 3), "halfcheetah": (20, 6)}
ROBOTS = list(SIZES)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def tiny_robust(cli, tmp_path, out, *extra):
    """run.py (cli: conftest's run_py): Hopper's Robust at a tiny size into tmp_path/out, the
    universal policies cached in tmp_path/cache."""
    return cli("--case", "hopper", "--baseline", "robust", "--generations", "2", "--pop", "2", "--horizon", "5",
               "--workers", "1", "--log-every", "1", "--cache", str(tmp_path / "cache"), "--out", str(tmp_path / out),
               *extra)


@pytest.mark.parametrize("robot", SIZES)
def test_check_env_and_sizes(robot):
    env = envs_mujoco.make(robot)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")         # Gymnasium warns of unbounded Box spaces
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (SIZES[robot][0],)
    assert env.action_space.shape == (SIZES[robot][1],)
    obs, _ = env.reset(seed=0)
    assert obs.shape == env.observation_space.shape


@pytest.mark.parametrize("robot", SIZES)
def test_reward_matches_velocity_from_positions(robot):
    env = envs_mujoco.make(robot)
    env.set_task(np.array([0.3]))
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(10):
        a = rng.uniform(-1.5, 1.5, env.action_space.shape)     # beyond the bounds: clipped
        x0 = env.data.qpos[0]
        _, r, term, _, _ = env.step(a)
        v = (env.data.qpos[0] - x0) / (env.model.opt.timestep * env.frame_skip)
        ac = np.clip(a, -1, 1)
        assert r == pytest.approx(1.0 - env.c * abs(v - 0.3) - env.ctrl_cost * ac @ ac, abs=1e-12)
        if term:
            break


def test_constants_of_notes():
    s, h, c = envs_mujoco.Swimmer, envs_mujoco.Hopper, envs_mujoco.HalfCheetah
    assert (s.c, s.ctrl_cost, s.v_range, s.frame_skip) == (2.0, 1e-4, (0.0, 0.5), 4)
    assert (h.c, h.ctrl_cost, h.v_range, h.frame_skip) == (2.0, 1e-2, (0.0, 1.0), 4)
    assert (c.c, c.ctrl_cost, c.v_range, c.frame_skip) == (1.0, 1e-2, (0.0, 2.0), 5)


def test_hopper_terminates_when_unhealthy_and_pads_behaviour():
    env = envs_mujoco.make("hopper")
    env.reset(seed=0)
    _, _, term, _, _ = env.step(np.zeros(3))
    assert not term
    env.data.qpos[2] = 0.5                                   # torso tilted past 0.2 rad
    _, _, term, trunc, _ = env.step(np.zeros(3))
    assert term and not trunc
    b = env.behaviour()
    assert b.shape == (100,) and b[0] == 0.0
    assert np.all(b[2:] == b[2])                             # padded after termination


@pytest.mark.parametrize("robot", SIZES)
def test_behaviour_starts_at_zero_and_seeded_episodes_repeat(robot):
    env = envs_mujoco.make(robot, horizon=30)
    theta = nes.init_theta(*SIZES[robot], np.random.default_rng(0))
    r1, b1 = nes.rollout(env, theta, seed=5)
    r2, b2 = nes.rollout(env, theta, seed=5)
    r3, _ = nes.rollout(env, theta, seed=6)
    assert b1[0] == 0.0 and b1.shape == (30,)
    assert r1 == r2 and np.array_equal(b1, b2) and r1 != r3


def test_unstable_simulation_ends_with_the_worst_return():
    env = envs_mujoco.make("halfcheetah")
    env.reset(seed=0)
    env.data.qvel[:] = 1e12
    with pytest.warns(RuntimeWarning, match="unstable"):
        obs, r, term, _, _ = env.step(np.zeros(6))
    assert r == -np.inf and term and np.all(np.isfinite(obs))


def test_worker_count_does_not_change_results():
    runs = []
    for workers in (1, 2):
        with pool.Evaluator(envs_mujoco.Hopper, workers) as ev:
            theta = nes.init_theta(11, 3, np.random.default_rng(0))
            runs.append(nes.evolve(ev, theta, np.array([0.5]), 2, 1e-2, 0.05, 4, (0, 1, 0)))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    assert runs[0][1] == runs[1][1]


@pytest.mark.parametrize("xml", ["half_cheetah.xml", "hopper.xml", "swimmer.xml"])
def test_loaded_model_simulates_exactly_like_the_package_file(xml):
    import mujoco
    reference = mujoco.MjModel.from_xml_path(envs_mujoco.model_path(xml))
    ours = envs_mujoco.load_model(xml)
    d1, d2 = mujoco.MjData(reference), mujoco.MjData(ours)
    for _ in range(300):
        d1.ctrl[:] = d2.ctrl[:] = np.sin(10 * d1.time)
        mujoco.mj_step(reference, d1)
        mujoco.mj_step(ours, d2)
    np.testing.assert_array_equal(d1.qpos, d2.qpos)


# The v_g of the ten runs the paper's Table VII averages (the rows of the authors' task
# files their aggregation keeps, in order), written out here as the check of envs_mujoco's.
PAPER_V = {"swimmer": [0.38, 0.39, 0.41, 0.42, 0.38, 0.42, 0.39, 0.41, 0.42, 0.40],
           "hopper": [0.80, 0.90, 0.80, 0.85, 0.80, 0.85, 0.90, 0.80, 0.85, 0.85],
           "halfcheetah": [1.4, 1.6, 1.8, 2.0, 1.4, 1.6, 2.0, 1.4, 1.6, 2.0]}


@pytest.mark.parametrize("robot", ROBOTS)
def test_paper_velocities_run_r_takes_the_rth_selected_row(robot):
    from machinery import config, experiment
    env = envs_mujoco.make(robot, 10, "paper")
    m1 = {"swimmer": 0.2}.get(robot, 0.5)
    for r in (0, 3, 9, 13):
        cfg = config.parse_config(["--case", robot, "--env-seed", str(r), "--changes", "2"])
        assert cfg.goal_velocities == "paper"                      # the robots' default
        tasks = experiment.draw_tasks(cfg, env)
        assert [float(t[0]) for t in tasks] == [m1, PAPER_V[robot][r % 10], PAPER_V[robot][(r + 1) % 10]]
    rng = np.random.default_rng(0)                                 # the baselines' distribution:
    drawn = [float(env.sample_task(rng)[0]) for _ in range(200)]   # the authors' intervals
    authors = envs_mujoco.make(robot, 10, "authors")
    assert drawn == [float(authors.sample_task(r)[0]) for r in [np.random.default_rng(0)] for _ in range(200)]


def test_a_robot_run_records_the_paper_velocity_of_its_env_seed(tmp_path, run_py):
    p = run_py("--case", "hopper", "--metric", "ca", "--env-seed", "3", "--pretrain-generations", "1",
               "--generations", "1", "--pop", "2", "--horizon", "5", "--workers", "1", "--quiet", "--out", str(tmp_path))
    assert p.returncode == 0, p.stderr
    with open(tmp_path / "casehopper_ca_change1_seed0.json") as fh:
        r = json.load(fh)
    assert r["tasks"] == [[0.5], [0.85]] and r["settings"]["goal_velocities"] == "paper"


def test_train_velocities_set_the_baselines_distribution_and_their_cache_key(tmp_path, run_py):
    import baselines
    sampler = baselines.train_sampler("hopper", None, box=((0.8,), (0.9,)))
    drawn = [float(sampler(np.random.default_rng(k))[0]) for k in range(100)]
    assert 0.8 <= min(drawn) and max(drawn) <= 0.9 and max(drawn) - min(drawn) > 0.05
    run = functools.partial(tiny_robust, run_py, tmp_path)
    assert run("a").returncode == 0
    p = run("b", "--train-velocities", "0.8,0.9")
    assert p.returncode == 0, p.stderr
    assert "universal policy loaded" not in p.stdout               # its own pre-training, not a's
    with open(tmp_path / "b" / "casehopper_robust_change1_seed0.json") as fh:
        r = json.load(fh)
    assert r["settings"]["train_velocities"] == "0.8,0.9" and r["config"]["train_velocities"] == "0.8,0.9"
    p = run("b", "--resume")                                        # a resume with the default range refuses b's file
    assert p.returncode == 2 and "train_velocities" in p.stderr, p.stderr
    assert "universal policy loaded" in run("c", "--train-velocities", "0.8,0.9").stdout


def test_the_default_range_is_recorded_and_a_file_without_one_had_the_range_of_then(tmp_path, run_py):
    """Hopper's baselines pre-train over U(0.5, 1.0) by default (names.CASE_DEFAULTS), recorded
    as such; a file from before the setting (none recorded) was pre-trained over U(0.3, 0.7)
    and is read so: a resume at the default refuses it, one at 0.3,0.7 takes it; 0,1 is 0.0,1.0."""
    from machinery import results
    run = functools.partial(tiny_robust, run_py, tmp_path)
    assert run("a").returncode == 0
    file = tmp_path / "a" / "casehopper_robust_change1_seed0.json"
    r = json.loads(file.read_text())
    assert r["settings"]["train_velocities"] == "0.5,1.0" == r["config"]["train_velocities"]
    del r["settings"]["train_velocities"]                          # as the files of before the setting
    r["config"].pop("train_velocities")
    r["digest"] = results.digest(r)
    file.write_text(json.dumps(r))
    assert results.saved_settings(r)["train_velocities"] == "0.3,0.7"
    p = run("a", "--resume")
    assert p.returncode == 2 and "train_velocities: 0.3,0.7 -> 0.5,1.0" in p.stderr, p.stderr
    p = run("a", "--resume", "--train-velocities", "0.3,0.7")
    assert p.returncode == 0 and "universal policy" not in p.stdout, p.stdout + p.stderr   # nothing left to run
    p = run("c", "--train-velocities", "0,1")
    with open(tmp_path / "c" / "casehopper_robust_change1_seed0.json") as fh:
        assert json.load(fh)["settings"]["train_velocities"] == "0.0,1.0"
    assert results.with_train_range({"case": "hopper", "train_velocities": "0,1"})["train_velocities"] == "0.0,1.0"


def test_universal_generations_set_the_pre_training_length_and_the_cache_key(tmp_path, run_py):
    run = functools.partial(tiny_robust, run_py, tmp_path)
    p = run("a", "--universal-generations", "3")
    assert p.returncode == 0, p.stderr
    assert re.findall(r"pre-train\s*\| gen\s+\d+/(\d+)", p.stdout) == ["3"] * 3, p.stdout      # gens 1, 2, 3 of 3
    with open(tmp_path / "a" / "casehopper_robust_change1_seed0.json") as fh:
        r = json.load(fh)
    assert r["settings"]["universal_generations"] == 3 and len(r["returns"]) == 2      # adaptation: --generations
    p = run("b")                                                    # the default (2): its own policy
    assert p.returncode == 0 and "universal policy loaded" not in p.stdout
    assert re.findall(r"pre-train\s*\| gen\s+\d+/(\d+)", p.stdout) == ["2"] * 2, p.stdout
    assert "universal policy loaded" in run("c", "--universal-generations", "3").stdout


def test_authors_train_velocities_are_per_baseline(tmp_path, run_py):
    """--train-velocities authors: each baseline's range as the authors' env files toggle it;
    where it is an explicit range's (Hopper's Robust: 0.3,0.7), that range's cached universal
    policy is reused."""
    import baselines
    assert baselines.authors_train("hopper", "so-cma") == ((0.5,), (1.0,))
    assert baselines.authors_train("halfcheetah", "hist") == ((0.45,), (0.55,))
    assert baselines.authors_train("halfcheetah", "so-cma") == ((0.5,), (2.0,))
    for robot, method in (("hopper", "robust"), ("hopper", "hist"), ("halfcheetah", "es-maml"), ("swimmer", "so-cma")):
        assert baselines.authors_train(robot, method) == baselines.TRAIN_BEFORE[robot]
    run = functools.partial(tiny_robust, run_py, tmp_path)
    assert run("a", "--train-velocities", "0.3,0.7").returncode == 0
    p = run("b", "--train-velocities", "authors")              # Hopper's Robust: U(0.3, 0.7)
    assert p.returncode == 0 and "universal policy loaded" in p.stdout, p.stdout + p.stderr
    with open(tmp_path / "b" / "casehopper_robust_change1_seed0.json") as fh:
        assert json.load(fh)["settings"]["train_velocities"] == "authors"


def test_fixed_episode_start_gives_every_generation_the_same_start(tmp_path, run_py):
    """--episode-start fixed: every fine-tuning generation's episodes start where generation
    0's do (one start per run); varied: a new start each generation; recorded, refused off the robots."""
    seeds = [nes.start_seeds((0, 1, 1), "fixed")(g) for g in range(5)]
    assert len(set(seeds)) == 1 and seeds[0] == nes.reset_seed((0, 1, 1), 0)
    varied = [nes.start_seeds((0, 1, 1))(g) for g in range(5)]
    assert varied == [nes.reset_seed((0, 1, 1), g) for g in range(5)] and len(set(varied)) == 5

    class Starts:                       # records the reset seed of every evaluation
        env = envs_mujoco.make("hopper", 5)
        seen = []

        def evaluate(self, theta, task, keys, sigma, seed=None):
            self.seen.append(seed)
            return 0.0, None, np.zeros(2 * len(keys)), np.zeros((2 * len(keys), 5))
    ev = Starts()
    theta = nes.random_theta(ev.env, (0, 3))
    nes.evolve(ev, theta, np.array([0.8]), 4, 1e-3, 0.05, 2, (0, 1, 1), start="fixed")
    assert len(set(ev.seen)) == 1
    p = tiny_robust(run_py, tmp_path, "a", "--episode-start", "fixed", "--metric", "ca")
    assert p.returncode == 0, p.stderr
    for m in ("robust", "ca"):
        with open(tmp_path / "a" / f"casehopper_{m}_change1_seed0.json") as fh:
            assert json.load(fh)["settings"]["episode_start"] == "fixed"
    p = run_py("--case", "1", "--episode-start", "fixed", "--out", str(tmp_path / "x"))
    assert p.returncode == 2 and "applies only to the robots" in p.stderr


@pytest.mark.parametrize("robot", ROBOTS)
def test_gymnasium_make_gives_the_projects_robot(robot):
    """Importing envs_mujoco registers iwies/<Robot>Vel-v0: the same robot as make(robot), step for step."""
    import gymnasium
    cls = envs_mujoco.ROBOTS[robot]
    made = gymnasium.make(f"iwies/{cls.__name__}Vel-v0", horizon=20)
    own = envs_mujoco.make(robot, 20)
    for env in (made.unwrapped, own):
        env.set_task([0.7])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                   # Gymnasium's note on unbounded observation boxes
        check_env(made.unwrapped)
    (a, _), (b, _) = own.reset(seed=3), made.reset(seed=3)
    rng = np.random.default_rng(0)
    for _ in range(20):
        assert np.array_equal(a, b)
        action = rng.uniform(-1, 1, own.action_space.shape)
        (a, ra, ta, ua, _), (b, rb, tb, ub, _) = own.step(action), made.step(action)
        assert (ra, ta, ua) == (rb, tb, ub)
        if ta or ua:
            break


def test_torso_xpos_ends_the_observation_with_the_frame_origin_and_keys_its_caches(tmp_path, run_py):
    """--torso xpos (the authors' get_body_com): HalfCheetah's last three numbers are the
    torso frame's origin, the rest unchanged; recorded, in the pre-training cache's key."""
    ours, theirs = envs_mujoco.make("halfcheetah", 10), envs_mujoco.make("halfcheetah", 10, torso="xpos")
    a, b = ours.reset(seed=2)[0], theirs.reset(seed=2)[0]
    assert np.array_equal(a[:17], b[:17]) and np.array_equal(b[17:], theirs.data.xpos[1])
    assert np.array_equal(a[17:], ours.data.xipos[1]) and a[17] - b[17] > 0.1       # the centre of mass is ahead
    tiny = ["--case", "halfcheetah", "--metric", "ca", "--pretrain-generations", "1", "--generations", "1",
            "--pop", "2", "--horizon", "5", "--workers", "1", "--cache", str(tmp_path / "cache")]
    assert run_py(*tiny, "--out", str(tmp_path / "a")).returncode == 0
    p = run_py(*tiny, "--torso", "xpos", "--out", str(tmp_path / "b"))
    assert p.returncode == 0 and "loaded" not in p.stdout, p.stdout + p.stderr      # its own pre-training
    with open(tmp_path / "b" / "casehalfcheetah_ca_change1_seed0.json") as fh:
        assert json.load(fh)["settings"]["torso"] == "xpos"
    p = run_py("--case", "hopper", "--torso", "xpos", "--out", str(tmp_path / "c"))
    assert p.returncode == 2 and "--torso applies only to HalfCheetah" in p.stderr
