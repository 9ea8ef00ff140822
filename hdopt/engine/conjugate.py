"""Conjugate points, branches and zones of the right flank (MODEL.md §5).

The conjugate condition f(u, phi1) = n1 . (W21^T dM21/dphi1 r1) = 0 has, for a fixed pose, a closed
form on every segment. The relative velocity of an S1 point r per radian of phi1 is beta' (y, -x) + V
(V from `wave.velocity_s1`), so f = beta' (n_x y - n_y x) + n . V, and
- on an arc r = O + s rho n(psi): n_x y - n_y x = n_x O_y - n_y O_x does not depend on the radius, so
  f = A cos psi + B sin psi with A = beta' O_y + V_x, B = V_y - beta' O_x: one root psi per pose on the
  arc's side (the normal through the instantaneous centre);
- on the line r = B + s (sin gamma, -cos gamma): f = beta' (cos gamma B_y - sin gamma B_x - s) + n . V,
  linear in s.
So every segment gives its contact as a function u_s(phi1) of the pose (`model.contact.segment_contact`).
Its runs inside the segment and
the radial band are the contact curves; turning points of u_s(phi1) split them into monotone pieces,
each of which meets a flank point u at most once. The contacts of a point u are then exact roots on
those pieces, and the zone lengths are measures of unions of the pieces' u-intervals.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar

from ..model.contact import (
    END_KINDS,
    HALF_PI,
    Contacts,
    centre_velocity,
    hidden_intervals,
    segment_contact,
)
from ..model.profile import FlexsplineTooth
from ..model.wave import NeutralCurve, to_s2, velocity_s1
from ..numerics.intervals import measure_covered, union_intervals
from ..numerics.roots import CONTACT_XTOL, bracketed_roots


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


class ConjugateSolver:
    """Closed-form contacts of one flexspline tooth on one wave generator, poses phi in [-90, 90] deg."""

    def __init__(self, tooth: FlexsplineTooth, wave: NeutralCurve, band: tuple[float, float]):
        self.tooth, self.wave, self.band = tooth, wave, band
        t = tooth
        self._bounds = ((0.0, t.l1), (t.l1, t.l2), (t.l2, t.l3))
        self._mids = (0.5 * (t.gamma + t.psi_a), None, 0.5 * (t.gamma + t.psi_d))

    # -- the closed forms ------------------------------------------------------------------------------
    def contact_on_segment(self, seg: int, phi1, pose: bool = True):
        """(u, x1, y1, kin) of the contact of segment seg at pose phi1 (see `segment_contact`); pose=False:
        kin without the pose angles (the contact itself needs only the rates)."""
        phi1 = np.asarray(phi1, dtype=float)
        kin = self.wave.kinematics(phi1, pose=pose)
        with np.errstate(divide="ignore", invalid="ignore"):
            u, x, y = segment_contact(seg, self.tooth, kin, self._mids[seg])
        return u, x, y, kin

    def _on_segment(self, seg: int, u):
        """u clipped to the segment, ends within roundoff of a bound snapped onto it."""
        lo_b, hi_b = self._bounds[seg]
        eps = 1e-12 * self.tooth.l3
        u = np.clip(u, lo_b, hi_b)
        return np.where(u - lo_b < eps, lo_b, np.where(hi_b - u < eps, hi_b, u))

    def margin_terms(self, seg: int, phi1, turn: bool = False):
        """The four conditions of a contact (>= 0 each): on the segment (u - lo, hi - u) and in the band;
        with turn, also the angle of the arc's `centre_velocity` (None for the line), for the scan."""
        u, x, y, kin = self.contact_on_segment(seg, phi1)
        x2, y2 = to_s2(kin, x, y)
        r = np.hypot(x2, y2)
        lo, hi = self._bounds[seg]
        terms = np.stack([u - lo, hi - u, r - self.band[0], self.band[1] - r])
        if not turn:
            return terms
        return terms, (None if seg == 1 else np.arctan2(*centre_velocity(seg, self.tooth, kin)[::-1]))

    def margin(self, seg: int, phi1):
        """>= 0 where segment seg's contact lies on the segment and in the band (mm)."""
        return self.margin_terms(seg, phi1).min(axis=0)

    def residual(self, u, phi1):
        """The conjugate condition f(u, phi1) evaluated from r1(u), n1(u) and M21 (mm per rad)."""
        x, y, nx, ny = self.tooth.point_normal(u)
        kin = self.wave.kinematics(np.asarray(phi1, dtype=float))
        vx, vy = velocity_s1(kin)
        return nx * (kin.dbeta * y + vx) + ny * (vy - kin.dbeta * x)

    # -- contact curves ------------------------------------------------------------------------------------
    def pieces(self, n_pose: int) -> list[Piece]:
        out: list[Piece] = []
        for seg in range(3):
            grid, H = self._seg_grid(seg, np.linspace(-HALF_PI, HALF_PI, n_pose))
            inside = np.nan_to_num(H, nan=-1.0) >= 0.0
            runs = _runs(inside)
            if not runs:
                continue
            # refine the ends of the runs where they are not the ends of the pose range
            fun = lambda x: self.margin(seg, x)  # noqa: E731
            lo_idx = [i0 for i0, _ in runs if i0 > 0]
            hi_idx = [i1 for _, i1 in runs if i1 < len(grid) - 1]
            starts = dict(zip(lo_idx, bracketed_roots(fun, grid[np.array(lo_idx, int) - 1], grid[lo_idx],
                                                      xtol=CONTACT_XTOL)))
            ends = dict(zip(hi_idx, bracketed_roots(fun, grid[hi_idx], grid[np.array(hi_idx, int) + 1],
                                                    xtol=CONTACT_XTOL)))
            for i0, i1 in runs:
                knots = grid[i0:i1 + 1]
                kinds = ["range", "range"]
                if i0 in starts:
                    knots = np.r_[starts[i0], knots]
                    kinds[0] = self._end_kind(seg, starts[i0])
                if i1 in ends:
                    knots = np.r_[knots, ends[i1]]
                    kinds[1] = self._end_kind(seg, ends[i1])
                knots = np.unique(knots)
                u = self._on_segment(seg, self.contact_on_segment(seg, knots, pose=False)[0])
                u[0], u[-1] = self._end_u(seg, kinds[0], u[0]), self._end_u(seg, kinds[1], u[-1])
                run = len({p.curve for p in out})
                out.extend(replace(p, curve=run) for p in self._monotone(seg, knots, u, tuple(kinds)))
        return _join_at_junctions(out)

    def _seg_grid(self, seg: int, grid: np.ndarray, levels: int = 5, split: int = 24, max_intervals: int = 64):
        """The pose grid, subdivided wherever the contact crosses an end of the segment between two poses
        that are both outside: a whole run of contacts can be shorter than a grid step (near the major
        axis the contact may sweep a whole arc within a few hundredths of a degree, and the arc's root may
        wrap beyond it within the same step, or turn back where the arc's centre velocity turns fast).
        Returns (grid, margin on it)."""
        terms, turn = self.margin_terms(seg, grid, turn=True)
        lo, hi = self._bounds[seg]
        jump = hi - lo
        if jump <= 1e-9 * self.tooth.l3:              # a segment of no length has no run of contacts
            return grid, terms.min(axis=0)
        for _ in range(levels):
            H = terms.min(axis=0)
            hidden = hidden_intervals(terms, H, grid, jump, turn)
            if not hidden.any():
                break
            i = np.nonzero(hidden)[0]
            if len(i) > max_intervals:                # bounded work: the intervals nearest to a contact first
                closest = np.argsort(-np.maximum(H[i], H[i + 1]), kind="stable")[:max_intervals]
                i = np.sort(i[closest])
            w = np.linspace(0.0, 1.0, split + 1)[1:-1]
            new = (grid[i, None] + (grid[i + 1] - grid[i])[:, None] * w[None, :]).ravel()
            grid = np.r_[grid, new]
            t_new, turn_new = self.margin_terms(seg, new, turn=True)
            terms = np.c_[terms, t_new]
            order = np.argsort(grid, kind="stable")
            grid, terms = grid[order], terms[:, order]
            if turn is not None:
                turn = np.r_[turn, turn_new][order]
        return grid, terms.min(axis=0)

    def _end_u(self, seg: int, kind: str, u: float) -> float:
        """A run that ends where its contact reaches an end of the segment ends at that end exactly
        (its pose is a root to CONTACT_XTOL)."""
        return self._bounds[seg][END_KINDS.index(kind)] if kind in END_KINDS[:2] else u

    def _end_kind(self, seg: int, phi1: float) -> str:
        """Which condition ends a run at its refined end pose: the term that is zero there."""
        terms = self.margin_terms(seg, np.array([phi1]))[:, 0]
        return END_KINDS[int(np.argmin(np.abs(terms)))]

    def _monotone(self, seg: int, knots: np.ndarray, u: np.ndarray, kinds: tuple[str, str]) -> list[Piece]:
        """Split a run at the turning points of u(phi1), each moved to the exact extremum."""
        du = np.sign(np.diff(u))
        turns = [k for k in range(1, len(du)) if du[k] != 0 and du[k - 1] != 0 and du[k] != du[k - 1]]
        knots, u = knots.copy(), u.copy()
        for k in turns:
            sgn = du[k - 1]       # +1: a maximum of u
            res = minimize_scalar(lambda x: -sgn * float(self.contact_on_segment(seg, x, pose=False)[0]),
                                  bounds=(knots[k - 1], knots[k + 1]), method="bounded",
                                  options={"xatol": 1e-13})
            knots[k], u[k] = float(res.x), float(self._on_segment(seg, -sgn * res.fun))
        cuts = [0, *turns, len(knots) - 1]
        ends = [kinds[0], *["turn"] * len(turns), kinds[1]]
        return [Piece(seg, knots[i:j + 1], u[i:j + 1], (ends[n], ends[n + 1]))
                for n, (i, j) in enumerate(zip(cuts[:-1], cuts[1:])) if j > i]

    # -- contacts at given flank points ------------------------------------------------------------------
    def contacts(self, pieces: list[Piece], u_values: np.ndarray) -> Contacts:
        u_values = np.asarray(u_values, dtype=float)
        tasks = {seg: ([], [], [], [], [], []) for seg in range(3)}
        for p in pieces:
            lo, hi = p.u_range
            sel = u_values[(u_values >= lo) & (u_values <= hi)]
            if sel.size == 0:
                continue
            asc = p.u[-1] >= p.u[0]
            uu = p.u if asc else p.u[::-1]
            ff = p.phi1 if asc else p.phi1[::-1]
            k = np.clip(np.searchsorted(uu, sel, side="right") - 1, 0, len(uu) - 2)
            a, b = ff[k], ff[k + 1]
            ua, ub = uu[k], uu[k + 1]
            # a point exactly on a knot: take the knot
            exact_a, exact_b = sel == ua, sel == ub
            ta, tb, tu, tc, fa, fb = tasks[p.segment]
            lo_x = np.where(exact_a, a, np.where(exact_b, b, np.minimum(a, b)))
            hi_x = np.where(exact_a, a, np.where(exact_b, b, np.maximum(a, b)))
            ta.append(lo_x)
            tb.append(hi_x)
            tu.append(sel)
            tc.append(np.full(sel.shape, p.curve))
            # the values at the brackets' ends: the knots' u (a run's end at a segment's end is that end)
            fa.append(np.where(lo_x == a, ua, ub) - sel)
            fb.append(np.where(hi_x == a, ua, ub) - sel)
        U, S, F, K = [], [], [], []
        for seg, (ta, tb, tu, tc, fa, fb) in tasks.items():
            if not ta:
                continue
            a, b, uj = np.concatenate(ta), np.concatenate(tb), np.concatenate(tu)
            K.append(np.concatenate(tc))
            root = a.copy()
            open_ = a != b
            target = uj[open_]
            root[open_] = bracketed_roots(
                lambda x: self._on_segment(seg, self.contact_on_segment(seg, x, pose=False)[0]) - target,
                a[open_], b[open_], np.concatenate(fa)[open_], np.concatenate(fb)[open_], xtol=CONTACT_XTOL)
            U.append(uj)
            S.append(np.full(uj.shape, seg))
            F.append(root)
        if not U:
            empty = np.zeros(0)
            return Contacts(empty, empty.astype(int), empty.astype(int), empty, empty, empty, empty)
        u, seg, phi1, curve = np.concatenate(U), np.concatenate(S), np.concatenate(F), np.concatenate(K)
        order = np.lexsort((phi1, u))
        u, seg, phi1, curve = u[order], seg[order], phi1[order], curve[order]
        # the same contact reached from two pieces (a junction or a turning point): keep one
        dup = np.r_[False, (np.diff(u) == 0.0) & (np.abs(np.diff(phi1)) < 1e-9)]
        u, phi1, curve = u[~dup], phi1[~dup], curve[~dup]
        seg = self.tooth.segment_index(u)          # a junction point belongs to the segment above it
        first = np.r_[True, np.diff(u) != 0.0]
        idx = np.arange(len(u))
        start = np.maximum.accumulate(np.where(first, idx, 0))
        branch = idx - start + 1
        x1, y1 = self.tooth.point(u)
        x2, y2 = to_s2(self.wave.kinematics(phi1), x1, y1)
        return Contacts(u, seg, branch, self.wave.phi_of_phi1(phi1), phi1, x2, y2, curve)

    # -- zones ---------------------------------------------------------------------------------------------
    def zones(self, pieces: list[Piece]) -> Zones:
        by_seg = []
        for seg in range(3):
            by_seg.append(measure_covered([p.u_range for p in pieces if p.segment == seg], 1))
        secondary = measure_covered([p.u_range for p in pieces], 2)
        spans = [tuple(self.wave.phi_of_phi1(np.array([p.phi1[0], p.phi1[-1]]))) for p in pieces]
        union = union_intervals(spans)
        gaps = [(union[i][1], union[i + 1][0]) for i in range(len(union) - 1)]
        widest = max(gaps, key=lambda g: g[1] - g[0]) if gaps else None
        return Zones(
            conjugate_length=float(sum(by_seg)),
            by_segment=tuple(by_seg),
            secondary_length=secondary,
            blank_zone=float(widest[1] - widest[0]) if widest else 0.0,
            blank_between=widest,
            contact_poses=float(sum(b - a for a, b in union)),
            pose_intervals=tuple(union),
        )


def _join_at_junctions(pieces: list[Piece]) -> list[Piece]:
    """One curve id for runs of neighbouring segments that meet at a junction (the same u and pose)."""
    parent = {p.curve: p.curve for p in pieces}

    def find(c):
        while parent[c] != c:
            c = parent[c]
        return c

    ends = [(p.curve, p.segment, float(p.u[i]), float(p.phi1[i])) for p in pieces for i in (0, -1)]
    for c1, s1, u1, f1 in ends:
        for c2, s2, u2, f2 in ends:
            if abs(s1 - s2) == 1 and u1 == u2 and abs(f1 - f2) < 1e-9:
                parent[find(c1)] = find(c2)
    return [replace(p, curve=find(p.curve)) for p in pieces]


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs of True as (first, last) indices."""
    m = np.r_[False, mask, False].astype(int)
    d = np.diff(m)
    starts, ends = np.nonzero(d == 1)[0], np.nonzero(d == -1)[0] - 1
    return list(zip(starts.tolist(), ends.tolist()))
