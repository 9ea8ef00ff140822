"""The CS profiles of a batch's designs (MODEL.md §6, §10): the conjugate CS from the primary contacts, the
fitted double-arc CS and the given one, as one record.

    prof = cs_profiles(ds, C, profiles, full)     # Profiles: conjugate, points, fitted, given, circles, errors

The conjugate CS is each design's primary contacts in S2 with its undercut removed
(`spline.conjugate_profiles`); a design with fewer than two points has none and is invalid (rule
no_conjugate_profile). The fitted CS fits two circles to those points, all designs by one batched
Gauss-Newton (`circles.fit_circles`); the given CS is the design's `given_cs`. With full, both come with
their deviations from the conjugate CS (`spline.many_with_deviations`).
"""
from __future__ import annotations

import dataclasses
from dataclasses import replace

import numpy as np

from ..errors import InvalidDesign
from ..model.spline import check_fit_points, conjugate_profiles, fitted_flanks, given_flanks, many_with_deviations
from ..numerics.circles import fit_circles
from .contacts import ContactTable


@dataclasses.dataclass(frozen=True, slots=True)
class Profiles:
    """The CS profiles of every design (a tuple a profile, None where a design has none): conjugate
    (`spline.ConjugateCS`), fitted and given (`spline.FittedCS`); points, the primary contacts that make
    the conjugate CS (what the fit and the derivatives read); circles (nd, 6), the fits' optima before the
    flank offset (None where no fit was asked for); invalid {design: rule} (no conjugate CS); errors
    {"fitted" | "given": {design: InvalidDesign}} (no such CS); basin (nd, 2), phi1 of each design's first
    and last primary contact (NaN: none)."""

    conjugate: tuple
    points: ContactTable
    fitted: tuple
    given: tuple
    circles: np.ndarray | None
    invalid: dict
    errors: dict
    basin: np.ndarray

    def tables(self, prof: str) -> list:
        """Each design's CS flank of profile prof as a table (`spline.FlankTable`; None: none)."""
        return [f.table if f is not None else None for f in getattr(self, prof)]


def cs_profiles(ds, C: ContactTable, profiles, full: bool, fit_cs: bool = False, own_cs: bool = False) -> Profiles:
    """The CS profiles of every design of ds (`grid.Designs`) from its contacts C: the conjugate one always;
    the fitted one where profiles holds it, or full, or fit_cs; the given one where profiles holds it - with
    own_cs, each design's own fitted circles as its given CS (a face's design section meshing with the CS
    it holds for every section, MODEL.md §12)."""
    prim = C.select(C.branch == 1)
    cs, points, invalid = conjugate(ds, prim, full)
    errors: dict = {"fitted": {}, "given": {}}
    fitted, circles = [None] * ds.nd, None
    if "fitted" in profiles or full or fit_cs or own_cs:
        fitted, circles = fit(ds, cs, points, full, errors["fitted"])
    held = circles if own_cs else None
    given = given_cs(ds, cs, full, errors["given"], held) if "given" in profiles else [None] * ds.nd
    return Profiles(tuple(cs), points, tuple(fitted), tuple(given), circles, invalid, errors, basin(ds.nd, prim))


def conjugate(ds, prim: ContactTable, full: bool):
    """The conjugate CS of every design (`spline.conjugate_profiles`: undercut parts removed), None where it
    has fewer than two points; the primary contacts that make the profiles; {design: rule} of the designs
    without one (no_conjugate_profile)."""
    g = prim.gid
    # phi(phi1) is a Fourier series an element: worked out where an Analysis reports it (full) only
    phi = ds.phi(prim.phi1, g) if full else np.full(len(g), np.nan)
    profiles = conjugate_profiles(g, ds.nd, prim.u, prim.k, prim.x2, prim.y2, phi, prim.seg, np.diff(prim.curve) == 0)
    cs, keep, invalid = [None] * ds.nd, np.ones(len(g), dtype=bool), {}
    for d, conj in enumerate(profiles):
        if conj.undercut:           # the primaries of the profile: all but where it undercuts itself
            lo, hi = np.searchsorted(g, [d, d + 1])
            keep[lo:hi] = np.isin(prim.u[lo:hi], conj.u)
        if len(conj.u) < 2:
            invalid[d] = "no_conjugate_profile"
            continue
        cs[d] = conj
    return cs, prim.select(keep), invalid


def fit(ds, cs, c: ContactTable, full: bool, errors: dict):
    """The fitted CS of every design (MODEL.md §6; None where it does not exist, the reason in errors), the
    circles of all designs by one batched Gauss-Newton (`circles.fit_circles`, each design's numbers its
    own), and those circles (nd, 6: K1x, K1y, R1, K2x, K2y, R2, before the CS flank offset); the deviations
    from the conjugate CS with full only."""
    nd = ds.nd
    g, seg = c.gid, c.seg
    n1 = np.bincount(g[seg == 0], minlength=nd)
    n2 = np.bincount(g[seg == 2], minlength=nd)
    m = seg != 1
    K, rad = fit_circles(c.x2[m], c.y2[m], 2 * g[m] + (seg[m] == 2), 2 * nd)
    circles = np.c_[K[0][0::2], K[1][0::2], rad[0::2], K[0][1::2], K[1][1::2], rad[1::2]]
    ok = []
    for d in range(nd):
        if cs[d] is None:
            continue
        try:
            check_fit_points(int(n1[d]), int(n2[d]))
            ok.append(d)
        except InvalidDesign as exc:
            errors[d] = exc
    flanks = fitted_flanks(circles[ok], np.column_stack((ds.band_lo, ds.band_hi))[ok], np.column_stack((n1, n2))[ok],
                           np.array([ds.designs[d].cs_offset for d in ok], dtype=float))
    return placed(ok, flanks, cs, [None] * nd, errors, full), circles


def placed(ok, flanks, cs, out, errors, full: bool) -> list:
    """out (a flank or None per design) with the flanks of the designs ok in their places, and their
    InvalidDesigns in errors; with full, each flank with its deviations from the design's conjugate CS
    (all at once: `spline.many_with_deviations`)."""
    for d, f in zip(ok, flanks):
        if isinstance(f, InvalidDesign):
            errors[d] = f
        else:
            out[d] = f
    if full:
        dd = [d for d, f in enumerate(out) if f is not None]
        for d, f in zip(dd, many_with_deviations([out[d] for d in dd], [cs[d] for d in dd])):
            out[d] = f
    return out


def given_cs(ds, cs, full: bool, errors: dict, circles=None) -> list:
    """The given CS of every design (MODEL.md §10: `Design.given_cs`, or the rows of circles (nd, 6) where
    given; offset by its cs_offset), None where the design has none or it does not make a flank in the
    design's band (the reason in errors); with full, its deviations from the design's conjugate CS."""
    ok = []
    for d, design in enumerate(ds.designs):
        if cs[d] is not None and design.given_cs is None and circles is None:
            errors[d] = InvalidDesign("no_given_cs", "analysis against a given CS needs circular.given")
        elif cs[d] is not None:
            ok.append(d)
    designs = [ds.designs[d] if circles is None else
               replace(ds.designs[d], given_cs=tuple(float(v) for v in circles[d])) for d in ok]
    return placed(ok, given_flanks(designs), cs, [None] * ds.nd, errors, full)


def basin(nd: int, c: ContactTable) -> np.ndarray:
    """(nd, 2): phi1 of each design's first and last primary contact (NaN: none)."""
    lo, hi = np.full(nd, np.inf), np.full(nd, -np.inf)
    np.minimum.at(lo, c.gid, c.phi1)
    np.maximum.at(hi, c.gid, c.phi1)
    out = np.c_[lo, hi]
    return np.where(np.isfinite(out), out, np.nan)
