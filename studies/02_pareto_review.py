# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # Design review of an optimisation run: a front that trades
#
# `hdopt optimise` searches ρa, ρf, γ for the best compromises between the objectives of MODEL.md §8. The
# default objectives are the backlash of the **working zone** (the mean over the tooth pairs within
# `analysis.working_zone_deg` of the major axis, down: the play a user feels), its **uniformity**
# `backlash_cv` = std / mean (down), the **interference margin** (up, and a constraint ≥ 0: the clearance
# the tooth keeps outside its designed contact, MODEL.md §7) and the **teeth in contact** (up: the load
# sharing, 2·Zf·contact poses / 360°); a second constraint keeps the **root stress index** Y_F·Y_S at or
# below the seed's tooth (MODEL.md §7a: the seed's "an excessively small γ might constrain the design of a
# strong tooth profile", made a number). The run picks the **knee** and the **ASF choice** for the
# configured weights (`selected.json`) and a dozen **representative designs** (`representatives.csv`).
#
# The objectives used to be the mean and the standard deviation of the backlash over all engaged pairs,
# the margin and the conjugate flank length. Issue 26 found their front to be one curve: ρa and ρf at their
# lower bound, γ alone varying, the four objectives ranking the designs alike. This review shows, with the
# numbers of the run, whether the new front trades, and runs the old objectives again to put their front
# beside it:
#
# 1. the run itself — budget, feasibility, convergence of the hypervolume;
# 2. which objectives trade — the front diagnostics of MODEL.md §8 (Spearman matrix, effective dimension,
#    eigenvalue shares, shares at the bounds, the warnings verbatim), the front drawn;
# 3. the old four objectives' front beside it — the same diagnostics of a second run, both fronts in the box;
# 4. what the root constraint does to ρf;
# 5. the representative designs;
# 6. the knee and the ASF choice analysed again against the seed's base design;
# 7. the seed's statements on trade-offs judged on the new front, each verdict computed;
# 8. a checklist before manufacture.
#
# It runs both optimisations itself (`configs/seed_pareto.yaml`, its objectives, constraints and bounds, and
# the same config with the old objectives) with a budget of its own (`BUDGET` below):
# `HDOPT_NOTEBOOK_SMALL=1` (the tests) a few generations of a small population, otherwise a moderate one,
# smaller than the config file's own. `HDOPT_REVIEW_RUN=DIR` reviews an existing run folder (e.g. the full
# `hdopt optimise configs/seed_pareto.yaml --out results/seed_pareto`) instead; the old objectives' run is
# then made with that run's config at the moderate budget, or read from `HDOPT_REVIEW_OLD_RUN=DIR`. As in
# the other notebooks, the prose names what to look at and every number is printed from the runs: with a
# small budget the fronts are small and the verdicts may differ from a full run's.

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
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import yaml

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.io import plots
from hdopt.io.export import write_dxf
from hdopt.metrics import (
    DEFAULT_CONSTRAINTS,
    SENSES,
    VARIABLE_LABELS,
    flat_metrics,
    metric_label,
)
from hdopt.optimise.diagnostics import front_diagnostics

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)
SMALL = os.environ.get("HDOPT_NOTEBOOK_SMALL", "") not in ("", "0")
BUDGET = {"pop_size": 16, "generations": 6} if SMALL else {"pop_size": 40, "generations": 25}
OLD_OBJECTIVES = ["backlash_mean_um", "backlash_std_um", "interference_margin_um", "conjugate_length_mm"]
OLD_SETS = [f"optimise.objectives=[{', '.join(OLD_OBJECTIVES)}]",      # issue 26's old defaults, their only
            "optimise.constraints={interference_margin_um: 0}",       # constraint the margin, equal ASF weights
            "optimise.select.weights=null"]
DEV_UM = 1.0             # µm: largest deviation of the conjugate points from the fitted double arc
TOL_RHO, TOL_GAMMA_DEG = 0.005, 0.05    # mm, deg: the manufacturing tolerances of the robustness check
SWEEP_POINTS = 17 if SMALL else 41      # one-at-a-time sweeps of ρf and γ
BOX_SAMPLES = 120 if SMALL else 1000    # designs drawn uniformly from the box
PROBE_DESIGNS = 30 if SMALL else 200    # front designs moved beyond a bound they sit at
STRONG = 0.3             # |rank correlation| above this: a visible relation on the front
pd.set_option("display.width", 170)
pd.set_option("display.max_columns", 24)


def show(fig, name):
    """Save a figure to OUT; inside a notebook also display it."""
    return plots.show(fig, OUT / name)


def optimise(config, out, budget, sets=()):
    """`hdopt optimise config --out out` with the budget and the overrides, in a fresh folder."""
    if out.exists():                       # this notebook's own folder from an earlier run
        shutil.rmtree(out)
    cmd = [sys.executable, "-m", "hdopt.cli", "optimise", str(config), "--out", str(out), "--no-report",
           "--no-figures", *(a for k, v in budget.items() for a in ("--set", f"optimise.{k}={v}")),
           *(a for s in sets for a in ("--set", s))]
    print("running: hdopt " + " ".join(repr(a) if " " in a else a for a in cmd[3:]))
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"hdopt optimise failed ({done.returncode}):\n{done.stderr}")


def load_run(folder):
    """(run.json, selected.json, pareto.csv, evaluations.parquet) of a run folder."""
    return (json.loads((folder / "run.json").read_text(encoding="utf-8")),
            json.loads((folder / "selected.json").read_text(encoding="utf-8")),
            pd.read_csv(folder / "pareto.csv"), pd.read_parquet(folder / "evaluations.parquet"))


def spearman(a, b):
    """The rank correlation of two columns; NaN (no warning) for fewer than 3 designs or a constant one."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if len(a) < 3 or np.ptp(a) == 0.0 or np.ptp(b) == 0.0:
        return math.nan
    return float(pd.Series(a).rank().corr(pd.Series(b).rank()))


CONFIG = REPO / "configs" / "seed_pareto.yaml"
if os.environ.get("HDOPT_REVIEW_RUN"):
    RUN = Path(os.environ["HDOPT_REVIEW_RUN"])
    print(f"reviewing the existing run in {RUN}")
else:
    RUN = OUT / "pareto_review_run"
    optimise(CONFIG, RUN, BUDGET)
run, selected, front, evals = load_run(RUN)
cfg = hdopt.load_config(run["config"])
names, senses = list(run["objectives"]), list(run["senses"])
sign = np.array([1.0 if s == "min" else -1.0 for s in senses])      # sign * F: smaller is better
bounds = run["variables"]
run_budget = {"pop_size": run["pop_size"], "generations": run["generations"]}

# the old objectives' run: the reviewed run's own config (gear, box, seed), the old objectives
if os.environ.get("HDOPT_REVIEW_OLD_RUN"):
    OLD_RUN = Path(os.environ["HDOPT_REVIEW_OLD_RUN"])
    print(f"the old objectives' run: the existing run in {OLD_RUN}")
else:
    OLD_RUN = OUT / "pareto_review_old_run"
    old_config = OUT / "pareto_review_old_config.yaml"
    old_config.write_text(yaml.safe_dump(run["config"], sort_keys=False), encoding="utf-8")
    optimise(old_config, OLD_RUN, run_budget if not os.environ.get("HDOPT_REVIEW_RUN") else BUDGET, OLD_SETS)
old_run, old_selected, old_front, old_evals = load_run(OLD_RUN)
old_names, old_senses = list(old_run["objectives"]), list(old_run["senses"])

# %% [markdown]
# ## 1. The run
#
# What was searched, with which budget, how much of it was feasible, and whether the hypervolume of the
# front had stopped growing when the run ended. A hypervolume still climbing in the last generations means
# the front shown below is not yet the model's front: a longer run (or `optimise.refine`) comes before any
# decision. The old objectives' run is listed beside it; where its budget differs from the reviewed run's,
# the two fronts' sizes are not comparable (their rank correlations are).

# %%
for label, r in (("reviewed run (new objectives)", run), ("old objectives' run", old_run)):
    c = r["counts"]
    print(f"{label}: {r['algorithm']}, population {r['pop_size']}, {r['generations']} generations, seed {r['seed']}: "
          f"{r['evaluations']} designs evaluated in {r['wall_time_s']:.1f} s ({r['ms_per_evaluation']:.1f} ms each)")
    print(f"   valid {c['ok']}, invalid {c['invalid']}, failed {c['failed']}; feasible {c['feasible']} "
          f"({c['feasible'] / max(r['evaluations'], 1):.0%}); front {r['front_size']} designs")
    print("   objectives: " + ", ".join(f"{n} ({s})" for n, s in zip(r["objectives"], r["senses"]))
          + "; constraints: " + ", ".join(f"{k} {'≥' if SENSES[k] == 'max' else '≤'} {v:g}"
                                          for k, v in r["constraints"].items()))
print("bounds: " + ", ".join(f"{v} {lo:g}…{hi:g}" for v, (lo, hi) in bounds.items()))
if (old_run["pop_size"], old_run["generations"]) != (run["pop_size"], run["generations"]):
    print("→ the two runs have different budgets: compare their diagnostics, not their front sizes")
hv = pd.DataFrame(run["hypervolume"]["per_generation"])
gain = hv.hv.diff()
last = gain.iloc[-max(2, len(hv) // 5):]
print(f"hypervolume {hv.hv.iloc[0]:.4f} → {hv.hv.iloc[-1]:.4f}; gain over the last {len(last)} generations "
      f"{last.sum():.4f} ({last.sum() / max(hv.hv.iloc[-1], 1e-12):.1%} of the final value)")
converged = last.sum() <= 0.01 * hv.hv.iloc[-1]
print(f"converged (less than 1 % gain at the end): {'yes' if converged else 'no — run longer before deciding'}")

with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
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
# ## 2. Which objectives trade
#
# The front diagnostics of MODEL.md §8, as the run wrote them in `run.json` (`front_diagnostics`; a run from
# before them gets them computed here from `pareto.csv` by the same function,
# `hdopt.optimise.diagnostics.front_diagnostics`): the Spearman rank correlation of every pair of objectives
# over the front, the eigenvalues of that matrix as shares of their sum, the **effective dimension** (how
# many of them make 95 % of the sum: 1 means the front is one curve, whatever the number of objectives),
# each variable's share of front designs within 2 % of the box width of a bound, and the warnings — two
# objectives beyond |ρ| 0.95, a variable at a bound on more than a quarter of the front. Look at the
# largest |ρ| and the effective dimension first; the warnings are printed as the run has them.


# %%
def diagnostics(r, fr):
    """(the front diagnostics of a run, where they come from), checked against a recomputation."""
    objs, box = list(r["objectives"]), r["variables"]
    fresh = front_diagnostics(fr[objs].to_numpy(float), objs, fr[list(box)].to_numpy(float), box, list(r["senses"]))
    d = r.get("front_diagnostics")
    if not d:
        return fresh, "computed here from pareto.csv (run.json has no front_diagnostics)"
    diff = max((abs(d["spearman"][a][b] - fresh["spearman"][a][b]) for a in objs for b in objs
                if d["spearman"][a][b] is not None and fresh["spearman"][a][b] is not None), default=0.0)
    return d, (f"run.json (a recomputation from pareto.csv agrees to {diff:.1e} in ρ, effective dimension "
               f"{'the same' if fresh['effective_dimension'] == d['effective_dimension'] else 'DIFFERENT'})")


def spearman_table(d, objs):
    return pd.DataFrame({a: {b: d["spearman"][a][b] for b in objs} for a in objs}).loc[objs, objs].astype(float)


def bounds_table(d):
    return pd.DataFrame({v: {"at lower bound": s["lower"], "at upper bound": s["upper"]}
                         for v, s in d["at_bounds"].items()}).T.astype(float)


def print_diagnostics(title, d, source, objs):
    print(f"{title}: {d['designs']} front designs; diagnostics from {source}")
    print(f"   {d['summary']}")
    print("   Spearman rank correlations on the front (raw values, as in run.json):")
    print(spearman_table(d, objs).to_string(float_format=lambda v: f"{v:+.4f}"))
    shares = d["eigen_shares"]
    print("   eigenvalue shares: " + ", ".join(f"{s:.1%}" for s in shares)
          + f" (cumulative {', '.join(f'{c:.1%}' for c in np.cumsum(shares))}); "
          f"effective dimension {d['effective_dimension']} of {len(objs)}")
    print("   shares of the front within 2 % of the box width of a bound:")
    print(bounds_table(d).to_string(float_format=lambda v: f"{v:.1%}"))
    print(f"   warnings ({len(d['warnings'])}):" if d["warnings"] else "   warnings: none")
    for w in d["warnings"]:
        print(f"   ! {w}")


diag, diag_source = diagnostics(run, front)
print_diagnostics("new objectives", diag, diag_source, names)

# %% [markdown]
# The same correlations read as trade-offs: with both objectives turned to "larger is better", a negative
# value means improving one costs the other (a trade-off), a positive one that they improve together (one
# of them adds little to the decision), beyond |0.95| one decides the other. An objective that barely
# varies over the front — its range there under 1 % of its range over all valid designs evaluated — is not
# traded at all, it is pinned (typically by a constraint).

# %%
direction = {n: (1.0 if s == "max" else -1.0) for n, s in zip(names, senses)}
valid = evals[evals["valid"].astype(bool)]
pinned = {}
for n in names:
    f_span, all_span = np.ptp(front[n].to_numpy(float)), np.ptp(valid[n].to_numpy(float))
    pinned[n] = bool(f_span <= 0.01 * all_span)
    print(f"{n:26s} on the front {front[n].min():.5g} … {front[n].max():.5g}, over all valid designs "
          f"{valid[n].min():.5g} … {valid[n].max():.5g}" + ("  → pinned" if pinned[n] else ""))


def pair_readings(d, objs, dirs, pinned_=None):
    rows = []
    for a, b in itertools.combinations(objs, 2):
        r = d["spearman"][a][b]
        good = math.nan if r is None else r * dirs[a] * dirs[b]
        kind = ("—, one is pinned" if pinned_ and (pinned_[a] or pinned_[b]) else
                "undefined" if r is None else
                "one decides the other (|ρ| > 0.95)" if abs(r) > 0.95 else
                "trade-off" if good < -STRONG else "improve together" if good > STRONG else "weakly related")
        rows.append((a, b, r if r is not None else math.nan, good, kind))
    return pd.DataFrame(rows, columns=["objective", "objective ", "ρ", "ρ (better ↔ better)", "reading"])


print(pair_readings(diag, names, direction, pinned).to_string(index=False, float_format=lambda v: f"{v:+.3f}"))

show(plots.pareto_scatter(front, names, senses, selected), "review_pareto_scatter.png")
show(plots.pareto_parallel(front, names, senses, selected), "review_pareto_parallel.png")

# %% [markdown]
# **A variable at a bound.** Where the diagnostics warn that a variable sits at a bound on much of the front,
# the box decides, not the physics. Whether widening it would pay is a question the model can answer: the
# front designs at that bound (up to `PROBE_DESIGNS` of them, evenly spread), moved 5 % of the box width
# beyond it with the other two variables kept, are evaluated with the run's objectives and constraints. The
# share that is a valid tooth there, that is feasible, that dominates its twin inside the box, and that no
# design of the front dominates (it would extend the front) is printed: a large last share says a wider box
# would change the front. Whether such a tooth can be made (tip land, tool radius) is the designer's call.

# %%
obj_run = hdopt.Objectives(cfg)
probes = []
for v, side in ((v, s) for v, sh in diag["at_bounds"].items() for s, x in sh.items() if x is not None and x > 0.25):
    lo, hi = bounds[v]
    band = 0.02 * (hi - lo)
    at = front[(front[v] <= lo + band) if side == "lower" else (front[v] >= hi - band)]
    at = at.iloc[np.unique(np.linspace(0, len(at) - 1, min(PROBE_DESIGNS, len(at))).round().astype(int))]
    X_in = at[obj_run.variables].to_numpy(float)
    X_out = X_in.copy()
    X_out[:, obj_run.variables.index(v)] = (lo - 0.05 * (hi - lo)) if side == "lower" else (hi + 0.05 * (hi - lo))
    ev = obj_run.evaluate(X_out)
    F_in = at[names].to_numpy(float) * sign
    F_out = ev.F * sign
    feas = ev.valid & np.all(np.nan_to_num(ev.G, nan=1.0) <= 0.0, axis=1)
    dominates = feas & np.all(F_out <= F_in, axis=1) & np.any(F_out < F_in, axis=1)
    F_front = front[names].to_numpy(float) * sign
    joins = np.array([f_ok and not np.any(np.all(F_front <= f, axis=1) & np.any(F_front < f, axis=1))
                      for f, f_ok in zip(F_out, feas)])
    probes.append(v)
    print(f"{v} at its {side} bound: {len(at)} front designs moved to {v} = {X_out[0, obj_run.variables.index(v)]:.4g}: "
          f"valid {ev.valid.mean():.0%}, feasible {feas.mean():.0%}, dominating their twin in the box "
          f"{dominates.mean():.0%}, dominated by no design of the front (they would extend it) {joins.mean():.0%}"
          + ("; invalid because: " + ", ".join(sorted({str(x) for x in np.array(ev.rule, dtype=object)[~ev.valid]}))
             if not ev.valid.all() else ""))
if not probes:
    print("no variable sits at a bound on more than a quarter of the front: nothing to probe")

# %% [markdown]
# ## 3. The old four objectives' front beside it
#
# The second run differs from the reviewed one only in its objectives (`backlash_mean_um`,
# `backlash_std_um`, `interference_margin_um`, `conjugate_length_mm`), its constraints (the margin ≥ 0
# only) and its ASF weights (equal). Issue 26's claim is that its front is one curve: every pair of its
# objectives beyond |ρ| 0.95, an effective dimension of 1, ρa and ρf at their lower bound, γ alone moving
# along it. The tables below put the two fronts' diagnostics side by side; the rank correlation of γ with
# each objective on each front says how far γ alone orders it.

# %%
old_diag, old_source = diagnostics(old_run, old_front)
print_diagnostics("old objectives", old_diag, old_source, old_names)
old_direction = {n: (1.0 if s == "max" else -1.0) for n, s in zip(old_names, old_senses)}
print(pair_readings(old_diag, old_names, old_direction).to_string(index=False, float_format=lambda v: f"{v:+.3f}"))


def largest_rho(d, objs):
    pairs = [(abs(d["spearman"][a][b]), a, b) for a, b in itertools.combinations(objs, 2)
             if d["spearman"][a][b] is not None]
    return max(pairs) if pairs else (math.nan, "—", "—")


def gamma_order(fr, objs):
    """The least |rank correlation| of γ with an objective: near 1, γ alone orders the whole front."""
    return min((abs(spearman(fr["gamma_deg"], fr[n])) for n in objs), default=math.nan)


side = {}
for label, r, d, fr, objs in (("new objectives", run, diag, front, names), ("old objectives", old_run, old_diag,
                                                                          old_front, old_names)):
    top = largest_rho(d, objs)
    col = {"budget": f"{r['pop_size']} × {r['generations']}", "evaluations": r["evaluations"],
           "feasible": r["counts"]["feasible"], "front designs": d["designs"],
           "effective dimension": d["effective_dimension"],
           "first eigenvalue share": f"{d['eigen_shares'][0]:.1%}" if d["eigen_shares"] else "—",
           "largest |ρ|": f"{top[0]:.4f} ({top[1]}, {top[2]})",
           "pairs beyond |ρ| 0.95": sum(1 for a, b in itertools.combinations(objs, 2)
                                        if d["spearman"][a][b] is not None and abs(d["spearman"][a][b]) > 0.95),
           "least |ρ(γ, objective)|": f"{gamma_order(fr, objs):.3f}"}
    for v, s in d["at_bounds"].items():
        col[f"{v} at lower / upper bound"] = (f"{s['lower']:.1%} / {s['upper']:.1%}" if s["lower"] is not None else "—")
    col["warnings"] = len(d["warnings"])
    side[label] = col
print(pd.DataFrame(side).to_string())


def heatmap(ax, d, objs, sens, title):
    rho = spearman_table(d, objs).to_numpy()
    im = ax.imshow(np.nan_to_num(rho, nan=0.0), cmap="RdBu_r", vmin=-1.0, vmax=1.0)
    for i, j in itertools.product(range(len(objs)), repeat=2):
        ax.text(j, i, "—" if np.isnan(rho[i, j]) else f"{rho[i, j]:+.3f}", ha="center", va="center", fontsize=8.5,
                color="w" if abs(np.nan_to_num(rho[i, j])) > 0.6 else "k")
    labels = [metric_label(n, s) for n, s in zip(objs, sens)]
    ax.set_xticks(range(len(objs)))
    ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=7.5)
    ax.set_yticks(range(len(objs)))
    ax.set_yticklabels(labels, fontsize=7.5)
    ax.grid(False)
    ax.set_title(f"{title}\n{d['designs']} designs, effective dimension {d['effective_dimension']}", fontsize=9)
    return im


with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(11.5, 5.0), layout="constrained")
    heatmap(ax[0], diag, names, senses, "New default objectives")
    im = heatmap(ax[1], old_diag, old_names, old_senses, "Old objectives")
    fig.colorbar(im, ax=ax, shrink=0.7, label="Spearman ρ on the front")
show(fig, "review_spearman_new_vs_old.png")

# %% [markdown]
# **Both fronts in the box.** The old front, if it is one curve, is a line in the box (ρa and ρf pinned, γ
# running); the new one spreads over the ρa–ρf plane and along γ. The dashed rectangle is the box. In the
# ρf–γ plane, look at the new front's lower edge, the least γ the front takes at each ρf: section 7 prints,
# near three values of ρf, that least γ, the design's margin and root index, and the γ below which the root
# index exceeds its limit there, so which constraint sets the edge (the margin, the root, both) can be read.

# %%
with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
    for a, (vx, vy) in zip(ax, (("rho_a", "rho_f"), ("rho_f", "gamma_deg"))):
        a.scatter(front[vx], front[vy], s=5, alpha=0.35, lw=0, color="#1f4e79",
                  label=f"new objectives ({len(front)} designs)")
        a.scatter(old_front[vx], old_front[vy], s=7, alpha=0.6, lw=0, color="#e67e22",
                  label=f"old objectives ({len(old_front)} designs)")
        (x0, x1), (y0, y1) = bounds[vx], bounds[vy]
        a.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "k--", lw=0.8)
        a.set_xlabel(VARIABLE_LABELS.get(vx, vx))
        a.set_ylabel(VARIABLE_LABELS.get(vy, vy))
        a.legend(fontsize=8, loc="best", markerscale=2.5)
    ax[0].set_title("The fronts in the ρa–ρf plane")
    ax[1].set_title("The fronts in the ρf–γ plane")
show(fig, "review_fronts_in_the_box.png")
q = [0.0, 0.1, 0.5, 0.9, 1.0]
print("the fronts' variables, quantiles 0 / 10 / 50 / 90 / 100 %:")
print(pd.DataFrame({f"{lab} {v}": fr[v].quantile(q).to_numpy() for v in bounds
                    for lab, fr in (("new", front), ("old", old_front))},
                   index=[f"{x:.0%}" for x in q]).T.to_string(float_format=lambda v: f"{v:.4g}"))

# %% [markdown]
# ## 4. What the root constraint does to ρf
#
# MODEL.md §7a expects the root stress index Y_F·Y_S to rise as the root fillet sharpens (a smaller ρf) and
# as the root thins (a smaller γ), and the constraint at the seed's tooth to keep ρf off its lower bound;
# the sweeps and the fronts below show whether they do. Five views of it: a one-at-a-time sweep of ρf at the knee's ρa and γ (the ASF choice's if
# there is no knee; with the objectives along it, to see what a larger ρf costs), and where the limit cuts
# it; the share of designs that only the root constraint makes infeasible, among the run's evaluations and
# in a uniform sample of the box; the root index of the old front's designs, which no constraint held; the
# two fronts' ρf side by side; and the root index over γ at the lower, middle and upper ρf of the box and at
# the knee's (where the limit cuts γ: the seed's statement on γ and strength, judged in section 7).

# %%
ROOT_LIMIT = run["constraints"].get("root_stress_index")
if ROOT_LIMIT is None:
    ROOT_LIMIT = DEFAULT_CONSTRAINTS["root_stress_index"]
    print(f"the reviewed run has no root constraint; the sweeps below use MODEL.md §8's default {ROOT_LIMIT:g}")
else:
    print(f"root constraint of the run: root_stress_index ≤ {ROOT_LIMIT:g}")
SWEEP_NAMES = ["root_stress_index", "backlash_working_mean_um", "backlash_cv", "interference_margin_um",
               "teeth_in_contact", "backlash_mean_um"]
sweep_obj = hdopt.Objectives(hdopt.load_config(run["config"], [f"optimise.objectives=[{', '.join(SWEEP_NAMES)}]",
                                                              "optimise.constraints={}",
                                                              "optimise.select.weights=null"]))
VARS = sweep_obj.variables
at_key = next((k for k in ("knee", "asf") if selected.get(k) is not None), None)
if at_key is not None:
    at_x = selected[at_key]["design"]
else:
    b = hdopt.load_config(REPO / "configs" / "seed_base.yaml").design()
    at_x = {"rho_a": b.rho_a, "rho_f": b.rho_f, "gamma_deg": math.degrees(b.gamma)}
    at_key = "seed base"
print(f"sweeps at the {at_key} design: " + ", ".join(f"{v} = {at_x[v]:.4g}" for v in VARS))


def sweep(var, values, **fixed):
    """The sweep objectives over one variable, the others at the sweep design (or as given)."""
    x = {**at_x, **fixed}
    X = np.array([[val if v == var else x[v] for v in VARS] for val in values])
    ev = sweep_obj.evaluate(X)
    df = pd.DataFrame(ev.F, columns=SWEEP_NAMES)
    df.insert(0, var, values)
    df["valid"] = ev.valid
    return df


def crossing(x, y, level):
    """x where y crosses level (linear between the sweep's points), or None."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    for i in range(len(x) - 1):
        if np.isfinite(y[i]) and np.isfinite(y[i + 1]) and (y[i] - level) * (y[i + 1] - level) <= 0.0 and y[i] != y[i + 1]:
            return float(x[i] + (level - y[i]) * (x[i + 1] - x[i]) / (y[i + 1] - y[i]))
    return None


rf_lo, rf_hi = bounds["rho_f"]
rf_sweep = sweep("rho_f", np.linspace(rf_lo, rf_hi, SWEEP_POINTS))
print(rf_sweep.iloc[::max(1, SWEEP_POINTS // 8)].to_string(index=False, float_format=lambda v: f"{v:.4f}"))
rf_star = crossing(rf_sweep.rho_f, rf_sweep.root_stress_index, ROOT_LIMIT)
if rf_star is not None:
    ok_side = "above" if rf_sweep.root_stress_index.iloc[-1] <= ROOT_LIMIT else "below"
    print(f"→ at the {at_key}'s ρa and γ the limit {ROOT_LIMIT:g} cuts the sweep at ρf = {rf_star:.4f} mm: only ρf "
          f"{ok_side} it is feasible ({(rf_star - rf_lo) / (rf_hi - rf_lo):.0%} of the way up the box)")
else:
    print(f"→ at the {at_key}'s ρa and γ the root index stays {'below' if rf_sweep.root_stress_index.max() <= ROOT_LIMIT else 'above'} "
          f"{ROOT_LIMIT:g} over the whole ρf range ({rf_sweep.root_stress_index.min():.4f} … "
          f"{rf_sweep.root_stress_index.max():.4f})")
d_first, d_last = rf_sweep.iloc[0], rf_sweep.iloc[-1]
print(f"   from ρf {rf_lo:g} to {rf_hi:g} mm: root index {d_first.root_stress_index:.4f} → {d_last.root_stress_index:.4f}, "
      f"margin {d_first.interference_margin_um:+.2f} → {d_last.interference_margin_um:+.2f} µm, working-zone mean "
      f"{d_first.backlash_working_mean_um:.3f} → {d_last.backlash_working_mean_um:.3f} µm, teeth in contact "
      f"{d_first.teeth_in_contact:.3f} → {d_last.teeth_in_contact:.3f}")

# %%
def infeasible_shares(root, margin, lim_margin=0.0):
    """Shares of designs: infeasible by the root constraint alone, by the margin alone, by both."""
    root, margin = np.asarray(root, float), np.asarray(margin, float)
    r_bad, m_bad = root > ROOT_LIMIT, margin < lim_margin
    return {"designs": len(root), "root alone": float(np.mean(r_bad & ~m_bad)),
            "margin alone": float(np.mean(m_bad & ~r_bad)),
            "both": float(np.mean(r_bad & m_bad)), "feasible": float(np.mean(~r_bad & ~m_bad))}


shares = {}
if {"root_stress_index", "interference_margin_um"} <= set(valid.columns):
    shares["the run's valid evaluations"] = infeasible_shares(valid.root_stress_index, valid.interference_margin_um,
                                                              run["constraints"].get("interference_margin_um", 0.0))
rng = np.random.default_rng(0)
X_box = np.column_stack([rng.uniform(*bounds[v], BOX_SAMPLES) for v in VARS])
ev_box = sweep_obj.evaluate(X_box)
box = pd.DataFrame(np.c_[X_box, ev_box.F], columns=[*VARS, *SWEEP_NAMES])[ev_box.valid]
shares[f"a uniform sample of the box (valid {ev_box.valid.mean():.0%})"] = infeasible_shares(
    box.root_stress_index, box.interference_margin_um, run["constraints"].get("interference_margin_um", 0.0))
print(f"infeasible by which constraint (root index > {ROOT_LIMIT:g}, margin < 0):")
print(pd.DataFrame(shares).T.to_string(float_format=lambda v: f"{v:.1%}" if v <= 1.0 else f"{v:.0f}"))
by_rf = box.groupby(pd.cut(box.rho_f, np.linspace(rf_lo, rf_hi, 5), include_lowest=True), observed=False)
print("share of the box sample over the root limit, by ρf quarter of the box:")
print(by_rf.root_stress_index.apply(lambda s: (s > ROOT_LIMIT).mean() if len(s) else math.nan)
      .to_string(float_format=lambda v: f"{v:.0%}"))

# %%
ev_old = sweep_obj.evaluate(old_front[VARS].to_numpy(float))
old_root = pd.Series(ev_old.F[:, 0][ev_old.valid])
print(f"the old front's root index ({len(old_root)} designs; no root constraint in that run): "
      f"{old_root.min():.4f} … {old_root.max():.4f}, median {old_root.median():.4f}; over the limit {ROOT_LIMIT:g}: "
      f"{(old_root > ROOT_LIMIT).mean():.1%} of its designs")
if "root_stress_index" in front:
    near = front.root_stress_index >= ROOT_LIMIT - 0.01 * abs(ROOT_LIMIT)
    print(f"the new front's root index {front.root_stress_index.min():.4f} … {front.root_stress_index.max():.4f}; "
          f"within 1 % of the limit (the constraint active): {near.mean():.1%} of its designs")
rf_rows = {}
for label, fr in (("new front", front), ("old front", old_front)):
    x = fr.rho_f
    rf_rows[label] = {"designs": len(x), "min": x.min(), "10 %": x.quantile(0.1), "median": x.median(),
                      "90 %": x.quantile(0.9), "max": x.max(),
                      "at lower bound": float((x <= rf_lo + 0.02 * (rf_hi - rf_lo)).mean())}
print("ρf on the two fronts [mm]:")
print(pd.DataFrame(rf_rows).T.astype({"designs": int}).to_string(
    formatters={"at lower bound": lambda v: f"{v:.1%}"}, float_format=lambda v: f"{v:.4f}"))

gamma_lo, gamma_hi = bounds["gamma_deg"]
g_values = np.linspace(gamma_lo, gamma_hi, SWEEP_POINTS)
g_sweeps = {f"ρf {rf:.3g} mm": sweep("gamma_deg", g_values, rho_f=rf)
            for rf in (rf_lo, 0.5 * (rf_lo + rf_hi), rf_hi)}
g_at = sweep("gamma_deg", g_values)            # at the sweep design's own ρf (section 7)

with plt.rc_context(plots.STYLE):
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.0), layout="constrained")
    ax[0].plot(rf_sweep.rho_f, rf_sweep.root_stress_index, "o-", ms=3, color="#1f4e79")
    ax[0].axhline(ROOT_LIMIT, color="#c0392b", ls="--", lw=1, label=f"limit {ROOT_LIMIT:g}")
    if rf_star is not None:
        ax[0].axvline(rf_star, color="#c0392b", ls=":", lw=1, label=f"ρf = {rf_star:.3f} mm")
    ax[0].set_xlabel("ρf [mm]")
    ax[0].set_ylabel("root stress index Y_F·Y_S")
    ax[0].set_title(f"Root index over ρf at the {at_key}'s ρa, γ")
    ax[0].legend(fontsize=8)
    bins = np.linspace(rf_lo, rf_hi, 21)
    ax[1].hist(front.rho_f, bins=bins, density=True, alpha=0.6, color="#1f4e79", label="new front")
    ax[1].hist(old_front.rho_f, bins=bins, density=True, alpha=0.6, color="#e67e22", label="old front")
    if rf_star is not None:
        ax[1].axvline(rf_star, color="#c0392b", ls=":", lw=1, label=f"the limit at the {at_key}")
    ax[1].set_xlabel("ρf [mm]")
    ax[1].set_ylabel("density")
    ax[1].set_title("ρf on the two fronts")
    ax[1].legend(fontsize=8)
    for (k, df), c in zip(g_sweeps.items(), ("#c0392b", "#1f4e79", "#27ae60")):
        ax[2].plot(df.gamma_deg, df.root_stress_index, "o-", ms=2.5, color=c, label=k)
    ax[2].plot(g_at.gamma_deg, g_at.root_stress_index, "k:", lw=1.2, label=f"the {at_key}'s ρf {at_x['rho_f']:.3g} mm")
    ax[2].axhline(ROOT_LIMIT, color="k", ls="--", lw=0.8)
    ax[2].set_xlabel("γ [deg]")
    ax[2].set_ylabel("root stress index Y_F·Y_S")
    ax[2].set_title(f"Root index over γ at the {at_key}'s ρa")
    ax[2].legend(fontsize=8)
show(fig, "review_root_constraint.png")
g_star = {k: crossing(df.gamma_deg, df.root_stress_index, ROOT_LIMIT)
          for k, df in {**g_sweeps, f"the {at_key}'s ρf": g_at}.items()}
for k, g in g_star.items():
    df = g_sweeps.get(k, g_at)
    print(f"γ sweep at {k}: root index {df.root_stress_index.iloc[0]:.4f} at γ {gamma_lo:g}° → "
          f"{df.root_stress_index.iloc[-1]:.4f} at {gamma_hi:g}°; "
          + (f"the limit is crossed at γ = {g:.2f}°" if g is not None else
             f"{'always within' if df.root_stress_index.max() <= ROOT_LIMIT else 'never within'} the limit"))

# %% [markdown]
# ## 5. The representative designs
#
# A front of thousands of designs is read through a few: `representatives.csv` holds
# `optimise.select.representatives` of them, the knee and the ASF choice first, then each next the front
# design farthest (in the objectives normalised to the front's range) from those already chosen — so they
# span the front's corners and its middle. Each is analysed again: its backlash per tooth pair and its gap
# over the path, the margin marked where it lies.

# %%
reps = pd.read_csv(RUN / "representatives.csv")
rep_cols = [c for c in ("pareto_row", "role", "eval_id", "rho_a", "rho_f", "gamma_deg", *names, "root_stress_index")
            if c in reps]
print(reps[list(dict.fromkeys(rep_cols))].to_string(index=False, float_format=lambda v: f"{v:.4g}"))
rep_an = {}
for r in reps.itertuples():
    d = replace(cfg.design(), rho_a=r.rho_a, rho_f=r.rho_f, gamma=math.radians(r.gamma_deg))
    rep_an[f"{r.role} {r.pareto_row}"] = analyse(d, cfg.numerics())
if rep_an:
    with plt.rc_context(plots.STYLE):
        fig, ax = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
        cmap = plt.get_cmap("viridis", max(len(rep_an), 2))
        for i, (k, a) in enumerate(rep_an.items()):
            b = a.backlash["fitted"]
            p = b.pairs
            ax[0].plot(np.degrees(p.phi[p.engaged]), p.backlash[p.engaged] * 1e3, "o-", ms=2.5, lw=0.9,
                       color=cmap(i), label=k)
            ax[1].plot(np.degrees(b.curve_phi), b.curve_gap * 1e3, lw=0.9, color=cmap(i))
            ax[1].plot([math.degrees(b.margin.phi)], [b.margin.value * 1e3], "v", ms=6, color=cmap(i), mec="k", mew=0.4)
        ax[0].axvline(cfg.analysis.working_zone_deg, color="0.5", ls=":", lw=1)
        ax[0].set_xlabel("pose of tooth pair φ_j [deg] (dotted: the working zone's end)")
        ax[0].set_ylabel("backlash [µm]")
        ax[0].set_title("Backlash per pair of the representative designs")
        ax[0].legend(fontsize=6.5, ncol=2)
        ax[1].axhline(0.0, color="k", lw=0.6)
        ax[1].set_yscale("symlog", linthresh=1.0)
        ax[1].set_xlabel("pose φ [deg]")
        ax[1].set_ylabel("right-flank gap [µm]")
        ax[1].set_title("Gap over the path (▼: the margin beyond the walls)")
    show(fig, "review_representatives.png")
    same = max(abs(flat_metrics(a)[f"{cfg.analysis.cs_profile}_interference_margin_um"] - r.interference_margin_um)
               for a, r in zip(rep_an.values(), reps.itertuples())) if "interference_margin_um" in reps else math.nan
    print(f"{len(rep_an)} representatives analysed again; their margins equal the front's to {same:.1e} µm")

# %% [markdown]
# ## 6. The selected designs against the seed's base design
#
# The knee and the ASF choice of `selected.json`, analysed again from their design variables (the same
# numbers as the optimiser's, checked below), next to the seed's base design: every new metric, against both
# circular spline profiles where it is one per profile (the fitted double arc that would be cut, and the
# theoretical conjugate one), and the root index with its parts (MODEL.md §7a: the chord thickness s_F and
# the load arm h_F at the critical section, Lewis' form factor Y_F, ISO's stress correction Y_S, and what
# placed the critical section). Then each one's tooth pair and backlash per pair.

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
root = {k: a.metrics()["root_stress"] for k, a in an.items()}

PER_PROFILE = ["backlash_working_mean_um", "backlash_working_max_um", "backlash_cv", "backlash_mean_um",
               "backlash_std_um", "backlash_max_um", "interference_margin_um", "interference_at_phi_deg",
               "least_gap_um", "engaged_pairs"]
rows = {"rho_a [mm]": lambda k: designs[k].rho_a, "rho_f [mm]": lambda k: designs[k].rho_f,
        "gamma [deg]": lambda k: math.degrees(designs[k].gamma)}
for prof in ("fitted", "conjugate"):
    for n in PER_PROFILE:
        rows[f"{prof}: {n}"] = lambda k, n=n, prof=prof: flat[k][f"{prof}_{n}"]
for n in ("teeth_in_contact", "contact_poses_deg", "conjugate_length_mm", "blank_zone_deg", "secondary_length_mm",
          "double_contact_length_mm", "root_stress_index", "fitted_cs_max_dev_um"):
    rows[n] = lambda k, n=n: flat[k][n]
for part, unit in (("s_F_mm", ""), ("h_F_mm", ""), ("Y_F", ""), ("Y_S", "")):
    rows[f"root: {part}"] = lambda k, part=part: root[k][part]
rows["root: T (x1, y1) [mm]"] = lambda k: "({:.4f}, {:.4f})".format(*root[k]["T"])
rows["root: critical section at"] = lambda k: root[k]["rule"]
table = pd.DataFrame({k: {r: f(k) for r, f in rows.items()} for k in designs})
print(table.map(lambda v: f"{v:.5g}" if isinstance(v, float) else str(v)).to_string())

for key in designs:
    if key == "seed base":
        continue
    e = selected[key]
    diff = max(abs(flat[key][n] - v) / max(abs(v), 1e-9) for n, v in e["analysis"]["flat"].items()
               if isinstance(v, float) and math.isfinite(v))
    print(f"\n{key}: fresh analysis vs selected.json, largest relative difference {diff:.1e}")
    for n, s in zip(names, senses):
        col = n if n in flat[key] else f"{cfg.analysis.cs_profile}_{n}"
        b, v = flat["seed base"][col], flat[key][col]
        better = (v < b) if s == "min" else (v > b)
        print(f"   {n:26s} seed base {b:10.4f} → {key} {v:10.4f}  ({'better' if better else 'worse'}, {s})")
    for n, lim in run["constraints"].items():
        col = n if n in flat[key] else f"{cfg.analysis.cs_profile}_{n}"
        def ok(v, lim=lim, n=n):
            return v >= lim if SENSES[n] == "max" else v <= lim

        b, v = flat["seed base"][col], flat[key][col]
        print(f"   constraint {n} {'≥' if SENSES[n] == 'max' else '≤'} {lim:g}: seed base {b:.4f} "
              f"({'holds' if ok(b) else 'violated'}), {key} {v:.4f} ({'holds' if ok(v) else 'violated'})")
    mb, mk = flat["seed base"]["fitted_interference_margin_um"], flat[key]["fitted_interference_margin_um"]
    bb, bk = flat["seed base"]["fitted_backlash_working_mean_um"], flat[key]["fitted_backlash_working_mean_um"]
    if mb < 0.0 <= mk:
        print(f"   → the seed's base design interferes ({mb:+.2f} µm) and the {key} does not: it "
              + (f"pays {bk - bb:.2f} µm of working-zone mean backlash for it" if bk > bb else
                 f"also has {bb - bk:.2f} µm less working-zone mean backlash"))
    rb, rk = flat["seed base"]["root_stress_index"], flat[key]["root_stress_index"]
    print(f"   → root index {rb:.4f} → {rk:.4f} ({(rk - rb) / rb:+.1%}): Y_F {root['seed base']['Y_F']:.4f} → "
          f"{root[key]['Y_F']:.4f}, Y_S {root['seed base']['Y_S']:.4f} → {root[key]['Y_S']:.4f}")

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
per_pair["working zone"] = np.where(per_pair.index <= cfg.analysis.working_zone_deg + 1e-9, "yes", "")
print(f"backlash per engaged pair against the fitted CS [µm] (working zone: φ_j ≤ {cfg.analysis.working_zone_deg:g}°):")
print(per_pair.to_string(float_format=lambda v: f"{v:.2f}"))

# %% [markdown]
# ## 7. The seed's statements on trade-offs, judged on the new front
#
# Each statement of the seed becomes a rank correlation on the new front: a part of it is **reproduced**
# where the correlation has the seed's sign beyond |0.3|, **reversed** where it has the other sign beyond
# it, **not visible** otherwise. Beside it, the same effect in the one-at-a-time sweeps of section 4 at the
# sweep design — the seed's own method, one parameter varied through the box with the others held: judged
# by the rank correlation along the sweep in the same way, where the metric moves by at least 5 % of its
# range over the front (less: not visible); a sweep that is not monotonic says where it turns. A front
# mixes every variable's effect with the trade-offs the optimiser made (and the constraints cut it), so the
# two verdicts may disagree; both are printed with their numbers. The front's backlash objective is the
# working zone's mean (the seed's backlash is every pair's; the sweep of γ prints both).


# %%
def verdict(value, seed_sign, threshold):
    if not np.isfinite(value):
        return "not visible (undefined)"
    return ("reproduced" if value * seed_sign > threshold else "reversed" if value * seed_sign < -threshold
            else "not visible")


def overall(vs):
    return ("reproduced" if all(v == "reproduced" for v in vs) else
            "reversed" if all(v == "reversed" for v in vs) else
            "partly reproduced" if any(v == "reproduced" for v in vs) else "not visible")


def on_front(a, b):
    return spearman(front[a], front[b]) if {a, b} <= set(front.columns) else math.nan


def front_range(metric):
    return float(np.ptp(front[metric])) if metric in front and len(front) else math.nan


ra_sweep = sweep("rho_a", np.linspace(*bounds["rho_a"], SWEEP_POINTS))
wm, mg, tc, rs = "backlash_working_mean_um", "interference_margin_um", "teeth_in_contact", "root_stress_index"
SWEEPS = {"rho_a": ra_sweep, "rho_f": rf_sweep, "gamma_deg": g_at}
SYMBOL = {"rho_a": "ρa", "rho_f": "ρf", "gamma_deg": "γ"}
WORDS = {"backlash_working_mean_um": "working-zone mean backlash", "interference_margin_um": "margin",
         "teeth_in_contact": "teeth in contact", "root_stress_index": "root stress index"}
statements = []


def judge(text, parts, note=""):
    """parts: [(variable, metric, the seed's sign of their relation)]: each judged on the front (rank
    correlation) and in the sweep of that variable at the sweep design (its rank correlation along the
    sweep, where the metric moves by at least 5 % of its range on the front)."""
    print(f"seed: '{text}'")
    v_front, v_sweep, nums = [], [], []
    for var, metric, s in parts:
        what = f"{SYMBOL[var]}, {WORDS[metric]}"
        r = on_front(var, metric)
        df = SWEEPS[var]
        y = df[metric].to_numpy(float)
        r_sweep, moved, span = spearman(df[var], y), float(np.ptp(y)), front_range(metric)
        vf = verdict(r, s, STRONG)
        vs = verdict(r_sweep, s, STRONG) if span > 0 and moved >= 0.05 * span else "not visible"
        v_front.append(vf)
        v_sweep.append(vs)
        nums.append(f"ρ({what}) {r:+.2f} on the front, {r_sweep:+.2f} along the sweep")
        inner = [i for i in (int(np.argmax(y)), int(np.argmin(y))) if 0 < i < len(y) - 1]
        shape = (", not monotonic: " + ", ".join(f"{'greatest' if y[i] == y.max() else 'least'} at {SYMBOL[var]} = "
                                                  f"{df[var].iloc[i]:.4g}" for i in inner)) if inner else ""
        print(f"   on the front: ρ({what}) = {r:+.3f} (the seed: {'+' if s > 0 else '−'}) → {vf}")
        print(f"   in the sweep of {SYMBOL[var]} at the {at_key} ({df[var].iloc[0]:.4g} → {df[var].iloc[-1]:.4g}): "
              f"{WORDS[metric]} {y[0]:.4f} → {y[-1]:.4f}, range {moved:.4g} ({moved / span if span > 0 else math.nan:.0%} "
              f"of its range on the front), ρ along the sweep {r_sweep:+.3f}{shape} → {vs}")
    if note:
        print(f"   {note}")
    print(f"   → on the front: {overall(v_front)}; in the sweeps: {overall(v_sweep)}")
    statements.append((text, overall(v_front), overall(v_sweep), " | ".join(nums)))


judge("a smaller γ, lower backlash", [("gamma_deg", wm, +1)],
      f"(the all-pairs mean in the same sweep: {g_at.backlash_mean_um.iloc[0]:.3f} → {g_at.backlash_mean_um.iloc[-1]:.3f} µm)")
half = {v: np.mean(bounds[v]) for v in ("rho_a", "rho_f")}
judge("moderately small ρa and ρf avoid interference", [("rho_a", mg, -1), ("rho_f", mg, -1)],
      "in the uniform box sample the share free of interference (margin ≥ 0) is "
      + "; ".join(f"{(box[box[v] <= half[v]][mg] >= 0).mean():.0%} with {SYMBOL[v]} in the lower half of the box, "
                  f"{(box[box[v] > half[v]][mg] >= 0).mean():.0%} in the upper" for v in ("rho_a", "rho_f")))
judge("a smaller ρa increases backlash but provides a larger safety margin against interference",
      [("rho_a", wm, -1), ("rho_a", mg, -1)])
judge("increasing ρf reduces backlash … excessive increase can lead to interference", [("rho_f", wm, -1), ("rho_f", mg, -1)])
judge("maximise the conjugate zone: decrease ρa, decrease γ (here: the teeth in contact)",
      [("rho_a", tc, -1), ("gamma_deg", tc, -1)])
falls = {k: bool(np.all(np.diff(df[rs].to_numpy()) < 0)) for k, df in g_sweeps.items()}
judge("an excessively small γ might constrain the design of a strong tooth profile", [("gamma_deg", rs, -1)],
      "the root index falls at every step of γ in the sweeps at " + ", ".join(f"{k}: {'yes' if v else 'no'}" for k, v in falls.items())
      + "; it reaches the limit " + ", ".join(f"at γ = {g:.2f}° for {k}" if g is not None else f"nowhere for {k}"
                                              for k, g in g_star.items()))
for k, df in g_sweeps.items():             # the front's least γ near each swept ρf against where the limit cuts γ
    rf = float(k.split()[1])
    close = front[(front.rho_f - rf).abs() <= 0.025 * (rf_hi - rf_lo)]
    g = g_star[k]
    print(f"   front designs with ρf within 2.5 % of the box of {rf:.3g} mm: {len(close)}"
          + (", least γ {:.2f}° (that design: margin {:+.3f} µm, root index {:.4f})".format(
              *close.loc[close.gamma_deg.idxmin(), ["gamma_deg", mg, rs]]) if len(close) else "")
          + (f"; the limit at that ρf (the {at_key}'s ρa) needs γ ≥ {g:.2f}°" if g is not None else
             f"; at that ρf (the {at_key}'s ρa) the limit is {'met at every' if df[rs].max() <= ROOT_LIMIT else 'missed at every'}"
             " γ of the box"))
if rs in front and len(front):
    near = front[rs] >= ROOT_LIMIT - 0.01 * abs(ROOT_LIMIT)
    print(f"   the front's least γ is {front.gamma_deg.min():.2f}°; the front designs with the root constraint active "
          f"(within 1 % of {ROOT_LIMIT:g}): {near.mean():.1%}"
          + (f", median γ {front.gamma_deg[near].median():.2f}° and ρf {front.rho_f[near].median():.3f} mm against the "
             f"whole front's {front.gamma_deg.median():.2f}° and {front.rho_f.median():.3f} mm" if near.any() else ""))
print()
print(pd.DataFrame(statements, columns=["the seed says", "on the new front", "in the sweeps", "numbers"])
      [["the seed says", "on the new front", "in the sweeps"]].to_string(index=False))

# ## 8. Before manufacture: the checklist
#
# What the model can decide, computed for each selected design (✓ passes, ✗ fails, · for information):
#
# - **valid, with a fitted circular spline**: the double arc that will be cut exists (MODEL.md §6);
# - **no interference outside the designed contact**, against the fitted and against the conjugate
#   circular spline: margin ≥ 0 (the least gap beyond the contact basin's walls; the contact itself reads a
#   few nanometres below zero with the fitted CS, the fit's deviation, which is contact, not interference);
# - **the run's constraints** hold in the fresh analysis (the margin, and the root index at most the
#   seed's tooth's where the run has that constraint);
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
# - the flexspline's strength — the root stress index ranks teeth against the seed's (its Y_S is used
#   outside ISO 6336-3's range of the notch parameter, MODEL.md §7a), it certifies nothing: the root stress
#   under load, the rim under the wave generator's bending and fatigue need their own analysis; the
#   meshing analysis is kinematic and load-free;
# - the real wave generator: bearing clearance and the cam's shape (an elliptical cam is modelled; the
#   cosine variants of `studies/03_kinematic_models.py` show what another shape moves, in µm);
# - manufacturing: the tools for the fitted arcs (radii and centres are in `summary.json` and the DXF), the
#   tolerance stack of the circular spline (`studies/04_tolerances.py`), and whether the backlash the pairs
#   far from the major axis show is acceptable for the application's positioning accuracy;
# - the run: a converged hypervolume (section 1), an effective dimension above 1 and no redundant pair of
#   objectives (section 2), and bounds the front does not press against (sections 2 and 8); otherwise
#   rerun, wider or longer, before choosing.
