"""The meshing core stays a pure numpy/scipy library: it never imports the edge (STYLE.md)."""
import subprocess
import sys

import pytest

from conftest import REPO

CORE = ["hdopt.design", "hdopt.wave", "hdopt.profile", "hdopt.conjugate", "hdopt.spline", "hdopt.backlash",
        "hdopt.analysis", "hdopt.roots"]
EDGE = ["pandas", "matplotlib", "pydantic", "pymoo", "typer", "rich", "yaml"]


def test_core_does_not_import_the_edge():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in CORE) +
            f"print(','.join(m for m in {EDGE!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the core imported {out}"


def test_the_public_api_of_the_readme_works():
    """hdopt's top-level names (loaded lazily, so a bad config fails before the core loads) all resolve."""
    import hdopt

    a = hdopt.analyse_config(REPO / "configs" / "seed_base.yaml")
    assert a.zones.conjugate_length == pytest.approx(0.404599, abs=1e-6)
    assert isinstance(a, hdopt.Analysis) and isinstance(a.design, hdopt.Design)
    assert hdopt.analyse(a.design, hdopt.Numerics()).zones.conjugate_length == a.zones.conjugate_length
    assert hdopt.Objectives(hdopt.load_config({})).names[0] == "backlash_mean_um"
    with pytest.raises(AttributeError):
        hdopt.no_such_name  # noqa: B018


def test_no_undefined_names_unused_imports_or_dead_locals():
    """pyflakes' rules (ruff F) over the package, tests, benchmarks and notebooks: an undefined name in a
    notebook's dead branch or a leftover import is found here, not by a user."""
    r = subprocess.run([sys.executable, "-m", "ruff", "check", "--select", "F,E9", "--output-format", "concise",
                        "hdopt", "tests", "benchmarks", "studies"], cwd=REPO, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
