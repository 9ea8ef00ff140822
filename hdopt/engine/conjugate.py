"""The contact pieces and zones of the right flank (MODEL.md §5): the first stage of the engine (`batch`).

The conjugate condition f(u, phi1) = n1 . (W21^T dM21/dphi1 r1) = 0 has, for a fixed pose, a closed
form on every segment. The relative velocity of an S1 point r per radian of phi1 is beta' (y, -x) + V
(V from `wave.velocity_s1`), so f = beta' (n_x y - n_y x) + n . V, and
- on an arc r = O + s rho n(psi): n_x y - n_y x = n_x O_y - n_y O_x does not depend on the radius, so
  f = A cos psi + B sin psi with A = beta' O_y + V_x, B = V_y - beta' O_x: one root psi per pose on the
  arc's side (the normal through the instantaneous centre);
- on the line r = B + s (sin gamma, -cos gamma): f = beta' (cos gamma B_y - sin gamma B_x - s) + n . V,
  linear in s.
So every segment gives its contact as a function u_s(phi1) of the pose (`model.contact.segment_contact`).
Its runs inside the segment and the radial band are the contact curves; turning points of u_s(phi1)
split them into monotone pieces (`Piece`), each of which meets a flank point u at most once. The contacts
of a point u are then exact roots on those pieces, and the zone lengths (`Zones`) are measures of unions
of the pieces' u-intervals.

`contact_pieces(ds)` finds the pieces of every design of a batch (`grid.Designs`) at once: the runs of
each segment's contact on the pose grid, subdivided where a run may hide between two poses
(`seg_runs`), their ends refined to roots and their turning points moved to the exact extrema
(`seg_knots`, `move_turns`), cut into monotone pieces (`seg_pieces`) and labelled by curve (`curves`);
`zones(ds, pieces)` measures them (`ZoneTable`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.contact import END_KINDS, hidden_intervals
from ..model.profile import by_segment
from ..model.wave import Kinematics
from ..numerics.intervals import measure_covered, union_intervals
from ..numerics.roots import CONTACT_XTOL, bounded_minima, bracketed_roots
from ..numerics.sorting import merged_order
from .gaps import take

KNOT_TURN = 5              # knot kinds: 0 a grid pose (a run's end: the pose range's), 1-4 END_KINDS + 1, 5 a turn
KIND_NAMES = ("range", *END_KINDS, "turn")   # the knot kinds as `Piece.kinds` names them
ZONE_KEYS = {"conjugate_length_mm": None, "conjugate_length_convex_mm": 0, "conjugate_length_tangent_mm": 1,
             "conjugate_length_concave_mm": 2, "secondary_length_mm": "sec"}


def teeth_in_contact(z_f, contact_poses):
    """The mean number of teeth in conjugate contact at a time, both waves, one torque direction (MODEL.md
    §5): 2 Zf contact_poses / (2 pi), contact_poses the measure (rad) of the poses with a contact."""
    return z_f * contact_poses / math.pi


@dataclass(frozen=True)
class Piece:
    """A monotone run of one segment's contact curve: u(phi1) sampled at knots (phi1 ascending)."""

    segment: int
    phi1: np.ndarray
    u: np.ndarray
    kinds: tuple[str, str] = ("range", "range")   # what ends it: range, turn, seg_lo, seg_hi, band_lo, band_hi
    curve: int = 0          # pieces of one continuous contact curve share it (runs joined at turns, junctions)

    @property
    def u_range(self) -> tuple[float, float]:
        return float(min(self.u[0], self.u[-1])), float(max(self.u[0], self.u[-1]))


@dataclass(frozen=True)
class Zones:
    """Zone metrics (mm and rad) and the pose intervals with contact."""

    conjugate_length: float
    by_segment: tuple[float, float, float]
    secondary_length: float
    blank_zone: float
    blank_between: tuple[float, float] | None
    contact_poses: float
    pose_intervals: tuple[tuple[float, float], ...]

@dataclass(frozen=True, slots=True)
class PieceTable:
    """The monotone contact pieces of every design of a batch, flat (`contact_pieces`): per piece its design
    gid, segment seg, first and last knot (start, end), run, u-range (lo, hi) and curve; per knot its pose
    knot_phi1, u knot_u and kind knot_kind (`KIND_NAMES`' index)."""

    gid: np.ndarray
    seg: np.ndarray
    start: np.ndarray
    end: np.ndarray
    run: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    curve: np.ndarray
    knot_phi1: np.ndarray
    knot_u: np.ndarray
    knot_kind: np.ndarray

    def by_design(self, nd: int) -> list[np.ndarray]:
        """The pieces of each of nd designs: a list of index arrays (each ascending)."""
        order = np.argsort(self.gid, kind="stable")
        bounds = np.searchsorted(self.gid[order], np.arange(nd + 1))
        return [order[bounds[d]:bounds[d + 1]] for d in range(nd)]


@dataclass(frozen=True, slots=True)
class ZoneTable:
    """The zone metrics of every design (`zones`): metrics {(name, None): (nd,)} in reported units, and
    each design's `Zones`."""

    metrics: dict
    zones: tuple


def contact_pieces(ds) -> PieceTable:
    """The monotone contact pieces of every segment of every design (`seg_pieces`), one flat table
    (`PieceTable`)."""
    runs = [seg_runs(ds, seg) for seg in range(3)]
    live = [r for r in runs if r is not None]
    # the runs' ends inside the pose range refined to roots, all segments together
    gr = np.concatenate([r["gr"] for r in live]) if live else np.zeros(0, dtype=int)
    sr = np.concatenate([np.full(len(r["gr"]), r["seg"]) for r in live]) if live else np.zeros(0, dtype=int)

    def margin(x, idx):
        return by_segment(sr[idx], lambda seg, k: ds.terms(seg, gr[idx[k]],
                                                                   ds.kin(x[k], gr[idx[k]]))[1].min(axis=0))

    roots = bracketed_roots(margin, np.concatenate([r["a"] for r in live]) if live else np.zeros(0),
                            np.concatenate([r["b"] for r in live]) if live else np.zeros(0), xtol=CONTACT_XTOL,
                            subset=True)
    cuts = np.cumsum([0, *(len(r["gr"]) for r in live)])
    knots = [seg_knots(ds, r, roots[c0:c1]) for r, c0, c1 in zip(live, cuts[:-1], cuts[1:])]
    move_turns(ds, knots)
    done = {kn["seg"]: seg_pieces(kn) for kn in knots}
    none = np.zeros(0, dtype=int)
    empty = {"gid": none, "seg": none, "start": none, "end": none, "ph": np.zeros(0), "u": np.zeros(0),
             "kind": none, "run": none}
    pieces = [done.get(seg, empty) for seg in range(3)]
    P = {k: np.concatenate([p[k] for p in pieces]) for k in ("gid", "seg", "start", "end", "run")}
    offs = np.cumsum([0] + [len(p["ph"]) for p in pieces])
    counts = [len(p["gid"]) for p in pieces]
    P["start"] = P["start"] + np.repeat(offs[:-1], counts)
    P["end"] = P["end"] + np.repeat(offs[:-1], counts)
    runs = np.cumsum([0] + [int(p["run"].max()) + 1 if len(p["run"]) else 0 for p in pieces])
    P["run"] = P["run"] + np.repeat(runs[:-1], counts)
    KPH = np.concatenate([p["ph"] for p in pieces])
    KU = np.concatenate([p["u"] for p in pieces])
    KK = np.concatenate([p["kind"] for p in pieces])
    P["lo"] = np.minimum(KU[P["start"]], KU[P["end"]])
    P["hi"] = np.maximum(KU[P["start"]], KU[P["end"]])
    return PieceTable(**P, curve=curves(P, KPH, KU), knot_phi1=KPH, knot_u=KU, knot_kind=KK)


def curves(P, KPH, KU):
    """The contact curve of each piece: the pieces of one run, joined with the runs of a neighbouring
    segment that meet them at a junction (the same u, poses within 1e-9 rad), labelled by connected
    components."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    n_run = int(P["run"].max()) + 1 if len(P["run"]) else 0
    if n_run == 0:
        return np.zeros(0, dtype=int)
    # the ends of every piece: (design, segment, u, pose, run)
    k = np.r_[P["start"], P["end"]]
    g, s, r = np.tile(P["gid"], 2), np.tile(P["seg"], 2), np.tile(P["run"], 2)
    u, f = KU[k], KPH[k]
    order = np.lexsort((u, g))
    g, s, r, u, f = g[order], s[order], r[order], u[order], f[order]
    a, b = [], []
    for lag in range(1, 7):                  # ends of one design at one u: a handful at most
        i = np.arange(len(g) - lag)
        j = i + lag
        m = (g[i] == g[j]) & (u[i] == u[j]) & (np.abs(s[i] - s[j]) == 1) & (np.abs(f[i] - f[j]) < 1e-9)
        a.append(r[i[m]])
        b.append(r[j[m]])
    a, b = np.concatenate(a), np.concatenate(b)
    adj = coo_matrix((np.ones(len(a)), (a, b)), shape=(n_run, n_run))
    _, label = connected_components(adj, directed=False)
    return label[P["run"]]


def seg_runs(ds, seg, levels: int = 5, split: int = 24, max_intervals: int = 64):
    """The runs of segment seg's contact of all designs on the pose grid (the first stage of `pieces`):
    the scanned poses (G, ph, U) in (design, pose) order, each run's first and last, and the brackets
    (a, b, design gr) of the run ends inside the pose range, which `pieces` refines to roots; None
    where no design has a contact on the segment.

    The contact's runs on the pose grid, the grid subdivided (`levels` times, `split` parts, at most
    `max_intervals` intervals a design, the nearest to a contact first) wherever the contact crosses an
    end of the segment between two poses that are both outside: a whole run of contacts can be shorter
    than a grid step (near the major axis the contact may sweep a whole arc within a few hundredths of
    a degree, and the arc's root may wrap beyond it within the same step, or turn back where the arc's
    centre velocity turns fast). `pieces` refines each run's ends inside the pose range to roots (their
    kind: the condition that is zero there) and splits the runs at the turning points of u(phi1), each
    moved to the exact extremum (`seg_knots`, `move_turns`, `seg_pieces`)."""
    nd, sh = ds.nd, ds.sh
    npose = len(sh.grid)
    g2 = np.arange(nd)[:, None]
    kin_grid = (Kinematics(*(None if f is None else f[None, :] for f in sh.kin_grid[ds.widx[0]]))
                if ds.one_wave else take(sh.stacked("kin_grid"), ds.widx))
    u2, T2, A2 = ds.terms(seg, g2, kin_grid, turn=True)
    G = np.repeat(np.arange(nd), npose)
    ph = np.tile(sh.grid, nd)
    U = u2.ravel()
    T = T2.reshape(4, -1)
    A = None if A2 is None else A2.ravel()
    new_G, new_ph, new_U, new_T = subdivide(ds, seg, G, ph, T, A, levels, split, max_intervals)
    if new_G:
        # the new poses sorted by (design, pose), then merged into the grid (the same for every design)
        gn, pn = np.concatenate(new_G), np.concatenate(new_ph)
        new = np.lexsort((pn, gn))
        order = merged_order(len(G), new, gn[new] * npose + np.searchsorted(sh.grid, pn[new], side="right"))
        G, ph = np.concatenate((G, gn)), np.concatenate((ph, pn))
        U = np.concatenate((U, *new_U))
        H = np.concatenate([T.min(axis=0), *(t.min(axis=0) for t in new_T)])    # the least condition
        G, ph, U, H = G[order], ph[order], U[order], H[order]
    else:
        H = T.min(axis=0)
    inside = np.nan_to_num(H, nan=-1.0) >= 0.0
    step = G[1:] != G[:-1]
    first, last = np.concatenate(([True], step)), np.concatenate((step, [True]))
    start = np.nonzero(inside & ~(np.concatenate(([False], inside[:-1])) & ~first))[0]
    end = np.nonzero(inside & ~(np.concatenate((inside[1:], [False])) & ~last))[0]
    if start.size == 0:                            # no design has a contact on this segment
        return None
    # the ends of the runs that are not the ends of the pose range, refined
    has_lo, has_hi = ~first[start], ~last[end]
    s_in, e_in = start[has_lo], end[has_hi]
    a = np.concatenate((ph[s_in - 1], ph[e_in]))
    b = np.concatenate((ph[s_in], ph[e_in + 1]))
    gr = np.concatenate((G[s_in], G[e_in]))
    return {"seg": seg, "G": G, "ph": ph, "U": U, "first": first, "last": last, "start": start, "end": end,
            "has_lo": has_lo, "has_hi": has_hi, "a": a, "b": b, "gr": gr}


def subdivide(ds, seg, G, ph, T, A, levels: int, split: int, max_intervals: int):
    """The poses `seg_runs` adds to the grid of segment seg's scan (G, ph: the designs and poses, T: the
    four conditions, A: the arc's centre-velocity angle, None for the line): `levels` times, each interval
    where the contact may hide between two poses outside (`contact.hidden_intervals`) split in `split`
    parts, at most `max_intervals` intervals a design (the nearest to a contact first). Returns the new
    poses' (designs, poses, u, conditions), a list each, a level an entry."""
    nd = ds.nd
    lo, hi = ds.bounds[seg]
    jump = hi - lo
    active = jump > 1e-9 * ds.T["l3"]
    w = np.linspace(0.0, 1.0, split + 1)[1:-1]
    # each level looks only into the sub-grids of the intervals the level before found hidden (the
    # intervals elsewhere do not change): the rows of (Gl, phl, Tl, Al) are sequences of poses
    Gl, phl, Tl, Al = G[None, :], ph[None, :], T[:, None, :], None if A is None else A[None, :]
    new_G, new_ph, new_U, new_T = [], [], [], []
    for _ in range(levels):
        rows, m = Gl.shape
        Hl = Tl.min(axis=0)
        g_flat = Gl.ravel()
        hid = hidden_intervals(Tl.reshape(4, -1), Hl.ravel(), phl.ravel(), jump[g_flat[:-1]],
                               None if Al is None else Al.ravel())
        # intervals within a row (a sequence) and of one design
        hid = np.concatenate((hid, [False])).reshape(rows, m)[:, :-1] & (Gl[:, :-1] == Gl[:, 1:]) & active[Gl[:, :-1]]
        if not hid.any():
            break
        ri, ci = np.nonzero(hid)
        gi = Gl[ri, ci]
        order_h = np.argsort(gi, kind="stable")
        ri, ci, gi = ri[order_h], ci[order_h], gi[order_h]
        Hh = np.maximum(Hl[ri, ci], Hl[ri, ci + 1])
        over = np.nonzero(np.bincount(gi, minlength=nd) > max_intervals)[0]
        if over.size:
            keep = np.ones(len(gi), dtype=bool)
            for dd in over:
                sel = np.nonzero(gi == dd)[0]
                closest = np.argsort(-Hh[sel], kind="stable")[:max_intervals]
                mk = np.zeros(len(sel), dtype=bool)
                mk[closest] = True
                keep[sel] = mk
            ri, ci, gi = ri[keep], ci[keep], gi[keep]
        a0, a1 = phl[ri, ci], phl[ri, ci + 1]
        new = a0[:, None] + (a1 - a0)[:, None] * w[None, :]
        gnew = np.repeat(gi, len(w))
        unew, Tnew, Anew = ds.terms(seg, gnew, ds.kin(new.ravel(), gnew), turn=True)
        new_G.append(gnew)
        new_ph.append(new.ravel())
        new_U.append(unew)
        new_T.append(Tnew)
        k = len(gi)
        Gl = np.repeat(gi, split + 1).reshape(k, split + 1)
        phl = np.column_stack((a0, new, a1))
        Tl = np.concatenate([Tl[:, ri, ci][:, :, None], Tnew.reshape(4, k, len(w)), Tl[:, ri, ci + 1][:, :, None]],
                            axis=2)
        if Al is not None:
            Al = np.column_stack((Al[ri, ci], Anew.reshape(k, len(w)), Al[ri, ci + 1]))
    return new_G, new_ph, new_U, new_T


def seg_knots(ds, r, roots):
    """The knots of segment r["seg"]'s runs (`seg_runs`; the second stage of `pieces`): each run's grid
    poses and its ends refined to the poses roots, sorted, with their u and kind; and the knots where
    u(phi1) turns (`move_turns` moves them to the exact extrema)."""
    seg, G, ph, U, start, end, has_lo, has_hi, gr = (r[k] for k in ("seg", "G", "ph", "U", "start", "end",
                                                                  "has_lo", "has_hi", "gr"))
    u_roots = ds.contact_u(seg, gr, ds.kin(roots, gr, pose=False), point=False)[0]
    # what ends each refined run end: the condition that is zero there
    root_kind = 1 + np.argmin(np.abs(ds.terms(seg, gr, ds.kin(roots, gr))[1]), axis=0)
    nrun = len(start)
    run_of_root = np.concatenate((np.nonzero(has_lo)[0], np.nonzero(has_hi)[0]))
    # knots: the run's grid poses and its refined ends, sorted, duplicates removed (np.unique)
    lens = end - start + 1
    run_of_grid = np.repeat(np.arange(nrun), lens)
    gidx = np.arange(lens.sum()) - np.repeat(np.cumsum(lens) - lens, lens) + np.repeat(start, lens)
    kr = np.concatenate((run_of_grid, run_of_root))
    kph = np.concatenate((ph[gidx], roots))
    ku = np.concatenate((U[gidx], u_roots))
    kk = np.concatenate((np.zeros(len(gidx), dtype=int), root_kind))
    order = np.lexsort((kph, kr))
    kr, kph, ku, kk = kr[order], kph[order], ku[order], kk[order]
    keep = np.concatenate(([True], (np.diff(kph) != 0.0) | (np.diff(kr) != 0)))
    kind = np.zeros(int(keep.sum()), dtype=int)              # a refined end coinciding with a grid pose
    np.maximum.at(kind, np.cumsum(keep) - 1, kk)             # is still that end
    kr, kph, ku = kr[keep], kph[keep], ku[keep]
    rgid = G[start]
    kg = rgid[kr]
    ku = ds.on_segment(seg, kg, ku)
    # a run that ends where its contact reaches an end of the segment ends there exactly (its pose is a
    # root to CONTACT_XTOL)
    ku = np.where(kind == 1, ds.bounds[seg][0][kg], np.where(kind == 2, ds.bounds[seg][1][kg], ku))
    # turning points of u(phi1), each moved to the exact extremum
    du = np.sign(np.diff(ku))
    same = kr[1:] == kr[:-1]
    du = np.where(same, du, np.nan)
    interior = np.nonzero(same[1:] & same[:-1])[0] + 1      # knot j with j-1, j+1 in its run
    dl, dr = du[interior - 1], du[interior]
    turn = interior[(dr != 0) & (dl != 0) & (dr != dl)]
    return {"seg": seg, "kr": kr, "kph": kph, "ku": ku, "kind": kind, "kg": kg, "turn": turn,
            "sgn": du[turn - 1]}


def move_turns(ds, knots) -> None:
    """Move every turning knot of u(phi1) of `seg_knots` (all segments) to the exact extremum, in place:
    a bounded minimum of -/+u between its neighbours, all segments together. A turn right after another
    uses the moved knot as its bracket: chains are solved link after link."""
    for kn in knots:
        turn = kn["turn"]
        kn["chain"] = chain = np.zeros(len(turn), dtype=int)
        for j in range(1, len(turn)):
            if turn[j] - 1 == turn[j - 1]:
                chain[j] = chain[j - 1] + 1
    for level in range(max((int(kn["chain"].max()) + 1 for kn in knots if len(kn["turn"])), default=0)):
        sel = [kn["chain"] == level for kn in knots]
        tj = [kn["turn"][m] for kn, m in zip(knots, sel)]
        sg = np.concatenate([kn["sgn"][m] for kn, m in zip(knots, sel)])
        gt = np.concatenate([kn["kg"][t] for kn, t in zip(knots, tj)])
        st = np.concatenate([np.full(len(t), kn["seg"]) for kn, t in zip(knots, tj)])
        lo = np.concatenate([kn["kph"][t - 1] for kn, t in zip(knots, tj)])
        hi = np.concatenate([kn["kph"][t + 1] for kn, t in zip(knots, tj)])

        def neg_u(x, idx):
            return by_segment(st[idx], lambda seg, k: -sg[idx[k]] * ds.contact_u(
                seg, gt[idx[k]], ds.kin(x[k], gt[idx[k]], pose=False), point=False)[0])

        xf, fx = bounded_minima(neg_u, lo, hi, xatol=1e-13, subset=True)
        cuts = np.cumsum([0, *(len(t) for t in tj)])
        for kn, t, c0, c1 in zip(knots, tj, cuts[:-1], cuts[1:]):
            kn["kph"][t] = xf[c0:c1]
            kn["ku"][t] = ds.on_segment(kn["seg"], gt[c0:c1], -sg[c0:c1] * fx[c0:c1])


def seg_pieces(kn) -> dict:
    """The monotone pieces of a segment's knots (`seg_knots`, turns moved): flat knots (ph, u, kind) and per
    piece its design, first and last knot and run."""
    seg, kr, kph, ku, kind, kg, turn = (kn[k] for k in ("seg", "kr", "kph", "ku", "kind", "kg", "turn"))
    is_turn = np.zeros(len(kph), dtype=bool)
    is_turn[turn] = True
    kind[is_turn] = KNOT_TURN
    # pieces: between consecutive cuts (a run's ends and its turns)
    new_run = kr[1:] != kr[:-1]
    cut = is_turn | np.concatenate(([True], new_run)) | np.concatenate((new_run, [True]))
    c = np.nonzero(cut)[0]
    pair = kr[c[1:]] == kr[c[:-1]]
    p_start, p_end = c[:-1][pair], c[1:][pair]
    return {"gid": kg[p_start], "seg": np.full(len(p_start), seg), "start": p_start, "end": p_end,
            "ph": kph, "u": ku, "kind": kind, "run": kr[p_start]}


def zones(ds, P: PieceTable) -> ZoneTable:
    """Zone metrics of every design (MODEL.md §5): the lengths from the pieces' u-ranges (covered once,
    twice); the blank zone and the poses with contact from their pose spans."""
    nd = ds.nd
    names = ("conjugate_length_convex_mm", "conjugate_length_tangent_mm", "conjugate_length_concave_mm")
    out = {k: np.zeros(nd) for k in (*ZONE_KEYS, "blank_zone_deg", "contact_poses_deg", "teeth_in_contact")}
    order = np.argsort(P.gid, kind="stable")
    bounds = np.searchsorted(P.gid[order], np.arange(nd + 1))
    lo, hi, seg = P.lo.tolist(), P.hi.tolist(), P.seg.tolist()
    span = ds.phi(np.c_[P.knot_phi1[P.start], P.knot_phi1[P.end]], P.gid[:, None]).tolist()
    zones = []
    for d in range(nd):
        ps = order[bounds[d]:bounds[d + 1]].tolist()
        by = tuple(measure_covered([(lo[p], hi[p]) for p in ps if seg[p] == s], 1) for s in range(3))
        secondary = measure_covered([(lo[p], hi[p]) for p in ps], 2)
        union = union_intervals([tuple(span[p]) for p in ps])
        gaps = [(union[i][1], union[i + 1][0]) for i in range(len(union) - 1)]
        widest = max(gaps, key=lambda g: g[1] - g[0]) if gaps else None
        z = Zones(conjugate_length=float(sum(by)), by_segment=by, secondary_length=secondary,
                  blank_zone=float(widest[1] - widest[0]) if widest else 0.0, blank_between=widest,
                  contact_poses=float(sum(b - a for a, b in union)), pose_intervals=tuple(union))
        zones.append(z)
        out["conjugate_length_mm"][d] = z.conjugate_length
        for s in range(3):
            out[names[s]][d] = by[s]
        out["secondary_length_mm"][d] = secondary
        out["blank_zone_deg"][d] = math.degrees(z.blank_zone)
        out["contact_poses_deg"][d] = math.degrees(z.contact_poses)
        out["teeth_in_contact"][d] = teeth_in_contact(ds.sh.z_f, z.contact_poses)
    return ZoneTable({(k, None): v for k, v in out.items()}, tuple(zones))
