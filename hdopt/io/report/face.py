"""The analyse page's face figures (MODEL.md §12; a folder with sections.csv, sections_backlash.csv and the
`face` block of summary.json): the margin, least gap and working backlash along the face, the backlash per
pair per section as a heatmap diverging at 0, and the worst sections as facts (`face_part`).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from .frame import axis, figure_json

ALONG = (("interference_margin_um", "interference margin", "#d62728"), ("least_gap_um", "least gap", "#1f77b4"),
         ("backlash_working_mean_um", "working backlash mean", "#2ca02c"))
WORST = (("interference_margin_um", "margin"), ("least_gap_um", "least gap"),
         ("backlash_working_mean_um", "working backlash mean"))


def _along(sections: pd.DataFrame, face: dict) -> dict:
    """The margin, least gap and working backlash of each section against its z, the worst margin marked."""
    import plotly.graph_objects as go

    fig = go.Figure()
    z = sections["z_mm"]
    for name, label, colour in ALONG:
        fig.add_trace(go.Scatter(x=z, y=sections[name], mode="lines+markers", name=label, line=dict(color=colour),
                                 hovertemplate=f"z %{{x:g}} mm<br>{label} %{{y:.3f}} µm<extra></extra>"))
    worst = face.get("interference_margin_um@face") or {}
    if worst.get("value") is not None:
        fig.add_trace(go.Scatter(x=[worst["z_mm"]], y=[worst["value"]], mode="markers", name="worst section (margin)",
                                 marker=dict(size=14, symbol="x", color="#d62728"),
                                 hovertemplate="worst margin %{y:.3f} µm at z %{x:g} mm<extra></extra>"))
    fig.add_hline(y=0.0, line=dict(color="#888", width=1, dash="dot"))
    axis(fig, "section z from the design section [mm] (+ toward the open end)")
    axis(fig, "[µm]", which="y")
    fig.update_layout(height=400, margin=dict(l=70, r=20, t=40, b=50), legend=dict(x=0.01, y=0.99),
                      title_text="Along the face: margin, least gap and working backlash of each section")
    return figure_json(fig)


def _heatmap(pairs: pd.DataFrame) -> dict:
    """The backlash of each tooth pair (x: its angle) at each section (y: z), not engaged blank, colours
    diverging at 0 (red: overlap)."""
    import plotly.graph_objects as go

    b = pairs.assign(backlash_um=pairs["backlash_um"].where(pairs["engaged"].astype(bool)))
    grid = b.pivot_table(index="z_mm", columns="phi_deg", values="backlash_um", aggfunc="first", dropna=False)
    values = grid.to_numpy(dtype=float)
    top = float(np.nanmax(np.abs(values))) if np.isfinite(values).any() else 1.0
    fig = go.Figure(go.Heatmap(x=grid.columns.to_numpy(dtype=float), y=grid.index.to_numpy(dtype=float), z=values,
                               colorscale="RdBu", zmid=0.0, zmin=-top, zmax=top,
                               colorbar=dict(title=dict(text="backlash [µm]")),
                               hovertemplate="pair at φ %{x:.2f}°<br>section z %{y:g} mm<br>backlash %{z:.3f} µm"
                                             "<extra></extra>"))
    axis(fig, "tooth pair position φ [deg]")
    axis(fig, "section z [mm]", which="y")
    fig.update_layout(height=400, margin=dict(l=70, r=20, t=40, b=50),
                      title_text="Backlash per tooth pair and section (red: overlap)")
    return figure_json(fig)


def _facts(face: dict) -> list:
    """The face's facts: its sections, and the worst section of the margin, the least gap and the working
    backlash with its value."""
    facts = [("face", f"{len(face.get('sections', []))} sections over {face.get('width_mm'):g} mm, diaphragm "
                      f"{face.get('diaphragm_distance_mm')} mm, taper {face.get('taper_um_per_mm'):g} µm/mm, "
                      f"CS held: {face.get('cs')}")]
    for name, label in WORST:
        w = face.get(f"{name}@face") or {}
        v = w.get("value")
        text = f"{v:.4f} µm at z = {w.get('z_mm'):g} mm" if isinstance(v, float) and math.isfinite(v) else "—"
        facts.append((f"face: worst section of the {label}", text))
    return facts


def face_part(folder: Path, summary: dict) -> tuple[dict, list, dict] | None:
    """The face's figures {id: figure}, facts and data (the sections' metrics, the worst sections) of an
    analyse folder; None without a face (no `face` block, sections.csv or sections_backlash.csv)."""
    face = summary.get("face")
    if not isinstance(face, dict) or not (folder / "sections.csv").exists() \
            or not (folder / "sections_backlash.csv").exists():
        return None
    sections = pd.read_csv(folder / "sections.csv")
    pairs = pd.read_csv(folder / "sections_backlash.csv")
    figures = {"face-metrics": _along(sections, face), "face-backlash": _heatmap(pairs)}
    data = {"z_mm": sections["z_mm"].tolist(), **{name: sections[name].tolist() for name, _, _ in ALONG},
            "worst": {name: face.get(f"{name}@face") for name, _ in WORST}}
    return figures, _facts(face), data
