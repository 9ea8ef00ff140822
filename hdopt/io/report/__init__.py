"""`hdopt report DIR`: one self-contained HTML page of a results folder (OUTPUTS.md), interactive figures.

    path = write_report(folder, progress=print)

The folder's kind follows from what it holds: pareto.csv and run.json (`hdopt optimise`), summary.json
(`hdopt analyse`), study.csv (`hdopt study`), tolerance.json and samples.parquet (`hdopt tolerance`). The
page is plotly figures built here (plotly.js inside the file: it opens from disk with no network) and the
data they show, embedded as one JSON block (`<script id="hdopt-data">`); a little script draws them and,
for a front, shows the design a click points at. Only Parquet, CSV and JSON are read: a folder received from someone else is never unpickled.
For a front, each design's backlash per tooth pair and gap over the path come from the batched engine,
which analyses the front designs again (the run's config, from run.json): all of them up to
`optimise.CURVES_CAP`, past it the marked designs and an even spread (`optimise.spread_rows`); a
click on another design says how to get its curves (`hdopt analyse` with its values). The front
diagnostics (MODEL.md §8) are run.json's, or, for a run.json from before them, computed by the `diagnose`
the caller passes (the CLI: `optimise.diagnostics.from_run`, a layer above this one).

The package holds one module a page kind (`optimise`, `analyse`, `study`, `tolerance`: each a
`<kind>_page(folder, progress)` that reads the folder into the page's data and a `<kind>_body(page)` that
gives its HTML body), the shared frame they all import (`frame`: the HTML skeleton, the JSON data block,
the figure helpers, the folder's kind) and, here, the registry of the pages (`PAGES`) and `write_report`.
"""
from __future__ import annotations

from pathlib import Path

from .analyse import analyse_body, analyse_page
from .frame import KINDS, REPORT, folder_kind, render, report_kind
from .optimise import optimise_body, optimise_page
from .study import study_body, study_page
from .tolerance import tolerance_body, tolerance_page

__all__ = ["KINDS", "PAGES", "REPORT", "folder_kind", "report_kind", "write_report"]

PAGES = {                               # kind: (its page's data from the folder, its HTML body from the data)
    "optimise": (optimise_page, optimise_body),
    "analyse": (analyse_page, analyse_body),
    "study": (study_page, study_body),
    "tolerance": (tolerance_page, tolerance_body),
}


def write_report(folder: str | Path, progress=lambda message: None, diagnose=None) -> Path:
    """Write folder/report.html for the folder of `hdopt optimise`, `analyse`, `study` or `tolerance`;
    ConfigError for a folder that holds none of them. diagnose(run, front): the front diagnostics of an
    optimise folder whose run.json has none (`optimise.diagnostics.from_run`; None: the page says so)."""
    from ..results import atomic_write

    folder = Path(folder)
    kind = report_kind(folder)
    progress(f"reading the {kind} folder…")
    make, body = PAGES[kind]
    page = make(folder, progress, diagnose) if kind == "optimise" else make(folder, progress)
    progress("writing report.html…")
    text = render(page, body(page))
    path = folder / REPORT
    atomic_write(path, lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return path
