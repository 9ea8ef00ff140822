"""The contact condition of MODEL.md §5 in closed form, and the contacts' data.

For a fixed pose the conjugate condition has a closed form on every segment (see `engine.conjugate`):
`segment_contact` gives a segment's contact point u(phi1) in any array namespace; `centre_velocity` the
relative velocity of an arc's centre; `hidden_intervals` the pose intervals that may hide a run of
contacts between grid poses."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .wave import velocity_s1

HALF_PI = 0.5 * math.pi


END_KINDS = ("seg_lo", "seg_hi", "band_lo", "band_hi")


@dataclass(frozen=True)
class Contacts:
    """Every contact on a set of flank points, ordered by (u, phi); branch 1 is the primary."""

    u: np.ndarray
    segment: np.ndarray
    branch: np.ndarray
    phi: np.ndarray
    phi1: np.ndarray
    x2: np.ndarray
    y2: np.ndarray
    curve: np.ndarray | None = None     # the contact curve of each contact (Piece.curve)


TURN_STEP = 0.2      # rad: an arc's centre velocity turning more than this between two poses is looked into


def hidden_intervals(terms, H, grid, jump, turn=None):
    """The pose intervals that may hide a whole run of contacts: both ends outside (H < 0, H the least of
    the four `margin_terms`), one of them in the band, and in between the contact crosses an end of the
    segment, moves more than the segment's length `jump` (it may cross the whole segment), or the arc's
    centre velocity turns by more than TURN_STEP (`centre_velocity`: its angle `turn` on the grid; None
    for the line).
    terms: (4, n) on the poses grid (n,); jump: a scalar, or per interval (n - 1,)."""
    sgn = np.sign(np.nan_to_num(terms[:2], nan=0.0))
    crosses = np.any(sgn[:, :-1] * sgn[:, 1:] < 0, axis=0)
    jumps = np.abs(np.diff(terms[0])) > jump
    if turn is not None:
        jumps |= np.abs((np.diff(turn) + math.pi) % (2.0 * math.pi) - math.pi) > TURN_STEP
    in_band = np.nan_to_num(terms[2:].min(axis=0), nan=-1.0) >= 0.0
    return ((crosses | jumps) & ~(H[:-1] >= 0.0) & ~(H[1:] >= 0.0) & (in_band[:-1] | in_band[1:])
            & (np.diff(grid) > 1e-12))


def centre_velocity(seg: int, t, kin, xp=np, v=None):
    """(A, B): the relative velocity in S1, per radian of phi1, of the centre of arc seg (0 or 2) of tooth t.
    The arc's contact normal is along it: where it passes near zero (the instantaneous centre near the
    arc's centre) its direction turns by about pi within a small change of pose, and the contact may sweep
    the whole arc and come back between two poses of a grid."""
    vx, vy = velocity_s1(kin, xp) if v is None else v
    centre = t.O_a if seg == 0 else t.O_f
    return kin.dbeta * centre[1] + vx, vy - kin.dbeta * centre[0]


def segment_contact(seg: int, t, kin, mid, xp=np, point: bool = True):
    """(u, x1, y1): the contact of segment seg of tooth t at the pose of `kin`, in closed form (without
    point: (u, None, None), for the root finders, which read u only).

    Arcs: the root psi of A cos psi + B sin psi = 0 within pi/2 of the arc's middle angle `mid` (a
    constant that only selects the root; or (mid, cos mid, sin mid), where they are worked out already);
    the line: linear in its parameter. u may lie outside the segment, and x1, y1 continue the segment's
    circle or line there. Any namespace `xp`.
    """
    vx, vy = velocity_s1(kin, xp)
    if seg == 1:
        sg, cg = xp.sin(t.gamma), xp.cos(t.gamma)
        s = cg * t.B[1] - sg * t.B[0] + (cg * vx + sg * vy) / kin.dbeta
        return (t.l1 + s, t.B[0] + s * sg, t.B[1] - s * cg) if point else (t.l1 + s, None, None)
    centre = t.O_a if seg == 0 else t.O_f
    A, B = centre_velocity(seg, t, kin, xp, (vx, vy))
    mid, cm, sm = mid if isinstance(mid, tuple) else (mid, xp.cos(mid), xp.sin(mid))
    P = A * cm + B * sm
    Q = B * cm - A * sm
    psi = mid + xp.arctan2(-P * xp.sign(Q), xp.abs(Q))
    u = t.rho_a * (t.psi_a - psi) if seg == 0 else t.l2 + t.rho_f * (psi - t.gamma)
    if not point:
        return u, None, None
    if seg == 0:
        return u, centre[0] + t.rho_a * xp.cos(psi), centre[1] + t.rho_a * xp.sin(psi)
    return u, centre[0] - t.rho_f * xp.cos(psi), centre[1] - t.rho_f * xp.sin(psi)


def conjugate_residual(tooth, wave, u, phi1):
    """The conjugate condition f(u, phi1) = n1 . (W21^T dM21/dphi1 r1) evaluated from r1(u), n1(u) and the
    motion of the wave generator (mm per rad): zero at a contact (MODEL.md §5)."""
    x, y, nx, ny = tooth.point_normal(u)
    kin = wave.kinematics(np.asarray(phi1, dtype=float))
    vx, vy = velocity_s1(kin)
    return nx * (kin.dbeta * y + vx) + ny * (vy - kin.dbeta * x)
