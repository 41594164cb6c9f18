"""granmps from Python: check, run and sweep cases in-process, read run directories as numpy arrays.

    import granmps
    run = granmps.run("cases/column_a1.25.toml", out="runs/a125", set={"case.end_time": 0.2})
    print(run.summary["runout"])
    f = run.frame(-1)             # the last frame: f.position, f.velocity, f.tau_xy, ...
    ts = run.timeseries           # a numpy structured array: ts["t_s"], ts["front_m"], ...

The C++ core (granmps._core) is the command's own code: the same parser, run and VTU reader.
docs/python.md is the guide.
"""

import os as _os
import sys as _sys

try:
    import numpy as _np
except ImportError:  # an interpreter of its own (pyenv, a venv) on a Debian machine
    _debian = "/usr/lib/python3/dist-packages"
    if not _os.path.isdir(_os.path.join(_debian, "numpy")):
        raise ImportError(
            "granmps needs numpy: install Debian's python3-numpy (scripts/install_deps.sh "
            "does) or numpy for this interpreter") from None
    # Debian's numpy is built for CPython 3.11, as the extension is; appended, so that this
    # interpreter's own packages come first.
    _sys.path.append(_debian)
    import numpy as _np  # noqa: F401

from . import _core
from ._core import CaseError, CheckpointError, StepFailure
from .results import Frame, Run, RunDirectoryError, read_csv

__version__ = _core.__version__

__all__ = ["CaseError", "CheckpointError", "StepFailure", "RunDirectoryError", "Frame", "Run",
           "check", "case_toml", "run", "restart", "sweep", "read_csv", "executable",
           "__version__"]


class CheckedCase(dict):
    """The resolved case: {table: {key: {"value", "unit", "origin"}}}, [[block]] tables as a list
    under "block"; only the keys that apply. Also .toml (the case file `granmps check` prints),
    .material_particles, .gate_particles and .wall_sites (the counts it prints)."""

    def value(self, key):
        """The value of a dotted key, "numerics.spacing" or "block[0].x"."""
        table, _, leaf = key.rpartition(".")
        if table.startswith("block["):
            return self["block"][int(table[6:-1])][leaf]["value"]
        return self[table][leaf]["value"]


def check(case, set=None):
    """Validates a case (a TOML path or a dict of tables) with overrides {"key": value} as
    `granmps check` does, geometry included; returns the CheckedCase or raises CaseError with the
    command's message (file, line, key and value)."""
    r = _core.check(_case_arg(case), set)
    c = CheckedCase(r["case"])
    c.toml = r["toml"]
    c.material_particles = r["material_particles"]
    c.gate_particles = r["gate_particles"]
    c.wall_sites = r["wall_sites"]
    return c


def case_toml(case):
    """The case-file text of a case given as a dict (what granmps reads for it)."""
    return _core.case_toml(case)


def run(case, out=None, set=None, threads=0, progress=None, force=False, quiet=False,
        verbose=False):
    """Runs a case in this process, as `granmps run` does, and returns its Run.

    case: a TOML path or a dict of tables; out: the run directory (default runs/<case name>);
    set: overrides {"key": value}; threads: OpenMP threads (0: the default); progress: called
    after every step with {"time", "end_time", "dt", "steps", "ppe_iterations", "wall_seconds"}
    (s); returning False stops the run as a signal does (checkpoint written, summary status
    "interrupted"). The GIL is released while the case runs. Ctrl-C stops it after its step
    with a checkpoint and raises KeyboardInterrupt; granmps.restart(dir) continues it. Errors:
    CaseError (bad input), StepFailure (the last good state is written), OSError and
    RuntimeError (output)."""
    return Run(_core.run(_case_arg(case), set, _path_arg(out), threads, force, quiet, verbose,
                         progress))


def restart(run_dir, set=None, threads=0, progress=None, quiet=False, verbose=False):
    """Continues a run from its checkpoint, as `granmps run --restart` does (bit-identical to an
    uninterrupted run); set may change keys such as case.end_time. Returns the Run."""
    return Run(_core.restart(_path_arg(run_dir), set, threads, quiet, verbose, progress))


def executable():
    """The granmps command of the build this module belongs to ($GRANMPS_EXE overrides it)."""
    if "GRANMPS_EXE" in _os.environ:
        return _os.environ["GRANMPS_EXE"]
    here = _os.path.dirname(__file__)
    with open(_os.path.join(here, "executable.txt"), encoding="utf-8") as f:
        return f.read().strip()


def sweep(case, vary, set=None, jobs=1, threads=0, out=None, force=False):
    """Runs `granmps sweep`: one run per value of one key, vary={"key": [v1, v2, ...]}; returns
    the table (sweep.csv) as a numpy structured array, one row per value. A case given as a dict
    is written to <out>/case.toml first. Raises CaseError for a bad case or value (nothing runs)
    and RuntimeError naming the runs that did not complete."""
    import subprocess
    if len(vary) != 1:
        raise CaseError("sweep: vary takes one key, {key: [values]}")
    (key, values), = vary.items()
    values = [_core.toml_literal(v) for v in values]
    case = _case_arg(case)
    if isinstance(case, dict):
        if out is None:
            raise CaseError("case dict: a sweep of a case given as a dict needs out=")
        _os.makedirs(out, exist_ok=True)
        path = _os.path.join(str(out), "case.toml")
        with open(path, "w", encoding="utf-8") as f:
            f.write(case_toml(case))
        case = path
    cmd = [executable(), "sweep", case, "--vary", f"{key}={','.join(values)}",
           "--jobs", str(jobs)]
    for k, v in (set or {}).items():
        cmd += ["--set", f"{k}={_core.toml_literal(v)}"]
    if threads:
        cmd += ["--threads", str(threads)]
    if out is not None:
        cmd += ["--out", str(out)]
    if force:
        cmd.append("--force")
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    table = _sweep_table(p.stdout)
    if p.returncode == 2:
        raise CaseError(p.stderr.strip().removeprefix("granmps: error: "))
    if table is None:
        raise RuntimeError(f"granmps sweep exited {p.returncode}: {p.stderr.strip()}")
    result = read_csv(table)
    if p.returncode != 0:
        raise RuntimeError(f"granmps sweep exited {p.returncode} (table in {table}): "
                           f"{p.stderr.strip()}")
    return result


def _sweep_table(stdout):
    for line in stdout.splitlines():
        if line.startswith("table: "):
            return line[len("table: "):]
    return None


def _case_arg(case):
    return case if isinstance(case, dict) else _path_arg(case)


def _path_arg(p):
    return None if p is None else _os.fspath(p)
