"""The study page: one-at-a-time sweeps (study.csv, trends.md): per sweep a grid of panels, each metric against
the swept variable for both CS profiles, and the trend tables of trends.md as HTML (`study_page`); its
HTML body (`study_body`).
"""
from __future__ import annotations

import html
import re
from pathlib import Path

import pandas as pd

from ...metrics import METRIC, PROFILES
from ...metrics import axis_label as label
from .frame import axis, divs, figure_json

STUDY_METRICS = ("backlash_working_mean_um", "backlash_cv", "interference_margin_um", "teeth_in_contact",
                 "root_stress_index", "backlash_mean_um", "backlash_std_um", "conjugate_length_mm", "blank_zone_deg",
                 "least_gap_um")        # the default objectives and constraint (MODEL.md §8) first, then the old four
STUDY_COLUMNS = 4


def _inline(text: str) -> str:
    """One line of trends.md as HTML: escaped, with its line breaks, bold and italics."""
    s = html.escape(text).replace("&lt;br&gt;", "<br>")
    s = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", s)
    return re.sub(r"\*(.+?)\*", r"<em>\1</em>", s)


def _markdown_tables(text: str) -> str:
    """trends.md as HTML: its headings, its pipe tables as tables, other lines as paragraphs."""
    out, rows = [], []

    def flush():
        if rows:
            head, body = rows[0], [r for r in rows[1:] if not set("".join(r)) <= set("-: ")]
            out.append("<table class='trend'><thead><tr>" + "".join(f"<th>{c}</th>" for c in head)
                       + "</tr></thead><tbody>" + "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>"
                                                          for r in body) + "</tbody></table>")
            rows.clear()

    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|"):
            rows.append([_inline(c.strip()) for c in s.strip("|").split("|")])
            continue
        flush()
        if s.startswith("#"):
            level = min(len(s) - len(s.lstrip("#")) + 1, 4)
            out.append(f"<h{level}>{html.escape(s.lstrip('#').strip())}</h{level}>")
        elif s:
            out.append(f"<p>{_inline(s)}</p>")
    flush()
    return "\n".join(out)


def study_page(folder: Path, progress) -> dict:
    """The study page's data from the folder."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    df = pd.read_csv(folder / "study.csv")
    progress("drawing…")
    prof = "fitted"
    figures = {}
    metrics = [n for n in STUDY_METRICS if (f"{prof}_{n}" if METRIC[n].per_profile else n) in df]
    for sweep in dict.fromkeys(df["sweep"]):
        s = df[(df["sweep"] == sweep) & df["valid"].astype(bool)].sort_values(sweep)
        rows = max(1, -(-len(metrics) // STUDY_COLUMNS))
        fig = make_subplots(rows=rows, cols=STUDY_COLUMNS, subplot_titles=[label(n) for n in metrics],
                            horizontal_spacing=0.07, vertical_spacing=0.3 / rows)
        for i, n in enumerate(metrics):
            names = [f"{p}_{n}" for p in PROFILES] if METRIC[n].per_profile else [n]
            for col, colour in zip(names, ("#d62728", "#1f77b4")):
                fig.add_trace(go.Scatter(x=s[sweep], y=s[col], mode="lines+markers", name=col.split("_")[0]
                                         if METRIC[n].per_profile else "", line=dict(color=colour),
                                         legendgroup=col.split("_")[0], showlegend=i == 0 and METRIC[n].per_profile,
                                         hovertemplate=f"{label(sweep)} %{{x:.4g}}<br>{label(col)} %{{y:.4g}}<extra></extra>"),
                              row=i // STUDY_COLUMNS + 1, col=i % STUDY_COLUMNS + 1)
            axis(fig, label(sweep), row=i // STUDY_COLUMNS + 1, col=i % STUDY_COLUMNS + 1)
        fig.update_layout(height=300 * rows + 80, margin=dict(l=60, r=20, t=80, b=50), title_text=f"Sweep of {label(sweep)}",
                          legend=dict(orientation="h", y=1.08, x=1.0, xanchor="right"))
        figures[f"sweep-{sweep}"] = figure_json(fig)
    trends = (folder / "trends.md").read_text(encoding="utf-8") if (folder / "trends.md").exists() else ""
    facts = [("designs", len(df)), ("valid", int(df["valid"].astype(bool).sum())),
             ("sweeps", ", ".join(dict.fromkeys(df["sweep"])))]
    return {"kind": "study", "title": f"hdopt study — {folder.name}", "facts": facts, "figures": figures,
            "trends_html": _markdown_tables(trends), "study": {c: df[c].tolist() for c in df.columns}}


def study_body(p: dict) -> str:
    """The study page's HTML body: a figure a sweep, then the trend tables."""
    return divs(p, [k for k in p["figures"]]) + "<h2>Trend tables</h2>" + p["trends_html"]
