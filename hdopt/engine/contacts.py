"""The contacts of the flank points (MODEL.md §4-§6): every root of the conjugate condition at each point,
on each contact piece that covers it (`conjugate.PieceTable`), as one flat table for all designs.

    F = flank_points(ds, pieces)      # a uniform grid on the flank, every junction and every piece end
    C = contacts(ds, pieces, F)       # ContactTable, in (design, u, pose) order; branch 1: primary

`double_contacts` measures the flank whose secondary contact touches the conjugate CS; `design_contacts`
gives one design's contacts as the `model.contact.Contacts` of its Analysis.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..model.contact import Contacts
from ..model.profile import by_segment
from ..model.spline import profile_distances
from ..model.wave import to_s2
from ..numerics.roots import CONTACT_XTOL, bracketed_roots
from ..numerics.sorting import group_searchsorted, lexsort_small_groups
from .conjugate import PieceTable


@dataclasses.dataclass(frozen=True, slots=True)
class FlankPoints:
    """The flank points of every design at which contacts are reported (`flank_points`).

    u: (nd, L) the points, each row ascending, padded with inf beyond its end; src: (nd, L) where each
    comes from, a column of the row [grid (n_flank), l1, l2, piece ends] (-1 in the padding); extra_piece:
    (nd, 2 + 2 * most pieces of a design) the piece whose lo (even columns from 2) or hi (odd) each piece-end
    column is (-1: l1, l2 and unused columns). src and extra_piece are for the derivatives
    (`derivatives`)."""

    u: np.ndarray
    src: np.ndarray
    extra_piece: np.ndarray

@dataclasses.dataclass(frozen=True, slots=True)
class ContactTable:
    """Contacts of many designs, flat in (design, u, pose) order (`contacts`): design gid, flank point u,
    segment seg, branch (1: primary, 2: secondary, ...), pose phi1, the point in S2 (x2, y2), the curve of
    its piece, src (where its flank point comes from: `FlankPoints.src`) and k (its flank point's index)."""

    gid: np.ndarray
    u: np.ndarray
    seg: np.ndarray
    branch: np.ndarray
    phi1: np.ndarray
    x2: np.ndarray
    y2: np.ndarray
    curve: np.ndarray
    src: np.ndarray
    k: np.ndarray

    def select(self, which) -> "ContactTable":
        """The contacts which (a mask or indices) selects, in their order."""
        return ContactTable(*(getattr(self, f.name)[which] for f in dataclasses.fields(self)))


def flank_points(ds, P: PieceTable) -> FlankPoints:
    """The flank points of every design at which contacts are reported: a uniform grid on the flank
    plus every junction and every end of a contact piece, as a padded (nd, L) array (inf beyond each
    row's end), with where each comes from (`FlankPoints`)."""
    nd, n = ds.nd, ds.sh.numerics.n_flank
    l3 = ds.T["l3"]
    cnt = np.bincount(P.gid, minlength=nd)
    m = 2 + 2 * (cnt.max() if nd else 0)
    extra = np.full((nd, m), np.inf)
    extra[:, 0], extra[:, 1] = ds.T["l1"], ds.T["l2"]
    order = np.argsort(P.gid, kind="stable")
    rank = np.arange(len(order)) - np.repeat(np.cumsum(cnt) - cnt, cnt)
    g = P.gid[order]
    extra[g, 2 + 2 * rank] = P.lo[order]
    extra[g, 3 + 2 * rank] = P.hi[order]
    # where each point comes from (for the derivatives): a column of [grid (n), l1, l2, piece ends]
    extra_piece = np.full((nd, m), -1)
    extra_piece[g, 2 + 2 * rank] = order
    extra_piece[g, 3 + 2 * rank] = order
    u = np.c_[np.linspace(0.0, l3, n, axis=-1), extra]
    src = np.argsort(u, axis=1, kind="stable")
    u = np.take_along_axis(u, src, axis=1)
    with np.errstate(invalid="ignore"):
        keep = np.c_[np.ones(nd, dtype=bool), np.diff(u, axis=1) > 1e-9 * l3[:, None]] & np.isfinite(u)
    L = keep.sum(axis=1)
    FP = np.full((nd, L.max()), np.inf)
    inside = np.arange(FP.shape[1])[None, :] < L[:, None]
    FP[inside] = u[keep]
    FSRC = np.full(FP.shape, -1)
    FSRC[inside] = src[keep]
    return FlankPoints(FP, FSRC, extra_piece)


def contacts(ds, P: PieceTable, F: FlankPoints) -> ContactTable:
    """Every contact of every flank point F (`flank_points`) of every design (the roots on each piece
    that covers it), as flat arrays in (design, u, pose) order: gid, u, seg, branch (1: primary), phi1,
    x2, y2, curve (of its piece), src (where its flank point comes from, for the derivatives), k (its
    flank point's index, in F.u's row): a `ContactTable`."""
    FP, KPH, KU = F.u, P.knot_phi1, P.knot_u
    rows = FP[P.gid]
    ilo = (rows < P.lo[:, None]).sum(axis=1)
    ihi = (rows <= P.hi[:, None]).sum(axis=1)
    cnt = ihi - ilo
    npc = len(cnt)
    qp = np.repeat(np.arange(npc), cnt)
    qk = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + ilo[qp]
    qu = FP[P.gid[qp], qk]
    qsrc = F.src[P.gid[qp], qk]
    # each piece's knots in ascending u
    nk = P.end - P.start + 1
    asc = KU[P.end] >= KU[P.start]
    kp = np.repeat(np.arange(npc), nk)
    pos = np.arange(nk.sum()) - np.repeat(np.cumsum(nk) - nk, nk)
    kidx = np.where(asc[kp], P.start[kp] + pos, P.end[kp] - pos)
    uu, ff = KU[kidx], KPH[kidx]
    koff = np.cumsum(nk) - nk
    ss = group_searchsorted(uu, koff, nk, qu, qp, side="right")       # within each piece
    k = np.clip(ss - 1, 0, nk[qp] - 2) + koff[qp]
    a, b, ua, ub = ff[k], ff[k + 1], uu[k], uu[k + 1]
    exact_a, exact_b = qu == ua, qu == ub
    ta = np.where(exact_a, a, np.where(exact_b, b, np.minimum(a, b)))
    tb = np.where(exact_a, a, np.where(exact_b, b, np.maximum(a, b)))
    root = ta.copy()
    qg, qs = P.gid[qp], P.seg[qp]
    # the values at the brackets' ends are the knots' u (the same formulas at the same poses)
    fa_all = np.where(ta == a, ua, ub) - qu
    fb_all = np.where(tb == a, ua, ub) - qu
    # the roots of all three segments together (one call a segment each round)
    m = np.nonzero(ta != tb)[0]
    gm, sm, target = qg[m], qs[m], qu[m]

    def fun(x, idx):
        def residual(seg, k):
            g = gm[idx[k]]
            u = ds.contact_u(seg, g, ds.kin(x[k], g, pose=False), point=False)[0]
            return ds.on_segment(seg, g, u) - target[idx[k]]
        return by_segment(sm[idx], residual)

    root[m] = bracketed_roots(fun, ta[m], tb[m], fa_all[m], fb_all[m], xtol=CONTACT_XTOL, subset=True)
    order = lexsort_small_groups(root, qg * FP.shape[1] + qk)   # by design, u (its flank point's index), pose
    g, u, phi1, src, curve, fk = qg[order], qu[order], root[order], qsrc[order], P.curve[qp][order], qk[order]
    if g.size == 0:                                # no flank point of any design in a piece
        return ContactTable(gid=g, u=u, seg=g, branch=g, phi1=u, x2=u, y2=u, curve=g, src=g, k=g)
    newg = np.r_[True, g[1:] != g[:-1]]
    # the same contact reached from two pieces (a junction or a turning point): keep one
    dup = np.r_[False, (np.diff(u) == 0.0) & (np.abs(np.diff(phi1)) < 1e-9)] & ~newg
    g, u, phi1, src, curve, fk = g[~dup], u[~dup], phi1[~dup], src[~dup], curve[~dup], fk[~dup]
    first = np.r_[True, (np.diff(u) != 0.0) | (g[1:] != g[:-1])]
    idx = np.arange(len(u))
    branch = idx - np.maximum.accumulate(np.where(first, idx, 0)) + 1
    seg, x1, y1 = ds.flank_point(g, u)
    x2, y2 = to_s2(ds.kin(phi1, g), x1, y1)
    return ContactTable(gid=g, u=u, seg=seg, branch=branch, phi1=phi1, x2=x2, y2=y2, curve=curve, src=src, k=fk)


def design_contacts(ds, C: ContactTable, d: int) -> Contacts:
    """The contacts of design d as `Contacts` (for an Analysis)."""
    lo, hi = np.searchsorted(C.gid, [d, d + 1])
    sl = slice(lo, hi)
    phi = ds.phi(C.phi1[sl], d)
    return Contacts(C.u[sl], C.seg[sl], C.branch[sl], phi, C.phi1[sl], C.x2[sl], C.y2[sl],
                    C.curve[sl])


def double_contacts(C: ContactTable, cs, tol: float):
    """The double contact of every design (MODEL.md §6): the arc length of flank whose secondary contact
    (branch 2) lies within tol of the design's conjugate CS, trapezoid in u over neighbouring flank points
    (no flank point without a secondary contact between them), and each secondary contact's distance (mm)
    to it; all designs at once (`spline.profile_distances`). C: the contacts, flat in (design, u, pose)
    order. Returns (length (nd,), dist, gid: the secondary contacts' designs, in C's order); designs
    without a conjugate CS have none."""
    nd = len(cs)
    has = np.array([c is not None for c in cs], dtype=bool)
    g, u = C.gid, C.u
    rank = np.cumsum(np.r_[True, (g[1:] != g[:-1]) | (u[1:] != u[:-1])]) - 1    # the (design, u) pairs' order
    sec = np.flatnonzero((C.branch == 2) & has[g])
    gs, us = g[sec], u[sec]
    dist = profile_distances([c for c in cs if c is not None], C.x2[sec], C.y2[sec],
                             (np.cumsum(has) - 1)[gs])
    close = (dist <= tol).astype(float)
    pair = (gs[1:] == gs[:-1]) & (np.diff(rank[sec]) == 1)
    length = np.bincount(gs[:-1], np.diff(us) * 0.5 * (close[:-1] + close[1:]) * pair, minlength=nd)
    return length, dist, gs
