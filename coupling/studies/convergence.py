"""Observed order of convergence from three resolutions (used by the slice's and the channel's
accuracy studies).

For levels h0 > h1 > h2 with values e0, e1, e2 of a quantity converging as e(h) = e* + C h^p,
(e0 − e1) / (e1 − e2) = (h0^p − h1^p) / (h1^p − h2^p) (Roache, Verification and Validation in
Computational Science and Engineering, 1998, §5.4: the generalised Richardson relation for
non-constant refinement ratios). For a constant ratio r it is p = ln((e0 − e1)/(e1 − e2)) / ln r.
"""
from __future__ import annotations

import math


def observed_order(h, e):
    """Observed order from the three finest of levels h (coarse -> fine) and their values e (not
    errors), by the relation in the module notes solved for p (bisection on p in [-8, 8]: the right
    side is increasing in p). None when fewer than three levels, a value is not finite, two values
    are equal, or the differences change sign (oscillatory: no order). Negative: the differences
    grow under refinement (no convergence seen)."""
    if len(h) < 3:
        return None
    h0, h1, h2 = (float(x) for x in h[-3:])
    e0, e1, e2 = (float(x) for x in e[-3:])
    if not all(map(math.isfinite, (e0, e1, e2))) or not h0 > h1 > h2 > 0:
        return None
    d1, d2 = e0 - e1, e1 - e2
    if d1 == 0 or d2 == 0 or (d1 > 0) != (d2 > 0):
        return None
    ratio = d1 / d2
    a, b = math.log(h0 / h1), math.log(h1 / h2)

    def g(p):                        # (h0^p - h1^p) / (h1^p - h2^p), written in the level ratios
        if abs(p) < 1e-12:
            return a / b
        return (math.exp(p * a) - 1.0) / (1.0 - math.exp(-p * b))

    lo, hi = -8.0, 8.0
    if not g(lo) < ratio < g(hi):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if g(mid) < ratio:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
