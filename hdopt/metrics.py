"""The metric registry: every scalar metric hdopt reports, its unit, scale, sense and nature, in one place.

Every path reads it: the engine reports its numbers in the metrics' units (`Metric.scale` turns the
model's mm and rad into them), `flat_metrics(analysis)` flattens an `Analysis` under the flat names
study.csv uses, the config checks objective names against it, the objectives take their senses, the
metrics they can differentiate and the ones that need the engine's full mode from it. A per-profile
metric is named `<profile>_<name>` flat (e.g. `fitted_backlash_std_um`); unprefixed, an objective or a
constraint reads it against `analysis.cs_profile`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

UM_PER_MM = 1e3
DEG_PER_RAD = 180.0 / math.pi
PROFILES = ("conjugate", "fitted", "given")
EXACT_PROFILES = ("fitted", "given")          # double circular arcs: the exact gap (MODEL.md §6, §10)


@dataclass(frozen=True)
class Metric:
    name: str                  # flat name (without the profile prefix for a per-profile metric)
    unit: str                  # the reported unit: mm, um, deg, or "" (a count, a flag)
    scale: float               # reported = model value (mm, rad) * scale
    sense: str | None          # "min" or "max" as an objective; None: not an objective
    per_profile: bool = False  # one value per CS profile (conjugate, fitted)
    differentiable: bool = False   # hdopt.Objectives has its exact Jacobian
    full: bool = False         # only the engine's full mode computes it (the fit's deviations, double contact)
    summary: str | None = None     # its short name in the backlash summaries and their derivatives
    description: str = ""

    def reported(self, value):
        """A model value (mm, rad; or a count, a flag) in the reported unit."""
        return value * self.scale if self.scale != 1.0 else value


METRICS: tuple[Metric, ...] = (
    Metric("conjugate_length_mm", "mm", 1.0, "max", differentiable=True,
           description="arc length of the flank with at least one contact"),
    Metric("conjugate_length_convex_mm", "mm", 1.0, "max", differentiable=True, description="... on the convex arc"),
    Metric("conjugate_length_tangent_mm", "mm", 1.0, "max", differentiable=True, description="... on the tangent"),
    Metric("conjugate_length_concave_mm", "mm", 1.0, "max", differentiable=True, description="... on the concave arc"),
    Metric("secondary_length_mm", "mm", 1.0, "max", differentiable=True,
           description="arc length of the flank with at least two contacts (double conjugation)"),
    Metric("double_contact_length_mm", "mm", 1.0, "max", full=True,
           description="arc length whose secondary contact really touches the conjugate CS"),
    Metric("blank_zone_deg", "deg", DEG_PER_RAD, "min", differentiable=True,
           description="the widest interval of poses without contact between the first and the last"),
    Metric("contact_poses_deg", "deg", DEG_PER_RAD, "max", differentiable=True,
           description="the measure of the poses with a contact"),
    Metric("teeth_in_contact", "", 1.0, "max", differentiable=True,
           description="2 Zf contact_poses / 360 deg: the mean number of teeth in conjugate contact (load sharing)"),
    Metric("root_stress_index", "", 1.0, "min", differentiable=True,
           description="Y_F Y_S at the 30-deg tangent of the root fillet (a ranking index, MODEL.md §7a)"),
    Metric("backlash_max_um", "um", UM_PER_MM, "min", True, True, summary="max",
           description="the largest backlash of the engaged tooth pairs"),
    Metric("backlash_mean_um", "um", UM_PER_MM, "min", True, True, summary="mean",
           description="the mean backlash of the engaged tooth pairs"),
    Metric("backlash_std_um", "um", UM_PER_MM, "min", True, True, summary="std",
           description="the population standard deviation of the engaged pairs' backlash"),
    Metric("backlash_cv", "", 1.0, "min", True, True, summary="cv",
           description="std / mean of the engaged pairs' backlash: uniformity independent of magnitude"),
    Metric("backlash_working_mean_um", "um", UM_PER_MM, "min", True, True, summary="working_mean",
           description="the mean backlash of the engaged pairs in the working zone (phi_j <= working_zone_deg)"),
    Metric("backlash_working_max_um", "um", UM_PER_MM, "min", True, True, summary="working_max",
           description="the largest backlash of the engaged pairs in the working zone"),
    Metric("interference_margin_um", "um", UM_PER_MM, "max", True, True, summary="margin",
           description="the least gap beyond the walls of the contact basin (< 0: interference)"),
    Metric("least_gap_um", "um", UM_PER_MM, "max", True, True, summary="least_gap",
           description="the least gap over every engaged pose"),
    Metric("interference_at_phi_deg", "deg", DEG_PER_RAD, None, True, description="the margin's pose"),
    Metric("least_gap_at_phi_deg", "deg", DEG_PER_RAD, None, True, description="the least gap's pose"),
    Metric("engaged_pairs", "", 1.0, None, True, description="tooth pairs with both flanks engaged"),
    Metric("fitted_cs_concave_radius", "mm", 1.0, None, description="the fitted CS's concave arc"),
    Metric("fitted_cs_convex_radius", "mm", 1.0, None, description="the fitted CS's convex arc"),
    Metric("fitted_cs_max_dev_um", "um", UM_PER_MM, "min", full=True,
           description="the largest distance of the conjugate points from the fitted flank"),
    Metric("cs_undercut", "", 1.0, None, description="1 where the conjugate CS undercuts itself"),
)
METRIC = {m.name: m for m in METRICS}


def flat_names() -> list[str]:
    """Every flat metric name, the per-profile ones once for each profile."""
    return [f"{p}_{m.name}" if m.per_profile else m.name for m in METRICS for p in (PROFILES if m.per_profile else ("",))]


# the names an objective or a constraint may use, with their senses (per-profile: also unprefixed)
SENSES: dict[str, str] = {n: m.sense for m in METRICS if m.sense is not None
                          for n in (m.name, *((f"{p}_{m.name}" for p in PROFILES) if m.per_profile else ()))}
DIFFERENTIABLE = frozenset(m.name for m in METRICS if m.differentiable and m.sense is not None)
FULL_ONLY = frozenset(m.name for m in METRICS if m.full)
SUMMARY_METRICS = {m.summary: m.name for m in METRICS if m.summary}
POSES = {"interference_margin_um": "interference_at_phi_deg", "least_gap_um": "least_gap_at_phi_deg"}

# MODEL.md §8: the play a user feels (the working zone), its uniformity, the clearance outside the designed
# contact and the load sharing; no interference outside the contact, no weaker root than the seed's tooth
DEFAULT_OBJECTIVES = ("backlash_working_mean_um", "backlash_cv", "interference_margin_um", "teeth_in_contact")
DEFAULT_CONSTRAINTS = {"interference_margin_um": 0.0, "root_stress_index": 2.06}
# the rule of a design whose metric is undefined where an objective or a constraint reads it
UNDEFINED_RULES = {"backlash_working_mean_um": "working_zone_not_engaged",
                   "backlash_working_max_um": "working_zone_not_engaged"}
# a tolerance run's headline metrics (MODEL.md §11), and those its tornado charts split by key
TOLERANCE_SUMMARY = ("backlash_working_mean_um", "backlash_cv", "backlash_mean_um", "backlash_max_um", "least_gap_um",
                     "interference_margin_um")
TORNADO_METRICS = ("backlash_mean_um", "least_gap_um", "interference_margin_um")
UNIT_SUFFIXES = {"_um": "µm", "_mm": "mm", "_deg": "deg"}


def split_percentile(name: str) -> tuple[str, float | None]:
    """'least_gap_um@p1' -> ('least_gap_um', 1.0): a metric at a percentile of the tolerance model (MODEL.md
    §11, by first-order propagation); a plain name -> (name, None). ValueError for a malformed percentile."""
    base, at, q = name.partition("@")
    if not at:
        return name, None
    try:
        value = float(q[1:]) if q.startswith("p") else math.nan
    except ValueError:
        value = math.nan
    if not 0.0 < value < 100.0:
        raise ValueError(f"'{name}': a percentile is written @p followed by a number in (0, 100), e.g. @p1, @p99")
    return base, value


FACE_SUFFIX = "@face"


def split_face(name: str) -> tuple[str, bool]:
    """'least_gap_um@face' -> ('least_gap_um', True): a metric at the face's worst section (MODEL.md §12: the
    least value of a "max" metric, the largest of a "min" one over the sections); a plain name -> (name, False)."""
    if name.endswith(FACE_SUFFIX):
        return name[: -len(FACE_SUFFIX)], True
    return name, False


def worst_section(values, sense: str) -> int:
    """The index of the worst of the sections' values of a metric of this sense ("max": the least, "min": the
    largest; NaN counts as worst, as a metric undefined there); ValueError for no values."""
    vals = [float(v) for v in values]
    if not vals:
        raise ValueError("no sections")
    nan = [i for i, v in enumerate(vals) if math.isnan(v)]
    if nan:
        return nan[0]
    pick = min if sense == "max" else max
    return vals.index(pick(vals))


def resolve(name: str, cs_profile: str) -> tuple[str, str | None, str]:
    """(registry name, profile or None, sense) of a metric name an objective uses (a percentile, `x@p5`,
    that of x); KeyError if unknown."""
    name = split_percentile(name)[0]
    sense = SENSES[name]
    if name in METRIC:
        return name, (cs_profile if METRIC[name].per_profile else None), sense
    for p in PROFILES:
        base = name[len(p) + 1:]
        if name.startswith(p + "_") and base in METRIC and METRIC[base].per_profile:
            return base, p, sense
    raise KeyError(name)


def flat_metrics(a) -> dict[str, float]:
    """Every scalar metric of an Analysis under its flat name (NaN where it does not exist): the engine's
    numbers of the design (`Analysis.values`), a CS profile's where the design has it."""
    v = a.values

    def one(name: str, prof: str | None = None) -> float:
        return float(v.get((name, prof), math.nan)) if prof is None or a.backlash.get(prof) is not None else math.nan

    out = {k: one(k) for k in ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm",
                               "blank_zone_deg", "contact_poses_deg", "teeth_in_contact", "root_stress_index")}
    for seg in ("convex", "tangent", "concave"):
        out[f"conjugate_length_{seg}_mm"] = one(f"conjugate_length_{seg}_mm")
    for p in PROFILES:
        for k in (x.name for x in METRICS if x.per_profile):
            out[f"{p}_{k}"] = one(k, p)
    for k in ("fitted_cs_concave_radius", "fitted_cs_convex_radius", "fitted_cs_max_dev_um", "cs_undercut"):
        out[k] = one(k)
    return out


VARIABLE_LABELS = {"rho_a": "ρa [mm]", "rho_f": "ρf [mm]", "gamma_deg": "γ [deg]"}


def metric_label(name: str, sense: str | None = None) -> str:
    """'backlash_mean_um' -> 'backlash mean [µm] ↓' (the arrow: the better direction); a percentile of the
    tolerance model after it: 'least_gap_um@p1' -> 'least gap [µm] p1 ↑'."""
    name, q = split_percentile(name)
    if q is not None:
        return metric_label(name) + f" p{q:g}" + {"min": " ↓", "max": " ↑"}.get(sense, "")
    suffix = next((s for s in UNIT_SUFFIXES if name.endswith(s)), None)
    words = name[: -len(suffix)] if suffix else name
    label = words.replace("_", " ") + (f" [{UNIT_SUFFIXES[suffix]}]" if suffix else "")
    return label + {"min": " ↓", "max": " ↑"}.get(sense, "")


def display_unit(name: str) -> str:
    """The unit a metric's (or a config key's) name ends in, as shown: 'µm', 'mm', 'deg'; '' without one."""
    return next((u for s, u in UNIT_SUFFIXES.items() if split_percentile(name)[0].endswith(s)), "")


def axis_label(name: str, sense: str | None = None) -> str:
    """An axis title with its unit: a default variable's (`VARIABLE_LABELS`), a metric's (`metric_label`)."""
    return VARIABLE_LABELS.get(name) or metric_label(name, sense)
