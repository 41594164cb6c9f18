"""Shared fixtures of the Python module's tests: the repository, the command of the same build,
and a coarse a = 1.25 column run once by the command and once by granmps.run."""

import os
import subprocess
from pathlib import Path

import pytest

import granmps

SOURCE = Path(os.environ.get("GRANMPS_SOURCE_DIR", Path(__file__).resolve().parents[2]))
CASE = SOURCE / "cases" / "column_a1.25.toml"
# The shipped a = 1.25 column at 13 particles across L0 (208 grains) to 0.1 s = 1.25 t*: a
# whole collapse phase, with every output (frames, surface, profiles at t* = 1), in about a
# second on one thread.
COARSE = {"numerics.spacing": 0.004, "case.end_time": 0.1, "grid.write": False}


def command(*args, check=True):
    """Runs the granmps command of this build; returns the CompletedProcess (text)."""
    p = subprocess.run([granmps.executable(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"granmps {' '.join(map(str, args))} exited {p.returncode}: "
                             f"{p.stderr}")
    return p


def set_args(overrides):
    out = []
    for k, v in overrides.items():
        out += ["--set", f"{k}={granmps._core.toml_literal(v)}"]
    return out


@pytest.fixture(scope="session")
def command_run(tmp_path_factory):
    """The coarse column run by `granmps run ... --threads 1`."""
    out = tmp_path_factory.mktemp("command") / "run"
    command("run", CASE, "--out", out, "--threads", "1", "--quiet", *set_args(COARSE))
    return granmps.Run(out)


@pytest.fixture(scope="session")
def python_run(tmp_path_factory):
    """The same run by granmps.run(..., threads=1)."""
    out = tmp_path_factory.mktemp("python") / "run"
    return granmps.run(CASE, out=out, set=COARSE, threads=1, quiet=True)
