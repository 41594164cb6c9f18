#!/usr/bin/env python3
"""Plots of a granmps run directory, or of a sweep table.

  plot_run.py RUN_DIR [--reference-dir DIR]
      writes RUN_DIR/plots/: front_height.png (front and height against time, normalised for a
      granular column or a dam break), kinetic_energy.png, and profile_<name>.png for every CSV
      in RUN_DIR/profiles/; with the flow regimes (a mu(I) run), the seed's figure set
      (plot_regimes.py): regimes_sections_t<t*>.png, regimes_time.png, interface.png.
  plot_run.py --sweep TABLE.csv [--output PNG]
      runout and final height against aspect ratio, with Lube et al.'s scaling laws.
  plot_run.py --converge TABLE.csv [--output PNG]
      a convergence study (granmps converge): runout and final height against the particles
      across L0 with the Richardson estimates, and the front histories and final surfaces of the
      levels (the level_K run directories beside the table).

Needs only python3-matplotlib and python3-numpy (Debian); draws with the Agg backend, offline.
"""

import argparse
import csv
import json
import math
import sys
import tomllib
from pathlib import Path

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
except ImportError as missing:
    sys.exit(
        f"plot_run.py: the Python module {missing.name} is missing; "
        f"install the Debian package python3-{missing.name} "
        "(apt-get install python3-matplotlib python3-numpy)"
    )

SCRIPT_DIR = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPT_DIR))
import plot_regimes  # noqa: E402  (beside this script)
MARTIN_MOYCE_FRONT = "martin_moyce_1952_front.csv"
MARTIN_MOYCE_HEIGHT = "martin_moyce_1952_height.csv"
LOBOVSKY_FRONT = "lobovsky2014_front_H600.csv"
# Our summary's stop time: kinetic energy below this fraction of its peak.
STOP_FRACTION = "10⁻³"


def fail(message):
    sys.exit(f"plot_run.py: {message}")


def read_csv(path):
    """Columns of a CSV as float arrays keyed by the header; '#' lines are comments and cells
    that are not numbers become NaN."""
    with open(path, newline="") as f:
        rows = [r for r in csv.reader(line for line in f if not line.startswith("#")) if r]
    if not rows:
        fail(f"{path}: no header line")
    header, body = [h.strip() for h in rows[0]], rows[1:]

    def number(cell):
        try:
            return float(cell)
        except ValueError:
            return math.nan

    columns = {}
    for k, name in enumerate(header):
        columns[name] = np.array([number(r[k]) if k < len(r) else math.nan for r in body])
    return columns


def read_json(path):
    if not path.exists():
        return {}
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        print(f"plot_run.py: {path}: {e}; ignored", file=sys.stderr)
        return {}


def gravity(run_dir):
    """|g| from the resolved case file; a tank summary does not carry it."""
    try:
        case = tomllib.loads((run_dir / "case.toml").read_text())
        return math.hypot(*case["gravity"]["vector"])
    except (OSError, KeyError, TypeError, tomllib.TOMLDecodeError):
        return 9.81


def number_in(summary, key):
    v = summary.get(key)
    return float(v) if isinstance(v, (int, float)) and v > 0 else None


# Units spelled in column names (y_m, u_m_s, p_Pa) and how an axis label writes them.
UNIT_SUFFIXES = [
    ("_m_s2", "m/s²"),
    ("_m_s", "m/s"),
    ("_1_s", "1/s"),
    ("_Pa_s", "Pa s"),
    ("_pa_s", "Pa s"),
    ("_Pa", "Pa"),
    ("_pa", "Pa"),
    ("_kg_m3", "kg/m³"),
    ("_m", "m"),
    ("_s", "s"),
]


def split_unit(column):
    """('u', 'm/s') for 'u_m_s'; (column, '-') for a name without a unit suffix."""
    for suffix, unit in UNIT_SUFFIXES:
        if column.endswith(suffix) and len(column) > len(suffix):
            return column[: -len(suffix)], unit
    return column, "-"


def axis_label(column):
    name, unit = split_unit(column)
    return f"{name} ({unit})"


def load_reference(reference_dir, name):
    if reference_dir is None or not (reference_dir / name).exists():
        return None
    return read_csv(reference_dir / name)


def find_reference_dir(explicit):
    if explicit is not None:
        if not explicit.is_dir():
            fail(f"{explicit}: no such reference directory")
        return explicit
    # The repository's copy of the reference data first, then the shared data beside the
    # checkout.
    for candidate in (SCRIPT_DIR.parent / "tests" / "data",
                      SCRIPT_DIR.parent.parent / "shared" / "reference"):
        if candidate.is_dir():
            return candidate
    return None


def time_axis(run_dir, summary, series):
    """The time series' time in the units the run's kind is compared in, and its label."""
    t = series["t_s"]
    kind = summary.get("type")
    t_unit = number_in(summary, "time_unit_s")
    if kind == "column" and t_unit:
        return t / t_unit, "t / √(H₀/g) (-)"
    a = number_in(summary, "column_width_m")
    if kind == "tank" and a:
        return t * math.sqrt(2.0 * gravity(run_dir) / a), "T = t √(2g/a) (-)"
    return t, "t (s)"


def plot_front_height(run_dir, summary, series, reference_dir, out):
    t, t_label = time_axis(run_dir, summary, series)
    front, height = series["front_m"], series["height_m"]
    kind = summary.get("type")
    L0, H0 = number_in(summary, "L0_m"), number_in(summary, "H0_m")
    a, h0 = number_in(summary, "column_width_m"), number_in(summary, "column_height_m")
    fig, (ax_f, ax_h) = plt.subplots(2, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    name = summary.get("case", run_dir.name)
    h_f = number_in(summary, "front_thickness_m")
    front_label = f"front: surface {h_f * 1e3:.3g} mm high" if h_f else "front"
    tip = series.get("tip_m")
    if kind == "column" and L0 and H0 and number_in(summary, "time_unit_s"):
        ax_f.plot(t, (front - L0) / L0, label=front_label)
        if tip is not None:
            ax_f.plot(t, (tip - L0) / L0, ":", label="tip (furthest particle)")
        ax_f.set_ylabel("runout (x_f − L₀) / L₀ (-)")
        ax_h.plot(t, height / L0, label="granmps")
        ax_h.set_ylabel("H / L₀ (-)")
        stop = summary.get("stop_time_star")
        if isinstance(stop, (int, float)):
            for ax in (ax_f, ax_h):
                ax.axvline(stop, color="grey", ls=":",
                           label=f"stop (E_k < {STOP_FRACTION} of peak)")
        title = f"{name}: granular column collapse, a = H₀/L₀ = {H0 / L0:.3g}"
    elif kind == "tank" and a and h0:
        ax_f.plot(t, front / a, label=front_label)
        if tip is not None:
            ax_f.plot(t, tip / a, ":", label="wave tip (furthest particle)")
        ax_f.set_ylabel("Z = x_f / a (-)")
        ax_h.plot(t, height / h0, label="granmps")
        ax_h.set_ylabel("H / H₀ at the back wall (-)")
        square = abs(h0 / a - 1.0) < 0.05  # Lobovsky et al.'s column (n^2 = 1), else n^2 = 2
        ref = load_reference(reference_dir, LOBOVSKY_FRONT if square else MARTIN_MOYCE_FRONT)
        if ref is not None and square:
            # Their t* = t √(g/H) is T / √2 on this axis; Z = x/H from the back wall.
            ax_f.plot(ref["t_star"] * math.sqrt(2.0), ref["Z"], "o", mfc="none",
                      label="Lobovsky et al. (2014), wave tip")
        elif ref is not None:
            ax_f.plot(ref["T"], ref["Z"], "o", mfc="none", label="Martin & Moyce (1952)")
        ref = None if square else load_reference(reference_dir, MARTIN_MOYCE_HEIGHT)
        if ref is not None:
            # Their height is tabled against τ = t √(g/a) = T / √2.
            ax_h.plot(ref["tau"] * math.sqrt(2.0), ref["eta"], "o", mfc="none",
                      label="Martin & Moyce (1952)")
        title = f"{name}: dam break, a = {a:g} m, H₀ = {h0:g} m"
    else:
        ax_f.plot(t, front, label="granmps")
        ax_f.set_ylabel("front x_f (m)")
        ax_h.plot(t, height, label="granmps")
        ax_h.set_ylabel("height H (m)")
        title = f"{name}: front and height"
    # Reference data may run on past the simulated time; the run's span is what is compared.
    if np.isfinite(t).any():
        ax_h.set_xlim(np.nanmin(t), 1.05 * np.nanmax(t))
    ax_f.set_title("front position")
    ax_h.set_title("height")
    ax_h.set_xlabel(t_label)
    for ax in (ax_f, ax_h):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(title)
    fig.savefig(out, dpi=120)
    plt.close(fig)


def plot_kinetic_energy(run_dir, summary, series, out):
    t, t_label = time_axis(run_dir, summary, series)
    ke = series["kinetic_energy"]
    unit = summary.get("kinetic_energy_unit") or ("J/m" if summary.get("dimension") == 2 else "J")
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    # A log axis cannot show the zero energy of the start.
    shown = ke > 0
    ax.semilogy(t[shown], ke[shown], label="kinetic energy")
    ax.set_xlabel(t_label)
    ax.set_ylabel(f"E_k ({unit})")
    ax.set_title(f"{summary.get('case', run_dir.name)}: kinetic energy")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.savefig(out, dpi=120)
    plt.close(fig)


def profile_title(stem):
    """'section_x1.5_t2' -> 'vertical section x = 1.5 L0, t = 2 sqrt(H0/g)'."""
    parts = stem.split("_")
    try:
        where, when = parts[1], parts[2]
        if parts[0] == "section":
            return f"vertical section x = {where[1:]} L0, t = {when[1:]} sqrt(H0/g)"
        return f"horizontal line y = {where[1:]} L0, t = {when[1:]} sqrt(H0/g)"
    except IndexError:
        return stem


def plot_profile(csv_path, out):
    """The profile's quantities against position, one panel per unit. On a vertical section the
    height is the vertical axis (the way velocity profiles are drawn); on a horizontal line x is
    the horizontal axis. The normalised coordinate and the bin counts are not drawn."""
    columns = read_csv(csv_path)
    names = list(columns)
    x_name = names[0]
    x = columns[x_name]
    groups = {}
    for name in names[1:]:
        if name.endswith("_over_L0") or name.endswith("_fraction") or name == "particles":
            continue
        if np.isfinite(columns[name]).any():
            groups.setdefault(split_unit(name)[1], []).append(name)
    if not groups or not np.isfinite(x).any():
        print(f"plot_run.py: {csv_path}: no numeric columns; skipped", file=sys.stderr)
        return False
    vertical = x_name.startswith("y")
    if vertical:
        fig, axes = plt.subplots(1, len(groups), sharey=True, squeeze=False,
                                 figsize=(3.2 + 3.2 * len(groups), 5), constrained_layout=True)
        panels = axes[0, :]
    else:
        fig, axes = plt.subplots(len(groups), 1, sharex=True, squeeze=False,
                                 figsize=(8, 2.0 + 2.6 * len(groups)), constrained_layout=True)
        panels = axes[:, 0]
    for ax, (unit, members) in zip(panels, groups.items()):
        label = ", ".join(split_unit(n)[0] for n in members) + f" ({unit})"
        for name in members:
            if vertical:
                ax.plot(columns[name], x, ".-", label=split_unit(name)[0])
            else:
                ax.plot(x, columns[name], ".-", label=split_unit(name)[0])
        if vertical:
            ax.set_xlabel(label)
            ax.axvline(0.0, color="0.6", lw=0.8)
        else:
            ax.set_ylabel(label)
            ax.axhline(0.0, color="0.6", lw=0.8)
        ax.grid(alpha=0.3)
        ax.legend()
    if vertical:
        panels[0].set_ylabel(axis_label(x_name))
    else:
        panels[-1].set_xlabel(axis_label(x_name))
    fig.suptitle(profile_title(csv_path.stem))
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return True


def plot_run(run_dir, reference_dir):
    if not run_dir.is_dir():
        fail(f"{run_dir}: no such run directory")
    series_file = run_dir / "timeseries.csv"
    if not series_file.exists():
        fail(f"{run_dir}: no timeseries.csv")
    series = read_csv(series_file)
    needed = ["t_s", "front_m", "height_m", "kinetic_energy"]
    absent = [c for c in needed if c not in series]
    if absent:
        fail(f"{series_file}: no column {', '.join(absent)}")
    summary = read_json(run_dir / "summary.json")
    plots = run_dir / "plots"
    plots.mkdir(exist_ok=True)
    written = [plots / "front_height.png", plots / "kinetic_energy.png"]
    plot_front_height(run_dir, summary, series, reference_dir, written[0])
    plot_kinetic_energy(run_dir, summary, series, written[1])
    profiles = run_dir / "profiles"
    if profiles.is_dir():
        for csv_path in sorted(profiles.glob("*.csv")):
            if csv_path.stem.startswith("flowing_fit"):
                continue  # drawn on the sections (plot_regimes)
            out = plots / f"profile_{csv_path.stem}.png"
            if plot_profile(csv_path, out):
                written.append(out)
    written += plot_regimes.plot_all(plt, read_csv, run_dir, plots)
    for path in written:
        print(f"plot_run.py: wrote {path}")


def plot_sweep(table, out):
    if not table.exists():
        fail(f"{table}: no such file")
    columns = read_csv(table)
    needed = ["aspect_ratio", "runout", "final_height_over_L0"]
    absent = [c for c in needed if c not in columns]
    if absent:
        fail(f"{table}: no column {', '.join(absent)}")
    a = columns["aspect_ratio"]
    ok = np.isfinite(a) & (a > 0)
    if not ok.any():
        fail(f"{table}: no row with a positive aspect ratio")
    lo, hi = min(a[ok].min(), 0.5), max(a[ok].max(), 10.0)
    fig, (ax_r, ax_h) = plt.subplots(1, 2, figsize=(11, 4.8), constrained_layout=True)

    ax_r.loglog(a[ok], columns["runout"][ok], "o", label="granmps")
    small = np.geomspace(lo, 1.8, 50)
    large = np.geomspace(2.8, hi, 50)
    ax_r.loglog(small, 1.2 * small, "k--", label="Lube et al.: 1.2 a (a < 1.8)")
    ax_r.loglog(large, 1.9 * large ** (2.0 / 3.0), "k-", label="Lube et al.: 1.9 a^(2/3) (a > 2.8)")
    ax_r.set_xlabel("aspect ratio a = H₀ / L₀ (-)")
    ax_r.set_ylabel("runout (x_∞ − L₀) / L₀ (-)")
    ax_r.set_title("runout")

    ax_h.loglog(a[ok], columns["final_height_over_L0"][ok], "o", label="granmps")
    big = np.geomspace(max(lo, 1.8), max(hi, 2.0), 50)
    ax_h.loglog(big, big ** 0.4, "k-", label="Lube et al.: a^(2/5) (large a)")
    small_h = np.geomspace(lo, min(hi, 1.0), 20)
    ax_h.loglog(small_h, small_h, "k:", label="H_inf = H0 (small a: the top does not fall)")
    ax_h.set_xlabel("aspect ratio a = H₀ / L₀ (-)")
    ax_h.set_ylabel("final height H_∞ / L₀ (-)")
    ax_h.set_title("final height")

    for ax in (ax_r, ax_h):
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    fig.suptitle(f"granular column collapse: {table.stem}")
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"plot_run.py: wrote {out}")


def plot_convergence(table, out):
    if not table.exists():
        fail(f"{table}: no such file")
    with open(table, newline="") as f:
        rows = [r for r in csv.DictReader(f)]
    levels = [r for r in rows if r["level"].isdigit()]
    extra = {r["level"]: r for r in rows if not r["level"].isdigit()}
    if not levels:
        fail(f"{table}: no level rows")

    def num(r, key):
        try:
            return float(r[key])
        except (KeyError, ValueError):
            return math.nan

    across = np.array([num(r, "across_L0") for r in levels])
    fig, axes = plt.subplots(2, 2, figsize=(12, 8.5), constrained_layout=True)
    for ax, key, error, label in (
            (axes[0][0], "runout", "runout_stderr", "runout (x_f − L₀) / L₀ (-)"),
            (axes[0][1], "final_height_over_L0", "height_stderr", "final height H_∞ / L₀ (-)")):
        errors = [num(r, error) for r in levels]
        samples = max(int(num(r, "samples")) if np.isfinite(num(r, "samples")) else 1 for r in levels)
        ax.errorbar(across, [num(r, key) for r in levels],
                    yerr=[e if np.isfinite(e) else 0.0 for e in errors], fmt="o-", capsize=4,
                    label="granmps" if samples == 1 else
                    f"granmps, mean of {samples} realisations ± standard error")
        ax.set_xscale("log")
        rich = num(extra.get("richardson", {}), key)
        order = num(extra.get("observed_order", {}), key)
        if np.isfinite(rich):
            ax.axhline(rich, color="k", ls="--",
                       label=f"Richardson estimate {rich:.3g} (observed order {order:.2f})")
        ax.set_xlabel("particles across L₀, L₀ / l₀ (-)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, which="both")
        ax.legend()
    ax_f, ax_s = axes[1]
    for r in levels:
        run = table.parent / f"level_{r['level']}"
        name = f"{num(r, 'across_L0'):.0f} across"
        # A level of realisations (converge --samples): their mean front and surface, beside
        # the sample_S runs.
        ensemble = (run / "mean_front.csv").exists()
        first = run / "sample_1" if ensemble else run
        summary = read_json(first / "summary.json") if (first / "summary.json").exists() else {}
        L0 = number_in(summary, "L0_m") or number_in(summary, "column_width_m")
        t_unit = number_in(summary, "time_unit_s") or 1.0
        front = run / "mean_front.csv" if ensemble else run / "timeseries.csv"
        if front.exists() and L0:
            series = read_csv(front)
            ax_f.plot(series["t_s"] / t_unit, (series["front_m"] - L0) / L0,
                      label=name + (" (mean)" if ensemble else ""))
        if ensemble:
            surfaces = [run / "mean_surface.csv"] if (run / "mean_surface.csv").exists() else []
        else:
            surfaces = sorted((run / "surface").glob("h_*.csv")) if (run / "surface").is_dir() else []
        if surfaces and L0:
            h = read_csv(surfaces[-1])
            ax_s.plot(h["x_m"] / L0, h["h_m"] / L0, label=name + (" (mean)" if ensemble else ""))
    ax_f.set_xlabel("t / √(H₀/g) (-)" if levels else "t")
    ax_f.set_ylabel("runout (x_f − L₀) / L₀ (-)")
    ax_f.set_title("front histories")
    ax_s.set_xlabel("x / L₀ (-)")
    ax_s.set_ylabel("h / L₀ (-)")
    ax_s.set_title("final surfaces h(x)")
    for ax in (ax_f, ax_s):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle(f"convergence in the spacing: {table.parent.name}")
    fig.savefig(out, dpi=120)
    plt.close(fig)
    print(f"plot_run.py: wrote {out}")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", nargs="?", type=Path, help="granmps run directory")
    parser.add_argument("--reference-dir", type=Path,
                        help="directory with martin_moyce_1952_*.csv "
                             "(default: ../shared/reference beside the checkout)")
    parser.add_argument("--sweep", type=Path, metavar="TABLE.csv",
                        help="plot a sweep table (aspect_ratio,runout,final_height_over_L0)")
    parser.add_argument("--converge", type=Path, metavar="TABLE.csv",
                        help="plot a convergence table (granmps converge)")
    parser.add_argument("--output", type=Path, metavar="PNG",
                        help="figure of --sweep or --converge (default: TABLE.png beside it)")
    args = parser.parse_args()
    if args.sweep is not None or args.converge is not None:
        if args.run_dir is not None or (args.sweep is not None and args.converge is not None):
            parser.error("give one of RUN_DIR, --sweep TABLE.csv and --converge TABLE.csv")
        if args.sweep is not None:
            plot_sweep(args.sweep, args.output or args.sweep.with_suffix(".png"))
        else:
            plot_convergence(args.converge, args.output or args.converge.with_suffix(".png"))
    elif args.run_dir is not None:
        if args.output is not None:
            parser.error("--output goes with --sweep or --converge")
        plot_run(args.run_dir, find_reference_dir(args.reference_dir))
    else:
        parser.error("give RUN_DIR or --sweep TABLE.csv")


if __name__ == "__main__":
    main()
