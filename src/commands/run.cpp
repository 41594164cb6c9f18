#include "commands/run.hpp"

#include <fmt/format.h>
#include <omp.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>

#include "analysis/measures.hpp"
#include "analysis/profiles.hpp"
#include "cases/builder.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/csv.hpp"
#include "io/pvd.hpp"
#include "io/vtu.hpp"
#include "solver/solver.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string case_name(const CaseParams& p) {
  if (p.given("case.name")) return p.string("case.name");
  return fs::path(p.file).stem().string();
}

// SIGINT and SIGTERM only raise a flag: the run finishes its step, writes a checkpoint and its
// outputs, and exits with exit_interrupted. A second signal falls back to the default action.
std::atomic<int> stop_signal{0};

extern "C" void request_stop(int sig) {
  stop_signal.store(sig);
}

class StopSignalGuard {
 public:
  StopSignalGuard() {
    stop_signal.store(0);
    struct sigaction sa {};
    sa.sa_handler = request_stop;
    sigemptyset(&sa.sa_mask);
    sa.sa_flags = SA_RESETHAND;
    sigaction(SIGINT, &sa, &old_int_);
    sigaction(SIGTERM, &sa, &old_term_);
  }
  ~StopSignalGuard() {
    sigaction(SIGINT, &old_int_, nullptr);
    sigaction(SIGTERM, &old_term_, nullptr);
  }
  StopSignalGuard(const StopSignalGuard&) = delete;
  StopSignalGuard& operator=(const StopSignalGuard&) = delete;

 private:
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// The stop time, followed step by step without keeping the history (memory stays flat on long
// runs): the first time after the kinetic-energy peak from which the energy stays below
// fraction * peak; NaN while it is still above.
struct StopTime {
  double fraction = 1e-3;
  double peak = -1.0;  // largest kinetic energy so far
  double stop = std::nan("");

  void add(double t, double ke) {
    if (ke > peak) {
      peak = ke;
      stop = std::nan("");
    } else if (ke >= fraction * peak) {
      stop = std::nan("");
    } else if (std::isnan(stop)) {
      stop = t;  // the first sample below after the last one above
    }
  }
};

// What the run loop carries from step to step besides the particles and the solver's clock;
// all of it goes into the checkpoint.
struct LoopState {
  double steps = 0, ppe_iterations = 0, viscosity_iterations = 0, retried_steps = 0, escaped = 0;
  double next_output = 0.0;   // s
  double wall_seconds = 0.0;  // before this invocation (a restarted run)
  double loop_seconds = 0.0;  // of the time loop, before this invocation
  long frame = 0, next_profile = 0, series_rows = 0;
  StopTime stop;
  // Wall s per solver phase, then output (frames, series, profiles, checkpoints) and the
  // per-step backup of the state for retries.
  std::vector<double> phase_seconds = std::vector<double>(phase_count + 2, 0.0);

  void store(Checkpoint& c) const {
    c.reals["run/counters"] = {steps, ppe_iterations, viscosity_iterations, retried_steps, escaped};
    c.reals["run/next_output"] = {next_output};
    c.reals["run/wall_seconds"] = {wall_seconds};
    c.reals["run/loop_seconds"] = {loop_seconds};
    c.ints["run/frame"] = {static_cast<std::int32_t>(frame)};
    c.ints["run/next_profile"] = {static_cast<std::int32_t>(next_profile)};
    c.ints["run/series_rows"] = {static_cast<std::int32_t>(series_rows)};
    c.reals["run/stop_time"] = {stop.peak, stop.stop};
    c.reals["run/phase_seconds"] = phase_seconds;
  }
  void load(const Checkpoint& c) {
    const auto& k = c.real_block("run/counters");
    if (k.size() != 5) throw CheckpointError(c.source.string() + ": malformed run counters");
    steps = k[0];
    ppe_iterations = k[1];
    viscosity_iterations = k[2];
    retried_steps = k[3];
    escaped = k[4];
    next_output = c.real("run/next_output");
    wall_seconds = c.real("run/wall_seconds");
    loop_seconds = c.real("run/loop_seconds");
    frame = c.integer("run/frame");
    next_profile = c.integer("run/next_profile");
    series_rows = c.integer("run/series_rows");
    const auto& k_stop = c.real_block("run/stop_time");
    if (k_stop.size() != 2) throw CheckpointError(c.source.string() + ": malformed stop time");
    stop.peak = k_stop[0];
    stop.stop = k_stop[1];
    phase_seconds = c.real_block("run/phase_seconds");
    if (phase_seconds.size() != phase_count + 2)
      throw CheckpointError(c.source.string() + ": malformed phase timings");
  }
};

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (begin < s.size()) {
    const std::size_t end = s.find('\n', begin);
    out.push_back(s.substr(begin, end - begin));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  return out;
}

std::string join_lines(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + '\n';
  return s;
}

// Progress on stderr: a bar redrawn in place on a terminal, plain lines otherwise (a log file).
class Progress {
 public:
  Progress(bool quiet, double interval) : quiet_(quiet), interval_(interval) {
    tty_ = ::isatty(STDERR_FILENO) == 1;
  }
  void say(const std::string& line) {
    if (!quiet_) warn(line);
  }
  // Printed even with --quiet: something the user must know about (a retried step).
  void warn(const std::string& line) {
    if (bar_shown_) fmt::print(stderr, "\n");
    bar_shown_ = false;
    fmt::print(stderr, "{}\n", line);
  }
  void update(double t, double end, double dt, double steps_per_s, int ppe, double eta) {
    if (quiet_ || seconds_since(last_) < (tty_ ? 0.25 : interval_)) return;
    last_ = Clock::now();
    const double frac = end > 0.0 ? std::min(1.0, t / end) : 1.0;
    const std::string figures =
        fmt::format("t = {:.4f} s / {:.4f} s  dt = {:.2e} s  {:.0f} steps/s  PPE {} it  ETA {}", t,
                    end, dt, steps_per_s, ppe, eta_text(eta));
    if (tty_) {
      constexpr int width = 30;
      const int filled = static_cast<int>(frac * width);
      fmt::print(stderr, "\r[{}{}] {:3.0f}%  {}\x1b[K", std::string(filled, '#'),
                 std::string(width - filled, '.'), 100.0 * frac, figures);
      bar_shown_ = true;
    } else {
      fmt::print(stderr, "{:3.0f}%  {}\n", 100.0 * frac, figures);
    }
  }
  void finish() {
    if (bar_shown_ && !quiet_) fmt::print(stderr, "\n");
    bar_shown_ = false;
  }

 private:
  static std::string eta_text(double seconds) {
    const long s = std::lround(seconds);
    if (s >= 3600) return fmt::format("{} h {:02} min", s / 3600, (s % 3600) / 60);
    if (s >= 60) return fmt::format("{} min {:02} s", s / 60, s % 60);
    return fmt::format("{} s", s);
  }
  bool quiet_, tty_ = false, bar_shown_ = false;
  double interval_;
  Clock::time_point last_ = Clock::now();
};

template <int D>
nlohmann::json run(const CaseParams& params, const RunOptions& opt, const fs::path& restart_dir,
                   const Checkpoint* resume) {
  const auto wall0 = Clock::now();
  const StopSignalGuard signals;
  ParticleSet<D> ps;
  BuiltCase<D> bc = build_case<D>(params, ps);
  const CaseInfo info = bc.info;
  const double density = bc.settings.density;
  Solver<D> solver(ps, bc.settings, std::move(bc.rheology));
  Progress progress(opt.quiet, info.progress_interval);
  const auto verbose = [&](const std::string& line) {
    if (opt.verbose) progress.say(line);
  };

  const fs::path dir = resume                ? restart_dir
                       : opt.out_dir.empty() ? default_run_dir(params)
                                             : opt.out_dir;
  if (!resume) {
    if (fs::exists(dir) && !fs::is_empty(dir)) {
      if (!opt.force)
        throw std::runtime_error(fmt::format(
            "{}: the run directory exists; pass --force to overwrite it", dir.string()));
      fs::remove_all(dir);
    }
    fs::create_directories(dir / "frames");
  }
  if (!resume) write_text_atomically(dir / "case.toml", params.to_toml());

  const int threads = omp_get_max_threads();
  progress.say(fmt::format("granmps: {} ({}D, {} particles, l0 = {} m, {} thread{}) -> {}",
                           info.name, D, ps.size(), info.spacing, threads, threads == 1 ? "" : "s",
                           dir.string()));

  LoopState st;
  st.next_output = info.output_interval;
  if (resume) {
    load_particles(*resume, ps);
    solver.set_time(resume->real("solver/time"));
    solver.set_dt(resume->real("solver/dt"));
    st.load(*resume);
    progress.say(fmt::format("continuing from the checkpoint at t = {} s (step {:.0f})",
                             solver.time(), st.steps));
  } else if (info.settle) {
    // A settled start: run behind the closed gate, then release at t = 0.
    progress.say(fmt::format("settling behind the gate for {} s", info.settle_time));
    auto& u = ps.velocity();
    while (solver.time() < info.settle_time - 1e-12) {
      solver.set_dt(std::min(solver.dt(), info.settle_time - solver.time()));
      // Wall motions (a lifted gate) start at release, not while settling.
      solver.step();
    }
    if (bc.settings.wall_motions.empty()) remove_group(ps, 1);
    for (std::size_t i = 0; i < ps.size(); ++i) u[i] = Vec<D>::zero();
    solver.set_time(0.0);
    solver.set_dt(solver.stable_dt());
  }

  std::size_t fluid = 0;
  for (auto k : ps.kind()) fluid += is_fluid(k) ? 1 : 0;

  PvdSeries pvd(dir / "frames.pvd");
  if (resume)
    pvd.restore(resume->real_block("run/pvd_times"), split_lines(resume->text("run/pvd_files")));
  const bool column = info.type == "column";
  if (column) fs::create_directories(dir / "surface");
  const auto write_frame = [&]() {
    if (column)
      write_surface(ps, info, solver.time(), dir / fmt::format("surface/h_{:05d}.csv", st.frame));
    if (info.write_vtu) {
      const std::string name = fmt::format("frames/frame_{:05d}.vtu", st.frame);
      write_vtu(dir / name, ps, solver.time());
      pvd.add(solver.time(), name);
    }
    verbose(fmt::format("frame {} at t = {} s", st.frame, solver.time()));
    ++st.frame;
  };
  const std::vector<std::string> columns = {"t_s",
                                            "t_star",
                                            "dt_s",
                                            "ppe_iterations",
                                            "ppe_residual",
                                            "viscosity_iterations",
                                            "max_speed_m_s",
                                            "kinetic_energy",
                                            "front_m",
                                            "height_m",
                                            "surface_particles"};
  CsvWriter series = resume ? CsvWriter::resume(dir / "timeseries.csv", columns,
                                                static_cast<std::size_t>(st.series_rows))
                            : CsvWriter(dir / "timeseries.csv", columns);
  const double t_ref = info.H0 > 0.0 ? std::sqrt(info.H0 / info.gravity) : 1.0;
  FlowMeasures fm = measure_flow(ps, info, density);
  const auto record = [&](double dt_used) {
    const StepStats& s = solver.last_stats();
    series.row({solver.time(), solver.time() / t_ref, dt_used, double(s.ppe_iterations),
                s.ppe_residual, double(s.viscosity_iterations), fm.max_speed, fm.kinetic_energy,
                fm.front, fm.height, double(s.surface_particles)});
    ++st.series_rows;
  };

  // The time loop's clock, started again below once the state at t = 0 is written.
  auto loop0 = Clock::now();
  auto last_checkpoint = loop0;
  const auto save_checkpoint = [&]() {
    Checkpoint c;  // the run's state; the particle fields are streamed from ps
    c.reals["solver/time"] = {solver.time()};
    c.reals["solver/dt"] = {solver.dt()};
    LoopState now = st;
    now.wall_seconds += seconds_since(wall0);
    now.loop_seconds += seconds_since(loop0);
    now.store(c);
    c.reals["run/pvd_times"] = pvd.times();
    c.texts["run/pvd_files"] = join_lines(pvd.files());
    c.texts["case/file"] = params.file;
    c.texts["case/resolved"] = params.to_toml();
    write_checkpoint(checkpoint_file(dir), c, ps);
    last_checkpoint = Clock::now();
    verbose(fmt::format("checkpoint at t = {} s", solver.time()));
  };

  if (!resume) {
    solver.refresh_diagnostics();
    write_frame();
    record(solver.dt());
    st.stop.add(0.0, fm.kinetic_energy);
  }
  // The steps' clock (loop_wall_seconds, particle-steps per second) starts here. The set-up and
  // the state at t = 0 (its first neighbour search, which sorts the particles and touches the
  // lists' memory for the first time, its rheology, surface and first frame) count in
  // startup_seconds: 7% of a 20-step run at 1.1e5 particles, which is not the cost of a step.
  loop0 = Clock::now();
  last_checkpoint = loop0;
  const double startup_seconds = seconds_since(wall0);

  long steps_here = 0;
  std::string failure;
  Checkpoint before_step;  // the last good state, for a retry with a smaller dt
  while (solver.time() < info.end_time - 1e-12) {
    // Land exactly on output times and on the end time by splitting what remains into equal
    // steps no longer than the stable one: the step then changes smoothly. A single short
    // landing step would inflate the pressure of that step, whose number-density term scales
    // with 1/dt^2, and the frame would show it.
    double target = std::min(st.next_output, info.end_time);
    if (static_cast<std::size_t>(st.next_profile) < info.profile_times.size())
      target = std::min(target, info.profile_times[static_cast<std::size_t>(st.next_profile)]);
    const double remaining = target - solver.time();
    const double landing_steps = std::max(1.0, std::ceil(remaining / solver.dt() - 1e-9));
    double dt = remaining / landing_steps;

    // A step that fails (a solve that does not converge, a non-finite value, a particle leaving
    // the domain, a Courant number above its limit) is taken again from the last good state with
    // half the dt, at most max_retries times.
    const auto backup0 = Clock::now();
    store_particles(ps, before_step, Fields::state);
    st.phase_seconds[phase_count + 1] += seconds_since(backup0);
    const double t_before = solver.time();
    for (int attempt = 0;; ++attempt) {
      solver.set_dt(dt);
      // The step that lands on an output or profile time (not a retry's shorter one).
      solver.set_diagnostics_due(attempt == 0 && landing_steps == 1.0);
      try {
        solver.step();
        for (int ph = 0; ph < phase_count; ++ph)
          st.phase_seconds[static_cast<std::size_t>(ph)] += solver.last_stats().phase_seconds[ph];
        break;
      } catch (const StepFailure& e) {
        load_particles(before_step, ps, Fields::state);
        solver.set_time(t_before);
        if (attempt == info.max_retries) {
          failure = fmt::format(
              "the step from t = {:.6g} s failed with dt = {:.3g} s after {} "
              "retr{}: {}",
              t_before, dt, info.max_retries, info.max_retries == 1 ? "y" : "ies", e.what());
          break;
        }
        progress.warn(fmt::format("step from t = {:.6g} s failed: {}; retrying with dt = {:.3g} s",
                                  t_before, e.what(), 0.5 * dt));
        dt *= 0.5;
        ++st.retried_steps;
      }
    }
    if (!failure.empty()) break;
    ++st.steps;
    ++steps_here;
    st.ppe_iterations += solver.last_stats().ppe_iterations;
    st.viscosity_iterations += solver.last_stats().viscosity_iterations;
    if (solver.last_stats().escaped > 0) {
      st.escaped += solver.last_stats().escaped;
      progress.warn(fmt::format(
          "t = {:.6g} s: {} particle{} left the domain and {} removed "
          "({:.0f} so far)",
          solver.time(), solver.last_stats().escaped, solver.last_stats().escaped == 1 ? "" : "s",
          solver.last_stats().escaped == 1 ? "was" : "were", st.escaped));
    }
    fm = measure_flow(ps, info, density);
    st.stop.add(solver.time(), fm.kinetic_energy);
    const auto output0 = Clock::now();
    if (static_cast<long>(st.steps) % info.timeseries_every == 0) record(dt);
    if (static_cast<std::size_t>(st.next_profile) < info.profile_times.size() &&
        solver.time() >= info.profile_times[static_cast<std::size_t>(st.next_profile)] - 1e-12) {
      write_profiles(ps, info, solver.time(), dir);
      ++st.next_profile;
    }
    if (solver.time() >= st.next_output - 1e-12) {
      write_frame();
      st.next_output += info.output_interval;
    }
    if ((info.checkpoint_every > 0 && static_cast<long>(st.steps) % info.checkpoint_every == 0) ||
        (info.checkpoint_wall_interval > 0.0 &&
         seconds_since(last_checkpoint) >= info.checkpoint_wall_interval))
      save_checkpoint();
    st.phase_seconds[phase_count] += seconds_since(output0);
    if (stop_signal.load() != 0) break;
    const double el = seconds_since(loop0);
    const double frac = solver.time() / info.end_time;
    progress.update(solver.time(), info.end_time, dt, steps_here / std::max(el, 1e-9),
                    solver.last_stats().ppe_iterations,
                    frac > 0.0 ? el * (1.0 - frac) / frac : 0.0);
  }
  progress.finish();
  const int signal = stop_signal.load();
  // The loop ends before the final checkpoint, as it starts after the state at t = 0: the
  // checkpoint's time (final_checkpoint_seconds) is in wall_seconds.
  const double loop_seconds = st.loop_seconds + seconds_since(loop0);
  const auto final_checkpoint0 = Clock::now();
  save_checkpoint();  // the end, the signal, or the last good state before a failure
  const double final_checkpoint_seconds = seconds_since(final_checkpoint0);
  if (!failure.empty()) {
    // The backup restored the state only: the number density, rheology and diagnostics are
    // computed again at it, so that the frame shows them for the same particles.
    solver.refresh_diagnostics();
    write_vtu(dir / "failed_state.vtu", ps, solver.time());
  }
  const double wall = st.wall_seconds + seconds_since(wall0);

  nlohmann::json j;
  j["case"] = info.name;
  j["case_file"] = params.file;
  j["type"] = info.type;
  j["dimension"] = D;
  j["status"] = !failure.empty() ? "failed" : signal != 0 ? "interrupted" : "completed";
  if (!failure.empty()) j["failure"] = failure;
  j["particles"] = ps.size();
  j["fluid_particles"] = fluid;
  j["spacing_m"] = info.spacing;
  j["steps"] = st.steps;
  j["retried_steps"] = st.retried_steps;
  j["escaped_particles"] = st.escaped;
  j["threads"] = threads;
  j["simulated_seconds"] = solver.time();
  j["wall_seconds"] = wall;
  j["loop_wall_seconds"] = loop_seconds;
  j["startup_seconds"] = startup_seconds;
  j["final_checkpoint_seconds"] = final_checkpoint_seconds;
  j["particle_steps_per_second"] =
      loop_seconds > 0 ? double(ps.size()) * st.steps / loop_seconds : 0.0;
  j["wall_seconds_per_simulated_second"] = solver.time() > 0 ? loop_seconds / solver.time() : 0.0;
  j["ppe_iterations_per_step"] = st.steps > 0 ? st.ppe_iterations / st.steps : 0.0;
  j["viscosity_iterations_per_step"] = st.steps > 0 ? st.viscosity_iterations / st.steps : 0.0;
  nlohmann::json phases;
  for (int ph = 0; ph < phase_count; ++ph)
    phases[phase_names[ph]] = st.phase_seconds[static_cast<std::size_t>(ph)];
  phases["output"] = st.phase_seconds[phase_count];
  phases["step_backup"] = st.phase_seconds[phase_count + 1];
  j["phase_wall_seconds"] = phases;
  j["front_m"] = fm.front;
  j["height_m"] = fm.height;
  j["kinetic_energy"] = fm.kinetic_energy;
  j["kinetic_energy_unit"] = D == 2 ? "J/m" : "J";
  j["max_speed_m_s"] = fm.max_speed;
  j["frames"] = st.frame;
  if (info.type == "tank") {
    j["column_width_m"] = info.L0;
    j["column_height_m"] = info.H0;
  }
  if (info.type == "column") {
    j["aspect_ratio"] = info.aspect_ratio;
    j["L0_m"] = info.L0;
    j["H0_m"] = info.H0;
    j["symmetric"] = info.symmetric;
    j["runout"] = (fm.front - info.L0) / info.L0;
    j["final_height_m"] = fm.height;
    j["final_height_over_L0"] = fm.height / info.L0;
    const double ts = st.stop.stop;
    j["stop_time_s"] = std::isnan(ts) ? nlohmann::json(nullptr) : nlohmann::json(ts);
    j["stop_time_star"] = std::isnan(ts) ? nlohmann::json(nullptr) : nlohmann::json(ts / t_ref);
    j["time_unit_s"] = t_ref;
  }
  write_text_atomically(dir / "summary.json", j.dump(2) + "\n");
  progress.say(fmt::format("{} after {:.0f} steps, t = {:.4f} s, {:.1f} s wall; summary in {}",
                           !failure.empty() ? "FAILED"
                           : signal != 0    ? "INTERRUPTED"
                                            : "done",
                           st.steps, solver.time(), wall, (dir / "summary.json").string()));
  if (!failure.empty())
    throw StepFailure(failure + " (last good state in " + (dir / "failed_state.vtu").string() +
                      "; continue with granmps run --restart " + dir.string() +
                      " --set <smaller numerics.courant>)");
  if (signal != 0)
    throw RunInterrupted(
        fmt::format("stopped by signal {} at t = {} s; continue with granmps run "
                    "--restart {}",
                    signal, solver.time(), dir.string()));
  return j;
}

}  // namespace

fs::path default_run_dir(const CaseParams& params) {
  return fs::path("runs") / case_name(params);
}

fs::path checkpoint_file(const fs::path& run_dir) {
  return run_dir / "checkpoint.bin";
}

nlohmann::json run_case(const CaseParams& params, const RunOptions& options) {
  if (options.threads > 0) omp_set_num_threads(options.threads);
  return params.integer("case.dimension") == 3 ? run<3>(params, options, {}, nullptr)
                                               : run<2>(params, options, {}, nullptr);
}

nlohmann::json restart_run(const fs::path& run_dir, const std::vector<std::string>& overrides,
                           const RunOptions& options) {
  if (options.threads > 0) omp_set_num_threads(options.threads);
  const Checkpoint c = read_checkpoint(checkpoint_file(run_dir));
  CaseParams params = parse_case((run_dir / "case.toml").string(), overrides);
  // The resolved case of the run directory, read back, is the case the checkpoint was written
  // for; the original file name keeps the derived case name and the summary the same.
  params.file = c.text("case/file");
  // The recorded case.toml stays as it is unless overrides (a later end time) change the case.
  if (!overrides.empty()) write_text_atomically(run_dir / "case.toml", params.to_toml());
  return params.integer("case.dimension") == 3 ? run<3>(params, options, run_dir, &c)
                                               : run<2>(params, options, run_dir, &c);
}

}  // namespace granmps
