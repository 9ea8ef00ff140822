"""DXF export of the tooth pair (ezdxf): the flexspline tooth, the conjugate and the fitted circular spline.

Layers: FS (the undeformed flexspline tooth, both flanks, tip and root, arcs as true ARCs with the exact
radii), CS_CONJUGATE (the conjugate CS flanks as dense polylines), CS_FITTED (the fitted double arc as
ARCs and LINEs with its tip and root lands), CS_GIVEN (a given CS). Millimetres; both gears centred at the
origin, the tooth (space) under study on +y.

With a face (MODEL.md §12, `face_teeth`): each section's flexspline tooth on its own layer `FS_Z<z>`, z the
section's axial position from the design section in mm written with its sign, `f"{z:+g}"` (FS_Z-4, FS_Z+0,
FS_Z+2.5), the tooth of the section's Design (`FlexsplineTooth.from_design`: moved by its taper's shift
along -y1, its tip and root lands about the moved tooth's centre). The one CS every section meshes with
is drawn once, on the layer of the profile the face holds: CS_FITTED (the design section's fitted CS) or
CS_GIVEN.
"""
from __future__ import annotations

import math
from pathlib import Path

import ezdxf

from ..engine.analysis import Analysis
from ..errors import ConfigError, InvalidDesign
from ..model.profile import FlexsplineTooth
from .results import atomic_write

LAYERS = {"FS": 5, "CS_CONJUGATE": 1, "CS_FITTED": 3, "CS_GIVEN": 6}


def _rot(p, a):
    """Rotate point p counterclockwise by a (rad) about the origin."""
    c, s = math.cos(a), math.sin(a)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


class _Sheet:
    """Entities on a layer, every one rotated by the same angle about the origin."""

    def __init__(self, msp, layer: str, angle: float):
        self.msp, self.layer, self.angle = msp, layer, angle

    def arc(self, centre, radius, start, end):
        """An arc counterclockwise from angle start to end (rad, from +x)."""
        d = math.degrees(self.angle)
        self.msp.add_arc(_rot(centre, self.angle), radius, math.degrees(start) + d, math.degrees(end) + d,
                         dxfattribs={"layer": self.layer})

    def line(self, a, b):
        self.msp.add_line(_rot(a, self.angle), _rot(b, self.angle), dxfattribs={"layer": self.layer})

    def polyline(self, pts):
        self.msp.add_lwpolyline([_rot(p, self.angle) for p in pts], dxfattribs={"layer": self.layer})


def section_layer(z: float) -> str:
    """The layer of the face section at z (mm from the design section): FS_Z-4, FS_Z+0, FS_Z+2.5."""
    return f"FS_Z{z + 0.0:+g}"


def face_teeth(d, face) -> list[tuple[str, FlexsplineTooth, object]]:
    """(layer, tooth, Design) of each section of the face (`model.face.Face`) of design d (the design
    section's), diaphragm side first; ConfigError naming a section without a tooth."""
    out = []
    for z, s in zip(face.z, face.sections(d)):
        try:
            out.append((section_layer(float(z)), FlexsplineTooth.from_design(s), s))
        except InvalidDesign as exc:
            raise ConfigError("face", f"section at z = {z:g} mm", f"has no tooth ({exc.rule}: {exc.detail})") from None
    return out


def _fs_tooth(sheet: _Sheet, t: FlexsplineTooth, d) -> None:
    """The flexspline tooth t of design d about its gear centre: S1 shifted by (0, r_m); its tip and root
    lands about the centre moved with the tooth (by -fs_shift along y1)."""
    sh = lambda p: (p[0], p[1] + t.r_m)                          # noqa: E731
    mirror = lambda p: (-p[0], p[1])                             # noqa: E731
    Oa, Of, B, C, A, D = sh(t.O_a), sh(t.O_f), sh(t.B), sh(t.C), sh(t.A), sh(t.D)
    g, pa, pd = t.gamma, t.psi_a, t.psi_d
    # right flank: convex arc B -> A, tangent B - C, concave arc C -> D (centre O_f, points O_f - rho_f e)
    sheet.arc(Oa, t.rho_a, g, pa)
    sheet.line(B, C)
    sheet.arc(Of, t.rho_f, g + math.pi, pd + math.pi)
    # left flank: the mirror image (angles theta -> pi - theta, order reversed)
    sheet.arc(mirror(Oa), t.rho_a, math.pi - pa, math.pi - g)
    sheet.line(mirror(B), mirror(C))
    sheet.arc(mirror(Of), t.rho_f, -pd, -g)
    # tip land: the tip circle (Liu's construction: the tip line) between the two A
    if d.centres is None:
        o = (0.0, -d.fs_shift)
        th = math.atan2(A[1] - o[1], A[0])
        sheet.arc(o, math.hypot(A[0], A[1] - o[1]), th, math.pi - th)
        # root lands: from D to the axes of the neighbouring tooth spaces
        thd = math.atan2(D[1] - o[1], D[0])
        space = math.pi / 2 - math.pi / d.z_f
        sheet.arc(o, math.hypot(D[0], D[1] - o[1]), space, thd)
        sheet.arc(o, math.hypot(D[0], D[1] - o[1]), math.pi - thd, math.pi - space)
    else:
        sheet.line(A, mirror(A))
        sheet.line(D, (D[0] + 0.25 * math.pi * d.m, D[1]))
        sheet.line(mirror(D), (-D[0] - 0.25 * math.pi * d.m, D[1]))


def _cs_conjugate(sheet: _Sheet, a: Analysis) -> None:
    cs = a.conjugate_cs
    pts = list(zip(cs.x2, cs.y2))
    sheet.polyline(pts)
    sheet.polyline([(-x, y) for x, y in pts])


def _cs_fitted(sheet: _Sheet, a: Analysis, f=None) -> None:
    """A double-arc CS tooth space: the fitted CS (f None) or another one (the given CS)."""
    f = a.fitted_cs if f is None else f
    xi0, xi_top, xi_bot = f.xi
    K1, R1, K2, R2 = f.concave_centre, f.concave_radius, f.convex_centre, f.convex_radius
    P1, P2 = f.tangent_points
    mirror = lambda p: (-p[0], p[1])                             # noqa: E731
    # right flank: concave arc K1 + R1 e(xi), xi0 -> xi_top; line P1 - P2; convex arc K2 - R2 e(xi), xi0 -> xi_bot
    sheet.arc(K1, R1, xi0, xi_top)
    sheet.line(P1, P2)
    sheet.arc(K2, R2, xi0 + math.pi, xi_bot + math.pi)
    sheet.arc(mirror(K1), R1, math.pi - xi_top, math.pi - xi0)
    sheet.line(mirror(P1), mirror(P2))
    sheet.arc(mirror(K2), R2, -xi_bot, -xi0)
    # root land (band top) across the tooth space, tip lands (band bottom) to the CS tooth axes
    top = (K1[0] + R1 * math.cos(xi_top), K1[1] + R1 * math.sin(xi_top))
    bot = (K2[0] - R2 * math.cos(xi_bot), K2[1] - R2 * math.sin(xi_bot))
    tt, tb = math.atan2(top[1], top[0]), math.atan2(bot[1], bot[0])
    sheet.arc((0.0, 0.0), math.hypot(*top), tt, math.pi - tt)
    tooth_axis = math.pi / 2 - math.pi / a.design.z_c
    sheet.arc((0.0, 0.0), math.hypot(*bot), tooth_axis, tb)
    sheet.arc((0.0, 0.0), math.hypot(*bot), math.pi - tb, math.pi - tooth_axis)


def tooth_pair_dxf(a: Analysis, teeth: int | None = 1, sections=()):
    """An ezdxf document: `teeth` teeth (spaces) centred on +y; None: whole gears; sections: (layer, tooth,
    Design) of each face section (`face_teeth`), each on its layer."""
    doc = ezdxf.new("R2010", setup=True)
    doc.units = ezdxf.units.MM
    doc.header["$MEASUREMENT"] = 1
    for name, colour in LAYERS.items():
        doc.layers.add(name, color=colour)
    for k, (name, _, _) in enumerate(sections):
        doc.layers.add(name, color=10 + 20 * (k % 12))
    msp = doc.modelspace()
    d = a.design

    def copies(z):
        n = z if teeth is None else min(max(int(teeth), 1), z)
        return [2 * math.pi * (k - (n - 1) // 2) / z for k in range(n)]

    for ang in copies(d.z_f):
        _fs_tooth(_Sheet(msp, "FS", ang), a.tooth, a.design)
        for name, tooth, s in sections:
            _fs_tooth(_Sheet(msp, name, ang), tooth, s)
    for ang in copies(d.z_c):
        _cs_conjugate(_Sheet(msp, "CS_CONJUGATE", ang), a)
        if a.fitted_cs is not None:
            _cs_fitted(_Sheet(msp, "CS_FITTED", ang), a)
        if a.given_cs is not None:
            _cs_fitted(_Sheet(msp, "CS_GIVEN", ang), a, a.given_cs)
    return doc


def write_dxf(a: Analysis, path, teeth: int | None = 1, sections=()) -> Path:
    """The DXF of `tooth_pair_dxf`, written atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    doc = tooth_pair_dxf(a, teeth, sections)
    atomic_write(path, lambda tmp: doc.saveas(tmp))
    return path
