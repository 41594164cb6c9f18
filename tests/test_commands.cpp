// The granmps command as a user meets it (issue 5): every command has --help, an existing run
// directory is not overwritten without --force, and a sweep over the aspect ratio gives the
// runout table and plot with the experimental laws; the bench reports the median of its repeats.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <tuple>

#include <fmt/format.h>

#include "commands/bench.hpp"
#include "commands/converge.hpp"
#include "run_helpers.hpp"

namespace granmps {
namespace {

using namespace granmps::testing;

const fs::path kExe = GRANMPS_EXE;

TEST(Commands, EveryCommandHasHelp) {
  for (const char* cmd : {"", "run", "check", "render", "plot", "bench", "sweep", "validate",
                          "reference", "piv", "regimes"}) {
    const auto [rc, out] = shell(fmt::format("{} {} --help", kExe.string(), cmd));
    EXPECT_EQ(rc, 0) << cmd << ": " << out;
    EXPECT_NE(out.find("Usage"), std::string::npos) << cmd << ": " << out;
  }
  // The exit codes are documented in the top-level help.
  const auto [rc, out] = shell(kExe.string() + " --help");
  for (const char* code : {"0 success", "1 bad command line", "2 bad case file",
                           "3 numerical failure", "4 output", "5 stopped by SIGINT/SIGTERM"})
    EXPECT_NE(out.find(code), std::string::npos) << code;
}

// Under mpirun -np 2 each process would run the whole case into the same run directory: the
// command refuses before it writes anything (the environment of an Open MPI and an MPICH launch).
// Under mpirun only `run` is distributed (tests/mpi/test_distributed_runs.py runs it); any other
// command would run whole in every process, and refuses before it writes anything.
TEST(Commands, OnlyTheCommandsThatRunCasesRunAsSeveralMpiProcesses) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_cmd_mpi_{}", ::getpid());
  fs::remove_all(dir);
  // A command that would run whole in every process and write the same files is refused, with
  // what to do instead (the commands that run cases under mpirun: tests/mpi/).
  for (const char* env : {"OMPI_COMM_WORLD_SIZE=2", "PMI_SIZE=2"}) {
    const auto [rc, out] =
        shell(fmt::format("{} {} render {}", env, kExe.string(), (dir / "run").string()));
    EXPECT_EQ(rc, 1) << env << ": " << out;
    EXPECT_NE(out.find("2 MPI processes"), std::string::npos) << out;
    EXPECT_NE(out.find("only `granmps run`, `sweep`, `converge`, `validate` and `bench` run"),
              std::string::npos)
        << out;
    EXPECT_NE(out.find("without mpirun (or with -np 1)"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir)) << env;
  }
  // One rank is a plain run.
  const auto [rc, out] =
      shell(fmt::format("OMPI_COMM_WORLD_SIZE=1 {} run {}/cases/hydrostatic.toml --out {} --set "
                        "numerics.spacing=0.05 --set case.end_time=0.01 --quiet",
                        kExe.string(), kSourceDir.string(), dir.string()));
  EXPECT_EQ(rc, 0) << out;
  fs::remove_all(dir);
}

TEST(Commands, ExistingRunDirectoryNeedsForce) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_cmd_force_{}", ::getpid());
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "precious.txt") << "keep me\n";
  const std::string run = fmt::format(
      "{} run {}/cases/hydrostatic.toml --out {} --set numerics.spacing=0.05 --set "
      "case.end_time=0.01 --quiet",
      kExe.string(), kSourceDir.string(), dir.string());
  const auto [rc, out] = shell(run);
  EXPECT_EQ(rc, 4) << out;
  EXPECT_NE(out.find("--force"), std::string::npos) << out;
  EXPECT_EQ(slurp(dir / "precious.txt"), "keep me\n");
  EXPECT_EQ(shell(run + " --force").first, 0);
  EXPECT_FALSE(fs::exists(dir / "precious.txt"));
  fs::remove_all(dir);
}

// The sweep of the acceptance, at 10 particles across L0 (spacing 5 mm, L0 = 5 cm) and
// to t = 1.9 s (10 sqrt(H0/g) for a = 7): six runs, a table and a plot. For a >= 1 the runouts
// must lie in the band of channel experiments, 0.8 to 1.6 times Lube et al.'s (2005) law
// (docs/method.md, Known limits); a = 0.5 is left out of the band check: its column is 5
// particles tall at this spacing, too few to resolve the thin slide at the foot. The front is
// read where the deposit is one spacing thick: at this spacing the deposit's tail is a monolayer,
// thinner than the default h_f = 0.05 L0 = 2.5 mm resolves, and a monolayer that runs on moved
// the a = 5 runout from 7.96 to 9.15 (1.43 to 1.65 times the law) between realisations whose
// starts differ by round-off; with h_f = l0 four realisations give 7.36-7.80 (1.33-1.40).
TEST(Commands, SweepOverAspectRatioGivesTableAndPlot) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_cmd_sweep_{}", ::getpid());
  const auto [rc, out] = shell(fmt::format(
      "{} sweep {}/cases/column_a5.toml --vary column.aspect_ratio=0.5,1,2,3,5,7 --set "
      "numerics.spacing=5e-3 --set case.end_time=1.9 --set column.front_thickness=5e-3 --out {} "
      "--force --jobs 2 --threads 2",
      kExe.string(), kSourceDir.string(), dir.string()));
  std::printf("%s", out.c_str());
  ASSERT_EQ(rc, 0) << out;
  const Table t = parse_csv(slurp(dir / "sweep.csv"), "sweep.csv");
  ASSERT_EQ(t.rows(), 6u);
  const auto& a = t["aspect_ratio"];
  const auto& runout = t["runout"];
  for (std::size_t i = 0; i < t.rows(); ++i) {
    if (i > 0) {
      EXPECT_GT(runout[i], runout[i - 1]) << "runout grows with a";
    }
    if (a[i] < 1.0) continue;
    const double lube = a[i] < 2.3 ? 1.2 * a[i] : 1.9 * std::pow(a[i], 2.0 / 3.0);
    EXPECT_GE(runout[i] / lube, 0.8) << "a = " << a[i];
    EXPECT_LE(runout[i] / lube, 1.6) << "a = " << a[i];
  }
  EXPECT_GT(fs::file_size(dir / "sweep.png"), 10000u);
  fs::remove_all(dir);
}

// granmps converge at 10 and 20 particles across L0 (a = 1.25, to t* = 6, after the stop at
// t* = 5.4): two level rows, the order and Richardson rows, a plot. Measured: runout 2.25 and
// 2.08 (-7.8%), L1 front 0.075, L1 surface 0.082 (docs/method.md, Convergence). The bounds
// leave the round-off of a collapse room (1-3%, Known limits) and fail where the levels do not
// resolve the same deposit: a runout that moved by more than 15%, a surface that moved by more
// than a fifth of the deposit.
TEST(Commands, ConvergeWritesTheTableAndThePlot) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_cmd_conv_{}", ::getpid());
  const auto [rc, out] = shell(fmt::format(
      "{} converge {}/cases/column_a1.25.toml --levels 2 --set numerics.spacing=5e-3 --set "
      "case.end_time=0.48 --out {} --force --threads 2",
      kExe.string(), kSourceDir.string(), dir.string()));
  std::printf("%s", out.c_str());
  ASSERT_EQ(rc, 0) << out;
  const Table t = parse_csv(slurp(dir / "converge.csv"), "converge.csv");
  ASSERT_EQ(t.rows(), 4u);  // two levels, observed_order, richardson
  EXPECT_DOUBLE_EQ(t["spacing_m"][1], 2.5e-3);
  EXPECT_NEAR(t["runout_change"][1], 0.0, 0.15);
  EXPECT_GT(t["front_l1"][1], 0.0);
  EXPECT_LT(t["front_l1"][1], 0.3);
  EXPECT_LT(t["surface_l1"][1], 0.2);
  EXPECT_TRUE(std::isnan(t["runout"][2]));  // two levels give no order
  EXPECT_GT(fs::file_size(dir / "converge.png"), 10000u);
  fs::remove_all(dir);
}

// converge --samples: each level is the mean of its realisations (numerics.jitter_seed = 1, 2),
// with the standard error of that mean: the table's runout and H_inf are the means of the
// samples' summaries (to the digits the CSV holds), their standard errors those of two values
// (|a - b| / 2), and the level's mean front history is written for the plot.
TEST(Commands, ConvergeSamplesAreMeansOfSeededRealisations) {
  const fs::path dir = fs::temp_directory_path() / fmt::format("granmps_cmd_convs_{}", ::getpid());
  const auto [rc, out] = shell(
      fmt::format("{} converge {}/cases/column_a1.25.toml --levels 2 --samples 2 --jobs 2 --set "
                  "numerics.spacing=1e-2 --set case.end_time=0.3 --out {} --force --threads 2",
                  kExe.string(), kSourceDir.string(), dir.string()));
  ASSERT_EQ(rc, 0) << out;
  const Table t = parse_csv(slurp(dir / "converge.csv"), "converge.csv");
  for (std::size_t k = 0; k < 2; ++k) {
    const fs::path level = dir / fmt::format("level_{}", k);
    std::array<nlohmann::json, 2> s;
    for (std::size_t i = 0; i < 2; ++i)
      s[i] = nlohmann::json::parse(slurp(level / fmt::format("sample_{}/summary.json", i + 1)));
    for (int i = 1; i <= 2; ++i)
      EXPECT_NE(slurp(level / fmt::format("sample_{}/case.toml", i))
                    .find(fmt::format("jitter_seed = {}", i)),
                std::string::npos);
    EXPECT_EQ(t["samples"][k], 2.0);
    for (const auto& [column, error, key] :
         {std::tuple{"runout", "runout_stderr", "runout"},
          std::tuple{"final_height_over_L0", "height_stderr", "final_height_over_L0"}}) {
      const double a = s[0][key].get<double>(), b = s[1][key].get<double>();
      EXPECT_NEAR(t[column][k], 0.5 * (a + b), 1e-12) << column;
      EXPECT_NEAR(t[error][k], 0.5 * std::abs(a - b), 1e-12) << error;
    }
    EXPECT_TRUE(fs::exists(level / "mean_front.csv"));
    EXPECT_TRUE(fs::exists(level / "mean_surface.csv"));
  }
  EXPECT_GT(t["runout_change_stderr"][1], 0.0);
  fs::remove_all(dir);
}

// Richardson extrapolation on a figure with a known error, q = 2 + 0.3 l0^1.5 at l0 = 1, 1/2,
// 1/4: the observed order is 1.5 and the estimate 2, to round-off; a sequence whose differences
// change sign or grow gives none.
TEST(Commands, RichardsonRecoversAKnownOrder) {
  const auto q = [](double l0) { return 2.0 + 0.3 * std::pow(l0, 1.5); };
  const Extrapolation x = richardson(q(1.0), q(0.5), q(0.25), 2.0);
  EXPECT_NEAR(x.order, 1.5, 1e-12);
  EXPECT_NEAR(x.estimate, 2.0, 1e-12);
  EXPECT_TRUE(std::isnan(richardson(1.0, 0.9, 1.0, 2.0).order));     // not monotone
  EXPECT_TRUE(std::isnan(richardson(1.0, 1.1, 1.3, 2.0).estimate));  // diverging
}

// Every level is checked before the first runs: 1.61 m is no whole number of spacings at the
// second level (l0 = 6.67 mm), so nothing runs or is written, and the message names the level.
TEST(Commands, ConvergeChecksEveryLevelFirst) {
  const fs::path dir =
      fs::temp_directory_path() / fmt::format("granmps_cmd_conv_bad_{}", ::getpid());
  fs::remove_all(dir);
  const auto [rc, out] =
      shell(fmt::format("{} converge {}/cases/dambreak_lobovsky.toml --ratio 1.5 --out {}",
                        kExe.string(), kSourceDir.string(), dir.string()));
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("level 1"), std::string::npos) << out;
  EXPECT_NE(out.find("tank.length"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir));
}

// The bench reports the run of median time among repeats: one run slowed by the other tenants of
// a shared machine (docs/performance.md) moves the figure by one place at most.
TEST(Commands, BenchReportsTheMedianRun) {
  EXPECT_EQ(median_run({7.0}), 0u);
  EXPECT_EQ(median_run({3.0, 1.0, 2.0}), 2u);
  EXPECT_EQ(median_run({2.0, 9.0, 2.1}), 2u);       // a disturbed run does not count
  EXPECT_EQ(median_run({4.0, 1.0, 3.0, 2.0}), 3u);  // the lower median of an even count
  EXPECT_EQ(median_run({5.0, 5.0, 5.0}), 1u);       // the middle of equal times, stably
  EXPECT_THROW(median_run({}), std::invalid_argument);
}

// The bench's 3D record (the quick one: a channel collapse of 10,240 grains, 10 steps): it
// counts the material and reports the walls' shares. Within reach (6.7 l0) of the 16 x 20 x 32
// block lie about 14,000 wall and dummy sites (the floor's 4 layers over 30 x 40 columns, two
// side walls and the end wall, 4 layers over some 27 x 25 and 27 x 40): 58% of the particles,
// so the share lies in [0.45, 0.65]; the estimated shares of time and memory lie below it, since
// the material's loops, its viscous system and most PPE rows are the material's alone.
TEST(Commands, BenchGivesTheThreeDimensionalRecordWithTheWallsShares) {
  const fs::path json =
      fs::temp_directory_path() / fmt::format("granmps_bench_{}.json", ::getpid());
  const auto [rc, out] = shell(fmt::format("{} bench --quick --only channel3d --repeat 1 --json {}",
                                           kExe.string(), json.string()));
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("channel3d_N1e4: walls and dummies"), std::string::npos) << out;
  const auto j = nlohmann::json::parse(slurp(json));
  fs::remove(json);
  ASSERT_EQ(j["records"].size(), 1u);
  const auto& r = j["records"][0];
  EXPECT_EQ(r["fluid_particles"].get<double>(), 16.0 * 20.0 * 32.0);
  const double walls = r["walls_share"]["particles"].get<double>();
  EXPECT_GT(walls, 0.45);
  EXPECT_LT(walls, 0.65);
  EXPECT_LT(r["walls_time_share_estimate"].get<double>(), walls);
  EXPECT_LT(r["walls_memory_share_estimate"].get<double>(), walls);
  EXPECT_GT(r["ppe_iterations_per_step"].get<double>(), 0.0);
  EXPECT_GT(r["material_particle_steps_per_second"].get<double>(), 0.0);
}

}  // namespace
}  // namespace granmps
