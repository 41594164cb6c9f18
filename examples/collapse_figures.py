"""The source paper's figure set for a granular column collapse, drawn from Python with granmps.

Five PNGs, from the profiles and frames a column run writes:

  sections_u.png    horizontal velocity u(y) on each vertical section (x/L0 of column.sections),
                    one curve per profile time t* = t / sqrt(H0/g) (column.profile_times), with the
                    flow regimes of the latest time shaded: quasi-static core, flowing layer and
                    free-falling top (a bin's fraction of the regime > 0.5)
  sections_v.png    vertical velocity v(y) on the same sections
  sections_tau.png  shear stress tau_xy(y) on the same sections
  lines_tau.png     tau_xy(x) along the horizontal lines (y/L0 of column.lines)
  surface.png       the free surface h(x) at several frames and the front's history

Run a case and draw its figures (the case's keys can be changed with --set, as TOML values):

    python3 examples/collapse_figures.py --case cases/column_a1.25.toml \\
        --out-run runs/column_a1.25_py --set numerics.spacing=0.0025 --threads 2

or draw the figures of a run directory that exists already:

    python3 examples/collapse_figures.py --run runs/column_a1.25 --figures /tmp/figures

A profile time the run did not reach (or wrote no file for) is skipped with a note.
"""

import argparse
import os
import sys
import tomllib

# granmps first: in an interpreter without numpy of its own (pyenv's), importing it makes
# Debian's numpy and matplotlib reachable (docs/python.md, Set-up).
import granmps

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# The labels and colours of scripts/plot_regimes.py, the project's own regime figures.
REGIMES = ["quasi_static", "flowing", "free_fall"]
LABELS = {"quasi_static": "quasi-static core", "flowing": "flowing layer",
          "free_fall": "free-falling top"}
COLOURS = {"quasi_static": "#4c72b0", "flowing": "#dd8452", "free_fall": "#55a868"}
T_STAR = "t / √(H₀/g)"


def shade_regimes(ax, profile, along):
    """Shades the bins where a regime's fraction is over 0.5: horizontal bands on a section
    (along = "y_over_L0"), vertical ones on a line ("x_over_L0"). Returns the regimes shaded."""
    centres = profile[along]
    half = 0.5 * (float(np.min(np.diff(centres))) if len(centres) > 1 else 0.1)  # bins: even
    span = ax.axhspan if along == "y_over_L0" else ax.axvspan
    shaded = set()
    for regime in REGIMES:
        for k in np.flatnonzero(profile[f"{regime}_fraction"] > 0.5):
            span(centres[k] - half, centres[k] + half, color=COLOURS[regime], alpha=0.18, lw=0,
                 zorder=0)
            shaded.add(regime)
    return shaded


def profile_figure(run, kind, positions, times, column, label, name, figures):
    """One panel per section (kind "section") or line (kind "line"), one curve per time."""
    along = "y_over_L0" if kind == "section" else "x_over_L0"
    fig, axes = plt.subplots(1, len(positions), squeeze=False, sharey=True,
                             figsize=(2.5 + 3.2 * len(positions), 5), constrained_layout=True)
    colours = plt.get_cmap("viridis")(np.linspace(0.0, 0.85, max(len(times), 1)))
    shaded = set()
    for ax, position in zip(axes[0], positions):
        latest = None
        for colour, t_star in zip(colours, times):
            try:
                p = run.profile(kind, position, t_star)
            except KeyError:
                print(f"note: no {kind} profile at {position:g} L0 for t* = {t_star:g}; skipped")
                continue
            if len(p) == 0:
                continue  # no material on it yet
            x, y = (p[column], p[along]) if kind == "section" else (p[along], p[column])
            ax.plot(x, y, ".-", color=colour, ms=3, lw=1.0, label=f"t* = {t_star:g}")
            latest = (p, t_star)
        note = "no material" if latest is None else f"shading: t* = {latest[1]:g}"
        if latest is not None:
            shaded |= shade_regimes(ax, latest[0], along)
        ax.text(0.02, 0.98, note, transform=ax.transAxes, va="top", fontsize=8, color="0.3")
        if kind == "section":
            ax.axvline(0.0, color="0.6", lw=0.8)
            ax.set_xlabel(label)
            ax.set_title(f"section x = {position:g} L0", fontsize=10)
        else:
            ax.axhline(0.0, color="0.6", lw=0.8)
            ax.set_xlabel("x / L0 (-)")
            ax.set_title(f"line y = {position:g} L0", fontsize=10)
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("y / L0 (-)" if kind == "section" else label)
    curves = {}  # one legend entry per time, from whichever panel has it
    for ax in axes[0]:
        curves.update(zip(*reversed(ax.get_legend_handles_labels())))
    handles = list(curves.values()) + [Patch(color=COLOURS[r], alpha=0.35, label=LABELS[r]) for r in REGIMES
                if r in shaded]
    if handles:
        fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=6,
                   fontsize=9)
    return save(fig, figures, name)


def surface_figure(run, figures, count=6):
    """h(x)/L0 at up to `count` frames, and the front's runout (x_f - L0)/L0 against t*."""
    s = run.summary
    L0, unit = s["L0_m"], s["time_unit_s"]
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5), constrained_layout=True)
    times = run.frames
    picks = np.unique(np.linspace(0, len(times) - 1, min(count, len(times))).round().astype(int))
    cmap = plt.get_cmap("viridis")
    for i in picks:
        h = run.surface(int(i))
        t_star = times[i] / unit
        a.plot(h["x_m"] / L0, h["h_m"] / L0, color=cmap(i / max(len(times) - 1, 1)),
               label=f"t* = {t_star:.2f}")
    a.set_xlabel("x / L0 (-)")
    a.set_ylabel("h / L0 (-)")
    a.set_title("free surface h(x)", fontsize=10)
    a.legend(fontsize=8)
    ts = run.timeseries
    b.plot(ts["t_s"] / unit, (ts["front_m"] - L0) / L0, "k-")
    b.set_xlabel(f"t* = {T_STAR} (-)")
    b.set_ylabel("(x_f - L0) / L0 (-)")
    b.set_title("front position", fontsize=10)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    return save(fig, figures, "surface.png")


def save(fig, figures, name):
    path = os.path.join(figures, name)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
    print(path)
    return path


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", metavar="DIR", help="draw an existing run directory (no run)")
    ap.add_argument("--case", default=os.path.join(ROOT, "cases", "column_a1.25.toml"),
                    help="the case to run (default: cases/column_a1.25.toml of the repository)")
    ap.add_argument("--out-run", metavar="DIR", default=os.path.join("runs", "column_a1.25_py"),
                    help="the run directory to write (default: runs/column_a1.25_py)")
    ap.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                    help="override a case key, the value in TOML (repeatable)")
    ap.add_argument("--threads", type=int, default=0, help="OpenMP threads (0: the default)")
    ap.add_argument("--force", action="store_true", help="overwrite --out-run if it exists")
    ap.add_argument("--figures", metavar="DIR", help="where the PNGs go "
                    "(default: <run dir>/python_figures)")
    args = ap.parse_args(argv)
    overrides = {}
    for item in args.set:
        key, eq, value = item.partition("=")
        if not eq:
            ap.error(f"--set {item}: expected KEY=VALUE")
        try:
            overrides[key.strip()] = tomllib.loads("v = " + value)["v"]
        except tomllib.TOMLDecodeError as e:
            ap.error(f"--set {item}: the value is not TOML ({e})")
    return args, overrides


def main(argv=None):
    args, overrides = parse_args(argv)
    try:
        if args.run:
            run = granmps.Run(args.run)
        else:
            run = granmps.run(args.case, out=args.out_run, set=overrides, threads=args.threads,
                              force=args.force, quiet=True)
        # The run directory's resolved case names the sections, lines and profile times.
        case = run.case
    except (granmps.CaseError, granmps.StepFailure, OSError, RuntimeError) as e:
        sys.exit(f"collapse_figures: {e}")
    print(f"run {run.dir}: status {run.summary['status']}")
    figures = args.figures or os.path.join(run.dir, "python_figures")
    os.makedirs(figures, exist_ok=True)
    sections = case.value("column.sections")
    lines = case.value("column.lines")
    written = run.profile_times("section")  # the t* that have profile files
    times = []
    for t_star in case.value("column.profile_times"):
        if any(abs(t - t_star) <= 0.01 * max(t_star, 1.0) for t in written):
            times.append(t_star)
        else:
            print(f"note: no profiles at t* = {t_star:g} (the run reached "
                  f"t* = {run.summary['simulated_seconds'] / run.summary['time_unit_s']:.3g}); "
                  "skipped")
    profile_figure(run, "section", sections, times, "u_m_s", "u (m/s)", "sections_u.png", figures)
    profile_figure(run, "section", sections, times, "v_m_s", "v (m/s)", "sections_v.png", figures)
    profile_figure(run, "section", sections, times, "tau_xy_Pa", "tau_xy (Pa)",
                   "sections_tau.png", figures)
    profile_figure(run, "line", lines, times, "tau_xy_Pa", "tau_xy (Pa)", "lines_tau.png",
                   figures)
    surface_figure(run, figures)


if __name__ == "__main__":
    main()
