"""exercises/: every checker passes on the reference answers and fails on wrong ones."""
import os
import subprocess
import sys
import types

import numpy as np
import pymunk
import pytest

import weights
from exercises import check, lab, reference

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def answer(**changes):
    """The reference answer with some names replaced by wrong ones."""
    ns = types.SimpleNamespace(**{k: getattr(reference, k) for k in dir(reference) if not k.startswith("_")})
    ns.__dict__.update(changes)
    return ns


@pytest.mark.parametrize("n", sorted(check.CHECKS))
def test_reference_passes_every_checker(n):
    assert check.verdict(n, reference) == (True, f"exercise {n}: RIGHT: every check passed")


@pytest.mark.parametrize("n", sorted(check.CHECKS))
def test_untouched_stub_is_not_done(n):
    import importlib
    right, message = check.verdict(n, importlib.import_module(f"exercises.ex{n}"))
    assert not right and ("NOT DONE YET" in message or "fill in" in message), message


def naive_softmax(N, rho):
    z = np.exp(np.asarray(N) / rho)
    return len(z) * z / z.sum()


def fixed_seed_gradient(f, theta, sigma, m, rng):
    return reference.es_gradient(f, theta, sigma, m, np.random.default_rng(0))


class NoTop(reference.UWallNav):
    def _build(self, task):
        self.goal = self.goal_pos
        cx, cy = task
        for x in (cx - 0.3, cx + 0.26):
            self.space.add(pymunk.Poly.create_box_bb(self.space.static_body,
                                                     pymunk.BB(x, cy - 0.2, x + 0.04, cy + 0.2)))


class Box(reference.UWallNav):              # four sides: closed towards the start too
    def _build(self, task):
        super()._build(task)
        cx, cy = task
        self.space.add(pymunk.Poly.create_box_bb(self.space.static_body,
                                                 pymunk.BB(cx - 0.3, cy - 0.2, cx + 0.3, cy - 0.16)))


class NoLeft(reference.UWallNav):
    def _build(self, task):
        self.goal = self.goal_pos
        cx, cy = task
        for bb in ((cx + 0.26, cy - 0.2, cx + 0.3, cy + 0.2), (cx - 0.3, cy + 0.16, cx + 0.3, cy + 0.2)):
            self.space.add(pymunk.Poly.create_box_bb(self.space.static_body, pymunk.BB(*bb)))


class Fixed(reference.UWallNav):           # ignores the task: the wall never moves
    def _build(self, task):
        super()._build(np.zeros(2))


class WideSample(reference.UWallNav):
    def sample_task(self, rng):
        return rng.uniform(-0.5, 0.5, size=2)


WRONG = {
    1: [dict(nav_distance=weights.trace_l2_distance),                       # eq. (14)'s norm
        dict(nav_distance=lambda b, s: np.abs(np.asarray(b) - s).sum(-1).mean(-1)),   # L1
        dict(novelty_weights=lambda N, rho: naive_softmax(N, rho) / len(N)),  # no factor m
        dict(novelty_weights=naive_softmax),                                 # overflows
        dict(novelty_weights=lambda N, rho: weights.softmax_weights(-np.asarray(N), rho))],
    2: [dict(ess=lambda w: np.sum(np.square(w)) / np.sum(w) ** 2),
        dict(ess=lambda w: float(len(w))),
        dict(rho_for_ess=lambda N, target: 1.0),
        dict(rho_for_ess=lambda N, target: reference.rho_for_ess(N, target) * 1.5)],
    3: [dict(es_gradient=lambda f, th, s, m, rng: reference.es_gradient(f, th, s, m, rng) * s),
        dict(es_gradient=lambda f, th, s, m, rng: reference.es_gradient(f, th, s, m, rng) / 2),
        dict(es_gradient=lambda f, th, s, m, rng: reference.es_gradient(
            f, th, s, m, np.random.default_rng(int(np.random.default_rng().integers(1 << 30))))),
        dict(es_gradient=fixed_seed_gradient),
        dict(smoothed_gradient_cubic=lambda th, s: 3 * th ** 2),          # f'(theta): no smoothing
        dict(smoothed_gradient_cubic=lambda th, s: 3 * th ** 2 + s ** 2)],
    4: [dict(LARGEST=dict(novelty=2, quality=0, literal=2, product=1)),
        dict(LARGEST=dict(novelty=2, quality=0, literal=0, product=2)),
        dict(LARGEST=dict(novelty=2, quality=0, literal=0)),
        dict(RAISING_W=dict(raw_return="towards", rank_utility="towards")),
        dict(RAISING_W=dict(raw_return="away", rank_utility=None))],
    5: [dict(final_position_distance=lambda b, s: weights.nav_distance(b, s)),
        dict(final_position_distance=lambda b, s: np.hypot(*(np.moveaxis(np.asarray(b)[..., 0, :] - s[0], -1, 0)))),
        dict(final_position_distance=lambda b, s: np.abs(np.asarray(b)[..., -1, :] - s[-1]).sum(-1))],
    6: [dict(switch_off=lambda fn, k: fn),
        dict(switch_off=lambda fn, k: lambda g, f, b: fn(g, f, b) if g <= k else np.ones(len(f))),
        dict(switch_off=lambda fn, k: lambda g, f, b: fn(g, f, b) if g < k else np.zeros(len(f))),
        dict(switch_off=lambda fn, k: lambda g, f, b: fn(g, f, b) if g >= k else np.ones(len(f)))],
    7: [dict(UWallNav=NoTop), dict(UWallNav=Box), dict(UWallNav=NoLeft), dict(UWallNav=Fixed),
        dict(UWallNav=WideSample)],
}


@pytest.mark.parametrize("n, i", [(n, i) for n, ws in WRONG.items() for i in range(len(ws))])
def test_wrong_answers_fail_with_a_message(n, i):
    right, message = check.verdict(n, answer(**WRONG[n][i]))
    assert not right and message.startswith(f"exercise {n}: WRONG: "), message
    assert len(message) > len(f"exercise {n}: WRONG: ") + 20            # says what was tested


def test_command_line_exit_status():
    p = subprocess.run([sys.executable, "-m", "exercises.check", "all", "--reference"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.count(": RIGHT:") == len(check.CHECKS), p.stdout + p.stderr
    p = subprocess.run([sys.executable, "-m", "exercises.check", "5"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1 and "NOT DONE YET" in p.stdout


def test_labs_run_with_a_tiny_budget(tmp_path, capsys):
    tiny = ["--reference", "--pretrain-generations", "2", "--generations", "3", "--horizon", "15",
            "--pop", "4", "--out", str(tmp_path), "--save", str(tmp_path / "maps")]
    assert lab.main(["final-position", *tiny]) == 0
    assert lab.main(["switch-off", *tiny, "--ks", "0", "3", "--seeds", "0"]) == 0
    assert lab.main(["uwall", *tiny, "--metrics", "ca", "n"]) == 0
    out = capsys.readouterr().out
    assert out.count("average return") == 2 + 2 + 2 and "k =     3" in out
    assert sorted(os.listdir(tmp_path / "maps")) == [
        "case2_map_ca_uwall_seed0.png", "case2_map_n_final_seed0.png", "case2_map_n_seed0.png",
        "case2_map_n_uwall_seed0.png"]
