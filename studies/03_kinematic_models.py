# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     name: python3
#     display_name: Python 3
# ---

# %% [markdown]
# # How much do the kinematic models move the circular spline and the backlash?
#
# Three models of the deformed flexspline (MODEL.md §2, §9): the **exact inextensible ellipse**, the
# **exact inextensible cosine** curve ρ = r0 + e·cos 2φ1, and the **small-deformation cosine** of Liu et al.
# (*Machines* 13 (2025) 535, eqs. 14, 21, 23), which linearises the inextensibility in w0/r_m.
# We compare them on the seed's base design and on Liu's design (`configs/liu2025.yaml`), in micrometres:
# the conjugate circular-spline flank (its angular offset at equal radius, as arc length on the flank) and
# the backlash of every engaged tooth pair against the fitted circular spline.
#
# Run it as a script (`python studies/03_kinematic_models.py`) or open it as a notebook with jupytext.

# %%
import math
import os
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import hdopt  # noqa: E402
from hdopt.engine.analysis import analyse

HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
REPO = HERE.parent
OUT = Path(os.environ.get("HDOPT_STUDY_OUT", HERE / "figures"))
OUT.mkdir(parents=True, exist_ok=True)

seed = hdopt.load_config(REPO / "configs" / "seed_base.yaml").design()
liu = hdopt.load_config(REPO / "configs" / "liu2025.yaml").design()
MODELS = {"ellipse, exact": dict(wave_generator="ellipse", kinematics="exact"),
          "cosine, exact": dict(wave_generator="cosine", kinematics="exact"),
          "cosine, small deformation": dict(wave_generator="cosine", kinematics="small_deformation")}
results = {name: {m: analyse(replace(d, **kw)) for m, kw in MODELS.items()}
           for name, d in (("seed base", seed), ("Liu 2025", liu))}


# %% [markdown]
# ## The conjugate circular spline
# At each radius R both models' conjugate flanks share, the offset r_c·(θ_A(R) − θ_B(R)) is how far one
# flank lies from the other along the pitch circle. The exact cosine is the reference.

# %%
def profile_offset_um(a, b):
    """r_c (theta_a(R) - theta_b(R)) in µm on the radii both conjugate flanks span."""
    lo = max(a.conjugate_cs.table.span[0], b.conjugate_cs.table.span[0])
    hi = min(a.conjugate_cs.table.span[1], b.conjugate_cs.table.span[1])
    R = np.linspace(lo, hi, 400)
    return R, a.design.r_c * (a.conjugate_cs.table.theta_at(R) - b.conjugate_cs.table.theta_at(R)) * 1e3


summary = []
fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
for col, (name, res) in enumerate(results.items()):
    ref = res["cosine, exact"]
    for m in ("ellipse, exact", "cosine, small deformation"):
        R, off = profile_offset_um(res[m], ref)
        axes[0, col].plot(R, off, label=f"{m} − cosine, exact")
        pr, pref = res[m].backlash["fitted"].pairs, ref.backlash["fitted"].pairs
        both = pr.engaged & pref.engaged
        dB = (pr.backlash[both] - pref.backlash[both]) * 1e3
        summary.append((name, m, float(np.max(np.abs(off))), float(np.max(np.abs(dB))) if dB.size else math.nan,
                        res[m].metrics()["fitted"]["backlash_mean_um"] - ref.metrics()["fitted"]["backlash_mean_um"],
                        res[m].metrics()["fitted"]["interference_margin_um"]
                        - ref.metrics()["fitted"]["interference_margin_um"]))
    for m, a in res.items():
        p = a.backlash["fitted"].pairs
        axes[1, col].plot(np.degrees(p.phi[p.engaged]), p.backlash[p.engaged] * 1e3, "o-", ms=3, label=m)
    axes[0, col].set_title(f"{name}: conjugate CS flank offset")
    axes[0, col].set_xlabel("radius R in S2 [mm]")
    axes[0, col].set_ylabel("offset along the pitch circle [µm]")
    axes[0, col].legend(fontsize=8)
    axes[1, col].set_title(f"{name}: backlash per pair (fitted CS)")
    axes[1, col].set_xlabel("pose of the pair φ_j [deg]")
    axes[1, col].set_ylabel("backlash [µm]")
    axes[1, col].legend(fontsize=8)
fig.tight_layout()
fig.savefig(OUT / "kinematic_models.png", dpi=110)

print(f"{'design':10s} {'model (minus exact cosine)':28s} {'max CS offset':>14s} {'max Δbacklash':>14s} "
      f"{'Δ mean':>9s} {'Δ margin':>9s}   [µm]")
for name, m, off, dB, dmean, dmargin in summary:
    print(f"{name:10s} {m:28s} {off:14.3f} {dB:14.3f} {dmean:9.3f} {dmargin:9.3f}")

# %% [markdown]
# ## What the numbers say
# The ellipse and the exact cosine differ only in the shape of the neutral curve beyond the major axis;
# the small-deformation model differs in kind: its φ1(φ) and μ(φ) are the exact ones only to first order
# in w0/r_m, and near the major axis the relative rolling speed of the two gears is itself of second
# order (for w0* = 1 the pitch circles roll without slip on the exact curve). So it moves the generated
# circular spline by micrometres and the backlash of the pairs away from the major axis by tens of
# micrometres (the table above, from this run). A design tuned with the small-deformation model should
# be re-checked with the exact kinematics before manufacture.
