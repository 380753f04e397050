"""Goodness-of-fit tests for the checkers, with no library beyond numpy.  Each threshold
is set where a right answer fails with probability below about 1e-7 (for n in the
thousands), so that a right answer practically never fails on any random stream."""
import math

import numpy as np

KS_LIMIT = 3.0        # sqrt(n) D: P(exceed) ~ 2 exp(-2 * 9) = 3e-8 for the true distribution
Z_LIMIT = 5.5         # a standard normal statistic beyond 5.5: P ~ 4e-8


def ks_statistic(x, cdf):
    """sqrt(n) times the Kolmogorov-Smirnov distance between the sample x and `cdf`."""
    x = np.sort(np.ravel(x))
    n = len(x)
    F = cdf(x)
    d = max(np.max(np.arange(1, n + 1) / n - F), np.max(F - np.arange(n) / n))
    return math.sqrt(n) * float(d)


def normal_cdf(x):
    return 0.5 * (1.0 + np.vectorize(math.erf)(np.asarray(x) / math.sqrt(2.0)))


def max_correlation(X):
    """sqrt(n) times the largest |correlation| between two columns of X (n, k), and the pair."""
    n, k = X.shape
    if k < 2 or n < 3:
        return 0.0, (0, 0)
    R = np.corrcoef(X, rowvar=False)
    np.fill_diagonal(R, 0.0)
    i, j = np.unravel_index(np.argmax(np.abs(R)), R.shape)
    return math.sqrt(n) * abs(float(R[i, j])), (int(i), int(j))


def standard_normal(eps):
    """None when the rows of eps (n, d) look like independent N(0, I) draws, else what
    does not (a phrase)."""
    x = np.ravel(eps)
    n = len(x)
    mean, var = float(x.mean()), float(x.var())
    fourth = float(np.mean(x ** 4))
    if abs(mean) * math.sqrt(n) > Z_LIMIT:
        return f"have mean {mean:.3f}"
    if abs(var - 1) / math.sqrt(2.0 / n) > Z_LIMIT:
        return f"have variance {var:.3f}"
    ks = ks_statistic(x, normal_cdf)
    if ks > KS_LIMIT:
        return (f"do not look normal (fourth moment {fourth:.2f}, Kolmogorov-Smirnov sqrt(n) D = {ks:.1f}, "
                f"above {KS_LIMIT:g})")
    r, (i, j) = max_correlation(np.asarray(eps).reshape(len(eps), -1))
    if r > Z_LIMIT:
        return f"have correlated coordinates ({i} and {j}: sqrt(n) |r| = {r:.1f})"
    return None


def uniform_square(points, lo, hi, cells=4):
    """None when points (n, 2) look uniform on [lo, hi]^2, with independent coordinates;
    else what does not (a phrase)."""
    points = np.asarray(points, dtype=float)
    n = len(points)
    for axis, name in enumerate(("cx", "cy")):
        x = points[:, axis]
        edge = float(np.mean((x == lo) | (x == hi)))
        ks = ks_statistic(x, lambda t: np.clip((t - lo) / (hi - lo), 0.0, 1.0))
        if ks > KS_LIMIT:
            atoms = f"; {edge:.0%} of them exactly at {lo:g} or {hi:g}: a clipped distribution" if edge > 0.01 else ""
            return (f"their {name} do not look uniform on [{lo:g}, {hi:g}] (Kolmogorov-Smirnov sqrt(n) D = "
                    f"{ks:.1f}, above {KS_LIMIT:g}{atoms})")
    r, _ = max_correlation(points)
    if r > Z_LIMIT:
        corr = float(np.corrcoef(points, rowvar=False)[0, 1])
        return f"their cx and cy are correlated (r = {corr:.2f}): draw the two independently"
    counts = np.histogram2d(points[:, 0], points[:, 1], bins=cells, range=[[lo, hi], [lo, hi]])[0]
    expected = n / cells ** 2
    chi2 = float(np.sum((counts - expected) ** 2 / expected))
    k = cells ** 2 - 1                            # Wilson-Hilferty: chi2_k to a standard normal
    z = ((chi2 / k) ** (1 / 3) - (1 - 2 / (9 * k))) / math.sqrt(2 / (9 * k))
    if z > Z_LIMIT:
        return (f"they do not fill the square [{lo:g}, {hi:g}]^2 evenly (chi-square {chi2:.0f} on a "
                f"{cells} x {cells} grid, {k} degrees of freedom, z = {z:.1f})")
    return None
