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
    err_console.print(f"[bold red]error:[/] {message}", markup=True)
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


def prepare_out(out: Path) -> Path:
    """Create the output folder and prove it is writable, or raise ConfigError naming --out."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".hdopt-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise ConfigError("--out", str(out), f"cannot write the output folder ({exc.strerror})") from None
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
    t.add_row("CS undercut", str(metrics["cs_undercut"]))
    for name in ("conjugate", "fitted"):
        m = metrics.get(name)
        if m is None:
            t.add_row(f"{name} CS", "does not exist")
            continue
        t.add_row(f"{name} CS: backlash mean / std / max [µm]",
                  " / ".join(_fmt(m[k], 3) for k in ("backlash_mean_um", "backlash_std_um", "backlash_max_um")))
        t.add_row(f"{name} CS: interference margin [µm] at φ [deg]",
                  f"{_fmt(m['interference_margin_um'], 3)} at {_fmt(m['interference_at_phi_deg'], 2)}")
    return t


ConfigArg = typer.Argument(..., help="YAML configuration file", show_default=False)
SetOpt = typer.Option(None, "--set", help="override a key, e.g. --set flexspline.rho_a=0.7 (repeatable)")


@app.command()
@guarded
def analyse(config: Path = ConfigArg,
            out: Path = typer.Option(..., "--out", help="folder for the result files"),
            set_: Optional[List[str]] = SetOpt) -> None:
    """Analyse one design: contacts, zones, circular spline profiles, backlash; files and figures in OUT."""
    from .analysis import analyse as run
    from .config import load_config
    from .plots import write_figures
    from .results import write_analysis

    cfg = load_config(config, set_ or [])
    prepare_out(out)
    with out_console.status("analysing…"):
        a = run(cfg.design(), cfg.numerics())
        files = write_analysis(a, out, cfg.as_dict())
        files += write_figures(a, out, cfg.analysis.plot_pose_deg)
    out_console.print(headline_table(a.metrics()))
    if a.fitted_error is not None:
        out_console.print(f"[yellow]fitted CS does not exist:[/] {a.fitted_error.detail}")
    out_console.print(f"wrote {len(files)} files to {out}")


@app.command()
@guarded
def study(config: Path = ConfigArg,
          out: Path = typer.Option(..., "--out", help="folder for study.csv, trends.md and the figures"),
          set_: Optional[List[str]] = SetOpt) -> None:
    """One-at-a-time sweeps of rho_a, rho_f, gamma_deg around a base design; the seed's trend tables."""
    from rich.progress import Progress

    from .config import load_config
    from .plots import write_study_figures
    from .results import atomic_write
    from .study import run_study, study_designs, trends_markdown

    cfg = load_config(config, set_ or [])
    if cfg.flexspline.construction == "centres" and "gamma_deg" in cfg.study.sweeps:
        raise ConfigError("study.sweeps.gamma_deg", cfg.study.sweeps["gamma_deg"],
                          "with construction: centres gamma follows from the centres; sweep rho_a (r1) or rho_f (r2)")
    if not cfg.study.sweeps:
        raise ConfigError("study.sweeps", {}, "name at least one sweep, e.g. study: {sweeps: {rho_a: [0.5, 0.6, 0.7]}}")
    prepare_out(out)
    base = cfg.study_base()
    n = len(study_designs(base, cfg.study.sweeps))
    with Progress(console=out_console, transient=True) as bar:
        task = bar.add_task("designs", total=n)
        df = run_study(cfg.design(), cfg.numerics(), base, cfg.study.sweeps, progress=lambda: bar.advance(task))
    atomic_write(out / "study.csv", lambda tmp: df.to_csv(tmp, index=False, float_format="%.12g"))
    text = trends_markdown(df, cfg.analysis.cs_profile)
    atomic_write(out / "trends.md", lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    figs = write_study_figures(df, out)
    agree, disagree = text.count("— agrees"), text.count("**disagrees**")
    out_console.print(f"{n} designs ({int(df['valid'].sum())} valid); trends.md: {agree} statements agree, "
                      f"{disagree} disagree; wrote {2 + len(figs)} files to {out}")


@app.command()
@guarded
def export(config: Path = ConfigArg,
           dxf: Path = typer.Option(..., "--dxf", help="the DXF file to write"),
           teeth: str = typer.Option("1", "--teeth", help="number of teeth (and tooth spaces), or 'all'"),
           set_: Optional[List[str]] = SetOpt) -> None:
    """Export the flexspline tooth, the conjugate and the fitted circular spline to DXF (mm)."""
    from .analysis import analyse as run
    from .config import load_config
    from .export import write_dxf

    cfg = load_config(config, set_ or [])
    if teeth != "all" and not (teeth.isdigit() and int(teeth) >= 1):
        raise ConfigError("--teeth", teeth, "must be a whole number >= 1 or 'all'")
    prepare_out(dxf.parent if str(dxf.parent) else Path("."))
    a = run(cfg.design(), cfg.numerics())
    write_dxf(a, dxf, None if teeth == "all" else int(teeth))
    note = "" if a.fitted_cs is not None else f" (no fitted CS: {a.fitted_error.detail})"
    out_console.print(f"wrote {dxf}: layers FS, CS_CONJUGATE, CS_FITTED{note}")


@app.command()
@guarded
def plot(folder: Path = typer.Argument(..., help="a results folder of hdopt analyse or hdopt study")) -> None:
    """Redraw the figures of a results folder (from its files: summary.json's config, study.csv)."""
    import json

    import pandas as pd

    from .analysis import analyse as run
    from .config import load_config
    from .plots import write_figures, write_study_figures

    if not folder.is_dir():
        raise ConfigError("FOLDER", str(folder), "is not a folder")
    drawn = []
    if (folder / "summary.json").exists():
        try:
            summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
            config = summary["config"]
        except (ValueError, KeyError, TypeError) as exc:
            raise ConfigError("summary.json", str(folder / "summary.json"), f"unreadable ({exc})") from None
        cfg = load_config(config)
        drawn += write_figures(run(cfg.design(), cfg.numerics()), folder, cfg.analysis.plot_pose_deg)
    if (folder / "study.csv").exists():
        drawn += write_study_figures(pd.read_csv(folder / "study.csv"), folder)
    if not drawn:
        raise ConfigError("FOLDER", str(folder), "holds no summary.json or study.csv to draw from")
    out_console.print(f"redrew {len(drawn)} figures in {folder}: " + ", ".join(p.name for p in drawn))


def main() -> None:
    try:
        app()
    except SystemExit:
        raise
    sys.exit(0)


if __name__ == "__main__":
    main()
