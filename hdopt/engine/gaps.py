"""The gap of a batch's designs against one CS profile, from either of two sources behind one interface
(what `backlash.profile_backlash` and `derivatives.batch_grad` read):

    src = ExactGap(ds, prof, tables)         # "fitted", "given": double circular arcs, the exact gap
    src = SampledGap(ds, tables)             # "conjugate": the gap from the FS flank's samples

Each is built in its constructor and frozen after it (no attribute set later; its arrays read-only). Both
offer `at(rd, phi1)` (gap_R, mm, of design rd[i] at pose phi1[i]; NaN: not engaged), `overlap(rd, phi1)`
(the common radial span of FS flank and CS), `zoom(rd, phi1)` (what `backlash.least_gaps` zooms on: the
exact source the gap with its slope, the sampled one the gap), `pairs(rd, pose)` (the gap at the tooth
pairs' poses, and the fields the derivatives record of it) and `curve(dd)` (the gap over the gap grid),
and the CS spans `lo`, `hi` (nd,). The exact source also gives the active point's fields (`fields`:
`gap.fitted_gap`), the sampled one its samples `su` (nd, n_gap_flank) and the active candidate
(`active`: `gap.active_candidate`).

What they need of the batch (its kinematics `kin`, `kin_rows`, `pair_phi1`, its tooth fields `tooth`,
`flank_point`, r_c, l3, the shared pose grids) they read from the provider passed in, a `grid.Designs`;
nothing is set on it. The formula functions are the model's (`model.gap`); the numbers are those the
batch computed before the sources existed, in the same blocks of rows.
"""
from __future__ import annotations

import numpy as np

from ..model.gap import (
    active_candidate,
    fitted_gap,
    fitted_overlap,
    gap_candidates,
    sampled_gap,
    sampled_overlap,
)
from ..model.wave import Kinematics, to_s2

GAP_BLOCK = 4096           # (design, pose) rows of the exact gap per block: 4096 x ~60 candidates, ~2 MB an array
SAMPLED_BLOCK = 1024       # rows of the sampled gap per block: 1024 x n_gap_flank samples
SAMPLED_SCREEN = 256       # rows from which the sampled gap screens out the poses not engaged (its fixed cost
                           # is some 100 vectorised calls; a row not worked out saves n_gap_flank samples)


def take(kin: Kinematics, idx) -> Kinematics:
    """The kinematics kin at elements idx (each field indexed alike)."""
    return Kinematics(*(None if f is None else f[idx] for f in kin))


def column(kin: Kinematics) -> Kinematics:
    """The kinematics kin as a column (each field (n, 1)), to broadcast against a row's samples."""
    return Kinematics(*(None if f is None else f[:, None] for f in kin))


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class GapSource:
    """What both sources share: the provider (a `grid.Designs`), frozen after the constructor."""

    __slots__ = ("batch",)

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is built in its constructor: {name} cannot be set")

    def _init(self, **fields) -> None:
        for name, value in fields.items():
            object.__setattr__(self, name, value)

    def pair_rows(self, dd):
        """(rows, pose): every tooth pair's pose (j, then -j) of the designs dd, design after design."""
        n = 2 * len(self.batch.sh.phi_j)
        return np.repeat(dd, n), np.tile(np.arange(n), len(dd))


class ExactGap(GapSource):
    """The exact gap against the double-arc CS flanks of profile prof ("fitted", "given"): tables (a
    `FlankTable` or None per design; a design without one takes another's, unused), their pieces' constants
    K (nd, 3, 5), tangent radii rt (nd, 2) and spans lo, hi (nd,)."""

    __slots__ = ("K", "hi", "lo", "prof", "rt")

    def __init__(self, batch, prof: str, tables):
        dummy = next(t for t in tables if t is not None)
        tabs = [t if t is not None else dummy for t in tables]
        self._init(batch=batch, prof=prof,
                   K=_frozen(np.array([t.constants for t in tabs])), rt=_frozen(np.array([t.r_tangent for t in tabs])),
                   lo=_frozen(np.array([t.span[0] for t in tabs])), hi=_frozen(np.array([t.span[1] for t in tabs])))

    def fields(self, rd, kin, keys=("gap", "overlap")) -> dict:
        """`gap.fitted_gap` (the fields keys) of design rd[i] at the pose of kin[i], in blocks of GAP_BLOCK rows."""
        b, out = self.batch, []
        for b0 in range(0, len(rd), GAP_BLOCK):
            sl = slice(b0, b0 + GAP_BLOCK)
            r = rd[sl]
            out.append(fitted_gap(b.tooth(r), take(kin, sl), self.K[r], self.rt[r], self.lo[r], self.hi[r], keys))
        return {k: out[0][k] if len(out) == 1 else np.concatenate([o[k] for o in out]) for k in keys}

    def gap(self, rd, kin):
        """gap_R (mm) of design rd[i] at the pose of kin[i] (NaN: not engaged)."""
        return self.batch.r_c[rd] * self.fields(rd, kin)["gap"]

    def at(self, rd, phi1):
        """gap_R (mm) of design rd[i] at pose phi1[i]."""
        return self.gap(rd, self.batch.kin(phi1, rd))

    def overlap(self, rd, phi1):
        """`gap.fitted_overlap` of designs rd at poses phi1."""
        b = self.batch
        return fitted_overlap(b.tooth(rd), b.kin(phi1, rd), self.lo[rd], self.hi[rd])

    def zoom(self, rd, phi1):
        """(gap_R (mm), d gap_R / d phi1) of designs rd at poses phi1."""
        r_c = self.batch.r_c[rd]
        out = self.fields(rd, self.batch.kin(phi1, rd), ("gap", "slope"))
        return r_c * out["gap"], r_c * out["slope"]

    def pairs(self, rd, pose):
        """(gap_R (mm), {"u", "kind"}: the active points) of designs rd at the tooth pairs' poses pose."""
        ex = self.fields(rd, self.batch.kin_rows("kin_pairs", rd, pose), ("gap", "u", "seg", "kind"))
        return self.batch.r_c[rd] * ex["gap"], {k: ex[k] for k in ("u", "kind")}

    def curve(self, dd):
        """(len(dd), n_gap_pose): gap_R (mm) of the designs dd over the gap grid."""
        ng = len(self.batch.sh.gap_grid)
        rd = np.repeat(dd, ng)
        return self.gap(rd, self.batch.kin_rows("kin_gap", rd, np.tile(np.arange(ng), len(dd)))).reshape(len(dd), ng)


class SampledGap(GapSource):
    """The gap against the conjugate CS tables (a `FlankTable` or None per design) from the FS flank
    samples: n_gap_flank points uniform in u (su (nd, n), their points x1, y1), the CS spans lo, hi (NaN:
    no table)."""

    __slots__ = ("hi", "lo", "su", "tables", "x1", "y1")

    def __init__(self, batch, tables):
        n_u = batch.sh.numerics.n_gap_flank
        su = np.linspace(0.0, batch.T["l3"], n_u, axis=-1)
        _, x1, y1 = batch.flank_point(np.repeat(np.arange(batch.nd)[:, None], n_u, axis=1), su)
        self._init(batch=batch, tables=tuple(tables), su=_frozen(su), x1=_frozen(x1), y1=_frozen(y1),
                   lo=_frozen(np.array([t.span[0] if t is not None else np.nan for t in tables])),
                   hi=_frozen(np.array([t.span[1] if t is not None else np.nan for t in tables])))

    def xy(self, rd, kin):
        """The flank samples of designs rd in S2 at the poses of kin (one a row: `kin` of rd's poses)."""
        return to_s2(column(kin), self.x1[rd], self.y1[rd])

    def theta(self, r):
        """theta_at(R, rows) of `gap.gap_candidates`: the conjugate CS of design r[rows[i]] at radii R[i], a
        design's rows at a time (a slice of them where they come design after design, as they do here)."""
        def theta_at(R, rows):
            th = np.empty_like(R)
            rr = r[rows]
            if rr.size == 0:
                return th
            ordered = bool(np.all(rr[1:] >= rr[:-1]))
            order = None if ordered else np.argsort(rr, kind="stable")
            key = rr if ordered else rr[order]
            cuts = np.concatenate(([0], np.flatnonzero(key[1:] != key[:-1]) + 1, [len(key)]))
            for a, b in zip(cuts[:-1], cuts[1:]):
                at = slice(a, b) if ordered else order[a:b]
                th[at] = self.tables[key[a]].theta_at(R[at])
            return th
        return theta_at

    def at(self, rd, phi1):
        """gap_R (mm) of design rd[i] at pose phi1[i] against its conjugate CS, from the flank samples
        (`gap.gap_candidates`; NaN: not engaged), in blocks of rows. The samples lie on the flank, within
        its radial span (`gap.fitted_overlap`, closed form): the poses where that misses the CS's span by
        more than rounding are not engaged, and their samples are not worked out (from SAMPLED_SCREEN rows)."""
        b = self.batch
        kin = b.kin(phi1, rd)
        near = (np.nonzero(fitted_overlap(b.tooth(rd), kin, self.lo[rd], self.hi[rd]) >= -1e-9)[0]
                if len(rd) >= SAMPLED_SCREEN else np.arange(len(rd)))
        out = np.full(len(rd), np.nan)
        for b0 in range(0, len(near), SAMPLED_BLOCK):
            at = near[b0:b0 + SAMPLED_BLOCK]
            r = rd[at]
            x2, y2 = self.xy(r, take(kin, at))
            out[at] = sampled_gap(x2, y2, self.lo[r], self.hi[r], self.theta(r), b.r_c[r])
        return out

    def zoom(self, rd, phi1):
        """The gap (mm) of designs rd at poses phi1 (the samples have no slope)."""
        return self.at(rd, phi1)

    def overlap(self, rd, phi1):
        """The common radial span of the flank samples and the conjugate CS of designs rd at poses phi1."""
        return sampled_overlap(*self.xy(rd, self.batch.kin(phi1, rd)), self.lo[rd], self.hi[rd])

    def active(self, rd, phi1):
        """(kind, index) of the candidate that is the sampled gap of design rd[i] at pose phi1[i]
        (`gap.active_candidate`), and the samples' radii R (n, n_gap_flank) there."""
        kin = self.batch.kin(phi1, rd)
        kind, idx, R = np.zeros(len(rd), int), np.zeros(len(rd), int), np.zeros((len(rd), self.x1.shape[1]))
        for b0 in range(0, len(rd), SAMPLED_BLOCK):
            sl = slice(b0, b0 + SAMPLED_BLOCK)
            r = rd[sl]
            x2, y2 = self.xy(r, take(kin, sl))
            kind[sl], idx[sl] = active_candidate(*gap_candidates(x2, y2, self.lo[r], self.hi[r], self.theta(r)))
            R[sl] = np.hypot(x2, y2)
        return kind, idx, R

    def pairs(self, rd, pose):
        """(gap_R (mm), {}: nothing more to record) of designs rd at the tooth pairs' poses pose."""
        return self.at(rd, self.batch.pair_phi1(rd, pose)), {}

    def curve(self, dd):
        """(len(dd), n_gap_pose): gap_R (mm) of the designs dd over the gap grid."""
        grid = self.batch.sh.gap_grid
        return self.at(np.repeat(dd, len(grid)), np.tile(grid, len(dd))).reshape(len(dd), len(grid))
