"""A gap model of one analysis at any poses, straight from the model's closed forms (`hdopt.model.gap`):
the tests' independent way to the gap the engine works out in its batches."""
from __future__ import annotations

import numpy as np

from hdopt.model.gap import (
    active_candidate,
    fitted_gap,
    fitted_overlap,
    gap_candidates,
    sampled_gap,
    sampled_overlap,
)
from hdopt.model.profile import FlexsplineTooth
from hdopt.model.spline import FlankTable
from hdopt.model.wave import NeutralCurve, to_s2


class GapModel:
    """The right flank's gap against one CS flank, at any poses: exact against the fitted CS
    (`fitted_gap`), on n_u flank samples against the conjugate CS (a table of points: `gap_candidates`)."""

    def __init__(self, tooth: FlexsplineTooth, wave: NeutralCurve, cs: FlankTable, r_c: float, n_u: int):
        self.tooth, self.wave, self.cs, self.r_c = tooth, wave, cs, r_c
        self.exact = getattr(cs, "constants", None) is not None
        self.u = np.linspace(0.0, tooth.l3, n_u)
        self.x1, self.y1 = tooth.point(self.u)

    def _flank_xy(self, phi1):
        """x2, y2 (n_pose, n_u) of the FS samples at poses phi1."""
        kin = self.wave.kinematics(np.asarray(phi1, dtype=float)[:, None])
        return to_s2(kin, self.x1[None, :], self.y1[None, :])

    def _flank_s2(self, phi1, angles: bool = True):
        """R (n_pose, n_u) of the FS samples at poses phi1 and, with angles, their theta."""
        x2, y2 = self._flank_xy(phi1)
        return np.hypot(x2, y2), (np.arctan2(x2, y2) if angles else None)

    def fitted(self, phi1) -> dict:
        """`fitted_gap` at poses phi1 (the fitted CS only)."""
        cs = self.cs
        kin = self.wave.kinematics(np.atleast_1d(np.asarray(phi1, dtype=float)))
        return fitted_gap(self.tooth, kin, cs.constants, cs.r_tangent, *cs.span)

    def gap_slope(self, phi1):
        """(gap_R (mm), d gap_R / d phi1 (mm per rad)) at poses phi1, against the fitted CS."""
        ex = self.fitted(phi1)
        return self.r_c * ex["gap"], self.r_c * ex["slope"]

    def overlap(self, phi1):
        """Length of the common radial span (negative: no overlap)."""
        if self.exact:
            kin = self.wave.kinematics(np.atleast_1d(np.asarray(phi1, dtype=float)))
            return fitted_overlap(self.tooth, kin, *self.cs.span)
        return sampled_overlap(*self._flank_xy(np.atleast_1d(phi1)), *self.cs.span)

    def candidates(self, phi1):
        """The values the gap is the least of, at poses phi1 (rad): see `gap_candidates`."""
        phi1 = np.atleast_1d(np.asarray(phi1, dtype=float))
        x2, y2 = self._flank_xy(phi1)
        lo_cs, hi_cs = self.cs.span
        return gap_candidates(x2, y2, lo_cs, hi_cs, lambda R, rows: self.cs.theta_at(R))

    def gap(self, phi1):
        """gap_R at poses phi1 (mm), NaN where the flanks share no radius."""
        if self.exact:
            return self.r_c * self.fitted(phi1)["gap"]
        x2, y2 = self._flank_xy(np.atleast_1d(np.asarray(phi1, dtype=float)))
        return sampled_gap(x2, y2, *self.cs.span, lambda R, rows: self.cs.theta_at(R), self.r_c)

    def active(self, phi1):
        """For each pose: (kind, index) of the candidate that is the gap (see `candidates`; the sampled
        gap only)."""
        cands, engaged = self.candidates(phi1)
        kind, idx = active_candidate(cands, engaged)
        return [(cands[k][0], int(i)) for k, i in zip(kind, idx)]
