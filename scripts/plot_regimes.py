"""The seed paper's figure set from a run's flow regimes (docs/method.md, Flow regimes), used by
plot_run.py:

  regimes_sections_t<t*>.png  on each vertical section, u(y) and tau_xy(y) with the bins shaded by
                              their majority regime (quasi-static core, flowing layer, free-falling
                              top) and the flowing layer's straight-line fit with its R^2
  regimes_time.png            each region's size and mean |tau_xy| against t*
  interface.png               the static-flowing interface y_i(x) and the surface h(x) at the frames
"""

import re

import numpy as np
from matplotlib.patches import Patch

REGIMES = ["quasi_static", "flowing", "free_fall"]
LABELS = {"quasi_static": "quasi-static core", "flowing": "flowing layer",
          "free_fall": "free-falling top"}
COLOURS = {"quasi_static": "#4c72b0", "flowing": "#dd8452", "free_fall": "#55a868"}


def shade(ax, y, columns, height):
    """Bands one bin high, coloured by the bin's majority regime; the regimes present."""
    fractions = [columns.get(f"{r}_fraction") for r in REGIMES]
    if any(f is None for f in fractions):
        return set()
    stack = np.vstack(fractions)
    present = set()
    for yi, k, total in zip(y, np.argmax(stack, axis=0), stack.sum(axis=0)):
        if total > 0:
            ax.axhspan(yi - 0.5 * height, yi + 0.5 * height, color=COLOURS[REGIMES[k]],
                       alpha=0.22, lw=0)
            present.add(REGIMES[k])
    return present


def legend_patches(present):
    return [Patch(color=COLOURS[r], alpha=0.4, label=LABELS[r]) for r in REGIMES if r in present]


def plot_sections(plt, read_csv, run_dir, plots):
    """One figure per profile time: the sections side by side, velocity above, stress below."""
    profiles = run_dir / "profiles"
    by_time = {}
    for path in profiles.glob("section_x*_t*.csv"):
        m = re.fullmatch(r"section_x([0-9.e+-]+)_t([0-9.e+-]+)", path.stem)
        if m:
            by_time.setdefault(m.group(2), []).append((float(m.group(1)), path))
    written = []
    for when, sections in sorted(by_time.items(), key=lambda kv: float(kv[0])):
        sections.sort()
        fit_file = profiles / f"flowing_fit_t{when}.csv"
        fits = read_csv(fit_file) if fit_file.exists() else None
        fig, axes = plt.subplots(2, len(sections), sharey=True, squeeze=False,
                                 figsize=(2.0 + 2.8 * len(sections), 8), constrained_layout=True)
        present = set()
        for col, (x_over_L0, path) in enumerate(sections):
            c = read_csv(path)
            y = c["y_m"]
            height = float(np.min(np.diff(y))) if len(y) > 1 else 1e-3
            top, bottom = axes[0, col], axes[1, col]
            for ax in (top, bottom):
                present |= shade(ax, y, c, height)
                ax.grid(alpha=0.3)
            top.plot(c["u_m_s"], y, "k.-", ms=3, lw=0.8, label="u")
            top.plot(c["v_m_s"], y, ".-", color="0.5", ms=3, lw=0.8, label="v")
            title = f"x = {x_over_L0:g} L0"
            if fits is not None:
                k = int(np.argmin(np.abs(fits["x_over_L0"] - x_over_L0)))
                if np.isfinite(fits["slope_1_s"][k]):
                    yy = np.linspace(fits["y_interface_m"][k], fits["h_m"][k], 20)
                    top.plot(fits["intercept_m_s"][k] + fits["slope_1_s"][k] * yy, yy, "r-",
                             lw=1.5, label="flowing layer fit")
                    title += f"\nR² = {fits['r_squared'][k]:.3f}"
            top.set_title(title, fontsize=10)
            top.set_xlabel("velocity (m/s)")
            bottom.plot(c["tau_xy_Pa"], y, "k.-", ms=3, lw=0.8)
            bottom.axvline(0.0, color="0.6", lw=0.8)
            bottom.set_xlabel("tau_xy (Pa)")
        axes[0, 0].set_ylabel("y (m)")
        axes[1, 0].set_ylabel("y (m)")
        handles, _ = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles=handles + legend_patches(present), loc="lower center",
                   bbox_to_anchor=(0.5, -0.06), ncol=6, fontsize=9)
        fig.suptitle(f"velocity and shear stress on vertical sections, t = {when} √(H₀/g)")
        out = plots / f"regimes_sections_t{when}.png"
        fig.savefig(out, dpi=120, bbox_inches="tight")
        plt.close(fig)
        written.append(out)
    return written


def plot_time(plt, read_csv, run_dir, plots):
    """Each region's size and mean |tau_xy| over time; the stress smoothed over 0.1 t*, as the
    `granmps regimes` table averages it (a step's stress carries the pressure's noise)."""
    r = read_csv(run_dir / "regimes.csv")
    t = r["t_star"]
    size_column = next((c for c in r if c.startswith("quasi_static_") and
                        (c.endswith("_area_m2") or c.endswith("_volume_m3"))), None)
    unit = "m³" if size_column and size_column.endswith("_m3") else "m² per m"
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    for name in REGIMES:
        size = r.get(size_column.replace("quasi_static", name)) if size_column else None
        if size is not None:
            a.plot(t, size, color=COLOURS[name], label=LABELS[name])
        tau = r[f"{name}_abs_tau_xy_mean_Pa"]
        b.plot(t, tau, color=COLOURS[name], alpha=0.25, lw=0.6)
        if len(t) > 2:
            dt = float(np.nanmedian(np.diff(t)))
            n = max(1, int(round(0.1 / dt))) if dt > 0 else 1
            ok = np.isfinite(tau)
            smooth = np.convolve(np.where(ok, tau, 0.0), np.ones(n), "same") / np.maximum(
                np.convolve(ok.astype(float), np.ones(n), "same"), 1e-12)
            smooth[np.convolve(ok.astype(float), np.ones(n), "same") < 0.5] = np.nan
            b.plot(t, smooth, color=COLOURS[name], lw=1.8, label=LABELS[name])
    a.set_ylabel(f"region size ({unit})")
    b.set_ylabel("mean |tau_xy| (Pa)")
    b.set_xlabel("t / √(H₀/g) (-)")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("flow regimes over time (thin: each step; thick: mean over 0.1 t*)")
    out = plots / "regimes_time.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return [out]


def plot_interface(plt, read_csv, run_dir, plots):
    files = sorted((run_dir / "interface").glob("interface_*.csv"))
    if not files:
        return []
    fig, ax = plt.subplots(figsize=(9, 5), constrained_layout=True)
    cmap = plt.get_cmap("viridis")
    tables = [read_csv(f) for f in files]
    tables = [c for c in tables if len(c["x_m"]) > 0]
    if not tables:
        plt.close(fig)
        return []
    t_end = max(float(c["t_star"][0]) for c in tables) or 1.0
    for c in tables:
        colour = cmap(float(c["t_star"][0]) / t_end)
        ax.plot(c["x_over_L0"], c["h_m"], "--", color=colour, lw=0.7)
        ax.plot(c["x_over_L0"], c["y_interface_m"], "-", color=colour, lw=1.4)
    mappable = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0.0, t_end))
    fig.colorbar(mappable, ax=ax, label="t / √(H₀/g) (-)")
    ax.set_xlabel("x / L0 (-)")
    ax.set_ylabel("height (m)")
    ax.set_title("static-flowing interface y_i(x) (solid) under the surface h(x) (dashed)")
    ax.grid(alpha=0.3)
    out = plots / "interface.png"
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return [out]


def plot_all(plt, read_csv, run_dir, plots):
    """The figures of a run with regimes.csv; the files written."""
    if not (run_dir / "regimes.csv").exists():
        return []
    return (plot_sections(plt, read_csv, run_dir, plots) + plot_time(plt, read_csv, run_dir, plots)
            + plot_interface(plt, read_csv, run_dir, plots))
