"""The configuration's sections: frozen pydantic models of MODEL.md §1's keys and defaults, and `Config`.

Each section forbids unknown keys and checks each key's own range; the rules that span keys are in
`checks`, the reading of files and overrides in `loading`. `Config.design` and `Config.numerics` are
where the settings become the core's millimetres and radians (`parameters.design_from`).
"""
from __future__ import annotations

import copy
import math
from typing import TYPE_CHECKING, Annotated, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from ..metrics import DEFAULT_CONSTRAINTS, DEFAULT_OBJECTIVES, SENSES, split_face, split_percentile
from ..model.design import Design
from .parameters import CENTRES_KEYS, DESIGN_SECTIONS, design_from, face_from

if TYPE_CHECKING:                      # the core loads when a config is turned into numerics, not to read one
    from ..model.design import Numerics


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, allow_inf_nan=False)


class GearConfig(_Section):
    module: float = Field(0.32, gt=0.0, le=50.0, description="module m, mm")
    z_flexspline: int = Field(160, ge=8, le=20000, description="flexspline teeth Zf")
    z_circular: int = Field(162, ge=9, le=20000, description="circular spline teeth Zc (> Zf)")
    w0_coefficient: float = Field(1.0, gt=0.0, le=10.0, description="w0* with w0 = w0* m (Zc - Zf) / 2")
    w0: float | None = Field(None, gt=0.0, le=100.0, description="radial deformation in mm (instead of w0*)")
    wave_generator: Literal["ellipse", "cosine"] = Field("ellipse", description="shape of the neutral curve")
    kinematics: Literal["exact", "small_deformation"] = Field(
        "exact", description="exact inextensible curve, or Liu's small-deformation model (cosine only)")


class FlexsplineConfig(_Section):
    addendum: float = Field(0.6, gt=0.0, le=3.0, description="ha*: tip circle r_f + ha* m")
    dedendum: float = Field(0.8, gt=0.0, le=3.0, description="hf*: root circle r_f - hf* m")
    thickness_ratio: float = Field(0.5, gt=0.0, lt=1.0, description="ks: pitch-circle arc thickness / (pi m)")
    tangent_above: float = Field(0.15, ge=0.0, le=3.0, description="tb: common tangent above the pitch point, modules")
    tangent_below: float = Field(0.15, ge=0.0, le=3.0, description="tc: common tangent below the pitch point, modules")
    rim: float = Field(1.6, gt=0.0, le=20.0, description="delta*: rim thickness under the root, modules")
    rho_a: float = Field(0.62, gt=0.0, le=100.0, description="convex (tip) arc radius, mm")
    rho_f: float = Field(0.62, gt=0.0, le=100.0, description="concave (root) arc radius, mm")
    gamma_deg: float = Field(11.8, gt=-90.0, lt=90.0, description="common tangent inclination to the tooth axis, deg")
    construction: Literal["standard", "centres"] = Field(
        "standard", description="standard: rho_a, rho_f, gamma (MODEL.md §3); centres: Liu's arc centres (§9)")
    r1: float | None = Field(None, gt=0.0, le=100.0, description="centres: convex arc radius, mm")
    c1: float | None = Field(None, ge=-100.0, le=100.0, description="centres: convex centre offset, mm")
    e1: float | None = Field(None, ge=-100.0, le=100.0, description="centres: convex centre below the pitch line, mm")
    r2: float | None = Field(None, gt=0.0, le=100.0, description="centres: concave arc radius, mm")
    c2: float | None = Field(None, ge=-100.0, le=100.0, description="centres: concave centre offset, mm")
    e2: float | None = Field(None, ge=-100.0, le=100.0, description="centres: concave centre above the pitch line, mm")
    ha: float | None = Field(None, gt=0.0, le=100.0, description="centres: addendum, mm")
    hf: float | None = Field(None, gt=0.0, le=100.0, description="centres: dedendum, mm")
    mu_s: float | None = Field(None, gt=0.0, le=1.0, description="centres: rim s = mu_s m Zf")
    mu_t: float | None = Field(None, gt=0.0, lt=2.0, description="centres: t = mu_t s")
    flank_offset_um: float = Field(0.0, ge=-1000.0, le=1000.0,
                                   description="normal offset of the whole flank, um (+: material added, less clearance)")


class ArcConfig(_Section):
    radius: float = Field(gt=0.0, le=10000.0, description="mm")
    centre: list[float] = Field(min_length=2, max_length=2, description="[x2, y2] in S2, mm")


class GivenCSConfig(_Section):
    concave: ArcConfig = Field(description="the CS concave arc (the one the FS convex arc meshes with)")
    convex: ArcConfig = Field(description="the CS convex arc (the one the FS concave arc meshes with)")


class CircularConfig(_Section):
    addendum: float = Field(0.6, gt=0.0, le=3.0, description="ha_c*: CS tip circle r_c - ha_c* m")
    dedendum: float = Field(0.8, gt=0.0, le=3.0, description="hf_c*: CS root circle r_c + hf_c* m")
    flank_offset_um: float = Field(0.0, ge=-1000.0, le=1000.0,
                                   description="normal offset of the double-arc CS flanks, um (+: material removed, "
                                               "more clearance); the conjugate CS is the theoretical one, not offset")
    profile: Literal["generated", "given"] = Field(
        "generated", description="generated: the conjugate and fitted CS of this flexspline; given: also an existing CS")
    given: GivenCSConfig | None = Field(None, description="profile: given: the two arcs of the CS right flank (S2)")
    given_from: str | None = Field(None, min_length=1,
                                   description="profile: given: the fitted_cs of this summary.json (instead of given)")
    given_source: str | None = Field(None, description="where circular.given came from (set by given_from)")


class AnalysisConfig(_Section):
    cs_profile: Literal["conjugate", "fitted", "given"] = Field(
        "fitted", description="CS profile the objectives use (default given where circular.profile is given)")
    contact_tolerance_um: float = Field(1.0, gt=0.0, le=1000.0,
                                        description="a secondary contact this close to the conjugate CS carries load; "
                                                    "a gap this far above the contact's is a wall of the contact basin")
    working_zone_deg: float = Field(20.0, gt=0.0, le=90.0,
                                    description="the tooth pairs at phi_j <= this share the load: the working zone's "
                                                "backlash (backlash_working_mean_um, _max_um), deg")
    pose_samples: int = Field(361, ge=181, le=200001, description="poses over [-90, 90] deg bracketing contacts")
    flank_samples: int = Field(161, ge=41, le=100001, description="flank points at which contacts are reported")
    gap_flank_samples: int = Field(241, ge=41, le=100001, description="flank samples for the gaps against the conjugate CS")
    gap_pose_samples: int = Field(121, ge=37, le=200001, description="poses for the least gap (refined between)")
    plot_pose_deg: float = Field(0.0, ge=-90.0, le=90.0, description="pose of the tooth-pair figure, deg")


Bounds = Annotated[list[float], Field(min_length=2, max_length=2, description="[lower, upper] bound")]
# the design variables an optimisation runs over by default (MODEL.md §1), under their short names
DEFAULT_VARIABLES = {"rho_a": [0.45, 0.85], "rho_f": [0.45, 0.85], "gamma_deg": [7.0, 16.0]}
SHORT_VARIABLES = {"rho_a": "flexspline.rho_a", "rho_f": "flexspline.rho_f", "gamma_deg": "flexspline.gamma_deg"}


class ParallelConfig(_Section):
    backend: Literal["serial", "processes", "dask"] = Field(
        "serial", description="serial | processes (local pool) | dask (LocalCluster, or scheduler_address)")
    workers: int = Field(2, ge=1, le=1024, description="worker processes (processes, local dask cluster)")
    scheduler_address: str | None = Field(None, min_length=1, description="dask: connect to this scheduler")
    batch_size: int | None = Field(None, ge=1, le=1_000_000,
                                   description="designs a task; default: a generation in one batch a worker")
    retries: int = Field(3, ge=0, le=100, description="times a batch is resubmitted after its worker died")


class RefineConfig(_Section):
    points: int = Field(0, ge=0, le=100_000, description="> 0: gradient refinement of that many front points")
    max_iter: int = Field(30, ge=1, le=100_000, description="IPOPT iterations per refined point")


class SelectConfig(_Section):
    weights: list[float] | None = Field(None, description="ASF weights, one per objective (default: equal)")
    representatives: int = Field(12, ge=0, le=100_000,
                                 description="designs spread over the front for review (representatives.csv)")

    @field_validator("weights")
    @classmethod
    def _positive(cls, w: list[float] | None) -> list[float] | None:
        if w is not None and any(not v > 0.0 for v in w):
            raise ValueError("every weight must be greater than 0 (a larger weight: a more important objective)")
        return w


class OptimiseConfig(_Section):
    objectives: list[str] = Field(default_factory=lambda: list(DEFAULT_OBJECTIVES),
                                  description="metrics to optimise, each in its direction (MODEL.md §8)")
    constraints: dict[str, float] = Field(default_factory=lambda: dict(DEFAULT_CONSTRAINTS),
                                          description="metric >= value for 'max' metrics, <= value for 'min'")
    smoothing_um: float = Field(0.0, ge=0.0, le=1000.0,
                                description="> 0: backlash_max and the margin as log-sum-exp over pairs and poses "
                                            "with this temperature (um), for gradient refinement; 0: exact")
    variables: dict[str, Optional[Bounds]] = Field(
        default_factory=lambda: copy.deepcopy(DEFAULT_VARIABLES),
        description="{key: [lower, upper]}: rho_a, rho_f, gamma_deg (mm, mm, deg) and any continuous key of "
                    "gear, flexspline, circular (e.g. gear.w0_coefficient); a default one set to null is fixed")
    algorithm: Literal["nsga2", "nsga3", "agemoea"] = Field("nsga2", description="pymoo algorithm")
    pop_size: int = Field(100, ge=4, le=100_000, description="population size")
    generations: int = Field(100, ge=1, le=1_000_000, description="generations, the initial population included")
    n_offsprings: int | None = Field(None, ge=1, le=100_000, description="designs a generation (default pop_size)")
    seed: int = Field(1, ge=0, le=2**32 - 1, description="random seed (same seed, same run)")
    hv_reference: dict[str, float] | None = Field(
        None, description="hypervolume reference point {objective: value} (default: from the first generation)")
    parallel: ParallelConfig = ParallelConfig()
    refine: RefineConfig = RefineConfig()
    select: SelectConfig = SelectConfig()

    @field_validator("variables", mode="before")
    @classmethod
    def _flat_variables(cls, v):
        """Nested keys (`--set optimise.variables.gear.w0_coefficient=...`) dotted, over the defaults."""
        if not isinstance(v, dict):
            return v
        flat: dict = {}

        def walk(d, prefix):
            for k, x in d.items():
                key = f"{prefix}.{k}" if prefix else k
                if isinstance(x, dict):
                    walk(x, key)
                else:
                    flat[key] = x

        walk(v, "")
        return {**copy.deepcopy(DEFAULT_VARIABLES), **flat}

    @field_validator("objectives")
    @classmethod
    def _known_objectives(cls, names: list[str]) -> list[str]:
        if not names:
            raise ValueError("at least one objective is needed")
        for n in names:
            _known_metric(n)
        if len(set(names)) != len(names):
            raise ValueError("an objective is named twice")
        return names

    @field_validator("constraints")
    @classmethod
    def _known_constraints(cls, items: dict[str, float]) -> dict[str, float]:
        for n in items:
            _known_metric(n)
        return items


def _known_metric(name: str) -> None:
    """ValueError unless name is a metric an objective may use, or one with a percentile (`x@p5`) or at the
    face's worst section (`x@face`)."""
    try:
        base, q = split_percentile(split_face(name)[0])
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    if base not in SENSES:
        raise ValueError(f"unknown metric '{base}' (known: {', '.join(SENSES)}; any of them with a percentile of "
                         f"the tolerance model, e.g. least_gap_um@p1, or its worst section, e.g. least_gap_um@face)")


class StudyBase(_Section):
    rho_a: float = Field(0.62, gt=0.0, le=100.0)
    rho_f: float = Field(0.62, gt=0.0, le=100.0)
    gamma_deg: float = Field(11.8, gt=-90.0, lt=90.0)


class StudyConfig(_Section):
    base: StudyBase | None = Field(None, description="the design the sweeps start from (default: the flexspline's)")
    sweeps: dict[Literal["rho_a", "rho_f", "gamma_deg"], list[float]] = Field(
        default_factory=dict, description="values of each variable, swept alone (each inside the variable's range)")


class Spread(_Section):
    """The distribution of one toleranced key about its nominal value (MODEL.md §11), in the key's unit."""

    sd: float | None = Field(None, ge=0.0, description="normal, with this standard deviation")
    plus_minus: float | None = Field(None, ge=0.0, description="uniform on nominal +- this")

    def sigma(self) -> float:
        """The standard deviation (a uniform's: h / sqrt 3)."""
        return self.sd if self.sd is not None else self.plus_minus / math.sqrt(3.0)


class ToleranceConfig(_Section):
    samples: int = Field(2000, ge=2, le=10_000_000, description="Monte Carlo samples")
    seed: int = Field(1, ge=0, le=2**32 - 1, description="random seed (same seed, same samples)")
    cs: Literal["nominal", "given"] = Field(
        "nominal", description="the fixed CS the samples mesh with: the nominal design's fitted CS, or circular.given")
    parameters: dict[str, Spread] = Field(
        default_factory=dict, description="{config key: {sd: s} | {plus_minus: h}}: any continuous key, in its unit "
                                          "(rho_a, rho_f, gamma_deg stand for their flexspline keys)")


class FaceConfig(_Section):
    """The face width of a cup flexspline: sections along the tooth against one prismatic CS (MODEL.md §12)."""

    width: float = Field(gt=0.0, le=1000.0, description="face width b, mm")
    sections: int = Field(ge=2, le=1001, description="sections N, evenly spaced, both edges included")
    design_section: float | None = Field(None, description="mm from the diaphragm-side edge where gear.w0 holds "
                                                           "(default width / 2)")
    diaphragm_distance: float | None = Field(None, le=10000.0,
                                             description="L, mm from the diaphragm to the design section; null: no "
                                                         "coning (a ring or hat flexspline)")
    taper_um_per_mm: float = Field(0.0, ge=-1000.0, le=1000.0,
                                   description="kappa: section z's FS tooth moved by -kappa z along its axis, um/mm")

    @model_validator(mode="before")
    @classmethod
    def _default_design_section(cls, data):
        """design_section defaults to the face's middle, width / 2 (a number, as given, so a tolerance or a
        variable of it has a nominal value)."""
        if isinstance(data, dict) and data.get("design_section") is None:
            w = data.get("width")
            if isinstance(w, (int, float)) and not isinstance(w, bool) and math.isfinite(w):
                data = {**data, "design_section": w / 2.0}
        return data

    def design_z(self) -> float:
        """The design section's distance from the diaphragm-side edge, mm."""
        return self.width / 2.0 if self.design_section is None else self.design_section


class Config(_Section):
    gear: GearConfig = GearConfig()
    flexspline: FlexsplineConfig = FlexsplineConfig()
    circular: CircularConfig = CircularConfig()
    analysis: AnalysisConfig = AnalysisConfig()
    optimise: OptimiseConfig = OptimiseConfig()
    study: StudyConfig = StudyConfig()
    tolerance: ToleranceConfig = ToleranceConfig()
    face: FaceConfig | None = Field(None, description="the face width's sections (MODEL.md §12); absent: planar")

    def tolerances(self) -> dict[str, tuple[str, float]]:
        """{name as written: (config key, standard deviation)} of the tolerance model, in order."""
        return {name: (SHORT_VARIABLES.get(name, name), spread.sigma())
                for name, spread in self.tolerance.parameters.items()}

    def study_base(self) -> dict:
        b = self.study.base
        f = self.flexspline
        if b is not None:
            return {"rho_a": b.rho_a, "rho_f": b.rho_f, "gamma_deg": b.gamma_deg}
        if f.construction == "centres":            # r1, r2 are the radii; gamma is derived per design
            return {"rho_a": f.r1, "rho_f": f.r2, "gamma_deg": f.gamma_deg}
        return {"rho_a": f.rho_a, "rho_f": f.rho_f, "gamma_deg": f.gamma_deg}

    def design(self) -> Design:
        return design_from(self.sections())

    def sections(self) -> dict[str, dict]:
        """The values of the sections a design is made of (gear, flexspline, circular; face where the config has
        one), as plain dicts."""
        out = {name: getattr(self, name).model_dump() for name in DESIGN_SECTIONS}
        if self.face is not None:
            out["face"] = self.face.model_dump()
        return out

    def face_geometry(self):
        """The face's sections (`model.face.Face`), None where the config has no face section."""
        return face_from(self.sections())

    def variables(self) -> dict[str, tuple[str, list[float]]]:
        """{name: (config key, bounds)} of the optimisation's variables, in order (the short names of
        DEFAULT_VARIABLES stand for their flexspline keys)."""
        return {name: (SHORT_VARIABLES.get(name, name), b) for name, b in self.optimise.variables.items()
                if b is not None}

    def numerics(self) -> Numerics:
        from ..model.design import Numerics

        a = self.analysis
        return Numerics(n_pose=a.pose_samples, n_flank=a.flank_samples, n_gap_flank=a.gap_flank_samples,
                        n_gap_pose=a.gap_pose_samples, contact_tolerance=a.contact_tolerance_um * 1e-3,
                        working_zone=math.radians(a.working_zone_deg))

    def as_dict(self) -> dict:
        return self.model_dump(mode="json")



def continuous_keys() -> dict[str, tuple[type[BaseModel], str]]:
    """{config key: (its section model, its field)} of every continuous design input an optimisation
    may vary (floats of gear, flexspline, circular, face; not the centre-based construction's). Of the face's,
    the taper sets a Design field (`parameters.FIELDS`); the width, the design section and the diaphragm
    distance set the sections' positions and w0 (`model.face.Face`), no field of the design section's Design."""
    out = {}
    for sec, model in (("gear", GearConfig), ("flexspline", FlexsplineConfig), ("circular", CircularConfig),
                       ("face", FaceConfig)):
        for name, field in model.model_fields.items():
            if field.annotation in (float, Optional[float]) and name not in CENTRES_KEYS:
                out[f"{sec}.{name}"] = (model, name)
    return out
