"""The parameter map: config key → Design field → symbolic parameter, each value beside its rate.

This is the one place where the user's degrees, micrometres and coefficients become the core's
millimetres and radians. Every continuous key of the gear, flexspline and circular sections sets one
Design field (`FIELDS`): a `Linear` field is scale · value of its key (γ = π/180 · gamma_deg,
fs_offset = 1e-3 · flank_offset_um, taper = 1e-3 · face.taper_um_per_mm, ...); `W0` is w0, the config's gear.w0 (mm) or
w0* · m · (Zc − Zf) / 2, so gear.module moves both m and w0. Each entry gives the value `design_from`
puts in the Design and its rates d field / d key (`design_rates`) from the same terms. The Design
fields are the names of the derivatives' parameters too (`derivatives.symbolic.SymbolicModel.fields`:
rho_a, rho_f, gamma and any of `EXTRA_FIELDS`), so the chain rule from the model's parameters to the
config's keys is `design_rates`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from ..model.design import Design

CENTRES_KEYS = ("r1", "c1", "e1", "r2", "c2", "e2", "ha", "hf", "mu_s", "mu_t")
DESIGN_SECTIONS = ("gear", "flexspline", "circular")


def with_values(sections: dict[str, dict], values: dict[str, float] | None) -> dict[str, dict]:
    """The sections' values with `values` ({config key: value}, e.g. "gear.w0_coefficient") in place."""
    if not values:
        return sections
    sections = {k: dict(v) for k, v in sections.items()}
    for key, v in values.items():
        sec, name = key.split(".", 1)
        sections[sec][name] = v
    return sections


@dataclass(frozen=True)
class Linear:
    """A Design field that is scale · the value of one config key (default: the value where the section
    lacks the key)."""

    field: str                      # the Design field (and the derivatives' parameter), mm or rad
    key: str                        # the config key, in its unit (mm, deg, um, a coefficient)
    scale: float                    # d field / d key
    default: float | None = None    # the key's value where a section leaves it out (None: required)

    def value(self, sections: dict[str, dict]) -> float:
        """The field of the sections' values."""
        sec, name = self.key.split(".", 1)
        v = sections[sec][name] if self.default is None else sections.get(sec, {}).get(name, self.default)
        return v * self.scale

    def rates(self, sections: dict[str, dict]) -> dict[str, float]:
        """{config key: d field / d key} at the sections' values."""
        return {self.key: self.scale}


@dataclass(frozen=True)
class W0:
    """The radial deformation w0 (mm): gear.w0 where the config gives it, else
    w0* · m · (Zc − Zf) / 2 of gear.w0_coefficient and gear.module."""

    field: str = "w0"

    def value(self, sections: dict[str, dict]) -> float:
        """w0 of the sections' values, mm."""
        g = sections["gear"]
        if g["w0"] is not None:
            return g["w0"]
        return g["w0_coefficient"] * g["module"] * (g["z_circular"] - g["z_flexspline"]) / 2.0

    def rates(self, sections: dict[str, dict]) -> dict[str, float]:
        """{config key: d w0 / d key} at the sections' values (gear.w0: 1; else in w0* and m)."""
        g = sections["gear"]
        if g["w0"] is not None:
            return {"gear.w0": 1.0}
        half_dz = (g["z_circular"] - g["z_flexspline"]) / 2.0
        return {"gear.w0_coefficient": g["module"] * half_dz, "gear.module": g["w0_coefficient"] * half_dz}


DEG = math.pi / 180.0      # rad per degree: x * DEG is math.radians(x), bit for bit
# the Design field each continuous config key sets, in the order of the Design's fields
FIELDS = (
    Linear("m", "gear.module", 1.0), W0(),
    Linear("ha", "flexspline.addendum", 1.0), Linear("hf", "flexspline.dedendum", 1.0),
    Linear("ks", "flexspline.thickness_ratio", 1.0), Linear("tb", "flexspline.tangent_above", 1.0),
    Linear("tc", "flexspline.tangent_below", 1.0), Linear("rim", "flexspline.rim", 1.0),
    Linear("rho_a", "flexspline.rho_a", 1.0), Linear("rho_f", "flexspline.rho_f", 1.0),
    Linear("gamma", "flexspline.gamma_deg", DEG),
    Linear("ha_c", "circular.addendum", 1.0), Linear("hf_c", "circular.dedendum", 1.0),
    Linear("fs_offset", "flexspline.flank_offset_um", 1e-3, default=0.0),
    Linear("cs_offset", "circular.flank_offset_um", 1e-3, default=0.0),
    Linear("taper", "face.taper_um_per_mm", 1e-3, default=0.0),     # mm per mm; no face section: 0
)
# every key the map knows: the continuous design keys (`sections.continuous_keys`) but the face's geometry
# (width, design_section, diaphragm_distance: they place the sections, `model.face.Face`, and set no field)
FACE_GEOMETRY_KEYS = ("face.width", "face.design_section", "face.diaphragm_distance")
MAPPED_KEYS = ("gear.module", "gear.w0_coefficient", "gear.w0",
               *(p.key for p in FIELDS if isinstance(p, Linear) and p.key != "gear.module"))


def design_from(sections: dict[str, dict], values: dict[str, float] | None = None) -> Design:
    """The Design of the sections' values (`Config.sections`) with `values` ({config key: value}, e.g.
    "gear.w0_coefficient") in place of theirs: the continuous fields from `FIELDS`, the rest as given
    (the centre-based construction's radii r1, r2 in place of rho_a, rho_f)."""
    s = with_values(sections, values)
    g, f, c = (s[k] for k in DESIGN_SECTIONS)
    continuous = {p.field: p.value(s) for p in FIELDS}
    centres = tuple(f[k] for k in CENTRES_KEYS) if f["construction"] == "centres" else None
    if centres:
        continuous["rho_a"], continuous["rho_f"] = f["r1"], f["r2"]
    given = c.get("given") if c.get("profile") == "given" else None
    given_cs = None if given is None else (*given["concave"]["centre"], given["concave"]["radius"],
                                           *given["convex"]["centre"], given["convex"]["radius"])
    return Design(**continuous, z_f=g["z_flexspline"], z_c=g["z_circular"], wave_generator=g["wave_generator"],
                  kinematics=g["kinematics"], centres=centres, given_cs=given_cs)


def design_rates(sections: dict[str, dict], keys, values: dict[str, float] | None = None) -> dict[str, list[float]]:
    """{Design field: [d field / d key for each key]} of the fields that the config keys move, in the order
    of `FIELDS`, at the sections' values with `values` in place: `design_from`'s derivative."""
    unknown = [k for k in keys if k not in MAPPED_KEYS]
    if unknown:
        raise ValueError(f"{unknown} not continuous design keys (the map's: {', '.join(MAPPED_KEYS)})")
    s = with_values(sections, values)
    out: dict[str, list[float]] = {}
    for p in FIELDS:
        rates = p.rates(s)
        if any(k in rates for k in keys):
            out[p.field] = [rates.get(k, 0.0) for k in keys]
    return out


def face_from(sections: dict[str, dict], values: dict[str, float] | None = None):
    """The face (`model.face.Face`) of the sections' values with `values` in place; None without a face
    section (planar)."""
    from ..model.face import Face               # numpy: not before a config is read (fail fast)

    f = with_values(sections, values).get("face")
    if f is None:
        return None
    design_z = f["width"] / 2.0 if f.get("design_section") is None else f["design_section"]
    return Face(f["width"], f["sections"], design_z, f.get("diaphragm_distance"),
                f.get("taper_um_per_mm", 0.0) * 1e-3)


def section_rates(sections: dict[str, dict], keys, values: dict[str, float] | None = None,
                  k: int | None = None) -> dict[str, list[float]]:
    """{Design field: [d field / d key for each key]} of the design section (k None) or of the face's section
    k, at the sections' values with `values` in place: the fields the design keys move (`design_rates`; the
    face's geometry keys move none of the design section's), and a section's `model.face.SECTION_FIELDS`,
    w0_scale = 1 + z_k / L and fs_shift = taper z_k with z_k = k width / (n - 1) - design_section."""
    mapped = [key for key in keys if key not in FACE_GEOMETRY_KEYS]
    out = {field: [0.0] * len(keys) for field in design_rates(sections, mapped, values)}
    for field, rates in design_rates(sections, mapped, values).items():
        for key, r in zip(mapped, rates):
            out[field][keys.index(key)] = r
    if k is None:
        return out
    face = face_from(sections, values)
    z, at = float(face.z[k]), k / (face.n - 1)          # z_k, and dz_k / d width
    dz = {"face.width": at, "face.design_section": -1.0}
    moves = {"fs_shift": {"face.taper_um_per_mm": 1e-3 * z, **{key: face.taper * v for key, v in dz.items()}}}
    if face.L is not None:
        moves["w0_scale"] = {"face.diaphragm_distance": -z / face.L ** 2, **{key: v / face.L for key, v in dz.items()}}
    for field, rates in moves.items():
        row = [rates.get(key, 0.0) for key in keys]
        if any(row):
            out[field] = row
    return out


def given_arcs(circles) -> dict:
    """circular.given's arcs of the circles (K1x, K1y, R1, K2x, K2y, R2) of a CS flank (`Design.given_cs`)."""
    return {"concave": {"radius": float(circles[2]), "centre": [float(v) for v in circles[0:2]]},
            "convex": {"radius": float(circles[5]), "centre": [float(v) for v in circles[3:5]]}}
