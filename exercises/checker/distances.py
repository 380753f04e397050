"""The checkers of exercises 1 (nav_distance, novelty_weights: eqs. (14), (15), (20)) and
5 (final_position_distance), judged here on what the answer's functions gave."""
import numpy as np

from exercises.checker.common import Wrong, calls, close, expect, floats, fmt, m_softmax, own, streams, value


def _distances(ans, name, cases, want_fn, mistakes):
    """Check name(b, b_star) on cases [(b, b_star, what)], against want_fn(b, b_star); for
    the first case, `mistakes` {value: what it is} names the usual wrong values."""
    results = calls(ans, name, [(b, s) for b, s, _ in cases], trace=True)
    for i, ((b, s, what), result) in enumerate(zip(cases, results)):
        lead = np.ndim(b) - 2
        got = value(result, f"on {what}" + (": b has any number of leading axes, (..., H, 2)" if lead > 1 else ""),
                    name)
        d, want = floats(got), want_fn(b, s)
        expect(d is not None, f"{name} on {what} returned {got!r}, not numbers")
        if d.shape != want.shape:
            if d.shape == np.shape(b)[:-1]:
                raise Wrong(f"{name} on {what} gave one number per step, shape {d.shape}: eq. (20) "
                            f"averages the per-step distances over the H steps, giving shape {want.shape}")
            raise Wrong(f"{name} on {what} gave shape {d.shape}, not {want.shape}: one distance per "
                        "trace, whatever the leading axes of b (..., H, 2)")
        if i == 0:
            for wrong, why in mistakes.items():
                if close(d, wrong) and not close(d, want):
                    raise Wrong(f"{name} on {what} gave {fmt(d)}, not {fmt(want)}: {why}")
        expect(close(d, want), f"{name} on {what} gave {fmt(d, 4)}; expected {fmt(want, 4)}")


# ---------------------------------------------------------------- 1: eqs. (14), (15), (20)
def per_step_mean(b, b_star):
    gap = np.asarray(b, dtype=float) - b_star
    return np.sqrt(gap[..., 0] ** 2 + gap[..., 1] ** 2).mean(axis=-1)


NAV_MISTAKES = {10.0: "that is sqrt(H) = 2 times eq. (20): the norm of the whole trace difference "
                "(eq. (14) read literally), where eq. (20) averages the per-step distances",
                20.0: "the per-step distances summed; eq. (20) averages them over the H steps",
                25.0: "the squared distance; eq. (20) takes the Euclidean distance (the square root)",
                100.0: "squared distances summed; eq. (20) averages the Euclidean per-step distances",
                7.0: "|dx| + |dy|; eq. (20) takes the Euclidean distance per step",
                3.5: "|dx| and |dy| averaged; eq. (20) takes the Euclidean distance of (dx, dy) per step",
                12.5: "the squared coordinates averaged; eq. (20) takes the Euclidean distance per step"}


def check_nav_distance(ans, seed):
    rng = streams(seed, 1)
    zero, one = np.zeros((4, 2)), np.zeros((4, 2))
    one[2] = 0.0, 2.0
    star = rng.normal(size=(6, 2))
    cases = [(np.tile([3.0, 4.0], (4, 1)), zero, "a trace 3 right and 4 up of b* at every step (H = 4)"),
             (one, zero, "a trace 2 away from b* at one step of 4"),
             (rng.normal(size=(5, 6, 2)), star, "m = 5 traces (5, 6, 2) against b* (6, 2)"),
             (rng.normal(size=(2, 3, 6, 2)), star, "traces of shape (2, 3, 6, 2) against b* (6, 2)"),
             (rng.normal(size=(1, 6, 2)), star, "one trace in a batch, (1, 6, 2)")]
    _distances(ans, "nav_distance", cases, per_step_mean, NAV_MISTAKES)


def check_novelty_weights(ans, seed):
    rng = streams(seed, 11)
    N = rng.uniform(0, 1, size=16)
    far = 100.0 + rng.uniform(0, 0.5, size=8)
    cases = [(np.array([0.0, np.log(3.0)]), 1.0), (N, 0.1), (N + 7.0, 0.1), (5.0 * N, 0.1), (N, 1e9),
             (np.array([0.0, 50.0]), 1e-3), (np.array([8.0, 9.0]), 0.01), (np.array([0.0, 1e300]), 1e-10),
             (N, 1e-10), (np.array([0.3]), 0.5), (far, 0.01)]
    results = calls(ans, "novelty_weights", cases, trace=True)
    got = []
    for (n, rho), result in zip(cases, results):
        w = floats(value(result, f"on N = {fmt(n)}, rho = {rho:g}", "novelty_weights"))
        expect(w is not None and w.shape == n.shape, f"novelty_weights(N, rho) for {len(n)} novelties should "
               f"give {len(n)} weights, shape ({len(n)},); got {'no numbers' if w is None else 'shape ' + str(w.shape)}")
        got.append(w)
    w0, w = got[0], got[1]
    with np.errstate(all="ignore"):
        want = m_softmax(N / 0.1)
        expect(not close(w0, [1.5, 0.5]), f"novelty_weights([0, ln 3], rho=1) gave {fmt(w0)}: the more "
               "novel instance should get the larger weight")
        expect(not (close(np.sum(w0), 1.0) and close(np.sum(w), 1.0)), f"novelty_weights([0, ln 3], rho=1) "
               f"gave {fmt(w0)}, summing to 1: eq. (15) multiplies the softmax by m, so the weights sum to m")
        expect(close(np.sum(w), 16.0), f"the 16 weights of novelty_weights(N, 0.1) should sum to m = 16, "
               f"they sum to {np.sum(w):.6g}")
        expect(not (close(w, m_softmax(N * 0.1)) and not close(w, want)), "novelty_weights(N, 0.1) gave the "
               "weights of exp(N_i * rho): eq. (15) divides by the temperature, exp(N_i / rho)")
        expect(not (close(got[3], w) and not close(want, m_softmax(5.0 * N / 0.1))), "multiplying every "
               "novelty by 5 did not change your weights: eq. (15) uses N_i / rho as they are; do not "
               "normalise (or rescale) the novelties")
    expect(np.array_equal(np.argsort(w, kind="stable"), np.argsort(N, kind="stable")),
           "a more novel instance should get a larger weight")
    expect(close(w, want), f"novelty_weights(N, 0.1) for 16 novelties in [0, 1] gave {fmt(w)}; eq. (15) "
           f"gives {fmt(want)}")
    expect(close(w0, [0.5, 1.5]), f"novelty_weights([0, ln 3], rho=1) gave {fmt(w0)}; eq. (15) gives (0.5, 1.5)")
    expect(close(got[2], w), "adding a constant to every novelty should not change the weights")
    expect(close(got[4], np.ones(16), rtol=1e-6), "as rho -> inf every weight should tend to 1 "
           f"(rho = 1e9 gave {fmt(got[4])})")
    for (n, rho), w in zip(cases[5:9], got[5:9]):
        target = m_softmax(np.where(n == n.max(), 0.0, -np.inf))
        if close(w, target):
            continue
        at = f"novelty_weights({fmt(n)}, rho={rho:g}) gave {fmt(w)}; eq. (15) gives {fmt(target)}"
        if not np.all(np.isfinite(w)):
            if n.max() / rho == np.inf:
                raise Wrong(f"{at}: N / rho overflows to inf ({n.max():g} / {rho:g}), and inf - inf is nan; "
                            "subtract the largest novelty from N before dividing by rho")
            raise Wrong(f"{at}: exp(N_i / rho) overflows; subtract the largest novelty first (the weights "
                        "stay the same, and stay finite for any finite N and rho > 0)")
        if close(w, np.ones(len(n))):
            raise Wrong(f"{at}: clipping N / rho to keep exp finite changes the weights; subtract the "
                        "largest novelty first instead")
        raise Wrong(f"{at}: the weights must stay right for any finite novelties and any rho > 0")
    expect(close(got[9], [1.0]), f"novelty_weights([0.3], 0.5) gave {fmt(got[9])}: one instance gets w = 1")
    want = m_softmax((far - far.max()) / 0.01)
    expect(close(got[10], want), f"novelty_weights(N, 0.01) for 8 novelties near 100 gave {fmt(got[10])}; "
           f"eq. (15) gives {fmt(want)}: subtract the largest novelty first")


def check_1(ans, seed=0, record=None):
    own(ans, ["nav_distance", "novelty_weights"])
    check_nav_distance(ans, seed)
    check_novelty_weights(ans, seed)


# ---------------------------------------------------------------- 5: eq. (19), final position
def final_gap(b, b_star):
    gap = np.asarray(b, dtype=float)[..., -1, :] - np.asarray(b_star, dtype=float)[-1]
    return np.sqrt(np.sum(gap * gap, axis=-1))


FINAL_MISTAKES = {0.7: "|dx| + |dy|; the distance between the final positions is Euclidean",
                  0.25: "the squared distance; take its square root",
                  0.1: "the whole trace averaged, as eq. (20); only the final positions count",
                  0.0: "the first positions compared; the final ones count"}


def check_5(ans, seed=0, record=None):
    own(ans, ["final_position_distance"])
    b_star = np.array([[0, -0.5], [0, -0.4], [0, -0.3], [0, -0.2], [0, -0.2]])
    detour = np.array([[0, -0.5], [-0.1, -0.4], [-0.2, -0.3], [-0.1, -0.2], [0, -0.2]])
    moved = b_star.copy()
    moved[-1] += 0.3, 0.4
    rng = streams(seed, 5)
    star = rng.normal(size=(5, 2))
    cases = [(moved, b_star, "a trace equal to b* but for its end, 0.3 right and 0.4 up"),
             (detour, b_star, "a trace with another path but the same end as b*"),
             (rng.normal(size=(6, 5, 2)), star, "m = 6 traces (6, 5, 2) against b* (5, 2)"),
             (rng.normal(size=(2, 3, 5, 2)), star, "traces of shape (2, 3, 5, 2) against b* (5, 2)"),
             (rng.normal(size=(1, 5, 2)), star, "one trace in a batch, (1, 5, 2)")]
    _distances(ans, "final_position_distance", cases, final_gap, FINAL_MISTAKES)
