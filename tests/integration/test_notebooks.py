"""The design-review notebooks (studies/*.py, jupytext percent) run top to bottom in a Jupyter kernel.

Each notebook is converted with jupytext, executed by nbclient in a kernel of this interpreter (a
kernelspec written to a temp dir, so no user or system `python3` kernel can stand in for the venv), with
its working directory and figures in a temp dir and the small budgets (HDOPT_NOTEBOOK_SMALL=1). Any cell
error, and any warning raised by the notebooks' code, fails the test.
"""
from __future__ import annotations

import json
import sys
import time

import ipykernel  # noqa: F401 - the test extra installs all four: a missing one fails, never skips
import jupytext
import nbclient
import nbformat
import pytest

from conftest import REPO

NOTEBOOKS = sorted((REPO / "studies").glob("[0-9][0-9]_*.py"))
KERNEL = "hdopt-notebook-test"

pytestmark = [
    pytest.mark.slow,
    # jupyter_core 5.x before its platformdirs move was completed warns, when nbclient/jupyter_client look
    # up kernelspecs, that it will move the user's config folders unless JUPYTER_PLATFORM_DIRS is set:
    # about Jupyter's folders, not hdopt's code (today's jupyter_core no longer warns).
    pytest.mark.filterwarnings("ignore:Jupyter is migrating its paths:DeprecationWarning"),
]


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    """JUPYTER_PATH with one kernelspec whose argv runs this very interpreter (sys.executable)."""
    from ipykernel.kernelspec import write_kernel_spec

    root = tmp_path_factory.mktemp("jupyter")
    spec_dir = root / "kernels" / KERNEL
    write_kernel_spec(path=spec_dir, overrides={"display_name": "hdopt tests"})
    spec = json.loads((spec_dir / "kernel.json").read_text())
    assert spec["argv"][0] == sys.executable, spec["argv"]
    return root


def _setup_cell(path, out_dir):
    """Run first: the notebook's own path (as when run as a script), warnings as errors, the right python."""
    return nbformat.v4.new_code_cell(
        f"__file__ = {str(path)!r}\n"
        "import sys, warnings\n"
        f"assert sys.executable == {sys.executable!r}, sys.executable\n"
        "warnings.simplefilter('error')\n"
        "# the kernel's own machinery (IPython, ipykernel) may warn; only the notebook's code must not\n"
        "warnings.filterwarnings('default', module='(IPython|ipykernel|jupyter_client|zmq|traitlets|comm)')\n"
        f"import os; assert os.environ['HDOPT_STUDY_OUT'] == {str(out_dir)!r}")


def run_notebook(path, tmp_path, monkeypatch, kernel_env):
    """Execute a jupytext notebook as the tests do; returns (executed notebook, figures dir, seconds)."""
    from jupyter_client.kernelspec import KernelSpecManager

    out_dir = tmp_path / "figures"
    monkeypatch.setenv("JUPYTER_PATH", str(kernel_env))
    monkeypatch.setenv("HDOPT_NOTEBOOK_SMALL", "1")
    monkeypatch.setenv("HDOPT_STUDY_OUT", str(out_dir))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.delenv("HDOPT_REVIEW_RUN", raising=False)     # 02 runs its own optimisation here
    assert KernelSpecManager().get_kernel_spec(KERNEL).argv[0] == sys.executable

    nb = jupytext.read(path)
    nb.cells.insert(0, _setup_cell(path, out_dir))
    client = nbclient.NotebookClient(nb, kernel_name=KERNEL, timeout=300, allow_errors=False,
                                     resources={"metadata": {"path": str(tmp_path)}})
    t0 = time.perf_counter()
    client.execute()                       # raises CellExecutionError on the first failing cell
    return nb, out_dir, time.perf_counter() - t0


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_env, tmp_path, monkeypatch):
    nb, out_dir, seconds = run_notebook(path, tmp_path, monkeypatch, kernel_env)
    print(f"{path.name}: {seconds:.1f} s")
    stderr = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])
                     if o.get("name") == "stderr")
    assert "Warning" not in stderr, stderr
    assert sorted(out_dir.glob("*.png")), f"{path.name} wrote no figure to HDOPT_STUDY_OUT"
    assert not list(tmp_path.glob("*.png")), "figures belong in HDOPT_STUDY_OUT"


@pytest.mark.parametrize("body", ["raise ValueError('a broken cell')", "import warnings\nwarnings.warn('drift')"],
                         ids=["error", "warning"])
def test_a_failing_cell_fails_the_run(body, kernel_env, tmp_path, monkeypatch):
    """The runner is not blind: a cell that raises, or warns, stops the run with CellExecutionError."""
    path = tmp_path / "broken.py"
    path.write_text("# %% [markdown]\n# a notebook that breaks\n\n# %%\nx = 1\n\n# %%\n" + body + "\n")
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="ValueError|UserWarning"):
        run_notebook(path, tmp_path, monkeypatch, kernel_env)
