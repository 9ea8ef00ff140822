"""The face width (MODEL.md §12): every section of a cup flexspline against one fixed circular spline.

    res = analyse_face(cfg)                     # FaceResult: each section's metrics, the worst of each
    res.summary()                               # summary.json's `face` block

The fixed CS is the design section's fitted CS (held as a given CS, the mechanism of `hdopt tolerance`),
or the config's given CS where `analysis.cs_profile` is given. The sections (`model.face.Face`: w0_k and
the taper's shift of each) run in one batch of the engine against it, as the profile `given`; the CS flank
offset (circular.flank_offset_um) is applied once, to the held circles, as for any given CS.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from ..config import Config
from ..engine.analysis import PROFILE_METRICS, Analysis, analyse
from ..engine.batch import Batch
from ..engine.grid import Shared
from ..errors import ConfigError, InvalidDesign
from ..metrics import METRIC, worst_section
from ..model.design import Design, Numerics
from ..model.face import Face
from ..model.profile import FlexsplineTooth

FACE_PROFILE = "given"            # the engine's name of the fixed CS every section meshes with
# §7's metrics of a section: the flexspline's own (zones, load sharing, root) and those against the fixed CS
ZONE_METRICS = ("conjugate_length_mm", "conjugate_length_convex_mm", "conjugate_length_tangent_mm",
                "conjugate_length_concave_mm", "secondary_length_mm", "double_contact_length_mm", "blank_zone_deg",
                "contact_poses_deg", "teeth_in_contact", "root_stress_index")
SECTION_METRICS = ZONE_METRICS + PROFILE_METRICS


@dataclass(frozen=True)
class FaceResult:
    """The sections of a face against one fixed CS: the face, the CS's circles (K1x, K1y, R1, K2x, K2y, R2;
    S2, mm, before the CS flank offset), its source (`fitted` of the design section, or `given`), each
    section's Analysis (against the fixed CS, profile `given`) and its §7 metrics {metric: (n,) values} in
    reported units."""

    face: Face
    circles: tuple[float, ...]
    source: str
    analyses: tuple[Analysis, ...]
    metrics: dict[str, np.ndarray]

    @property
    def z(self) -> np.ndarray:
        """The sections' positions from the design section, mm."""
        return self.face.z

    @property
    def w0(self) -> np.ndarray:
        """The sections' radial deformations, mm."""
        return np.array([a.design.deflection for a in self.analyses])

    def worst(self) -> dict[str, tuple[float, float, int]]:
        """{metric: (value, z_mm, k)} of the worst section of each metric with a sense (MODEL.md §12)."""
        out = {}
        for name in SECTION_METRICS:
            sense = METRIC[name].sense
            if sense is None:
                continue
            k = worst_section(self.metrics[name], sense)
            out[name] = (float(self.metrics[name][k]), float(self.z[k]), k)
        return out

    def worst_index(self) -> int:
        """The section whose interference margin is the least (the tooth pair figure's)."""
        return self.worst()["interference_margin_um"][2]

    def summary(self) -> dict:
        """summary.json's `face` block (OUTPUTS.md): the sections with their metrics, and each
        "<metric>@face": {value, z_mm}."""
        f = self.face
        out = {"width_mm": f.width, "design_section_mm": f.design_section, "diaphragm_distance_mm": f.L,
               "taper_um_per_mm": f.taper * 1e3, "cs": self.source,
               "sections": [{"k": k, "z_mm": float(self.z[k]), "w0_mm": float(self.w0[k]),
                             **{m: _number(self.metrics[m][k]) for m in SECTION_METRICS}}
                            for k in range(f.n)]}
        for name, (value, z, _) in self.worst().items():
            out[f"{name}@face"] = {"value": _number(value), "z_mm": z}
        return out


def _number(v) -> float | None:
    """A metric's value for JSON: NaN (undefined there) as None."""
    v = float(v)
    return v if math.isfinite(v) else None


def held_circles(d: Design, numerics: Numerics, cs_profile: str, analysis: Analysis | None = None):
    """The circles (before the CS flank offset) of the CS the face of design d holds for every section: d's
    given CS where cs_profile is given, else d's fitted CS (from `analysis`, d's own, where d has no CS
    flank offset; else analysed again without it); the fit's InvalidDesign where d has no fitted CS.
    Raises InvalidDesign where d itself is invalid, ConfigError for a conjugate cs_profile."""
    if cs_profile == "conjugate":
        raise ConfigError("analysis.cs_profile", "conjugate", "a face holds one double-arc CS fixed for every "
                                                              "section: use fitted or given")
    if cs_profile == "given":
        return tuple(float(v) for v in d.given_cs)
    if analysis is None or d.cs_offset != 0.0:
        analysis = analyse(replace(d, given_cs=None, cs_offset=0.0), numerics, profiles=("fitted",))
    if analysis.fitted_cs is None:
        return analysis.fitted_error
    return tuple(float(v) for v in analysis.fitted_cs.circles)


def fixed_circles(cfg: Config, nominal: Analysis | None = None) -> tuple[tuple[float, ...], str]:
    """The circles of the CS every section meshes with (before the CS flank offset) and their source: the
    config's given CS where analysis.cs_profile is given, else the design section's fitted CS
    (`held_circles`; nominal: its planar analysis, if at hand)."""
    try:
        held = held_circles(cfg.design(), cfg.numerics(), cfg.analysis.cs_profile, nominal)
    except InvalidDesign as exc:
        raise ConfigError("flexspline", cfg.study_base(), f"the design section is invalid: {exc}") from None
    if isinstance(held, InvalidDesign):
        raise ConfigError("face", cfg.face.model_dump(), "the design section has no fitted CS to hold for the "
                                                         f"face ({held.rule}: {held.detail})")
    return held, ("given" if cfg.analysis.cs_profile == "given" else "fitted")


def mesh_rule(least_gap_um: float, margin_um: float) -> str | None:
    """The rule of a sample the engine analysed that still does not mesh with the fixed CS, None where it
    does: `flank_not_engaged` where its flank never engages (no least gap: no radius both flanks span at
    any pose), `margin_undefined` where it engages but has no margin (no pose at or beyond the contact
    basin's walls, MODEL.md §7)."""
    if not math.isfinite(least_gap_um):
        return "flank_not_engaged"
    if not math.isfinite(margin_um):
        return "margin_undefined"
    return None


def run_sections(designs: list[Design], numerics: Numerics, face: Face) -> tuple[list[Analysis], dict]:
    """The sections' designs in one batch of the engine against their given CS (full): each section's
    Analysis and {metric: (n,) values}; ConfigError naming the section where one has no tooth or mesh."""
    teeth = []
    shared = Shared(numerics, designs[0].z_f)
    for k, s in enumerate(designs):
        try:
            teeth.append(FlexsplineTooth.from_design(s))
            shared.wave_index(s)
        except InvalidDesign as exc:
            raise ConfigError("face", _where(face, k), f"section {k} has no valid tooth or wave generator "
                                                       f"({exc.rule}: {exc.detail})") from None
    res = Batch(shared, teeth, designs, profiles=(FACE_PROFILE,), full=True).run()
    for k in range(len(designs)):
        if k in res.invalid or k in res.errors[FACE_PROFILE]:
            why = res.invalid.get(k) or res.errors[FACE_PROFILE][k].rule
            raise ConfigError("face", _where(face, k), f"section {k} does not mesh ({why})")
    analyses = [Analysis(s, numerics, wave=shared.waves[shared.wave_index(s)], **res.parts[k])
                for k, s in enumerate(designs)]
    metrics = {m: np.asarray(res.metrics[(m, FACE_PROFILE if METRIC[m].per_profile else None)], dtype=float)
               for m in SECTION_METRICS}
    return analyses, metrics


def _where(face: Face, k: int) -> str:
    return f"section {k} at z = {face.z[k]:g} mm"


def analyse_face(cfg: Config, nominal: Analysis | None = None) -> FaceResult:
    """Every section of the config's face against one fixed CS (`fixed_circles`; nominal: the design
    section's planar analysis, if at hand); ConfigError without a face section."""
    face = cfg.face_geometry()
    if face is None:
        raise ConfigError("face", None, "the face width needs a face section (face: {width, sections, ...})")
    circles, source = fixed_circles(cfg, nominal)
    analyses, metrics = run_sections(face.sections(cfg.design(), circles), cfg.numerics(), face)
    return FaceResult(face, circles, source, tuple(analyses), metrics)


# the "<metric>@face" a batch of faces gives (`face_batch`): §7's with a sense that a batch without the full
# analysis computes (those against the CS, and the zone metrics with derivatives: tolerance's ZONE_METRICS)
WORST_METRICS = tuple(m for m in SECTION_METRICS
                      if METRIC[m].sense is not None and (METRIC[m].per_profile or METRIC[m].differentiable))


@dataclass(frozen=True)
class FaceBatch:
    """Many designs' faces run as one engine job: values (designs, sections, SECTION_METRICS) in reported
    units (NaN where a section has no result), the sections' z (designs, sections; mm) and each design's
    rule (None: every section meshes; else the first failing section's rule, `section k: rule`)."""

    values: np.ndarray
    z: np.ndarray
    rule: list

    def worst(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """{metric: ((designs,) worst section's value, (designs,) its z mm)} of each WORST_METRICS metric
        (NaN for a design whose face has a rule)."""
        n = len(self.rule)
        out = {}
        for name in WORST_METRICS:
            q = SECTION_METRICS.index(name)
            value, z = np.full(n, np.nan), np.full(n, np.nan)
            for i in range(n):
                if self.rule[i] is None:
                    k = worst_section(self.values[i, :, q], METRIC[name].sense)
                    value[i], z[i] = self.values[i, k, q], self.z[i, k]
            out[name] = (value, z)
        return out


def face_batch(numerics: Numerics, designs: list, faces: list, chunk: int, progress=None) -> FaceBatch:
    """Each design (a design section meshing with its given CS; None: none) at every section of its face
    (`model.face.Face`, one a design; all with the same number of sections), every section of every design in
    one `engine.batch.drive` (chunks of `chunk` sections, section after section: a chunk of one section of many
    designs shares their wave generator); progress(done, total) in designs after each chunk.
    A section the engine rejects, or whose flank never engages the CS or has no margin, gives its design the
    rule `section k: ...`. The metrics only a full analysis gives (the double contact) are NaN."""
    from ..engine.batch import drive

    ns = faces[0].n if faces else 0
    flat: list = []
    for d, f in zip(designs, faces):
        flat += [None] * ns if d is None else f.sections(d, d.given_cs)
    names = [(m, FACE_PROFILE if METRIC[m].per_profile else None) for m in SECTION_METRICS]
    values = np.full((len(flat), len(names)), np.nan)
    done = [0]

    def prepare(res):
        done[0] += res.nd
        if progress is not None:
            progress(min(done[0] // max(ns, 1), len(designs)), len(designs))
        return res

    order = np.arange(len(flat)).reshape(len(designs), ns).T.ravel()       # flat's rows, section after section

    def put(q, j, res):
        values[order[q]] = [res.metrics[key][j] if key in res.metrics else np.nan for key in names]

    by_section: list = [None] * len(flat)
    drive(numerics, [flat[i] for i in order], chunk, by_section, prepare, put, profiles=(FACE_PROFILE,))
    rules: list = [None] * len(flat)
    for q, i in enumerate(order):
        rules[i] = by_section[q]

    least, margin = SECTION_METRICS.index("least_gap_um"), SECTION_METRICS.index("interference_margin_um")
    rule = []
    for i, d in enumerate(designs):
        why = "not_finite" if d is None else None
        for k in range(ns if d is not None else 0):
            r = rules[i * ns + k] or mesh_rule(values[i * ns + k, least], values[i * ns + k, margin])
            if r is not None:
                why = f"section {k}: {r}"
                break
        rule.append(why)
    z = np.array([f.z for f in faces]).reshape(len(designs), ns)
    return FaceBatch(values.reshape(len(designs), ns, len(names)), z, rule)

