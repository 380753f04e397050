"""The checker of exercise 7, the U-shaped wall (UWallNav): its tasks, tested for
uniformity jointly and per coordinate, and its geometry, probed through env.blocked
where the answer runs (exercises.checker.probes) and judged here."""
import numpy as np

from exercises.checker import stats
from exercises.checker.common import Wrong, expect, floats, fmt, own, streams

BAND = 0.05          # each piece of wall lies within BAND of its side of the rectangle
MARGIN = 0.005       # test points keep this far from the band's edges: no test lands on a face
OUT = BAND + MARGIN
SAMPLES = 2000       # centres drawn for the goodness-of-fit tests
STEP = 1.0           # degrees between two rays from a point inside the U
UP = [(0.0, 0.1)] * 30
DETOUR = [(-0.1, 0.0)] * 5 + [(0.0, 0.1)] * 10 + [(0.1, 0.0)] * 5


def p2(p):
    return f"({p[0]:.3f}, {p[1]:.3f})"


def rays(x0, x1, y0, y1):
    """The moves from 9 points inside the U to beyond BAND of its left, top or right side
    (left, up and right first, then every STEP degrees), as (p, q, where)."""
    left, right, top, floor = x0 - OUT, x1 + OUT, y1 + OUT, y0 + 0.04
    fan = np.arange(-30.0, 210.001, STEP)
    angles = np.radians(np.r_[180.0, 90.0, 0.0, fan[(fan != 180) & (fan != 90) & (fan != 0)]])
    inner = BAND + 0.01
    starts = [(px, py) for px in (x0 + inner, 0.5 * (x0 + x1), x1 - inner)
              for py in (y0 + inner, 0.5 * (y0 + y1), y1 - inner)]
    out = []
    for a in angles:
        dx, dy = np.cos(a), np.sin(a)
        for px, py in starts:
            t = min((left - px) / dx if dx < -1e-12 else np.inf, (right - px) / dx if dx > 1e-12 else np.inf,
                    (top - py) / dy if dy > 1e-12 else np.inf, (floor - py) / dy if dy < -1e-12 else np.inf)
            qx, qy = px + t * dx, py + t * dy
            if qy <= floor + 1e-9:
                continue                          # leaves through the open side
            if qx <= left + 1e-9 and qy < y1 - BAND:
                where = "left side"
            elif qx >= right - 1e-9 and qy < y1 - BAND:
                where = "right side"
            elif x0 + BAND < qx < x1 - BAND:
                where = "top side"
            else:
                where = "top corner"
            out.append(((px, py), (qx, qy), where))
    return out


def check_wall(ans, cx, cy):
    """The geometry of the U at centre (cx, cy), through env.blocked only."""
    x0, x1, y0, y1 = cx - 0.3, cx + 0.3, cy - 0.2, cy + 0.2
    at = f"with the U at ({cx:.3f}, {cy:.3f})"
    inner = BAND + MARGIN
    free = [((x0 + inner, y), (x1 - inner, y), f"inside the U is blocked: nothing lies inside the rectangle "
             f"further than {BAND} from its sides") for y in (y0 + inner + 0.005, cy, y1 - inner - 0.005)]
    free += [((x, y0 - 0.1), (x, y1 - inner), "into the U from below is blocked: the side facing the start "
              "is open") for x in (x0 + inner + 0.005, cx, x1 - inner - 0.005)]
    corners = [(x0 - OUT, y0 - 0.1), (x0 - OUT, y1 + OUT), (x1 + OUT, y1 + OUT), (x1 + OUT, y0 - 0.1)]
    free += [(p, q, f"round the outside, just beyond {BAND} of the rectangle's sides, is blocked: the wall "
              f"lies within {BAND} of them") for p, q in zip(corners, corners[1:])]
    leaks = rays(x0, x1, y0, y1)
    heights, across = (y0 + 0.06, cy, y1 - 0.06), (x0 + 0.07, cx, x1 - 0.07)
    probes = [("left", 0, x0, [((cx, y), (x0 - OUT, y)) for y in heights]),
              ("right", 0, x1, [((cx, y), (x1 + OUT, y)) for y in heights]),
              ("top", 1, y1, [((x, cy), (x, y1 + OUT)) for x in across])]
    segments = [(side, axis, line, a, b) for side, axis, line, pairs in probes for a, b in pairs]
    moves = [(*p, *q) for p, q, _ in free] + [(*p, *q) for p, q, _ in leaks]
    contacts = [(*a, *b) for *_, a, b in segments] + [(*b, *a) for *_, a, b in segments]
    got = ans.ask("wall_probe", task=[float(cx), float(cy)], moves=np.array(moves, dtype=float),
                  contacts=np.array(contacts, dtype=float))
    blocked, hits = np.asarray(got["blocked"], dtype=bool), floats(got["contacts"])
    expect(blocked.shape == (len(moves),) and hits is not None and hits.shape == (len(contacts), 2),
           "env.blocked gave something that is not one answer per move")
    for (p, q, why), b in zip(free, blocked):
        expect(not b, f"{at} the move {p2(p)} -> {p2(q)} {why}")
    for (p, q, where), b in zip(leaks, blocked[len(free):]):
        if b:
            continue
        r = np.clip(np.array(q) + 0.3 * (np.array(q) - p) / np.linalg.norm(np.subtract(q, p)), -0.999, 0.999)
        further = ans.ask("wall_probe", task=[float(cx), float(cy)], moves=np.array([(*q, *r)], dtype=float),
                          contacts=np.zeros((0, 4)))
        if bool(np.asarray(further["blocked"])[0]):
            raise Wrong(f"{at} nothing stops the move {p2(p)} -> {p2(q)} within {BAND} beyond the "
                        f"rectangle's {where}, only further out: the wall lies within {BAND} of the sides")
        raise Wrong(f"{at} the move {p2(p)} -> {p2(q)} gets out of the U through its {where}: the three "
                    "sides are closed, corners included")
    n = len(segments)
    for (side, axis, line, inside, outside), a, b in zip(segments, hits[:n], hits[n:]):
        expect(np.all(np.isfinite(a)) and np.all(np.isfinite(b)), f"{at} nothing stops the move "
               f"{p2(inside)} -> {p2(outside)} through the {side} side")
        lo, hi = sorted((a[axis], b[axis]))              # the piece's two faces
        xy, along = "xy"[axis], "height y" if axis == 0 else "x"
        expect(abs(lo - line) <= BAND + 1e-6 and abs(hi - line) <= BAND + 1e-6 and hi - lo <= BAND + 1e-6,
               f"{at} the {side} piece at {along} = {inside[1 - axis]:.3f} runs from {xy} = {lo:.3f} to "
               f"{hi:.3f}; the rectangle's {side} side is at {xy} = {line:.3f}: each piece lies within "
               f"{BAND} of its side and is at most {BAND} thick")


def walk(ans, task, actions):
    got = ans.ask("wall_walk", task=[float(t) for t in task], actions=np.array(actions, dtype=float))
    return floats(got["end"]), bool(got["reached"])


def check_tasks(ans, seed):
    tasks = floats(ans.ask("wall_tasks", n=SAMPLES, seed=[seed, 7]))
    expect(tasks is not None and tasks.shape == (SAMPLES, 2), "sample_task should give a centre (cx, cy), "
           "two numbers")
    expect(np.all(np.abs(tasks) <= 0.1 + 1e-12), f"sample_task gave centres from {fmt(tasks.min(axis=0))} "
           f"to {fmt(tasks.max(axis=0))}: draw them within +-0.1 of the origin")
    problem = stats.uniform_square(tasks, -0.1, 0.1)
    expect(problem is None, f"{SAMPLES} centres from sample_task: {problem}; draw (cx, cy) uniformly within "
           "+-0.1 of the origin")
    one = [floats(t) for t in ans.ask("wall_repeat")]
    expect(np.array_equal(one[0], one[1]) and not np.array_equal(one[0], one[2]),
           "sample_task should draw its centre from rng")
    return tasks


def check_7(ans, seed=0, record=None):
    own(ans, ["UWallNav"])
    info = ans.ask("wall_new", horizon=100)
    expect(info["navenv"], "UWallNav should subclass envs_nav.NavEnv")
    ans.ask("wall_check_env")
    start, goal = floats(info["start"]), floats(info["goal"])
    expect(start is not None and goal is not None and np.allclose(start, [0, -0.5]) and np.allclose(goal, [0, 0.5]),
           "start should be (0, -0.5) and goal (0, 0.5), as in Case II")
    tasks = check_tasks(ans, seed)
    original = floats(ans.ask("wall_original"))
    expect(original is not None and original.shape == (2,) and np.allclose(original, [0.6, 0.6]),
           f"original_task gave {original}: the original environment has the U at (0.6, 0.6)")
    built = ans.ask("wall_set", task=list(original))
    expect(built["shapes"] > 0 and built["static"], "the wall should be pymunk static shapes in self.space "
           "(as envs_nav.ObstacleNav's square)")
    expect(walk(ans, original, UP)[1], "in the original environment the straight path to the goal should be free")
    rng = streams(seed, 77)
    new = [(0.0, 0.0), (0.1, 0.1), (-0.1, -0.1), *tasks[rng.integers(0, SAMPLES, 2)]]
    for cx, cy in new:
        check_wall(ans, cx, cy)
        at = f"with the U at ({cx:.3f}, {cy:.3f})"
        end, reached = walk(ans, (cx, cy), UP)
        expect(not reached and cy + 0.2 - BAND - 0.1 - 1e-9 <= end[1] <= cy + 0.2 + BAND + 1e-9,
               f"{at} the straight path up from the start should enter the U and stop within a "
               f"step of its closed side; it ended at {np.round(end, 3)}")
        expect(walk(ans, (cx, cy), DETOUR)[1], f"{at} going round the outside of the wall should reach the goal")
    check_wall(ans, *original)
