"""granmps.Run: a run directory read as numpy arrays, checked against the files themselves, and
the errors for a missing or truncated one."""

import csv
import json
import os
import re
import shutil

import numpy as np
import pytest
from pathlib import Path

import granmps
from conftest import CASE, COARSE


def vtu_arrays(path):
    """The point arrays of a VTU file that write_vtu wrote (raw appended binary, UInt64 headers),
    parsed here without granmps's reader: the test's independent reading of the format."""
    raw = Path(path).read_bytes()
    start = raw.index(b'<AppendedData encoding="raw">') + len(b'<AppendedData encoding="raw">')
    start = raw.index(b"_", start) + 1
    header = raw[:start].decode()
    types = {"Float64": np.float64, "Int32": np.int32, "Int64": np.int64, "UInt8": np.uint8}
    out = {}
    for m in re.finditer(r"<DataArray ([^>]*)>", header):
        attrs = dict(re.findall(r'(\w+)="([^"]*)"', m.group(1)))
        offset = start + int(attrs["offset"])
        nbytes = int(np.frombuffer(raw, np.uint64, 1, offset)[0])
        a = np.frombuffer(raw, types[attrs["type"]], nbytes // np.dtype(types[attrs["type"]]).itemsize,
                          offset + 8)
        k = int(attrs.get("NumberOfComponents", "1"))
        out[attrs.get("Name", "?")] = a.reshape(-1, k) if k > 1 else a
    return out


def test_frames_are_the_vtu_files(python_run):
    times = python_run.frames
    assert times[0] == 0.0 and np.all(np.diff(times) > 0)
    assert times[-1] == pytest.approx(COARSE["case.end_time"])
    for i in [0, len(times) // 2, -1]:
        f = python_run.frame(i)
        files = sorted(os.listdir(os.path.join(python_run.dir, "frames")))
        ref = vtu_arrays(os.path.join(python_run.dir, "frames", files[i]))
        assert f.time == times[i]
        assert np.array_equal(f.position, ref["Points"][:, :2])
        assert np.array_equal(f.velocity, ref["velocity"][:, :2])
        for name in ["pressure", "tau_xy", "shear_rate", "I", "mu", "eta", "phi"]:
            assert np.array_equal(getattr(f, name), ref[name]), name
        assert np.array_equal(f.kind, ref["kind"])
        assert f.material.sum() == python_run.summary["fluid_particles"]
        assert len(f) == len(ref["Points"])
    with pytest.raises(AttributeError, match="no field 'speed_of_light'"):
        python_run.frame(0).speed_of_light
    with pytest.raises(IndexError):
        python_run.frame(len(times))


def test_timeseries_is_the_csv(python_run):
    ts = python_run.timeseries
    with open(os.path.join(python_run.dir, "timeseries.csv")) as f:
        rows = list(csv.reader(f))
    assert list(ts.dtype.names) == rows[0]
    assert len(ts) == len(rows) - 1
    for name in ["t_s", "front_m", "height_m", "kinetic_energy"]:
        k = rows[0].index(name)
        assert np.array_equal(ts[name], np.array([float(r[k]) for r in rows[1:]]))
    # The summary's front is the last row's.
    assert ts["front_m"][-1] == python_run.summary["front_m"]


def test_timeseries_frame_with_pandas(python_run):
    pandas = pytest.importorskip("pandas")
    df = python_run.timeseries_frame()
    assert isinstance(df, pandas.DataFrame) and len(df) == len(python_run.timeseries)


def test_profiles_on_sections_and_lines(python_run):
    kinds = {(k, pos) for k, pos, _, _ in python_run.profiles()}
    sections = granmps.check(CASE).value("column.sections")
    assert {("section", x) for x in sections} <= kinds
    p = python_run.profile("section", 1.0, 1.0)
    assert {"y_m", "u_m_s", "v_m_s", "tau_xy_Pa", "p_Pa"} <= set(p.dtype.names)
    L0 = python_run.summary["L0_m"]
    assert np.allclose(p["y_over_L0"], p["y_m"] / L0)
    line = python_run.profile("line", 0.1, 1.0)
    assert "x_m" in line.dtype.names
    with pytest.raises(KeyError, match="there are"):
        python_run.profile("section", 7.0, 1.0)


def test_surface_of_a_frame(python_run):
    h = python_run.surface(-1)
    assert set(h.dtype.names) == {"x_m", "h_m"}
    assert np.all(np.diff(h["x_m"]) > 0) and np.all(h["h_m"] > 0)
    # The initial surface is the column's top, H0, over [0, L0] (to the bin's spacing).
    h0 = python_run.surface(0)
    s = python_run.summary
    inside = h0["x_m"] < s["L0_m"]
    assert np.all(np.abs(h0["h_m"][inside] - s["H0_m"]) <= s["spacing_m"])


def test_regimes_and_interface(python_run):
    regimes = python_run.regimes
    assert np.array_equal(regimes["t_s"], python_run.timeseries["t_s"])  # a row a time-series row
    # Every material particle is in one region at every output time.
    total = (regimes["quasi_static_particles"] + regimes["flowing_particles"] +
             regimes["free_fall_particles"])
    assert np.all(total == python_run.summary["fluid_particles"])
    i = python_run.interface(-1)
    assert np.all(i["y_interface_m"] <= i["h_m"] + 1e-12)
    assert np.allclose(i["flowing_thickness_m"], i["h_m"] - i["y_interface_m"])


def test_grid_fields(tmp_path):
    # The grid is off in the shared coarse run (COARSE); one short run writes it.
    r = granmps.run(CASE, out=tmp_path / "grid", set={**COARSE, "grid.write": True,
                                                      "case.end_time": 0.02},
                    threads=1, quiet=True)
    g = r.grid(-1)
    nx, ny = r.summary["grid"]["nodes"]
    assert len(g) == nx * ny
    assert {"x_m", "y_m", "u_m_s", "solid_fraction"} <= set(g.dtype.names)
    with pytest.raises(IndexError):
        r.grid(len(r.frames))
    image = r.grid_image(-1)
    spacing = r.summary["grid"]["spacing_m"]
    x0, y0 = r.summary["grid"]["origin_m"]
    assert image["u_m_s"].shape == (ny, nx)
    assert np.allclose(image["x_m"][0], x0 + spacing * np.arange(nx))
    assert np.allclose(image["y_m"][:, 0], y0 + spacing * np.arange(ny))


def test_a_missing_run_directory(tmp_path):
    with pytest.raises(granmps.RunDirectoryError, match="no such run directory"):
        granmps.Run(tmp_path / "nothing")
    empty = granmps.Run(tmp_path)
    with pytest.raises(granmps.RunDirectoryError, match="summary.json"):
        empty.summary
    with pytest.raises(granmps.RunDirectoryError, match="frames.pvd"):
        empty.frames
    with pytest.raises(granmps.RunDirectoryError, match="timeseries.csv"):
        empty.timeseries


@pytest.fixture
def truncated(python_run, tmp_path):
    """A copy of the run whose files are cut short, as a killed writer on a full disk leaves
    them (granmps writes atomically; a copy or a transfer can still truncate)."""
    d = tmp_path / "truncated"
    shutil.copytree(python_run.dir, d)
    return d


def cut(path, keep):
    data = Path(path).read_bytes()
    Path(path).write_bytes(data[:int(len(data) * keep)])


def test_a_truncated_summary(truncated):
    cut(truncated / "summary.json", 0.5)
    with pytest.raises(granmps.RunDirectoryError, match="summary.json.*truncated"):
        granmps.Run(truncated).summary


def test_a_truncated_timeseries(truncated):
    path = truncated / "timeseries.csv"
    text = path.read_text()
    path.write_text(text[:text.rindex(",")])  # the last row loses its last value
    with pytest.raises(granmps.RunDirectoryError, match="timeseries.csv"):
        granmps.Run(truncated).timeseries


def test_a_truncated_frame(truncated):
    frames = sorted((truncated / "frames").iterdir())
    cut(frames[-1], 0.7)
    r = granmps.Run(truncated)
    with pytest.raises(granmps.RunDirectoryError, match=frames[-1].name):
        r.frame(-1)
    assert len(r.frame(0)) > 0  # the others still read


def test_a_truncated_series(truncated):
    cut(truncated / "frames.pvd", 0.5)
    with pytest.raises(granmps.RunDirectoryError, match="frames.pvd"):
        granmps.Run(truncated).frames


def test_sweep_returns_the_table(tmp_path):
    out = tmp_path / "sweep"
    table = granmps.sweep(CASE, vary={"column.aspect_ratio": [1.0, 2.0]},
                          set={**COARSE, "case.end_time": 0.05}, threads=1, out=out)
    assert len(table) == 2
    assert "runout" in table.dtype.names
    for row, a in zip(table, [1.0, 2.0]):
        assert row["column.aspect_ratio"] == a and row["status"] == "completed"
        summary = json.loads((out / f"column.aspect_ratio_{a!r}" / "summary.json").read_text())
        assert row["runout"] == pytest.approx(summary["runout"], rel=1e-6)


def test_sweep_of_a_bad_value_runs_nothing(tmp_path):
    with pytest.raises(granmps.CaseError, match="aspect_ratio"):
        granmps.sweep(CASE, vary={"column.aspect_ratio": [1.0, -2.0]}, set=COARSE,
                      out=tmp_path / "bad")
