# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # Design review across the face width (cup coning)
#
# The seed, like hdopt's planar analysis, treats the tooth as one cross-section. A **cup** flexspline is
# deflected less near its diaphragm than at its open end, while the circular spline is prismatic (MODEL.md
# §12): section z (mm from the design section, + toward the open end) has w0 (L + z)/L, and every section
# meshes with one CS, the design section's fitted CS held fixed. This notebook asks:
#
# 1. **Two designs across a realistic cup** (width 8 mm, diaphragm distance L = 35 mm, 5 sections, no
#    taper): the seed's base design (`configs/seed_base.yaml`) and the planar optimum of MODEL.md §12
#    (ρa = ρf = 0.45 mm, γ = 12.2°): each section's interference margin, least gap and working backlash.
# 2. **Sweeps of the width and of L**: the worst section's margin and least gap of the planar optimum.
# 3. **The taper that balances the sections**: κ (µm/mm; section z's flexspline tooth moved by −κ z along its
#    axis) that maximises the worst section's least gap, and what it gives per section.
# 4. **A face-aware optimisation against the planar one**: the same small, seeded NSGA-II run, once with the
#    planar objectives and once with `@face` objectives and the taper a variable.
# 5. **A checklist** of computed verdicts.
#
# Every number is printed by the code from this run; the prose says what to look at. Run it as a script
# (`python studies/05_face_width.py`) or open it with jupytext. Figures go to `$HDOPT_STUDY_OUT` (default
# `studies/figures`); the optimisation runs go to a temp dir. `HDOPT_NOTEBOOK_SMALL=1` (the tests) uses a
# tiny optimisation budget and coarse grids.

# %%
import copy
import os
import shutil
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.optimize import minimize_scalar

import hdopt
from hdopt.engine.analysis import analyse
from hdopt.io import plots
from hdopt.optimise.run import run_optimise
from hdopt.problem.objectives import Evaluation
from hdopt.workflows.face import analyse_face

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)
SMALL = os.environ.get("HDOPT_NOTEBOOK_SMALL", "") not in ("", "0")
BUDGET = {"pop_size": 16, "generations": 4} if SMALL else {"pop_size": 40, "generations": 20}
FRONT_TAPERS = np.linspace(-5.0, 5.0, 5 if SMALL else 11)    # µm/mm, the planar front retapered (section 4)
TAPER_GRID = np.linspace(-15.0, 10.0, 11 if SMALL else 101)     # µm/mm, the coarse grid of section 3
WIDTHS, LS = (4.0, 8.0, 12.0), (20.0, 35.0, 60.0)               # mm, the sweeps of section 2
FACE = {"width": 8.0, "sections": 5, "diaphragm_distance": 35.0, "taper_um_per_mm": 0.0}
OPTIMUM = {"rho_a": 0.45, "rho_f": 0.45, "gamma_deg": 12.2}     # MODEL.md §12's planar optimum
SHOWN = ("interference_margin_um", "least_gap_um", "backlash_working_mean_um")
NO_DEFAULT_VARIABLES = {"rho_a": None, "rho_f": None, "gamma_deg": None}   # drop the default flexspline variables
pd.set_option("display.width", 170)
pd.set_option("display.max_columns", 24)
T0 = time.perf_counter()


def show(fig, name):
    """Save a figure to OUT; inside a notebook also display it."""
    return plots.show(fig, OUT / name)


def yes(flag):
    return "yes" if flag else "no"


BASE = hdopt.load_config(REPO / "configs" / "seed_base.yaml").as_dict()


def config(flexspline=None, face=None, optimise=None, sets=()):
    """seed_base.yaml with flexspline values, a face section (FACE with `face` in place) and an optimise
    section; `sets` as `--set` strings."""
    data = copy.deepcopy(BASE)
    data["flexspline"].update(flexspline or {})
    data["face"] = {**FACE, **(face or {})}
    if optimise is not None:
        data["optimise"] = optimise
    return hdopt.load_config(data, list(sets))


# %% [markdown]
# ## 1. The seed's base design and the planar optimum across the cup
#
# Width 8 mm, design section in the middle (z = −4 … +4 mm), L = 35 mm, κ = 0. The table gives each
# section's w0, interference margin (clearance outside the designed contact, ≥ 0 wanted), least gap (an
# overlap anywhere, the designed contact pushed deeper included; ≈ 0 at the design section, where the CS
# was fitted) and working backlash. The cross-check holds the design section (z = 0) to the planar analysis
# of the same design with its own fitted CS.

# %%
designs = {"seed base": {}, "planar optimum": OPTIMUM}
faces, planar = {}, {}
rows = []
for label, x in designs.items():
    cfg = config(x)
    res = faces[label] = analyse_face(cfg)
    planar[label] = analyse(cfg.design(), cfg.numerics()).values
    for k, z in enumerate(res.z):
        rows.append({"design": label, "k": k, "z_mm": z, "w0_um": 1e3 * res.w0[k],
                     **{m: res.metrics[m][k] for m in SHOWN}})
sections = pd.DataFrame(rows)
print(sections.round(3).to_string(index=False))

check_rows = []
for label, res in faces.items():
    k0 = int(np.argmin(np.abs(res.z)))
    for m in SHOWN:
        check_rows.append({"design": label, "metric": m, "face z=0": res.metrics[m][k0],
                           "planar (fitted CS)": planar[label][(m, "fitted")],
                           "diff": res.metrics[m][k0] - planar[label][(m, "fitted")]})
cross = pd.DataFrame(check_rows)
print("\nthe design section against the planar analysis:")
print(cross.to_string(index=False, float_format=lambda v: f"{v:.3e}" if abs(v) < 1e-3 else f"{v:.4f}"))
margin_diff = cross.loc[cross.metric == "interference_margin_um", "diff"].abs().max()
assert margin_diff < 1e-6, f"the z = 0 section's margin differs from the planar analysis by {margin_diff} µm"
assert cross["diff"].abs().max() < 1e-6, "the z = 0 section must be the planar analysis"

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharex=True)
for ax, m, title in zip(axes, SHOWN, ("interference margin", "least gap", "working backlash (mean)")):
    for label, res in faces.items():
        ax.plot(res.z, res.metrics[m], "o-", label=label)
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set(title=title, xlabel="z from the design section, mm (+: open end)", ylabel="µm")
axes[0].legend()
fig.suptitle("Sections of the face (width 8 mm, L 35 mm, κ 0) against the design section's fitted CS")
fig.tight_layout()
show(fig, "face_sections.png")

# %%
opt, seed = faces["planar optimum"], faces["seed base"]
w_opt, w_seed = opt.worst(), seed.worst()
k0 = int(np.argmin(np.abs(opt.z)))
loss_margin = opt.metrics["interference_margin_um"][k0] - w_opt["interference_margin_um"][0]
mono = {label: bool(np.all(np.diff(res.metrics["interference_margin_um"]) > 0)) for label, res in faces.items()}
print(f"planar optimum: margin {opt.metrics['interference_margin_um'][k0]:+.2f} µm at the design section, "
      f"worst section {w_opt['interference_margin_um'][0]:+.2f} µm at z = {w_opt['interference_margin_um'][1]:+g} mm "
      f"(lost {loss_margin:.2f} µm); least gap worst {w_opt['least_gap_um'][0]:+.2f} µm at "
      f"z = {w_opt['least_gap_um'][1]:+g} mm")
print(f"seed base: margin worst {w_seed['interference_margin_um'][0]:+.2f} µm at z = "
      f"{w_seed['interference_margin_um'][1]:+g} mm, least gap worst {w_seed['least_gap_um'][0]:+.2f} µm at "
      f"z = {w_seed['least_gap_um'][1]:+g} mm")
print("margin rises monotonically toward the open end:", {k: yes(v) for k, v in mono.items()})
wb = opt.metrics["backlash_working_mean_um"]
print(f"planar optimum's working backlash: {wb[0]:+.2f} µm at the diaphragm-side edge, {wb[-1]:+.2f} µm at the open end")
# physics: a smaller w0 (diaphragm side) lifts the tooth out of the CS, a larger one pushes it in
assert all(mono.values()), "the margin (outside the designed contact) should grow with w0 toward the open end"
assert np.all(np.diff(wb) < 0), "the working backlash should shrink as the deflection grows"
seed_planar = planar["seed base"][("interference_margin_um", "fitted")]
assert w_seed["interference_margin_um"][0] < seed_planar < 0, \
    "the seed's base design: a negative planar margin, worse still at its worst section"
assert w_opt["least_gap_um"][1] == opt.z[-1] and w_opt["least_gap_um"][0] < -5.0, \
    "the open end's designed contact should be pushed into the fixed CS"

# %% [markdown]
# **Reading.** Along the face both designs follow the same pattern (the figure): toward the open end the
# larger deflection pushes the designed contact into the fixed CS (the least gap goes negative, the working
# backlash falls and turns negative: preload) while the clearance *outside* the contact (the margin) grows;
# toward the diaphragm the tooth is lifted out, the working backlash grows, and the margin shrinks and turns
# negative (interference at the exit). The printed lines give the planar optimum's loss: its healthy planar
# margin becomes a negative worst-section margin at the diaphragm-side edge, and its least gap at the open
# end is tens of µm of overlap. The seed's base design starts with a negative planar margin and is worse
# still at the diaphragm edge.

# %% [markdown]
# ## 2. Sweeps of the width and of the diaphragm distance
#
# The planar optimum over widths 4, 8, 12 mm and L = 20, 35, 60 mm (design section in the middle of the
# width), evaluated in one batch by `Objectives.evaluate` with `@face` objectives and `face.width`,
# `face.design_section` and `face.diaphragm_distance` as the variables. The design section is passed
# explicitly as width/2: as a variable, the width moves the sections but not a design section the config
# left at its default (that default is resolved once, when the config is loaded). Each grid point is then
# held to `analyse_face` of the same config.

# %%
sweep_obj = hdopt.Objectives(config(OPTIMUM, optimise={
    "variables": {**NO_DEFAULT_VARIABLES, "face.width": [1.0, 20.0], "face.design_section": [0.5, 10.0],
                  "face.diaphragm_distance": [10.0, 100.0]},
    "objectives": ["interference_margin_um@face", "least_gap_um@face", "backlash_working_mean_um@face"],
    "constraints": {}}))
grid = np.array([[w, w / 2.0, L] for w in WIDTHS for L in LS])
t = time.perf_counter()
ev = sweep_obj.evaluate(grid)
t_sweep = time.perf_counter() - t
assert ev.valid.all(), ev.rule
sweep = pd.DataFrame(grid, columns=["width_mm", "design_section_mm", "L_mm"])
sweep[["margin@face", "least_gap@face", "working_backlash@face"]] = ev.F
print(f"{len(grid)} faces in one batch: {t_sweep:.2f} s")
print(sweep.round(3).to_string(index=False))
for name, col in (("margin", "margin@face"), ("least gap", "least_gap@face")):
    print(f"\nworst-section {name} (µm), width (rows) by L (columns):")
    print(sweep.pivot(index="width_mm", columns="L_mm", values=col).round(2).to_string())

ref = []
for w, dz, L in grid:
    r = analyse_face(config(OPTIMUM, {"width": w, "design_section": dz, "diaphragm_distance": L})).worst()
    ref.append([r["interference_margin_um"][0], r["least_gap_um"][0], r["backlash_working_mean_um"][0]])
sweep_diff = float(np.max(np.abs(np.array(ref) - ev.F)))
print(f"\nbatched evaluate against analyse_face, every grid point and metric: max |diff| {sweep_diff:.2e} µm")
assert sweep_diff < 1e-6, sweep_diff

m_tab = sweep.pivot(index="width_mm", columns="L_mm", values="margin@face").to_numpy()
g_tab = sweep.pivot(index="width_mm", columns="L_mm", values="least_gap@face").to_numpy()
# wider faces and a closer diaphragm make every section's w0 spread wider: worse at every worst section
assert np.all(np.diff(m_tab, axis=0) < 0) and np.all(np.diff(m_tab, axis=1) > 0), "margin@face trend"
assert np.all(np.diff(g_tab, axis=0) < 0) and np.all(np.diff(g_tab, axis=1) > 0), "least_gap@face trend"
# w0_k / w0 = 1 + z_k / L: faces of one width / L ratio (4 / 20 and 12 / 60) are the same sections
same = sweep[np.isclose(sweep.width_mm / sweep.L_mm, 0.2)][["margin@face", "least_gap@face"]].to_numpy()
assert len(same) == 2 and np.allclose(same[0], same[1], atol=1e-6), same
clean = sweep[sweep["margin@face"] >= 0]
print(f"margin >= 0 at every section on {len(clean)} of {len(sweep)} faces: "
      + ", ".join(f"{w:g} mm / L {L:g}" for w, L in zip(clean.width_mm, clean.L_mm)))
print(f"least gap >= -1 µm at every section on {int((sweep['least_gap@face'] >= -1).sum())} of {len(sweep)} faces")

# %% [markdown]
# **Reading.** Both worst-section values depend on the face through the spread of w0, ±(width/2)/L: they
# worsen with the width (down the rows) and improve with the diaphragm distance (across the columns); the
# asserts above hold that order on the whole grid, and faces of one width/L ratio (4/20 and 12/60) give the
# same numbers, as w0_k/w0 = 1 + z_k/L says. The printed lines say on which faces the planar optimum keeps
# its margin at every section, and on how many the open end's overlap stays below 1 µm.

# %% [markdown]
# ## 3. The taper that balances the sections
#
# κ (µm/mm) moves section z's flexspline tooth by −κ z along its axis: toward the gear centre at the open
# end (κ > 0), outward at the diaphragm side. A coarse grid of κ in one batch, then `minimize_scalar`
# (bounded) around the grid's best, for the κ that maximises the worst section's **least gap**, and, for
# comparison, the κ that maximises the worst section's **margin**. The exact derivative of the worst least
# gap in κ is printed at the optimum against a central difference.

# %%
taper_obj = hdopt.Objectives(config(OPTIMUM, optimise={
    "variables": {**NO_DEFAULT_VARIABLES, "face.taper_um_per_mm": [-20.0, 20.0]},
    "objectives": ["least_gap_um@face", "interference_margin_um@face", "backlash_working_mean_um@face"],
    "constraints": {}}))
assert taper_obj.variables == ["face.taper_um_per_mm"], taper_obj.variables
ev = taper_obj.evaluate(TAPER_GRID[:, None])
assert ev.valid.all(), ev.rule
coarse = pd.DataFrame({"kappa": TAPER_GRID, "least_gap@face": ev.F[:, 0], "margin@face": ev.F[:, 1]})


def best_kappa(col: int) -> float:
    """The bounded 1-D maximum of column col of taper_obj around the coarse grid's best."""
    i = int(np.argmax(ev.F[:, col]))
    lo, hi = TAPER_GRID[max(i - 1, 0)], TAPER_GRID[min(i + 1, len(TAPER_GRID) - 1)]
    r = minimize_scalar(lambda k: -taper_obj.evaluate([[k]]).F[0, col], bounds=(lo, hi), method="bounded",
                        options={"xatol": 1e-3 if SMALL else 1e-4})
    return float(r.x)


k_gap, k_margin = best_kappa(0), best_kappa(1)
print(f"κ maximising the worst least gap: {k_gap:.4f} µm/mm; the worst margin: {k_margin:.4f} µm/mm")
h = 1e-3
for kappa in (0.0, 1.0):       # smooth points: the open end's section is the worst there
    J = taper_obj.jacobian([[kappa]])[0, :2, 0]
    fd = (taper_obj.evaluate([[kappa + h]]).F[0, :2] - taper_obj.evaluate([[kappa - h]]).F[0, :2]) / (2 * h)
    print(f"κ = {kappa:g}: d(least_gap@face, margin@face)/dκ exact {J.round(4)}, central difference {fd.round(4)} "
          "µm per µm/mm")
    assert np.allclose(J, fd, atol=1e-3), (kappa, J, fd)

per = []
for label, kappa in (("κ = 0", 0.0), (f"κ = {k_gap:.3f} (best least gap)", k_gap),
                     (f"κ = {k_margin:.3f} (best margin)", k_margin)):
    r = analyse_face(config(OPTIMUM, {"taper_um_per_mm": kappa}))
    for k, z in enumerate(r.z):
        per.append({"taper": label, "z_mm": z, **{m: r.metrics[m][k] for m in SHOWN}})
per = pd.DataFrame(per)
print(per.round(3).to_string(index=False))
worst = per.groupby("taper", sort=False).agg(margin_worst=("interference_margin_um", "min"),
                                              least_gap_worst=("least_gap_um", "min"),
                                              working_backlash_max=("backlash_working_mean_um", "max"))
print(worst.round(3).to_string())

# %%
fig, ax = plt.subplots(figsize=(6.5, 3.8))
ax.plot(coarse.kappa, coarse["least_gap@face"], "o-", label="least gap, worst section")
ax.plot(coarse.kappa, coarse["margin@face"], "s-", label="margin, worst section")
ax.axvline(k_gap, color="C0", ls="--", lw=0.8)
ax.axvline(k_margin, color="C1", ls="--", lw=0.8)
ax.axhline(0.0, color="k", lw=0.6)
ax.set(xlabel="taper κ, µm/mm", ylabel="µm", title="Planar optimum on the 8 mm face (L 35 mm): the taper")
ax.legend()
fig.tight_layout()
show(fig, "face_taper.png")

# %%
g0 = worst["least_gap_worst"].iloc[0]
g_best, m_at_gbest = worst["least_gap_worst"].iloc[1], worst["margin_worst"].iloc[1]
m0, m_best = worst["margin_worst"].iloc[0], worst["margin_worst"].iloc[2]
r_gap = per[per.taper == per.taper.unique()[1]]
edge = r_gap.least_gap_um.to_numpy()
print(f"the balancing taper raises the worst least gap {g0:+.2f} → {g_best:+.2f} µm "
      f"(the two edges: {edge[0]:+.2f}, {edge[-1]:+.2f} µm) and moves the worst margin {m0:+.2f} → {m_at_gbest:+.2f} µm; "
      f"the margin's own best taper gives a worst margin of {m_best:+.2f} µm")
assert g_best > g0 + 1.0 and k_gap > 0, "a positive taper (open end toward the centre) should relieve the open end"
assert abs(edge[0] - edge[-1]) < 0.05, "at the balancing taper the two edge sections should share the worst least gap"
print(f"the open end's overlap at the balancing taper: {-edge[-1]:.2f} µm of {-per.least_gap_um.iloc[4]:.2f} µm at κ = 0 "
      f"({100 * (1 - edge[-1] / per.least_gap_um.iloc[4]):.0f} % removed)")
assert k_margin < k_gap, "the margin (diaphragm edge's exit) wants the taper the other way than the open end's gap"

# %% [markdown]
# **Reading.** The taper trades the two edges: κ > 0 pulls the open end's tooth out of the CS (its least gap
# rises) and pushes the diaphragm end's tooth in (its least gap falls); the best κ for the least gap is where
# the two edges' least gaps meet (the kink in the figure; the exact derivative is checked at smooth points,
# where one section is the worst). The printed lines give how much of the open end's overlap it removes, and
# what it costs in margin at the diaphragm edge: the margin's own best κ lies on the other side (asserted),
# so one taper cannot serve both criteria; the checklist says whether either is met.

# %% [markdown]
# ## 4. A face-aware optimisation against the planar one
#
# `configs/seed_pareto.yaml` (its box, objectives, constraints, seed) on the 8 mm / 35 mm face, at the small
# budget printed below, twice: **planar** (the file's objectives, κ = 0) and **face-aware**
# (`backlash_working_mean_um@face` and `interference_margin_um@face` in place of their planar metrics, and
# `face.taper_um_per_mm` ∈ [−5, 5] a fourth variable). The constraints are the file's in both runs (the
# design section's margin ≥ 0, the root index ≤ 2.06), so that the two fronts differ in their objectives and
# the taper only (an `@face` constraint, e.g. `interference_margin_um@face: 0`, is accepted too). The planar
# front's designs are then evaluated with the face-aware objectives at κ = 0, and the face-aware front's at κ = 0
# too: what the taper buys.

# %%
pareto = hdopt.load_config(REPO / "configs" / "seed_pareto.yaml").as_dict()
pareto["optimise"].update(BUDGET, refine={"points": 0})
planar_opt = copy.deepcopy(pareto["optimise"])
face_opt = copy.deepcopy(pareto["optimise"])
face_opt["variables"]["face.taper_um_per_mm"] = [-5.0, 5.0]
FACE_OF = {"backlash_working_mean_um": "backlash_working_mean_um@face",
           "interference_margin_um": "interference_margin_um@face"}
face_opt["objectives"] = [FACE_OF.get(n, n) for n in pareto["optimise"]["objectives"]]
print("budget:", BUDGET, "seed", pareto["optimise"]["seed"])
print("planar objectives:", planar_opt["objectives"])
print("face objectives:  ", face_opt["objectives"], "variables", list(face_opt["variables"]))
runs_dir = Path(tempfile.mkdtemp(prefix="hdopt_05_"))
fronts, seconds = {}, {}
for label, o in (("planar", planar_opt), ("face-aware", face_opt)):
    t = time.perf_counter()
    run_optimise(config(pareto["flexspline"], optimise=o), runs_dir / label, figures=False)
    seconds[label] = time.perf_counter() - t
    fronts[label] = pd.read_csv(runs_dir / label / "pareto.csv")
    print(f"{label}: {len(fronts[label])} front designs, {seconds[label]:.1f} s")
shutil.rmtree(runs_dir)          # the fronts are read: no run folder is left behind

# both fronts on the face-aware objectives, each at its own taper and at κ = 0
face_eval = hdopt.Objectives(config(pareto["flexspline"], optimise={**face_opt, "constraints": {}}))
assert face_eval.variables == ["rho_a", "rho_f", "gamma_deg", "face.taper_um_per_mm"], face_eval.variables
XV = ["rho_a", "rho_f", "gamma_deg"]
evals = {}
for label, f in fronts.items():
    X0 = np.c_[f[XV].to_numpy(), np.zeros(len(f))]
    evals[(label, "κ = 0")] = face_eval.evaluate(X0)
    if "face.taper_um_per_mm" in f:
        evals[(label, "own κ")] = face_eval.evaluate(np.c_[f[XV].to_numpy(), f["face.taper_um_per_mm"]])
i_m = face_eval.names.index("interference_margin_um@face")
i_b = face_eval.names.index("backlash_working_mean_um@face")
# the planar front retapered: each design at the κ of FRONT_TAPERS that maximises its worst-section margin
pf = fronts["planar"]
XT = np.array([[*x, k] for x in pf[XV].to_numpy() for k in FRONT_TAPERS])
et = face_eval.evaluate(XT)
MT = et.F[:, i_m].reshape(len(pf), len(FRONT_TAPERS))
best_t = np.nanargmax(MT, axis=1)
pick = np.arange(len(pf)) * len(FRONT_TAPERS) + best_t
evals[("planar", "best κ of the grid")] = Evaluation(et.F[pick], et.G[pick], et.valid[pick],
                                                       [et.rule[i] for i in pick])
summary = []
for (label, taper), e in evals.items():
    mf = e.F[:, i_m]
    summary.append({"front": label, "taper": taper, "designs": len(mf), "valid": int(e.valid.sum()),
                    "margin@face best": np.nanmax(mf), "margin@face median": np.nanmedian(mf),
                    "margin@face worst": np.nanmin(mf), "share margin@face >= 0": float(np.mean(mf >= 0)),
                    "backlash@face median": np.nanmedian(e.F[:, i_b])})
summary = pd.DataFrame(summary)
print(summary.round(3).to_string(index=False))

ff = fronts["face-aware"]
own = ff["interference_margin_um@face"].to_numpy()
re_eval = evals[("face-aware", "own κ")].F[:, i_m]
print(f"\nface-aware front's taper: {ff['face.taper_um_per_mm'].min():+.2f} … {ff['face.taper_um_per_mm'].max():+.2f} "
      f"µm/mm (median {ff['face.taper_um_per_mm'].median():+.2f})")
print(f"pareto.csv's margin@face against evaluate: max |diff| {np.nanmax(np.abs(own - re_eval)):.2e} µm")
assert np.nanmax(np.abs(own - re_eval)) < 1e-6, "the run's @face values must be evaluate's"
assert fronts["planar"]["feasible"].all() and ff["feasible"].all()

# %%
fig, ax = plt.subplots(figsize=(6.5, 4))
ax.scatter(pf["interference_margin_um"], evals[("planar", "κ = 0")].F[:, i_m], label="planar front (κ = 0)")
ax.scatter(ff["interference_margin_um"], ff["interference_margin_um@face"], marker="s",
           label="face-aware front (its κ)")
ax.scatter(ff["interference_margin_um"], evals[("face-aware", "κ = 0")].F[:, i_m], marker="x",
           label="face-aware front at κ = 0")
lim = [min(ax.get_xlim()[0], ax.get_ylim()[0]), max(ax.get_xlim()[1], ax.get_ylim()[1])]
ax.plot(lim, lim, "k:", lw=0.7)
ax.axhline(0.0, color="k", lw=0.6)
ax.set(xlabel="margin at the design section, µm", ylabel="margin at the worst section, µm",
       title="Both fronts across the face (8 mm, L 35 mm)")
ax.legend(fontsize=8)
fig.tight_layout()
show(fig, "face_fronts.png")

# %%
s = summary.set_index(["front", "taper"])
p_best, f_best = s.loc[("planar", "κ = 0"), "margin@face best"], s.loc[("face-aware", "own κ"), "margin@face best"]
p_share, f_share = s.loc[("planar", "κ = 0"), "share margin@face >= 0"], s.loc[("face-aware", "own κ"), "share margin@face >= 0"]
pt_best = s.loc[("planar", "best κ of the grid"), "margin@face best"]
pt_share = s.loc[("planar", "best κ of the grid"), "share margin@face >= 0"]
gain_face = ff["interference_margin_um@face"].to_numpy() - evals[("face-aware", "κ = 0")].F[:, i_m]
gain_planar = MT[np.arange(len(pf)), best_t] - evals[("planar", "κ = 0")].F[:, i_m]
lost = (pf["interference_margin_um"] - evals[("planar", "κ = 0")].F[:, i_m]).to_numpy()
print(f"front sizes: planar {len(pf)}, face-aware {len(ff)}")
print(f"best worst-section margin: planar front {p_best:+.2f} µm (retapered {pt_best:+.2f}), face-aware front "
      f"{f_best:+.2f} µm; share of the front with margin >= 0 on the whole face: planar {p_share:.0%} "
      f"(retapered {pt_share:.0%}), face-aware {f_share:.0%}")
print(f"the planar front loses {np.nanmin(lost):.2f} … {np.nanmax(lost):.2f} µm of margin from its design "
      f"section to its worst section")
print(f"what the taper buys: the face-aware front's own κ against κ = 0, median {np.nanmedian(gain_face):+.2f} µm "
      f"(range {np.nanmin(gain_face):+.2f} … {np.nanmax(gain_face):+.2f}); the planar front's best κ of the grid "
      f"against κ = 0, median {np.nanmedian(gain_planar):+.2f} µm (range {np.nanmin(gain_planar):+.2f} … "
      f"{np.nanmax(gain_planar):+.2f}; best κ median {np.median(FRONT_TAPERS[best_t]):+g} µm/mm)")
assert np.all(lost > 0), "every planar design should lose margin somewhere on the face"
assert np.all(gain_planar >= -1e-9), "κ = 0 is on the grid: the best κ cannot be worse"
better = "face-aware" if f_best > p_best else "planar"
print(f"verdict at this budget: the {better} front reaches the better worst-section margin")

# %% [markdown]
# **Reading.** The planar front's margins are design-section numbers: on the face each of its designs loses
# margin (the printed range; the figure's planar points all sit below the diagonal). The face-aware run
# optimises the worst section's margin with the taper as a variable; re-evaluating its designs at κ = 0
# separates what the taper buys from what the tooth shape buys, and retapering the planar front on a κ grid
# asks how much of the gap a taper alone would close. Which front reaches further is printed as a verdict,
# not assumed: with this budget (a few generations of a small population, four objectives) the fronts are
# rough and the comparison is of their reach, not a benchmark. The taper here serves the margin only;
# section 3 showed it costs least gap at the open end, which these objectives do not weigh.

# %% [markdown]
# ## 5. Checklist

# %%
checks = [
    ("the design section (z = 0) equals the planar analysis (margin to 1e-6 µm)", margin_diff < 1e-6),
    ("batched @face evaluate equals analyse_face on the width × L grid", sweep_diff < 1e-6),
    ("the planar optimum keeps a positive margin at every section of the 8 mm / 35 mm face",
     w_opt["interference_margin_um"][0] >= 0),
    ("the planar optimum has no overlap anywhere on that face (least gap ≥ −1 µm)", w_opt["least_gap_um"][0] >= -1.0),
    ("the seed's base design keeps a positive margin at every section", w_seed["interference_margin_um"][0] >= 0),
    ("the balancing taper removes the overlap (worst least gap ≥ −1 µm)", g_best >= -1.0),
    ("the balancing taper keeps the worst margin ≥ 0", m_at_gbest >= 0),
    ("some face-aware front design has margin ≥ 0 at every section", f_best >= 0),
    ("some planar front design has margin ≥ 0 at every section", p_best >= 0),
    ("the face-aware front reaches a better worst-section margin than the planar front", f_best > p_best),
    ("the face-aware front reaches a better worst-section margin than the planar front retapered", f_best > pt_best),
]
for text, ok in checks:
    print(f"[{'x' if ok else ' '}] {text}")
print(f"\nruntime {time.perf_counter() - T0:.1f} s")

# %% [markdown]
# Each line is computed above; an unticked box is a finding, not a failure of the notebook. The asserts
# through the notebook are the physics that must hold for the numbers to be trusted (the design section is
# the planar analysis, the batch is the workflow, the margin grows and the backlash shrinks with w0, wider
# faces and closer diaphragms are worse, the taper trades the two edges).
