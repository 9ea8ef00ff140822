"""Bad input as a user meets it (OUTPUTS.md): every command that takes a config exits 2, writes nothing, and
says in at most three lines on stderr, without a traceback, which key has which value and the rule it breaks.

The corpus is tests/data/bad_configs/ (its README.md holds the expected key, value and rule of each file);
the commands are read from the CLI itself, so a new command that takes a CONFIG is covered when it lands.
Each case runs in-process through typer's test runner (the command's own code, stdout and stderr apart);
a few of them also as real subprocesses (`python -m hdopt.cli`), which must give the same exit and stderr.
"""
from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest
import typer
from typer.testing import CliRunner

from hdopt.cli import app

from conftest import REPO

BAD = REPO / "tests" / "data" / "bad_configs"
CONFIGS = REPO / "configs"
HDOPT = [sys.executable, "-m", "hdopt.cli"]
# where each required output option of a command points (a new one must be added here: see the test below)
OUTPUTS = {"out": "out", "dxf": "out.dxf"}


def config_commands() -> dict[str, dict[str, inspect.Parameter]]:
    """{command name: its parameters} for every CLI command whose first argument is a CONFIG."""
    found = {}
    for info in app.registered_commands:
        params = inspect.signature(info.callback).parameters
        if "config" in params:
            found[info.name or info.callback.__name__.replace("_", "-")] = dict(params)
    return found


def required_options(params: dict[str, inspect.Parameter]) -> dict[str, str]:
    """{parameter name: its --flag} of the options a command cannot run without."""
    out = {}
    for p in params.values():
        o = p.default
        if isinstance(o, typer.models.OptionInfo) and o.default is ...:
            out[p.name] = o.param_decls[0] if o.param_decls else "--" + p.name.replace("_", "-")
    return out


def corpus() -> list[tuple[str, str, str, str]]:
    """(file, key, value, rule) rows of tests/data/bad_configs/README.md."""
    rows = []
    for line in (BAD / "README.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].endswith(".yaml"):
            rows.append(tuple(cells))
    return rows


COMMANDS = config_commands()


def good(command: str) -> Path:
    """A config the command runs (study needs sweeps, tolerance a tolerance model)."""
    return CONFIGS / {"study": "seed_study.yaml", "tolerance": "seed_tolerance.yaml"}.get(command, "seed_base.yaml")


@dataclass(frozen=True)
class Case:
    id: str
    args: Callable[[Path], list]        # the command line, given a fresh folder (may create files there)
    words: tuple[str, ...]              # each must appear on stderr


def _outputs(command: str, tmp: Path, blocked: str | None = None) -> list:
    """The required output options of a command, pointing into tmp (or, for `blocked`, under a plain file)."""
    args = []
    for name, flag in required_options(COMMANDS[command]).items():
        target = tmp / OUTPUTS.get(name, name)
        if name == blocked:
            (tmp / "plain_file").write_text("not a folder")
            target = tmp / "plain_file" / "sub" / target.name
        args += [flag, target]
    return args


def _cases() -> list[Case]:
    cases = []
    for file, key, value, rule in corpus():
        words = tuple(w for w in ((file if key == "(file)" else f"'{key}'"), value, rule) if w)
        for cmd in COMMANDS:
            cases.append(Case(f"{cmd}-{file.removesuffix('.yaml')}",
                              lambda tmp, cmd=cmd, file=file: [cmd, BAD / file, *_outputs(cmd, tmp)], words))
    for cmd, params in COMMANDS.items():
        cases.append(Case(f"{cmd}-missing_file", lambda tmp, cmd=cmd: [cmd, tmp / "nope.yaml", *_outputs(cmd, tmp)],
                          ("nope.yaml", "does not exist")))
        cases.append(Case(f"{cmd}-directory_as_config", lambda tmp, cmd=cmd: [cmd, BAD, *_outputs(cmd, tmp)],
                          ("bad_configs", "is a directory")))
        for name, flag in required_options(params).items():
            cases.append(Case(f"{cmd}-unwritable_{name}",
                              lambda tmp, cmd=cmd, name=name: [cmd, good(cmd), *_outputs(cmd, tmp, blocked=name)],
                              (f"'{flag}'", "plain_file", "cannot write")))
        if "set_" in params:
            for sid, assignment, words in SET_CASES:
                cases.append(Case(f"{cmd}-set_{sid}",
                                  lambda tmp, cmd=cmd, a=assignment: [cmd, good(cmd), *_outputs(cmd, tmp), "--set", a],
                                  words))
    if "export" in COMMANDS:
        cases.append(Case("export-dxf_is_a_folder", lambda tmp: ["export", good("export"), "--dxf", tmp],
                          ("'--dxf'", "is a folder")))
        for teeth in ("0", "two", "-3"):
            cases.append(Case(f"export-teeth_{teeth}",
                              lambda tmp, t=teeth: ["export", good("export"), *_outputs("export", tmp), f"--teeth={t}"],
                              ("'--teeth'", f"'{teeth}'", "whole number")))
    cases += PLOT_CASES
    return cases


SET_CASES = [  # (id, the --set argument, words on stderr)
    ("no_equals", "flexspline.rho_a", ("'--set'", "'flexspline.rho_a'", "KEY=VALUE")),
    ("empty_key", "=0.7", ("'--set'", "dotted names")),
    ("double_dot", "flexspline..rho_a=0.7", ("'--set'", "dotted names")),
    ("unknown_key", "flexspline.rho_c=0.7", ("'flexspline.rho_c'", "0.7", "unknown key")),
    ("unknown_section", "gearbox.module=1", ("'gearbox'", "unknown key")),
    ("string_value", "flexspline.rho_a=abc", ("'flexspline.rho_a'", "'abc'", "valid number")),
    ("empty_value", "flexspline.rho_a=", ("'flexspline.rho_a'", "None", "valid number")),
    ("nan_value", "flexspline.rho_a=.nan", ("'flexspline.rho_a'", "nan", "finite number")),
    ("negative_value", "gear.module=-1", ("'gear.module'", "-1", "greater than 0")),
    ("fractional_teeth", "gear.z_flexspline=160.5", ("'gear.z_flexspline'", "160.5", "whole number")),
    ("z_circular_below", "gear.z_circular=150", ("'gear.z_circular'", "150", "greater than gear.z_flexspline")),
    ("bad_yaml_value", "flexspline.rho_a=[1", ("'flexspline.rho_a'", "'[1'", "not a valid YAML")),
    ("markup_value", "flexspline.rho_a=[/bold]", ("'flexspline.rho_a'", "['/bold']", "valid number")),
    ("into_a_value", "flexspline.rho_a.x=1", ("'flexspline.rho_a'", "not a section")),
    ("section_to_scalar", "gear=3", ("'gear'", "3", "must be a mapping")),
]


def _plot_folder(tmp: Path, summary: str | None) -> list:
    folder = tmp / "results"
    folder.mkdir()
    if summary is not None:
        (folder / "summary.json").write_text(summary, encoding="utf-8")
    return ["plot", folder]


PLOT_CASES = [
    Case("plot-missing_folder", lambda tmp: ["plot", tmp / "nope"], ("'FOLDER'", "nope", "not a folder")),
    Case("plot-empty_folder", lambda tmp: _plot_folder(tmp, None), ("'FOLDER'", "holds no summary.json")),
    Case("plot-broken_summary", lambda tmp: _plot_folder(tmp, '{"config": '), ("'summary.json'", "unreadable")),
    Case("plot-summary_without_config", lambda tmp: _plot_folder(tmp, "{}"), ("'summary.json'", "unreadable")),
    Case("plot-summary_with_bad_config",
         lambda tmp: _plot_folder(tmp, json.dumps({"config": {"flexspline": {"rho_a": -1}}})),
         ("'flexspline.rho_a'", "-1", "greater than 0")),
]

CASES = _cases()


@dataclass(frozen=True)
class Outcome:
    returncode: int
    stdout: str
    stderr: str


def _run(case: Case, tmp: Path) -> Outcome:
    """The case in-process, as `hdopt` runs it (HDOPT_DEBUG unset: no traceback on purpose)."""
    r = CliRunner(env={"HDOPT_DEBUG": None}).invoke(app, [str(a) for a in case.args(tmp)])
    return Outcome(r.exit_code, r.stdout, r.stderr)


def _run_subprocess(case: Case, tmp: Path) -> Outcome:
    env = {k: v for k, v in os.environ.items() if k != "HDOPT_DEBUG"}
    args = [str(a) for a in case.args(tmp)]
    r = subprocess.run([*HDOPT, *args], capture_output=True, text=True, cwd=tmp, env=env, timeout=120)
    return Outcome(r.returncode, r.stdout, r.stderr)


def _check(case: Case, tmp: Path, r: Outcome) -> None:
    err = r.stderr
    assert "Traceback" not in err, err
    assert r.returncode == 2, f"exit {r.returncode}\n{err}"
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3 and lines[0].startswith("error:"), err
    for word in case.words:
        assert word in err, f"{word!r} not in stderr: {err}"
    assert r.stdout.strip() == "", r.stdout
    for name in OUTPUTS.values():                      # a bad input writes nothing
        assert not (tmp / name).exists(), name


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_exits_2_naming_key_value_and_rule(case, tmp_path):
    _check(case, tmp_path, _run(case, tmp_path))


# a few cases as real subprocesses: a config file, a --set, an output folder, plot's folder
SUBPROCESS = [c for c in CASES if c.id in {f"{cmd}-{sub}" for cmd in COMMANDS
                                           for sub in ("negative_rho_a", "set_unknown_key", "unwritable_out")}
              | {"plot-empty_folder", "export-teeth_two"}]


@pytest.mark.parametrize("case", SUBPROCESS, ids=[c.id for c in SUBPROCESS])
def test_as_a_subprocess_the_same_answer(case, tmp_path):
    (tmp_path / "proc").mkdir()
    (tmp_path / "inproc").mkdir()
    r = _run_subprocess(case, tmp_path / "proc")
    _check(case, tmp_path / "proc", r)
    inproc = _run(case, tmp_path / "inproc")
    assert (inproc.returncode, inproc.stderr.replace(str(tmp_path / "inproc"), "TMP")) == \
        (r.returncode, r.stderr.replace(str(tmp_path / "proc"), "TMP"))


def test_the_subprocess_sample_covers_every_command():
    assert {c.id.split("-")[0] for c in SUBPROCESS} == set(COMMANDS) | {"plot"}
    assert len(SUBPROCESS) >= 3 * len(COMMANDS)


def test_corpus_and_its_index_agree():
    files = {p.name for p in BAD.iterdir() if p.suffix == ".yaml"}
    listed = [row[0] for row in corpus()]
    assert len(listed) == len(set(listed)), "a file is listed twice"
    assert files == set(listed), {"without a row": files - set(listed), "without a file": set(listed) - files}
    assert len(files) >= 30


def test_commands_are_read_from_the_cli():
    assert {"analyse", "study", "export"} <= set(COMMANDS)
    assert "plot" not in COMMANDS                       # plot takes a results folder, not a config
    for cmd, params in COMMANDS.items():
        unknown = set(required_options(params)) - set(OUTPUTS)
        assert not unknown, f"teach OUTPUTS in this test where {cmd}'s required options {unknown} should point"


def test_module_entry_point_and_the_script_agree(tmp_path):
    """`python -m hdopt.cli` (what these tests run) and the installed `hdopt` script give the same answer."""
    script = Path(sys.executable).with_name("hdopt")
    if not script.exists():
        pytest.skip("no hdopt script beside this interpreter")
    args = ["analyse", str(BAD / "negative_rho_a.yaml"), "--out", "unused"]
    a = subprocess.run([*HDOPT, *args], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    b = subprocess.run([str(script), *args], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert (a.returncode, a.stderr) == (b.returncode, b.stderr) and a.returncode == 2


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_a_bad_config_fails_before_the_core_loads(command, tmp_path):
    """Fail fast: the config is read before numpy, scipy, pandas or the meshing core are imported."""
    code = ("import sys\nimport hdopt.cli\n"
            f"sys.argv = ['hdopt', {command!r}, {str(BAD / 'negative_rho_a.yaml')!r}, "
            f"*{[str(a) for a in _outputs(command, tmp_path)]!r}]\n"
            "try:\n    hdopt.cli.main()\nexcept SystemExit as exc:\n    code = exc.code\n"
            "print(code, sorted(m for m in ('numpy', 'scipy', 'pandas', 'matplotlib', 'casadi', 'pymoo', "
            "'hdopt.engine.analysis') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert r.stdout.split(None, 1) == ["2", "[]\n"], r.stdout + r.stderr
