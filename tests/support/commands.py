"""The `hdopt` command as a user runs it: a subprocess of this interpreter, with a wide terminal (rich's
tables do not fold), for the integration tests that check exit codes, files and printouts."""
from __future__ import annotations

import os
import subprocess
import sys


def cli(*args, cwd=None) -> subprocess.CompletedProcess:
    """`hdopt ARGS...` (`python -m hdopt.cli`) in cwd: its exit code, stdout and stderr."""
    return subprocess.run([sys.executable, "-m", "hdopt.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600, cwd=cwd, env={**os.environ, "COLUMNS": "200"})
