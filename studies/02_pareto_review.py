# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # Design review of an optimisation run
#
# `hdopt optimise` searches ρa, ρf, γ for the best compromises between the objectives of MODEL.md §8 —
# mean and spread of the backlash over the engaged tooth pairs (both down), the interference margin (up,
# and a constraint) and the conjugate length (up) — and picks two designs from the front: the **knee**
# (the point of highest trade-off) and the **ASF choice** for the configured weights (`selected.json`),
# and a dozen **representative designs** spread over the front (`representatives.csv`). The interference
# margin is the least gap *beyond the walls of the contact basin* (MODEL.md §7): the clearance the tooth
# keeps outside its designed contact, negative where it runs into the circular spline.
# A front is not a drawing. This notebook reviews a run the way a design review would:
#
# 1. the run itself — budget, feasibility, convergence of the hypervolume;
# 2. the front and its trade-offs — which objectives fight, which move together, where in the box the
#    front lies, what the seed's guidance predicts about it, and the representative designs side by side;
# 3. the selected designs — analysed again, their tooth pair and their backlash per pair, against the
#    seed's base design;
# 4. a checklist before manufacture — computed where the model can decide, listed where it cannot.
#
# It runs the optimisation itself (`configs/seed_pareto.yaml`, the objectives and bounds of that file) with
# a budget of its own (`BUDGET` below): `HDOPT_NOTEBOOK_SMALL=1` (the tests) runs a few generations of a
# small population, otherwise a moderate one, smaller than the config file's own.
# `HDOPT_REVIEW_RUN=DIR` reviews an existing run folder (e.g. the
# full `hdopt optimise configs/seed_pareto.yaml --out results/seed_pareto`) instead. As in the other
# notebooks, the prose names what to look at and every number is printed from the run.

# %%
import itertools
import json
import math
import os
import shutil
import subprocess
import sys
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
from hdopt.io.export import write_dxf
from hdopt.metrics import SENSES, flat_metrics

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)
SMALL = os.environ.get("HDOPT_NOTEBOOK_SMALL", "") not in ("", "0")
BUDGET = {"pop_size": 16, "generations": 6} if SMALL else {"pop_size": 40, "generations": 25}
DEV_UM = 1.0             # µm: largest deviation of the conjugate points from the fitted double arc
TOL_RHO, TOL_GAMMA_DEG = 0.005, 0.05    # mm, deg: the manufacturing tolerances of the robustness check
pd.set_option("display.width", 170)
pd.set_option("display.max_columns", 24)


def show(fig, name):
    """Save a figure to OUT; inside a notebook also display it."""
    return plots.show(fig, OUT / name)


CONFIG = REPO / "configs" / "seed_pareto.yaml"
if os.environ.get("HDOPT_REVIEW_RUN"):
    RUN = Path(os.environ["HDOPT_REVIEW_RUN"])
    print(f"reviewing the existing run in {RUN}")
else:
    RUN = OUT / "pareto_review_run"
    if RUN.exists():                       # this notebook's own folder from an earlier run
        shutil.rmtree(RUN)
    cmd = [sys.executable, "-m", "hdopt.cli", "optimise", str(CONFIG), "--out", str(RUN),
           *(a for k, v in BUDGET.items() for a in ("--set", f"optimise.{k}={v}"))]
    print("running: hdopt " + " ".join(cmd[3:]))
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"hdopt optimise failed ({done.returncode}):\n{done.stderr}")

run = json.loads((RUN / "run.json").read_text(encoding="utf-8"))
selected = json.loads((RUN / "selected.json").read_text(encoding="utf-8"))
front = pd.read_csv(RUN / "pareto.csv")
evals = pd.read_parquet(RUN / "evaluations.parquet")
cfg = hdopt.load_config(run["config"])
names, senses = list(run["objectives"]), list(run["senses"])
sign = np.array([1.0 if s == "min" else -1.0 for s in senses])      # sign * F: smaller is better
bounds = run["variables"]

# %% [markdown]
# ## 1. The run
#
# What was searched, with which budget, how much of it was feasible, and whether the hypervolume of the
# front had stopped growing when the run ended. A hypervolume still climbing in the last generations means
# the front shown below is not yet the model's front: a longer run (or `optimise.refine`) comes before any
# decision.

# %%
c = run["counts"]
print(f"{run['algorithm']}, population {run['pop_size']}, {run['generations']} generations, seed {run['seed']}: "
      f"{run['evaluations']} designs evaluated in {run['wall_time_s']:.1f} s ({run['ms_per_evaluation']:.1f} ms each)")
print(f"valid {c['ok']}, invalid {c['invalid']}, failed {c['failed']}; feasible {c['feasible']} "
      f"({c['feasible'] / max(run['evaluations'], 1):.0%}); front {run['front_size']} designs")
print("bounds: " + ", ".join(f"{v} {lo:g}…{hi:g}" for v, (lo, hi) in bounds.items())
      + "; constraints: " + ", ".join(f"{k} {'≥' if SENSES[k] == 'max' else '≤'} {v:g}"
                                      for k, v in run["constraints"].items()))
hv = pd.DataFrame(run["hypervolume"]["per_generation"])
gain = hv.hv.diff()
last = gain.iloc[-max(2, len(hv) // 5):]
print(f"hypervolume {hv.hv.iloc[0]:.4f} → {hv.hv.iloc[-1]:.4f}; gain over the last {len(last)} generations "
      f"{last.sum():.4f} ({last.sum() / max(hv.hv.iloc[-1], 1e-12):.1%} of the final value)")
converged = last.sum() <= 0.01 * hv.hv.iloc[-1]
print(f"converged (less than 1 % gain at the end): {'yes' if converged else 'no — run longer before deciding'}")

with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    ax[0].plot(hv.generation, hv.hv, "o-", ms=3)
    ax[0].set_xlabel("generation")
    ax[0].set_ylabel("hypervolume (normalised)")
    ax[0].set_title("Convergence of the front")
    ax[1].plot(hv.generation, hv.feasible / hv.designs, "s-", ms=3, color="#27ae60", label="feasible share")
    ax[1].plot(hv.generation, hv.front_size / hv.front_size.max(), "o--", ms=3, color="0.4",
               label=f"front size / {hv.front_size.max()}")
    ax[1].set_xlabel("generation")
    ax[1].set_ylim(0, 1.05)
    ax[1].set_title("Feasible designs a generation, and the front")
    ax[1].legend(fontsize=8)
show(fig, "review_convergence.png")

# %% [markdown]
# ## 2. The front and its trade-offs
#
# The scatter matrix shows the front objective against objective (knee and ASF choice marked), the parallel
# coordinates the designs behind it. The table below puts numbers on the trade-offs: for every pair of
# objectives, the rank correlation over the front with both objectives turned to "larger is better" — a
# negative value means improving one costs the other (a real trade-off), a positive one that they move
# together (one of them adds little to the decision); an objective that barely varies over the front —
# its range there under 1 % of its range over all valid designs evaluated — is not traded at all, it is
# pinned (typically by a constraint).

# %%
show(plots.pareto_scatter(front, names, senses, selected), "review_pareto_scatter.png")
show(plots.pareto_parallel(front, names, senses, selected), "review_pareto_parallel.png")

good = -(front[names].to_numpy(float) * sign)          # larger is better, every column
valid = evals[evals["valid"].astype(bool)]
pinned = {}
for n in names:
    f_span, all_span = np.ptp(front[n].to_numpy(float)), np.ptp(valid[n].to_numpy(float))
    pinned[n] = bool(f_span <= 0.01 * all_span)
    print(f"{n:24s} on the front {front[n].min():.5g} … {front[n].max():.5g}, over all valid designs "
          f"{valid[n].min():.5g} … {valid[n].max():.5g}" + ("  → pinned" if pinned[n] else ""))
rank = pd.DataFrame(good, columns=names).rank().corr()
pairs = []
for i, j in itertools.combinations(range(len(names)), 2):
    r = rank.iloc[i, j]
    kind = ("—, one is pinned" if pinned[names[i]] or pinned[names[j]] else
            "trade-off" if r < -0.3 else "move together" if r > 0.3 else "weakly related")
    pairs.append((names[i], names[j], r, kind))
print(pd.DataFrame(pairs, columns=["objective", "objective ", "rank correlation (better ↔ better)", "reading"])
      .to_string(index=False, float_format=lambda v: f"{v:+.2f}"))

# %% [markdown]
# **Where the front lies in the box, and what the seed predicts.** A front pressed against a bound says the
# optimum lies outside the box searched: widen that bound before deciding. The seed's guidance — a small γ
# for low backlash, moderately small radii against interference — becomes two checks on the front: the
# rank correlation of each variable with the mean backlash, and where the front's designs sit in each
# variable's range.

# %%
rows = []
for v, (lo, hi) in bounds.items():
    x = front[v]
    at_lo = float(((x - lo) <= 0.02 * (hi - lo)).mean())
    at_hi = float(((hi - x) <= 0.02 * (hi - lo)).mean())
    rho = x.rank().corr(front["backlash_mean_um"].rank()) if "backlash_mean_um" in front else math.nan
    rows.append((v, lo, hi, x.min(), x.median(), x.max(), at_lo, at_hi, rho))
box = pd.DataFrame(rows, columns=["variable", "lower", "upper", "front_min", "front_median", "front_max",
                                  "share_at_lower", "share_at_upper", "rankcorr_backlash_mean"])
print(box.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
for r in box.itertuples():
    where = "lower" if r.share_at_lower >= 0.25 else "upper" if r.share_at_upper >= 0.25 else None
    if where:
        print(f"→ {r.variable}: {max(r.share_at_lower, r.share_at_upper):.0%} of the front within 2 % of the {where} "
              "bound — the front wants to leave the box here")
if "backlash_mean_um" in front:
    g = box.set_index("variable").loc["gamma_deg", "rankcorr_backlash_mean"]
    print(f"seed: 'a smaller γ, lower backlash' — on this front the rank correlation of γ with the mean backlash is "
          f"{g:+.2f}: {'reproduced' if g > 0.3 else 'not visible on the front'}")
pos = {r.variable: (r.front_median - r.lower) / (r.upper - r.lower) for r in box.itertuples()}
small = pos["rho_a"] < 0.5 and pos["rho_f"] < 0.5
free = (front["interference_margin_um"] >= 0.0).mean() if "interference_margin_um" in front else math.nan
print(f"seed: 'moderately small ρa and ρf avoid interference' — the front's median ρa and ρf sit at "
      f"{pos['rho_a']:.0%} and {pos['rho_f']:.0%} of their ranges, and {free:.0%} of the front is free of "
      f"interference (margin ≥ 0): {'consistent' if small else 'not what the front shows'}")
if {"interference_margin_um", "backlash_mean_um"} <= set(front) and len(front) > 2:
    r_mb = front["interference_margin_um"].rank().corr(front["backlash_mean_um"].rank())
    r_am = front["rho_a"].rank().corr(front["interference_margin_um"].rank())
    print(f"seed: 'a smaller ρa increases backlash but provides a larger safety margin against interference' — "
          f"on the front the margin's rank correlation with the mean backlash is {r_mb:+.2f} (a larger margin, "
          f"{'more' if r_mb > 0 else 'less'} backlash) and with ρa {r_am:+.2f}: "
          f"{'reproduced' if r_mb > 0.3 and r_am < -0.3 else 'not visible on the front'}")

# %% [markdown]
# **The representative designs.** A front of thousands of designs is read through a few: `representatives.csv`
# holds `optimise.select.representatives` of them, the knee and the ASF choice first, then each next the
# front design farthest (in the objectives normalised to the front's range) from those already chosen — so
# they span the front's corners and its middle. Each is analysed again: its backlash per tooth pair and
# its gap over the path, the margin marked where it lies.

# %%
reps = pd.read_csv(RUN / "representatives.csv")
print(reps[["pareto_row", "role", "eval_id", "rho_a", "rho_f", "gamma_deg", *names]]
      .to_string(index=False, float_format=lambda v: f"{v:.4g}"))
rep_an = {}
for r in reps.itertuples():
    d = replace(cfg.design(), rho_a=r.rho_a, rho_f=r.rho_f, gamma=math.radians(r.gamma_deg))
    rep_an[f"{r.role} {r.pareto_row}"] = analyse(d, cfg.numerics())
if rep_an:
    with plt.rc_context(plots.STYLE):
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
        cmap = plt.get_cmap("viridis", max(len(rep_an), 2))
        for i, (k, a) in enumerate(rep_an.items()):
            b = a.backlash["fitted"]
            p = b.pairs
            ax[0].plot(np.degrees(p.phi[p.engaged]), p.backlash[p.engaged] * 1e3, "o-", ms=2.5, lw=0.9,
                       color=cmap(i), label=k)
            ax[1].plot(np.degrees(b.curve_phi), b.curve_gap * 1e3, lw=0.9, color=cmap(i))
            ax[1].plot([math.degrees(b.margin.phi)], [b.margin.value * 1e3], "v", ms=6, color=cmap(i), mec="k", mew=0.4)
        ax[0].set_xlabel("pose of tooth pair φ_j [deg]")
        ax[0].set_ylabel("backlash [µm]")
        ax[0].set_title("Backlash per pair of the representative designs")
        ax[0].legend(fontsize=6.5, ncol=2)
        ax[1].axhline(0.0, color="k", lw=0.6)
        ax[1].set_yscale("symlog", linthresh=1.0)
        ax[1].set_xlabel("pose φ [deg]")
        ax[1].set_ylabel("right-flank gap [µm]")
        ax[1].set_title("Gap over the path (▼: the margin beyond the walls)")
        fig.tight_layout()
    show(fig, "review_representatives.png")
    same = max(abs(flat_metrics(a)[f"{cfg.analysis.cs_profile}_interference_margin_um"] - r.interference_margin_um)
               for a, r in zip(rep_an.values(), reps.itertuples())) if "interference_margin_um" in reps else math.nan
    print(f"{len(rep_an)} representatives analysed again; their margins equal the front's to {same:.1e} µm")

# %% [markdown]
# ## 3. The selected designs
#
# The knee and the ASF choice of `selected.json`, analysed again from their design variables (the same
# numbers as the optimiser's, checked below), next to the seed's base design. Then each one's tooth pair
# and backlash per pair, drawn by `hdopt.plots`.

# %%
base_cfg = hdopt.load_config(REPO / "configs" / "seed_base.yaml")
designs = {"seed base": base_cfg.design()}
for key in ("knee", "asf"):
    e = selected.get(key)
    if e is None:
        print(f"no {key} design: {selected.get(key + '_note') or 'the front is empty'}")
        continue
    x = e["design"]
    designs[key] = replace(cfg.design(), rho_a=x["rho_a"], rho_f=x["rho_f"], gamma=math.radians(x["gamma_deg"]))
an = {k: analyse(d, cfg.numerics()) for k, d in designs.items()}
flat = {k: flat_metrics(a) for k, a in an.items()}

table = pd.DataFrame({k: {"rho_a [mm]": d.rho_a, "rho_f [mm]": d.rho_f, "gamma [deg]": math.degrees(d.gamma),
                          **{n: flat[k][n] if n in flat[k] else flat[k][f"{cfg.analysis.cs_profile}_{n}"]
                             for n in names},
                          "blank zone [deg]": flat[k]["blank_zone_deg"],
                          "secondary length [mm]": flat[k]["secondary_length_mm"],
                          "fitted CS max dev [µm]": flat[k]["fitted_cs_max_dev_um"],
                          "engaged pairs": flat[k]["fitted_engaged_pairs"]}
                      for k, d in designs.items()})
print(table.to_string(float_format=lambda v: f"{v:.5g}"))
for key in designs:
    if key == "seed base":
        continue
    e = selected[key]
    diff = max(abs(flat[key][n] - v) / max(abs(v), 1e-9) for n, v in e["analysis"]["flat"].items()
               if isinstance(v, float) and math.isfinite(v))
    print(f"{key}: fresh analysis vs selected.json, largest relative difference {diff:.1e}")
    for n in names:
        b, v = table.loc[n, "seed base"], table.loc[n, key]
        better = (v < b) if senses[names.index(n)] == "min" else (v > b)
        print(f"   {n:24s} seed base {b:10.4f} → {key} {v:10.4f}  ({'better' if better else 'worse'})")
    mb, mk = flat["seed base"]["fitted_interference_margin_um"], flat[key]["fitted_interference_margin_um"]
    bb, bk = flat["seed base"]["fitted_backlash_mean_um"], flat[key]["fitted_backlash_mean_um"]
    if mb < 0.0 <= mk:
        print(f"   → the seed's base design interferes ({mb:+.2f} µm) and the {key} does not: it "
              + (f"pays {bk - bb:.1f} µm of mean backlash for it" if bk > bb else
                 f"also has {bb - bk:.1f} µm less mean backlash"))

# %%
for key in designs:
    if key == "seed base":
        continue
    show(plots.tooth_pair(an[key], cfg.analysis.plot_pose_deg), f"review_{key}_tooth_pair.png")
    show(plots.backlash(an[key]), f"review_{key}_backlash.png")

per_pair = {}
for k, a in an.items():
    p = a.backlash["fitted"].pairs
    per_pair[k] = pd.Series(np.where(p.engaged, p.backlash * 1e3, np.nan), index=np.degrees(p.phi))
per_pair = pd.DataFrame(per_pair).dropna(how="all")
per_pair.index.name = "phi_j [deg]"
print("backlash per engaged pair against the fitted CS [µm]:")
print(per_pair.to_string(float_format=lambda v: f"{v:.2f}"))

# %% [markdown]
# ## 4. Before manufacture: the checklist
#
# What the model can decide, computed for each selected design (✓ passes, ✗ fails, · for information):
#
# - **valid, with a fitted circular spline**: the double arc that will be cut exists (MODEL.md §6);
# - **no interference outside the designed contact**, against the fitted and against the conjugate
#   circular spline: margin ≥ 0 (the least gap beyond the contact basin's walls; the contact itself reads a
#   few nanometres below zero with the fitted CS, the fit's deviation, which is contact, not interference);
# - **the run's constraints** hold in the fresh analysis;
# - **fitted-CS deviation** at most `DEV_UM`: the double arc the toolmaker gets is the profile analysed;
# - **no undercut** of the conjugate circular spline;
# - **engaged pairs** not fewer than the seed's base design has (load sharing not given away);
# - **robust to manufacturing**: no interference at any corner of ±`TOL_RHO` mm on ρa, ρf and ±`TOL_GAMMA_DEG`
#   on γ;
# - **reproducible**: the fresh analysis gives the numbers of `selected.json`;
# - **exportable**: the DXF (`hdopt export`) is written and reads back;
# - **off the search bounds**: a design on a bound may have a better neighbour outside the box.
#
# And for information: whether the secondary contacts carry load.

# %%
MARK = {True: "✓", False: "✗", None: "·"}


def corners(d):
    for da, df, dg in itertools.product((-TOL_RHO, TOL_RHO), (-TOL_RHO, TOL_RHO), (-TOL_GAMMA_DEG, TOL_GAMMA_DEG)):
        yield replace(d, rho_a=d.rho_a + da, rho_f=d.rho_f + df, gamma=d.gamma + math.radians(dg))


def checklist(key):
    a, f, d = an[key], flat[key], designs[key]
    out = []
    out.append(("valid, fitted CS exists", a.fitted_cs is not None, "" if a.fitted_cs else str(a.fitted_error)))
    for prof in ("fitted", "conjugate"):
        mg = f[f"{prof}_interference_margin_um"]
        out.append((f"no interference ({prof} CS)", bool(mg >= 0.0),
                    f"margin {mg:+.4f} µm at φ = {f[f'{prof}_interference_at_phi_deg']:.2f}°"))
    for n, bound in run["constraints"].items():
        v = f[n] if n in f else f[f"{cfg.analysis.cs_profile}_{n}"]
        ok = v >= bound if SENSES[n] == "max" else v <= bound
        out.append((f"constraint {n}", bool(ok), f"{v:+.4f} vs {bound:g}"))
    dev = f["fitted_cs_max_dev_um"]
    out.append(("fitted-CS deviation", bool(dev <= DEV_UM), f"max {dev:.4f} µm (≤ {DEV_UM:g})"))
    out.append(("no undercut", not a.conjugate_cs.undercut, ""))
    n_base = flat["seed base"]["fitted_engaged_pairs"]
    out.append(("engaged pairs", bool(f["fitted_engaged_pairs"] >= n_base),
                f"{f['fitted_engaged_pairs']:.0f} (seed base {n_base:.0f})"))
    worst = min(analyse(dc, cfg.numerics()).metrics()["fitted"]["interference_margin_um"] for dc in corners(d))
    out.append((f"no interference at ±{TOL_RHO:g} mm, ±{TOL_GAMMA_DEG:g}°", bool(worst >= 0.0),
                f"least margin of the 8 corners {worst:+.4f} µm"))
    if selected.get(key) is not None:
        same = all(math.isclose(f[n], v, rel_tol=1e-9, abs_tol=1e-12) for n, v in selected[key]["analysis"]["flat"].items()
                   if isinstance(v, float) and math.isfinite(v))
        out.append(("reproducible (fresh = selected.json)", same, ""))
    else:
        out.append(("reproducible (fresh = selected.json)", None, "not a design of the run"))
    import ezdxf

    path = write_dxf(a, OUT / f"review_{key.replace(' ', '_')}.dxf")
    layers = {e.dxf.layer for e in ezdxf.readfile(path).modelspace()}
    out.append(("DXF written and read back", {"FS", "CS_CONJUGATE", "CS_FITTED"} <= layers, f"{path.name}: {sorted(layers)}"))
    out.append(("secondary contacts carry load", None, f"double-contact length {f['double_contact_length_mm']:.4f} mm"))
    x = {"rho_a": d.rho_a, "rho_f": d.rho_f, "gamma_deg": math.degrees(d.gamma)}
    on = [v for v, (lo, hi) in bounds.items() if min(x[v] - lo, hi - x[v]) <= 0.02 * (hi - lo)]
    out.append(("off the search bounds", not on, "within 2 % of the bound of " + ", ".join(on) + ": widen the box "
                "and rerun before choosing" if on else ""))
    return out


review = {k: checklist(k) for k in designs if k != "seed base"}
review["seed base"] = checklist("seed base")
items = [name for name, _, _ in next(iter(review.values()))]
sheet = pd.DataFrame({k: [MARK[ok] for _, ok, _ in v] for k, v in review.items()}, index=items)
print(sheet.to_string())
for k, v in review.items():
    print(f"\n{k}:")
    for name, ok, note in v:
        print(f"  {MARK[ok]} {name}" + (f" — {note}" if note else ""))
for k, v in review.items():
    fails = [name for name, ok, _ in v if ok is False]
    print(f"{k}: " + ("every computed check passes" if not fails else "fails: " + "; ".join(fails)))

# %% [markdown]
# **What the model cannot decide** and a review must still look at before the tooth is cut:
#
# - the flexspline's strength — root stress of the tooth and the rim under the wave generator's bending,
#   fatigue; the analysis is kinematic and load-free;
# - the real wave generator: bearing clearance and the cam's shape (an elliptical cam is modelled; the
#   cosine variants of `studies/03_kinematic_models.py` show what another shape moves, in µm);
# - manufacturing: the tools for the fitted arcs (radii and centres are in `summary.json` and the DXF), the
#   tolerance stack of the circular spline, and whether the backlash the pairs far from the major axis
#   show is acceptable for the application's positioning accuracy;
# - the run: a converged hypervolume (section 1) and bounds the front does not press against (section 2);
#   otherwise rerun, wider or longer, before choosing.
