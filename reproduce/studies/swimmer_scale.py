"""Why our Swimmer returns sit about 45 above the paper's (issue on the full protocol):
what a swimmer that does not move, random policies (FS's start) and our pre-trained
theta* score at the authors' goal velocities, and how fast they move.

    python -m reproduce.studies.swimmer_scale > results/locomotion/swimmer-scale.txt
    python -m reproduce.studies.swimmer_scale --floor-contacts >> results/locomotion/swimmer-scale.txt

--floor-contacts: the swimmer's capsules collide with the floor (the old gym model file
had contype/conaffinity 1 and relied on `collision="predefined"`, which later MuJoCo
versions dropped), to test whether floor contact explains the paper's lower returns.

Uses the theta* that `bash reproduce/recipes/run_locomotion.sh 0 2 authors` pre-trained (seeds 0-2,
cached in results/locomotion/cache); a seed whose theta* is not cached is pre-trained
(about 1 min).
"""
import sys

import mujoco
import numpy as np

import envs_mujoco
import nes
from machinery import config, console
from machinery.experiment import pretrained
from machinery.pool import Evaluator

H = 100


def episode(env, act, seed):
    """(return, the mean of v_x over the episode, over its last half)."""
    obs, _ = env.reset(seed=seed)
    total, v = 0.0, []
    for _ in range(H):
        x = env.qpos[0]
        obs, r, term, trunc, _ = env.step(act(obs))
        v.append((env.qpos[0] - x) / env.dt)
        total += r
        if term or trunc:
            break
    return total, np.mean(v), np.mean(v[H // 2:])


def summary(label, rows):
    r, v, late = np.array(rows).T
    print(f"{label:44s} return {r.mean():7.2f} (min {r.min():7.2f}, max {r.max():7.2f})   "
          f"mean v_x {v.mean():6.3f}   last-half v_x {late.mean():6.3f}   n={len(r)}")


def with_floor_contacts(xml):
    with open(envs_mujoco.model_path(xml)) as fh:
        text = fh.read()
    return mujoco.MjModel.from_xml_string(
        text.replace('conaffinity="0" condim="1" contype="0"', 'conaffinity="1" condim="1" contype="1"'))


PROG = "python -m reproduce.studies.swimmer_scale"


def main(argv=None):
    return console.command(command, argv, PROG)


def command(argv):
    if {"-h", "--help"} & set(argv):
        print(__doc__)
        return 0
    if set(argv) - {"--floor-contacts"}:
        console.say(PROG, "error: the only flag is --floor-contacts")
        return 2
    if "--floor-contacts" in argv:
        envs_mujoco.load_model = with_floor_contacts
        print("=== the swimmer's capsules collide with the floor")
    env = envs_mujoco.make("swimmer", H, "authors")
    for vg in (0.2, 0.4):
        env.set_task(np.array([vg]))
        print(f"--- v_g = {vg}: a motionless swimmer earns 1 - 2 v_g = {1 - 2 * vg:.2f} per step, "
              f"{H * (1 - 2 * vg):.0f} over {H} steps")
        summary("zero action", [episode(env, lambda o: np.zeros(2), s) for s in range(20)])
        rng = np.random.default_rng(0)
        rand = []
        for k in range(100):
            theta = nes.init_theta(8, 2, rng)
            rand.append(episode(env, nes.mlp_policy(theta, env), k))
        summary("random theta (PyTorch's default init), 100", rand)
        for seed in range(3):
            cfg = config.make(case="swimmer", goal_velocities="authors", seed=seed,
                              cache="results/locomotion/cache", quiet=True)
            with Evaluator(env_factory(cfg), 1) as ev:
                theta, _, _ = pretrained(cfg, ev, env.original_task(None), lambda *a: None)
            summary(f"theta*_1 of seed {seed} (pre-trained at v_g 0.2)",
                    [episode(env, nes.mlp_policy(theta, env), s) for s in range(10)])
    print("The paper's averages over 200 generations at v_g 0.38-0.42 imply a mean |v_x - v_g| of "
          "(1 - R/H)/2: FS -17.5 -> 0.59, CA 15.4 -> 0.42, IW-IES-Mix 21.8 -> 0.39.")
    return 0


def env_factory(cfg):
    from machinery.experiment import env_factory as make
    return make(cfg.case, cfg.horizon, cfg.goal_velocities)


if __name__ == "__main__":
    sys.exit(main())
