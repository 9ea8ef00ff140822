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
    elements idx only, and each iteration evaluates the unsettled elements only. Brent's method (scipy's
    brentq, step for step, elementwise: inverse quadratic or secant steps, bisection where they fail)
    keeps every bracket, so each root stays in its own interval (no jumping to a neighbouring branch),
    to xtol + 4 eps |x|; every element iterates on its own, so a root does not depend on the others.
    """
    xa = np.array(a, dtype=float, copy=True)
    xb = np.array(b, dtype=float, copy=True)
    if xa.size == 0:
        return xa
    shape = xa.shape
    xa, xb = xa.ravel(), xb.ravel()
    every = np.arange(xa.size)
    f_all = _on_subset(fun, subset, xb.copy())
    fpre = np.asarray(f_all(xa, every) if fa is None else fa, dtype=float).ravel().copy()
    fcur = np.asarray(f_all(xb, every) if fb is None else fb, dtype=float).ravel().copy()
    out = np.where(fpre == 0.0, xa, xb)
    act = np.nonzero(~((fpre == 0.0) | (fcur == 0.0)))[0]
    xpre, xcur, fpre, fcur = xa[act], xb[act], fpre[act], fcur[act]
    xblk, fblk = np.zeros(act.size), np.zeros(act.size)
    spre, scur = np.zeros(act.size), np.zeros(act.size)
    x_all = out.copy()
    f_sub = _on_subset(fun, subset, x_all)
    rtol = 4.0 * np.finfo(float).eps
    for _ in range(maxiter):
        if act.size == 0:
            break
        flip = (fpre != 0.0) & (fcur != 0.0) & (np.signbit(fpre) != np.signbit(fcur))
        xblk, fblk = np.where(flip, xpre, xblk), np.where(flip, fpre, fblk)
        spre = np.where(flip, xcur - xpre, spre)
        scur = np.where(flip, xcur - xpre, scur)
        swap = np.abs(fblk) < np.abs(fcur)
        xpre, xcur, xblk = np.where(swap, xcur, xpre), np.where(swap, xblk, xcur), np.where(swap, xcur, xblk)
        fpre, fcur, fblk = np.where(swap, fcur, fpre), np.where(swap, fblk, fcur), np.where(swap, fcur, fblk)
        delta = 0.5 * (xtol + rtol * np.abs(xcur))
        sbis = 0.5 * (xblk - xcur)
        done = (fcur == 0.0) | (np.abs(sbis) < delta)
        out[act] = xcur
        if done.any():
            keep = ~done
            act, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, delta, sbis = (
                v[keep] for v in (act, xpre, xcur, xblk, fpre, fcur, fblk, spre, scur, delta, sbis))
            if act.size == 0:
                break
        with np.errstate(divide="ignore", invalid="ignore"):
            secant = -fcur * (xcur - xpre) / (fcur - fpre)
            dpre = (fpre - fcur) / (xpre - xcur)
            dblk = (fblk - fcur) / (xblk - xcur)
            iqi = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre))
        stry = np.where(xpre == xblk, secant, iqi)
        interp = (np.abs(spre) > delta) & (np.abs(fcur) < np.abs(fpre))
        good = interp & (2.0 * np.abs(stry) < np.minimum(np.abs(spre), 3.0 * np.abs(sbis) - delta))
        spre, scur = np.where(good, scur, sbis), np.where(good, stry, sbis)
        xpre, fpre = xcur, fcur
        xcur = xcur + np.where(np.abs(scur) > delta, scur, np.where(sbis > 0.0, delta, -delta))
        x_all[act] = xcur
        fcur = np.asarray(f_sub(xcur, act), dtype=float)
        out[act] = xcur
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
