"""The checker of exercise 7, the U-shaped wall (UWallNav): check_7, and check_wall, the
wall's geometry probed through env.blocked only.  CHECKS in exercises/checks.py collects
it with the others."""
import numpy as np
import pymunk

import envs_nav
from exercises.checks_common import Wrong, expect, fmt, streams


# ---------------------------------------------------------------- 7: the U-shaped wall
BAND = 0.05          # each piece of wall lies within BAND of its side of the rectangle
MARGIN = 0.005       # test points keep this far from the band's edges: no test lands on a face


def walk(env, actions, start=None):
    """Reset, optionally teleport to `start`, take the actions; (final position, reached goal)."""
    env.reset(seed=0)
    if start is not None:
        env.x, env.y = start
    for a in actions:
        _, _, terminated, _, _ = env.step(np.array(a, dtype=float))
        if terminated:
            return np.array([env.x, env.y]), True
    return np.array([env.x, env.y]), False


def free(env, p, q):
    return not env.blocked(float(p[0]), float(p[1]), float(q[0]), float(q[1]))


def first_contact(env, p, q):
    """The first point of the move p -> q that a wall stops (bisection on env.blocked), or None."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    if free(env, p, q):
        return None
    lo, hi = 0.0, 1.0
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        if free(env, p, p + mid * (q - p)):
            lo = mid
        else:
            hi = mid
    return p + hi * (q - p)


def escape(env, x0, x1, y0, y1):
    """A move from inside the U to beyond BAND of its left, top or right side that nothing
    stops, as (p, q, where), or None.  Rays from 9 points inside: left, up and right
    first, then every half degree."""
    out = BAND + MARGIN
    left, right, top, floor = x0 - out, x1 + out, y1 + out, y0 + 0.04
    fan = np.arange(-30.0, 210.001, 0.5)
    angles = np.radians(np.r_[180.0, 90.0, 0.0, fan[(fan != 180) & (fan != 90) & (fan != 0)]])
    dx, dy = np.cos(angles), np.sin(angles)
    inner = BAND + 0.01
    starts = [(px, py) for px in (x0 + inner, 0.5 * (x0 + x1), x1 - inner)
              for py in (y0 + inner, 0.5 * (y0 + y1), y1 - inner)]
    for i in range(len(angles)):
        for px, py in starts:
            t = min((left - px) / dx[i] if dx[i] < -1e-12 else np.inf,
                    (right - px) / dx[i] if dx[i] > 1e-12 else np.inf,
                    (top - py) / dy[i] if dy[i] > 1e-12 else np.inf,
                    (floor - py) / dy[i] if dy[i] < -1e-12 else np.inf)
            qx, qy = px + t * dx[i], py + t * dy[i]
            if qy <= floor + 1e-9 or not free(env, (px, py), (qx, qy)):
                continue                          # leaves through the open side, or stopped
            if qx <= left + 1e-9 and qy < y1 - BAND:
                where = "left side"
            elif qx >= right - 1e-9 and qy < y1 - BAND:
                where = "right side"
            elif x0 + BAND < qx < x1 - BAND:
                where = "top side"
            else:
                where = "top corner"
            return (px, py), (qx, qy), where
    return None


def further(env, p, q):
    """Whether a wall stops the move p -> q continued by 0.3 (inside the arena)."""
    p, q = np.asarray(p, dtype=float), np.asarray(q, dtype=float)
    r = np.clip(q + 0.3 * (q - p) / np.linalg.norm(q - p), -0.999, 0.999)
    return not free(env, q, r)


def check_wall(env, cx, cy):
    """The geometry of the U at centre (cx, cy), through env.blocked only."""
    x0, x1, y0, y1 = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
    at = f"with the U at ({cx:.3f}, {cy:.3f})"
    p2 = lambda p: f"({p[0]:.3f}, {p[1]:.3f})"
    inner, out = BAND + MARGIN, BAND + MARGIN
    for y in (y0 + inner + 0.005, cy, y1 - inner - 0.005):
        p, q = (x0 + inner, y), (x1 - inner, y)
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} inside the U is blocked: nothing "
               f"lies inside the rectangle further than {BAND} from its sides")
    for x in (x0 + inner + 0.005, cx, x1 - inner - 0.005):
        p, q = (x, y0 - 0.1), (x, y1 - inner)
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} into the U from below is blocked: "
               "the side facing the start is open")
    corners = [(x0 - out, y0 - 0.1), (x0 - out, y1 + out), (x1 + out, y1 + out), (x1 + out, y0 - 0.1)]
    for p, q in zip(corners, corners[1:]):
        expect(free(env, p, q), f"{at} the move {p2(p)} -> {p2(q)} round the outside, just beyond "
               f"{BAND} of the rectangle's sides, is blocked: the wall lies within {BAND} of them")
    leak = escape(env, x0, x1, y0, y1)
    if leak is not None:
        p, q, where = leak
        if further(env, p, q):
            raise Wrong(f"{at} nothing stops the move {p2(p)} -> {p2(q)} within {BAND} beyond the "
                        f"rectangle's {where}, only further out: the wall lies within {BAND} of the sides")
        raise Wrong(f"{at} the move {p2(p)} -> {p2(q)} gets out of the U through its {where}: the "
                    "three sides are closed, corners included")
    heights, across = (y0 + 0.06, cy, y1 - 0.06), (x0 + 0.07, cx, x1 - 0.07)
    probes = [("left", 0, x0, [((cx, y), (x0 - out, y)) for y in heights]),
              ("right", 0, x1, [((cx, y), (x1 + out, y)) for y in heights]),
              ("top", 1, y1, [((x, cy), (x, y1 + out)) for x in across])]
    for side, axis, line, segments in probes:
        for inside, outside in segments:
            a, b = first_contact(env, inside, outside), first_contact(env, outside, inside)
            expect(a is not None and b is not None, f"{at} nothing stops the move "
                   f"{p2(inside)} -> {p2(outside)} through the {side} side")
            lo, hi = sorted((a[axis], b[axis]))              # the piece's two faces
            xy, along = "xy"[axis], "height y" if axis == 0 else "x"
            expect(abs(lo - line) <= BAND + 1e-6 and abs(hi - line) <= BAND + 1e-6 and hi - lo <= BAND + 1e-6,
                   f"{at} the {side} piece at {along} = {inside[1 - axis]:.3f} runs from {xy} = {lo:.3f} "
                   f"to {hi:.3f}; the rectangle's {side} side is at {xy} = {line:.3f}: each piece lies "
                   f"within {BAND} of its side and is at most {BAND} thick")


def check_7(ans, seed=0, record=None):
    import warnings
    from gymnasium.utils.env_checker import check_env
    expect(isinstance(ans.UWallNav, type) and issubclass(ans.UWallNav, envs_nav.NavEnv),
           "UWallNav should subclass envs_nav.NavEnv")
    env = ans.UWallNav(100)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env, skip_render_check=True)
    expect(np.allclose(env.start, [0, -0.5]) and np.allclose(env.goal, [0, 0.5]),
           "start should be (0, -0.5) and goal (0, 0.5), as in Case II")
    rng = streams(seed, 7)
    tasks = np.array([env.sample_task(rng) for _ in range(200)], dtype=float)
    expect(tasks.shape == (200, 2) and np.all(np.abs(tasks) <= 0.1 + 1e-12),
           "sample_task should give centres (cx, cy) within +-0.1 of the origin")
    expect(np.all(tasks.min(axis=0) < -0.08) and np.all(tasks.max(axis=0) > 0.08)
           and np.all(np.abs(tasks.mean(axis=0)) < 0.025),
           f"200 centres from sample_task span {fmt(tasks.min(axis=0))} to {fmt(tasks.max(axis=0))} "
           f"with mean {fmt(tasks.mean(axis=0))}: draw them uniformly within +-0.1 of the origin")
    one = [env.sample_task(np.random.default_rng(s)) for s in (1, 1, 2)]
    expect(np.array_equal(one[0], one[1]) and not np.array_equal(one[0], one[2]),
           "sample_task should draw its centre from rng")
    original = np.asarray(env.original_task(np.random.default_rng(0)), dtype=float)
    expect(original.shape == (2,) and np.allclose(original, [0.6, 0.6]),
           f"original_task gave {original}: the original environment has the U at (0.6, 0.6)")
    up = [(0.0, 0.1)] * 30
    env.set_task(original)
    expect(len(env.space.shapes) > 0 and all(s.body.body_type == pymunk.Body.STATIC
                                             for s in env.space.shapes),
           "the wall should be pymunk static shapes in self.space (as envs_nav.ObstacleNav's square)")
    expect(walk(env, up)[1], "in the original environment the straight path to the goal should be free")
    new = [(0.0, 0.0), (0.1, 0.1), (-0.1, -0.1), (0.1, -0.1), (-0.1, 0.1), *tasks[:2]]
    for cx, cy in new:
        env.set_task(np.array([cx, cy]))
        check_wall(env, cx, cy)
        at = f"with the U at ({cx:.3f}, {cy:.3f})"
        end, reached = walk(env, up)
        expect(not reached and cy + 0.2 - BAND - 0.1 - 1e-9 <= end[1] <= cy + 0.2 + BAND + 1e-9,
               f"{at} the straight path up from the start should enter the U and stop within a "
               f"step of its closed side; it ended at {np.round(end, 3)}")
        detour = [(-0.1, 0)] * 5 + [(0, 0.1)] * 10 + [(0.1, 0)] * 5
        expect(walk(env, detour)[1], f"{at} going round the outside of the wall should reach the goal")
    env.set_task(original)
    check_wall(env, *original)
