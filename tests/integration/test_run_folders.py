"""Run folders that are safe to share and to run twice: one writer at a time (an OS lock a killed process
releases), and a checkpoint cut short falls back to the previous one."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest
from conftest import REPO
from typer.testing import CliRunner

from hdopt.cli import app
from hdopt.io.lock import LOCK, folder_lock

CONFIG = REPO / "configs" / "seed_pareto.yaml"
QUIET = ("--no-report", "--no-figures")      # these runs are about the folder, not its pictures
FAST = ["analysis.pose_samples=361", "analysis.flank_samples=121", "analysis.gap_flank_samples=81",
        "analysis.gap_pose_samples=91"]


def sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def command(*args):
    return [sys.executable, "-m", "hdopt.cli", *map(str, args)]


def test_a_folder_being_written_refuses_a_second_writer(tmp_path):
    (tmp_path / "summary.json").write_text("{}")
    with folder_lock(tmp_path, "optimise"):
        r = CliRunner().invoke(app, ["report", str(tmp_path)])
        assert r.exit_code == 2 and f"process {os.getpid()} (hdopt optimise" in r.output, r.output
    assert (tmp_path / LOCK).read_text() == ""                          # released: no holder named any more


def test_a_second_optimise_on_a_running_folder_exits_2_and_a_killed_run_releases_it(tmp_path):
    out = tmp_path / "run"
    over = ["optimise.pop_size=8", "optimise.generations=60", *FAST]
    first = subprocess.Popen(command("optimise", CONFIG, "--out", out, *QUIET, *sets(over)),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        while not ((out / LOCK).exists() and (out / LOCK).read_text() and (out / "checkpoint.pkl").exists()):
            assert first.poll() is None and time.time() < deadline, "the first run ended before it was seen running"
            time.sleep(0.05)
        # held still while it holds the lock (a stopped process keeps it): the second run cannot outlast
        # the first however fast the first runs
        first.send_signal(signal.SIGSTOP)
        second = subprocess.run(command("optimise", CONFIG, "--out", out, "--resume", *QUIET, *sets(over)),
                                capture_output=True, text=True, timeout=120)
        assert first.poll() is None, "the first run ended before it was stopped"
        assert second.returncode == 2, second.stderr + second.stdout
        assert f"process {first.pid} (hdopt optimise" in second.stderr, second.stderr
        assert "Traceback" not in second.stderr
    finally:
        first.send_signal(signal.SIGKILL)
        first.wait()
    # SIGKILL leaves no stale lock: the run resumes to its end
    again = subprocess.run(command("optimise", CONFIG, "--out", out, "--resume", *QUIET, *sets(over)),
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0, again.stderr + again.stdout


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "run"
    r = subprocess.run(command("optimise", CONFIG, "--out", out, *QUIET, *sets(SMALL)), capture_output=True,
                       text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


SMALL = ["optimise.pop_size=8", "optimise.generations=4", *FAST]


def test_a_checkpoint_cut_short_falls_back_to_the_previous_one(whole_run, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(whole_run, out)
    assert (out / "checkpoint.prev.pkl").exists()
    data = (out / "checkpoint.pkl").read_bytes()
    (out / "checkpoint.pkl").write_bytes(data[: len(data) // 2])        # a copy interrupted, a disk full
    r = subprocess.run(command("optimise", CONFIG, "--out", out, "--resume", *QUIET, *sets(SMALL)),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr + r.stdout
    assert "could not be read" in r.stdout and "previous checkpoint" in r.stdout and "generation 3" in r.stdout
    # the generation after the previous checkpoint is run again: the same run as the uninterrupted one
    a, b = pq.read_table(whole_run / "evaluations.parquet"), pq.read_table(out / "evaluations.parquet")
    assert a.equals(b)
    assert (whole_run / "pareto.csv").read_bytes() == (out / "pareto.csv").read_bytes()


def test_two_damaged_checkpoints_say_so(whole_run, tmp_path):
    import shutil

    out = tmp_path / "run"
    shutil.copytree(whole_run, out)
    for name in ("checkpoint.pkl", "checkpoint.prev.pkl"):
        (out / name).write_bytes(b"\x80\x05not a pickle")
    r = subprocess.run(command("optimise", CONFIG, "--out", out, "--resume", *QUIET, *sets(SMALL)),
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 1 and "cannot read" in r.stderr and "Traceback" not in r.stderr, r.stderr
