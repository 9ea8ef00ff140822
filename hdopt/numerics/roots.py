"""Vectorised bracketed root finding and bounded minimisation: many independent scalar problems at once.

Each method is written once, as steps (a generator): it yields the points (x, idx) whose values it needs
- idx its elements - and is sent their values. `bracketed_roots` and `bounded_minima` drive one such
method; `lockstep` drives several together, one call of the function a round, so problems that share a
function (the least gap's slope roots and bounded minima) share its calls, and with them the fixed cost
of each vectorised call."""
from __future__ import annotations

import math

import numpy as np

# the pose of a contact at a given flank point: 1e-12 rad of phi1 moves the contact by ~1e-12 mm, and
# below it the conjugate condition's own roundoff (~1e-15 mm) leaves Brent's method no sign to work
# with: it would bisect down to 1e-15 (some 20 steps instead of ~5)
CONTACT_XTOL = 1e-12


def _on_subset(fun, subset: bool, fill):
    """fun as g(x, idx): the values at the elements idx (x: theirs); fun itself takes (x, idx) if subset,
    else whole arrays of the elements (elementwise; the other elements are given `fill`'s values)."""
    if subset:
        return fun

    def g(x, idx):
        full = np.array(fill, dtype=float, copy=True)
        full[idx] = x
        return np.asarray(fun(full), dtype=float)[idx]
    return g


def lockstep(fun, *steps):
    """Run the step generators together: each round, one call fun(x, idx) on all their requests
    (concatenated; idx in the caller's own numbering), each sent its part of the values (fun may return
    a tuple of arrays, or None: each is cut likewise). Returns their results, in order."""
    results: list = [None] * len(steps)
    requests = {}
    for i, st in enumerate(steps):
        try:
            requests[i] = next(st)
        except StopIteration as stop:
            results[i] = stop.value
    while requests:
        order = list(requests)
        sizes = [len(requests[i][0]) for i in order]
        if len(order) == 1:                            # one method asks: its request as it is
            x, idx = (np.asarray(v, dtype=t) for v, t in zip(requests[order[0]], (float, int)))
        else:
            x = np.concatenate([np.asarray(requests[i][0], dtype=float) for i in order])
            idx = np.concatenate([np.asarray(requests[i][1], dtype=int) for i in order])
        out = fun(x, idx)
        cuts = [0]
        for n in sizes:
            cuts.append(cuts[-1] + n)
        nxt = {}
        for i, c0, c1 in zip(order, cuts[:-1], cuts[1:]):
            part = (tuple(None if o is None else o[c0:c1] for o in out) if isinstance(out, tuple)
                    else np.asarray(out)[c0:c1])
            try:
                nxt[i] = steps[i].send(part)
            except StopIteration as stop:
                results[i] = stop.value
        requests = nxt
    return results


def mapped(steps, to_x, from_values, ids=None):
    """steps with its requests in another numbering and coordinate: element idx is the caller's ids[idx],
    at x = to_x(v, idx); the values sent back are from_values(values, idx)."""
    try:
        v, idx = next(steps)
        while True:
            values = yield to_x(v, idx), (idx if ids is None else ids[idx])
            v, idx = steps.send(from_values(values, idx))
    except StopIteration as stop:
        return stop.value


def bracketed_roots(fun, a, b, fa=None, fb=None, xtol: float = 1e-15, maxiter: int = 100, subset: bool = False):
    """Roots of fun in the brackets [a_i, b_i] (fun(a_i), fun(b_i) of opposite sign or zero).

    fun maps an array of x to an array of values - with subset, fun(x, idx) gives the values of the
    elements idx only, and each iteration evaluates the unsettled elements only. Brent's method
    (`brent_steps`)."""
    a = np.asarray(a, dtype=float)
    return lockstep(_on_subset(fun, subset, np.ravel(b)), brent_steps(a, b, fa, fb, xtol, maxiter))[0].reshape(a.shape)


def brent_steps(a, b, fa=None, fb=None, xtol: float = 1e-15, maxiter: int = 100):
    """Steps of `bracketed_roots`: scipy's brentq, step for step, elementwise (inverse quadratic or
    secant steps, bisection where they fail). It keeps every bracket, so each root stays in its own
    interval (no jumping to a neighbouring branch), to xtol + 4 eps |x|; every element iterates on its
    own, so a root does not depend on the others. Returns the roots (flat)."""
    xa = np.array(a, dtype=float, copy=True).ravel()
    xb = np.array(b, dtype=float, copy=True).ravel()
    if xa.size == 0:
        return xa
    every = np.arange(xa.size)
    fpre = np.array((yield xa, every) if fa is None else fa, dtype=float).ravel()
    fcur = np.array((yield xb, every) if fb is None else fb, dtype=float).ravel()
    out = np.where(fpre == 0.0, xa, xb)
    act = np.nonzero(~((fpre == 0.0) | (fcur == 0.0)))[0]
    xpre, xcur, fpre, fcur = xa[act], xb[act], fpre[act], fcur[act]
    xblk, fblk = np.zeros(act.size), np.zeros(act.size)
    spre, scur = np.zeros(act.size), np.zeros(act.size)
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
        fcur = np.asarray((yield xcur, act), dtype=float)
        out[act] = xcur
    return out


def bounded_minima(fun, lo, hi, xatol: float = 1e-5, maxfun: int = 500, subset: bool = False):
    """Minima of fun in the brackets [lo_i, hi_i] (`bounded_steps`): (x, fun(x)) as scipy's
    `minimize_scalar(method="bounded")` gives them (xf, fx). fun maps an array of x to an array of
    values (with subset: fun(x, idx), the values of the elements idx only; each step evaluates the
    unsettled brackets only)."""
    shape = np.shape(lo)
    x, f = lockstep(_on_subset(fun, subset, np.ravel(lo)), bounded_steps(lo, hi, xatol, maxfun))[0]
    return x.reshape(shape), f.reshape(shape)


def bounded_steps(lo, hi, xatol: float = 1e-5, maxfun: int = 500):
    """Steps of `bounded_minima`: scipy's bounded Brent method run elementwise, step for step, on all
    brackets at once, at most maxfun evaluations each. Returns (x, f) (flat)."""
    a = np.array(lo, dtype=float, copy=True).ravel()
    b = np.array(hi, dtype=float, copy=True).ravel()
    if a.size == 0:
        return a, a.copy()
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc.copy(), fulc.copy()
    out_x = xf.copy()
    act = np.arange(a.size)
    rat = np.zeros(a.shape)
    e = np.zeros(a.shape)
    fx = np.array((yield xf, act), dtype=float)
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
        fu = np.asarray((yield x, act), dtype=float)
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
    return out_x, out_f
