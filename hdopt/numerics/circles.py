"""Geometric least-squares circles, of many point groups at once."""
from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares


def fit_circle(x, y) -> tuple[tuple[float, float], float]:
    """Geometric least-squares circle (minimises the sum of squared radial distances): `fit_circles`
    with one group."""
    (cx, cy), r = fit_circles(np.asarray(x, float), np.asarray(y, float), np.zeros(len(x), dtype=int), 1)
    return (float(cx[0]), float(cy[0])), float(r[0])


def fit_circles(x, y, grp, ng: int, iters: int = 50):
    """Geometric least-squares circles of the point groups grp (0 .. ng-1), all at once: ((cx, cy), r)
    arrays of ng, NaN for groups of fewer than 3 points.

    Each group is solved in coordinates centred on its points and scaled by their spread (the answer does
    not depend on where the arc lies or on the unit of length), from the Kasa fit, by Gauss-Newton until
    its step is below roundoff; a group whose step does not fall below 1e-10 in `iters` steps is solved by
    MINPACK's Levenberg-Marquardt instead. Every group's numbers depend on its own points only, not on the
    others in the call (the sums are per group, in the points' order; a settled group stops moving), so
    one design fitted alone and in a batch gives the same circles, bit for bit."""
    grp = np.asarray(grp, dtype=int)
    cnt = np.bincount(grp, minlength=ng).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        x0 = np.bincount(grp, x, ng) / cnt
        y0 = np.bincount(grp, y, ng) / cnt
        s = np.sqrt(np.bincount(grp, (x - x0[grp]) ** 2 + (y - y0[grp]) ** 2, ng) / cnt)
        X, Y = (x - x0[grp]) / s[grp], (y - y0[grp]) / s[grp]      # a group of one point: NaN, not fitted
    good = cnt >= 3

    def normal(cols, rhs, g=grp, rows=None):
        """The least-squares step of each group (of the points of groups g; rows: the groups solved):
        its normal equations, solved."""
        sel = np.arange(ng) if rows is None else rows
        M = np.empty((len(sel), 3, 3))
        v = np.empty((len(sel), 3))
        for i in range(3):
            v[:, i] = np.bincount(g, cols[i] * rhs, ng)[sel]
            for j in range(i, 3):
                M[:, i, j] = M[:, j, i] = np.bincount(g, cols[i] * cols[j], ng)[sel]
        M[~good[sel]] = np.eye(3)
        v[~good[sel]] = 0.0
        # the pseudo-inverse: points on a line (no finite circle) give a finite step, not an exception
        return (np.linalg.pinv(M) @ v[..., None])[..., 0]

    one = np.ones_like(X)
    sol = normal((X, Y, one), X * X + Y * Y)                   # Kasa fit as the start
    cx, cy = sol[:, 0] / 2.0, sol[:, 1] / 2.0
    r = np.sqrt(np.maximum(sol[:, 2] + cx * cx + cy * cy, 1e-300))
    start = (cx.copy(), cy.copy(), r.copy())
    run, last = good.copy(), np.full(ng, np.inf)
    for _ in range(iters):
        if not run.any():
            break
        rows = np.nonzero(run)[0]
        m = run[grp]                                           # the points of the groups still moving
        g, Xm, Ym = grp[m], X[m], Y[m]
        dx, dy = Xm - cx[g], Ym - cy[g]
        d = np.maximum(np.hypot(dx, dy), 1e-300)
        step = normal((-dx / d, -dy / d, -one[m]), r[g] - d, g, rows)
        cx[rows], cy[rows], r[rows] = cx[rows] + step[:, 0], cy[rows] + step[:, 1], r[rows] + step[:, 2]
        size = np.max(np.abs(step) / (1.0 + np.abs(np.c_[cx[rows], cy[rows], r[rows]])), axis=1)
        # settled: the step below roundoff, or near it and no longer shrinking (roundoff's own floor)
        moving = (size > 1e-15) & ~((size <= 1e-13) & (size > 0.5 * last[rows]))
        last[rows] = size
        run[rows] = moving
    for q in np.nonzero(good & (last > 1e-10))[0]:            # not settled: Levenberg-Marquardt
        m = grp == q
        Xq, Yq = X[m], Y[m]

        def res(p, Xq=Xq, Yq=Yq):
            return np.hypot(Xq - p[0], Yq - p[1]) - p[2]

        def jac(p, Xq=Xq, Yq=Yq):
            dd = np.maximum(np.hypot(Xq - p[0], Yq - p[1]), 1e-300)
            return np.c_[-(Xq - p[0]) / dd, -(Yq - p[1]) / dd, -np.ones_like(Xq)]

        out = least_squares(res, [start[0][q], start[1][q], start[2][q]], jac=jac, method="lm",
                            xtol=1e-15, ftol=1e-15, gtol=1e-15)
        cx[q], cy[q], r[q] = out.x
    nan = np.where(good, 1.0, np.nan)
    return (nan * (x0 + s * cx), nan * (y0 + s * cy)), nan * s * np.abs(r)
