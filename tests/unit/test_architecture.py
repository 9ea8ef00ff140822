"""The meshing core stays a pure numpy/scipy library: it never imports the edge (STYLE.md)."""
import subprocess
import sys

CORE = ["hdopt.design", "hdopt.wave", "hdopt.profile", "hdopt.conjugate", "hdopt.spline", "hdopt.backlash",
        "hdopt.analysis", "hdopt.roots"]
EDGE = ["pandas", "matplotlib", "pydantic", "pymoo", "typer", "rich", "yaml"]


def test_core_does_not_import_the_edge():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in CORE) +
            f"print(','.join(m for m in {EDGE!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"the core imported {out}"
