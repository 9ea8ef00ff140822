"""Vectorised bracketed root finding: many independent scalar roots at once."""
from __future__ import annotations

import numpy as np


def bracketed_roots(fun, a, b, fa=None, fb=None, xtol: float = 1e-15, maxiter: int = 100):
    """Roots of fun in the brackets [a_i, b_i] (fun(a_i), fun(b_i) of opposite sign or zero).

    fun maps an array of x to an array of values; the Illinois variant of regula falsi keeps every
    bracket, so each root stays in its own interval (no jumping to a neighbouring branch).
    """
    a = np.array(a, dtype=float, copy=True)
    b = np.array(b, dtype=float, copy=True)
    if a.size == 0:
        return a
    fa = np.asarray(fun(a) if fa is None else fa, dtype=float).copy()
    fb = np.asarray(fun(b) if fb is None else fb, dtype=float).copy()
    x = np.where(fa == 0.0, a, b)
    done = (fa == 0.0) | (fb == 0.0)
    side = np.zeros(a.shape, dtype=int)
    for _ in range(maxiter):
        if np.all(done):
            break
        denom = fb - fa
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = b - fb * (b - a) / denom
        bad = ~np.isfinite(xs) | (xs <= np.minimum(a, b)) | (xs >= np.maximum(a, b))
        xs = np.where(bad, 0.5 * (a + b), xs)
        x = np.where(done, x, xs)
        fx = np.asarray(fun(x), dtype=float)
        hit = (fx == 0.0) & ~done
        left = (np.sign(fx) == np.sign(fa)) & ~done & ~hit     # root in [x, b]
        right = ~left & ~done & ~hit                              # root in [a, x]
        # Illinois: halve the stale end's value when the same end is kept twice
        fb = np.where(left & (side == 1), 0.5 * fb, fb)
        fa = np.where(right & (side == -1), 0.5 * fa, fa)
        a = np.where(left, x, a)
        fa = np.where(left, fx, fa)
        b = np.where(right, x, b)
        fb = np.where(right, fx, fb)
        side = np.where(left, 1, np.where(right, -1, side))
        done = done | hit | (np.abs(b - a) <= xtol * np.maximum(1.0, np.abs(x)))
    return x
