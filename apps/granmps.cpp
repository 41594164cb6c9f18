// The granmps command: run, check and benchmark cases.
#include <fmt/format.h>
#include <omp.h>
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <mpi.h>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "commands/bench.hpp"
#include "commands/converge.hpp"
#include "commands/launch_runs.hpp"
#include "commands/piv.hpp"
#include "commands/regime_outputs.hpp"
#include "commands/run.hpp"
#include "commands/run_ranks.hpp"
#include "commands/scaling_bench.hpp"
#include "commands/sweep.hpp"
#include "core/exit_codes.hpp"
#include "io/render.hpp"
#include "io/scripts.hpp"

using namespace granmps;

namespace {

int check(const std::string& file, const std::vector<std::string>& sets) {
  const CaseParams p = parse_case(file, sets);
  // The geometry too (a block outside its tank, overlapping blocks, more particles than the
  // machine holds), as a run would build it.
  const BuildCount particles = check_build(p);
  fmt::print("{}", p.to_toml());
  fmt::print(
      "# {} material particles, {} of a gate; the tank's walls have {:.0f} wall and "
      "dummy sites, particles where the material can reach them (numerics.wall_sites)\n",
      particles.material, particles.total - particles.material, particles.wall_sites);
  fmt::print("# {}: valid\n", file);
  return exit_ok;
}

// The number of processes of an MPI launch that started this one (mpirun -np R sets it in each
// process's environment: Open MPI as OMPI_COMM_WORLD_SIZE, MPICH's Hydra as PMI_SIZE), or 1.
int launched_ranks() {
  for (const char* name : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE"})
    if (const char* v = std::getenv(name)) {
      char* end = nullptr;
      const long n = std::strtol(v, &end, 10);
      if (end != v && *end == '\0' && n > 1) return static_cast<int>(n);
    }
  return 1;
}

// The command line: the subcommands and the options they fill (some shared between them).
struct Cli {
  std::string case_file, out_dir, json_file, run_dir, field = "speed", view = "side", restart_dir,
                                                      bench_only;
  std::vector<std::string> sets;
  int threads = 0;
  int processes = 1;  // validate --processes
  int repeat = BenchOptions{}.repeat;
  bool quiet = false, force = false, quick = false, verbose = false;
  SweepOptions sweep_opt;
  ConvergeOptions converge_opt;
  PivOptions piv_opt;
  RegimeTableOptions regimes_opt;
  ScalingBenchOptions scaling;
  CLI::App* run = nullptr;
  CLI::App* check = nullptr;
  CLI::App* bench = nullptr;
  CLI::App* render = nullptr;
  CLI::App* plot = nullptr;
  CLI::App* reference = nullptr;
  CLI::App* sweep = nullptr;
  CLI::App* converge = nullptr;
  CLI::App* validate = nullptr;
  CLI::App* piv = nullptr;
  CLI::App* regimes = nullptr;
};

void add_run_and_check(CLI::App& app, Cli& c) {
  c.run = app.add_subcommand("run", "run a case into a run directory");
  c.run->add_option("case", c.case_file, "case file (TOML); not needed with --restart");
  c.run->add_option("--restart", c.restart_dir,
                    "continue the run in this directory from its checkpoint (bit-identical)");
  c.run->add_flag("--verbose", c.verbose, "also a line per frame, checkpoint and retried step");
  c.run->add_option("--out", c.out_dir, "run directory (default runs/<case name>)");
  c.run->add_option("--set", c.sets, "override a case key: key=value (repeatable)");
  c.run->add_option("--threads", c.threads, "OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  c.run->add_flag("--quiet", c.quiet, "no progress output");
  c.run->add_flag("--force", c.force, "overwrite an existing run directory");

  c.check =
      app.add_subcommand("check", "validate a case and print it resolved, with defaults and units");
  c.check->add_option("case", c.case_file, "case file (TOML)")->required();
  c.check->add_option("--set", c.sets, "override a case key: key=value (repeatable)");
}

void add_bench_render_plot(CLI::App& app, Cli& c) {
  c.bench = app.add_subcommand(
      "bench", "measure speed: the two cases of cases/bench/ and a dam-break size sweep");
  c.bench->add_option("--json", c.json_file, "also write the records to this JSON file");
  c.bench->add_option("--threads", c.threads, "OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  c.bench->add_flag("--quick", c.quick, "small sizes and short times only");
  c.bench->add_option("--only", c.bench_only,
                      "only the records whose name starts with this (e.g. channel3d); the "
                      "speed-up and exponents need the whole bench");
  c.bench
      ->add_option("--repeat", c.repeat,
                   "runs of each short case; the record is the median, with the best (default 3)")
      ->check(CLI::PositiveNumber);
  ScalingBenchOptions& s = c.scaling;
  auto* scaling_case = c.bench->add_option(
      "--case", s.case_file,
      "instead: the strong scaling of the distributed step of this case on 1, 2, 4, ... and "
      "all the processes of `mpirun -np R` (docs/scaling.md)");
  c.bench->add_option("--set", c.sets, "with --case: override a key (repeatable)")
      ->needs(scaling_case);
  c.bench->add_option("--steps", s.steps, "with --case: timed steps (default 10)")
      ->check(CLI::PositiveNumber)
      ->needs(scaling_case);
  c.bench->add_option("--warmup", s.warmup, "with --case: steps before the timed ones (default 2)")
      ->check(CLI::NonNegativeNumber)
      ->needs(scaling_case);
  c.bench
      ->add_option("--wall-weight", s.wall_weight,
                   "with --case: a wall's or dummy's cost in the split, a material particle's "
                   "being 1 (default 0.01)")
      ->check(CLI::PositiveNumber)
      ->needs(scaling_case);

  c.render =
      app.add_subcommand("render", "draw PNG frames (and an MP4 where ffmpeg exists) of a run");
  c.render->add_option("run_dir", c.run_dir, "run directory")->required();
  c.render->add_option("--field", c.field,
                       "field to colour by: speed, pressure, tau_xy, shear_rate, I, mu, eta, phi "
                       "(not with --view top, which is coloured by the deposit height)");
  c.render
      ->add_option("--view", c.view,
                   "side (x-y, a 3D run projected along z; the default), mid-width (3D: the x-y "
                   "slice midway across) or top (3D: x-z from above, by deposit height)")
      ->check(CLI::IsMember(render_view_names()));
  c.render->add_flag("--quiet", c.quiet, "no progress output");

  c.plot =
      app.add_subcommand("plot", "plot front, height, energy and profiles of a run (matplotlib)");
  c.plot->add_option("run_dir", c.run_dir, "run directory")->required();

  c.reference = app.add_subcommand("reference", "print the case-file key reference (Markdown)");
}

// --processes N: each of a command's runs launched on N MPI processes (io/process.hpp:
// mpi_launcher), as `mpiexec -n N granmps run`.
void add_processes(CLI::App* command, int& processes, const char* what) {
  command
      ->add_option("--processes", processes,
                   fmt::format("MPI processes of each {} (default 1): mpiexec -n N granmps run; "
                               "the launcher is $GRANMPS_MPIEXEC, default mpiexec",
                               what))
      ->check(CLI::PositiveNumber);
}

void add_sweep_and_validate(CLI::App& app, Cli& c) {
  SweepOptions& s = c.sweep_opt;
  c.sweep = app.add_subcommand(
      "sweep", "run a case for several values of one key; table (and plot) across them");
  c.sweep->add_option("case", s.case_file, "case file (TOML)")->required();
  c.sweep->add_option("--vary", s.vary, "the key and its values: key=v1,v2,...")->required();
  c.sweep->add_option("--set", s.sets, "override a key in every run: key=value (repeatable)");
  c.sweep->add_option("--out", s.out_dir, "sweep directory (default runs/<case name>_sweep)");
  c.sweep->add_option("--threads", s.threads, "total OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  c.sweep->add_option("--jobs", s.jobs, "runs side by side, sharing the threads (default 1)")
      ->check(CLI::PositiveNumber);
  add_processes(c.sweep, s.processes, "run");
  c.sweep->add_flag("--force", s.force, "overwrite an existing sweep directory");

  ConvergeOptions& v = c.converge_opt;
  c.converge = app.add_subcommand(
      "converge", "run a case at spacings l0, l0/R, l0/R^2, ...; table and plot of convergence");
  c.converge->add_option("case", v.case_file, "case file (TOML)")->required();
  c.converge->add_option("--levels", v.levels, "number of spacings (default 3)")
      ->check(CLI::Range(2, 8));
  c.converge->add_option("--ratio", v.ratio, "ratio between successive spacings (default 2)")
      ->check(CLI::Range(1.05, 4.0));
  c.converge->add_option("--set", v.sets, "override a key at every level: key=value (repeatable)");
  c.converge->add_option("--out", v.out_dir, "directory (default runs/<case name>_converge)");
  c.converge->add_option("--threads", v.threads, "total OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  c.converge
      ->add_option("--samples", v.samples,
                   "realisations a level (default 1): seeds 1..S of numerics.jitter_seed, each "
                   "start moved by at most --jitter l0; the figures are their means, with "
                   "standard errors")
      ->check(CLI::Range(1, 1000));
  c.converge
      ->add_option("--jitter", v.jitter,
                   "numerics.position_jitter of the realisations, in l0 (default 1e-5)")
      ->check(CLI::Range(1e-12, 0.01));
  c.converge->add_option("--jobs", v.jobs, "realisations side by side, sharing the threads")
      ->check(CLI::PositiveNumber);
  add_processes(c.converge, v.processes, "level's run");
  c.converge->add_flag("--force", v.force, "overwrite an existing convergence directory");

  c.validate = app.add_subcommand(
      "validate", "run the validation cases and print a table of result against reference");
  c.validate->add_flag("--quick", c.quick,
                       "coarse resolution (minutes instead of tens of minutes)");
  add_processes(c.validate, c.processes, "validation case");
}

void add_piv(CLI::App& app, Cli& c) {
  PivOptions& o = c.piv_opt;
  c.piv = app.add_subcommand(
      "piv",
      "compare a run's grid velocity with a PIV field (CSV x, y, u, v): RMS and largest "
      "differences over the overlap");
  c.piv->add_option("run", o.run, "run directory (its grid.pvd), or a grid CSV (grid/grid_*.csv)")
      ->required();
  c.piv->add_option("--piv", o.piv_file, "PIV CSV: a header x,y,u,v (m, m/s), one vector a row")
      ->required();
  auto* time = c.piv->add_option("--time", o.time, "the grid frame nearest this time, s");
  c.piv->add_option("--frame", o.frame, "the grid frame of this number (default: the last)")
      ->excludes(time);
  c.piv->add_flag("--json", o.json, "print the figures as JSON");
}

void add_regimes(CLI::App& app, Cli& c) {
  RegimeTableOptions& o = c.regimes_opt;
  c.regimes = app.add_subcommand(
      "regimes",
      "the flow regimes of a run (regimes.csv): each region's stress and speed at "
      "given times, with the seed's findings checked");
  c.regimes->add_option("run_dir", o.run_dir, "run directory")->required();
  c.regimes->add_option("--t-star", o.t_stars, "times t / sqrt(H0/g) (default 1 2)")
      ->delimiter(',');
  c.regimes->add_option("--window", o.window, "averaging window in t* (default 0.1)")
      ->check(CLI::NonNegativeNumber);
  c.regimes->add_flag("--json", o.json, "print the figures as JSON");
}

// `granmps run`: a case, or the continuation of a run directory.
int run_command(const Cli& c) {
  RunOptions opt;
  opt.out_dir = c.out_dir;
  opt.threads = c.threads;
  opt.quiet = c.quiet;
  opt.verbose = c.verbose;
  opt.force = c.force;
  if (!c.restart_dir.empty()) {
    if (!c.case_file.empty() || !c.out_dir.empty() || c.force) {
      fmt::print(stderr,
                 "granmps: error: --restart RUN_DIR continues the case recorded there; give "
                 "no CASE, --out or --force with it (change keys with --set)\n");
      return exit_usage;
    }
    restart_run(c.restart_dir, c.sets, opt);
    return exit_ok;
  }
  if (c.case_file.empty()) {
    fmt::print(stderr, "granmps: error: run needs a CASE file (or --restart RUN_DIR)\n");
    return exit_usage;
  }
  run_case(parse_case(c.case_file, c.sets), opt);
  return exit_ok;
}

// This process's number in an MPI launch (0 without one).
int launched_rank() {
  for (const char* name : {"OMPI_COMM_WORLD_RANK", "PMI_RANK"})
    if (const char* v = std::getenv(name)) return std::atoi(v);
  return 0;
}

// The chosen subcommand; its errors map to the exit codes. Distributed (mpirun granmps run),
// the failures of the case, the checkpoint, a step, a signal or an output reach every process
// together (commands/run_ranks.hpp) and process 0 reports them; any other failure is this
// process's alone: it says so and stops the launch, whose other processes would wait for it,
// but where they serve the runs of process 0's command (`served`: commands/launch_runs.hpp),
// which ends their service instead.
int dispatch(const Cli& c, bool served) {
  const bool reports = launched_rank() == 0;
  try {
    if (*c.check) return check(c.case_file, c.sets);
    if (*c.run) return run_command(c);
    if (*c.bench && !c.scaling.case_file.empty()) {
      ScalingBenchOptions o = c.scaling;
      o.sets = c.sets;
      o.json_file = c.json_file;
      if (c.threads > 0) omp_set_num_threads(c.threads);
      start_launched_mpi();
      return run_scaling_bench(o);
    }
    if (*c.bench)
      return run_bench(BenchOptions{c.threads, c.quick, c.json_file, c.repeat, c.bench_only});
    if (*c.render) return render_run(c.run_dir, c.field, render_view(c.view), c.quiet);
    if (*c.plot) return plot_run(c.run_dir);
    if (*c.sweep) return run_sweep(c.sweep_opt);
    if (*c.converge) return run_converge(c.converge_opt);
    if (*c.validate)
      return served ? validate_on_launch(c.quick) : run_validation(c.quick, c.processes);
    if (*c.piv) return run_piv(c.piv_opt);
    if (*c.regimes) return print_regime_table(c.regimes_opt);
    if (*c.reference) {
      fmt::print("{}", case_reference_markdown());
      return exit_ok;
    }
  } catch (...) {
    const FailureExit f = failure_exit(std::current_exception());
    if (f.local && launched_ranks() > 1 && !served) {
      fmt::print(stderr, "{} (on process {} of {}); stopping every process\n", f.line,
                 launched_rank(), launched_ranks());
      MPI_Abort(MPI_COMM_WORLD, f.status);
    }
    if (f.local || reports) fmt::print(stderr, "{}\n", f.line);
    return f.status;
  }
  return exit_usage;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granmps: dense granular flows with the MPS method and the mu(I) rheology"};
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad command line, 2 bad case file (or PIV input), 3 numerical "
      "failure (last "
      "state written), 4 output could not be written, 5 stopped by SIGINT/SIGTERM (checkpoint "
      "written; continue "
      "with run --restart RUN_DIR).");
  Cli cli;
  add_run_and_check(app, cli);
  add_bench_render_plot(app, cli);
  add_sweep_and_validate(app, cli);
  add_piv(app, cli);
  add_regimes(app, cli);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? exit_ok : exit_usage;
  }
  // `run` splits a case among the processes of an MPI launch; the commands that start runs
  // drive them from process 0 and run each on every process (commands/launch_runs.hpp); every
  // other command would run whole in each process and write the same files.
  if (const int ranks = launched_ranks(); ranks > 1) {
    const bool scaling = *cli.bench && !cli.scaling.case_file.empty();
    const bool starts_runs =
        *cli.sweep || *cli.converge || *cli.validate || (*cli.bench && !scaling);
    if (!*cli.run && !scaling && !starts_runs) {
      if (launched_rank() == 0)
        fmt::print(stderr,
                   "granmps: error: started as one of {} MPI processes (mpirun -np {}); only "
                   "`granmps run`, `sweep`, `converge`, `validate` and `bench` run "
                   "distributed: run this command without mpirun (or with -np 1) and give it "
                   "threads with --threads N\n",
                   ranks, ranks);
      return exit_usage;
    }
    start_launched_mpi();
    // Served where MPI finds the launch that the environment names (a process given the
    // variables by hand is one process alone and runs the command as such).
    if (starts_runs && launch_serves_runs()) {
      const int launched = launch_processes();
      int unused = 1;  // bench has no --processes
      int& processes = *cli.sweep      ? cli.sweep_opt.processes
                       : *cli.converge ? cli.converge_opt.processes
                       : *cli.validate ? cli.processes
                                       : unused;
      if (processes != 1 && processes != launched) {
        if (launched_rank() == 0)
          fmt::print(stderr,
                     "granmps: error: --processes {} under mpirun -np {}: each run takes every "
                     "process of the launch; give no --processes (or --processes {})\n",
                     processes, launched, launched);
        return exit_usage;
      }
      processes = launched;
      if (launched_rank() != 0) return serve_launch_runs();
      const int status = dispatch(cli, true);
      end_launch_runs(status);
      return status;
    }
  }
  return dispatch(cli, false);
}
