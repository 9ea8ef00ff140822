"""The parts of the optimise page (`io.report`) that keep it light however large the front, and its front
diagnostics (MODEL.md §8) as figures.

- `spread_rows`: the front rows a heavy part of the page carries (the per-design curves, the parallel
  coordinates' lines): every row up to a cap; past it, the marked designs and, for each objective, the
  designs at evenly spaced ranks of it (its least and its largest included), as many as the cap holds.
- `diagnostics_figures`: the Spearman matrix as an annotated heatmap (diverging, -1 to 1) and each
  variable's shares at its bounds as bars; `diagnostics_html`: the summary and the warnings as text.
"""
from __future__ import annotations

import html

import numpy as np

from ..metrics import axis_label as label

CURVES_CAP = 400               # designs whose backlash and gap curves the page carries
LINES_CAP = 1000               # lines of the parallel coordinates (WebGL: 2,000 take ~5 s without a GPU, 1,000 ~3-4)


def spread_rows(F: np.ndarray, keep, cap: int) -> np.ndarray:
    """Sorted rows of F (n, k): all of them where n <= cap; else the rows keep (the first cap of them) and,
    for each objective, the rows at m evenly spaced ranks of it, m as large as fits in cap."""
    F = np.asarray(F, dtype=float).reshape(len(F), -1)
    n = len(F)
    if n <= cap:
        return np.arange(n)
    keep = np.asarray(list(dict.fromkeys(int(i) for i in keep))[:cap], dtype=int)
    order = np.argsort(F, axis=0, kind="stable")

    def rows(m: int) -> np.ndarray:
        pos = np.round(np.linspace(0, n - 1, m)).astype(int)
        return np.unique(np.concatenate([keep, order[pos].ravel()]))

    lo, hi = 2, n                          # bisection: the count grows with m (by steps, not strictly)
    if len(rows(lo)) > cap:
        return np.unique(keep)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        lo, hi = (mid, hi) if len(rows(mid)) <= cap else (lo, mid)
    return rows(lo)


def diagnostics_figures(d: dict, names: list[str], senses: dict) -> dict:
    """{"diag-spearman": heatmap, "diag-bounds": bars} of run.json's front_diagnostics (as plotly JSON
    through the page's `figure`), the heatmap left out where no correlation is defined."""
    import plotly.graph_objects as go

    figures = {}
    rho = [[d["spearman"].get(a, {}).get(b) for b in names] for a in names]
    if any(v is not None for row in rho for v in row):
        labels = [label(n, senses.get(n)) for n in names]
        text = [["undefined" if v is None else f"{v:.3f}" for v in row] for row in rho]
        hm = go.Figure(go.Heatmap(z=rho, x=labels, y=labels, zmin=-1.0, zmax=1.0, zmid=0.0, colorscale="RdBu",
                                  reversescale=True, text=text, texttemplate="%{text}", textfont=dict(size=13),
                                  colorbar=dict(title=dict(text="ρ")), hoverongaps=False,
                                  hovertemplate="%{y}<br>%{x}<br>Spearman ρ = %{z:.4f}<extra></extra>"))
        hm.update_yaxes(autorange="reversed", automargin=True)
        hm.update_xaxes(automargin=True, tickangle=-30)
        hm.update_layout(height=max(320, 90 * len(names) + 160), margin=dict(l=70, r=20, t=50, b=60),
                         title_text=f"Spearman rank correlations on the front ({d.get('designs', '?')} designs)")
        figures["diag-spearman"] = hm
    shares = d.get("at_bounds") or {}
    if shares:
        variables = list(shares)
        bars = go.Figure()
        for side, colour in (("lower", "#1f77b4"), ("upper", "#ff7f0e")):
            y = [None if shares[v][side] is None else 100.0 * shares[v][side] for v in variables]
            bars.add_trace(go.Bar(x=[label(v) for v in variables], y=y, name=f"at the {side} bound",
                                  marker_color=colour, text=[None if v is None else f"{v:.0f} %" for v in y],
                                  textposition="outside",
                                  hovertemplate="%{x}: %{y:.1f} % of the front at the " + side + " bound<extra></extra>"))
        limit = 100.0 * (d.get("thresholds") or {}).get("bound_share", 0.25)
        bars.add_hline(y=limit, line=dict(color="#c0392b", dash="dot", width=1.5),
                       annotation_text=f"warned above {limit:.0f} %", annotation_position="top right")
        band = 100.0 * (d.get("thresholds") or {}).get("bound_band_of_width", 0.02)
        bars.update_yaxes(title_text=f"share of the front within {band:g} % of the box width [%]", range=[0, 110],
                          automargin=True)
        bars.update_layout(height=max(320, 90 * len(names) + 160), barmode="group", margin=dict(l=70, r=20, t=50, b=60),
                           title_text="Front designs at a bound of the box", legend=dict(x=0.01, y=0.99))
        figures["diag-bounds"] = bars
    return figures


def diagnostics_html(d: dict | None, why_missing: str | None = None) -> str:
    """The summary line and the warnings of the front diagnostics, as HTML (escaped)."""
    if not d:
        return f"<p id='diag-summary'>Front diagnostics: {html.escape(why_missing or 'not available')}.</p>"
    out = f"<p id='diag-summary'>{html.escape(d.get('summary') or '')}</p>"
    warnings = d.get("warnings") or []
    if not warnings:
        return out + "<p id='diag-trade'>No warning: no two objectives beyond |ρ| 0.95, no variable held at a bound.</p>"
    return out + "<ul id='diag-warnings'>" + "".join(f"<li>{html.escape(w)}</li>" for w in warnings) + "</ul>"
