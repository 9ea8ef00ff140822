"""The contact pieces and zones of the right flank (MODEL.md §5), as the engine (`batch`) finds them.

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
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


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
