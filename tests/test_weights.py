"""weights.py: eqs. (14)-(18), (20) and the temperature, against hand-computed values."""
import math

import numpy as np
import pytest

import weights as W


def test_softmax_weights_hand_computed():
    # scores 0, 1, 2 at rho = 1: exp = 1, e, e^2, scaled to sum m = 3
    e = math.e
    expected = 3 * np.array([1, e, e * e]) / (1 + e + e * e)
    np.testing.assert_allclose(W.softmax_weights([0.0, 1.0, 2.0], 1.0), expected, rtol=1e-12)
    # rho = 2 halves the scores
    expected = 3 * np.array([1, e ** 0.5, e]) / (1 + e ** 0.5 + e)
    np.testing.assert_allclose(W.novelty_weights([0.0, 1.0, 2.0], 2.0), expected, rtol=1e-12)
    np.testing.assert_allclose(W.quality_weights([-2.0, -1.0, 0.0], 2.0), expected, rtol=1e-12)


@pytest.mark.parametrize("rho", [1e-300, 5e-324, 1e-6, 0.01, 1.0, 1e6, 1e300, math.inf])
@pytest.mark.parametrize("scores", [[1e6, -1e6, 0.0, 3.0], [-1e6] * 4, [1.7e308, -1.7e308, 0, 1],
                                    [-80.0, -79.9, -12.0, -12.0]])
def test_weights_finite_and_sum_to_m(scores, rho):
    for w in (W.softmax_weights(scores, rho), W.mixing_weights(scores, scores, rho),
              W.product_mixing_weights(scores, scores[::-1], rho, rho)):
        assert np.all(np.isfinite(w)) and np.all(w >= 0)
        assert w.sum() == pytest.approx(len(scores), rel=1e-12)


def test_weights_tend_to_uniform_as_rho_grows():
    scores = np.array([-50.0, -20.0, -5.0, -80.0])
    gaps = [np.abs(W.softmax_weights(scores, rho) - 1).max() for rho in (1, 10, 100, 1e4, 1e8)]
    assert all(a > b for a, b in zip(gaps, gaps[1:]))
    assert gaps[-1] < 1e-6
    np.testing.assert_array_equal(W.softmax_weights(scores, math.inf), np.ones(4))


def test_nav_distance_on_hand_made_traces():
    b_star = np.zeros((3, 2))
    b = np.array([[[3.0, 4.0], [0.0, 0.0], [0.0, 1.0]],      # distances 5, 0, 1 -> mean 2
                  [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]])     # identical -> 0
    np.testing.assert_allclose(W.novelty(b, b_star), [2.0, 0.0])
    # symmetric, and a shifted copy is exactly the shift away
    shift = np.array([0.6, 0.8])
    assert W.nav_distance(b_star + shift, b_star) == pytest.approx(1.0)


def test_quality_is_the_return_and_nan_counts_as_worst():
    np.testing.assert_array_equal(W.quality([-3.0, -1.0]), [-3.0, -1.0])
    np.testing.assert_array_equal(W.quality([-3.0, np.nan, -1.0, np.inf]), [-3.0, -3.0, -1.0, -3.0])


def test_mixing_rules():
    N, Qu = np.array([0.1, 0.5, 0.9]), np.array([-30.0, -40.0, -50.0])
    # literal eq. (18): exp(N * Qu / rho)
    z = np.exp(N * Qu / 10.0)
    np.testing.assert_allclose(W.mixing_weights(N, Qu, 10.0), 3 * z / z.sum(), rtol=1e-12)
    # the authors' product: exp(N / rho_n + Qu / rho_q)
    z = np.exp(N / 0.1 + Qu / 2.0)
    np.testing.assert_allclose(W.product_mixing_weights(N, Qu, 0.1, 2.0), 3 * z / z.sum(), rtol=1e-12)
    # the negative-return trap: literal (18) favours the least novel instance at equal returns
    w = W.mixing_weights(N, np.full(3, -40.0), 1.0)
    assert w[0] > w[1] > w[2]


def test_temperature_schedules():
    assert W.rho_paper(0, 2.0, 0.5) == 2.0 and W.rho_paper(10, 2.0, 0.5) == 7.0
    # 1/rho falls linearly: half way through the window, 1/rho is half its start value
    assert W.rho_authors(0, 0.1, 100) == pytest.approx(0.1)
    assert 1 / W.rho_authors(50, 0.1, 100) == pytest.approx(5.0)
    assert W.rho_authors(100, 0.1, 100) == math.inf and W.rho_authors(150, 0.1, 100) == math.inf
    assert W.temperature(50, 0.1, "authors", 100, 0.0) == W.rho_authors(50, 0.1, 100)
    with pytest.raises(ValueError):
        W.temperature(0, 1.0, "other", 1, 1)


class Cfg:
    rho_n, rho_q, schedule, mixing = 0.1, 2.0, "authors", "product"
    decay_n, decay_q, delta_rho_n, delta_rho_q = 1 / 3, 1.0, 0.0, 0.0   # of 30 generations
    generations = 30


def test_weight_fn_per_metric():
    b_star = np.zeros((4, 2))
    b = np.stack([np.full((4, 2), x) for x in (0.0, 0.1, 0.2, 0.3)])   # novelty 0, .14, .28, .42
    f = np.array([-10.0, -20.0, -30.0, -40.0])
    assert W.make_weight_fn("ca", b_star, Cfg) is None and W.make_weight_fn("fs", b_star, Cfg) is None
    wn = W.make_weight_fn("n", b_star, Cfg)(0, f, b)
    wq = W.make_weight_fn("qu", b_star, Cfg)(0, f, b)
    assert np.all(np.diff(wn) > 0) and np.all(np.diff(wq) < 0)          # novel / good favoured
    np.testing.assert_allclose(W.make_weight_fn("n", b_star, Cfg)(10, f, b), np.ones(4))
    wm = W.make_weight_fn("mix", b_star, Cfg)(0, f, b)
    np.testing.assert_allclose(wm, W.product_mixing_weights(W.novelty(b, b_star), f, 0.1, 2.0))


def test_trace_l2_distance_is_eq_14_read_literally():
    b_star = np.zeros((4, 2))
    b = np.array([[[3.0, 4.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]])
    np.testing.assert_allclose(W.trace_l2_distance(b, b_star), [5.0])     # sqrt(9 + 16)
    np.testing.assert_allclose(W.nav_distance(b, b_star), [5.0 / 4])      # eq. (20): mean
    Cfg.distance = "l2"
    try:
        w = W.make_weight_fn("n", b_star, Cfg)(0, np.zeros(2), np.stack([b[0], b_star]))
    finally:
        del Cfg.distance
    np.testing.assert_allclose(w, W.novelty_weights([5.0, 0.0], Cfg.rho_n))


def test_locomotion_distance_eq_22_and_l2_on_offsets():
    b_star = np.array([0.0, 0.1, 0.3, 0.6])
    b = np.array([[0.0, 0.2, 0.1, 0.6], [0.0, 0.1, 0.3, 0.6]])
    np.testing.assert_allclose(W.loco_distance(b, b_star), [(0.1 + 0.2) / 4, 0.0])
    np.testing.assert_allclose(W.trace_l2_distance(b, b_star), [np.sqrt(0.01 + 0.04), 0.0])
    assert W.distance_fn("mean", b_star) is W.loco_distance
    assert W.distance_fn("mean", np.zeros((4, 2))) is W.nav_distance
