"""The `hdopt` command line (typer + rich). Exit codes as OUTPUTS.md: 0 ok, 2 bad input, 1 other failure."""
from __future__ import annotations

import functools
import math
import os
import sys
from pathlib import Path
from typing import List, Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from .errors import ConfigError, HdoptError, InvalidDesign

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Meshing analysis and optimisation of double-circular-arc harmonic drives.")
out_console = Console()
err_console = Console(stderr=True, highlight=False, soft_wrap=True)


@app.callback()
def _root() -> None:
    """hdopt: meshing analysis and optimisation of double-circular-arc harmonic drives."""


def _fail(code: int, message: str) -> None:
    # the message quotes the user's values: '[/x]' in one must print as it is, not break rich's markup
    err_console.print(f"[bold red]error:[/] {escape(message)}", markup=True)
    raise typer.Exit(code)


def guarded(fn):
    """Turn hdopt's errors into one line on stderr and the exit codes of OUTPUTS.md."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except typer.Exit:
            raise
        except ConfigError as exc:
            _fail(2, f"config: {exc}")
        except InvalidDesign as exc:
            _fail(2, f"{exc} (check flexspline.rho_a, rho_f, gamma_deg and the basic dimensions)")
        except HdoptError as exc:
            _fail(1, str(exc))
        except KeyboardInterrupt:
            _fail(130, "interrupted")
        except Exception as exc:  # noqa: BLE001 - the last line of defence: no traceback for users
            if os.environ.get("HDOPT_DEBUG"):
                raise
            _fail(1, f"{type(exc).__name__}: {exc} (set HDOPT_DEBUG=1 for the traceback)")

    return wrapper


def prepare_out(out: Path, option: str = "--out") -> Path:
    """Create the output folder and prove it is writable, or raise ConfigError naming the option."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".hdopt-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(option, str(out), f"cannot write the output folder ({exc.strerror})") from None
    return out


def _fmt(v, digits=4):
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return f"{v:.{digits}f}" if isinstance(v, float) else str(v)


def headline_table(metrics: dict) -> Table:
    t = Table(title="hdopt analyse — headline metrics", title_justify="left")
    t.add_column("metric")
    t.add_column("value", justify="right")
    add = t.add_row
    t.add_row = lambda label, value: add(escape(label), escape(value))  # labels carry [units]
    seg = metrics["conjugate_length_by_segment_mm"]
    t.add_row("conjugate length [mm]", _fmt(metrics["conjugate_length_mm"]))
    t.add_row("  convex / tangent / concave [mm]", " / ".join(_fmt(seg[k]) for k in ("convex", "tangent", "concave")))
    t.add_row("secondary length [mm]", _fmt(metrics["secondary_length_mm"]))
    t.add_row("double-contact length [mm]", _fmt(metrics["double_contact_length_mm"]))
    t.add_row("blank zone [deg]", _fmt(metrics["blank_zone_deg"], 3))
    t.add_row("contact poses [deg]", _fmt(metrics["contact_poses_deg"], 3))
    t.add_row("teeth in contact (both waves)", _fmt(metrics["teeth_in_contact"], 2))
    r = metrics["root_stress"]
    t.add_row("root stress index Y_F·Y_S", f"{_fmt(metrics['root_stress_index'])} at {r['rule']}")
    t.add_row("  Y_F / Y_S", f"{_fmt(r['Y_F'])} / {_fmt(r['Y_S'])}")
    t.add_row("CS undercut", str(metrics["cs_undercut"]))
    for name in ("conjugate", "fitted", *(("given",) if "given" in metrics else ())):
        m = metrics.get(name)
        if m is None:
            t.add_row(f"{name} CS", "does not exist")
            continue
        t.add_row(f"{name} CS: backlash mean / std / max [µm]",
                  " / ".join(_fmt(m[k], 3) for k in ("backlash_mean_um", "backlash_std_um", "backlash_max_um")))
        t.add_row(f"{name} CS: working backlash mean / max [µm]",
                  " / ".join(_fmt(m[k], 3) for k in ("backlash_working_mean_um", "backlash_working_max_um")))
        t.add_row(f"{name} CS: backlash cv (std / mean)", _fmt(m["backlash_cv"], 4))
        t.add_row(f"{name} CS: margin beyond the contact [µm] at φ [deg]",
                  f"{_fmt(m['interference_margin_um'], 3)} at {_fmt(m['interference_at_phi_deg'], 2)}")
        t.add_row(f"{name} CS: least gap [µm] at φ [deg]",
                  f"{_fmt(m['least_gap_um'], 4)} at {_fmt(m['least_gap_at_phi_deg'], 2)}")
    return t


FACE_HEADLINE = ("interference_margin_um", "least_gap_um", "backlash_working_mean_um", "backlash_working_max_um",
                 "backlash_cv", "teeth_in_contact")


def face_table(t: Table, face) -> Table:
    """The headline table with the face's worst sections (MODEL.md §12) added."""
    from .metrics import metric_label

    worst = face.worst()
    cs = "the design section's fitted CS" if face.source == "fitted" else "the given CS"
    t.add_row(f"face: {len(face.z)} sections over {face.face.width:g} mm against {cs}", "worst at z [mm]")
    for name in FACE_HEADLINE:
        value, z, _ = worst[name]
        t.add_row(f"  {metric_label(name)}@face", f"{_fmt(value, 3)} at {z:+g}")
    return t


def _analyse_face(cfg, nominal):
    """The face's sections against the design section's fitted (or the given) CS."""
    from .workflows.face import analyse_face

    return analyse_face(cfg, nominal)


ConfigArg = typer.Argument(..., help="YAML configuration file", show_default=False)
SetOpt = typer.Option(None, "--set", help="override a key, e.g. --set flexspline.rho_a=0.7 (repeatable)")
NoReportOpt = typer.Option(False, "--no-report", help="do not write report.html")


@app.command()
@guarded
def analyse(config: Path = ConfigArg,
            out: Path = typer.Option(..., "--out", help="folder for the result files"),
            set_: Optional[List[str]] = SetOpt) -> None:
    """Analyse one design: contacts, zones, circular spline profiles, backlash; files and figures in OUT."""
    from .config import load_config

    cfg = load_config(config, set_ or [])
    prepare_out(out)
    from .engine.analysis import analyse as run
    from .io.lock import folder_lock
    from .io.plots import write_figures
    from .io.results import write_analysis

    with folder_lock(out, "analyse"), out_console.status("analysing…"):
        a = run(cfg.design(), cfg.numerics())
        face = _analyse_face(cfg, a) if cfg.face is not None else None
        files = write_analysis(a, out, cfg.as_dict(), None if face is None else face.summary())
        files += write_figures(a, out, cfg.analysis.plot_pose_deg)
        if face is not None:
            from .io.face import write_face
            from .io.plots import write_face_figures

            files += write_face(face, out) + write_face_figures(face, out, cfg.analysis.plot_pose_deg)
    out_console.print(headline_table(a.metrics()) if face is None else face_table(headline_table(a.metrics()), face))
    if a.fitted_error is not None:
        out_console.print(f"[yellow]fitted CS does not exist:[/] {a.fitted_error.detail}")
    out_console.print(f"wrote {len(files)} files to {out}")


@app.command()
@guarded
def study(config: Path = ConfigArg,
          out: Path = typer.Option(..., "--out", help="folder for study.csv, trends.md and the figures"),
          set_: Optional[List[str]] = SetOpt,
          no_report: bool = NoReportOpt) -> None:
    """One-at-a-time sweeps of rho_a, rho_f, gamma_deg around a base design; the seed's trend tables."""
    from .config import load_config

    cfg = load_config(config, set_ or [])
    if cfg.flexspline.construction == "centres" and "gamma_deg" in cfg.study.sweeps:
        raise ConfigError("study.sweeps.gamma_deg", cfg.study.sweeps["gamma_deg"],
                          "with construction: centres gamma follows from the centres; sweep rho_a (r1) or rho_f (r2)")
    if not cfg.study.sweeps:
        raise ConfigError("study.sweeps", {}, "name at least one sweep, e.g. study: {sweeps: {rho_a: [0.5, 0.6, 0.7]}}")
    prepare_out(out)
    from .io.lock import folder_lock

    with folder_lock(out, "study"):
        _study(cfg, out, no_report)


def _study(cfg, out: Path, no_report: bool) -> None:
    from rich.progress import Progress

    from .io.plots import write_study_figures
    from .io.results import atomic_write
    from .workflows.study import run_study, study_designs, trends_markdown

    base = cfg.study_base()
    n = len(study_designs(base, cfg.study.sweeps))
    with Progress(console=out_console, transient=True) as bar:
        task = bar.add_task("designs", total=n)
        df = run_study(cfg.design(), cfg.numerics(), base, cfg.study.sweeps, progress=lambda: bar.advance(task),
                       face=cfg.face_geometry(), cs_profile=cfg.analysis.cs_profile)
    atomic_write(out / "study.csv", lambda tmp: df.to_csv(tmp, index=False, float_format="%.12g"))
    text = trends_markdown(df, cfg.analysis.cs_profile)
    atomic_write(out / "trends.md", lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    figs = write_study_figures(df, out)
    agree, disagree = text.count("— agrees"), text.count("**disagrees**")
    out_console.print(f"{n} designs ({int(df['valid'].sum())} valid); trends.md: {agree} statements agree, "
                      f"{disagree} disagree; wrote {2 + len(figs)} files to {out}")
    if not no_report:
        _write_report(out)


@app.command()
@guarded
def tolerance(config: Path = ConfigArg,
              out: Path = typer.Option(..., "--out", help="folder for samples.parquet, tolerance.json and the figures"),
              set_: Optional[List[str]] = SetOpt,
              no_report: bool = NoReportOpt) -> None:
    """Manufacturing tolerances: Monte Carlo of the config's tolerance model against a fixed CS, with the
    first-order (exact Jacobian) statistics beside it."""
    from .config import load_config

    cfg = load_config(config, set_ or [])      # a bad config fails before the core loads
    from .workflows.tolerance import check_config

    check_config(cfg)                          # before the folder: bad input writes nothing
    prepare_out(out)
    from .io.lock import folder_lock

    with folder_lock(out, "tolerance"):
        _tolerance(cfg, out, no_report)


def tolerance_probability_lines(s: dict) -> list[str]:
    """The two probabilities of MODEL.md §11 from tolerance.json, each with its threshold, its count over
    the valid samples and what it means (rich markup)."""
    def share(p, k):
        return (f"[bold]{p:.1%}[/] ({k} of {s['probability_samples']} valid samples)"
                if isinstance(p, float) and math.isfinite(p) else "— (no valid sample)")

    return [f"interference probability P(margin < {s['interference_threshold_um']:.4g} µm): "
            f"{share(s['interference_probability'], s['interfering_samples'])} — the tooth runs into the CS outside "
            "its designed contact (the one to constrain)",
            f"overlap probability P(least gap < −the nominal fitted CS's max deviation = {s['overlap_threshold_um']:.4g} "
            f"µm): {share(s['overlap_probability'], s['overlapping_samples'])} — any overlap, the designed contact "
            "pushed deeper included (a preload)"]


def tolerance_face_lines(s: dict) -> list[str]:
    """tolerance.json's face block (none without a face): the two probabilities anywhere on the face, each with
    its count, and how often each section is the worst of the margin (rich markup)."""
    f = s.get("face")
    if not f:
        return []
    n = f["probability_samples"]

    def share(p, k):
        return f"[bold]{p:.1%}[/] ({k} of {n} samples valid at every section)" if math.isfinite(p) else "— (none valid)"

    worst = ", ".join(f"z = {z} mm: {c}" for z, c in f["worst_section"]["interference_margin_um"].items())
    return [f"on the face ({f['sections']} sections, z = {', '.join(f'{z:g}' for z in f['z_mm'])} mm): interference "
            f"probability P(least margin over the sections < {f['interference_threshold_um']:.4g} µm): "
            f"{share(f['interference_probability'], f['interfering_samples'])}; overlap probability P(least gap over "
            f"the sections < {f['overlap_threshold_um']:.4g} µm): {share(f['overlap_probability'], f['overlapping_samples'])}",
            f"worst section of the margin: {worst or '—'}"]


def _tolerance(cfg, out: Path, no_report: bool) -> None:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from .io.plots import write_tolerance_figures
    from .metrics import TOLERANCE_SUMMARY, metric_label
    from .workflows.tolerance import run_tolerance, write_tolerance

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
    with Progress(*columns, console=out_console, transient=True) as bar:
        task = bar.add_task("samples", total=cfg.tolerance.samples)
        face = bar.add_task("sections", total=cfg.tolerance.samples, visible=cfg.face is not None)
        r = run_tolerance(cfg, progress=lambda done, total: bar.update(task, completed=done),
                          face_progress=lambda done, total: bar.update(face, completed=done))
    files = write_tolerance(r, out)
    files += write_tolerance_figures(r.samples, r.band, r.summary, out)
    s = r.summary
    t = Table(title=f"hdopt tolerance — {s['valid_samples']} of {s['samples']} samples, CS fixed ({s['cs']['source']})",
              title_justify="left")
    for col in ("metric", "nominal", "p5", "p95", "σ Monte Carlo", "σ first order"):
        t.add_column(col, justify="left" if col == "metric" else "right")
    for name in TOLERANCE_SUMMARY:
        st = s["metrics"][name]
        t.add_row(escape(metric_label(name)), _fmt(s["nominal"][name], 3), _fmt(st.get("p5"), 3), _fmt(st.get("p95"), 3),
                  _fmt(st.get("sd"), 3), _fmt(st.get("sd_linear"), 3))
    for name in ("least_gap_um", "interference_margin_um") if s.get("face") else ():
        st = s["metrics"][f"{name}@face"]
        t.add_row(escape(f"{metric_label(name)} @ worst section"), _fmt(s["nominal"][f"{name}@face"], 3),
                  _fmt(st.get("p5"), 3), _fmt(st.get("p95"), 3), _fmt(st.get("sd"), 3), "—")
    out_console.print(t)
    for line in tolerance_probability_lines(s):
        out_console.print(line)
    for line in tolerance_face_lines(s):
        out_console.print(line)
    out_console.print(f"wrote {len(files)} files to {out}")
    if not no_report:
        _write_report(out)


@app.command()
@guarded
def export(config: Path = ConfigArg,
           dxf: Path = typer.Option(..., "--dxf", help="the DXF file to write"),
           teeth: str = typer.Option("1", "--teeth", help="number of teeth (and tooth spaces), or 'all'"),
           set_: Optional[List[str]] = SetOpt) -> None:
    """Export the flexspline tooth, the conjugate, the fitted (and a given) circular spline to DXF (mm)."""
    from .config import load_config

    cfg = load_config(config, set_ or [])
    if teeth != "all" and not (teeth.isdigit() and int(teeth) >= 1):
        raise ConfigError("--teeth", teeth, "must be a whole number >= 1 or 'all'")
    if dxf.is_dir():
        raise ConfigError("--dxf", str(dxf), "is a folder; give the DXF file to write, e.g. design.dxf")
    prepare_out(dxf.parent if str(dxf.parent) else Path("."), "--dxf")
    from .engine.analysis import analyse as run
    from .io.export import face_teeth, write_dxf

    face = cfg.face_geometry()
    sections = face_teeth(cfg.design(), face) if face is not None else []
    a = run(cfg.design(), cfg.numerics())
    write_dxf(a, dxf, None if teeth == "all" else int(teeth), sections)
    note = "" if a.fitted_cs is not None else f" (no fitted CS: {a.fitted_error.detail})"
    layers = ["FS", "CS_CONJUGATE", *(["CS_FITTED"] if a.fitted_cs is not None else []),
              *(["CS_GIVEN"] if a.given_cs is not None else []), *(name for name, _, _ in sections)]
    if sections:
        note += f"; the face's sections mesh with CS_{cfg.analysis.cs_profile.upper()}"
    out_console.print(f"wrote {dxf}: layers {', '.join(layers)}{note}")


def _progress_lines(r: dict, names: list) -> tuple[str, str]:
    best = "  ".join(f"{n} {_fmt(r['best'][n], 4)}" for n in names)
    return (f"evals {r['evaluations']} | feasible {100 * r['feasible_share']:.0f}% | HV {_fmt(r['hv'])} | "
            f"front {r['front_size']}", f"best of each objective: {best}")


@app.command()
@guarded
def optimise(config: Path = ConfigArg,
             out: Path = typer.Option(..., "--out", help="folder for the run's files (and its checkpoint)"),
             resume: bool = typer.Option(False, "--resume", help="continue the interrupted run in OUT"),
             set_: Optional[List[str]] = SetOpt,
             no_report: bool = NoReportOpt,
             no_figures: bool = typer.Option(False, "--no-figures",
                                             help="do not draw the Pareto figures (`hdopt plot OUT` draws them later)"),
             ) -> None:
    """Pareto optimisation of the design variables (default rho_a, rho_f, gamma_deg; pymoo); checkpointed every
    generation, --resume continues."""
    from .config import load_config

    cfg = load_config(config, set_ or [])
    from .optimise.run import check_run_config, open_run

    check_run_config(cfg)
    prepare_out(out)
    from .io.lock import folder_lock

    with folder_lock(out, "optimise"):
        notes: list = []
        open_run(cfg, out, resume, notes)
        for note in notes:
            out_console.print(f"[yellow]{escape(note)}[/]")
        _optimise(cfg, out, resume, no_report, no_figures)


def _optimise(cfg, out: Path, resume: bool, no_report: bool, no_figures: bool = False) -> None:
    import json

    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )
    from rich.text import Text

    from .optimise.run import run_optimise

    names = list(cfg.optimise.objectives)

    class RunProgress(Progress):
        best = Text("")

        def get_renderables(self):
            yield self.make_tasks_table(self.tasks)
            yield self.best

    columns = (TextColumn("generation"), MofNCompleteColumn(), BarColumn(bar_width=20), TimeElapsedColumn(),
               TextColumn("{task.fields[info]}", markup=False))
    with RunProgress(*columns, console=out_console, transient=False) as bar:
        task = bar.add_task("optimise", total=cfg.optimise.generations, info="starting…")

        def progress(r: dict) -> None:
            line, best = _progress_lines(r, names)
            bar.best = Text(best)
            bar.update(task, completed=r["generation"], info=line)

        run = run_optimise(cfg, out, resume=resume, progress=progress, figures=not no_figures)
    selected = json.loads((out / "selected.json").read_text(encoding="utf-8"))
    chosen = [(key, selected[key]) for key in ("knee", "asf") if selected.get(key) is not None]
    if chosen:
        t = Table(title="hdopt optimise — chosen designs", title_justify="left")
        t.add_column("")
        for key, _ in chosen:
            t.add_column(key, justify="right")
        units = {"rho_a": "rho_a [mm]", "rho_f": "rho_f [mm]", "gamma_deg": "gamma [deg]"}
        for v in run["variables"]:
            t.add_row(escape(units.get(v, v)), *(_fmt(e["design"][v]) for _, e in chosen))
        for n in names:
            t.add_row(escape(n), *(_fmt(e["objectives"][n]) for _, e in chosen))
        out_console.print(t)
    c = run["counts"]
    out_console.print(f"{run['evaluations']} evaluations ({c['feasible']} feasible, {c['invalid']} invalid, "
                      f"{c['failed']} failed) in {run['wall_time_s']:.1f} s over {run['sessions']} session(s), "
                      f"{run['ms_per_evaluation']:.1f} ms a design; front of {run['front_size']} designs, "
                      f"hypervolume {_fmt(run['hypervolume']['final'])}; wrote {len(run['files'])} files to {out}")
    if run.get("infeasible"):
        out_console.print(f"[yellow]{escape(run['infeasible']['message'])}[/]")
    r = run.get("refine")
    if r and "hv_before" in r:
        out_console.print(f"refinement of {r['points']} points: hypervolume {_fmt(r['hv_before_run_map'])} -> "
                          f"{_fmt(r['hv_after_run_map'])} ({r['added']} added, {r['kept_on_front']} on the front)")
    if selected.get("knee") is None and selected.get("knee_note"):
        out_console.print(f"[yellow]no knee point:[/] {escape(selected['knee_note'])}")
    for line in diagnostics_lines(run.get("front_diagnostics")):
        out_console.print(line)
    if not no_report and run["front_size"] > 0:
        _write_report(out)


def diagnostics_lines(d: dict | None) -> list[str]:
    """run.json's front diagnostics in plain words (rich markup): its warnings, or that the objectives trade."""
    if not d:
        return []
    if not d["warnings"]:
        return [f"front diagnostics: the objectives trade ({escape(d['summary'])}); no variable is held at a bound "
                "of the box"]
    return [f"[yellow]front diagnostics[/] ({escape(d['summary'])}):",
            *(f"  [yellow]![/] {escape(w)}" for w in d["warnings"])]


@app.command()
@guarded
def plot(folder: Path = typer.Argument(..., help="a results folder of hdopt analyse, study, optimise or tolerance")) -> None:
    """Redraw the figures of a results folder (from its files: summary.json's config, study.csv, pareto.csv,
    tolerance.json with samples.parquet)."""
    if not folder.is_dir():
        raise ConfigError("FOLDER", str(folder), "is not a folder")
    from .io.lock import folder_lock

    prepare_out(folder, "FOLDER")
    with folder_lock(folder, "plot", "FOLDER"):
        _plot(folder)


def _plot(folder: Path) -> None:
    import json

    import pandas as pd

    from .config import load_config
    from .engine.analysis import analyse as run
    from .io.plots import write_figures, write_study_figures

    drawn = []
    if (folder / "summary.json").exists():
        try:
            summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
            config = summary["config"]
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError("summary.json", str(folder / "summary.json"), f"unreadable ({exc})") from None
        cfg = load_config(config)
        a = run(cfg.design(), cfg.numerics())
        drawn += write_figures(a, folder, cfg.analysis.plot_pose_deg)
        if cfg.face is not None:
            from .io.plots import write_face_figures

            drawn += write_face_figures(_analyse_face(cfg, a), folder, cfg.analysis.plot_pose_deg)
    if (folder / "study.csv").exists():
        drawn += write_study_figures(pd.read_csv(folder / "study.csv"), folder)
    if (folder / "pareto.csv").exists() and (folder / "run.json").exists():
        from .io.plots import write_optimise_figures

        try:
            run = json.loads((folder / "run.json").read_text(encoding="utf-8"))
            names, senses = run["objectives"], run["senses"]
            sel_path = folder / "selected.json"
            selected = json.loads(sel_path.read_text(encoding="utf-8")) if sel_path.exists() else None
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError("run.json", str(folder / "run.json"), f"unreadable ({exc})") from None
        drawn += write_optimise_figures(pd.read_csv(folder / "pareto.csv"), names, senses, selected, folder,
                                        list(run.get("variables") or ("rho_a", "rho_f", "gamma_deg")))
    if (folder / "tolerance.json").exists() and (folder / "samples.parquet").exists():
        from .io.plots import write_tolerance_figures

        try:
            tol = json.loads((folder / "tolerance.json").read_text(encoding="utf-8"))
            samples, band = pd.read_parquet(folder / "samples.parquet"), pd.read_csv(folder / "backlash_band.csv")
        except (ValueError, OSError, KeyError) as exc:
            raise ConfigError("tolerance.json", str(folder), f"unreadable ({exc})") from None
        drawn += write_tolerance_figures(samples, band, tol, folder)
    if not drawn:
        raise ConfigError("FOLDER", str(folder), "holds no summary.json, study.csv, pareto.csv or tolerance.json "
                                                 "to draw from")
    out_console.print(f"redrew {len(drawn)} figures in {folder}: " + ", ".join(p.name for p in drawn))


def _write_report(folder: Path) -> Path:
    """report.html of a results folder, with a progress line (`io.report.write_report`)."""
    import time

    from .io.report import write_report
    from .optimise.diagnostics import from_run

    t0 = time.perf_counter()
    with out_console.status("report: starting…") as status:
        path = write_report(folder, progress=lambda message: status.update(f"report: {message}"), diagnose=from_run)
    size = path.stat().st_size / 1e6
    out_console.print(f"wrote {path} ({size:.1f} MB, {time.perf_counter() - t0:.1f} s): open it in a browser")
    return path


@app.command()
@guarded
def report(folder: Path = typer.Argument(..., help="a results folder of hdopt optimise, analyse, study or tolerance")) -> None:
    """Write FOLDER/report.html: one self-contained interactive page of the folder's results (plotly)."""
    from .io.lock import folder_lock
    from .io.report import report_kind

    report_kind(folder)                       # before the lock: a folder there is no report of is exit 2
    prepare_out(folder, "DIR")
    with folder_lock(folder, "report", "DIR"):
        _write_report(folder)


def main() -> None:
    try:
        app()
    except SystemExit:
        raise
    sys.exit(0)


if __name__ == "__main__":
    main()
