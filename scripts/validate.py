#!/usr/bin/env python3
"""Validation: runs the shipped cases and prints a table of result against reference (Lobovsky et
al. 2014 and, for information, Martin & Moyce 1952; Lube et al. 2005; the exact Nusselt film; the Bagnold solution of docs/method.md, Validation cases;
the seed's linear velocity profile in the flowing layer). `granmps validate` runs it (full resolution, tens of
minutes); `granmps validate --quick` at half the resolution. Exit status 0 when every row holds."""
import array, csv, json, math, os, re, struct, subprocess, sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXE = os.environ.get("GRANMPS_EXE", os.path.join(ROOT, "build", "release", "granmps"))
REF = os.path.join(ROOT, "tests", "data")  # copies of ../shared/reference
QUICK = "--quick" in sys.argv[1:]
# The MPI launcher of every run, "mpiexec -n N" (granmps validate --processes N), or none.
LAUNCH = os.environ.get("GRANMPS_LAUNCH", "").split()
# Under `mpirun -np N granmps validate` the runs are asked of granmps itself, which runs each on
# the N processes of that launch: a request line on the socket GRANMPS_RUN_FD, the run's exit
# status back (src/commands/launch_runs.hpp).
RUN_FD = os.environ.get("GRANMPS_RUN_FD")
RANKS = int(os.environ.get("GRANMPS_RUN_PROCESSES", "1")) if RUN_FD else int(LAUNCH[-1]) if LAUNCH else 1
OUT = os.path.join(os.environ.get("GRANMPS_VALIDATION_DIR", os.path.join(ROOT, "runs")),
                   ("validation_quick" if QUICK else "validation") + (f"_{RANKS}_processes" if RANKS > 1 else ""))


def spacing_of(case):
    with open(os.path.join(ROOT, "cases", case)) as f:
        for line in f:
            if line.strip().startswith("spacing"):
                return float(line.split("=")[1].split("#")[0])
    raise SystemExit(f"{case}: no numerics.spacing")


def run_on_launch(case, out, sets):
    """One run on the processes of the MPI launch that runs this script (RUN_FD)."""
    global RUN_SOCKET
    if RUN_SOCKET is None:
        import socket
        RUN_SOCKET = socket.socket(fileno=int(RUN_FD)).makefile("rw")
    RUN_SOCKET.write(json.dumps({"case": case, "out": out, "sets": sets, "force": True}) + "\n")
    RUN_SOCKET.flush()
    return int(RUN_SOCKET.readline() or "1")


RUN_SOCKET = None


def run(case, name, *sets, coarsen=True):
    out = os.path.join(OUT, name)
    cmd = LAUNCH + [EXE, "run", os.path.join(ROOT, "cases", case), "--out", out, "--force", "--quiet"]
    if QUICK and coarsen:
        cmd += ["--set", f"numerics.spacing={2 * spacing_of(case)!r}"]
    print(f"running {case}{' (quick: twice the spacing)' if QUICK and coarsen else ''}"
          f"{f' on {RANKS} processes' if RANKS > 1 else ''} ...", file=sys.stderr,
          flush=True)
    for s in sets:
        cmd += ["--set", s]
    if RUN_FD:
        run_on_launch(cmd[cmd.index("run") + 1], out, [cmd[i + 1] for i, w in enumerate(cmd) if w == "--set"])
    else:
        subprocess.run(cmd, check=False)
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    with open(os.path.join(out, "timeseries.csv")) as f:
        series = list(csv.DictReader(f))
    return summary, series


def interp(xs, ys, x):
    for i in range(1, len(xs)):
        if xs[i] >= x:
            w = (x - xs[i - 1]) / (xs[i] - xs[i - 1])
            return ys[i - 1] + w * (ys[i] - ys[i - 1])
    return float("nan")


def reference(name):
    with open(os.path.join(REF, name)) as f:
        rows = [l.strip().split(",") for l in f if l[0].isdigit() or l[0] == "-"]
    return [(float(a), float(b)) for a, b in rows]


def linear_fit_r2(xs, ys):
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    syy = sum((y - my) ** 2 for y in ys)
    return (sxy * sxy / (sxx * syy)) if sxx > 0 and syy > 0 else float("nan")


def flowing_layer_r2(profile_csv, fraction=0.2):
    """R^2 of a linear fit of u(y) over the flowing layer of a vertical section: from the lowest
    point where u exceeds `fraction` of the section's largest u up to that largest u (above it
    lies the free surface). Returns (R^2, number of points, y range)."""
    with open(profile_csv) as f:
        rows = [(float(r["y_m"]), float(r["u_m_s"])) for r in csv.DictReader(f)]
    umax_i = max(range(len(rows)), key=lambda i: rows[i][1])
    umax = rows[umax_i][1]
    lo = next(i for i in range(umax_i + 1) if rows[i][1] >= fraction * umax)
    pts = rows[lo:umax_i + 1]
    return linear_fit_r2([p[0] for p in pts], [p[1] for p in pts]), len(pts), (pts[0][0], pts[-1][0])


rows = []  # (quantity, simulated, reference, tolerance, pass)
s, ts = run("hydrostatic.toml", "hydrostatic")
rel = s["max_speed_m_s"] / math.sqrt(9.81 * s["column_height_m"])
rows.append(("hydrostatic: max speed / sqrt(gH) at the end", rel, 0.0, "< 0.01", rel < 0.01))

# Lobovsky et al. (2014): the wave tip against their measured clock (t from the gate's first
# motion), at every data point for t* in [1, 2.4] (the data end at the far wall, t* = 1.6), and
# the mean front speed over t* > 1 against their 1.34 sqrt(gH). Cheap at the shipped 60 across
# H, whose spacing also divides the tank's 1.61 m: run so in --quick too.
s, ts = run("dambreak_lobovsky.toml", "dambreak_lobovsky", coarsen=False)
H, g = s["column_height_m"], 9.81
tl = [float(r["t_s"]) / math.sqrt(H / g) for r in ts]
tip = [float(r["tip_m"]) / H for r in ts]
for T, Z in reference("lobovsky2014_front_H600.csv"):
    if 1.0 <= T <= 2.4:
        z = interp(tl, tip, T)
        rows.append((f"Lobovsky H600 wave tip Z at t* = {T}", z, Z, "10%", abs(z / Z - 1) <= 0.10))
pts = [(t_, z_) for t_, z_ in zip(tl, tip) if 1.0 <= t_ <= 1.577]
n = len(pts); mt = sum(p[0] for p in pts) / n; mz = sum(p[1] for p in pts) / n
speed = sum((p[0] - mt) * (p[1] - mz) for p in pts) / sum((p[0] - mt) ** 2 for p in pts)
rows.append(("Lobovsky H600 mean front speed over t* > 1 / sqrt(gH)", speed, 1.34, "10%",
             abs(speed / 1.34 - 1) <= 0.10))

# Martin & Moyce (1952): for information only (no bar). Their clock is a convention; numerical
# fronts lead them by 10-18% at T = 1.2-2 without a stated delay (docs/method.md).
s, ts = run("dambreak.toml", "dambreak")
a, g = s["column_width_m"], 9.81
t = [float(r["t_s"]) for r in ts]
for T, Z in reference("martin_moyce_1952_front.csv"):
    if 1.0 <= T <= 3.0:
        z = interp(t, [float(r["tip_m"]) for r in ts], T / math.sqrt(2 * g / a)) / a
        rows.append((f"dam break wave tip Z at T = {T} (Martin & Moyce)", z, Z, "info", None))
for tau, eta in reference("martin_moyce_1952_height.csv"):
    if 1.0 <= tau <= 2.5:
        h = interp(t, [float(r["height_m"]) for r in ts], tau / math.sqrt(g / a)) / (2 * a)
        rows.append((f"dam break height h/2a at tau = {tau} (Martin & Moyce)", h, eta, "info", None))

lube = lambda a: 1.2 * a if a < 2.3 else 1.9 * a ** (2 / 3)
runouts = {}
for case, a in (("column_a1.25.toml", 1.25), ("column_a5.toml", 5.0), ("column_a7.toml", 7.0)):
    s, _ = run(case, case[:-5])
    runouts[a] = s["runout"]
    rows.append((f"runout (L_inf - L0)/L0, a = {a}", s["runout"], lube(a), "0.8-1.6 x",
                 0.8 <= s["runout"] / lube(a) <= 1.6))
    # Informational (no acceptance bound): Lube et al.'s a^(2/5) holds for large a only.
    rows.append((f"H_inf/L0, a = {a}", s["final_height_over_L0"], a ** 0.4, "a^(2/5), large a", None))
    stop = s["stop_time_star"]
    rows.append((f"stop time t/sqrt(H0/g), a = {a}", stop if stop is not None else float("inf"), 10.0,
                 "< 10", stop is not None and stop < 10))
    if a == 1.25:
        # The seed: the velocity profile on a vertical section through the flowing layer is near
        # linear. Section x = 1.5 L0 at t = 2 sqrt(H0/g), while the front still moves.
        r2, n, (y0, y1) = flowing_layer_r2(os.path.join(OUT, case[:-5], "profiles",
                                                        "section_x1.5_t2.csv"))
        rows.append((f"R^2 of linear u(y), flowing layer, x = 1.5 L0, t* = 2 ({n} pts)", r2, 1.0,
                     "> 0.9", r2 > 0.9))
ratio = runouts[5.0] / runouts[1.25]
rows.append(("runout(5)/runout(1.25)", ratio, 5 ** (2 / 3) * 1.9 / 1.5, "2.8-4.2", 2.8 <= ratio <= 4.2))

# The same columns between side walls 10 cm apart (mu_w = 0.17, docs/method.md, Channels): the
# runout in the band of channel experiments, and the exponent between a = 5 and 7 for
# information (2/3 in the channels; two runs are too few for a bar).
channel = {}
for a in (1.25, 5.0, 7.0):
    name = f"channel_a{a:g}"
    s, _ = run(name + ".toml", name)
    channel[a] = s["runout"]
    rows.append((f"channel: runout (L_inf - L0)/L0, a = {a}", s["runout"], lube(a), "0.8-1.6 x",
                 0.8 <= s["runout"] / lube(a) <= 1.6))
rows.append(("channel: runout exponent between a = 5 and 7", math.log(channel[7.0] / channel[5.0]) / math.log(7 / 5),
             2 / 3, "info", None))

# The same incline with a Newtonian fluid: the steady Nusselt film, u = (g sin(theta)/nu)(h z -
# z^2/2); the fastest particles are the top row, half a spacing below the surface.
sn, tsn = run("incline_newtonian.toml", "incline_newtonian")
l0n = sn["spacing_m"]
zt = 0.03 - 0.5 * l0n
u_film = 9.81 * math.sin(math.radians(25.0)) / (2.8 / 1500.0) * (0.03 * zt - 0.5 * zt * zt)
un = float(tsn[-1]["max_speed_m_s"])
rows.append(("Nusselt film, top-row speed at 25 deg (m/s)", un, u_film, "2.5%", abs(un / u_film - 1) <= 0.025))

# Bagnold: flow down a 25 degree incline against docs/method.md, Validation cases. The layer starts from rest
# and its slowest mode decays with about 4 s, so it is compared on the way with the same mu(I)
# law solved in 1D (the start-up, mu_i_startup below), and at 20 s with the steady profile; at
# 20 degrees (below the friction angle, 20.9 degrees) the layer comes to rest.
mu_s, mu_2, I0, d, phi, g = 0.38186, 0.64347, 0.279, 0.5e-3, 0.6, 9.81


def mu_i_startup(theta, h, z_probe, times, cells=120, dt=1e-3):
    """u(z_probe) at the given times of the mu(I) layer started from rest: rho du/dt = rho g sin +
    d tau/dz, tau = eta du/dz, eta = min(mu(I) p/|du/dz|, 1e4), p = rho g cos (h - z), u = 0 on the
    base, tau = 0 at the surface; implicit, viscosity lagged (as the test of the same name)."""
    rho_s = 2500.0; rho = rho_s * phi; dz = h / cells
    u = [0.0] * cells; t = 0.0; out = []
    for t_out in times:
        while t < t_out - 0.5 * dt:
            eta = []
            for k in range(cells + 1):
                if k == cells:
                    eta.append(0.0); continue
                rate = abs(u[0] / (0.5 * dz) if k == 0 else (u[k] - u[k - 1]) / dz)
                p = rho * g * math.cos(theta) * (h - k * dz)
                if rate == 0.0:
                    eta.append(1e4); continue
                I = rate * d / math.sqrt(p / rho_s)
                eta.append(min((mu_s + (mu_2 - mu_s) * I / (I0 + I)) * p / rate, 1e4))
            a = [0.0] * cells; b = [0.0] * cells; c = [0.0] * cells; r = [0.0] * cells
            for k in range(cells):
                below = eta[k] / dz ** 2 * (2.0 if k == 0 else 1.0); above = eta[k + 1] / dz ** 2
                a[k] = -below if k else 0.0; b[k] = rho / dt + below + above; c[k] = -above
                r[k] = rho / dt * u[k] + rho * g * math.sin(theta)
            for k in range(1, cells):
                m = a[k] / b[k - 1]; b[k] -= m * c[k - 1]; r[k] -= m * r[k - 1]
            u[-1] = r[-1] / b[-1]
            for k in range(cells - 2, -1, -1):
                u[k] = (r[k] - c[k] * u[k + 1]) / b[k]
            t += dt
        sk = min(max(z_probe / dz - 0.5, 0.0), cells - 1.0); k = min(int(sk), cells - 2)
        out.append(u[k] + (sk - k) * (u[k + 1] - u[k]))
    return out


s25, ts25 = run("incline_bagnold.toml", "incline_25", "case.end_time=20.0", "output.interval=0.5")
th = math.radians(25.0)
I_th = I0 * (math.tan(th) - mu_s) / (mu_2 - math.tan(th))
h = 0.03
bagnold = lambda z: (2 / 3) * (I_th / d) * math.sqrt(phi * g * math.cos(th)) * (h ** 1.5 - max(h - z, 0.0) ** 1.5)
u_surface = bagnold(h)
l0b = s25["spacing_m"]
startup = mu_i_startup(th, h, h - 0.5 * l0b, [2.0, 6.0, 10.0])
for t_k, u_ref in zip([2.0, 6.0, 10.0], startup):
    # the top row moves as one: its speed is the largest
    u_k = interp([float(r["t_s"]) for r in ts25], [float(r["max_speed_m_s"]) for r in ts25], t_k)
    # Not an acceptance item: how the layer gets there (7% ahead at 2 s, 3% at 10 s, 30 deep).
    rows.append((f"incline 25 deg, top row at t = {t_k:.0f} s vs the mu(I) start-up (m/s)", u_k, u_ref,
                 "info", None))


def read_vtu(path):
    """The point arrays of a granmps VTU (raw appended data, 8-byte block sizes) by name; of a
    distributed run's .pvtu, its pieces' arrays joined in the order it lists them."""
    if path.endswith(".pvtu"):
        out = {}
        for source in re.findall(r'<Piece Source="([^"]+)"', open(path).read()):
            for name, values in read_vtu(os.path.join(os.path.dirname(path), source)).items():
                out.setdefault(name, []).extend(values)
        return out
    data = open(path, "rb").read()
    head_end = data.index(b"<AppendedData")
    head = data[:head_end].decode()
    start = data.index(b"_", head_end) + 1
    out = {}
    pattern = r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d+)"[^>]*offset="(\d+)"'
    for m in re.finditer(pattern, head):
        kind, name, nc, off = m.group(1), m.group(2), int(m.group(3)), int(m.group(4))
        o = start + off
        nbytes = struct.unpack("<Q", data[o:o + 8])[0]
        a = array.array({"Float64": "d", "Int32": "i", "Int64": "q", "UInt8": "B"}[kind])
        a.frombytes(data[o + 8:o + 8 + nbytes])
        out[name] = [list(a[k * nc:(k + 1) * nc]) for k in range(len(a) // nc)] if nc > 1 else list(a)
    return out


def row_means(run_dir, l0, rows_n, t_from):
    """x-velocity of each row (bins of one spacing in y) averaged over the frames at t >= t_from."""
    sums, counts = [0.0] * rows_n, [0] * rows_n
    frames = re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', open(os.path.join(run_dir, "frames.pvd")).read())
    for t, name in frames:
        if float(t) < t_from:
            continue
        v = read_vtu(os.path.join(run_dir, name))
        for kind, x, u in zip(v["kind"], v["Points"], v["velocity"]):
            if kind == 0:
                k = min(max(int(x[1] / l0), 0), rows_n - 1)
                sums[k] += u[0]; counts[k] += 1
    return [s / c for s, c in zip(sums, counts)]


n_rows = round(h / l0b)
u_rows = row_means(os.path.join(OUT, "incline_25"), l0b, n_rows, 17.0)
l2 = math.sqrt(sum((u - bagnold((k + 0.5) * l0b)) ** 2 for k, u in enumerate(u_rows)) / n_rows) / u_surface
steady = s25.get("status") == "completed"
rows.append(("Bagnold 25 deg, top row, mean over t = 17-20 s (m/s)", u_rows[-1], bagnold(h - 0.5 * l0b), "5%",
             steady and abs(u_rows[-1] / bagnold(h - 0.5 * l0b) - 1) <= 0.05))
rows.append(("Bagnold 25 deg, profile L2 error / surface speed", l2, 0.0, "< 0.05", steady and l2 < 0.05))
s20, ts20 = run("incline_bagnold.toml", "incline_20", "incline.angle=20.0", "case.end_time=1.5")
u20 = float(ts20[-1]["max_speed_m_s"])
rows.append(("speed at 20 deg / Bagnold speed at 25 deg", u20 / u_surface, 0.0, "< 0.01", u20 / u_surface < 0.01))


# Coulomb walls (docs/method.md, Walls): a viscous plug (20 Pa s) on the 25 deg incline's Coulomb
# base accelerates, between the frames at 0.1 and 0.3 s, at g (sin theta - mu_w cos theta).
def mean_u(run_dir, t):
    frames = re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', open(os.path.join(run_dir, "frames.pvd")).read())
    name = min(frames, key=lambda f: abs(float(f[0]) - t))[1]
    v = read_vtu(os.path.join(run_dir, name))
    us = [u[0] for kind, u in zip(v["kind"], v["velocity"]) if kind == 0]
    return sum(us) / len(us)


for mu_w in (0.1, 0.3):
    name = f"coulomb_plug_{mu_w:g}"
    run("incline_newtonian.toml", name, "numerics.spacing=2e-3", "case.end_time=0.3", "output.interval=0.1",
        "material.viscosity=20.0", "material.wall_friction=coulomb",
        f"material.wall_friction_coefficient={mu_w}", coarsen=False)
    accel = (mean_u(os.path.join(OUT, name), 0.3) - mean_u(os.path.join(OUT, name), 0.1)) / 0.2
    exact = 9.81 * (math.sin(math.radians(25.0)) - mu_w * math.cos(math.radians(25.0)))
    rows.append((f"Coulomb-base plug, mu_w = {mu_w}: acceleration (m/s^2)", accel, exact, "3%",
                 abs(accel / exact - 1) <= 0.03))

# The 3D channel (docs/method.md, Channels) against the 2D model of its side walls at the same W,
# mu_w and spacing: the runout within 10% (issue #24). The 3D cases are coarse already (10
# across L0), where one run's runout is a realisation that moves by 3-9% with a start 1e-5 l0
# away (docs/method.md, Channels): each side is the mean of three starts so moved. --quick runs
# a = 1.25 only.
SEEDS = (1, 2, 3)


def mean_runout(case, name, *sets):
    runouts = []
    for seed in SEEDS:
        s, _ = run(case, f"{name}_seed{seed}", f"numerics.jitter_seed={seed}",
                   "numerics.position_jitter=1e-5", *sets, coarsen=False)
        runouts.append(s["runout"])
    return sum(runouts) / len(runouts), s["spacing_m"]


for a, case, sets in ((1.25, "channel3d_a1.25", ()),
                      (5.0, "channel3d_a5", ("channel.width=0.05",))):
    if QUICK and a > 2:
        continue
    r3, spacing = mean_runout(case + ".toml", case)
    r2, _ = mean_runout(f"channel_a{a:g}.toml", f"channel2d_a{a:g}_at_{case}",
                        f"numerics.spacing={spacing!r}", *sets)
    rows.append((f"3D channel a = {a}: runout / 2D side-wall model ({len(SEEDS)} starts each)",
                 r3 / r2, 1.0, "10%", abs(r3 / r2 - 1) <= 0.10))

# The axisymmetric collapse (docs/method.md, Validation cases) against Lube et al. (2004): the runout
# within 25% and the exponent over a = 2..5 in [0.35, 0.65] (issue #24). The cases are coarse
# already; --quick runs a = 2 only.
def lube_axisymmetric(a):
    return 1.24 * a if a < 1.7 else 1.6 * math.sqrt(a)


cylinder = {}
for a in (0.5, 2.0, 5.0):
    if QUICK and a != 2.0:
        continue
    s, _ = run(f"cylinder_a{a:g}.toml", f"cylinder_a{a:g}", coarsen=False)
    cylinder[a] = s["runout"]
    rows.append((f"cylinder: runout (R_inf - R0)/R0, a = {a}", s["runout"], lube_axisymmetric(a), "25%",
                 abs(s["runout"] / lube_axisymmetric(a) - 1) <= 0.25))
if 5.0 in cylinder:
    exponent = math.log(cylinder[5.0] / cylinder[2.0]) / math.log(2.5)
    rows.append(("cylinder: runout exponent over a = 2..5", exponent, 0.5, "0.35-0.65", 0.35 <= exponent <= 0.65))

print(f"\ngranmps validation{' (quick: twice the spacing of the shipped cases)' if QUICK else ''}, runs in {OUT}")
print(f"{'quantity':62s} {'granmps':>10s} {'reference':>10s} {'tolerance':>16s}  ok")
for q, sim, ref, tol, ok in rows:
    print(f"{q:62s} {sim:10.3f} {ref:10.3f} {tol:>16s}  {'info' if ok is None else 'yes' if ok else 'NO'}")
sys.exit(0 if all(r[4] is not False for r in rows) else 1)
