"""Figures of an analysis (PNG, matplotlib Agg): the tooth pair, the conjugate zones, the backlash."""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..engine.analysis import Analysis
from ..metrics import TOLERANCE_SUMMARY, TORNADO_METRICS, VARIABLE_LABELS, display_unit, metric_label
from ..model.wave import to_s2
from .results import atomic_write, first_order_shares

STYLE = {
    "figure.dpi": 110, "savefig.dpi": 130, "font.size": 9.5, "axes.grid": True, "grid.alpha": 0.3,
    "axes.spines.top": False, "axes.spines.right": False, "legend.frameon": False,
}
COLOURS = {"fs": "#1f4e79", "conjugate": "#c0392b", "fitted": "#27ae60", "given": "#8e44ad", "band": "#7f8c8d",
           1: "#1f77b4", 2: "#ff7f0e", 3: "#9467bd"}
FIGURES = ("tooth_pair.png", "conjugate_zones.png", "backlash.png")


def _save(fig, path: Path) -> Path:
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", bbox_inches="tight"))
    plt.close(fig)
    return path


def tooth_pair(a: Analysis, phi_deg: float = 0.0):
    """The FS tooth at pose phi in S2 with the conjugate and fitted CS flanks of its tooth space."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(6.4, 5.6))
        t, d = a.tooth, a.design
        phi1 = float(a.wave.phi1_of_phi(np.array([math.radians(phi_deg)]))[0])
        kin = a.wave.kinematics(np.array([phi1]))
        u = np.linspace(0.0, t.l3, 300)
        x1, y1 = t.point(u)
        # tip land between the two A points: on the tip circle about c0 = (0, -r_m), or Liu's tip line
        ang = np.linspace(-math.atan2(x1[0], y1[0] + t.r_m), math.atan2(x1[0], y1[0] + t.r_m), 40)
        r_a = math.hypot(x1[0], y1[0] + t.r_m)
        tx, ty = r_a * np.sin(ang), r_a * np.cos(ang) - t.r_m
        if d.centres is not None:
            tx, ty = np.linspace(-x1[0], x1[0], 40), np.full(40, y1[0])
        xs = np.r_[-x1[::-1], tx, x1]
        ys = np.r_[y1[::-1], ty, y1]
        X, Y = to_s2(kin, xs, ys)
        ax.plot(X, Y, color=COLOURS["fs"], lw=1.3, zorder=3, label=f"flexspline tooth at φ = {phi_deg:g}°")
        cs = a.conjugate_cs
        for sgn in (1, -1):
            ax.plot(sgn * cs.x2, cs.y2, color=COLOURS["conjugate"], lw=3.2, ls="-", alpha=0.55, zorder=1,
                    label="conjugate circular spline" if sgn == 1 else None)
            if a.fitted_cs is not None:
                fx, fy = a.fitted_cs.polyline()
                ax.plot(sgn * fx, fy, color=COLOURS["fitted"], lw=1.0, ls="--",
                        label="fitted circular spline (double arc)" if sgn == 1 else None)
            if a.given_cs is not None:
                gx, gy = a.given_cs.polyline()
                ax.plot(sgn * gx, gy, color=COLOURS["given"], lw=1.0, ls="-.",
                        label="given circular spline" if sgn == 1 else None)
        lo, hi = d.band
        span = max(abs(X).max(), abs(cs.x2).max()) * 1.4
        th = np.linspace(-span / lo, span / lo, 100)
        for r, lab in ((lo, "CS band"), (hi, None)):
            ax.plot(r * np.sin(th), r * np.cos(th), color=COLOURS["band"], lw=0.7, ls=":", label=lab)
        ax.set_xlim(-span, span)
        ax.set_ylim(min(Y.min(), lo) - 0.05 * span, max(Y.max(), hi) + 0.05 * span)
        ax.set_aspect("equal")
        ax.set_xlabel("x2 [mm]")
        ax.set_ylabel("y2 [mm]")
        ax.set_title("Tooth pair in the circular spline frame S2")
        ax.legend(loc="lower center", fontsize=8)
        return fig


def conjugate_zones(a: Analysis):
    """Contact map: flank arc length u against pose phi, one colour per branch, blank zone shaded."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, 2, figsize=(9.6, 4.2), sharey=True,
                                 gridspec_kw={"width_ratios": [1, 2.2]})
        c, t, z = a.contacts, a.tooth, a.zones
        phi = np.degrees(c.phi)
        prim = c.branch == 1
        for ax in axes:
            for b in sorted(set(c.branch.tolist())):
                m = c.branch == b
                name = {1: "primary", 2: "secondary"}.get(b, f"branch {b}")
                ax.plot(phi[m], c.u[m], ".", ms=2.2, color=COLOURS.get(b, "k"), label=f"{name} contacts")
            for lvl in (t.l1, t.l2):
                ax.axhline(lvl, color="0.5", lw=0.6, ls="--")
            if z.blank_between:
                lo, hi = np.degrees(z.blank_between)
                ax.axvspan(lo, hi, color="0.85", alpha=0.6, lw=0,
                           label=f"blank zone {hi - lo:.2f}°")
        if prim.any():
            lo, hi = phi[prim].min(), phi[prim].max()
            pad = 0.15 * (hi - lo) + 0.05
            axes[0].set_xlim(lo - pad, hi + pad)
        for lvl, lab in ((0.5 * t.l1, "convex"), (0.5 * (t.l1 + t.l2), "tangent"), (0.5 * (t.l2 + t.l3), "concave")):
            axes[1].text(0.99, lvl, lab, transform=axes[1].get_yaxis_transform(), ha="right", va="center",
                         fontsize=7.5, color="0.35")
        axes[0].set_title("primary zone (zoom)")
        axes[1].set_title("all poses with contact")
        axes[0].set_ylabel("flank arc length u from the tip [mm]")
        for ax in axes:
            ax.set_xlabel("pose φ [deg]")
            ax.set_ylim(t.l3, 0.0)
        axes[1].legend(loc="lower right", fontsize=8, markerscale=4)
        fig.suptitle(f"Conjugate zones: conjugate length {z.conjugate_length:.4f} mm, "
                     f"secondary {z.secondary_length:.4f} mm of a {t.l3:.4f} mm flank", fontsize=10)
        return fig


def backlash(a: Analysis):
    """Backlash of each tooth pair for both CS profiles, and the right flank's gap over all poses with the
    contact basin (shaded), its walls (dotted) and the margin beyond them (▼) beside the least gap (×)."""
    with plt.rc_context(STYLE):
        fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11.0, 5.2))
        shaded = False
        for name in a.profiles():
            b = a.backlash.get(name)
            if b is None:
                continue
            p = b.pairs
            m = p.engaged
            big = name == "conjugate"
            col = COLOURS[name]
            ax1.plot(np.degrees(p.phi[m]), p.backlash[m] * 1e3, "o-" if big else "s--", ms=6 if big else 3,
                     lw=1.0, color=col, mfc="none" if big else col,
                     label=f"{name} CS: mean {b.mean * 1e3:.2f} µm, std {b.std * 1e3:.2f} µm")
            if not shaded and all(math.isfinite(v) for v in b.basin):
                lo, hi = np.degrees(b.basin)
                ax2.axvspan(lo, hi, color="0.8", alpha=0.7, lw=0, zorder=0,
                            label=f"contact basin {lo:.2f}° … {hi:.2f}°")
                shaded = True
            ax2.plot(np.degrees(b.curve_phi), b.curve_gap * 1e3, lw=1.0, color=col, label=f"{name} CS gap")
            walls = [math.degrees(w) for w in b.walls if math.isfinite(w)]
            for i, w in enumerate(walls):
                ax2.axvline(w, color=col, lw=0.9, ls=":", label=f"{name} CS walls" if i == 0 else None)
            mg, lg = b.margin, b.least_gap
            if math.isfinite(mg.value):
                ax2.plot([math.degrees(mg.phi)], [mg.value * 1e3], "v", ms=8, color=col, mec="k", mew=0.5,
                         label=f"{name} CS margin {mg.value * 1e3:+.3f} µm at {math.degrees(mg.phi):.2f}°")
            if math.isfinite(lg.value) and (lg.phi1 != mg.phi1 or lg.value != mg.value):
                ax2.plot([math.degrees(lg.phi)], [lg.value * 1e3], "x", ms=7, color=col,
                         label=f"{name} CS least gap {lg.value * 1e3:+.4f} µm at {math.degrees(lg.phi):.2f}°")
        ax1.set_xlabel("pose of tooth pair φ_j [deg]")
        ax1.set_ylabel("backlash [µm]")
        ax1.set_title("Backlash per engaged tooth pair")
        ax1.legend(fontsize=8)
        ax2.axhline(0.0, color="k", lw=0.6)
        ax2.set_xlabel("pose φ [deg]  (φ < 0 is also the left flank's exit: gap_L(φ) = gap_R(−φ))")
        ax2.set_ylabel("right-flank gap [µm]  (< 0: interference)")
        ax2.set_yscale("symlog", linthresh=1.0)
        ax2.set_title("Gap over the path; the margin: the least gap beyond the walls")
        ax2.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
        fig.tight_layout()
        return fig


def write_figures(a: Analysis, out, phi_deg: float = 0.0) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [_save(tooth_pair(a, phi_deg), out / FIGURES[0]), _save(conjugate_zones(a), out / FIGURES[1]),
            _save(backlash(a), out / FIGURES[2])]


def study_figure(df, var: str, cs_profile: str = "fitted"):
    """Every metric against one swept variable: zones, blank zone, backlash, margin, fitted radii."""
    import pandas as pd  # noqa: F401 - df is a DataFrame

    sym = {"rho_a": "ρa [mm]", "rho_f": "ρf [mm]", "gamma_deg": "γ [deg]"}[var]
    s = df[(df["sweep"] == var) & df["valid"].astype(bool)].sort_values(var)
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(2, 3, figsize=(12.5, 7.0))
        x = s[var]
        a = ax[0, 0]
        for col, lab in (("conjugate_length_mm", "conjugate, total"), ("conjugate_length_convex_mm", "convex arc"),
                         ("conjugate_length_tangent_mm", "tangent"), ("conjugate_length_concave_mm", "concave arc"),
                         ("secondary_length_mm", "secondary")):
            a.plot(x, s[col], "o-", ms=3, label=lab)
        a.set_ylabel("flank length [mm]")
        a.set_title("Conjugate zones")
        a.legend(fontsize=7.5)
        a = ax[0, 1]
        a.plot(x, s["blank_zone_deg"], "o-", ms=3, color="0.3", label="blank zone")
        a.plot(x, s["contact_poses_deg"], "s--", ms=3, color="0.6", label="poses with contact")
        a.set_ylabel("pose range [deg]")
        a.set_title("Blank zone")
        a.legend(fontsize=7.5)
        a = ax[0, 2]
        for prof, ls in (("fitted", "-"), ("conjugate", "--")):
            for k, c in (("mean", "#1f77b4"), ("std", "#ff7f0e"), ("max", "#2ca02c")):
                a.plot(x, s[f"{prof}_backlash_{k}_um"], ls, marker="o", ms=2.5, color=c,
                       label=f"{k} ({prof} CS)")
        a.set_yscale("log")
        a.set_ylabel("backlash [µm]")
        a.set_title("Backlash of the engaged pairs")
        a.legend(fontsize=7, ncol=2)
        a = ax[1, 0]
        for prof, ls in (("fitted", "-"), ("conjugate", "--")):
            a.plot(x, s[f"{prof}_interference_margin_um"], ls, marker="o", ms=3, label=f"margin ({prof} CS)")
            if f"{prof}_least_gap_um" in s:
                a.plot(x, s[f"{prof}_least_gap_um"], ls, marker="x", ms=3, color="0.5", lw=0.8,
                       label=f"least gap ({prof} CS)")
        a.axhline(0.0, color="k", lw=0.6)
        a.set_ylabel("gap [µm]  (< 0: interference)")
        a.set_title("Interference margin beyond the contact")
        a.legend(fontsize=7)
        a = ax[1, 1]
        a.plot(x, s["fitted_cs_concave_radius"], "o-", ms=3, label="CS concave arc")
        a.plot(x, s["fitted_cs_convex_radius"], "s-", ms=3, label="CS convex arc")
        a.set_ylabel("fitted radius [mm]")
        a.set_title("Fitted circular spline")
        a.legend(fontsize=7.5)
        a = ax[1, 2]
        a.plot(x, s["fitted_cs_max_dev_um"], "o-", ms=3, color="#8c564b")
        a.set_ylabel("max deviation conjugate ↔ fitted [µm]")
        a.set_title("Fit quality")
        for a in ax.ravel():
            a.set_xlabel(sym)
        fig.suptitle(f"Sweep of {sym.split(' ')[0]}, the other variables at the base design", fontsize=11)
        fig.tight_layout()
        return fig


def write_study_figures(df, out) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [_save(study_figure(df, var), out / f"study_{var}.png")
            for var in ("rho_a", "rho_f", "gamma_deg") if ((df["sweep"] == var) & df["valid"].astype(bool)).sum() >= 2]


# ------------------------------------------------------------------------------ optimisation fronts
OPTIMISE_FIGURES = ("pareto_scatter.png", "pareto_parallel.png")
DEFAULT_VARIABLES = ("rho_a", "rho_f", "gamma_deg")
MARKS = {"knee": ("*", "#c0392b", "knee (high trade-off)"), "asf": ("D", "#27ae60", "ASF choice (weights)")}
REPRESENTATIVE = ("o", "#e67e22", "representative designs (representatives.csv)")


def _selected_rows(selected: dict | None) -> dict:
    """{'knee': row, 'asf': row} of pareto.csv for the designs chosen in selected.json."""
    out = {}
    for key in MARKS:
        entry = (selected or {}).get(key)
        if entry is not None and entry.get("pareto_row") is not None:
            out[key] = int(entry["pareto_row"])
    return out


def _representative_rows(selected: dict | None, n: int) -> list[int]:
    return [int(i) for i in (selected or {}).get("representative_rows") or [] if 0 <= int(i) < n]


def pareto_scatter(front, names: list, senses: list, selected: dict | None = None):
    """Scatter matrix of the objectives over the front (lower triangle; histograms on the diagonal), the
    knee, the ASF choice and the representative designs marked."""
    k = len(names)
    marks = _selected_rows(selected)
    reps = _representative_rows(selected, len(front))
    with plt.rc_context(STYLE):
        size = max(2.2 * k, 4.5)
        fig, axes = plt.subplots(k, k, figsize=(size, size), squeeze=False)
        F = front[names].to_numpy(dtype=float) if len(front) else np.zeros((0, k))
        for i in range(k):
            for j in range(k):
                ax = axes[i, j]
                if j > i:
                    ax.set_visible(False)
                    continue
                if i == j:
                    if len(F):
                        ax.hist(F[:, j], bins=min(20, max(5, len(F) // 3)), color=COLOURS["fs"], alpha=0.7)
                    ax.set_ylabel("designs" if j == 0 else "")
                else:
                    ax.scatter(F[:, j], F[:, i], s=10, color=COLOURS["fs"], alpha=0.6, lw=0,
                               label="Pareto front" if (i, j) == (1, 0) else None)
                    if reps:
                        m, col, lab = REPRESENTATIVE
                        ax.scatter(F[reps, j], F[reps, i], marker=m, s=34, facecolor="none", edgecolor=col,
                                   lw=1.2, zorder=4, label=lab if (i, j) == (1, 0) else None)
                    for key, row in marks.items():
                        m, col, lab = MARKS[key]
                        ax.scatter(F[row, j], F[row, i], marker=m, s=90 if m == "*" else 45, color=col,
                                   edgecolor="k", lw=0.5, zorder=5, label=lab if (i, j) == (1, 0) else None)
                    if j == 0:
                        ax.set_ylabel(metric_label(names[i], senses[i]), fontsize=8)
                if i == k - 1:
                    ax.set_xlabel(metric_label(names[j], senses[j]), fontsize=8)
                ax.tick_params(labelsize=7)
        if not len(F):
            fig.text(0.5, 0.5, "no feasible design: the front is empty", ha="center", va="center", fontsize=11)
        elif k > 1:
            handles, labels = axes[1, 0].get_legend_handles_labels()
            fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(0.98, 0.94), fontsize=8)
        fig.suptitle(f"Pareto front: {len(F)} feasible non-dominated designs (arrows: better direction)",
                     fontsize=10)
        fig.tight_layout()
        return fig


def pareto_parallel(front, names: list, senses: list, selected: dict | None = None, variables=DEFAULT_VARIABLES):
    """Parallel coordinates of the front: the design variables, then the objectives, each axis scaled to
    the front's range (its least and greatest values written at its ends)."""
    cols = [*variables, *names]
    labels = [VARIABLE_LABELS.get(c, c) for c in variables] + [metric_label(n, s) for n, s in zip(names, senses)]
    marks = _selected_rows(selected)
    reps = _representative_rows(selected, len(front))
    with plt.rc_context({**STYLE, "axes.grid": False}):
        fig, ax = plt.subplots(figsize=(1.6 * len(cols) + 2.0, 4.8))
        V = front[cols].to_numpy(dtype=float) if len(front) else np.zeros((0, len(cols)))
        lo, hi = (V.min(axis=0), V.max(axis=0)) if len(V) else (np.zeros(len(cols)), np.ones(len(cols)))
        Z = (V - lo) / np.where(hi > lo, hi - lo, 1.0)
        x = np.arange(len(cols))
        for z in Z:
            ax.plot(x, z, color=COLOURS["fs"], alpha=0.25, lw=0.8)
        for n_rep, row in enumerate(reps):
            m, col, lab = REPRESENTATIVE
            ax.plot(x, Z[row], color=col, lw=1.3, marker=m, ms=3.5, mfc="none", alpha=0.9, zorder=4,
                    label=lab if n_rep == 0 else None)
        for key, row in marks.items():
            m, col, lab = MARKS[key]
            ax.plot(x, Z[row], color=col, lw=2.2, marker=m, ms=8 if m == "*" else 5, label=lab, zorder=5)
        for xi, a, b in zip(x, lo, hi):
            ax.axvline(xi, color="0.4", lw=0.8)
            ax.text(xi, -0.06, f"{a:.4g}", ha="center", va="top", fontsize=7.5)
            ax.text(xi, 1.06, f"{b:.4g}", ha="center", va="bottom", fontsize=7.5)
        ax.set_xticks(x)
        ax.set_xticklabels(labels, fontsize=8, rotation=15)
        ax.set_yticks([])
        ax.set_ylim(-0.15, 1.15)
        ax.spines["left"].set_visible(False)
        if not len(V):
            ax.text(0.5, 0.5, "no feasible design: the front is empty", transform=ax.transAxes, ha="center")
        if marks or reps:
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=8)
        ax.set_title(f"Pareto front in parallel coordinates ({len(V)} designs; each axis from the front's least "
                     "to its greatest value)", fontsize=10)
        fig.tight_layout()
        return fig


def write_optimise_figures(front, names: list, senses: list, selected: dict | None, out,
                           variables=DEFAULT_VARIABLES) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [_save(pareto_scatter(front, names, senses, selected), out / OPTIMISE_FIGURES[0]),
            _save(pareto_parallel(front, names, senses, selected, variables), out / OPTIMISE_FIGURES[1])]


def show(fig, path) -> Path:
    """Save a figure (closing it) for a notebook or script; inside a Jupyter kernel also display it."""
    path = _save(fig, Path(path))
    try:
        from IPython import get_ipython
        from IPython.display import Image, display
    except ImportError:
        return path
    if get_ipython() is not None:
        display(Image(filename=str(path)))
    return path


# ------------------------------------------------------------------------------ tolerances
TOLERANCE_FIGURES = ("tolerance_histograms.png", "backlash_band.png", "tornado.png")


def tolerance_histograms(samples, summary: dict, metrics=TOLERANCE_SUMMARY):
    """Monte Carlo histogram of each summary metric, with the nominal value and the first-order normal
    (mean nominal, sd_linear) over it; the margin's panel marks the interference threshold (0), the least
    gap's the overlap threshold."""
    ok = samples[samples["valid"].astype(bool)]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(metrics), figsize=(3.2 * len(metrics), 3.4))
        for ax, name in zip(np.atleast_1d(axes), metrics):
            v = ok[name].to_numpy(dtype=float)
            v = v[np.isfinite(v)]
            st, nominal = summary["metrics"].get(name, {}), summary["nominal"].get(name)
            if v.size:
                ax.hist(v, bins=40, density=True, color="#95a5a6", alpha=0.8, label="Monte Carlo")
            sd = st.get("sd_linear")
            if sd and nominal is not None and math.isfinite(sd) and sd > 0:
                x = np.linspace(nominal - 4 * sd, nominal + 4 * sd, 200)
                ax.plot(x, np.exp(-0.5 * ((x - nominal) / sd) ** 2) / (sd * math.sqrt(2 * math.pi)), color="#2c3e50",
                        lw=1.2, label=f"first order, σ = {sd:.3g}")
            if nominal is not None:
                ax.axvline(nominal, color="#c0392b", lw=1.2, label=f"nominal {nominal:.3g}")
            kind, what = {"interference_margin_um": ("interference", "margin"),
                          "least_gap_um": ("overlap", "least gap")}.get(name, (None, None))
            if kind and f"{kind}_threshold_um" in summary:       # MODEL.md §11: margin < 0, least gap < -max dev
                thr = summary[f"{kind}_threshold_um"]
                ax.axvline(thr, color="k", ls=":", lw=1.0,
                           label=f"{kind} ({what} < {thr:.3g}): P = {summary[f'{kind}_probability']:.1%}")
            if "sd" in st:
                ax.set_title(f"σ_MC {st['sd']:.3g}, p5 {st['p5']:.3g}, p95 {st['p95']:.3g}", fontsize=8.5)
            ax.set_xlabel(metric_label(name))
            ax.legend(fontsize=6.5)
        fig.suptitle(f"{summary['valid_samples']} of {summary['samples']} samples, CS fixed ({summary['cs']['source']})",
                     fontsize=10)
        fig.tight_layout()
        return fig


def backlash_band_figure(band):
    """The backlash of each tooth pair: nominal, and the 5-95 % band of the samples with their median."""
    with plt.rc_context(STYLE):
        fig, ax = plt.subplots(figsize=(6.8, 4.2))
        ax.fill_between(band["phi_deg"], band["p5_um"], band["p95_um"], color="#3498db", alpha=0.25,
                        label="5 … 95 % of the samples")
        ax.plot(band["phi_deg"], band["p50_um"], "--", color="#2980b9", lw=1.0, label="median")
        ax.plot(band["phi_deg"], band["nominal_um"], "o-", ms=3, color="#c0392b", lw=1.0, label="nominal")
        ax.axhline(0.0, color="k", lw=0.6)
        ax.set_xlabel("pose of tooth pair φ_j [deg]")
        ax.set_ylabel("backlash [µm]  (< 0: interference)")
        ax.set_title("Backlash per tooth pair under the tolerances")
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig


def tornado(summary: dict, metrics=TORNADO_METRICS):
    """Each toleranced key's first-order share of each metric's spread: |dm/dp_i| sigma_i, largest on top."""
    model = summary["model"]
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(metrics), figsize=(4.3 * len(metrics), 0.45 * len(model) + 1.8))
        for ax, name in zip(np.atleast_1d(axes), metrics):
            rows = first_order_shares(summary, name)
            y = np.arange(len(rows))
            ax.barh(y, [r[0] * (1 if r[1] >= 0 else -1) for r in rows],
                    color=["#27ae60" if r[1] >= 0 else "#c0392b" for r in rows])
            ax.set_yticks(y, [r[3] for r in rows], fontsize=8)
            ax.axvline(0.0, color="k", lw=0.6)
            ax.set_xlabel(f"(∂m/∂p) σ_p  [{display_unit(name)}]")
            sd = summary["metrics"].get(name, {}).get("sd_linear")
            ax.set_title(f"{metric_label(name)}: σ_lin {sd:.3g}" if sd is not None else metric_label(name), fontsize=9)
        fig.suptitle("First-order sensitivities (green: the metric rises with the key)", fontsize=10)
        fig.tight_layout()
        return fig


def write_tolerance_figures(samples, band, summary: dict, out) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [_save(tolerance_histograms(samples, summary), out / TOLERANCE_FIGURES[0]),
            _save(backlash_band_figure(band), out / TOLERANCE_FIGURES[1]),
            _save(tornado(summary), out / TOLERANCE_FIGURES[2])]


FACE_FIGURES = ("face_metrics.png", "face_backlash.png", "face_tooth_pair.png")
# the face's metrics along z, each in its own panel (MODEL.md §12)
FACE_ALONG = ("interference_margin_um", "least_gap_um", "backlash_working_mean_um")


def face_metrics(res):
    """The margin, the least gap and the working backlash of each section along the face (z from the design
    section, + toward the open end), against the face's one fixed CS; the worst section of each marked."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(1, len(FACE_ALONG), figsize=(11.0, 3.8), sharex=True)
        worst = res.worst()
        for ax, name in zip(axes, FACE_ALONG):
            v = res.metrics[name]
            ax.plot(res.z, v, "o-", color=COLOURS["given"], lw=1.2, ms=4)
            value, z, _ = worst[name]
            ax.plot([z], [value], "v", ms=9, color="k", label=f"worst {value:+.2f} µm at z = {z:g} mm")
            ax.axhline(0.0, color="k", lw=0.6)
            ax.axvline(0.0, color=COLOURS["band"], lw=0.7, ls=":")
            ax.set_xlabel("z from the design section [mm]  (+: open end)")
            ax.set_title(metric_label(name))
            ax.legend(fontsize=8)
        fig.suptitle(f"Along the face, against the {res.source} CS of the design section" if res.source == "fitted"
                     else "Along the face, against the given CS")
        fig.tight_layout()
        return fig


def face_backlash(res):
    """The backlash of each tooth pair (pose phi_j) at each section (z) as a heatmap; pairs not engaged blank."""
    with plt.rc_context({**STYLE, "axes.grid": False}):
        fig, ax = plt.subplots(figsize=(7.4, 4.2))
        B = np.array([np.where(a.backlash["given"].pairs.engaged, a.backlash["given"].pairs.backlash * 1e3, np.nan)
                      for a in res.analyses])
        phi = np.degrees(res.analyses[0].backlash["given"].pairs.phi)
        z = np.asarray(res.z)

        def edges(c):                      # cell edges halfway between the centres c
            c = np.asarray(c, dtype=float)
            mid = 0.5 * (c[1:] + c[:-1])
            return np.r_[c[0] - (mid[0] - c[0]), mid, c[-1] + (c[-1] - mid[-1])]
        lo, hi = np.nanmin(B), np.nanmax(B)
        norm = matplotlib.colors.TwoSlopeNorm(0.0, lo, hi) if lo < 0.0 < hi else None   # overlap: red
        im = ax.pcolormesh(edges(phi), edges(z), B, cmap="RdYlBu_r" if norm is None else "RdBu_r", norm=norm,
                           shading="flat")
        fig.colorbar(im, ax=ax, label="backlash [µm]  (< 0: overlap)")
        ax.set_xlabel("pose of tooth pair φ_j [deg]")
        ax.set_ylabel("z from the design section [mm]")
        ax.set_title("Backlash per tooth pair and section")
        fig.tight_layout()
        return fig


def write_face_figures(res, out, phi_deg: float = 0.0) -> list[Path]:
    """The face's figures in out: along the face, the backlash heatmap, the tooth pair at the section of
    least margin."""
    out = Path(out)
    k = res.worst_index()
    fig = tooth_pair(res.analyses[k], phi_deg)
    fig.axes[0].set_title(f"Tooth pair at the section of least margin, z = {res.z[k]:g} mm (S2)")
    return [_save(face_metrics(res), out / FACE_FIGURES[0]), _save(face_backlash(res), out / FACE_FIGURES[1]),
            _save(fig, out / FACE_FIGURES[2])]
