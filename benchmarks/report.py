"""The optimise page of a run folder before and after issue 26's change (curves of at most
`report.optimise.CURVES_CAP` designs, parallel coordinates of at most `LINES_CAP` lines, the 3-D view and the
parallel coordinates drawn as they come near the view): build time, size and, with --browser, the time
headless Chromium takes to draw it.

    python benchmarks/report.py DIR [DIR ...] [--before 89fca5d] [--repeat 2] [--browser]

DIR: a folder `hdopt optimise` wrote (e.g. `hdopt optimise configs/seed_pareto.yaml --out /tmp/run --no-report`,
the default run: 10,000 evaluations). Its run.json, pareto.csv, selected.json and representatives.csv are
copied into two scratch folders; "before" is `hdopt/io/report.py` as it was at --before (read with
`git show`, loaded as a module of hdopt.io beside today's), "after" today's `write_report` as `hdopt report`
calls it, each built --repeat times in turn (the least time counts: the first build of a process pays the
imports and the engine's compilation). Prints, per folder: the front's size, each page's build time and
size, with --browser the seconds from opening it to its first screen drawn and to every plot drawn when
scrolled straight through (the old page draws every plot at once), and the ratios after / before. Targets
(issue 26): the default run's page <= 15 MB, drawn within 15 s, built in <= 1.2 x the time before.
"""
from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
INPUTS = ("run.json", "pareto.csv", "selected.json", "representatives.csv")
BEFORE = "89fca5d"                # the last commit before the change


def report_module_at(rev: str, scratch: Path):
    """hdopt/io/report.py at git revision rev, as module hdopt.io._report_<rev> (its relative imports: today's
    hdopt)."""
    text = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:hdopt/io/report.py"], capture_output=True,
                          text=True, check=True).stdout
    path = scratch / f"report_{rev}.py"
    path.write_text(text, encoding="utf-8")
    spec = importlib.util.spec_from_file_location(f"hdopt.io._report_{rev}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def copy_inputs(src: Path, dst: Path) -> Path:
    dst.mkdir(parents=True)
    for name in INPUTS:
        if (src / name).exists():
            shutil.copy(src / name, dst / name)
    return dst


def build(write, folder: Path) -> tuple[float, float]:
    """(seconds, MB) of one page build."""
    t = time.perf_counter()
    path = write(folder)
    return time.perf_counter() - t, path.stat().st_size / 1e6


def browser_times(path: Path) -> tuple[float, float]:
    """(first screen, every plot) in seconds from opening the page in headless Chromium: the figures drawn at
    once, then each figure the page draws as it comes near the view, scrolled to in turn."""
    sys.path.insert(0, str(REPO / "tests" / "support"))        # the browser tests' Chromium and its flags
    from browser import browser_page

    drawn = """ids => ids.every(id => { const el = document.getElementById(id);
        return el.dataset.drawn === 'yes' || (!('drawn' in el.dataset) && !(window.hdoptData.lazy || []).includes(id)
            && el.querySelectorAll('svg.main-svg *').length + el.querySelectorAll('canvas').length > 20); })"""
    with browser_page() as (page, errors):
        t0 = time.perf_counter()
        page.goto(path.as_uri(), timeout=300_000)
        page.wait_for_function("window.hdoptData !== undefined", timeout=300_000, polling=50)
        figures = page.evaluate("Object.keys(window.hdoptData.figures).filter(id => !id.startsWith('detail-'))")
        lazy = page.evaluate("window.hdoptData.lazy || []")
        eager = [f for f in figures if f not in lazy]
        page.wait_for_function(drawn, arg=eager, timeout=300_000, polling=50)
        first = time.perf_counter() - t0
        for fid in lazy:
            page.locator(f"#{fid}").scroll_into_view_if_needed()
            page.wait_for_function(f"document.getElementById('{fid}').dataset.drawn === 'yes'", timeout=300_000,
                                   polling=50)
        every = time.perf_counter() - t0
        if errors:
            print(f"  page errors: {errors}")
    return first, every


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+", type=Path, help="folders of hdopt optimise")
    ap.add_argument("--before", default=BEFORE, help="git revision of the page before (default %(default)s)")
    ap.add_argument("--browser", action="store_true", help="also time the pages in headless Chromium")
    ap.add_argument("--repeat", type=int, default=2, help="builds of each page, in turn; the least counts (the "
                                                          "first pays the imports and the engine's compilation)")
    args = ap.parse_args()
    from hdopt.io.report import write_report
    from hdopt.optimise.diagnostics import from_run

    with tempfile.TemporaryDirectory() as scratch:
        scratch = Path(scratch)
        old = report_module_at(args.before, scratch)
        for k, src in enumerate(args.folders):
            if not (src / "pareto.csv").exists() or not (src / "run.json").exists():
                sys.exit(f"{src}: not a folder of hdopt optimise (no pareto.csv and run.json)")
            n = sum(1 for _ in open(src / "pareto.csv", encoding="utf-8")) - 1
            a, b = copy_inputs(src, scratch / f"before{k}"), copy_inputs(src, scratch / f"after{k}")
            print(f"{src}: front of {n} designs")
            times = {"before": [], "after": []}
            for _ in range(args.repeat):                    # in turn: the machine's speed drifts
                tb, mb = build(old.write_report, a)
                ta, ma = build(lambda f: write_report(f, diagnose=from_run), b)
                times["before"].append(tb)
                times["after"].append(ta)
            tb, ta = min(times["before"]), min(times["after"])
            each = ", ".join(f"{x:.1f}/{y:.1f}" for x, y in zip(times["before"], times["after"]))
            print(f"  build   before ({args.before}) {tb:6.1f} s  after {ta:6.1f} s  ratio {ta / tb:.2f}  "
                  f"(the least of {args.repeat}; before/after each: {each} s)")
            print(f"  size    before {mb:8.2f} MB after {ma:6.2f} MB ratio {ma / mb:.2f}")
            if args.browser:
                fb, eb = browser_times(a / "report.html")
                fa, ea = browser_times(b / "report.html")
                print(f"  browser before: every plot {eb:5.1f} s;  after: first screen {fa:5.1f} s, every plot "
                      f"{ea:5.1f} s (scrolled through)")


if __name__ == "__main__":
    main()
