"""The analyse page: one design (summary.json, fs_profile.csv, conjugate.csv, cs_conjugate.csv, backlash.csv,
gap_curve.csv): the tooth pair at the figure's pose, the contact map, the backlash per tooth pair and the
gap over the path of both CS profiles, and the headline metrics as facts (`analyse_page`); with a face (MODEL.md
§12), also the face's figures and worst sections (`face.face_part`); its HTML body (`analyse_body`).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ...metrics import PROFILES
from .face import face_part
from .frame import axis, divs, figure_json, read_json, titled


def _tooth_pair(cfg, d, summary: dict, fs: pd.DataFrame, csc: pd.DataFrame) -> dict:
    """The tooth pair at the figure's pose: the FS flanks moved into S2, the CS flanks (conjugate, and the
    double-arc fitted and given ones as meshed: summary.json's circles, offset already)."""
    import plotly.graph_objects as go

    from ...model.spline import fitted_from_circles
    from ...model.wave import build_wave, to_s2

    wave = build_wave(d)
    phi1 = float(wave.phi1_of_phi(np.radians(cfg.analysis.plot_pose_deg)))
    kin = wave.kinematics(np.array([phi1]))
    tp = go.Figure()
    for side in (1.0, -1.0):
        x2, y2 = to_s2(kin, side * fs["x1"].to_numpy(), fs["y1"].to_numpy())
        tp.add_trace(go.Scatter(x=x2, y=y2, mode="lines", line=dict(color="#1f77b4"), name="flexspline",
                                legendgroup="fs", showlegend=side > 0, hoverinfo="skip"))
        tp.add_trace(go.Scatter(x=side * csc["x2"].to_numpy(), y=csc["y2"].to_numpy(), mode="lines",
                                line=dict(color="#d62728"), name="conjugate CS", legendgroup="cc", showlegend=side > 0,
                                hoverinfo="skip"))
    for key, name, colour, dash in (("fitted_cs", "fitted CS", "#2ca02c", "dash"),
                                    ("given_cs", "given CS", "#8e44ad", "dashdot")):
        f = summary.get(key)
        if not f:
            continue
        flank = fitted_from_circles(None, d.band, tuple(f["concave"]["centre"]), f["concave"]["radius"],
                                    tuple(f["convex"]["centre"]), f["convex"]["radius"], (0, 0))
        R = np.linspace(*d.band, 200)
        th = flank.table.theta_at(R)
        for side in (1.0, -1.0):
            tp.add_trace(go.Scatter(x=side * R * np.sin(th), y=R * np.cos(th), mode="lines",
                                    line=dict(color=colour, dash=dash), name=name, legendgroup=key,
                                    showlegend=side > 0, hoverinfo="skip"))
    axis(tp, "x2 [mm]")
    axis(tp, "y2 [mm]", which="y", scaleanchor="x", scaleratio=1)
    tp.update_layout(height=520, margin=dict(l=70, r=20, t=40, b=50), legend=dict(x=0.01, y=0.99),
                     title_text=f"Tooth pair at φ = {cfg.analysis.plot_pose_deg:g}° (zoom with the mouse)")
    return figure_json(tp)


def _contact_map(m: dict, fs: pd.DataFrame, conj: pd.DataFrame) -> dict:
    """The contact map: every contact's flank position against its pose, the zones as bands of u."""
    import plotly.graph_objects as go

    cm = go.Figure()
    for seg, colour in (("convex", "rgba(31,119,180,0.08)"), ("tangent", "rgba(127,127,127,0.10)"),
                        ("concave", "rgba(214,39,40,0.08)")):
        u = fs["u"][fs["segment"] == seg]
        if len(u):
            cm.add_hrect(y0=float(u.min()), y1=float(u.max()), fillcolor=colour, line_width=0,
                         annotation_text=seg, annotation_position="right")
    for branch, name in ((1, "primary contact"), (2, "secondary contact")):
        c = conj[conj["branch"] == branch]
        cm.add_trace(go.Scatter(x=c["phi_deg"], y=c["u"], mode="markers", marker=dict(size=4), name=name,
                                hovertemplate="φ %{x:.3f}°<br>u %{y:.4f} mm<extra></extra>"))
    axis(cm, "pose φ [deg]")
    axis(cm, "flank position u from the tip [mm]", which="y")
    cm.update_layout(height=420, margin=dict(l=70, r=80, t=40, b=50), legend=dict(x=0.01, y=0.99),
                     title_text=f"Contact map: conjugate length {m['conjugate_length_mm']:.4f} mm, "
                                f"blank zone {m['blank_zone_deg']:.2f}°")
    return figure_json(cm)


def _backlash_figure(cfg, bl: pd.DataFrame) -> dict:
    """The backlash per engaged tooth pair, both CS profiles, the working zone shaded."""
    import plotly.graph_objects as go

    bf = go.Figure()
    for prof in PROFILES:
        b = bl[(bl["cs_profile"] == prof) & bl["engaged"].astype(bool)]
        if len(b):
            bf.add_trace(go.Scatter(x=b["phi_deg"], y=b["backlash_um"], mode="lines+markers", name=f"{prof} CS",
                                    hovertemplate="pair j at φ %{x:.2f}°<br>backlash %{y:.3f} µm<extra></extra>"))
    zone = cfg.analysis.working_zone_deg
    bf.add_vrect(x0=0.0, x1=zone, fillcolor="rgba(46,204,113,0.12)", line_width=0,
                 annotation_text=f"working zone (φ ≤ {zone:g}°)", annotation_position="top left")
    return titled(bf, "Backlash per tooth pair", "tooth pair position φ [deg]", "backlash [µm]")


def _gap_figure(m: dict, gc: pd.DataFrame) -> dict:
    """The gap of the right flank over the path, both CS profiles, each one's interference margin marked."""
    import plotly.graph_objects as go

    gf = go.Figure()
    for prof in PROFILES:
        g = gc[gc["cs_profile"] == prof]
        if len(g):
            gf.add_trace(go.Scatter(x=g["phi_deg"], y=g["gap_right_um"], mode="lines", name=f"{prof} CS",
                                    hovertemplate="φ %{x:.2f}°<br>gap %{y:.4f} µm<extra></extra>"))
        mp = m.get(prof)
        if mp and mp.get("interference_at_phi_deg") is not None:
            gf.add_trace(go.Scatter(x=[mp["interference_at_phi_deg"]], y=[mp["interference_margin_um"]],
                                    mode="markers", marker=dict(size=11, symbol="x"), name=f"{prof} margin",
                                    hovertemplate="margin %{y:.4f} µm at φ %{x:.2f}°<extra></extra>"))
    return titled(gf, "Gap over the path (the margin marked)", "pose φ [deg]", "gap of the right flank [µm]")


def _facts(summary: dict) -> list:
    """The facts table: the design, the contact's lengths, the teeth in contact and root stress index, and per
    CS profile its backlash and margin."""
    m = summary["metrics"]
    facts = [("ρa [mm]", summary["design"]["rho_a"]), ("ρf [mm]", summary["design"]["rho_f"]),
             ("γ [deg]", summary["design"]["gamma_deg"]), ("conjugate length [mm]", m["conjugate_length_mm"]),
             ("secondary length [mm]", m["secondary_length_mm"]), ("blank zone [deg]", m["blank_zone_deg"])]
    if "teeth_in_contact" in m:             # (a summary.json written before these metrics has none)
        root = m["root_stress"]
        facts += [("teeth in contact", m["teeth_in_contact"]),
                  ("root stress index Y_F·Y_S", f"{m['root_stress_index']:.4f} (Y_F {root['Y_F']:.4f}, "
                                                f"Y_S {root['Y_S']:.4f}, T at {root['rule']})")]
    for prof in PROFILES:
        mp = m.get(prof)
        if mp:
            if "backlash_cv" in mp:
                facts += [(f"{prof}: working backlash mean / max [µm], cv",
                           f"{mp['backlash_working_mean_um']:.3f} / {mp['backlash_working_max_um']:.3f}, "
                           f"{mp['backlash_cv']:.4f}")]
            facts += [(f"{prof}: backlash mean / std / max [µm]",
                       " / ".join(f"{mp[k]:.3f}" for k in ("backlash_mean_um", "backlash_std_um", "backlash_max_um"))),
                      (f"{prof}: margin [µm] at φ [deg]",
                       f"{mp['interference_margin_um']:.4f} at {mp['interference_at_phi_deg']:.2f}")]
    return facts


def analyse_page(folder: Path, progress) -> dict:
    """The analyse page's data from the folder."""
    from ...config import load_config

    summary = read_json(folder / "summary.json")
    cfg = load_config(summary["config"])
    d = cfg.design()
    fs = pd.read_csv(folder / "fs_profile.csv")
    conj = pd.read_csv(folder / "conjugate.csv")
    csc = pd.read_csv(folder / "cs_conjugate.csv")
    bl = pd.read_csv(folder / "backlash.csv")
    gc = pd.read_csv(folder / "gap_curve.csv") if (folder / "gap_curve.csv").exists() else None
    progress("drawing…")
    m = summary["metrics"]
    figures = {"tooth-pair": _tooth_pair(cfg, d, summary, fs, csc), "contact-map": _contact_map(m, fs, conj),
               "backlash": _backlash_figure(cfg, bl)}
    if gc is not None:
        figures["gap"] = _gap_figure(m, gc)
    page = {"kind": "analyse", "title": f"hdopt analyse — {folder.name}", "facts": _facts(summary), "figures": figures,
            "summary": summary["metrics"],
            "backlash": {c: bl[c].tolist() for c in ("cs_profile", "j", "phi_deg", "backlash_um", "engaged")}}
    face = face_part(folder, summary)
    if face is not None:                    # a face's sections (MODEL.md §12): their figures, the worst named
        figures.update(face[0])
        page["facts"] += face[1]
        page["face"] = face[2]
    return page


def analyse_body(p: dict) -> str:
    """The analyse page's HTML body: its four figures (and a face's two)."""
    return divs(p, ["tooth-pair", "contact-map", "backlash", "gap", "face-metrics", "face-backlash"])
