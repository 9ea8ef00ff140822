"""Long runs keep their memory bounded (issue 6): evaluations stream to Parquet chunks, the model keeps a
bounded. Runs benchmarks/memory.py in a subprocess (its own resident memory, not pytest's)."""
import json
import subprocess
import sys

import pytest

from conftest import REPO

pytestmark = pytest.mark.slow


def memory_run(*args) -> dict:
    r = subprocess.run([sys.executable, str(REPO / "benchmarks" / "memory.py"), *args], cwd=REPO,
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("json: "))
    return json.loads(line[len("json: "):])


def test_the_real_model_does_not_grow():
    """1200 real evaluations (the batched evaluate keeps nothing of a design between calls; the per-design
    path's cache is bounded at 512 analyses of ~100 kB): no growth over the second half."""
    m = memory_run("--evals", "1200", "--pop", "40")
    assert m["evaluations"] == 1200
    assert m["rss_mb_at_end"] - m["rss_mb_at_half"] < 25.0, m
    assert m["peak_mb"] < 600.0, m


def test_twenty_thousand_evaluations_stream_to_disk():
    """The run machinery (chunks, checkpoints, the front, the streamed evaluations.parquet) on the
    benchmark's cheap stand-in for the model: bounded by a generation and the front."""
    m = memory_run("--evals", "20000", "--pop", "200", "--synthetic")
    assert m["evaluations"] == 20000
    assert m["rss_mb_at_end"] - m["rss_mb_at_tenth"] < 30.0, m
    assert m["peak_mb"] < 500.0, m
