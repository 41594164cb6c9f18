// The granmps command: run, check and benchmark cases.
#include <fmt/format.h>
#include <omp.h>
#include <CLI/CLI.hpp>
#include <cstdio>

#include "cases/builder.hpp"
#include "cases/params.hpp"
#include "io/checkpoint.hpp"
#include "io/render.hpp"
#include "io/scripts.hpp"
#include "commands/bench.hpp"
#include "commands/run.hpp"
#include "solver/solver.hpp"
#include "commands/sweep.hpp"

using namespace granmps;

namespace {

int check(const std::string& file, const std::vector<std::string>& sets) {
  const CaseParams p = parse_case(file, sets);
  // The geometry too (a block outside its tank, overlapping blocks, more particles than the
  // machine holds), as a run would build it.
  std::size_t particles = 0;
  if (p.integer("case.dimension") == 3) {
    ParticleSet<3> ps;
    build_case<3>(p, ps);
    particles = ps.size();
  } else {
    ParticleSet<2> ps;
    build_case<2>(p, ps);
    particles = ps.size();
  }
  fmt::print("{}", p.to_toml());
  fmt::print("# {} particles (material, walls and dummies)\n", particles);
  fmt::print("# {}: valid\n", file);
  return exit_ok;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granmps: dense granular flows with the MPS method and the mu(I) rheology"};
  app.require_subcommand(1);
  app.footer(
      "Exit codes: 0 success, 1 bad command line, 2 bad case file, 3 numerical failure (last "
      "state written), 4 output could not be written, 5 stopped by SIGINT/SIGTERM (checkpoint "
      "written; continue "
      "with run --restart RUN_DIR).");

  std::string case_file, out_dir, json_file, run_dir, field = "speed";
  std::vector<std::string> sets;
  int threads = 0;
  bool quiet = false, force = false, quick = false;

  auto* run = app.add_subcommand("run", "run a case into a run directory");
  std::string restart_dir;
  bool verbose = false;
  run->add_option("case", case_file, "case file (TOML); not needed with --restart");
  run->add_option("--restart", restart_dir,
                  "continue the run in this directory from its checkpoint (bit-identical)");
  run->add_flag("--verbose", verbose, "also a line per frame, checkpoint and retried step");
  run->add_option("--out", out_dir, "run directory (default runs/<case name>)");
  run->add_option("--set", sets, "override a case key: key=value (repeatable)");
  run->add_option("--threads", threads, "OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  run->add_flag("--quiet", quiet, "no progress output");
  run->add_flag("--force", force, "overwrite an existing run directory");

  auto* chk =
      app.add_subcommand("check", "validate a case and print it resolved, with defaults and units");
  chk->add_option("case", case_file, "case file (TOML)")->required();
  chk->add_option("--set", sets, "override a case key: key=value (repeatable)");

  auto* bench = app.add_subcommand(
      "bench", "measure speed: the two cases of cases/bench/ and a dam-break size sweep");
  bench->add_option("--json", json_file, "also write the records to this JSON file");
  bench->add_option("--threads", threads, "OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  bench->add_flag("--quick", quick, "small sizes and short times only");
  int repeat = BenchOptions{}.repeat;
  bench
      ->add_option("--repeat", repeat,
                   "runs of each short case; the record is the median, with the best (default 3)")
      ->check(CLI::PositiveNumber);

  auto* render =
      app.add_subcommand("render", "draw PNG frames (and an MP4 where ffmpeg exists) of a run");
  render->add_option("run_dir", run_dir, "run directory")->required();
  render->add_option("--field", field,
                     "field to colour by: speed, pressure, tau_xy, shear_rate, I, mu, eta, phi");
  render->add_flag("--quiet", quiet, "no progress output");

  auto* plot =
      app.add_subcommand("plot", "plot front, height, energy and profiles of a run (matplotlib)");
  plot->add_option("run_dir", run_dir, "run directory")->required();

  auto* reference = app.add_subcommand("reference", "print the case-file key reference (Markdown)");

  SweepOptions sweep_opt;
  auto* sweep = app.add_subcommand(
      "sweep", "run a case for several values of one key; table (and plot) across them");
  sweep->add_option("case", sweep_opt.case_file, "case file (TOML)")->required();
  sweep->add_option("--vary", sweep_opt.vary, "the key and its values: key=v1,v2,...")->required();
  sweep->add_option("--set", sweep_opt.sets, "override a key in every run: key=value (repeatable)");
  sweep->add_option("--out", sweep_opt.out_dir, "sweep directory (default runs/<case name>_sweep)");
  sweep->add_option("--threads", sweep_opt.threads, "total OpenMP threads (default: all)")
      ->check(CLI::PositiveNumber);
  sweep->add_option("--jobs", sweep_opt.jobs, "runs side by side, sharing the threads (default 1)")
      ->check(CLI::PositiveNumber);
  sweep->add_flag("--force", sweep_opt.force, "overwrite an existing sweep directory");

  auto* validate = app.add_subcommand(
      "validate", "run the validation cases and print a table of result against reference");
  validate->add_flag("--quick", quick, "coarse resolution (minutes instead of tens of minutes)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? exit_ok : exit_usage;
  }

  try {
    if (*chk) return check(case_file, sets);
    if (*run) {
      RunOptions opt;
      opt.out_dir = out_dir;
      opt.threads = threads;
      opt.quiet = quiet;
      opt.verbose = verbose;
      opt.force = force;
      if (!restart_dir.empty()) {
        if (!case_file.empty() || !out_dir.empty() || force) {
          fmt::print(stderr,
                     "granmps: error: --restart RUN_DIR continues the case recorded there; give "
                     "no CASE, --out or --force with it (change keys with --set)\n");
          return exit_usage;
        }
        restart_run(restart_dir, sets, opt);
        return exit_ok;
      }
      if (case_file.empty()) {
        fmt::print(stderr, "granmps: error: run needs a CASE file (or --restart RUN_DIR)\n");
        return exit_usage;
      }
      run_case(parse_case(case_file, sets), opt);
      return exit_ok;
    }
    if (*bench) return run_bench(BenchOptions{threads, quick, json_file, repeat});
    if (*render) return render_run(run_dir, field, quiet);
    if (*plot) return plot_run(run_dir);
    if (*sweep) return run_sweep(sweep_opt);
    if (*validate) return run_validation(quick);
    if (*reference) {
      fmt::print("{}", case_reference_markdown());
      return exit_ok;
    }
  } catch (const CaseError& e) {
    fmt::print(stderr, "granmps: error: {}\n", e.what());
    return exit_bad_case;
  } catch (const RunInterrupted& e) {
    fmt::print(stderr, "granmps: {}\n", e.what());
    return exit_interrupted;
  } catch (const CheckpointError& e) {
    fmt::print(stderr, "granmps: error: {}\n", e.what());
    return exit_bad_case;
  } catch (const StepFailure& e) {
    fmt::print(stderr, "granmps: simulation failed: {}\n", e.what());
    return exit_numerical;
  } catch (const std::exception& e) {
    fmt::print(stderr, "granmps: error: {}\n", e.what());
    return exit_io;
  }
  return exit_usage;
}
