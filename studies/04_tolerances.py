# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # Design review under manufacturing tolerances
#
# A tooth is cut with errors: the flexspline's arcs and tangent are a few micrometres off, the wave
# generator's deflection w0 is a little off, and each flank is a little thicker or thinner than drawn. The
# circular spline, once cut, does not follow the flexspline that meshes with it. MODEL.md §10–§11 model
# exactly that: every Monte Carlo sample perturbs the flexspline and the wave generator and meshes it with
# a **fixed** circular spline (the nominal design's fitted CS, moved only by its own flank offset). This
# notebook uses the tolerance model of `configs/seed_tolerance.yaml` throughout and asks three questions:
#
# 1. **The seed's base design against a robust design.** How wide is the backlash band, how likely is
#    interference, which tolerance drives it (tornado)? The robust design comes from a small Pareto
#    optimisation whose interference objective and constraint are a *percentile* of the tolerance model
#    (`interference_margin_um@p5`, first order: metric + z·σ_lin, `configs/tolerance_robust.yaml`); it is
#    then checked by the Monte Carlo with its own fitted CS held fixed.
# 2. **The seed's statements on interference with the circular spline held fixed.** The seed (and
#    `studies/01_seed_study.py`) regenerates the circular spline for every flexspline of a sweep. In the
#    shop the circular spline is already there: here ρa, ρf and γ vary one at a time against the *base
#    design's* fitted CS (`circular.profile: given`), and the seed's statements about interference —
#    "especially near the major axis" among them — are judged for both, side by side.
# 3. **First order against Monte Carlo.** σ_lin (exact derivatives, CS fixed) against the Monte Carlo σ
#    of each summary metric, for several designs, and where and why they part.
#
# Every number is printed by the code from this run; the prose says what to look at. Run it as a script
# (`python studies/04_tolerances.py`) or open it with jupytext. Figures go to `$HDOPT_STUDY_OUT` (default
# `studies/figures`). `HDOPT_NOTEBOOK_SMALL=1` (the tests) uses few samples, a tiny optimisation and the
# sweeps' two ends and base value only; otherwise the config files' budgets and finer sweeps.

# %%
import json
import math
import os
import re
import shutil
import time
from statistics import NormalDist
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import hdopt  # noqa: E402
from hdopt.engine.analysis import analyse
from hdopt.io import plots
from hdopt.metrics import TOLERANCE_SUMMARY, axis_label, flat_metrics, metric_label, split_percentile
from hdopt.model.profile import FlexsplineTooth
from hdopt.model.wave import to_s2
from hdopt.optimise.run import run_optimise
from hdopt.workflows.study import NEAR_MAJOR_AXIS, SYMBOL, margin_statements, run_study, trends_markdown
from hdopt.workflows.tolerance import INTERFERENCE_THRESHOLD_UM, run_tolerance

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)
SMALL = os.environ.get("HDOPT_NOTEBOOK_SMALL", "") not in ("", "0")
SUMMARY = (*TOLERANCE_SUMMARY, "backlash_std_um")   # the summary metrics, and the std whose curvature section 3 reads
SAMPLES = 150 if SMALL else None                      # None: the config's tolerance.samples
BUDGET = {"pop_size": 16, "generations": 6} if SMALL else {}   # {}: the config's own pop_size, generations
TARGET_P = 0.01            # the overlap probability the clearance allowance of section 1 aims at
MOVED_DEG = 1.0            # a sample's minimum "moved" when it lies this far (pose) from the nominal's
pd.set_option("display.width", 170)
pd.set_option("display.max_columns", 24)


def show(fig, name):
    """Save a figure to OUT; inside a notebook also display it."""
    return plots.show(fig, OUT / name)


def yes(flag):
    return "yes" if flag else "no"


def runs(values, among) -> str:
    """Values of a sweep as runs of consecutive sweep values: '0.4 … 0.6 (9 values), 0.9'."""
    among = sorted(among)
    idx = sorted(among.index(v) for v in values)
    out, i = [], 0
    while i < len(idx):
        j = i
        while j + 1 < len(idx) and idx[j + 1] == idx[j] + 1:
            j += 1
        lo, hi = among[idx[i]], among[idx[j]]
        out.append(f"{lo:g}" if i == j else f"{lo:g}, {hi:g}" if j == i + 1 else f"{lo:g} … {hi:g} ({j - i + 1} values)")
        i = j + 1
    return ", ".join(out) or "—"


TOL_CFG = hdopt.load_config(REPO / "configs" / "seed_tolerance.yaml")
ROBUST_CFG = REPO / "configs" / "tolerance_robust.yaml"
BASE_CFG = hdopt.load_config(REPO / "configs" / "seed_base.yaml")
assert TOL_CFG.design() == BASE_CFG.design(), "seed_tolerance.yaml tolerances the seed's base design"
NEAR_DEG = 360.0 * NEAR_MAJOR_AXIS                    # "near the major axis", as trends.md judges it
model = TOL_CFG.as_dict()["tolerance"]
print(f"tolerance model ({'small' if SMALL else 'full'} run: {SAMPLES or TOL_CFG.tolerance.samples} samples, seed "
      f"{TOL_CFG.tolerance.seed}, CS {TOL_CFG.tolerance.cs}):")
for name, (key, sigma) in TOL_CFG.tolerances().items():
    spread = model["parameters"][name]
    kind = f"sd {spread['sd']:g}" if spread.get("sd") is not None else f"± {spread['plus_minus']:g} (uniform)"
    print(f"  {key:28s} {kind:18s} σ = {sigma:g}")


def tolerance_config(x: dict | None = None, circular: dict | None = None):
    """seed_tolerance.yaml with the flexspline variables x (rho_a, rho_f, gamma_deg) and any circular
    values set; the samples of this run. tolerance.cs stays nominal: the samples mesh with this design's
    own fitted CS."""
    data = TOL_CFG.as_dict()
    data["flexspline"].update(x or {})
    data["circular"].update(circular or {})
    if SAMPLES:
        data["tolerance"]["samples"] = SAMPLES
    return hdopt.load_config(data)


# %% [markdown]
# ## 1. The seed's base design and a robust design under the same tolerances
#
# **The robust optimisation.** `configs/tolerance_robust.yaml` is `configs/seed_pareto.yaml`'s search
# (same bounds and objectives) with the interference margin replaced by its 5th percentile under the
# tolerance model, as objective and as constraint (≥ 0: no interference outside the designed contact in
# 95 % of the gears, to first order; checked below against the two files). Each candidate's σ_lin is computed with the candidate's own fitted CS
# held fixed — the CS one would cut for it. From the front we take the design with the **least working
# backlash** (`backlash_working_mean_um`, the play of the pairs near the major axis) — the robust counterpart
# of the seed's base design — and,
# for comparison, the front's **knee** and the ASF choice of the weights in the file. The run's folder is written below OUT.

# %%
rcfg = hdopt.load_config(ROBUST_CFG, [f"optimise.{k}={v}" for k, v in BUDGET.items()])
assert rcfg.as_dict()["tolerance"]["parameters"] == model["parameters"], \
    "tolerance_robust.yaml must carry seed_tolerance.yaml's tolerance model"
RUN = OUT / "tolerance_robust_run"
if RUN.exists():                         # this notebook's own folder from an earlier run
    shutil.rmtree(RUN)
run = run_optimise(rcfg, RUN)
front = pd.read_csv(RUN / "pareto.csv")
selected = json.loads((RUN / "selected.json").read_text(encoding="utf-8"))
names = list(run["objectives"])
robust_name = next(n for n in names if "@" in n)
Q_ROBUST = split_percentile(robust_name)[1]                 # the percentile of the robust objective
Z5 = NormalDist().inv_cdf(Q_ROBUST / 100.0)
pareto = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml")
assert rcfg.variables() == pareto.variables(), "tolerance_robust.yaml searches seed_pareto.yaml's box"
assert [split_percentile(n)[0] for n in names] == list(pareto.optimise.objectives), "… for its objectives"
print(f"{run['algorithm']}, population {run['pop_size']}, {run['generations']} generations: {run['evaluations']} "
      f"designs in {run['wall_time_s']:.1f} s ({run['ms_per_evaluation']:.1f} ms each, σ_lin included); "
      f"feasible {run['counts']['feasible']}, front {run['front_size']}")
print("objectives: " + ", ".join(names) + "; constraints: "
      + ", ".join(f"{k} ≥ {v:g}" for k, v in run["constraints"].items()))
if not len(front):
    raise RuntimeError("the robust optimisation found no feasible design: widen the bounds or the budget")
VARS = ["rho_a", "rho_f", "gamma_deg"]
pick = front.loc[front["backlash_working_mean_um"].idxmin()]
designs = {"seed base": {v: float(TOL_CFG.study_base()[v]) for v in VARS},
           "robust": {v: float(pick[v]) for v in VARS}}
if selected.get("knee") is not None:
    designs["knee"] = {v: float(selected["knee"]["design"][v]) for v in VARS}
if selected.get("asf") is not None and all(max(abs(selected["asf"]["design"][v] - d[v]) for v in VARS) > 1e-9
                                           for d in designs.values()):
    designs["ASF choice"] = {v: float(selected["asf"]["design"][v]) for v in VARS}
print(pd.DataFrame(designs).T.to_string(float_format=lambda v: f"{v:.4f}"))
print("the robust design on the front: " + ", ".join(f"{n} {pick[n]:.4g}" for n in names))
bounds = run["variables"]
for key in ("robust", "knee"):
    if key in designs:
        on = [v for v, (lo, hi) in bounds.items() if min(designs[key][v] - lo, hi - designs[key][v]) <= 0.02 * (hi - lo)]
        print(f"{key}: " + (f"within 2 % of the bound of {', '.join(on)} — the robust optimum wants to leave the box "
                            "there" if on else "inside the search box"))

# %% [markdown]
# **The Monte Carlo.** For each design the samples of the tolerance model mesh with *that design's* fitted
# CS held fixed (`tolerance.cs: nominal` with the design's ρa, ρf, γ). MODEL.md §11 gives two
# probabilities. The **interference probability** is the share of samples whose interference margin (the
# least gap beyond the contact basin's walls, what the robust constraint bounds) is below 0: the tooth runs
# into the CS outside its designed contact. The **overlap probability** is the share whose least gap
# anywhere on the path is below −(the nominal fitted CS's deviation): any overlap, the designed contact
# pushed deeper included; it does not ask *where*. So the overlap is split in two: the samples whose least
# gap lies near the major axis — within the designed contact, where the nominal gap is zero and a thicker
# tooth overlaps at once (a preload) — and those whose least gap lies beyond.

# %%
SECONDS = {}                      # id(result): wall time of its Monte Carlo


def monte_carlo(x, circular=None):
    cfg = tolerance_config(x, circular)
    t0 = time.perf_counter()
    r = run_tolerance(cfg)
    SECONDS[id(r)] = time.perf_counter() - t0
    return r


mc = {k: monte_carlo(x) for k, x in designs.items()}


def where_interfering(r):
    """P(interference) (margin < 0) and P(overlap) of tolerance.json, the overlap split by where the least
    gap lies (near the major axis, or beyond)."""
    s, S = r.summary, r.samples[r.samples.valid.astype(bool)]
    over = S.least_gap_um < s["overlap_threshold_um"]
    near = S.least_gap_at_phi_deg.abs() <= NEAR_DEG
    return {"P(interference)": s["interference_probability"], "P(overlap)": s["overlap_probability"],
            "… near the major axis": float((over & near).mean()), "… beyond": float((over & ~near).mean())}


def stats_table(r, metrics=("backlash_mean_um", "least_gap_um", "interference_margin_um")):
    s = r.summary
    rows = {}
    for n in metrics:
        st = s["metrics"][n]
        rows[metric_label(n)] = {"nominal": s["nominal"][n], "p5": st["p5"], "p50": st["p50"], "p95": st["p95"],
                                 "σ_MC": st["sd"], "σ_lin": st["sd_linear"],
                                 "p5 first order": s["nominal"][n] + Z5 * st["sd_linear"]}
    return pd.DataFrame(rows).T


for k in ("seed base", "robust"):
    r = mc[k]
    print(f"\n{k}: ρa {designs[k]['rho_a']:.4f} mm, ρf {designs[k]['rho_f']:.4f} mm, γ {designs[k]['gamma_deg']:.3f}°; "
          f"{r.summary['valid_samples']} of {r.summary['samples']} samples valid, "
          f"{SECONDS[id(r)]:.1f} s")
    print(stats_table(r).to_string(float_format=lambda v: f"{v:+.3f}"))
    print("  " + "; ".join(f"{n} {v:.1%}" for n, v in where_interfering(r).items())
          + f" (interference: margin < {r.summary['interference_threshold_um']:g} µm; overlap: least gap < "
            f"{r.summary['overlap_threshold_um']:+.4f} µm)")
rb = mc["robust"].summary
p5_opt = float(pick[robust_name])
p5_here = rb["nominal"]["interference_margin_um"] + Z5 * rb["metrics"]["interference_margin_um"]["sd_linear"]
print(f"\nthe optimiser's {robust_name} of the robust design {p5_opt:+.4f} µm; nominal + z5·σ_lin of its Monte Carlo "
      f"run {p5_here:+.4f} µm (difference {abs(p5_opt - p5_here):.1e}); the Monte Carlo's own p5 "
      f"{rb['metrics']['interference_margin_um']['p5']:+.4f} µm, and P(interference) (margin < 0) "
      f"{rb['interference_probability']:.1%} where first order promises at most {Q_ROBUST:g} %")

# %% [markdown]
# **The backlash band and the tornado, base against robust.** The band is the 5–95 % range of each tooth
# pair's backlash over the samples; the tornado is each tolerance's first-order share (∂m/∂p·σ_p) of the
# spread of the mean backlash, the least gap and the margin, largest on top. The histograms lay the first-
# order normal over the Monte Carlo.

# %%
for k in ("seed base", "robust"):
    tag = k.replace(" ", "_")
    r = mc[k]
    show(plots.backlash_band_figure(r.band), f"tolerance_{tag}_band.png")
    show(plots.tornado(r.summary), f"tolerance_{tag}_tornado.png")
    show(plots.tolerance_histograms(r.samples, r.summary), f"tolerance_{tag}_histograms.png")

with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.0))
    for k, c in (("seed base", "#c0392b"), ("robust", "#2980b9")):
        b = mc[k].band.dropna(subset=["nominal_um"])
        for i, sl in enumerate((slice(None), b.phi_deg <= NEAR_DEG + 5)):
            bb = b[sl]
            ax[i].fill_between(bb.phi_deg, bb.p5_um, bb.p95_um, color=c, alpha=0.2)
            ax[i].plot(bb.phi_deg, bb.nominal_um, "o-", ms=2.5, lw=1.0, color=c, label=f"{k}: nominal, 5–95 %")
    for a_ in ax:
        a_.axhline(0.0, color="k", lw=0.6)
        a_.set_xlabel("pose of tooth pair φ_j [deg]")
        a_.set_ylabel("backlash [µm]")
        a_.legend(fontsize=8)
    ax[0].set_title("Backlash per pair under the tolerances")
    ax[1].set_title("… near the major axis")
    fig.tight_layout()
show(fig, "tolerance_band_base_vs_robust.png")

rows = []
for k in ("seed base", "robust"):
    s = mc[k].summary
    for n in ("backlash_mean_um", "least_gap_um", "interference_margin_um"):
        sens = s["sensitivities"][n]
        top = max(s["model"].items(), key=lambda kv: abs(sens[kv[1]["key"]]) * kv[1]["sigma"])
        share = (sens[top[1]["key"]] * top[1]["sigma"]) ** 2 / max(s["metrics"][n]["sd_linear"] ** 2, 1e-300)
        rows.append((k, n, top[0], f"{sens[top[1]['key']] * top[1]['sigma']:+.3f}", f"{share:.0%}"))
print(pd.DataFrame(rows, columns=["design", "metric", "largest tolerance", "(∂m/∂p)·σ_p", "share of σ_lin²"])
      .to_string(index=False))
wb, wr = where_interfering(mc["seed base"]), where_interfering(mc["robust"])
print(f"\nP(interference) (margin < 0): seed base {wb['P(interference)']:.1%} → robust {wr['P(interference)']:.1%}; "
      f"backlash mean p50 {mc['seed base'].summary['metrics']['backlash_mean_um']['p50']:.2f} → "
      f"{rb['metrics']['backlash_mean_um']['p50']:.2f} µm")
print(f"P(overlap) (anywhere): seed base {wb['P(overlap)']:.1%} → robust {wr['P(overlap)']:.1%}, of which "
      f"near the major axis {wb['… near the major axis']:.1%} → {wr['… near the major axis']:.1%}")

# %% [markdown]
# **A clearance allowance.** The designed contact has zero backlash by construction, so a flexspline tooth
# thicker than the circular spline's space overlaps there at once, whatever the exit margin — the share of
# the overlap "near the major axis" printed above; no choice of ρa, ρf, γ removes that. What does remove it
# is a deliberate relief of the CS flank (`circular.flank_offset_um`, material taken off the CS tooth). The
# first-order rate of the least gap per µm of that offset (from the sensitivities) gives the offset that
# lifts the Monte Carlo's `TARGET_P` quantile of the least gap to the overlap threshold; the Monte Carlo is
# then run again with that nominal offset to see what it achieves for both probabilities and what backlash
# it costs.

# %%
s0 = mc["robust"].summary
rate = s0["sensitivities"]["least_gap_um"]["circular.flank_offset_um"]
S0 = mc["robust"].samples
q = float(np.quantile(S0.least_gap_um[S0.valid.astype(bool)], TARGET_P))
allowance = max(0.0, (s0["overlap_threshold_um"] - q) / rate) if rate > 0 else math.nan
print(f"least gap of the robust design: {TARGET_P:.0%} quantile {q:+.3f} µm; rate {rate:.4f} µm per µm of CS flank "
      f"relief → allowance {allowance:.2f} µm")
if math.isfinite(allowance) and allowance > 0:
    mc_allow = monte_carlo(designs["robust"], {"flank_offset_um": allowance})
    w_allow, s_allow = where_interfering(mc_allow), mc_allow.summary
    print(f"with {allowance:.2f} µm of CS flank relief: P(overlap) {wr['P(overlap)']:.1%} → "
          f"{w_allow['P(overlap)']:.1%} (target {TARGET_P:.0%}); P(interference) (margin < 0) "
          f"{wr['P(interference)']:.1%} → {w_allow['P(interference)']:.1%}; "
          f"backlash mean p5/p50/p95 {s_allow['metrics']['backlash_mean_um']['p5']:.2f} / "
          f"{s_allow['metrics']['backlash_mean_um']['p50']:.2f} / {s_allow['metrics']['backlash_mean_um']['p95']:.2f} µm (without: "
          f"{rb['metrics']['backlash_mean_um']['p5']:.2f} / {rb['metrics']['backlash_mean_um']['p50']:.2f} / "
          f"{rb['metrics']['backlash_mean_um']['p95']:.2f}); pair 0 nominal {mc_allow.band.nominal_um.iloc[0]:+.2f} µm")

# %% [markdown]
# ## 2. The seed's statements on interference, with the circular spline held fixed
#
# The fixed CS is the base design's fitted CS, given as `circular.profile: given` with its two circles
# (`a.fitted_cs`). Each sweep of `configs/seed_study.yaml` changes one flexspline parameter; the study
# reports the metrics against the given CS (`given_*`: the CS held) and against the CS the new flexspline
# generates (`fitted_*`: the seed's way). The seed's interference statements — `margin_statements` and the
# interference cells of the backlash table in `trends_markdown` — are judged for both.

# %%
a = analyse(BASE_CFG.design(), BASE_CFG.numerics())
f = a.fitted_cs
given = {"concave": {"radius": f.concave_radius, "centre": list(f.concave_centre)},
         "convex": {"radius": f.convex_radius, "centre": list(f.convex_centre)}}
scfg = hdopt.load_config(REPO / "configs" / "seed_study.yaml")
data = scfg.as_dict()
data["circular"] = {**data["circular"], "profile": "given", "given": given}
data["analysis"] = {**data["analysis"], "cs_profile": "given"}
gcfg = hdopt.load_config(data)
base = scfg.study_base()
seed_sweeps = {k: list(v) for k, v in scfg.study.sweeps.items()}
if SMALL:
    sweeps = {k: sorted({v[0], v[-1], min(v, key=lambda x: abs(x - base[k]))}) for k, v in seed_sweeps.items()}
else:                                   # finer, the seed's values and the base among them: the same ends
    step = {"rho_a": 0.025, "rho_f": 0.025, "gamma_deg": 0.5}
    sweeps = {k: sorted({round(x, 6) for x in np.arange(v[0], v[-1] + step[k] / 2, step[k])} | set(v) | {base[k]})
              for k, v in seed_sweeps.items()}
print("sweeps: " + "; ".join(f"{k} {v[0]:g} … {v[-1]:g} ({len(v)} values)" for k, v in sweeps.items()))
study = run_study(gcfg.design(), gcfg.numerics(), base, sweeps)
study.to_csv(OUT / "tolerance_fixed_cs_study.csv", index=False, float_format="%.12g")
ok = study.valid.astype(bool)
print(f"{len(study)} designs, {int(ok.sum())} valid" + ("" if ok.all() else ": invalid "
      + ", ".join(f"{r.sweep} = {getattr(r, r.sweep):g} ({r.rule})" for r in study[~ok].itertuples())))
nominal = flat_metrics(analyse(gcfg.design(), gcfg.numerics()))
print(f"base design against the given CS: margin {nominal['given_interference_margin_um']:+.4f} µm, against its "
      f"fitted CS {nominal['fitted_interference_margin_um']:+.4f} µm (the given CS is its fitted one: difference "
      f"{abs(nominal['given_interference_margin_um'] - nominal['fitted_interference_margin_um']):.1e} µm)")
# MODEL.md §11: a margin below INTERFERENCE_THRESHOLD_UM (0) is interference; a least gap below OVERLAP_THR
# (µm, minus the fit's deviation) overlaps the CS, the designed contact pushed deeper included
OVERLAP_THR = -a.fitted_summary()["max_dev_um"]


def interference_fragments(md: str) -> list[tuple]:
    """(row, seed's claim, check, ours, verdict) of every statement of trends.md about interference."""
    out = []
    for line in md.splitlines():
        if line.startswith("|") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            row, groups = cells[0], cells[1:]
        elif line.startswith("- seed: "):
            row, groups = "margin statement", [line[2:]]
        else:
            continue
        for cell in groups:
            parts = cell.split("<br>")
            if not parts[0].startswith("seed: "):
                continue
            claim = parts[0].removeprefix("seed: ").strip("*")
            for part in parts[1:]:
                hit = re.search(r"^(.*) — (agrees|\*\*disagrees\*\*|n/a)$", part)
                if not hit:
                    continue
                text = hit.group(1)
                check, _, ours = text.partition(": ") if not text.startswith("the least margin") else \
                    ("where the least margin of the ρa sweep lies", "", text)
                topic = " ".join((row, claim, check))
                if "interference" in topic and "conjugate length" not in check:
                    out.append((re.sub(r" \((fitted|given) CS\)", "", row), claim,
                                re.sub(r" \((fitted|given) CS\)", "", check), ours, hit.group(2).strip("*")))
    return out


def verdict_frame(profile):
    md = trends_markdown(study, profile)
    (OUT / f"tolerance_trends_{profile}.md").write_text(md, encoding="utf-8")
    rows = interference_fragments(md)
    own = [line for line in margin_statements(study, profile) if line.startswith("- seed: ")]
    assert sum(r[0] == "margin statement" for r in rows) == sum(line.count(" — ") for line in own), "parser"
    return pd.DataFrame(rows, columns=["row", "seed", "check", f"ours ({profile})", profile])


vf, vg = verdict_frame("fitted"), verdict_frame("given")
side = vf.merge(vg, on=["row", "seed", "check"], how="outer", sort=False)
side = side.rename(columns={"fitted": "regenerated CS", "given": "fixed CS"})
print("the seed's statements about interference (regenerated CS: the seed's way; fixed CS: the base design's):")
for _, r in side.iterrows():
    print(f"\n  [{r['row']}] seed: '{r['seed']}'\n    {r['check']}\n"
          f"      regenerated CS: {r['ours (fitted)']} — {r['regenerated CS']}\n"
          f"      fixed CS:       {r['ours (given)']} — {r['fixed CS']}")
tally = side[["regenerated CS", "fixed CS"]].apply(lambda c: c.value_counts()).fillna(0).astype(int)
print("\n" + tally.to_string())
flip = side[side["regenerated CS"] != side["fixed CS"]]
print("verdicts that change when the CS is held: "
      + ("; ".join(f"{r['check']} ('{r['seed'][:50]}…'): {r['regenerated CS']} → {r['fixed CS']}"
                   for _, r in flip.iterrows()) or "none"))

# %% [markdown]
# **Where the interference and the overlap lie.** `margin_statements` judges "near the major axis" by the pose of the
# least *margin* of the ρa sweep only, and the margin looks beyond the contact basin's walls by
# definition. Held against a fixed CS the flexspline may also overlap *inside* its contact basin, which
# lies at the major axis. So each design of the sweeps is analysed again for the least gap inside the
# basin (`g0`, the designed contact: zero up to the fit with its own CS) besides the margin, and the
# table takes, for every sweep and both CS, the worst of each with its pose (for the basin: its middle) and
# whether it lies within the same `NEAR_MAJOR_AXIS` of the major axis. By MODEL.md §11 a margin below 0
# is interference, a gap in the basin below −(the fit's deviation) an overlap of the designed contact (the
# contact pushed deeper). The seed's "especially near the major axis" — the seed has the one word
# interference for both — is then judged again, by where the larger ρa and ρf overlap the CS.

# %%
SEG = ("convex", "tangent", "concave")
PIECE = ("concave", "line", "convex")


def margin_point(an, prof):
    """(kind, FS u [mm], FS segment, CS piece, gap recomputed there − margin [µm]) of the margin of prof."""
    b = an.backlash[prof]
    cs = an.given_cs if prof == "given" else an.fitted_cs
    t = an.tooth
    u = np.linspace(0.0, t.l3, 4001)
    x1, y1 = t.point(u)
    x2, y2 = (np.ravel(v) for v in to_s2(an.wave.kinematics(np.array([b.margin.phi1])), x1, y1))
    R, th = np.hypot(x2, y2), np.arctan2(x2, y2)
    lo, hi = cs.table.span
    inside = (R >= lo - 1e-9) & (R <= hi + 1e-9)
    d = np.where(inside, cs.table.theta_at(np.clip(R, lo, hi)) - th, np.inf)
    k = int(np.argmin(d))
    return (b.margin.kind, float(u[k]), SEG[int(t.segment_index(u[k]))], PIECE[int(cs.table.piece_of(R[k]))],
            float(an.design.r_c * d[k] * 1e3 - b.margin.value * 1e3))


per = []
for r in study[ok].itertuples():
    d = replace(gcfg.design(), rho_a=r.rho_a, rho_f=r.rho_f, gamma=math.radians(r.gamma_deg))
    an = analyse(d, gcfg.numerics())
    tip = FlexsplineTooth.from_design(d).A
    for prof in ("given", "fitted"):
        b = an.backlash[prof]
        kind, u, seg, piece, check = margin_point(an, prof)
        per.append({"sweep": r.sweep, "value": getattr(r, r.sweep), "CS": prof, "basin_gap_um": b.g0 * 1e3,
                    "basin_lo_deg": math.degrees(b.basin[0]), "basin_hi_deg": math.degrees(b.basin[1]),
                    "margin_um": b.margin.value * 1e3, "margin_at_deg": math.degrees(b.margin.phi),
                    "least_gap_um": b.least_gap.value * 1e3, "least_gap_at_deg": math.degrees(b.least_gap.phi),
                    "kind": kind, "u_mm": u, "FS segment": seg, "CS piece": piece, "check_um": check,
                    "tip_x": tip[0], "tip_y": tip[1]})
per = pd.DataFrame(per)
same = (per.margin_um - per.apply(lambda p: study.loc[(study.sweep == p.sweep) & (study[p.sweep] == p.value),
                                                       f"{p.CS}_interference_margin_um"].iloc[0], axis=1)).abs().max()
print(f"{len(per)} analyses of the sweeps' designs (both CS); their margins equal the study's to {same:.1e} µm")
print(f"contact basin over all of them: φ {per.basin_lo_deg.min():+.2f}° … {per.basin_hi_deg.max():+.2f}° "
      f"(near the major axis: within ±{NEAR_DEG:g}°)")

rows = []
for var in sweeps:
    for prof, label in (("fitted", "regenerated"), ("given", "fixed")):
        s = per[(per.sweep == var) & (per.CS == prof)].sort_values("value")
        for what, col, at, below in (("in the basin", "basin_gap_um", None, ("overlap", OVERLAP_THR)),
                                     ("margin", "margin_um", "margin_at_deg", ("interference", INTERFERENCE_THRESHOLD_UM))):
            w = s.loc[s[col].idxmin()]
            phi = (w.basin_lo_deg + w.basin_hi_deg) / 2 if at is None else w[at]
            bad = s[s[col] < below[1]]
            rows.append((SYMBOL[var], label, what, float(w[col]), float(w.value), float(phi), yes(abs(phi) <= NEAR_DEG),
                         f"{below[0]} < {below[1]:.4g}", runs(list(bad.value), list(s.value))))
where = pd.DataFrame(rows, columns=["sweep", "CS", "least gap", "worst [µm]", "at value", "at φ [deg]",
                                    "near axis", "threshold [µm]", "values below it"])
print(where.to_string(index=False, float_format=lambda v: f"{v:+.3f}"))
for var in sweeps:
    s = per[(per.sweep == var) & (per.CS == "given")].sort_values("value")
    bad = s[s.basin_gap_um < OVERLAP_THR]
    if len(bad):
        side_ = ("below" if bad.value.max() < base[var] else "above" if bad.value.min() > base[var]
                 else "on both sides of")
        regen = per[(per.sweep == var) & (per.CS == "fitted")].basin_gap_um
        print(f"→ CS fixed, {SYMBOL[var]} sweep: the flexspline overlaps the CS *inside its contact basin, at the major "
              f"axis* (the designed contact pushed deeper), for {SYMBOL[var]} = {runs(list(bad.value), list(s.value))} "
              f"({side_} the base value "
              f"{base[var]:g}; worst {bad.basin_gap_um.min():+.3f} µm); regenerated, the basin's gap stays within "
              f"{regen.abs().max():.4f} µm of zero — the contact the CS was generated for")
    else:
        print(f"→ CS fixed, {SYMBOL[var]} sweep: no overlap inside the contact basin")

# the seed: increasing ρa (and, "again", ρf) raises the risk of interference, "especially near the major axis"
major_axis = []
print("\nthe seed's 'increasing ρa / ρf → interference, especially near the major axis', over the values above the base:")
for var in ("rho_a", "rho_f"):
    for prof, label in (("fitted", "regenerated"), ("given", "fixed")):
        s = per[(per.sweep == var) & (per.CS == prof) & (per.value > base[var])].sort_values("value")
        near = s[s.basin_gap_um < OVERLAP_THR]
        far = s[s.margin_um < INTERFERENCE_THRESHOLD_UM]
        text = (f"overlap near the major axis (in the basin) at {SYMBOL[var]} = {runs(list(near.value), list(s.value))}, "
                f"worst {near.basin_gap_um.min():+.3f} µm" if len(near) else "no overlap near the major axis")
        text += (f"; interference at the exit (margin < 0) at {SYMBOL[var]} = {runs(list(far.value), list(s.value))}, "
                 f"worst {far.margin_um.min():+.3f} µm" if len(far) else "; no interference at the exit")
        print(f"  {SYMBOL[var]} up, CS {label:11s}: {text} — "
              f"{'agrees' if len(near) else 'disagrees'}")
        major_axis.append((SYMBOL[var], label, bool(len(near))))

# %%
with plt.rc_context(plots.STYLE):
    fig, axes = plt.subplots(3, 3, figsize=(12, 9.5), sharex="col")
    for col, var in enumerate(sweeps):
        for prof, label, ls, c in (("given", "CS fixed (base design's)", "-", "#2471a3"),
                                   ("fitted", "CS regenerated", "--", "#d35400")):
            s = per[(per.sweep == var) & (per.CS == prof)].sort_values("value")
            axes[0, col].plot(s.value, s.margin_um, ls, color=c, marker="o", ms=3, label=label)
            axes[1, col].plot(s.value, s.least_gap_um, ls, color=c, marker="o", ms=3, label=f"{label}: least gap")
            axes[1, col].plot(s.value, s.basin_gap_um, ls, color=c, marker="x", ms=4, lw=0.7, alpha=0.7,
                              label=f"{label}: in the contact basin")
            axes[2, col].plot(s.value, s.least_gap_at_deg, ls, color=c, marker="o", ms=3, label=label)
        for i in range(3):
            axes[i, col].axvline(base[var], color="0.6", lw=0.8, ls=":")
        axes[0, col].axhline(0.0, color="k", lw=0.6)
        axes[1, col].axhline(0.0, color="k", lw=0.6)
        axes[2, col].axhspan(-NEAR_DEG, NEAR_DEG, color="#f39c12", alpha=0.15, label="near the major axis")
        axes[2, col].set_xlabel(axis_label(var))
    axes[0, 0].set_ylabel("interference margin [µm]")
    axes[1, 0].set_ylabel("least gap [µm]")
    axes[2, 0].set_ylabel("pose of the least gap φ [deg]")
    axes[0, 0].legend(fontsize=7)
    axes[1, 0].legend(fontsize=6.5)
    axes[2, 0].legend(fontsize=7)
    fig.suptitle("One-at-a-time sweeps: the base design's CS held fixed against the CS regenerated", fontsize=11)
    fig.tight_layout()
show(fig, "tolerance_fixed_cs_sweeps.png")

# %% [markdown]
# **Why the margin moves as it does — checked, not asserted.** For every design of the sweeps the point
# of the margin is located: the flexspline flank point u whose gap is the margin (u = 0 is the tip A),
# the segment it lies on, and the circular spline piece at its radius (concave arc: the CS root side,
# generated by the FS convex arc, ρa; convex arc: the CS tip side, generated by the FS concave arc, ρf).
# Then the consequences are tested: the FS tip A must not move with ρf (the common tangent is fixed around
# the pitch point, MODEL.md §3, so ρf reshapes only the root arc) but must move with ρa, and the
# regenerated CS's convex arc must follow ρf and not ρa.

# %%
print(per.groupby(["CS", "FS segment", "CS piece", "kind"]).size().rename("designs").to_string())
print(f"the margin's flank point: u ≤ {per.u_mm.max():.4f} mm from the tip in every design ({(per.u_mm == 0).mean():.0%} "
      f"exactly at A); the gap recomputed there agrees with the margin to {per.check_um.abs().max():.1e} µm")


def tip_motion(var):
    s = per[(per.sweep == var) & (per.CS == "given")]
    return math.hypot(s.tip_x.max() - s.tip_x.min(), s.tip_y.max() - s.tip_y.min()) * 1e3


def span(var, prof, col="margin_um"):
    s = per[(per.sweep == var) & (per.CS == prof)][col]
    return s.max() - s.min()


sf, sa = study[(study.sweep == "rho_f") & ok], study[(study.sweep == "rho_a") & ok]
both = per.pivot_table(index=["sweep", "value"], columns="CS", values="margin_um")
print(f"ρf sweep: the FS tip A moves {tip_motion('rho_f'):.2e} µm; the margin spans {span('rho_f', 'given'):.2e} µm "
      f"against the fixed CS and {span('rho_f', 'fitted'):.2f} µm against the regenerated CS, whose convex arc's radius "
      f"runs {sf.fitted_cs_convex_radius.min():.4f} … {sf.fitted_cs_convex_radius.max():.4f} mm")
print(f"ρa sweep: the FS tip A moves {tip_motion('rho_a'):.1f} µm; the margins against the fixed and the regenerated CS "
      f"differ by at most {(both.loc['rho_a', 'given'] - both.loc['rho_a', 'fitted']).abs().max():.1e} µm; the "
      f"regenerated CS's concave arc radius runs {sa.fitted_cs_concave_radius.min():.4f} … "
      f"{sa.fitted_cs_concave_radius.max():.4f} mm, its convex arc's {sa.fitted_cs_convex_radius.min():.5f} … "
      f"{sa.fitted_cs_convex_radius.max():.5f} mm")
at_tip = (per["FS segment"] == "convex").all() and (per["CS piece"] == "convex").all()
if at_tip and span("rho_f", "given") < 1e-3 and tip_motion("rho_f") < 1e-3:
    print("→ the margin is the flexspline's tip (its convex arc, at or next to A) passing the circular spline's convex "
          "arc — the CS tip side — as the tooth leaves the mesh. ρf shapes neither the FS tip nor, with the CS fixed, "
          "that CS arc: the margin cannot move with ρf, and does not. Regenerated, that CS arc is exactly the one ρf "
          "generates, so there the margin follows ρf. ρa moves the FS tip and generates the CS concave (root) arc, "
          "which the exit does not touch: fixed or regenerated, ρa moves the margin the same.")
else:
    print("→ the margin does not lie at the FS tip against the CS convex arc in every design: see the table above")

# %% [markdown]
# ## 3. First order against Monte Carlo
#
# For each design above, the Monte Carlo σ of each summary metric against the first-order σ_lin. σ_lin
# from the derivatives is the spread of an infinite sample; on the N samples drawn — the same draws for
# every design, one seed — the linear model has a spread of its own, σ_lin(samples), the standard deviation
# of Σ ∂m/∂p_i·(p_i − p_i,0) over those samples. Their ratio is sampling; σ_MC/σ_lin(samples) and the R² of
# the linear prediction are the model's non-linearity. Two more diagnostics from the samples: the mean's
# shift from the nominal (in σ_lin), and for the least gap and the margin, where the samples' minimum lies
# against the nominal's — the same region (the contact basin near the major axis, or the exit) but
# another pose (more than `MOVED_DEG` away), or the other region: the least gap is the minimum over the whole path, the margin over the
# local minima beyond the walls, and first order follows only the nominal's active element.

# %%
AT = {"least_gap_um": "least_gap_at_phi_deg", "interference_margin_um": "interference_at_phi_deg"}
R2_OK, RATIO_OK = 0.95, 0.05      # first order "holds": R² at least, |σ_MC/σ_lin(samples) − 1| at most


def compare(k, r):
    s, S = r.summary, r.samples[r.samples.valid.astype(bool)]
    cfgd = s["config"]
    keys = [m["key"] for m in s["model"].values()]
    dx = np.column_stack([S[key].to_numpy() - float(cfgd[key.split(".")[0]][key.split(".")[1]]) for key in keys])
    out = []
    for n in SUMMARY:
        st = s["metrics"][n]
        lin = dx @ np.array([s["sensitivities"][n][key] for key in keys])
        y = S[n].to_numpy()
        r2 = float(np.corrcoef(lin, y)[0, 1] ** 2) if np.std(lin) > 0 else math.nan
        row = {"design": k, "metric": n, "nominal": s["nominal"][n], "σ_lin": st["sd_linear"], "σ_MC": st["sd"],
               "σ_MC/σ_lin": st["sd"] / st["sd_linear"], "σ_lin(samples)": float(np.std(lin, ddof=1)),
               "σ_MC/σ_lin(samples)": st["sd"] / float(np.std(lin, ddof=1)), "R²": r2,
               "mean shift [σ_lin]": (st["mean"] - s["nominal"][n]) / st["sd_linear"]}
        if n in AT:
            phi, phi0 = S[AT[n]].to_numpy(), s["nominal"][AT[n]]
            region = np.abs(phi) <= NEAR_DEG
            row["other region"] = float((region != (abs(phi0) <= NEAR_DEG)).mean())
            row["same region, moved"] = float(((region == (abs(phi0) <= NEAR_DEG)) & (np.abs(phi - phi0) > MOVED_DEG)).mean())
            row["nominal at"] = "major axis" if abs(phi0) <= NEAR_DEG else "exit"
        if n == "backlash_std_um":             # is the spread's own curvature the non-linearity, or the pairs'?
            b0 = r.band.nominal_um.to_numpy()
            eng = np.isfinite(b0)
            Pj = r.pair_backlash[r.samples.valid.to_numpy(bool)][:, eng]
            b0 = b0[eng]
            Dc = (Pj - b0) - (Pj - b0).mean(axis=1, keepdims=True)
            sd0 = b0.std()
            row["σ linearised in the pairs"] = float(np.std(sd0 + Dc @ (b0 - b0.mean()) / (len(b0) * sd0), ddof=1))
            shift = Pj.mean(axis=0) - b0                 # each pair's mean shift from its nominal
            row["median pair shift"] = float(np.median(shift))
            for j in range(3):
                row[f"pair {j} − median"] = float(shift[j] - np.median(shift))
        out.append(row)
    return out


cmp_ = pd.DataFrame([row for k, r in mc.items() for row in compare(k, r)])
cols = ["design", "metric", "nominal", "σ_lin", "σ_lin(samples)", "σ_MC", "σ_MC/σ_lin", "σ_MC/σ_lin(samples)", "R²",
        "mean shift [σ_lin]"]
print(cmp_[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}"))
std_cols = ["design", "σ_MC", "σ linearised in the pairs", "median pair shift", "pair 0 − median", "pair 1 − median",
            "pair 2 − median"]
print("\nthe backlash spread over the pairs: its σ with the spread linearised in the pairs' sampled backlash, and the "
      "pairs' mean shift from their nominal [µm] (the median pair's, and the first pairs' beyond it):")
print(cmp_[cmp_.metric == "backlash_std_um"][std_cols].to_string(index=False, float_format=lambda v: f"{v:+.3f}"))
print("\nwhere the minimum of the samples lies (share of samples):")
print(cmp_[cmp_.metric.isin(list(AT))][["design", "metric", "nominal at", "same region, moved", "other region"]]
      .to_string(index=False, float_format=lambda v: f"{v:.1%}"))
cmp_.to_csv(OUT / "tolerance_sigma_comparison.csv", index=False, float_format="%.6g")

with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(12, 3.9), sharey=True)
    keys = list(mc)
    w = 0.8 / len(keys)
    x = np.arange(len(SUMMARY))
    for j, col in enumerate(("σ_MC/σ_lin", "σ_MC/σ_lin(samples)")):
        for i, k in enumerate(keys):
            c = cmp_[cmp_.design == k].set_index("metric").loc[list(SUMMARY)]
            ax[j].bar(x + (i - (len(keys) - 1) / 2) * w, c[col], w, label=k)
        ax[j].axhline(1.0, color="k", lw=0.8)
        ax[j].set_xticks(x, [metric_label(n).replace(" [µm]", "") for n in SUMMARY], fontsize=8)
        ax[j].set_title(col.replace("σ_MC/", "σ_MC / "), fontsize=10)
    ax[0].set_ylabel("ratio")
    ax[0].legend(fontsize=8)
    fig.suptitle(f"Monte Carlo against first order ({SAMPLES or TOL_CFG.tolerance.samples} samples a design)",
                 fontsize=10)
    fig.tight_layout()
show(fig, "tolerance_sigma_ratio.png")

# %% [markdown]
# **Reading the comparison.** The backlash mean and maximum are sums and maxima over the pairs of the two
# flank gaps; the least gap and the margin are minima over the path, of competing contacts. A pair's flank
# gap is itself the least over its flank, and near the major axis that least lies in the contact basin,
# where the designed contact holds the gap at zero over a range of poses. The sentences below say, design
# by design and computed from the tables, where first order holds and where and why it misses; for the
# spread over the pairs the check is whether its σ, with the spread linearised in the pairs' sampled
# backlash, equals the Monte Carlo's (then the spread's own curvature is not the cause, the pairs are).

# %%
n_s = SAMPLES or TOL_CFG.tolerance.samples
samp = cmp_["σ_lin(samples)"] / cmp_["σ_lin"]
print(f"sampling alone: σ_lin(samples)/σ_lin runs {samp.min():.3f} … {samp.max():.3f} over all designs and metrics "
      f"(N = {n_s}; expected scatter about 1/√(2N) = {1 / math.sqrt(2 * n_s):.1%})")
for k in mc:
    c = cmp_[cmp_.design == k].set_index("metric")
    holds = [n for n in SUMMARY if c.loc[n, "R²"] >= R2_OK and abs(c.loc[n, "σ_MC/σ_lin(samples)"] - 1) <= RATIO_OK]
    print(f"\n{k}: first order holds (R² ≥ {R2_OK:g}, σ within {RATIO_OK:.0%}) for " + (", ".join(holds) or "no metric"))
    for n in SUMMARY:
        if n in holds:
            continue
        ratio, r2, shift = c.loc[n, "σ_MC/σ_lin(samples)"], c.loc[n, "R²"], c.loc[n, "mean shift [σ_lin]"]
        why = ""
        if n in AT:
            other, moved, at = c.loc[n, "other region"], c.loc[n, "same region, moved"], c.loc[n, "nominal at"]
            if other > 0.05:
                why = (f"the nominal's minimum is at the {at}, and in {other:.0%} of the samples the minimum lies in the "
                       "other region: two contacts compete, the minimum has a kink, "
                       + ("and the least gap can never rise above the competing contact's gap, which cuts off the "
                          "high tail the linear model extends: σ_MC < σ_lin" if ratio < 1 else
                          "and the spread is not the linear one"))
            elif moved > 0.05:
                why = (f"the minimum stays in the contact basin at the {at} but moves within it in {moved:.0%} of the "
                       "samples: the basin holds the gap near zero over a range of poses, and a perturbed "
                       "flank's minimum over that range is the lowest of many nearly equal gaps — below every single "
                       f"pose's, so the mean falls ({shift:+.2f} σ_lin) and the spread "
                       + ("grows: σ_MC > σ_lin" if ratio > 1 else "changes"))
            else:
                why = "the active contact's response is curved"
        elif n == "backlash_std_um":
            lin_pairs = c.loc[n, "σ linearised in the pairs"]
            if abs(c.loc[n, "σ_MC"] / lin_pairs - 1) <= RATIO_OK:
                why = (f"not the spread's own curvature — linearised in the pairs' sampled backlash it has σ "
                       f"{lin_pairs:.3f} against the Monte Carlo's {c.loc[n, 'σ_MC']:.3f} — but the pairs at the major "
                       f"axis: beyond the median pair's mean shift ({c.loc[n, 'median pair shift']:+.2f} µm) pairs 0, 1, 2 "
                       f"shift by {c.loc[n, 'pair 0 − median']:+.2f}, {c.loc[n, 'pair 1 − median']:+.2f}, "
                       f"{c.loc[n, 'pair 2 − median']:+.2f} µm: there the flank nearly touches the CS, and its gap is a "
                       "minimum that falls under a perturbation either way (as the least gap does); the pairs with the "
                       "least backlash lose more of it, so the spread over the pairs grows, and varies more, than "
                       "first order says")
            else:
                why = "the spread over the pairs is a root of a sum of squares, curved in its arguments"
        elif n == "backlash_max_um":
            why = "the maximum over the pairs can switch pairs"
        print(f"  {n}: σ_MC/σ_lin(samples) = {ratio:.2f}, R² {r2:.3f}, mean shift {shift:+.2f} σ_lin"
              + (f" — {why}" if why else ""))

# %% [markdown]
# ## Summary
#
# The review's findings, each printed from the sections above.

# %%
b0, r0 = mc["seed base"].summary, mc["robust"].summary


def band3(s):
    m_ = s["metrics"]["backlash_mean_um"]
    return f"{m_['p5']:.2f} / {m_['p50']:.2f} / {m_['p95']:.2f} µm"


print(f"- seed base: backlash mean p5/p50/p95 {band3(b0)}; P(interference) (margin < 0) {wb['P(interference)']:.1%}; "
      f"P(overlap) {wb['P(overlap)']:.1%} (near the major axis {wb['… near the major axis']:.1%})")
print(f"- robust (least backlash on the robust front): ρa {designs['robust']['rho_a']:.4f}, ρf "
      f"{designs['robust']['rho_f']:.4f} mm, γ {designs['robust']['gamma_deg']:.3f}°; backlash mean p5/p50/p95 "
      f"{band3(r0)}; P(interference) (margin < 0) {wr['P(interference)']:.1%}; P(overlap) {wr['P(overlap)']:.1%} "
      f"(near the major axis {wr['… near the major axis']:.1%})")
if math.isfinite(allowance) and allowance > 0:
    print(f"- the robust design's remaining overlap lies in the designed contact at the major axis: "
          f"{allowance:.2f} µm of CS flank relief brings P(overlap) to {w_allow['P(overlap)']:.1%} (P(interference) "
          f"{w_allow['P(interference)']:.1%}) for backlash mean p5/p50/p95 {band3(s_allow)}")
print(f"- the seed's interference statements: regenerated CS {int((side['regenerated CS'] == 'agrees').sum())} agree, "
      f"{int((side['regenerated CS'] == 'disagrees').sum())} disagree; CS held fixed "
      f"{int((side['fixed CS'] == 'agrees').sum())} agree, {int((side['fixed CS'] == 'disagrees').sum())} disagree")
held = where[(where.CS == "fixed") & (where["least gap"] == "in the basin") & (where["values below it"] != "—")]
print("- with the CS fixed, overlap at the major axis (inside the contact basin: the designed contact pushed deeper) "
      "appears for " + ("; ".join(f"{r['sweep']} = {r['values below it']}" for _, r in held.iterrows())
         or "no value of the sweeps"))
print("- the seed's 'especially near the major axis' for a larger ρa, ρf: "
      + "; ".join(f"{v} up, CS {lab}: {'agrees' if hit else 'disagrees'}" for v, lab, hit in major_axis))
worst = cmp_.loc[(cmp_["σ_MC/σ_lin(samples)"] - 1).abs().idxmax()]
bm = cmp_[cmp_.metric == "backlash_mean_um"]
print(f"- first order against Monte Carlo: the backlash mean's σ_MC/σ_lin(samples) lies in "
      f"{bm['σ_MC/σ_lin(samples)'].min():.3f} … {bm['σ_MC/σ_lin(samples)'].max():.3f} (R² ≥ {bm['R²'].min():.3f}); "
      f"the largest departure is {worst.metric} of the {worst.design} design, σ_MC/σ_lin(samples) = "
      f"{worst['σ_MC/σ_lin(samples)']:.2f}")
