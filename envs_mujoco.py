"""MuJoCo locomotion at a goal velocity (paper Section IV-C, Fig. 8, Table VII).

Swimmer, Hopper and HalfCheetah must move along +x at a goal velocity v_g that changes
between environments.  The robots are Gymnasium's standard models, loaded from the
installed package and stepped with `mujoco` directly; observations, frame skips and
initial-state noise follow Gymnasium's v5 environments.  Reward per step:

    r = alive bonus - c |v_x - v_g| - w_ctrl ||a||^2,    v_x = (x_after - x_before) / dt

with x the root's x position (as Gymnasium), the alive bonus 1 for every robot (the
paper's text; the authors' HalfCheetah had none, but the paper's returns need one), and
c, w_ctrl from docs/paper-notes.md.  Hopper terminates when unhealthy (Gymnasium's rule).  The
behaviour of eq. (21) is the centre of mass's x offset from the start before each of the
H steps (so it starts at 0, like the navigation traces), padded with the last offset
after early termination.  As in Gymnasium, body positions (the centre of mass, and the
torso's in HalfCheetah's observation) come from MuJoCo's last forward pass, which runs at
the start of each physics substep: one substep behind qpos.  A simulation that goes
non-finite or raises a MuJoCo warning ends the episode with reward -inf (the worst
return) and a RuntimeWarning.
"""
import math
import os
import re
import warnings

import gymnasium
import mujoco
import numpy as np

import names


def model_path(xml):
    """The model file shipped inside the installed gymnasium package (never copied here)."""
    return os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets", xml)


def load_model(xml):
    """The compiled model.  HalfCheetah's file uses the `settotalmass` compiler attribute,
    which MuJoCo >= 3.3 warns about on every load; it is applied after compiling instead
    (mj_setTotalmass, then mj_setConst), which gives a bit-identical model."""
    with open(model_path(xml)) as fh:
        text = fh.read()
    total = re.search(r'\s*settotalmass="([^"]+)"', text)
    if total is None:
        return mujoco.MjModel.from_xml_string(text)
    model = mujoco.MjModel.from_xml_string(text.replace(total.group(0), ""))
    mujoco.mj_setTotalmass(model, float(total.group(1)))
    mujoco.mj_setConst(model, mujoco.MjData(model))
    return model


class Locomotion(gymnasium.Env):
    """A robot of Gymnasium's MuJoCo suite, rewarded for running at v_g along +x."""

    xml = frame_skip = None
    skip_qpos = 1              # leading qpos entries left out of the observation
    c = 1.0                    # weight of |v_x - v_g|
    ctrl_cost = 1e-2           # weight of ||a||^2
    alive_bonus = 1.0
    v_range = (0.0, 1.0)       # where v_g is drawn from ('uniform')
    # 'authors': M_1's v_g and the intervals new v_g come from in the authors' published
    # task files (saves/<robot>/tasks.npy of their repository), one interval picked at random
    authors_v = (0.5, ((0.0, 1.0),))
    # 'paper': the v_g of the ten runs the paper's Table VII averages, in their order: the
    # rows of the authors' task file that their aggregation script keeps (data_process.py,
    # data_stats(), first public commit 54c9e3b; docs/paper-notes.md); M_1 as 'authors'
    paper_v = (0.5,) * 10
    task_dim = 1

    def __init__(self, horizon=100, velocities="authors"):
        if velocities not in VELOCITIES:
            raise ValueError(f"velocities must be one of {VELOCITIES}, got {velocities!r}")
        self.horizon = horizon
        self.velocities = velocities
        self.model = load_model(self.xml)
        self.data = mujoco.MjData(self.model)
        self.dt = self.model.opt.timestep * self.frame_skip
        self.init_qpos, self.init_qvel = self.data.qpos.copy(), self.data.qvel.copy()
        self.root = 1          # the robot's root body; subtree_com[root] is its centre of mass
        # Views into MjData's fixed buffers, taken once: each `data.qpos`-style access
        # builds a new numpy view (about 0.3 us), and step() would make a dozen of them.
        d = self.data
        self.qpos, self.qvel, self.ctrl = d.qpos, d.qvel, d.ctrl
        self.com = d.subtree_com[self.root]             # (3,) the robot's centre of mass
        self.torso = getattr(d, getattr(self, "torso_field", "xipos"))[self.root]   # (3,) HalfCheetah's obs
        self._bad = [d.warning[w] for w in (mujoco.mjtWarning.mjWARN_BADCTRL,
                     mujoco.mjtWarning.mjWARN_BADQPOS,
                     mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC)]
        obs_dim = len(self._obs())
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (self.model.nu,), np.float64)
        self.v_goal = float(np.mean(self.v_range))
        self.reset(seed=0)

    # ------------------------------------------------------------ tasks
    def original_task(self, rng):
        """M_1's v_g: drawn like a new one ('uniform'), or the authors' ('authors', 'paper')."""
        if self.velocities in ("authors", "paper"):
            return np.array([self.authors_v[0]])
        return self.sample_task(rng)

    def paper_task(self, i):
        """The v_g of run i of the paper's Table VII (i mod 10): the set 'paper' takes no
        random numbers, run r's change k has paper_task(r + k - 1)."""
        return np.array([self.paper_v[i % len(self.paper_v)]])

    def sample_task(self, rng):
        """A new v_g: uniform in the robot's range ('uniform'), or uniform in one of the
        authors' intervals, each as likely ('authors'; also 'paper', whose runs take
        paper_task instead: this is the distribution its rows were drawn from, which the
        baselines pre-train over)."""
        if self.velocities in ("authors", "paper"):
            intervals = self.authors_v[1]
            return np.array([rng.uniform(*intervals[rng.integers(len(intervals))])])
        return np.array([rng.uniform(*self.v_range)])

    def set_task(self, task):
        task = np.asarray(task, dtype=float)
        if task.shape != (1,):
            raise ValueError(f"{type(self).__name__} task must have 1 number (v_g)")
        self.v_goal = float(task[0])

    def task_feature(self):
        return np.array([self.v_goal])

    # ------------------------------------------------------------ dynamics
    def _obs(self):
        return np.concatenate((self.qpos[self.skip_qpos:], self.qvel))

    def _noise(self):
        """Gymnasium v5's initial-state noise: (qpos noise, qvel noise)."""
        s = self.reset_noise
        return (self.np_random.uniform(-s, s, self.model.nq),
                self.np_random.uniform(-s, s, self.model.nv))

    def unhealthy(self):
        return False

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        mujoco.mj_resetData(self.model, self.data)
        dq, dv = self._noise()
        self.qpos[:] = self.init_qpos + dq
        self.qvel[:] = self.init_qvel + dv
        mujoco.mj_forward(self.model, self.data)
        self.t = 0
        self.x0 = float(self.com[0])
        self.trace = np.zeros(self.horizon)
        return self._obs(), {}

    def step(self, action):
        qpos, ctrl = self.qpos, self.ctrl
        self.trace[self.t] = self.com[0] - self.x0                    # before the step
        a = np.minimum(np.maximum(action, -1.0, out=ctrl), 1.0, out=ctrl)   # clip into ctrl,
        # as np.clip (NaN stays NaN) at a third of its cost
        x_before = qpos[0]
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        v_x = (qpos[0] - x_before) / self.dt
        self.t += 1
        obs = self._obs()
        b = self._bad                                  # MuJoCo's warnings: bad ctrl, qpos, qvel, qacc
        if not math.isfinite(v_x) or b[0].number or b[1].number or b[2].number or b[3].number:
            return self._blow_up(obs)                  # NaN or huge values
        reward = self.alive_bonus - self.c * abs(v_x - self.v_goal) - self.ctrl_cost * float(np.dot(a, a))
        terminated = self.unhealthy()
        truncated = self.t >= self.horizon and not terminated
        if terminated or truncated:
            self.trace[self.t:] = self.com[0] - self.x0
        return obs, reward, terminated, truncated, {"x_velocity": v_x}

    def _blow_up(self, obs):
        """End the episode with the worst return: NaN, inf or MuJoCo's bad-acceleration reset."""
        warnings.warn(f"{type(self).__name__}: the simulation became unstable; the episode "
                      "ends with the worst return", RuntimeWarning, stacklevel=3)
        self.trace[self.t:] = self.trace[self.t - 1]
        return np.nan_to_num(obs), -np.inf, True, False, {}

    def behaviour(self):
        """Eq. (21): (H,) centre-of-mass x offsets x^i - x^0 of the last episode, padded."""
        return self.trace.copy()


class Swimmer(Locomotion):
    xml, frame_skip, skip_qpos, reset_noise = "swimmer.xml", 4, 2, 0.1
    c, ctrl_cost, v_range = 2.0, 1e-4, (0.0, 0.5)
    authors_v = (0.2, ((0.38, 0.42),))
    paper_v = (0.38, 0.39, 0.41, 0.42, 0.38, 0.42, 0.39, 0.41, 0.42, 0.40)   # rows 0 1 3 4 5 9 11 13 14 17


class Hopper(Locomotion):
    xml, frame_skip, reset_noise = "hopper.xml", 4, 5e-3
    c, ctrl_cost, v_range = 2.0, 1e-2, (0.0, 1.0)
    authors_v = (0.5, ((0.10, 0.20), (0.80, 0.90)))
    paper_v = (0.80, 0.90, 0.80, 0.85, 0.80, 0.85, 0.90, 0.80, 0.85, 0.85)   # rows 20 25 26 27 29-33, 33 twice

    def _obs(self):
        qvel = np.minimum(np.maximum(self.qvel, -10.0), 10.0)    # np.clip's numbers, faster
        return np.concatenate((self.qpos[1:], qvel))

    def unhealthy(self):
        """Gymnasium's rule: z in (0.7, inf), angle in (-0.2, 0.2), |state[2:]| < 100
        (a NaN fails it).  Python floats: 12 numbers cost less than numpy calls on them."""
        q, v = self.qpos.tolist(), self.qvel.tolist()
        z, angle = q[1], q[2]
        return not (z > 0.7 and -0.2 < angle < 0.2 and all(abs(s) < 100 for s in q[2:] + v))


class HalfCheetah(Locomotion):
    xml, frame_skip, reset_noise = "half_cheetah.xml", 5, 0.1
    c, ctrl_cost, v_range = 1.0, 1e-2, (0.0, 2.0)
    authors_v = (0.5, ((0.1, 0.5), (0.8, 2.0)))
    paper_v = (1.4, 1.6, 1.8, 2.0, 1.4, 1.6, 2.0, 1.4, 1.6, 2.0)   # rows 6-9 16 17 19 26 27 29

    def __init__(self, horizon=100, velocities="authors", torso="xipos"):
        """torso: 'xipos', the torso's centre of mass (the paper's text), or 'xpos', its
        frame origin (what the authors' get_body_com returns), for the observation's end."""
        if torso not in ("xipos", "xpos"):
            raise ValueError(f"torso must be xipos or xpos, got {torso!r}")
        self.torso_field = torso
        super().__init__(horizon, velocities)

    def _obs(self):
        """The usual 17 numbers plus the torso's position (3): its centre of mass, as the
        paper's Fig. 8 (or its frame origin, torso='xpos')."""
        return np.concatenate((self.qpos[1:], self.qvel, self.torso))

    def _noise(self):
        s = self.reset_noise
        return (self.np_random.uniform(-s, s, self.model.nq),
                s * self.np_random.standard_normal(self.model.nv))


ROBOTS = dict(zip(names.ROBOTS, (Swimmer, Hopper, HalfCheetah)))      # names.py's order
VELOCITIES = ("uniform", "authors", "paper")


def register():
    """Gymnasium ids for the robots at a goal velocity: gymnasium.make("iwies/HopperVel-v0")
    is Hopper() (keywords: horizon, velocities); set_task([v_g]) sets the goal velocity."""
    for cls in ROBOTS.values():
        if f"iwies/{cls.__name__}Vel-v0" not in gymnasium.registry:
            gymnasium.register(f"iwies/{cls.__name__}Vel-v0", entry_point=f"{__name__}:{cls.__name__}")


register()


def make(robot, horizon=100, velocities="authors", **kw):
    """The robot's environment (kw: HalfCheetah's torso)."""
    if robot not in ROBOTS:
        raise ValueError(f"unknown robot {robot!r}; choose from {sorted(ROBOTS)}")
    return ROBOTS[robot](horizon, velocities, **kw)
