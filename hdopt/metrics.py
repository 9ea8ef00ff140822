"""The scalar metrics hdopt reports, by flat name (as study.csv names them), and their directions.

`flat_metrics(analysis)` is the one place that flattens `Analysis.metrics()`; objectives, studies and
optimisation runs read metrics through it. Unprefixed backlash names refer to `analysis.cs_profile`.
"""
from __future__ import annotations

import math

ZONE = {
    "conjugate_length_mm": "max", "conjugate_length_convex_mm": "max", "conjugate_length_tangent_mm": "max",
    "conjugate_length_concave_mm": "max", "secondary_length_mm": "max", "double_contact_length_mm": "max",
    "blank_zone_deg": "min", "contact_poses_deg": "max",
}
PER_PROFILE = {"backlash_max_um": "min", "backlash_mean_um": "min", "backlash_std_um": "min",
               "interference_margin_um": "max", "least_gap_um": "max"}
# the per-profile metrics by the short names the backlash summaries (and their derivatives) use
SUMMARY_METRICS = {"max": "backlash_max_um", "mean": "backlash_mean_um", "std": "backlash_std_um",
                   "margin": "interference_margin_um", "least_gap": "least_gap_um"}
POSES = {"interference_margin_um": "interference_at_phi_deg", "least_gap_um": "least_gap_at_phi_deg"}
PROFILES = ("conjugate", "fitted")

SENSES: dict[str, str] = dict(ZONE)
SENSES.update(PER_PROFILE)
SENSES.update({f"{p}_{k}": v for p in PROFILES for k, v in PER_PROFILE.items()})
SENSES["fitted_cs_max_dev_um"] = "min"

DEFAULT_OBJECTIVES = ("backlash_mean_um", "backlash_std_um", "interference_margin_um", "conjugate_length_mm")
DEFAULT_CONSTRAINTS = {"interference_margin_um": 0.0}      # MODEL.md §8: no interference outside the contact


def resolve(name: str, cs_profile: str) -> tuple[str, str | None, str]:
    """(profile-free key, profile or None, sense) of a metric name; KeyError if unknown."""
    sense = SENSES[name]
    if name in PER_PROFILE:
        return name, cs_profile, sense
    for p in PROFILES:
        if name.startswith(p + "_") and name[len(p) + 1:] in PER_PROFILE:
            return name[len(p) + 1:], p, sense
    return name, None, sense


def flat_metrics(a) -> dict[str, float]:
    """Every scalar metric of an Analysis under its flat name (NaN where it does not exist)."""
    m = a.metrics()
    out = {k: float(m[k]) for k in ("conjugate_length_mm", "secondary_length_mm", "double_contact_length_mm",
                                    "blank_zone_deg", "contact_poses_deg")}
    for seg, v in m["conjugate_length_by_segment_mm"].items():
        out[f"conjugate_length_{seg}_mm"] = float(v)
    for p in PROFILES:
        for k in (*PER_PROFILE, *POSES.values(), "engaged_pairs"):
            out[f"{p}_{k}"] = float(m[p][k]) if m[p] is not None else math.nan
    f = a.fitted_summary()
    out["fitted_cs_concave_radius"] = f["concave"]["radius"] if f else math.nan
    out["fitted_cs_convex_radius"] = f["convex"]["radius"] if f else math.nan
    out["fitted_cs_max_dev_um"] = f["max_dev_um"] if f else math.nan
    out["cs_undercut"] = float(m["cs_undercut"])
    return out
