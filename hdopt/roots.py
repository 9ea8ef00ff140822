"""Vectorised bracketed root finding: many independent scalar roots at once."""
from __future__ import annotations

import math

import numpy as np


def _on_subset(fun, subset: bool, x_all):
    """fun as g(x, idx): the values at the elements idx (x: theirs); fun itself takes (x, idx) if subset,
    else whole arrays (then the other elements are given their current x)."""
    if subset:
        return fun

    def g(x, idx):
        full = x_all.copy()
        full[idx] = x
        return np.asarray(fun(full), dtype=float)[idx]
    return g


def bracketed_roots(fun, a, b, fa=None, fb=None, xtol: float = 1e-15, maxiter: int = 100, subset: bool = False):
    """Roots of fun in the brackets [a_i, b_i] (fun(a_i), fun(b_i) of opposite sign or zero).

    fun maps an array of x to an array of values - with subset, fun(x, idx) gives the values of the
    elements idx only, and each iteration evaluates the unsettled elements only. The Illinois variant of
    regula falsi keeps every bracket, so each root stays in its own interval (no jumping to a
    neighbouring branch); every element iterates on its own, so a root does not depend on the others.
    """
    a = np.array(a, dtype=float, copy=True)
    b = np.array(b, dtype=float, copy=True)
    if a.size == 0:
        return a
    shape = a.shape
    a, b = a.ravel(), b.ravel()
    every = np.arange(a.size)
    f_all = _on_subset(fun, subset, b.copy())
    fa = np.asarray(f_all(a, every) if fa is None else fa, dtype=float).ravel().copy()
    fb = np.asarray(f_all(b, every) if fb is None else fb, dtype=float).ravel().copy()
    out = np.where(fa == 0.0, a, b)
    act = np.nonzero(~((fa == 0.0) | (fb == 0.0)))[0]
    a, b, fa, fb = a[act], b[act], fa[act], fb[act]
    side = np.zeros(act.shape, dtype=int)
    x_all = out.copy()
    f_sub = _on_subset(fun, subset, x_all)
    for _ in range(maxiter):
        if act.size == 0:
            break
        denom = fb - fa
        with np.errstate(divide="ignore", invalid="ignore"):
            xs = b - fb * (b - a) / denom
        bad = ~np.isfinite(xs) | (xs <= np.minimum(a, b)) | (xs >= np.maximum(a, b))
        x = np.where(bad, 0.5 * (a + b), xs)
        x_all[act] = x
        fx = np.asarray(f_sub(x, act), dtype=float)
        hit = fx == 0.0
        left = (np.sign(fx) == np.sign(fa)) & ~hit     # root in [x, b]
        right = ~left & ~hit                            # root in [a, x]
        # Illinois: halve the stale end's value when the same end is kept twice
        fb = np.where(left & (side == 1), 0.5 * fb, fb)
        fa = np.where(right & (side == -1), 0.5 * fa, fa)
        a = np.where(left, x, a)
        fa = np.where(left, fx, fa)
        b = np.where(right, x, b)
        fb = np.where(right, fx, fb)
        side = np.where(left, 1, np.where(right, -1, side))
        done = hit | (np.abs(b - a) <= xtol * np.maximum(1.0, np.abs(x)))
        out[act] = x
        if done.any():
            keep = ~done
            act, a, b, fa, fb, side = act[keep], a[keep], b[keep], fa[keep], fb[keep], side[keep]
    return out.reshape(shape)


def bounded_minima(fun, lo, hi, xatol: float = 1e-5, maxfun: int = 500, subset: bool = False):
    """Minima of fun in the brackets [lo_i, hi_i]: scipy's bounded Brent method
    (`minimize_scalar(method="bounded")`) run elementwise, step for step, on all brackets at once; returns
    (x, fun(x)) as that method does (xf, fx). fun maps an array of x to an array of values (with subset:
    fun(x, idx), the values of the elements idx only; each step evaluates the unsettled brackets only)."""
    a = np.array(lo, dtype=float, copy=True).ravel()
    b = np.array(hi, dtype=float, copy=True).ravel()
    shape = np.shape(lo)
    if a.size == 0:
        return a.reshape(shape), a.reshape(shape).copy()
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc.copy(), fulc.copy()
    out_x = xf.copy()
    f_sub = _on_subset(fun, subset, out_x)
    act = np.arange(a.size)
    rat = np.zeros(a.shape)
    e = np.zeros(a.shape)
    fx = np.asarray(f_sub(xf, act), dtype=float).copy()
    out_f = fx.copy()
    num = 1
    ffulc, fnfc = fx.copy(), fx.copy()
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    run = np.abs(xf - xm) > (tol2 - 0.5 * (b - a))
    while True:
        if not run.all():                              # settled brackets leave the working set
            act, a, b, fulc, ffulc, nfc, fnfc, xf, fx, rat, e, xm, tol1, tol2 = (
                v[run] for v in (act, a, b, fulc, ffulc, nfc, fnfc, xf, fx, rat, e, xm, tol1, tol2))
        if act.size == 0 or num >= maxfun:
            break
        para = np.abs(e) > tol1
        with np.errstate(invalid="ignore", divide="ignore"):
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            p = np.where(q > 0.0, -p, p)
            q = np.abs(q)
            r_old = e
            e = np.where(para, rat, e)
            accept = para & (np.abs(p) < np.abs(0.5 * q * r_old)) & (p > q * (a - xf)) & (p < q * (b - xf))
            rat_p = (p + 0.0) / q
        x_p = xf + rat_p
        si_m = np.sign(xm - xf) + ((xm - xf) == 0)
        rat_p = np.where(((x_p - a) < tol2) | ((b - x_p) < tol2), tol1 * si_m, rat_p)
        rat = np.where(accept, rat_p, rat)
        golden = ~accept
        e = np.where(golden, np.where(xf >= xm, a - xf, b - xf), e)
        rat = np.where(golden, golden_mean * e, rat)
        si = np.sign(rat) + (rat == 0)
        x = xf + si * np.maximum(np.abs(rat), tol1)
        fu = np.asarray(f_sub(x, act), dtype=float)
        num += 1
        better = fu <= fx
        worse = ~better
        # better: move the bracket end, shift the points
        a_new = np.where(better & (x >= xf), xf, a)
        b_new = np.where(better & ~(x >= xf), xf, b)
        a_new = np.where(worse & (x < xf), x, a_new)
        b_new = np.where(worse & ~(x < xf), x, b_new)
        c1 = worse & ((fu <= fnfc) | (nfc == xf))
        c2 = worse & ~c1 & ((fu <= ffulc) | (fulc == xf) | (fulc == nfc))
        fulc_n = np.where(better | c1, nfc, np.where(c2, x, fulc))
        ffulc_n = np.where(better | c1, fnfc, np.where(c2, fu, ffulc))
        nfc_n = np.where(better, xf, np.where(c1, x, nfc))
        fnfc_n = np.where(better, fx, np.where(c1, fu, fnfc))
        xf = np.where(better, x, xf)
        fx = np.where(better, fu, fx)
        out_x[act], out_f[act] = xf, fx
        a, b, fulc, ffulc, nfc, fnfc = a_new, b_new, fulc_n, ffulc_n, nfc_n, fnfc_n
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * np.abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        run = np.abs(xf - xm) > (tol2 - 0.5 * (b - a))
    return out_x.reshape(shape), out_f.reshape(shape)
