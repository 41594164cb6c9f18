"""A run directory as numpy arrays: summary.json, timeseries.csv, the VTU frames (read by the
command's own reader, granmps._core.read_frame), the profiles on sections and lines, and the
free surface h(x). The layout of a run directory is described in docs/python.md."""

import json
import os
import re

import numpy as np

from . import _core


class RunDirectoryError(OSError):
    """A run directory, or a file in it, that is missing, truncated or malformed; the message
    names the file."""


def read_csv(path):
    """A CSV table that granmps wrote (a header line of names, then a row per line) as a numpy
    structured array: a float64 field per numeric column (an empty value is nan), a str field
    per column of text (a sweep's status)."""
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except FileNotFoundError:
        raise RunDirectoryError(f"{path}: no such file") from None
    header, _, body = text.partition("\n")
    names = [n.strip() for n in header.split(",")]
    if not _ or not all(names):
        raise RunDirectoryError(f"{path}: no header line of column names")
    rows = [line.split(",") for line in body.splitlines() if line]
    if text and not text.endswith("\n"):
        raise RunDirectoryError(f"{path}: the last line is not complete; is it truncated?")
    bad = [k for k, r in enumerate(rows) if len(r) != len(names)]
    if bad:
        raise RunDirectoryError(f"{path}: row {bad[0] + 1} has {len(rows[bad[0]])} values under "
                                f"{len(names)} column names; is it truncated?")
    columns = list(zip(*rows)) if rows else [()] * len(names)
    values = []
    for column in columns:
        try:
            values.append(np.array([float(v) if v else np.nan for v in column], np.float64))
        except ValueError:
            values.append(np.array(column, dtype=str))
    table = np.empty(len(rows), dtype=[(n, v.dtype) for n, v in zip(names, values)])
    for n, v in zip(names, values):
        table[n] = v
    return table


class Frame:
    """One VTU frame: .time (s), .position and .velocity ((n, D) m and m/s), .pressure (Pa),
    .tau_xy (Pa), .shear_rate (|gamma|, 1/s), .I, .mu, .eta (Pa s), .phi, .kind (int32: 0
    material, 1 wall, 2 dummy) and every other field by name: frame["acceleration"]. The arrays
    are the reader's own storage, not copies."""

    def __init__(self, file, dimension):
        self.file = os.fspath(file)
        try:
            data = _core.read_frame(self.file)
        except RuntimeError as e:
            raise RunDirectoryError(str(e)) from None
        self.time = data.pop("time")
        self.dimension = dimension
        self._fields = data

    @property
    def names(self):
        """The fields of the frame ("points" is the positions)."""
        return sorted(self._fields)

    def __getitem__(self, name):
        a = self._fields[name]
        return a[:, :self.dimension] if a.ndim == 2 else a

    def __contains__(self, name):
        return name in self._fields

    def __len__(self):
        return len(self._fields["points"])

    @property
    def position(self):
        return self["points"]

    @property
    def kind(self):
        return self._fields["kind"].astype(np.int32)

    @property
    def material(self):
        """Mask of the material's particles (not walls or dummies)."""
        return self._fields["kind"] == 0

    def __getattr__(self, name):
        fields = self.__dict__.get("_fields", {})
        if name in fields:
            return self[name]
        raise AttributeError(f"{self.file}: the frame has no field {name!r} "
                             f"(it has {', '.join(sorted(fields))})")


_PROFILE = re.compile(r"^(section|wall_section|line)_([xy])(-?[0-9.e+-]+)_t(-?[0-9.e+-]+)\.csv$")


class Run:
    """A run directory, from granmps.run or read from disk: Run("runs/column_a1.25")."""

    def __init__(self, run_dir):
        self.dir = os.fspath(run_dir)
        if not os.path.isdir(self.dir):
            raise RunDirectoryError(f"{self.dir}: no such run directory")
        self._summary = None

    def __repr__(self):
        return f"granmps.Run({self.dir!r})"

    def _path(self, *parts):
        return os.path.join(self.dir, *parts)

    @property
    def summary(self):
        """summary.json as a dict (its units are in the key names: _m, _s, ...)."""
        if self._summary is None:
            path = self._path("summary.json")
            try:
                with open(path, encoding="utf-8") as f:
                    self._summary = json.load(f)
            except FileNotFoundError:
                raise RunDirectoryError(f"{path}: no such file; did the run start?") from None
            except json.JSONDecodeError as e:
                raise RunDirectoryError(f"{path}: not JSON ({e}); is it truncated?") from None
        return self._summary

    @property
    def case(self):
        """The run's resolved case (case.toml) as granmps.check returns it: .value("key")."""
        from . import check
        path = self._path("case.toml")
        if not os.path.exists(path):
            raise RunDirectoryError(f"{path}: no such file; did the run start?")
        return check(path)

    @property
    def dimension(self):
        return int(self.summary["dimension"])

    @property
    def timeseries(self):
        """timeseries.csv as a numpy structured array (t_s, dt_s, front_m, height_m, ...)."""
        return read_csv(self._path("timeseries.csv"))

    def timeseries_frame(self):
        """timeseries.csv as a pandas DataFrame (pandas must be installed)."""
        import pandas
        return pandas.DataFrame(self.timeseries)

    def _series(self):
        path = self._path("frames.pvd")
        if not os.path.exists(path):
            raise RunDirectoryError(f"{path}: no such file; did the run write a frame?")
        try:
            return _core.read_pvd(path)
        except RuntimeError as e:
            raise RunDirectoryError(str(e)) from None

    @property
    def frames(self):
        """The frames' times, s (frame(i) reads the i-th)."""
        return np.array([t for t, _ in self._series()])

    def frame(self, i):
        """The i-th frame (negative i counts from the last) as a Frame."""
        series = self._series()
        try:
            _, file = series[i]
        except IndexError:
            raise IndexError(f"{self.dir}: frame {i} of {len(series)}") from None
        return Frame(self._path(file), self.dimension)

    def surface(self, i):
        """The free surface h(x) at the i-th frame: x_m, h_m (3D with a width: also h_mid_m and
        h_wall_m), from surface/h_NNNNN.csv (column cases)."""
        return read_csv(self._path("surface", f"h_{self._frame_index(i):05d}.csv"))

    @property
    def regimes(self):
        """regimes.csv (a mu(I) material): at each time-series row, each region's particles, area (2D,
        m^2) or volume (3D, m^3), tau_xy, |tau_xy|/p and speed, mean and spread."""
        return read_csv(self._path("regimes.csv"))

    def interface(self, i):
        """The static-flowing interface at the i-th frame: x_m, x_over_L0, h_m (surface),
        y_interface_m, flowing_thickness_m, from interface/interface_NNNNN.csv."""
        return read_csv(self._path("interface", f"interface_{self._frame_index(i):05d}.csv"))

    def grid(self, i):
        """The fields coarse-grained on the grid at the i-th frame (grid.write), one row a node:
        x_m, y_m, u_m_s, v_m_s, speed_m_s, p_Pa, tau_xy_Pa, shear_rate_1_s, I, mu,
        solid_fraction, fill, density_kg_m3 (nan outside the material), from
        grid/grid_NNNNN.csv; summary["grid"] gives its nodes, spacing and kernel."""
        return read_csv(self._path("grid", f"grid_{self._frame_index(i):05d}.csv"))

    def grid_image(self, i):
        """The grid at the i-th frame as images: {name: array of shape (ny, nx)}, row k at
        y = origin + k spacing, column m at x = origin + m spacing (as matplotlib's imshow
        with origin="lower" draws them; nan outside the material)."""
        g = self.grid(i)
        nx, ny = self.summary["grid"]["nodes"]
        if len(g) != nx * ny:
            raise RunDirectoryError(f"{self.dir}: grid frame {i} has {len(g)} nodes, the "
                                    f"summary {nx} x {ny}")
        # x runs fastest in the file (the VTI's order).
        return {n: g[n].reshape(ny, nx) for n in g.dtype.names}

    def _frame_index(self, i):
        n = len(self._series())
        k = i + n if i < 0 else i
        if not 0 <= k < n:
            raise IndexError(f"{self.dir}: frame {i} of {n}")
        return k

    def profiles(self):
        """The profiles written: a list of (kind, position, t_star, file), kind "section" (at
        x/L0), "wall_section" (3D, beside the side walls) or "line" (at y/L0), t_star =
        t/sqrt(H0/g)."""
        folder = self._path("profiles")
        if not os.path.isdir(folder):
            return []
        out = []
        for name in sorted(os.listdir(folder)):
            m = _PROFILE.match(name)
            if m:
                out.append((m.group(1), float(m.group(3)), float(m.group(4)),
                            os.path.join(folder, name)))
        return out

    def profile_times(self, kind="section"):
        """The times t* = t/sqrt(H0/g) at which profiles of this kind were written, sorted."""
        return sorted({t for k, _, t, _ in self.profiles() if k == kind})

    def profile(self, kind, position, time):
        """The profile of kind "section", "wall_section" or "line" nearest to position (x/L0 for
        a section, y/L0 for a line) and time (t/sqrt(H0/g)), as a structured array (y_m,
        y_over_L0, u_m_s, v_m_s, tau_xy_Pa, p_Pa, particles, ...). Raises KeyError when none
        lies within 1% of the position and the time (the names round them to 3 digits)."""
        candidates = [p for p in self.profiles() if p[0] == kind]
        near = [p for p in candidates
                if abs(p[1] - position) <= 0.01 * max(abs(position), 1.0)
                and abs(p[2] - time) <= 0.01 * max(abs(time), 1.0)]
        if not near:
            have = ", ".join(f"({p[1]:g}, t*={p[2]:g})" for p in candidates) or "none"
            raise KeyError(f"{self.dir}: no {kind} profile at {position:g}, t* = {time:g} "
                           f"(there are: {have})")
        best = min(near, key=lambda p: (abs(p[1] - position), abs(p[2] - time)))
        return read_csv(best[3])
