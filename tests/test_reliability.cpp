// Reliability (issue 6): checkpoints that refuse corruption, bit-identical restarts after
// SIGTERM, files that survive SIGKILL whole, and failed steps retried with a smaller dt before a
// clean stop. The whole-run tests drive the granmps executable, as a user would.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <fmt/format.h>
#include <random>
#include <thread>

#include "cases/builder.hpp"
#include "io/checkpoint.hpp"
#include "run_helpers.hpp"

namespace granmps {
namespace {

using namespace granmps::testing;

const fs::path kExe = GRANMPS_EXE;

fs::path scratch_dir(const std::string& tag) {
  const fs::path d = fs::temp_directory_path() / fmt::format("granmps_rel_{}_{}", tag, ::getpid());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

void fill_random(ParticleSet<2>& ps, std::size_t n, unsigned seed) {
  ps.add_scalar("extra");
  ps.add_vector("drift");
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t i = 0; i < n; ++i) ps.add(Vec<2>{u(rng), u(rng)}, Kind::fluid, 0, 0);
  for (std::size_t i = 0; i < n; ++i) {
    ps.velocity()[i] = Vec<2>{u(rng), u(rng)};
    ps.pressure()[i] = u(rng);
    ps.scalar("extra")[i] = u(rng);
    ps.vector("drift")[i] = Vec<2>{u(rng), u(rng)};
  }
}

TEST(Checkpoint, RoundTripsEveryFieldBitForBit) {
  const fs::path dir = scratch_dir("roundtrip");
  ParticleSet<2> a;
  fill_random(a, 257, 1);
  Checkpoint c;
  store_particles(a, c);
  c.texts["note"] = "text with\nline breaks";
  write_checkpoint(dir / "c.bin", c);
  ParticleSet<2> b;
  b.add_scalar("extra");
  b.add_vector("drift");
  load_particles(read_checkpoint(dir / "c.bin"), b);
  ASSERT_EQ(b.size(), a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(a.position()[i][k], b.position()[i][k]);
      EXPECT_EQ(a.velocity()[i][k], b.velocity()[i][k]);
      EXPECT_EQ(a.vector("drift")[i][k], b.vector("drift")[i][k]);
    }
    EXPECT_EQ(a.pressure()[i], b.pressure()[i]);
    EXPECT_EQ(a.scalar("extra")[i], b.scalar("extra")[i]);
    EXPECT_EQ(a.integer("id")[i], b.integer("id")[i]);
  }
  EXPECT_EQ(read_checkpoint(dir / "c.bin").text("note"), "text with\nline breaks");
  fs::remove_all(dir);
}

// The run writes its checkpoints with the particle fields streamed from the set (no copy in
// memory); the file must be the very bytes of the copied form that the round trip above reads.
TEST(Checkpoint, StreamedParticlesWriteTheSameBytesAsCopiedOnes) {
  const fs::path dir = scratch_dir("streamed");
  ParticleSet<2> a;
  fill_random(a, 131, 3);
  Checkpoint meta;
  meta.reals["solver/time"] = {0.25};
  meta.texts["note"] = "x";
  Checkpoint copied = meta;
  store_particles(a, copied);
  write_checkpoint(dir / "copied.bin", copied);
  write_checkpoint(dir / "streamed.bin", meta, a);
  EXPECT_EQ(slurp(dir / "copied.bin"), slurp(dir / "streamed.bin"));
  EXPECT_EQ(read_checkpoint(dir / "streamed.bin").real_block("particle/drift").size(), 2u * 131u);
  fs::remove_all(dir);
}

// Each damaged file must be refused with a message naming the file and what is wrong.
TEST(Checkpoint, RefusesCorruptTruncatedForeignAndMismatchedFiles) {
  const fs::path dir = scratch_dir("corrupt");
  ParticleSet<2> a;
  fill_random(a, 50, 2);
  Checkpoint c;
  store_particles(a, c);
  write_checkpoint(dir / "good.bin", c);
  const std::string good = slurp(dir / "good.bin");
  const auto write = [&](const std::string& name, const std::string& bytes) {
    std::ofstream(dir / name, std::ios::binary) << bytes;
    return dir / name;
  };
  const auto refused_with = [&](const fs::path& file, const std::string& what) {
    try {
      read_checkpoint(file);
    } catch (const CheckpointError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(file.string()), std::string::npos) << m;
      EXPECT_NE(m.find(what), std::string::npos) << m;
      return;
    }
    ADD_FAILURE() << file << " was accepted";
  };
  std::string flipped = good;
  flipped[good.size() / 2] = static_cast<char>(flipped[good.size() / 2] ^ 0x10);
  refused_with(write("flipped.bin", flipped), "corrupt");
  refused_with(write("truncated.bin", good.substr(0, good.size() - 9)), "truncated");
  refused_with(write("foreign.bin", "<?xml version=\"1.0\"?>\n<VTKFile/>\n"), "not a granmps");
  std::string version = good;
  version[8] = 99;  // the format version follows the 8-byte magic word
  refused_with(write("version.bin", version), "format version 99");
  refused_with(dir / "missing.bin", "cannot open");

  // A checkpoint of a set without the field "extra" cannot fill one that has it.
  ParticleSet<2> plain;
  plain.add(Vec<2>{0.0, 0.0}, Kind::fluid);
  Checkpoint cp;
  store_particles(plain, cp);
  ParticleSet<2> wants_extra;
  wants_extra.add_scalar("extra");
  EXPECT_THROW(load_particles(cp, wants_extra), CheckpointError);
  fs::remove_all(dir);
}

// --- Whole runs through the executable ----------------------------------------------------

// A coarse one-sided collapse (20 particles across L0, 0.5 s): long enough to interrupt.
// The grid's time window spans every step (output.interval = 0.02 s), so that a stop falls inside
// one and the restart must continue its sums from the checkpoint.
const std::vector<std::string> kColumn = {
    "run",       (kSourceDir / "cases" / "column_a1.25.toml").string(),
    "--set",     "numerics.spacing=2.5e-3",
    "--set",     "case.end_time=0.5",
    "--set",     "grid.time_window=0.02",
    "--threads", "1",
    "--quiet"};

pid_t spawn(std::vector<std::string> args, const fs::path& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::vector<char*> argv;
    args.insert(args.begin(), kExe.string());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string l = log.string();
    if (!std::freopen(l.c_str(), "a", stderr)) ::_exit(127);
    ::execv(kExe.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

int run_exe(const std::vector<std::string>& args, const fs::path& log) {
  return wait_exit(spawn(args, log));
}

std::vector<std::string> with(std::vector<std::string> a, const std::vector<std::string>& more) {
  a.insert(a.end(), more.begin(), more.end());
  return a;
}

std::vector<std::string> restart_args(const fs::path& dir, const std::vector<std::string>& more) {
  return with({"run", "--restart", dir.string(), "--threads", "1", "--quiet"}, more);
}

std::size_t lines_in(const fs::path& file) {
  if (!fs::exists(file)) return 0;
  const std::string s = slurp(file);
  return static_cast<std::size_t>(std::count(s.begin(), s.end(), '\n'));
}

// summary.json without the wall-clock figures, which differ between any two runs.
nlohmann::json physics_of(const fs::path& summary) {
  nlohmann::json j = nlohmann::json::parse(slurp(summary));
  for (const char* k :
       {"wall_seconds", "startup_seconds", "final_checkpoint_seconds", "loop_wall_seconds",
        "particle_steps_per_second", "material_particle_steps_per_second",
        "wall_seconds_per_simulated_second", "phase_wall_seconds", "walls_time_share_estimate"})
    j.erase(k);
  if (j.contains("grid")) j["grid"].erase("wall_seconds");
  return j;
}

void expect_same_run(const fs::path& a, const fs::path& b) {
  EXPECT_EQ(physics_of(a / "summary.json"), physics_of(b / "summary.json"));
  EXPECT_EQ(slurp(a / "timeseries.csv"), slurp(b / "timeseries.csv"));
  EXPECT_EQ(slurp(a / "regimes.csv"), slurp(b / "regimes.csv"));
  EXPECT_EQ(slurp(a / "frames.pvd"), slurp(b / "frames.pvd"));
  const auto frames = read_pvd(a / "frames.pvd");
  ASSERT_FALSE(frames.empty());
  EXPECT_EQ(slurp(a / frames.back().second), slurp(b / frames.back().second))
      << "last frame " << frames.back().second << " differs";
  // Every grid frame: the one after the stop averages steps on either side of it.
  EXPECT_EQ(slurp(a / "grid.pvd"), slurp(b / "grid.pvd"));
  const auto grids = read_pvd(a / "grid.pvd");
  ASSERT_FALSE(grids.empty());
  for (const auto& [t, vti] : grids) {
    const std::string csv = vti.substr(0, vti.size() - 4) + ".csv";
    EXPECT_EQ(slurp(a / csv), slurp(b / csv)) << csv << " differs";
  }
}

class Reliability : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    reference_ = new fs::path(scratch_dir("reference") / "run");
    ASSERT_EQ(
        run_exe(with(kColumn, {"--out", reference_->string()}), reference_->parent_path() / "log"),
        0);
  }
  static void TearDownTestSuite() {
    fs::remove_all(reference_->parent_path());
    delete reference_;
  }
  static fs::path* reference_;
};
fs::path* Reliability::reference_ = nullptr;

// Waits until the run has written at least `rows` time-series rows (it is under way).
void wait_for_rows(const fs::path& dir, std::size_t rows) {
  for (int i = 0; i < 6000 && lines_in(dir / "timeseries.csv") < rows + 1; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

TEST_F(Reliability, SigtermThenRestartIsBitIdentical) {
  const fs::path base = scratch_dir("sigterm");
  const fs::path dir = base / "run";
  const pid_t pid = spawn(with(kColumn, {"--out", dir.string()}), base / "log");
  wait_for_rows(dir, 300);  // about a third of the run's 1,300 steps
  ::kill(pid, SIGTERM);
  EXPECT_EQ(wait_exit(pid), 5) << "SIGTERM exits with code 5 (interrupted, checkpoint written)";
  const nlohmann::json stopped = nlohmann::json::parse(slurp(dir / "summary.json"));
  EXPECT_EQ(stopped["status"], "interrupted");
  const double t_stop = stopped["simulated_seconds"];
  std::printf("  interrupted at t = %.4f s of 0.5 s\n", t_stop);
  EXPECT_GT(t_stop, 0.0);
  EXPECT_LT(t_stop, 0.5);
  ASSERT_EQ(run_exe(restart_args(dir, {}), base / "log"), 0);
  expect_same_run(*reference_, dir);
  fs::remove_all(base);
}

// Every file that a killed run had finished writing reads back whole: frames (VTU), the series
// (.pvd), the checkpoint, and complete time-series rows. The moments are drawn from a fixed seed,
// so that a failure can be reproduced; after the last kill the run is continued to its end and
// must equal the uninterrupted one.
TEST_F(Reliability, SigkillLosesOnlyWorkSinceTheCheckpointAndDamagesNoFile) {
  const fs::path base = scratch_dir("sigkill");
  const fs::path dir = base / "run";
  std::mt19937 rng(2026);
  std::uniform_int_distribution<int> rows(50, 250);
  const std::vector<std::string> every_50 = {"--set", "output.checkpoint_every=50"};
  bool started = false;
  for (int kill = 0; kill < 3; ++kill) {
    const std::size_t before = lines_in(dir / "timeseries.csv");
    const pid_t pid = started && fs::exists(checkpoint_file(dir))
                          ? spawn(restart_args(dir, every_50), base / "log")
                          : spawn(with(kColumn, with(every_50, {"--out", dir.string(), "--force"})),
                                  base / "log");
    started = true;
    wait_for_rows(dir, std::max<std::size_t>(before, 1) + static_cast<std::size_t>(rows(rng)));
    ::kill(pid, SIGKILL);
    EXPECT_EQ(wait_exit(pid), 128 + SIGKILL);

    const auto frames = read_pvd(dir / "frames.pvd");
    EXPECT_FALSE(frames.empty());
    for (const auto& [t, file] : frames) {
      const VtuFrame f = read_vtu(dir / file);
      EXPECT_GT(f.points.size(), 0u) << file;
      EXPECT_NEAR(f.time, t, 1e-12) << file;
    }
    const std::string series = slurp(dir / "timeseries.csv");
    EXPECT_EQ(series.back(), '\n') << "a time-series row was cut";
    EXPECT_NO_THROW(parse_csv(series, "timeseries.csv"));
    if (fs::exists(checkpoint_file(dir))) {
      const Checkpoint c = read_checkpoint(checkpoint_file(dir));
      std::printf("  kill %d: %zu frames whole, checkpoint at t = %.4f s\n", kill, frames.size(),
                  c.real("solver/time"));
    }
  }
  ASSERT_TRUE(fs::exists(checkpoint_file(dir)));
  ASSERT_EQ(run_exe(restart_args(dir, every_50), base / "log"), 0);
  expect_same_run(*reference_, dir);
  fs::remove_all(base);
}

const std::vector<std::string> kAbsurdFirstStep = {"--set", "numerics.dt_initial=0.05",
                                                   "--set", "case.end_time=0.1",
                                                   "--set", "output.interval=0.1"};

// A first step 100 times the stable one (dt_initial = 0.05 s, where the force-number limit gives
// 4e-4 s) moves the fastest particle about three spacings (measured: Courant number 3.1): the
// step fails on the Courant limit and is retried with half the dt until it holds; the run then
// completes.
TEST(Retry, AbsurdStepIsRetriedWithSmallerDt) {
  const fs::path base = scratch_dir("retry");
  const fs::path dir = base / "run";
  ASSERT_EQ(run_exe(with(with(kColumn, kAbsurdFirstStep), {"--out", dir.string()}), base / "log"),
            0)
      << slurp(base / "log");
  const nlohmann::json j = nlohmann::json::parse(slurp(dir / "summary.json"));
  EXPECT_EQ(j["status"], "completed");
  EXPECT_GE(j["retried_steps"].get<double>(), 1.0);
  const std::string log = slurp(base / "log");
  EXPECT_NE(log.find("retrying with dt"), std::string::npos) << log;
  fs::remove_all(base);
}

// With no retries allowed the same step stops the run cleanly: exit code 3, a message that says
// what (the Courant limit), where (particle, position) and when, the last good state written.
TEST(Retry, StepThatCannotBeSavedStopsCleanlyWithTheLastGoodState) {
  const fs::path base = scratch_dir("noretry");
  const fs::path dir = base / "run";
  EXPECT_EQ(run_exe(with(with(kColumn, kAbsurdFirstStep),
                         {"--out", dir.string(), "--set", "numerics.max_retries=0"}),
                    base / "log"),
            3);
  const std::string log = slurp(base / "log");
  std::printf("  message: %s", log.c_str());
  for (const char* what : {"Courant number", "particle", "step from t = 0 s", "failed_state.vtu"})
    EXPECT_NE(log.find(what), std::string::npos) << "message lacks '" << what << "': " << log;
  const nlohmann::json j = nlohmann::json::parse(slurp(dir / "summary.json"));
  EXPECT_EQ(j["status"], "failed");
  const VtuFrame last_good = read_vtu(dir / "failed_state.vtu");
  EXPECT_EQ(last_good.time, 0.0);
  const Checkpoint c = read_checkpoint(checkpoint_file(dir));
  EXPECT_EQ(c.real("solver/time"), 0.0);
  fs::remove_all(base);
}

}  // namespace
}  // namespace granmps

namespace granmps {
namespace {

// A NaN planted in one particle's velocity must stop the step with a message that names the
// field, the particle and the time, rather than spread through the solves unseen.
TEST(Retry, InjectedNanIsCaughtAndNamed) {
  const CaseParams p = parse_case((testing::kSourceDir / "cases" / "hydrostatic.toml").string(),
                                  {"numerics.spacing=0.025"});
  ParticleSet<2> ps;
  BuiltCase<2> bc = build_case<2>(p, ps);
  Solver<2> solver(ps, bc.settings, std::move(bc.rheology));
  solver.step();
  std::size_t victim = 0;
  while (!is_fluid(ps.kind()[victim])) ++victim;
  const int id = ps.integer("id")[victim];
  ps.velocity()[victim][1] = std::nan("");
  try {
    solver.step();
    ADD_FAILURE() << "the step went through with a NaN velocity";
  } catch (const StepFailure& e) {
    const std::string m = e.what();
    std::printf("  message: %s\n", m.c_str());
    EXPECT_NE(m.find("non-finite"), std::string::npos) << m;
    EXPECT_NE(m.find("velocity of particle"), std::string::npos) << m;
    EXPECT_NE(m.find(fmt::format("particle {}", id)), std::string::npos) << m;
    EXPECT_NE(m.find("t = "), std::string::npos) << m;
  }
}

}  // namespace
}  // namespace granmps

namespace granmps {
namespace {

// The PPE step (docs/method.md, Pressure): a cluster of unknowns with no surface particle makes the
// PPE matrix singular (with the PND source) and must be pinned. A lid of wall and dummy particles
// on the hydrostatic tank closes it: the water then has no free surface, and the step must pin one
// particle and still solve; without the lid nothing is pinned.
TEST(Ppe, ClosedBoxIsPinnedOnceAndSolves) {
  for (const bool lid : {false, true}) {
    const CaseParams p = parse_case((testing::kSourceDir / "cases" / "hydrostatic.toml").string(),
                                    {"numerics.spacing=0.025"});
    ParticleSet<2> ps;
    BuiltCase<2> bc = build_case<2>(p, ps);
    if (lid) {
      // Four rows above the water (0.5 m deep), spanning the tank between its side walls.
      for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 20; ++col)
          ps.add(Vec<2>{{0.0125 + 0.025 * col, 0.5125 + 0.025 * row}},
                 row < 2 ? Kind::wall : Kind::dummy);
    }
    Solver<2> solver(ps, bc.settings, std::move(bc.rheology));
    ASSERT_NO_THROW(solver.step());
    EXPECT_EQ(solver.last_stats().pinned_clusters, lid ? 1 : 0) << (lid ? "lid" : "open");
    for (std::size_t i = 0; i < ps.size(); ++i) ASSERT_TRUE(std::isfinite(ps.pressure()[i]));
  }
}

// The number-density term's relaxation time (docs/method.md, Pressure): in the hydrostatic tank
// at rest, one particle pushed a quarter spacing towards its neighbour is the compression alone
// (the divergence of the rest state is zero). Over dt the term's pressure goes as gamma_s rho /
// dt^2, so its kick (dt / rho) grad p goes as 1/dt: 16 times larger at dt/16. Relaxed over
// tau = dt_ref it goes as dt / tau^2: 16 times smaller. The compressibility term, which damps
// the solve towards p^n more at small steps, is off so that the PPE is linear in the source
// alone; 10% then covers the particle's own motion within the step (u dt < 1e-4 l0), and any
// other power of dt misses by a factor 2.
TEST(Ppe, NumberDensityKickStaysBoundedAsTheStepFalls) {
  const double dt_ref = 1e-3;  // s, near the force-number step of this spacing (1.3e-3 s)
  const auto kick = [&](double tau, double dt) {
    const CaseParams p = parse_case(
        (testing::kSourceDir / "cases" / "hydrostatic.toml").string(),
        {"numerics.spacing=0.025", "numerics.collision=false", "numerics.compressibility=0"});
    ParticleSet<2> ps;
    BuiltCase<2> bc = build_case<2>(p, ps);
    bc.settings.density_relaxation_time = tau;
    std::size_t pushed = 0;
    double best = 1e300;
    const Vec<2> centre{{0.25, 0.25}};
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (is_fluid(ps.kind()[i]) && norm(ps.position()[i] - centre) < best) {
        best = norm(ps.position()[i] - centre);
        pushed = i;
      }
    ps.position()[pushed][0] += 0.25 * 0.025;
    const Vec<2> x_pushed = ps.position()[pushed];
    Solver<2> solver(ps, bc.settings, std::move(bc.rheology));
    solver.set_dt(dt);
    solver.step();
    // The step reorders the particles: the pushed one is the fluid particle nearest its place.
    double fastest = 0.0;
    for (std::size_t i = 0; i < ps.size(); ++i)
      if (is_fluid(ps.kind()[i]) && norm(ps.position()[i] - x_pushed) < 0.1 * 0.025)
        fastest = std::max(fastest, norm(ps.velocity()[i]));
    return fastest;
  };
  const double over_dt = kick(0.0, dt_ref / 16) / kick(0.0, dt_ref);
  const double relaxed = kick(dt_ref, dt_ref / 16) / kick(dt_ref, dt_ref);
  EXPECT_NEAR(over_dt, 16.0, 1.6);
  EXPECT_NEAR(relaxed, 1.0 / 16.0, 0.1 / 16.0);
  EXPECT_GT(kick(dt_ref, dt_ref), 0.0);
}

}  // namespace
}  // namespace granmps

namespace granmps {
namespace {

// The retry backup holds the fields of Lifetime::state only (run.cpp): a step retried from it
// must be the step retried from a copy of every field, bit for bit, even when the other fields
// hold NaN (a field read before the step computes it would spread the NaN or change a bit). Run on
// a Newtonian dam break (diagnostics skipped between frames), a mu(I) column and the column with
// Coulomb walls (which read p+), each a few steps into its flow so that particles have re-sorted.
TEST(Retry, StateFieldsAloneDetermineTheRetriedStep) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"dambreak.toml", {"numerics.spacing=0.01"}},
      {"column_a1.25.toml", {"numerics.spacing=5e-3"}},
      {"column_a1.25.toml", {"numerics.spacing=5e-3", "material.wall_friction=\"coulomb\""}}};
  for (const auto& [file, sets] : cases) {
    SCOPED_TRACE(file + (sets.size() > 1 ? " (coulomb)" : ""));
    const CaseParams p = parse_case((testing::kSourceDir / "cases" / file).string(), sets);
    ParticleSet<2> ps;
    BuiltCase<2> bc = build_case<2>(p, ps);
    Solver<2> solver(ps, bc.settings, std::move(bc.rheology));
    solver.refresh_diagnostics();
    for (int s = 0; s < 8; ++s) solver.step();
    Checkpoint every, state;
    store_particles(ps, every);
    store_particles(ps, state, Fields::state);
    EXPECT_LT(state.reals.size(), every.reals.size());
    const double t0 = solver.time(), dt0 = solver.dt();
    solver.step();  // the attempt that a retry throws away
    const auto retry = [&](const Checkpoint& from, Fields which) {
      load_particles(from, ps, which);
      if (which == Fields::state) {
        for (auto& f : ps.scalars())
          if (f.lifetime == Lifetime::step) std::fill(f.data.begin(), f.data.end(), std::nan(""));
        for (auto& f : ps.ints())
          if (f.lifetime == Lifetime::step) std::fill(f.data.begin(), f.data.end(), -7);
      }
      solver.set_time(t0);
      solver.set_dt(dt0);
      solver.step();
      Checkpoint after;
      store_particles(ps, after);
      return after;
    };
    const Checkpoint a = retry(every, Fields::all), b = retry(state, Fields::state);
    ASSERT_EQ(a.reals.size(), b.reals.size());
    for (const auto& [name, v] : a.reals) {
      const auto& w = b.reals.at(name);
      ASSERT_EQ(v.size(), w.size()) << name;
      for (std::size_t i = 0; i < v.size(); ++i)
        ASSERT_TRUE(v[i] == w[i] || (std::isnan(v[i]) && std::isnan(w[i])))
            << name << "[" << i << "]: " << v[i] << " against " << w[i];
    }
    for (const auto& [name, v] : a.ints) EXPECT_EQ(v, b.ints.at(name)) << name;
  }
}

}  // namespace
}  // namespace granmps
