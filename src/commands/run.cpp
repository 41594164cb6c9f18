#include "commands/run.hpp"

#include <fmt/format.h>
#include <omp.h>

#include <cmath>
#include <optional>

#include "analysis/grid_output.hpp"
#include "analysis/measures.hpp"
#include "analysis/profiles.hpp"
#include "cases/builder.hpp"
#include "commands/progress.hpp"
#include "commands/regime_outputs.hpp"
#include "commands/run_ranks.hpp"
#include "commands/run_state.hpp"
#include "commands/stop_signal.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/csv.hpp"
#include "io/pvd.hpp"
#include "io/vtu.hpp"
#include "solver/solver.hpp"

namespace granmps {

namespace fs = std::filesystem;

namespace {

std::string case_name(const CaseParams& p) {
  if (p.given("case.name")) return p.string("case.name");
  return fs::path(p.file).stem().string();
}

// One run of a case, from its set-up (a fresh start, a settled column, or a checkpoint) through
// the time loop (steps with their retries, then the outputs due) to the summary. The members are
// the run's state; their order is the order of the set-up. Distributed (run_ranks.hpp), every
// process steps its share and process 0 writes the outputs from the whole state.
template <int D>
class CaseRun {
 public:
  CaseRun(const CaseParams& params, const RunOptions& opt, const fs::path& restart_dir,
          const Checkpoint* resume)
      : params_(params),
        opt_(opt),
        bc_(build_case<D>(params, ps_)),
        info_(bc_.info),
        density_(bc_.settings.density),
        solver_(ps_, for_processes(bc_.settings), std::move(bc_.rheology)),
        progress_(opt.quiet, info_.progress_interval, !ranks_.root()),
        dir_(resume ? restart_dir : run_directory(params, opt)),
        threads_(omp_get_max_threads()),
        pvd_(dir_ / "frames.pvd"),
        t_ref_(info_.H0 > 0.0 ? std::sqrt(info_.H0 / info_.gravity) : 1.0),
        grid_(case_grid_series<D>(params, info_, ps_, density_, bc_.settings.domain.periodic[0],
                                  dir_)) {
    if (!resume) ranks_.on_root([&] { create_run_directory(); });
    progress_.say(fmt::format(
        "granmps: {} ({}D, {} particles, l0 = {} m, {}{} thread{}) -> {}", info_.name, D,
        ps_.size(), info_.spacing,
        ranks_.distributed() ? fmt::format("{} processes x ", ranks_.size()) : std::string(),
        threads_, threads_ == 1 ? "" : "s", dir_.string()));
    if (front_below_spacing())
      progress_.warn(fmt::format(
          "the front thickness h_f = {:.4g} m is below the spacing l0 = {:.4g} m: the front is "
          "interpolated between the last bin centre and the tip (docs/method.md, Quantities)",
          info_.front_thickness, info_.spacing));
    if (grid_)
      if (const auto w = kernel_width_warning(grid_->spec().kernel_width, info_.spacing);
          !w.empty())
        progress_.warn(w);
    st_.next_output = info_.output_interval;
    if (info_.regimes) RegimeOutputs<D>::register_fields(ps_);
    if (resume) continue_from(*resume);
    if (ranks_.distributed()) start_processes(resume != nullptr);
    if (!resume && info_.settle) settle();
    std::vector<double> fluid = {0.0};
    for (auto k : ps_.kind()) fluid[0] += is_fluid(k) ? 1 : 0;
    ranks_.sum(fluid);
    fluid_ = static_cast<std::size_t>(fluid[0]);
    ranks_.on_root([&] { open_outputs(resume); });
    if (!ranks_.root()) open_regimes(resume, false);  // the averages of its particles, no file
    if (!resume) solver_.refresh_diagnostics();
    stats_ = ranks_.summed(solver_.last_stats());
    ParticleSet<D>& all = ranks_.whole(ps_, false);
    ranks_.on_root([&] {
      fm_ = measure_flow(all, info_, density_);
      if (resume) return;
      if (regimes_) regimes_->classify(all);
      write_frame(all);
      record(all, solver_.dt());
      st_.stop.add(0.0, fm_.kinetic_energy);
    });
    if (!resume) {
      write_particles_frame();
      ++st_.frame;
      ++st_.series_rows;
    }
    // The steps' clock (loop_wall_seconds, particle-steps per second) starts here. The set-up
    // and the state at t = 0 (its first neighbour search, which sorts the particles and touches
    // the lists' memory for the first time, its rheology, surface and first frame) count in
    // startup_seconds: they are not the cost of a step.
    loop0_ = Clock::now();
    last_checkpoint_ = loop0_;
    startup_seconds_ = seconds_since(wall0_);
  }
  CaseRun(const CaseRun&) = delete;
  CaseRun& operator=(const CaseRun&) = delete;

  // Steps to the end time, a signal, or a step that fails after its retries; then the final
  // checkpoint and summary.json. Returns the summary; throws StepFailure or RunInterrupted.
  nlohmann::json run() {
    while (solver_.time() < info_.end_time - 1e-12) {
      if (ranks_.rebalance(ps_)) verbose(fmt::format("new split at t = {} s", solver_.time()));
      bool lands = false;
      double dt = landing_dt(lands);
      if (!step_with_retries(dt, lands)) break;
      count_step();
      write_outputs(dt);
      if (ranks_.any(stop_signal_received() != 0)) break;
      const double el = seconds_since(loop0_);
      if (opt_.after_step && !opt_.after_step(StepReport{solver_.time(), info_.end_time, dt,
                                                         st_.steps, stats_.ppe_iterations, el})) {
        stopped_by_caller_ = true;
        break;
      }
      const double frac = solver_.time() / info_.end_time;
      progress_.update(solver_.time(), info_.end_time, dt, steps_here_ / std::max(el, 1e-9),
                       stats_.ppe_iterations, frac > 0.0 ? el * (1.0 - frac) / frac : 0.0);
    }
    return finish();
  }

 private:
  void verbose(const std::string& line) {
    if (opt_.verbose) progress_.say(line);
  }

  // Distributed, every tank site is a particle, split among the processes with the rest.
  SolverSettings<D> for_processes(SolverSettings<D> s) const {
    if (ranks_.distributed()) s.all_wall_sites = true;
    return s;
  }

  // Splits the particles (built, or read from a checkpoint, on every process) among the
  // processes and has the solver step its share, at the clock it had.
  void start_processes(bool resumed) {
    const double t = solver_.time(), dt = solver_.dt(), limit = solver_.step_limit();
    if (resumed) solver_.update_walls();  // a one-process checkpoint holds the walls it reached
    ranks_.split(ps_);
    solver_.distribute(ranks_.comm());
    if (resumed) solver_.set_clock(t, dt, limit);
  }

  void create_run_directory() {
    if (fs::exists(dir_) && !fs::is_empty(dir_)) {
      if (!opt_.force)
        throw std::runtime_error(fmt::format(
            "{}: the run directory exists; pass --force to overwrite it", dir_.string()));
      fs::remove_all(dir_);
    }
    fs::create_directories(dir_ / "frames");
    write_text_atomically(dir_ / "case.toml", params_.to_toml());
  }

  void continue_from(const Checkpoint& resume) {
    load_particles(resume, ps_);
    solver_.set_clock(resume.real("solver/time"), resume.real("solver/dt"),
                      resume.real("solver/step_limit"));
    st_.load(resume);
    progress_.say(fmt::format("continuing from the checkpoint at t = {} s (step {:.0f})",
                              solver_.time(), st_.steps));
  }

  // A settled start: run behind the closed gate, then release at t = 0.
  void settle() {
    progress_.say(fmt::format("settling behind the gate for {} s", info_.settle_time));
    auto& u = ps_.velocity();
    while (solver_.time() < info_.settle_time - 1e-12) {
      solver_.set_dt(std::min(solver_.dt(), info_.settle_time - solver_.time()));
      // Wall motions (a lifted gate) start at release, not while settling.
      solver_.step();
    }
    if (bc_.settings.wall_motions.empty()) remove_group(ps_, gate_walls);
    for (std::size_t i = 0; i < ps_.size(); ++i) u[i] = Vec<D>::zero();
    const double dt = solver_.stable_dt();
    solver_.set_clock(0.0, dt, dt);
  }

  // The frame series, the surface profiles of a column and the time series, continued from the
  // checkpoint's rows and frames when it is a restart.
  void open_outputs(const Checkpoint* resume) {
    if (resume)
      pvd_.restore(resume->real_block("run/pvd_times"), split_lines(resume->text("run/pvd_files")));
    if (column()) fs::create_directories(dir_ / "surface");
    if (grid_) grid_->open(resume);
    if (resume)
      series_.emplace(CsvWriter::resume(dir_ / "timeseries.csv",
                                        series_columns(across_width(), info_.cylinder),
                                        static_cast<std::size_t>(st_.series_rows)));
    else
      series_.emplace(dir_ / "timeseries.csv", series_columns(across_width(), info_.cylinder));
    open_regimes(resume, true);
    ranks_.open_balance(dir_ / "balance.csv", resume != nullptr, solver_.time());
  }

  // The regimes' outputs of a mu(I) material: their files where writes (process 0).
  void open_regimes(const Checkpoint* resume, bool writes) {
    if (!info_.regimes) return;
    regimes_.emplace(info_, bc_.settings.gravity, density_, dir_,
                     resume ? std::optional<std::size_t>(st_.series_rows) : std::nullopt, writes);
  }

  bool column() const { return info_.type == "column"; }
  bool across_width() const { return D == 3 && info_.width > 0.0 && !info_.cylinder; }
  bool front_below_spacing() const {
    return info_.front_thickness > 0.0 && info_.front_thickness < info_.spacing;
  }

  // Land exactly on output times and on the end time by splitting what remains into equal steps
  // no longer than the stable one: the step then changes smoothly. A single short landing step
  // would inflate the pressure of that step, whose number-density term scales with 1/dt^2, and
  // the frame would show it. lands: this step reaches the target.
  double landing_dt(bool& lands) const {
    double target = std::min(st_.next_output, info_.end_time);
    if (static_cast<std::size_t>(st_.next_profile) < info_.profile_times.size())
      target = std::min(target, info_.profile_times[static_cast<std::size_t>(st_.next_profile)]);
    const double remaining = target - solver_.time();
    const double landing_steps = std::max(1.0, std::ceil(remaining / solver_.dt() - 1e-9));
    lands = landing_steps == 1.0;
    return remaining / landing_steps;
  }

  // A step that fails (a solve that does not converge, a non-finite value, a particle leaving
  // the domain, a Courant number above its limit) is taken again from the last good state with
  // half the dt, at most max_retries times. dt becomes the step taken; false when the last retry
  // failed too (failure_ says why; the state is the last good one).
  bool step_with_retries(double& dt, bool lands) {
    const auto backup0 = Clock::now();
    store_particles(ps_, before_step_, Fields::state);
    st_.phase_seconds[phase_count + 1] += seconds_since(backup0);
    const double t_before = solver_.time();
    for (int attempt = 0;; ++attempt) {
      solver_.set_dt(dt);
      // The step that lands on an output or profile time (not a retry's shorter one).
      // And every step of a grid's time window, which averages the diagnostics too.
      solver_.set_diagnostics_due((attempt == 0 && lands) ||
                                  (grid_ && grid_->in_window(t_before + dt, st_.next_output)));
      try {
        solver_.step();
        for (int ph = 0; ph < phase_count; ++ph)
          st_.phase_seconds[static_cast<std::size_t>(ph)] += solver_.last_stats().phase_seconds[ph];
        return true;
      } catch (const StepFailure& e) {
        load_particles(before_step_, ps_, Fields::state);
        solver_.set_time(t_before);
        if (attempt == info_.max_retries) {
          failure_ = fmt::format(
              "the step from t = {:.6g} s failed with dt = {:.3g} s after {} "
              "retr{}: {}",
              t_before, dt, info_.max_retries, info_.max_retries == 1 ? "y" : "ies", e.what());
          return false;
        }
        progress_.warn(fmt::format("step from t = {:.6g} s failed: {}; retrying with dt = {:.3g} s",
                                   t_before, e.what(), 0.5 * dt));
        dt *= 0.5;
        ++st_.retried_steps;
      }
    }
  }

  // The counters and the flow measures after a step.
  void count_step() {
    stats_ = ranks_.summed(solver_.last_stats());
    const StepStats& s = stats_;
    ++st_.steps;
    ++steps_here_;
    st_.ppe_iterations += s.ppe_iterations;
    for (const auto& [at, w] : {std::pair{0, s.work}, std::pair{3, s.wall_work}}) {
      st_.work[at] += w.particles;
      st_.work[at + 1] += w.list_entries;
      st_.work[at + 2] += w.ppe_entries;
    }
    st_.viscosity_iterations += s.viscosity_iterations;
    st_.neighbor_builds += s.neighbor_builds;
    if (s.escaped > 0) {
      st_.escaped += s.escaped;
      progress_.warn(
          fmt::format("t = {:.6g} s: {} particle{} left the domain and {} removed "
                      "({:.0f} so far)",
                      solver_.time(), s.escaped, s.escaped == 1 ? "" : "s",
                      s.escaped == 1 ? "was" : "were", st_.escaped));
    }
  }

  // What is due after a step of dt: the flow measures, a row of the time series, profiles, a
  // frame, a checkpoint; distributed, the writing process measures and writes them from the
  // whole state (with the walls where a frame, a profile or a checkpoint reads them).
  void write_outputs(double dt) {
    const auto output0 = Clock::now();
    const double t = solver_.time();
    const bool row_due = static_cast<long>(st_.steps) % info_.timeseries_every == 0;
    const bool profile_due =
        static_cast<std::size_t>(st_.next_profile) < info_.profile_times.size() &&
        t >= info_.profile_times[static_cast<std::size_t>(st_.next_profile)] - 1e-12;
    const bool frame_due = t >= st_.next_output - 1e-12;
    const bool checkpoint_due =
        ranks_.from_root((info_.checkpoint_every > 0 &&
                          static_cast<long>(st_.steps) % info_.checkpoint_every == 0) ||
                         (info_.checkpoint_wall_interval > 0.0 &&
                          seconds_since(last_checkpoint_) >= info_.checkpoint_wall_interval));
    if (regimes_) regimes_->advance(ps_, dt);
    // The frames' particles come from each process (write_particles_frame): the walls are
    // gathered for the profiles and the checkpoint.
    ParticleSet<D>& all = ranks_.whole(ps_, profile_due || checkpoint_due);
    ranks_.on_root([&] {
      fm_ = measure_flow(all, info_, density_);
      st_.stop.add(t, fm_.kinetic_energy);
      if (grid_) grid_->after_step(all, t, dt, st_.next_output);
      if (regimes_ && (row_due || profile_due || frame_due)) regimes_->classify(all);
      if (row_due) record(all, dt);
      if (profile_due) {
        write_profiles(all, info_, t, dir_);
        if (regimes_) regimes_->fits(all, t);
      }
      if (frame_due) write_frame(all);
    });
    if (row_due) {
      ++st_.series_rows;
      ranks_.record_balance(ps_, solver_.time(), solver_.time() / t_ref_);
    }
    if (profile_due) ++st_.next_profile;
    if (frame_due) {
      write_particles_frame();
      ++st_.frame;
      st_.next_output += info_.output_interval;
    }
    if (checkpoint_due) save_checkpoint(all);
    st_.phase_seconds[phase_count] += seconds_since(output0);
  }

  // The outputs of frame st_.frame that come from the whole state, on process 0: the surface,
  // the interface and the grid (the caller counts it).
  void write_frame(const ParticleSet<D>& all) {
    if (column())
      write_surface(all, info_, solver_.time(),
                    dir_ / fmt::format("surface/h_{:05d}.csv", st_.frame));
    if (regimes_) regimes_->interface(all, solver_.time(), st_.frame);
    if (grid_) grid_->write_frame(all, solver_.time(), st_.frame);
    verbose(fmt::format("frame {} at t = {} s", st_.frame, solver_.time()));
  }

  // The particles of frame st_.frame, in the .pvd (RunRanks::write_frame_particles).
  void write_particles_frame() {
    if (info_.write_vtu)
      ranks_.write_frame_particles(ps_, dir_, fmt::format("frame_{:05d}", st_.frame),
                                   solver_.time(), pvd_);
  }

  // A row of the time series of the whole state after a step of dt_used (the caller counts it).
  void record(const ParticleSet<D>& all, double dt_used) {
    const StepStats& s = stats_;
    std::vector<double> row = {solver_.time(), solver_.time() / t_ref_,
                               dt_used,        double(s.ppe_iterations),
                               s.ppe_residual, double(s.viscosity_iterations),
                               fm_.max_speed,  fm_.kinetic_energy,
                               fm_.front,      fm_.tip,
                               fm_.height,     double(s.surface_particles)};
    if (across_width())
      row.insert(row.end(), {fm_.front_mid, fm_.front_wall, fm_.height_mid, fm_.height_wall});
    if (info_.cylinder) row.push_back(fm_.front_spread);
    series_->row(row);
    if (regimes_) regimes_->row(all, solver_.time());
  }

  // The checkpoint of the whole state (with its walls), written by process 0: a run restarts
  // from it on any number of processes.
  void save_checkpoint(const ParticleSet<D>& all) {
    ranks_.on_root([&] { write_checkpoint_of(all); });
    last_checkpoint_ = Clock::now();
    verbose(fmt::format("checkpoint at t = {} s", solver_.time()));
  }

  void write_checkpoint_of(const ParticleSet<D>& all) {
    Checkpoint c;  // the run's state; the particle fields are streamed from ps_
    c.reals["solver/time"] = {solver_.time()};
    c.reals["solver/dt"] = {solver_.dt()};
    c.reals["solver/step_limit"] = {solver_.step_limit()};
    LoopState now = st_;
    now.wall_seconds += seconds_since(wall0_);
    now.loop_seconds += seconds_since(loop0_);
    now.store(c);
    c.reals["run/pvd_times"] = pvd_.times();
    c.texts["run/pvd_files"] = join_lines(pvd_.files());
    c.texts["case/file"] = params_.file;
    c.texts["case/resolved"] = params_.to_toml();
    if (grid_) grid_->store(c);
    write_checkpoint(checkpoint_file(dir_), c, all);
  }

  // The final checkpoint (the end, the signal, or the last good state before a failure), the
  // failed state's frame, summary.json and the closing line.
  nlohmann::json finish() {
    progress_.finish();
    // Distributed, a signal that reached any process stops them all.
    const int signal = ranks_.any(stop_signal_received() != 0)
                           ? (stop_signal_received() != 0 ? stop_signal_received() : SIGTERM)
                           : 0;
    const bool interrupted = signal != 0 || stopped_by_caller_;
    // The loop ends before the final checkpoint, as it starts after the state at t = 0: the
    // checkpoint's time (final_checkpoint_seconds) is in wall_seconds.
    const double loop_seconds = st_.loop_seconds + seconds_since(loop0_);
    const auto final_checkpoint0 = Clock::now();
    const std::size_t particles = save_final_checkpoint();
    const double final_checkpoint_seconds = seconds_since(final_checkpoint0);
    if (!failure_.empty()) {
      // The backup restored the state only: the number density, rheology and diagnostics are
      // computed again at it, so that the frame shows them for the same particles.
      solver_.refresh_diagnostics();
      const ParticleSet<D>& all = ranks_.whole(ps_, true);
      ranks_.on_root([&] { write_vtu(dir_ / "failed_state.vtu", all, solver_.time()); });
    }
    const double wall = st_.wall_seconds + seconds_since(wall0_);
    nlohmann::json j;
    ranks_.on_root([&] {
      j = summary(interrupted, particles, wall, loop_seconds, final_checkpoint_seconds);
      write_text_atomically(dir_ / "summary.json", j.dump(2) + "\n");
    });
    progress_.say(fmt::format("{} after {:.0f} steps, t = {:.4f} s, {:.1f} s wall; summary in {}",
                              !failure_.empty() ? "FAILED"
                              : interrupted     ? "INTERRUPTED"
                                                : "done",
                              st_.steps, solver_.time(), wall, (dir_ / "summary.json").string()));
    if (column() && ranks_.root())
      progress_.say(fmt::format(
          "runout {} = {:.3f} ({} where the surface is {:.4g} m high), tip {:.3f}; "
          "H_inf/{} = {:.3f}; stop at t/sqrt(H0/g) = {}",
          info_.cylinder ? "(R_inf - R0)/R0" : "(x_f - L0)/L0", j["runout"].get<double>(),
          info_.cylinder ? "R_inf, the mean over the azimuth," : "x_f", info_.front_thickness,
          j["tip_runout"].get<double>(), info_.cylinder ? "R0" : "L0",
          j["final_height_over_L0"].get<double>(),
          j["stop_time_star"].is_null()
              ? std::string("- (still moving)")
              : fmt::format("{:.2f}", j["stop_time_star"].get<double>())));
    if (!failure_.empty())
      throw StepFailure(failure_ + " (last good state in " + (dir_ / "failed_state.vtu").string() +
                        "; continue with granmps run --restart " + dir_.string() +
                        " --set KEY=VALUE: a smaller numerics.courant, or what the failure "
                        "names)");
    if (interrupted)
      throw RunInterrupted(
          fmt::format("stopped by {} at t = {} s; continue with granmps run --restart {}",
                      signal != 0 ? fmt::format("signal {}", signal) : std::string("its caller"),
                      solver_.time(), dir_.string()));
    return j;
  }

  // The final checkpoint; returns the particles of the whole state.
  std::size_t save_final_checkpoint() {
    const ParticleSet<D>& all = ranks_.whole(ps_, true);
    save_checkpoint(all);
    return all.size();
  }

  // summary.json's content.
  nlohmann::json summary(bool interrupted, std::size_t particles, double wall, double loop_seconds,
                         double final_checkpoint_seconds) const {
    nlohmann::json j;
    j["case"] = info_.name;
    j["case_file"] = params_.file;
    j["type"] = info_.type;
    j["dimension"] = D;
    j["status"] = !failure_.empty() ? "failed" : interrupted ? "interrupted" : "completed";
    if (!failure_.empty()) j["failure"] = failure_;
    j["particles"] = particles;
    j["fluid_particles"] = fluid_;
    j["spacing_m"] = info_.spacing;
    j["density_relaxation_time_s"] = bc_.settings.density_relaxation_time;
    if (bc_.settings.channel_width > 0.0) {
      j["channel_width_m"] = bc_.settings.channel_width;
      j["channel_wall_friction"] = bc_.settings.channel_wall_friction;
    }
    j["threads"] = threads_;  // of each process
    if (ranks_.distributed()) {
      j["processes"] = ranks_.size();
      j["balance"] = {{"material_largest_over_mean_max", ranks_.largest_imbalance()},
                      {"splits", ranks_.splits()},
                      {"definition",
                       "the largest process's material particles over the mean, the most at "
                       "any time-series row; splits: by Zoltan's RCB, the first included"}};
    }
    j["simulated_seconds"] = solver_.time();
    j["wall_seconds"] = wall;
    j["startup_seconds"] = startup_seconds_;
    j["final_checkpoint_seconds"] = final_checkpoint_seconds;
    add_loop_summary(st_, loop_seconds, solver_.time(), static_cast<double>(fluid_), j);
    j["particle_field_bytes"] = ps_.field_bytes_per_particle();
    add_flow_summary(info_, D, fm_, st_.stop, j);
    j["frames"] = st_.frame;
    if (grid_) grid_->summarize(j);
    return j;
  }

  const CaseParams& params_;
  const RunOptions& opt_;
  const Clock::time_point wall0_ = Clock::now();
  const StopSignalGuard signals_{opt_.catch_signals};
  RunRanks<D> ranks_{launched_comm()};
  ParticleSet<D> ps_;  // this process's share: all of them on one
  BuiltCase<D> bc_;
  const CaseInfo info_;
  const double density_;
  Solver<D> solver_;
  Progress progress_;
  const fs::path dir_;
  const int threads_;
  PvdSeries pvd_;
  const double t_ref_;  // the time unit sqrt(H0/g) of t_star, s
  // grid/ and grid.pvd, where grid.write says so.
  std::optional<GridSeries<D>> grid_;
  LoopState st_;
  std::size_t fluid_ = 0;
  std::optional<CsvWriter> series_;
  std::optional<RegimeOutputs<D>> regimes_;  // a mu(I) material's flow regimes
  FlowMeasures fm_;                          // of the whole state (on the writing process)
  StepStats stats_;                          // of the last step, summed over the processes
  Clock::time_point loop0_, last_checkpoint_;
  double startup_seconds_ = 0.0;
  long steps_here_ = 0;             // steps of this invocation (the progress line's speed)
  std::string failure_;             // why the run failed; empty while it did not
  bool stopped_by_caller_ = false;  // RunOptions::after_step said stop
  Checkpoint before_step_;          // the last good state, for a retry with a smaller dt
};

template <int D>
nlohmann::json run(const CaseParams& params, const RunOptions& opt, const fs::path& restart_dir,
                   const Checkpoint* resume) {
  CaseRun<D> r(params, opt, restart_dir, resume);
  return r.run();
}

}  // namespace

fs::path default_run_dir(const CaseParams& params) {
  return fs::path("runs") / case_name(params);
}

fs::path run_directory(const CaseParams& params, const RunOptions& options) {
  return options.out_dir.empty() ? default_run_dir(params) : options.out_dir;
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
  // (by process 0 alone where distributed).
  int rank = 0;
  if (const MPI_Comm comm = launched_comm(); comm != MPI_COMM_NULL) MPI_Comm_rank(comm, &rank);
  if (!overrides.empty() && rank == 0)
    write_text_atomically(run_dir / "case.toml", params.to_toml());
  return params.integer("case.dimension") == 3 ? run<3>(params, options, run_dir, &c)
                                               : run<2>(params, options, run_dir, &c);
}

}  // namespace granmps
