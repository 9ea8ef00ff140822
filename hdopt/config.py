"""YAML configuration: validated, frozen settings (MODEL.md §1 keys and defaults).

This is the only place where the user's degrees and coefficients become the core's millimetres and
radians (`Config.design`, `Config.numerics`). Every rule broken by a file, a dict or a `--set` override
raises `ConfigError` naming the key, the value and the rule.
"""
from __future__ import annotations

import copy
import json
import math
import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal, Optional, get_args

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from .errors import ConfigError
from .metrics import DEFAULT_CONSTRAINTS, DEFAULT_OBJECTIVES, SENSES, split_percentile
from .model.design import Design

if TYPE_CHECKING:                      # the core loads when a config is turned into numerics, not to read one
    from .model.design import Numerics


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
    """ValueError unless name is a metric an objective may use, or one with a percentile (`x@p5`)."""
    try:
        base, q = split_percentile(name)
    except ValueError as exc:
        raise ValueError(str(exc)) from None
    if base not in SENSES:
        raise ValueError(f"unknown metric '{base}' (known: {', '.join(SENSES)}; any of them with a percentile of "
                         f"the tolerance model, e.g. least_gap_um@p1)")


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


class Config(_Section):
    gear: GearConfig = GearConfig()
    flexspline: FlexsplineConfig = FlexsplineConfig()
    circular: CircularConfig = CircularConfig()
    analysis: AnalysisConfig = AnalysisConfig()
    optimise: OptimiseConfig = OptimiseConfig()
    study: StudyConfig = StudyConfig()
    tolerance: ToleranceConfig = ToleranceConfig()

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
        """The values of the sections a design is made of (gear, flexspline, circular), as plain dicts."""
        return {name: getattr(self, name).model_dump() for name in DESIGN_SECTIONS}

    def variables(self) -> dict[str, tuple[str, list[float]]]:
        """{name: (config key, bounds)} of the optimisation's variables, in order (the short names of
        DEFAULT_VARIABLES stand for their flexspline keys)."""
        return {name: (SHORT_VARIABLES.get(name, name), b) for name, b in self.optimise.variables.items()
                if b is not None}

    def numerics(self) -> Numerics:
        from .model.design import Numerics

        a = self.analysis
        return Numerics(n_pose=a.pose_samples, n_flank=a.flank_samples, n_gap_flank=a.gap_flank_samples,
                        n_gap_pose=a.gap_pose_samples, contact_tolerance=a.contact_tolerance_um * 1e-3,
                        working_zone=math.radians(a.working_zone_deg))

    def as_dict(self) -> dict:
        return self.model_dump(mode="json")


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


def design_from(sections: dict[str, dict], values: dict[str, float] | None = None) -> Design:
    """The Design of the sections' values (`Config.sections`) with `values` ({config key: value}, e.g.
    "gear.w0_coefficient") in place of theirs: the one place where degrees and coefficients become the
    core's millimetres and radians."""
    g, f, c = (with_values(sections, values)[k] for k in DESIGN_SECTIONS)
    w0 = g["w0"] if g["w0"] is not None else g["w0_coefficient"] * g["module"] * (g["z_circular"] - g["z_flexspline"]) / 2.0
    centres = tuple(f[k] for k in CENTRES_KEYS) if f["construction"] == "centres" else None
    rho_a, rho_f = (f["r1"], f["r2"]) if centres else (f["rho_a"], f["rho_f"])
    given = c.get("given") if c.get("profile") == "given" else None
    given_cs = None if given is None else (*given["concave"]["centre"], given["concave"]["radius"],
                                           *given["convex"]["centre"], given["convex"]["radius"])
    return Design(m=g["module"], z_f=g["z_flexspline"], z_c=g["z_circular"], w0=w0,
                  ha=f["addendum"], hf=f["dedendum"], ks=f["thickness_ratio"], tb=f["tangent_above"],
                  tc=f["tangent_below"], rim=f["rim"], ha_c=c["addendum"], hf_c=c["dedendum"],
                  rho_a=rho_a, rho_f=rho_f, gamma=math.radians(f["gamma_deg"]),
                  wave_generator=g["wave_generator"], kinematics=g["kinematics"], centres=centres,
                  fs_offset=f.get("flank_offset_um", 0.0) * 1e-3, cs_offset=c.get("flank_offset_um", 0.0) * 1e-3,
                  given_cs=given_cs)


def given_arcs(circles) -> dict:
    """circular.given's arcs of the circles (K1x, K1y, R1, K2x, K2y, R2) of a CS flank (`Design.given_cs`)."""
    return {"concave": {"radius": float(circles[2]), "centre": [float(v) for v in circles[0:2]]},
            "convex": {"radius": float(circles[5]), "centre": [float(v) for v in circles[3:5]]}}


# the Design field each continuous key sets, and d field / d value (the module also moves w0 when w0 is a
# coefficient of it: `design_partials`)
DESIGN_FIELDS = {"gear.module": ("m", 1.0), "gear.w0_coefficient": ("w0", None), "gear.w0": ("w0", 1.0),
                 "flexspline.addendum": ("ha", 1.0), "flexspline.dedendum": ("hf", 1.0),
                 "flexspline.thickness_ratio": ("ks", 1.0), "flexspline.tangent_above": ("tb", 1.0),
                 "flexspline.tangent_below": ("tc", 1.0), "flexspline.rim": ("rim", 1.0),
                 "flexspline.rho_a": ("rho_a", 1.0), "flexspline.rho_f": ("rho_f", 1.0),
                 "flexspline.gamma_deg": ("gamma", math.pi / 180.0),
                 "circular.addendum": ("ha_c", 1.0), "circular.dedendum": ("hf_c", 1.0),
                 "flexspline.flank_offset_um": ("fs_offset", 1e-3), "circular.flank_offset_um": ("cs_offset", 1e-3)}


def design_partials(sections: dict[str, dict], keys, values: dict[str, float] | None = None) -> dict[str, list[float]]:
    """{Design field: [d field / d key for each key]} of the fields that the config keys move, at the
    sections' values with `values` in place (`design_from` is linear in each key but for
    w0 = w0* m (Zc - Zf) / 2)."""
    g = with_values(sections, values)["gear"]
    half_dz = (g["z_circular"] - g["z_flexspline"]) / 2.0
    out: dict[str, list[float]] = {}
    for j, key in enumerate(keys):
        field, rate = DESIGN_FIELDS[key]
        if key == "gear.w0_coefficient":
            rate = g["module"] * half_dz
        out.setdefault(field, [0.0] * len(keys))[j] += rate
        if key == "gear.module" and g["w0"] is None:
            out.setdefault("w0", [0.0] * len(keys))[j] += g["w0_coefficient"] * half_dz
    return out


def continuous_keys() -> dict[str, tuple[type[BaseModel], str]]:
    """{config key: (its section model, its field)} of every continuous design input an optimisation
    may vary (floats of gear, flexspline, circular; not the centre-based construction's)."""
    out = {}
    for sec, model in (("gear", GearConfig), ("flexspline", FlexsplineConfig), ("circular", CircularConfig)):
        for name, field in model.model_fields.items():
            if field.annotation in (float, Optional[float]) and name not in CENTRES_KEYS:
                out[f"{sec}.{name}"] = (model, name)
    return out


def _field_range(model: type[BaseModel], name: str) -> tuple[str, float, float, str]:
    """(opening bracket, lower, upper, closing bracket) of a field's allowed values."""
    lo, hi, left, right = -math.inf, math.inf, "(", ")"
    for c in model.model_fields[name].metadata:
        for attr, side in (("gt", "("), ("ge", "["), ("lt", ")"), ("le", "]")):
            v = getattr(c, attr, None)
            if v is not None and attr in ("gt", "ge"):
                lo, left = float(v), side
            elif v is not None:
                hi, right = float(v), side
    return left, lo, hi, right


def _design_key(section: str, name: str, value, seen: dict) -> str:
    """The config key a variable or a toleranced parameter names (short names stand for their flexspline
    keys): a continuous design key, named once in `section`; else ConfigError."""
    keys = continuous_keys()
    where = f"{section}.{name}"
    key = SHORT_VARIABLES.get(name, name)
    if key not in keys:
        allowed = ", ".join([*SHORT_VARIABLES, *(k for k in keys if k not in SHORT_VARIABLES.values())])
        sec, _, field = key.partition(".")
        known = sec in DESIGN_SECTIONS and field in Config.model_fields[sec].annotation.model_fields
        what = "is not a continuous design key (a whole number, a choice or a text)" if known else \
            "is not a continuous design key"
        raise ConfigError(where, value, f"{what} (allowed: {allowed})")
    if key in seen:
        raise ConfigError(where, value, f"names the same key as {section}.{seen[key]}")
    seen[key] = name
    return key


def _w0_checks(section: str, seen: dict, values: dict, g: "GearConfig") -> None:
    """w0 varies as the config gives it: gear.w0 (mm) or gear.w0_coefficient, not the other."""
    if "gear.w0_coefficient" in seen and g.w0 is not None:
        raise ConfigError(f"{section}.{seen['gear.w0_coefficient']}", values[seen["gear.w0_coefficient"]],
                          "the config gives gear.w0 (mm), which w0_coefficient does not change: vary gear.w0")
    if "gear.w0" in seen and g.w0 is None:
        raise ConfigError(f"{section}.{seen['gear.w0']}", values[seen["gear.w0"]],
                          "the config gives gear.w0_coefficient: vary gear.w0_coefficient, or give gear.w0")


def _variables_checks(cfg: "Config") -> None:
    """Each variable a continuous design key with [lower < upper] inside the key's range."""
    keys = continuous_keys()
    seen: dict = {}
    for name, b in cfg.optimise.variables.items():
        if b is None:
            continue
        where = f"optimise.variables.{name}"
        key = _design_key("optimise.variables", name, b, seen)
        if not b[0] < b[1]:
            raise ConfigError(where, b, f"needs lower < upper, got [{b[0]:g}, {b[1]:g}]")
        left, lo, hi, right = _field_range(*keys[key])
        if not ((b[0] > lo if left == "(" else b[0] >= lo) and (b[1] < hi if right == ")" else b[1] <= hi)):
            raise ConfigError(where, b, f"must lie inside {left}{lo:g}, {hi:g}{right}")
    _w0_checks("optimise.variables", seen, cfg.optimise.variables, cfg.gear)


def _tolerance_checks(cfg: "Config") -> None:
    """Each toleranced parameter a continuous design key with one distribution; cs: given needs a given CS;
    robust objectives and constraints need a tolerance model."""
    t, seen = cfg.tolerance, {}
    for name, spread in t.parameters.items():
        _design_key("tolerance.parameters", name, spread.model_dump(exclude_none=True), seen)
        if (spread.sd is None) == (spread.plus_minus is None):
            raise ConfigError(f"tolerance.parameters.{name}", spread.model_dump(exclude_none=True),
                              "give one distribution: {sd: s} (normal) or {plus_minus: h} (uniform)")
    _w0_checks("tolerance.parameters", seen, {k: v.model_dump(exclude_none=True) for k, v in t.parameters.items()},
               cfg.gear)
    if t.cs == "given" and cfg.circular.profile != "given":
        raise ConfigError("tolerance.cs", t.cs, "needs circular.profile: given (with circular.given or given_from)")
    robust = [n for n in (*cfg.optimise.objectives, *cfg.optimise.constraints) if split_percentile(n)[1] is not None]
    if robust and not t.parameters:
        raise ConfigError("optimise.objectives" if robust[0] in cfg.optimise.objectives else "optimise.constraints",
                          robust[0], "a percentile needs the tolerance model: give tolerance.parameters")


def _circular_checks(cfg: "Config", d: Design) -> None:
    """circular.profile: given needs a given CS that makes a flank in the band; the given keys need it."""
    c = cfg.circular
    if c.profile == "given" and c.given is None:
        raise ConfigError("circular.given", None, "circular.profile: given needs circular.given (two arcs: "
                                                   "concave, convex) or circular.given_from (a summary.json)")
    if c.profile != "given" and c.given is not None:
        raise ConfigError("circular.given", c.given.model_dump(), "belongs to circular.profile: given")
    if cfg.analysis.cs_profile == "given" and c.profile != "given":
        raise ConfigError("analysis.cs_profile", "given", "needs circular.profile: given (and circular.given)")
    if c.given is not None:
        from .errors import InvalidDesign
        from .model.spline import given_flank

        try:
            given_flank(d)
        except InvalidDesign as exc:
            lo, hi = d.band
            raise ConfigError("circular.given", c.given.model_dump(),
                              f"is not a double-arc CS flank across the band R = {lo:.6g} ... {hi:.6g} mm "
                              f"({exc.rule}: {exc.detail})") from None


def _study_checks(s: StudyConfig) -> None:
    """Each sweep has two values or more, each inside its variable's range (that of study.base)."""
    for var, values in s.sweeps.items():
        if len(values) < 2:
            raise ConfigError(f"study.sweeps.{var}", values, "a sweep needs at least two values")
        for i, v in enumerate(values):
            try:
                StudyBase.model_validate({var: v})
            except ValidationError as exc:
                raise ConfigError(f"study.sweeps.{var}[{i}]", v, _to_config_error(exc).rule) from None


def _cross_checks(cfg: Config) -> None:
    g, f = cfg.gear, cfg.flexspline
    _study_checks(cfg.study)
    if g.w0 is not None and "w0_coefficient" in g.model_fields_set:
        raise ConfigError("gear.w0", g.w0, "give either gear.w0 (mm) or gear.w0_coefficient, not both")
    if g.wave_generator == "ellipse" and g.kinematics != "exact":
        raise ConfigError("gear.kinematics", g.kinematics,
                          "the elliptical wave generator is always exact; small_deformation needs wave_generator: cosine")
    if f.construction == "centres":
        missing = [k for k in CENTRES_KEYS if getattr(f, k) is None]
        if missing:
            raise ConfigError(f"flexspline.{missing[0]}", None,
                              f"construction: centres needs {', '.join(CENTRES_KEYS)} (missing: {', '.join(missing)})")
        clash = [k for k in ("rho_a", "rho_f", "gamma_deg") if k in f.model_fields_set]
        if clash:
            raise ConfigError(f"flexspline.{clash[0]}", getattr(f, clash[0]),
                              "construction: centres takes r1, r2 and derives gamma; leave rho_a, rho_f, gamma_deg out")
    else:
        given = [k for k in CENTRES_KEYS if getattr(f, k) is not None]
        if given:
            raise ConfigError(f"flexspline.{given[0]}", getattr(f, given[0]),
                              "belongs to construction: centres (set flexspline.construction: centres)")
    if g.z_circular <= g.z_flexspline:
        raise ConfigError("gear.z_circular", g.z_circular,
                          f"must be greater than gear.z_flexspline ({g.z_flexspline})")
    d = cfg.design()
    if f.dedendum + f.rim / 2.0 <= 0.0 or d.r_m <= 0.0:
        raise ConfigError("flexspline.dedendum", f.dedendum, "the neutral circle must have a positive radius")
    w0, r_m = d.w0, d.r_m
    if w0 >= r_m:
        key = "gear.w0" if g.w0 is not None else "gear.w0_coefficient"
        raise ConfigError(key, g.w0 if g.w0 is not None else g.w0_coefficient,
                          f"w0 must be smaller than the neutral radius (w0 = {w0:.4g} mm, r_m = {r_m:.4g} mm)")
    _optimise_checks(cfg.optimise)
    _variables_checks(cfg)
    _circular_checks(cfg, d)
    _tolerance_checks(cfg)


def _optimise_checks(o: OptimiseConfig) -> None:
    """Rules of the optimise section that span its keys."""
    k = len(o.objectives)
    if o.select.weights is not None and len(o.select.weights) != k:
        raise ConfigError("optimise.select.weights", o.select.weights,
                          f"needs one weight per objective ({k}: {', '.join(o.objectives)})")
    if o.hv_reference is not None and set(o.hv_reference) != set(o.objectives):
        missing = sorted(set(o.objectives) - set(o.hv_reference))
        extra = sorted(set(o.hv_reference) - set(o.objectives))
        raise ConfigError("optimise.hv_reference", o.hv_reference,
                          "needs a value for every objective and nothing else"
                          + (f" (missing: {', '.join(missing)})" if missing else "")
                          + (f" (not an objective: {', '.join(extra)})" if extra else ""))
    p = o.parallel
    if p.scheduler_address is not None and p.backend != "dask":
        raise ConfigError("optimise.parallel.scheduler_address", p.scheduler_address,
                          "belongs to backend: dask (set optimise.parallel.backend: dask)")
    if o.algorithm == "nsga3" and k < 2:
        raise ConfigError("optimise.algorithm", o.algorithm, "nsga3 needs at least two objectives")


# ----------------------------------------------------------------------------------------- loading
class _Loader(yaml.SafeLoader):
    """Safe YAML that refuses duplicate keys and reads 1e-3 as a number."""


def _no_duplicates(loader: _Loader, node: yaml.Node, path: str = "") -> None:
    """ConfigError naming the first key given twice in any mapping, by its dotted path and both lines."""
    if isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _no_duplicates(loader, item, f"{path}[{i}]")
    elif isinstance(node, yaml.MappingNode):
        first: dict = {}
        for key_node, value_node in node.value:
            name = key_node.value if isinstance(key_node, yaml.ScalarNode) else repr(key_node.value)
            where = f"{path}.{name}" if path else name
            if name in first:
                raise ConfigError(where, loader.construct_object(value_node, deep=True),
                                  f"duplicate key (line {key_node.start_mark.line + 1}, first at line {first[name]})")
            first[name] = key_node.start_mark.line + 1
            _no_duplicates(loader, value_node, where)


def _mapping(loader: _Loader, node: yaml.MappingNode, deep: bool = False) -> dict:
    out: dict = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        if key in out:
            raise ConfigError(str(key), None, f"duplicate key (line {key_node.start_mark.line + 1})")
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                 |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                 |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                 |[-+]?\.(?:inf|Inf|INF)
                 |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."))


def read_yaml(path: str | os.PathLike) -> dict:
    """The top-level mapping of a YAML file, or ConfigError saying what is wrong with the file."""
    p = Path(path)
    if p.is_dir():
        raise ConfigError("", str(p), f"config '{p}' is a directory, not a YAML file")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError("", str(p), f"config file '{p}' does not exist") from None
    except OSError as exc:
        raise ConfigError("", str(p), f"cannot read config file '{p}': {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        column = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ConfigError("", str(p), f"config file '{p}' is not UTF-8 text (line {line}, column {column}: "
                                      f"byte 0x{raw[exc.start]:02x}); save it as UTF-8") from None
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is not None:
            _no_duplicates(loader, node)
        data = loader.construct_document(node) if node is not None else None
    except yaml.MarkedYAMLError as exc:
        raise ConfigError("", str(p), f"config file '{p}': {_yaml_problem(exc)}") from None
    except yaml.YAMLError as exc:
        raise ConfigError("", str(p), f"config file '{p}': YAML error: {exc}") from None
    finally:
        loader.dispose()
    sections = ", ".join(Config.model_fields)
    if data is None:
        raise ConfigError("", str(p), f"config file '{p}' is empty: expected sections such as {sections}")
    if not isinstance(data, dict):
        what = "a list" if isinstance(data, list) else repr(data)[:40]
        raise ConfigError("", str(p), f"config file '{p}' holds {what} at the top level; it must be a mapping of "
                                      f"sections ({sections})")
    return data


def _yaml_problem(exc: yaml.MarkedYAMLError) -> str:
    """A YAML error in words: what, and where (line and column of the file)."""
    mark = exc.problem_mark or exc.context_mark
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = exc.problem or ""
    if isinstance(exc, yaml.scanner.ScannerError) and "'\\t'" in problem:
        return f"a tab character{where}: YAML indents with spaces, never tabs"
    if isinstance(exc, yaml.composer.ComposerError) and "another document" in problem:
        return f"holds more than one YAML document (the second starts{where}); give one"
    if isinstance(exc, yaml.constructor.ConstructorError):
        return (f"unsupported YAML tag{where} ({problem}); give plain values: numbers, strings, lists and "
                f"mappings")
    return f"YAML syntax error{where}: {problem}"


def apply_override(data: dict, assignment: str) -> dict:
    """data with one `section.key=value` applied (value read as YAML); a new dict."""
    if "=" not in assignment:
        raise ConfigError("--set", assignment, "expected KEY=VALUE, e.g. flexspline.rho_a=0.7")
    key, text = assignment.split("=", 1)
    key = key.strip()
    parts = key.split(".")
    if not key or any(not part for part in parts):
        raise ConfigError("--set", assignment, "the key must be dotted names, e.g. flexspline.rho_a")
    try:
        value = yaml.load(text, Loader=_Loader) if text.strip() else None  # noqa: S506
    except (yaml.YAMLError, ConfigError):
        raise ConfigError(key, text, "the value is not a valid YAML scalar") from None
    out = copy.deepcopy(data)
    node = out
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise ConfigError(".".join(parts[:i + 1]), nxt, "is a value, not a section")
        node = nxt
    node[parts[-1]] = value
    return out


def load_config(source: str | os.PathLike | dict | Config, overrides: list[str] | tuple[str, ...] = ()) -> Config:
    """A validated Config from a YAML path, a dict or a Config, with `KEY=VALUE` overrides applied."""
    if isinstance(source, Config):
        data = source.as_dict()
    elif isinstance(source, dict):
        data = copy.deepcopy(source)
    else:
        data = read_yaml(source)
    for item in overrides:
        data = apply_override(data, item)
    data = _resolve_given(data)
    try:
        cfg = Config.model_validate(data)
    except ValidationError as exc:
        raise _to_config_error(exc, data) from None
    _cross_checks(cfg)
    return cfg


def _resolve_given(data: dict) -> dict:
    """circular.given_from read into circular.given (its source kept in circular.given_source), and
    analysis.cs_profile given by default where circular.profile is given."""
    circ = data.get("circular")
    if not isinstance(circ, dict):
        return data
    analysis = data.get("analysis")
    if circ.get("profile") == "given" and (analysis is None or isinstance(analysis, dict) and "cs_profile" not in analysis):
        data = {**data, "analysis": {**(analysis or {}), "cs_profile": "given"}}
    src = circ.get("given_from")
    if src is None:
        return data
    where = "circular.given_from"
    if circ.get("profile") != "given":
        raise ConfigError(where, src, "belongs to circular.profile: given (set it, or leave given_from out)")
    if circ.get("given") is not None:
        raise ConfigError(where, src, "give either circular.given or circular.given_from, not both")
    if not isinstance(src, str) or not src:
        raise ConfigError(where, src, "must be the path of a summary.json (hdopt analyse)")
    path = Path(src)
    if path.is_dir():
        path = path / "summary.json"
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(where, src, f"'{path}' does not exist (give a summary.json that hdopt analyse wrote)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConfigError(where, src, f"'{path}' is not a readable summary.json ({exc})") from None
    fitted = summary.get("fitted_cs") if isinstance(summary, dict) else None
    if not isinstance(fitted, dict):
        why = (summary.get("fitted_cs_error") or {}).get("rule") if isinstance(summary, dict) else None
        raise ConfigError(where, src, f"'{path}' has no fitted CS" + (f" (that design's: {why})" if why else
                                                                       " (is it a summary.json of hdopt analyse?)"))
    try:
        given = {arc: {"radius": float(fitted[arc]["radius"]), "centre": [float(v) for v in fitted[arc]["centre"]]}
                 for arc in ("concave", "convex")}
    except (KeyError, TypeError, ValueError):
        raise ConfigError(where, src, f"'{path}': its fitted_cs lacks the concave and convex radius and centre") from None
    return {**data, "circular": {**{k: v for k, v in circ.items() if k != "given_from"}, "given": given,
                                 "given_source": str(src)}}


def _section_model(ann: Any) -> type[BaseModel] | None:
    """The section model of a field's annotation (`X` or `X | None`), or None."""
    for t in (ann, *get_args(ann)):
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def _to_config_error(exc: ValidationError, data: Any = None) -> ConfigError:
    """The first error of a validation as a ConfigError; `data` (what was validated) tells list items apart."""
    err = exc.errors(include_url=False)[0]
    loc = [p for p in err["loc"] if p != "[key]"]   # '[key]': the error is in a mapping's key itself
    key, node = "", data
    for p in loc:                                   # list items as key[i], mapping keys dotted
        in_list = isinstance(node, list) and isinstance(p, int)
        key += f"[{p}]" if in_list else (f".{p}" if key else str(p))
        node = node[p] if in_list and p < len(node) else node.get(p) if isinstance(node, dict) else None
    kind, msg = err["type"], err["msg"]
    value: Any = err.get("input")
    if "[key]" in err["loc"]:
        return ConfigError(key, value, "not a known name here (" + msg[0].lower() + msg[1:] + ")")
    if kind == "extra_forbidden":
        model: type[BaseModel] = Config
        for part in loc[:-1]:
            field = model.model_fields.get(str(part))
            model = (_section_model(field.annotation) if field else None) or model
        allowed = ", ".join(model.model_fields)
        return ConfigError(key, value, f"unknown key (allowed here: {allowed})")
    if kind == "int_type" and isinstance(value, float):
        return ConfigError(key, value, "must be a whole number, written without a decimal point (e.g. 160)")
    if kind == "float_type" and isinstance(value, str) and _is_number(value):
        return ConfigError(key, value, "input should be a valid number, not a string: write it without the quotes")
    if kind in ("model_type", "model_attributes_type", "dict_type"):
        return ConfigError(key, value, "must be a mapping of keys (a section)")
    if kind == "value_error":
        return ConfigError(key, value, msg.removeprefix("Value error, "))
    if kind == "finite_number":
        return ConfigError(key, value, "must be a finite number (not NaN or infinity)")
    return ConfigError(key, value, msg[0].lower() + msg[1:] if msg else kind)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
