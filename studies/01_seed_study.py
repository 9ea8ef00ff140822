# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # The seed's study, reproduced and discussed
#
# The seed paper (`../shared/seed/`) analyses one double-circular-arc harmonic drive — m 0.32 mm, Zf 160,
# Zc 162, w0* 1.0, ρa = ρf = 0.62 mm, γ = 11.8° — and then sweeps ρa, ρf and γ one at a time. It reports
# no numbers, only trends: three tables (conjugate zone, circular spline fit, backlash) and a conclusion.
# This notebook redoes that work with hdopt's model (`../shared/spec/MODEL.md`):
#
# 1. the base design's **zones** — conjugate (primary), secondary (double conjugation) and blank;
# 2. the **circular spline** the flexspline generates and the double circular arc fitted to it;
# 3. the **backlash of every tooth pair** and the interference margin;
# 4. the **sweeps** and the seed's three trend tables, each cell filled from our numbers with
#    agree / disagree;
# 5. where the model and the paper part, and why.
#
# Every number in the text below is printed by the code from this run; the prose says what the seed
# claims and where to look. Run it as a script (`python studies/01_seed_study.py`) or open it with
# jupytext. Figures go to `$HDOPT_STUDY_OUT` (default `studies/figures`). With `HDOPT_NOTEBOOK_SMALL=1`
# each sweep keeps only its two ends and the value nearest the base design (the tests run it so); the
# trend cells compare the ends of a sweep, so they come out the same as with the full sweeps.

# %%
import math
import os
import re
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import hdopt  # noqa: E402
from hdopt.io import plots
from hdopt.engine.analysis import analyse
from hdopt.model.profile import FlexsplineTooth
from hdopt.workflows.study import run_study, trends_markdown

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)
SMALL = os.environ.get("HDOPT_NOTEBOOK_SMALL", "") not in ("", "0")
pd.set_option("display.width", 160)
pd.set_option("display.max_columns", 20)


def show(fig, name):
    """Save a figure to OUT; inside a notebook also display it."""
    return plots.show(fig, OUT / name)


def yes(flag):
    return "yes" if flag else "no"


cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml")
a = analyse(cfg.design(), cfg.numerics())
m = a.metrics()
t, z = a.tooth, a.zones

# %% [markdown]
# ## 1. Zones of the base design
#
# The seed: the *conjugate zone* is the part of the flank u for which the conjugate condition has a real
# solution; the flank is often *doubly conjugate* — two wave-generator angles satisfy the condition for one
# flank point — so there is a primary and a secondary zone, which the seed says "enhance torsional
# stiffness"; between them lies a *blank* zone, "detrimental" because fewer teeth share the load there.
# hdopt counts a root as a contact only inside the circular spline's radial band (MODEL.md §5), measures
# the blank zone in pose φ, and asks a further question the seed does not: does the secondary contact
# really touch the circular spline that the primary contacts generate (`double_contact_length_mm`)?

# %%
seg_len = {"convex": t.l1, "tangent": t.l2 - t.l1, "concave": t.l3 - t.l2}
zone_table = pd.DataFrame(
    [(s, seg_len[s], m["conjugate_length_by_segment_mm"][s]) for s in seg_len]
    + [("whole flank", t.l3, m["conjugate_length_mm"])], columns=["segment", "length_mm", "conjugate_mm"])
zone_table["share_in_contact"] = zone_table.conjugate_mm / zone_table.length_mm
print(zone_table.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
print(f"\nsecondary (doubly conjugate) length {m['secondary_length_mm']:.4f} mm, "
      f"of which touching the conjugate CS within {cfg.analysis.contact_tolerance_um:g} µm: "
      f"{m['double_contact_length_mm']:.4f} mm")
print("pose intervals with a contact [deg]: "
      + ", ".join(f"{math.degrees(lo):.2f} … {math.degrees(hi):.2f}" for lo, hi in z.pose_intervals))
print(f"blank zone {m['blank_zone_deg']:.2f}° between them; poses with contact {m['contact_poses_deg']:.2f}° in all")
show(plots.conjugate_zones(a), "seed_zones.png")

# %%
double = m["secondary_length_mm"] > 0
touching = m["double_contact_length_mm"] > 0
print(f"double conjugation (a second root of the conjugate condition in the band): {yes(double)}")
print(f"a blank zone between primary and secondary zone: {yes(m['blank_zone_deg'] > 0)}")
print(f"the secondary contacts carry load (touch the generated CS): {yes(touching)}")
if double and not touching:
    print("→ the seed's 'two conjugate zones enhance torsional stiffness' needs the second zone to touch the CS: "
          "in this design it does not, the circular spline is cut by the primary contacts only and the "
          "secondary roots lie off it.")

# %% [markdown]
# ## 2. The circular spline: conjugate and fitted
#
# The seed: the circular spline generated by the flexspline "is not a perfect double circular arc", but is
# approximated by best-fit circular arcs whose radii and centres follow the flexspline's parameters; the
# flexspline's convex arc governs the circular spline's concave arc and vice versa. hdopt fits one
# geometric least-squares circle to the points each flexspline arc generates and joins them by their
# common tangent (MODEL.md §6). Below: the radii and centres, the deviation of the conjugate points from the
# fitted flank, and the tooth pair.

# %%
f = a.fitted_summary()
print(f"conjugate CS: {len(a.conjugate_cs.u)} points, undercut: {yes(m['cs_undercut'])}")
for arc, fs_arc, rho in (("concave", "convex", a.design.rho_a), ("convex", "concave", a.design.rho_f)):
    cx, cy = f[arc]["centre"]
    print(f"CS {arc} arc (from the FS {fs_arc} arc, ρ = {rho:g} mm): radius {f[arc]['radius']:.5f} mm "
          f"({(f[arc]['radius'] - rho) * 1e3:+.2f} µm from ρ), centre ({cx:.5f}, {cy:.5f}) mm in S2")
print(f"deviation conjugate ↔ fitted: max {f['max_dev_um']:.4f} µm, rms {f['rms_dev_um']:.4f} µm "
      f"(signed extremes {f['max_dev_signed_um'][0]:+.4f} / {f['max_dev_signed_um'][1]:+.4f} µm, "
      f"+ into the CS material); points fitted {f['n_fit_points']}")
print(f"the largest deviation is {f['max_dev_um'] / m['fitted']['backlash_mean_um']:.1e} of the mean backlash")

cs = a.conjugate_cs
dev = a.fitted_cs.distance(cs.x2, cs.y2, signed=True) * 1e3
worst = ("convex", "tangent", "concave")[int(cs.segment[np.argmax(np.abs(dev))])]
print(f"the largest deviation lies on the part generated by the FS {worst} segment")
with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    for s, name in enumerate(("convex", "tangent", "concave")):
        sel = cs.segment == s
        ax.plot(np.hypot(cs.x2[sel], cs.y2[sel]), dev[sel], ".", ms=3, label=f"generated by the FS {name} segment")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("radius R in S2 [mm]")
    ax.set_ylabel("conjugate − fitted [µm]  (+: into the CS)")
    ax.set_title("Deviation of the conjugate circular spline from the fitted double arc")
    ax.legend(fontsize=8)
show(fig, "seed_cs_deviation.png")
show(plots.tooth_pair(a, cfg.analysis.plot_pose_deg), "seed_tooth_pair.png")

# %% [markdown]
# ## 3. Backlash of every tooth pair
#
# The seed defines backlash as the shortest distance between the non-contacting profiles in the meshing
# position, negative meaning interference, and asks for a "minimal, uniformly distributed" backlash over
# the simultaneously engaged pairs. hdopt's backlash of pair j (MODEL.md §7) is the circumferential play
# gap_L + gap_R on the CS pitch circle at φ_j = j·360°/Zf, against the conjugate and against the fitted
# circular spline. Over the *whole path*, not only at the pairs' positions, two numbers: the least gap, which
# is zero (up to the fit) wherever the flank touches its CS, so it only says whether anything overlaps; and
# the interference margin, the least gap *beyond the walls of the contact basin* (the poses of the primary
# contacts, bounded on each side by the first hump of the gap standing `contact_tolerance_um` above the
# contact): negative, the tooth runs into the CS outside its designed contact by that much; positive, the
# clearance it keeps there. The table lists every engaged pair; the figure shows the gap over the path with
# the basin shaded, the walls dotted and the margin marked.

# %%
rows = []
for name in ("conjugate", "fitted"):
    p = a.backlash[name].pairs
    for j in np.nonzero(p.engaged)[0]:
        rows.append((name, j, math.degrees(p.phi[j]), p.gap_left[j] * 1e3, p.gap_right[j] * 1e3, p.backlash[j] * 1e3))
pairs = pd.DataFrame(rows, columns=["cs_profile", "j", "phi_deg", "gap_left_um", "gap_right_um", "backlash_um"])
wide = pairs.pivot(index="j", columns="cs_profile", values="backlash_um")
wide.insert(0, "phi_deg", pairs[pairs.cs_profile == "fitted"].set_index("j").phi_deg)
print(wide.to_string(float_format=lambda v: f"{v:.3f}"))
for name in ("conjugate", "fitted"):
    b, mm = a.backlash[name], m[name]
    print(f"{name:9s} CS: {mm['engaged_pairs']} of {a.design.z_f // 4 + 1} pairs engaged; mean {mm['backlash_mean_um']:.2f}, "
          f"std {mm['backlash_std_um']:.2f}, max {mm['backlash_max_um']:.2f} µm; interference margin "
          f"{mm['interference_margin_um']:+.3f} µm at φ = {mm['interference_at_phi_deg']:.2f}° ({b.margin.kind}); "
          f"least gap {mm['least_gap_um']:+.4f} µm at φ = {mm['least_gap_at_phi_deg']:.2f}°; contact basin "
          f"{mm['contact_basin_deg'][0]:.2f}° … {mm['contact_basin_deg'][1]:.2f}°, walls at "
          + " and ".join("none" if w is None else f"{w:.2f}°" for w in mm["walls_deg"]))
both = wide.dropna()
print(f"largest difference fitted − conjugate over the pairs: {np.abs(both.fitted - both.conjugate).max():.4f} µm")
show(plots.backlash(a), "seed_backlash.png")

# %%
fb = wide["fitted"].dropna().to_numpy()
monotone = bool(np.all(np.diff(fb) >= -1e-3))
print(f"backlash grows from the major axis outwards (every pair ≥ the one before): {yes(monotone)}")
print(f"uniformity: std / mean = {m['fitted']['backlash_std_um'] / m['fitted']['backlash_mean_um']:.2f}; the last engaged "
      f"pair has {fb[-1] / max(fb[len(fb) // 2], 1e-9):.1f}× the backlash of the middle one")
margin = m["fitted"]["interference_margin_um"]
kind = a.backlash["fitted"].margin.kind
where = {"edge": "at the end of engagement, where the flanks' radial spans stop overlapping",
         "zoom": "at a local minimum of the gap", "grid": "at a pose of the grid"}.get(kind, kind)
if margin < 0:
    print(f"the base design interferes outside its contact: margin {margin:+.3f} µm at φ = "
          f"{m['fitted']['interference_at_phi_deg']:.2f}° ({where}), against the conjugate CS "
          f"{m['conjugate']['interference_margin_um']:+.3f} µm — a property of the tooth's path, not of the fit")
else:
    print(f"the base design keeps {margin:+.3f} µm of clearance outside its contact, at φ = "
          f"{m['fitted']['interference_at_phi_deg']:.2f}° ({where})")

# %% [markdown]
# ## 4. The seed's parametric study
#
# Each of ρa, ρf, γ swept alone around the base design over the seed's ranges (`configs/seed_study.yaml`,
# the same run as `hdopt study configs/seed_study.yaml`). `trends_markdown` fills the seed's three tables:
# every cell quotes the seed, gives the change of our metric from one end of the sweep to the other, its
# size class (the thresholds are printed with the tables, and nothing is tuned to agree) and whether it
# agrees. The tables follow, then the count of agreements, table by table.

# %%
scfg = hdopt.load_config(REPO / "configs" / "seed_study.yaml")
base = scfg.study_base()
sweeps = {k: list(v) for k, v in scfg.study.sweeps.items()}
if SMALL:
    sweeps = {k: sorted({v[0], v[-1], min(v, key=lambda x: abs(x - base[k]))}) for k, v in sweeps.items()}
print(f"{'small' if SMALL else 'full'} sweeps: " + "; ".join(f"{k} {v}" for k, v in sweeps.items()))
study = run_study(scfg.design(), scfg.numerics(), base, sweeps)
study.to_csv(OUT / "study.csv", index=False, float_format="%.12g")
trends = trends_markdown(study, scfg.analysis.cs_profile)
(OUT / "trends.md").write_text(trends, encoding="utf-8")
plots.write_study_figures(study, OUT)
print(f"{len(study)} designs, {int(study.valid.sum())} valid; study.csv, trends.md, study_*.png in {OUT}")
try:
    from IPython import get_ipython
    from IPython.display import Markdown, display
    in_notebook = get_ipython() is not None
except ImportError:
    in_notebook = False
if in_notebook:
    display(Markdown(trends))
else:
    print(trends)


# %%
def trend_cells(md: str) -> pd.DataFrame:
    """One row per statement of trends.md: table, row, column, the seed's claim, our change, the verdict."""
    rows, table, header = [], None, None
    for line in md.splitlines():
        if line.startswith("## "):
            table, header = line[3:].split(". ", 1)[-1], None
            continue
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None:
                header = cells
                continue
            for col, cell in zip(header[1:], cells[1:]):
                parts = cell.split("<br>")
                claim = parts[0].removeprefix("seed: ").strip("*")
                for part in parts[1:]:
                    hit = re.search(r"^(.*) — (agrees|\*\*disagrees\*\*|n/a)$", part)
                    if hit:
                        rows.append((table, cells[0], col, claim, hit.group(1), hit.group(2).strip("*")))
        elif table and line.startswith("- seed: "):            # a statement of its own, as a list item
            parts = line.removeprefix("- ").split("<br>")
            claim = parts[0].removeprefix("seed: ").strip("*")
            for part in parts[1:]:
                hit = re.search(r"^(.*) — (agrees|\*\*disagrees\*\*|n/a)$", part)
                if hit:
                    rows.append((table, claim, "margin", claim, hit.group(1), hit.group(2).strip("*")))
        elif table and " — " in line and line.startswith("The seed also says"):
            hit = re.search(r"^The seed also says (.*): (.*) — (agrees|\*\*disagrees\*\*|n/a)\.$", line)
            if hit:
                rows.append((table, "Decrease ρa", "Secondary zone", hit.group(1), hit.group(2), hit.group(3).strip("*")))
    return pd.DataFrame(rows, columns=["table", "row", "column", "seed", "ours", "verdict"])


cells = trend_cells(trends)
assert (cells.verdict == "agrees").sum() == trends.count("— agrees")
assert (cells.verdict == "disagrees").sum() == trends.count("**disagrees**")
tally = cells.pivot_table(index="table", columns="verdict", values="seed", aggfunc="count", fill_value=0)
tally.loc["all"] = tally.sum()
print(tally.to_string())
print("\nThe statements our model does not reproduce:")
for r in cells[cells.verdict == "disagrees"].itertuples():
    print(f"  [{r.table}] {r.row} / {r.column}: seed '{r.seed}' — ours {r.ours}")

# %% [markdown]
# ## 5. Where the model and the paper part, and why
#
# Four explanations for the disagreements, each followed by the check, computed over the same sweeps, that
# confirms or refutes it: what the zone lengths measure, how the tooth is built, what the margin measures,
# and how large the sweeps are.
#
# **The convex arc is conjugate end to end.** If every point of the convex arc has a contact, the convex
# conjugate zone *is* the convex arc's length l1, and ρa or γ can change it only as much as they change l1
# (the tangent is fixed around the pitch point, MODEL.md §3, so a smaller ρa reaches the tip circle a
# little later). The seed's "significant increase" for a smaller ρa, and its "decrease" for a larger γ,
# would need the convex zone to be partly non-conjugate. The first check prints the share of each arc in
# contact for every design of the sweeps, and how much l1 moves.

# %%
geo = []
for r in study[study.valid.astype(bool)].itertuples():
    tt = FlexsplineTooth.from_design(replace(scfg.design(), rho_a=r.rho_a, rho_f=r.rho_f, gamma=math.radians(r.gamma_deg)))
    geo.append({"sweep": r.sweep, "rho_a": r.rho_a, "rho_f": r.rho_f, "gamma_deg": r.gamma_deg, "l1_mm": tt.l1,
                "convex_share": r.conjugate_length_convex_mm / tt.l1,
                "concave_share": r.conjugate_length_concave_mm / (tt.l3 - tt.l2),
                "secondary_mm": r.secondary_length_mm, "blank_deg": r.blank_zone_deg,
                "double_contact_mm": r.double_contact_length_mm})
geo = pd.DataFrame(geo)
print(geo.to_string(index=False, float_format=lambda v: f"{v:.4f}"))
full_convex = bool(np.all(geo.convex_share > 1 - 1e-9))
print(f"\nconvex arc fully conjugate in every design: {yes(full_convex)}")
for var in ("rho_a", "gamma_deg"):
    s = geo[geo.sweep == var].sort_values(var)
    print(f"over the {var} sweep l1 runs {s.l1_mm.iloc[0]:.4f} → {s.l1_mm.iloc[-1]:.4f} mm "
          f"({(s.l1_mm.iloc[-1] / s.l1_mm.iloc[0] - 1) * 100:+.1f} %)")

# %% [markdown]
# **Each flexspline arc moves only its own circular spline arc.** With the common tangent fixed at the
# pitch point (B and C depend on γ only), ρa changes the convex arc and nothing else, ρf the concave arc
# and nothing else. So the circular spline arc generated by the *other* flexspline arc cannot move at all:
# the seed's "radius nearly constant; centre shifts noticeably" for the CS convex arc when ρa grows
# describes a construction in which the tangent moves with ρa (e.g. arc centres on fixed lines, as in
# Liu's centre-based tooth, `configs/liu2025.yaml`). The seed's complementary relationship itself —
# convex governs concave, and vice versa — is tested by the same numbers. Printed: how far each CS arc's
# radius and centre move over each sweep (the points fitted are resampled with every design, so "in
# place" allows 0.01 µm), and how closely a CS arc's radius follows the flexspline radius that generates it.

# %%
def arc_motion(var, arc):
    s = study[(study.sweep == var) & study.valid.astype(bool)].sort_values(var)
    cx, cy, rad = (s[f"fitted_cs_{arc}_{k}"].to_numpy() for k in ("centre_x", "centre_y", "radius"))
    return (rad[-1] - rad[0]) * 1e3, math.hypot(cx[-1] - cx[0], cy[-1] - cy[0]) * 1e3, rad.mean()


motion = pd.DataFrame([(var, arc, *arc_motion(var, arc)) for var in sweeps for arc in ("concave", "convex")],
                      columns=["sweep", "CS arc", "radius_change_um", "centre_shift_um", "mean_radius_mm"])
motion["shift_per_radius"] = motion.centre_shift_um * 1e-3 / motion.mean_radius_mm
print(motion.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
for var, arc in (("rho_a", "convex"), ("rho_f", "concave")):
    r = motion[(motion.sweep == var) & (motion["CS arc"] == arc)].iloc[0]
    still = abs(r.radius_change_um) < 1e-2 and r.centre_shift_um < 1e-2
    print(f"sweeping {var} leaves the CS {arc} arc in place (radius and centre within 0.01 µm): {yes(still)}")
for var, arc in (("rho_a", "concave"), ("rho_f", "convex")):
    s = study[(study.sweep == var) & study.valid.astype(bool)].sort_values(var)
    slope = np.polyfit(s[var], s[f"fitted_cs_{arc}_radius"], 1)[0]
    off = (s[f"fitted_cs_{arc}_radius"] - s[var]).abs().max() * 1e3
    print(f"CS {arc} radius against {var}: slope {slope:.4f}, at most {off:.2f} µm from {var} itself")
g = motion[motion.sweep == "gamma_deg"]
print(f"sweeping γ: the CS radii change by at most {g.radius_change_um.abs().max():.3g} µm while the centres move "
      f"{g.centre_shift_um.min():.0f}–{g.centre_shift_um.max():.0f} µm: γ tilts the flank and carries the arcs "
      "with it, the seed's 'very minor changes' holds for the radii, not for the centres")

# %% [markdown]
# **Backlash against interference.** The seed recommends larger ρa, ρf and a smaller γ for less and more
# uniform backlash, and names interference as the risk of the radii: "a smaller ρa increases backlash but
# provides a larger safety margin against interference". Our margin (the least gap beyond the contact
# basin's walls, section 3) measures that safety margin; the check below lists, per sweep, the designs that
# keep a non-negative margin and their backlash, and trends.md's last section judges the seed's margin
# statements one by one. The seed's table 3 also contains a tension of its own:
# "maximise conjugate zone: decrease γ" with the risk "increased backlash", while the row above it says
# decreasing γ *reduces* backlash. Both statements are about the same metric over the same sweep in
# opposite directions, so a model can agree with at most one of them; the check prints which.

# %%
p = f"{scfg.analysis.cs_profile}_"
for var in sweeps:
    s = study[(study.sweep == var) & study.valid.astype(bool)].sort_values(var)
    ok = s[s[f"{p}interference_margin_um"] >= 0.0]
    print(f"{var:9s}: margin ≥ 0 at {var} = {', '.join(f'{v:g}' for v in ok[var]) or 'none'}; "
          f"backlash mean there {', '.join(f'{v:.1f}' for v in ok[f'{p}backlash_mean_um']) or '—'} µm; "
          f"least margin of the sweep {s[f'{p}interference_margin_um'].min():+.2f} µm at {var} = "
          f"{s.loc[s[f'{p}interference_margin_um'].idxmin(), var]:g}")
lo_b = study.loc[study[f"{p}backlash_mean_um"].idxmin()]
print(f"the least backlash of all sweeps ({lo_b[f'{p}backlash_mean_um']:.1f} µm, {lo_b.sweep} = {lo_b[lo_b.sweep]:g}) "
      f"has margin {lo_b[f'{p}interference_margin_um']:+.2f} µm")
for r in cells[cells.table == "Safety margin against interference"].itertuples():
    print(f"seed: '{r.seed}' — ours: {r.ours}: {r.verdict}")
g_red = cells[(cells.row.str.startswith("Reduce backlash")) & cells.ours.str.startswith("decrease γ")].verdict.iloc[0]
g_max = cells[(cells.row.str.startswith("Maximise conjugate")) & cells.ours.str.startswith("decrease γ →")].verdict.iloc[0]
print(f"'decrease γ reduces backlash': {g_red}; 'decrease γ (for a larger zone) increases backlash': {g_max}"
      + (" — as they must, not both" if g_red != g_max else ""))

# %% [markdown]
# **Which parameter matters most?** The seed concludes that γ is "the most significant parameter for
# controlling backlash" and that ρa "strongly influences the size of the conjugate zone". The sweeps cover
# different relative ranges, so the check below gives both the change over each sweep and the elasticity at
# the base design (relative change of the metric per relative change of the parameter, from the two sweep
# values nearest the base).

# %%
def elasticity(var, metric):
    s = study[(study.sweep == var) & study.valid.astype(bool)].sort_values(var)
    x, y = s[var].to_numpy(float), s[metric].to_numpy(float)
    i = np.argsort(np.abs(x - base[var]))[:2]
    (x0, x1), (y0, y1) = x[np.sort(i)], y[np.sort(i)]
    ym = np.interp(base[var], x, y)
    return ((y1 - y0) / ym) / ((x1 - x0) / base[var]) if ym else math.nan


metrics = {"backlash mean": f"{p}backlash_mean_um", "backlash std": f"{p}backlash_std_um",
           "conjugate length": "conjugate_length_mm", "blank zone": "blank_zone_deg"}
rank = []
for label, col in metrics.items():
    for var in sweeps:
        s = study[(study.sweep == var) & study.valid.astype(bool)].sort_values(var)
        rank.append((label, var, (s[col].iloc[-1] - s[col].iloc[0]) / abs(s[col].iloc[0]), elasticity(var, col)))
rank = pd.DataFrame(rank, columns=["metric", "variable", "change_over_sweep", "elasticity_at_base"])
print(rank.to_string(index=False, float_format=lambda v: f"{v:+.3f}"))
for label in metrics:
    r = rank[rank.metric == label]
    top_s = r.loc[r.change_over_sweep.abs().idxmax(), "variable"]
    top_e = r.loc[r.elasticity_at_base.abs().idxmax(), "variable"]
    print(f"{label}: largest change over the seed's ranges: {top_s}; largest elasticity at the base: {top_e}")

# %% [markdown]
# ## Summary
#
# The seed's claims, each with the verdict of this run (the cells of section 4 behind it).

# %%
def verdicts(table_prefix, row_prefix, column=None):
    c = cells[cells.table.str.startswith(table_prefix) & cells.row.str.startswith(row_prefix)]
    if column:
        c = c[c.column.str.startswith(column)]
    n = len(c)
    k = int((c.verdict == "agrees").sum())
    return f"{k}/{n} statements agree" if n else "not in the tables"


claims = [
    ("smaller γ, larger ρa or ρf: less backlash",
     verdicts("Backlash", "Reduce backlash", "Recommended")),
    ("smaller γ, larger ρa or ρf: more uniform backlash", verdicts("Backlash", "Improve backlash", "Recommended")),
    ("... at the price of interference (ρa, ρf) and of a smaller convex zone (γ)",
     verdicts("Backlash", "Reduce backlash", "Associated")),
    ("smaller γ shrinks the blank zone, larger γ widens it", verdicts("Conjugate zone", "Increase γ", "Blank")),
    ("smaller ρa enlarges the conjugate zone", verdicts("Conjugate zone", "Decrease ρa")),
    ("ρf barely touches the conjugate zone", verdicts("Conjugate zone", "Increase ρf")),
    ("FS convex arc ↔ CS concave arc, FS concave ↔ CS convex",
     verdicts("Circular spline", "Increase ρa") + " (ρa), " + verdicts("Circular spline", "Increase ρf") + " (ρf)"),
    ("γ barely changes the fitted circular spline", verdicts("Circular spline", "Increase γ")),
    ("smaller ρa or γ maximise the conjugate zone", verdicts("Backlash", "Maximise conjugate", "Recommended")),
    ("... at the price of more backlash", verdicts("Backlash", "Maximise conjugate", "Associated")),
    ("small ρa, ρf avoid interference", verdicts("Backlash", "Avoid interference", "Recommended")),
    ("... at the price of more backlash", verdicts("Backlash", "Avoid interference", "Associated")),
    ("a smaller ρa: more backlash but a larger safety margin against interference",
     verdicts("Safety margin", "a smaller ρa")),
    ("larger ρa or ρf: interference", verdicts("Safety margin", "as ρa") + " (ρa), "
     + verdicts("Safety margin", "[increasing ρf]") + " (ρf)"),
    ("... especially near the major axis", verdicts("Safety margin", "[the risk")),
]
for claim, v in claims:
    print(f"- {claim}: {v}")
total = tally.loc["all"]
print(f"\nin all: {int(total.get('agrees', 0))} statements agree, {int(total.get('disagrees', 0))} disagree "
      f"(base design: conjugate length {m['conjugate_length_mm']:.4f} mm, fitted backlash mean "
      f"{m['fitted']['backlash_mean_um']:.1f} µm, margin {m['fitted']['interference_margin_um']:+.2f} µm)")
