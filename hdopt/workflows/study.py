"""One-at-a-time parametric studies (the seed paper's method) and its trend tables from our numbers.

`run_study` sweeps each design variable alone around a base design and returns one row a design with
every scalar metric (study.csv). `trends_markdown` fills the seed's three tables from those rows: each
cell gives the direction and size of the change over the sweep and says whether it agrees with the
seed's statement; the classification rule is printed with the tables, and no cell is tuned.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Iterable

import numpy as np
import pandas as pd

from ..engine.analysis import analyse
from ..errors import InvalidDesign
from ..metrics import flat_metrics
from .face import WORST_METRICS, face_batch, held_circles

VARIABLES = ("rho_a", "rho_f", "gamma_deg")
SYMBOL = {"rho_a": "ρa", "rho_f": "ρf", "gamma_deg": "γ"}
NEGLIGIBLE, MINOR = 0.02, 0.10          # |relative change| below: negligible; below: minor; else significant
SHIFT_NEGLIGIBLE, SHIFT_MINOR = 0.01, 0.05   # centre shift / arc radius
FACE_CHUNK = 500                        # sections a batch of the engine, with a face


def study_designs(base: dict, sweeps: dict) -> list[tuple[str, dict]]:
    """(sweep, {rho_a, rho_f, gamma_deg}) for every value of every sweep, the others at base."""
    out = []
    for var in VARIABLES:
        for v in sweeps.get(var, []):
            out.append((var, {**base, var: float(v)}))
    return out


def run_study(design0, numerics, base: dict, sweeps: dict, progress: Callable[[], None] | None = None,
              face=None, cs_profile: str = "fitted") -> pd.DataFrame:
    """study.csv as a DataFrame: one row a design; invalid designs have valid False and their rule. With a
    face (`model.face.Face`), also each design's `<metric>@face` and `<metric>@face_z_mm` columns and its
    face_rule (`face_columns`: its sections against its own fixed CS, cs_profile's)."""
    rows, held = [], []
    for sweep, x in study_designs(base, sweeps):
        d = replace(design0, rho_a=x["rho_a"], rho_f=x["rho_f"], gamma=math.radians(x["gamma_deg"]))
        if design0.centres is not None:            # Liu's construction: rho_a, rho_f are r1, r2; gamma follows
            c = list(design0.centres)
            c[0], c[3] = x["rho_a"], x["rho_f"]
            d = replace(d, centres=tuple(c))
        row = {"sweep": sweep, **x}
        try:
            a = analyse(d, numerics)
            row.update(valid=True, rule="", **flat_metrics(a))
            row["gamma_deg"] = math.degrees(a.tooth.gamma)
            f = a.fitted_cs
            if f is not None:
                row.update(fitted_cs_concave_centre_x=f.concave_centre[0], fitted_cs_concave_centre_y=f.concave_centre[1],
                           fitted_cs_convex_centre_x=f.convex_centre[0], fitted_cs_convex_centre_y=f.convex_centre[1])
            held.append(held_design(d, a, numerics, cs_profile) if face is not None else None)
        except InvalidDesign as exc:
            row.update(valid=False, rule=exc.rule)
            if design0.centres is not None:
                row["gamma_deg"] = math.nan          # derived from the centres; there is none
            held.append(None)
        rows.append(row)
        if progress:
            progress()
    df = pd.DataFrame(rows)
    return df if face is None else pd.concat([df, pd.DataFrame(face_columns(held, face, numerics))], axis=1)


def held_design(d, a, numerics, cs_profile: str):
    """Design d (analysed: a) meshing with the CS its face holds fixed (MODEL.md §12, `face.held_circles`) as
    its given CS: the config's given CS (cs_profile given), else d's own fitted CS before the CS flank
    offset; None where d has none. ConfigError for a conjugate cs_profile (a face holds a double-arc CS)."""
    try:
        held = held_circles(d, numerics, cs_profile, a)
    except InvalidDesign:
        return None
    return None if isinstance(held, InvalidDesign) else replace(d, given_cs=held)


def face_columns(designs: list, face, numerics) -> dict[str, np.ndarray]:
    """The face's columns of study.csv for the designs (each meshing with its held CS, `held_design`; None: no
    face): "<metric>@face", "<metric>@face_z_mm" (the worst section's value and z, mm) of every §7 metric
    with a sense, NaN where the design or one of its sections does not mesh, and face_rule (why not)."""
    fb = face_batch(numerics, designs, [face] * len(designs), FACE_CHUNK)
    worst = fb.worst()
    out = {}
    for name in WORST_METRICS:
        out[f"{name}@face"], out[f"{name}@face_z_mm"] = worst[name]
    out["face_rule"] = [r or "" if d is not None else "no_fixed_cs" for r, d in zip(fb.rule, designs)]
    return out


# ------------------------------------------------------------------------------------ classification
def change(df: pd.DataFrame, var: str, increase: bool, metric: str):
    """(start, end, relative change) of a metric over a sweep, moving the variable up or down."""
    s = df[(df["sweep"] == var) & df["valid"].astype(bool)].sort_values(var)
    s = s[np.isfinite(s[metric].astype(float))]
    if len(s) < 2:
        return None
    a, b = float(s[metric].iloc[0]), float(s[metric].iloc[-1])
    start, end = (a, b) if increase else (b, a)
    scale = max(abs(start), abs(end)) if abs(start) < 0.1 * abs(end) else abs(start)
    rel = (end - start) / scale if scale > 0 else 0.0
    return start, end, rel


def magnitude(rel: float) -> str:
    r = abs(rel)
    return "negligible" if r < NEGLIGIBLE else "minor" if r < MINOR else "significant"


def verdict(rel: float, direction: str | None, size: str | None) -> bool:
    """Does a relative change agree with a statement (direction +/-/None, size or None = not negligible)?"""
    mag = magnitude(rel)
    if direction == "+" and not rel > 0:
        return False
    if direction == "-" and not rel < 0:
        return False
    if size is None:
        return mag != "negligible"
    return mag == size


def describe(start: float, end: float, rel: float, unit: str) -> str:
    if abs(start) < 0.1 * abs(end):          # from about zero: a percentage says nothing
        return f"{end - start:+.4g} {unit} ({start:.4g} → {end:.4g} {unit})"
    pct = "±0 %" if rel == 0 else (f"{rel * 100:+.0f} %" if abs(rel) >= 0.01 else f"{rel * 100:+.2f} %")
    return f"{pct} ({start:.4g} → {end:.4g} {unit})"


LABELS = {"conjugate_length_convex_mm": "conjugate length on the convex arc",
          "conjugate_length_concave_mm": "conjugate length on the concave arc",
          "conjugate_length_mm": "conjugate length", "secondary_length_mm": "secondary length",
          "blank_zone_deg": "blank zone"}


def label(metric: str) -> str:
    if metric in LABELS:
        return LABELS[metric]
    for p in ("conjugate_", "fitted_", "given_"):
        if metric.startswith(p) and ("backlash" in metric or "interference" in metric or "least_gap" in metric):
            name = metric.removeprefix(p).removesuffix("_um").replace("_", " ")
            return f"{name} ({p[:-1]} CS)"
    return metric.replace("_", " ")


@dataclass(frozen=True)
class Check:
    var: str            # the swept variable
    increase: bool      # moved up (True) or down
    metric: str
    direction: str | None   # the seed's claim: "+", "-" or None (a change either way)
    size: str | None        # "negligible", "minor", "significant" or None (at least minor)
    unit: str


def evaluate_check(df: pd.DataFrame, c: Check) -> tuple[str, bool | None]:
    ch = change(df, c.var, c.increase, c.metric)
    if ch is None:
        return "no valid designs", None
    start, end, rel = ch
    return describe(start, end, rel, c.unit), verdict(rel, c.direction, c.size)


def _mark(ok: bool | None) -> str:
    return "agrees" if ok else "n/a" if ok is None else "**disagrees**"


def _cell(df, checks: Iterable[Check], claim: str) -> str:
    parts = []
    for c in checks:
        text, ok = evaluate_check(df, c)
        parts.append(f"{label(c.metric)}: {text} — {_mark(ok)}")
    return f"seed: *{claim}*<br>" + "<br>".join(parts)


def _shift_cell(df, var, arc, claim_radius, claim_shift) -> str:
    """A CS arc: its radius change (a Check) and how far its centre moves over the sweep."""
    r = Check(var, True, f"fitted_cs_{arc}_radius", *claim_radius, "mm")
    text, ok_r = evaluate_check(df, r)
    s = df[(df["sweep"] == var) & df["valid"].astype(bool)].sort_values(var)
    cx, cy = f"fitted_cs_{arc}_centre_x", f"fitted_cs_{arc}_centre_y"
    ok_s, shift_text = None, "no valid designs"
    if cx in s and s[cx].notna().sum() >= 2:
        s = s[s[cx].notna()]
        shift = math.hypot(s[cx].iloc[-1] - s[cx].iloc[0], s[cy].iloc[-1] - s[cy].iloc[0])
        rel = shift / float(s[f"fitted_cs_{arc}_radius"].mean())
        size = "negligible" if rel < SHIFT_NEGLIGIBLE else "minor" if rel < SHIFT_MINOR else "significant"
        want = claim_shift
        ok_s = size == want if want in ("negligible", "minor", "significant") else size != "negligible"
        shift_text = f"centre moves {shift * 1e3:.1f} µm ({rel * 100:.1f} % of the radius, {size})"
    return (f"radius: {text} — {_mark(ok_r)}<br>{shift_text} — {_mark(ok_s)}")


NEAR_MAJOR_AXIS = 1 / 16      # of the teeth Zf: the pairs j <= Zf/16, the first quarter of j = 0 .. Zf/4


def margin_statements(df: pd.DataFrame, cs_profile: str) -> list[str]:
    """The seed's statements on the safety margin against interference (its section 3 on rho_a and rho_f),
    judged by the interference margin (MODEL.md §7: the least gap beyond the contact basin's walls) and
    the pose where it lies, as markdown lines."""
    p = f"{cs_profile}_"
    margin, at = f"{p}interference_margin_um", f"{p}interference_at_phi_deg"
    near = 360.0 * NEAR_MAJOR_AXIS

    def line(text, checks):
        return f"- seed: *{text}*<br>" + "<br>".join(
            f"{'increase' if c.increase else 'decrease'} {SYMBOL[c.var]} → {label(c.metric)}: "
            f"{evaluate_check(df, c)[0]} — {_mark(evaluate_check(df, c)[1])}" for c in checks)

    out = ["## Safety margin against interference", "",
           f"The margin ({cs_profile} CS) is the least gap beyond the walls of the contact basin: negative, the tooth "
           "runs into the CS by that much outside its designed contact; positive, the clearance it keeps there.", "",
           line("a smaller ρa increases backlash but provides a larger safety margin against interference",
                [Check("rho_a", False, margin, "+", None, "µm"), Check("rho_a", False, f"{p}backlash_mean_um", "+", None, "µm")]),
           line("as ρa increases beyond an optimal point, the risk of interference increases",
                [Check("rho_a", True, margin, "-", None, "µm")]),
           line("[increasing ρf] again, excessive increase can lead to interference",
                [Check("rho_f", True, margin, "-", None, "µm")])]
    s = df[(df["sweep"] == "rho_a") & df["valid"].astype(bool)].sort_values("rho_a")
    s = s[np.isfinite(s[margin].astype(float))]
    if len(s):
        worst = s.loc[s[margin].idxmin()]
        where = abs(float(worst[at]))
        ok = where <= near
        out.append(f"- seed: *[the risk of interference increases] especially near the major axis*<br>the least margin "
                   f"of the ρa sweep, {worst[margin]:+.3f} µm at ρa = {worst['rho_a']:g}, lies at φ = {worst[at]:+.2f}°: "
                   f"{'within' if ok else 'beyond'} {near:g}° of the major axis (the pairs j ≤ Zf/16, the first quarter "
                   f"of j = 0 … Zf/4) — {_mark(ok)}")
    return out


def trends_markdown(df: pd.DataFrame, cs_profile: str) -> str:
    """trends.md: the seed's three trend tables (conjugate zone, CS profile, backlash), each cell filled from
    the study's designs df against the cs_profile CS, the margin statements and the invalid designs."""
    lines = [*_trends_intro(df, cs_profile), "", *_zone_table(df), "", *_profile_table(df), "",
             *_backlash_table(df, cs_profile), "", *margin_statements(df, cs_profile), *_invalid_lines(df)]
    return "\n".join(lines) + "\n"


def _trends_intro(df: pd.DataFrame, cs_profile: str) -> list[str]:
    """The title of trends.md and what its cells say: the sweeps, the CS, the sizes of a change."""
    sweeps = ", ".join(f"{SYMBOL[v]} {df[df.sweep == v][v].min():g}–{df[df.sweep == v][v].max():g}"
                       for v in VARIABLES if (df.sweep == v).any())
    return [
        "# Trends of the seed's study, from this run",
        "",
        f"One-at-a-time sweeps ({sweeps}; γ in degrees, radii in mm), the other variables at the base "
        f"design; backlash against the **{cs_profile}** circular spline. Each cell: the change of the metric "
        "from the first to the last valid design of the sweep, in the direction the row names, and whether it "
        "agrees with the seed's statement.",
        f"Sizes: |relative change| < {NEGLIGIBLE:.0%} negligible, < {MINOR:.0%} minor, otherwise significant "
        f"(a centre shift relative to the arc radius: < {SHIFT_NEGLIGIBLE:.0%}, < {SHIFT_MINOR:.0%}). "
        "\"Change\" in a statement accepts either direction; a bare \"increase\"/\"decrease\" needs at least a "
        "minor change. Nothing here is tuned to agree.",
    ]


def _zone_table(df: pd.DataFrame) -> list[str]:
    """Table 1 of the seed (the conjugate zones and the blank zone) and its statement on the secondary zone."""
    lines = [
        "## 1. Conjugate zone",
        "",
        "| Parameter change | Conjugate zone (convex arc) | Conjugate zone (concave arc) | Blank zone |",
        "|---|---|---|---|",
    ]
    rows1 = [
        ("Decrease ρa", "rho_a", False, [("+", "significant", "Significant Increase"), (None, "minor", "Minor Change"),
                                         (None, "negligible", "Negligible Change")]),
        ("Increase ρf", "rho_f", True, [(None, "negligible", "Negligible Change"), ("-", "minor", "Minor Decrease"),
                                        (None, "negligible", "Negligible Change")]),
        ("Increase γ", "gamma_deg", True, [("-", None, "Decrease"), ("+", None, "Increase"),
                                           ("+", "significant", "Significant Increase")]),
    ]
    for row_name, var, up, claims in rows1:
        cells = []
        for (direction, size, claim), metric, unit in zip(claims, ("conjugate_length_convex_mm",
                                                                    "conjugate_length_concave_mm", "blank_zone_deg"),
                                                           ("mm", "mm", "°")):
            cells.append(_cell(df, [Check(var, up, metric, direction, size, unit)], claim))
        lines.append(f"| {row_name} | " + " | ".join(cells) + " |")
    lines += ["", "The seed also says a smaller ρa enlarges the *secondary* zone most: "
              + evaluate_check(df, Check("rho_a", False, "secondary_length_mm", "+", None, "mm"))[0]
              + " — " + _mark(evaluate_check(df, Check("rho_a", False, "secondary_length_mm", "+", None, "mm"))[1])
              + "."]
    return lines


def _profile_table(df: pd.DataFrame) -> list[str]:
    """Table 2 of the seed: how the fitted CS's arcs (radius, centre) follow the flexspline's parameters."""
    lines = ["## 2. Circular spline profile (fitted double arc)", "",
             "| Flexspline parameter changed | CS concave arc | CS convex arc |", "|---|---|---|"]
    rows2 = [
        ("Increase ρa", "rho_a", (("+", "significant"), "significant"), (((None, "negligible"), "significant")),
         "Radius increases significantly; center shifts.", "Radius nearly constant; center shifts noticeably."),
        ("Increase ρf", "rho_f", (((None, "negligible"), "negligible")), (("+", "significant"), "significant"),
         "Radius and center remain virtually constant.", "Radius increases significantly; center shifts."),
        ("Increase γ", "gamma_deg", (((None, "minor"), "minor")), (((None, "minor"), "minor")),
         "Radius and center show very minor changes.", "Radius and center show very minor changes."),
    ]
    for row_name, var, (r_cc, s_cc), (r_cv, s_cv), claim_cc, claim_cv in rows2:
        lines.append(f"| {row_name} | seed: *{claim_cc}*<br>{_shift_cell(df, var, 'concave', r_cc, s_cc)} | "
                     f"seed: *{claim_cv}*<br>{_shift_cell(df, var, 'convex', r_cv, s_cv)} |")
    return lines


def _backlash_table(df: pd.DataFrame, cs_profile: str) -> list[str]:
    """Table 3 of the seed: each backlash objective's recommended adjustment and its trade-off, against the
    cs_profile CS."""
    p = f"{cs_profile}_"
    lines = ["## 3. Backlash", "",
             "| Design objective | Recommended adjustment | Associated trade-off / risk |", "|---|---|---|"]
    up_a, up_f, dn_g = ("rho_a", True), ("rho_f", True), ("gamma_deg", False)
    rows3 = [
        ("Reduce backlash magnitude", f"{p}backlash_mean_um", "-", [up_a, up_f, dn_g],
         "Increase ρa or ρf; decrease γ.",
         [Check("rho_a", True, f"{p}interference_margin_um", "-", None, "µm"),
          Check("rho_f", True, f"{p}interference_margin_um", "-", None, "µm"),
          Check("gamma_deg", False, "conjugate_length_convex_mm", "-", None, "mm")],
         "Increased risk of interference (ρa, ρf: the margin falls). Reduced conjugate zone on the convex arc (γ)."),
        ("Improve backlash uniformity", f"{p}backlash_std_um", "-", [up_a, up_f, dn_g],
         "Increase ρa or ρf; decrease γ.", None, "Same as above."),
        ("Maximise conjugate zone", "conjugate_length_mm", "+", [("rho_a", False), dn_g],
         "Decrease ρa; decrease γ.",
         [Check("rho_a", False, f"{p}backlash_mean_um", "+", None, "µm"),
          Check("gamma_deg", False, f"{p}backlash_mean_um", "+", None, "µm")],
         "Increased backlash magnitude."),
        ("Avoid interference", f"{p}interference_margin_um", "+", [("rho_a", False), ("rho_f", False)],
         "Use moderately small ρa and ρf.",
         [Check("rho_a", False, f"{p}backlash_mean_um", "+", None, "µm"),
          Check("rho_f", False, f"{p}backlash_mean_um", "+", None, "µm")],
         "May result in higher backlash."),
    ]
    for name, metric, want, moves, claim, risks, risk_claim in rows3:
        unit = "mm" if metric.endswith("_mm") else "µm"
        adj = [Check(v, up, metric, want, None, unit) for v, up in moves]
        adj_text = "<br>".join(f"{'increase' if c.increase else 'decrease'} {SYMBOL[c.var]}: "
                               f"{evaluate_check(df, c)[0]} — {_mark(evaluate_check(df, c)[1])}" for c in adj)
        if risks is None:
            risk_text = f"seed: *{risk_claim}*"
        else:
            risk_text = f"seed: *{risk_claim}*<br>" + "<br>".join(
                f"{'increase' if c.increase else 'decrease'} {SYMBOL[c.var]} → {label(c.metric)}: "
                f"{evaluate_check(df, c)[0]} — {_mark(evaluate_check(df, c)[1])}" for c in risks)
        lines.append(f"| {name} ({label(metric)}) | seed: *{claim}*<br>{adj_text} | {risk_text} |")
    return lines


def _invalid_lines(df: pd.DataFrame) -> list[str]:
    """The invalid designs of the sweeps, each with its rule (none: no lines)."""
    invalid = df[~df["valid"].astype(bool)]
    if not len(invalid):
        return []
    return ["", f"{len(invalid)} design(s) of the sweeps are invalid: "
            + ", ".join(f"{SYMBOL[r.sweep]} = {getattr(r, r.sweep):g} ({r.rule})" for r in invalid.itertuples())]
