// The tank's walls made particles only within reach of the material (physics/wall_lattice.hpp,
// docs/method.md, Walls): every site an operator can read exists, the others do not, and the
// flow is the one of the whole tank's walls.
#include <gtest/gtest.h>

#include <set>
#include <tuple>

#include "cases/builder.hpp"
#include "run_helpers.hpp"

namespace granmps {
namespace {

using testing::kSourceDir;
using testing::run_and_load;
using testing::RunOutput;

template <int D>
struct Sites {
  std::set<std::tuple<long, long, long>> at;  // the wall particles' lattice indices
  std::size_t walls = 0;
};

template <int D>
Sites<D> lattice_particles(ParticleSet<D>& ps, const TankLattice<D>& t) {
  Sites<D> s;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (is_fluid(ps.kind()[i]) || ps.integer("group")[i] != tank_walls) continue;
    const auto n = t.nearest(ps.position()[i]);
    s.at.insert({n[0], n[1], n[2]});
    ++s.walls;
  }
  return s;
}

// Every wall site within `reach` of a material particle is a particle, once; none lies more
// than reach plus a brick's diagonal beyond it (WallSites keeps whole bricks within
// ceil(reach / brick) bricks). Returns the wall particles.
template <int D>
std::size_t check_sites(ParticleSet<D>& ps, const TankLattice<D>& t, double reach,
                        const std::string& what) {
  const double slack = reach + 2.0 * WallSites<D>::brick * t.l0 * std::sqrt(double(D));
  const Sites<D> sites = lattice_particles(ps, t);
  EXPECT_EQ(sites.at.size(), sites.walls) << what << ": a site made a particle twice";
  std::vector<Vec<D>> material;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (is_fluid(ps.kind()[i])) material.push_back(ps.position()[i]);
  const auto distance = [&](const Vec<D>& x) {
    double d = 1e300;
    for (const auto& m : material) d = std::min(d, norm(x - m));
    return d;
  };
  std::size_t within = 0, missing = 0, far = 0;
  const auto lo = t.lo(), hi = t.hi();
  for (int k = lo[2]; k < hi[2]; ++k)
    for (int j = lo[1]; j < hi[1]; ++j)
      for (int i = lo[0]; i < hi[0]; ++i) {
        if (t.faces({i, j, k}) == 0) continue;
        const double d = distance(t.position({i, j, k}));
        const bool present = sites.at.count({i, j, k}) > 0;
        if (d <= reach) {
          ++within;
          missing += present ? 0 : 1;
        }
        if (present && d > slack) ++far;
      }
  std::printf("  %s: %zu wall particles of %.0f sites, %zu within reach\n", what.c_str(),
              sites.walls, t.wall_sites(), within);
  EXPECT_GT(within, 0u) << what;
  EXPECT_EQ(missing, 0u) << what << ": sites within reach of the material are not particles";
  EXPECT_EQ(far, 0u) << what << ": wall particles beyond reach and a brick";
  EXPECT_LT(static_cast<double>(sites.walls), t.wall_sites()) << what;
  return sites.walls;
}

// The solver makes the sites within reach particles (reach: the list radius and the largest
// re); when the material moves on, the sites behind it go once they are more than
// WallSites::drop_share of the walls, and those ahead of it come.
template <int D>
void check_case(const std::string& case_file, const std::vector<std::string>& sets) {
  const CaseParams p = parse_case((kSourceDir / "cases" / case_file).string(), sets);
  ParticleSet<D> ps;
  BuiltCase<D> bc = build_case<D>(p, ps);
  ASSERT_TRUE(bc.settings.tank_walls.has_value());
  const TankLattice<D> t = *bc.settings.tank_walls;
  const SolverSettings<D>& s = bc.settings;
  const double rmax = std::max({s.re_density, s.re_gradient, s.re_laplacian});
  const double reach = (2.0 * rmax + s.neighbor_skin) * s.spacing;
  Solver<D> solver(ps, bc.settings, std::move(bc.rheology));
  const std::size_t before = check_sites(ps, t, reach, case_file);
  // The material half a tank on, away from the end wall: new sites ahead, the old ones dropped.
  const double shift = std::floor(0.5 * t.nx) * t.l0;
  for (std::size_t i = 0; i < ps.size(); ++i)
    if (is_fluid(ps.kind()[i])) ps.position()[i][0] += shift;
  WallSites<D> sites;
  EXPECT_TRUE(sites.update(ps, t, reach, false));
  const std::size_t after = check_sites(ps, t, reach, case_file + " moved on");
  EXPECT_LT(after, before + before / 2) << "the sites behind the material were not dropped";
}

TEST(WallSites, EverySiteWithinReachOfTheMaterialIsAParticle2d) {
  check_case<2>("column_a1.25.toml", {"numerics.spacing=5e-3"});
}

TEST(WallSites, EverySiteWithinReachOfTheMaterialIsAParticle3d) {
  check_case<3>("channel3d_a1.25.toml", {"numerics.spacing=1e-2"});
}

// The dam break to 0.1 s (its water runs along the floor, away from the walls above it) and a 3D
// channel collapse to 0.15 s at 10 across (the side walls above the deposit, the floor ahead of
// the front), each run with the setting `a` and with `b` (one thread), checked to have the same
// flow: fronts within 1e-6 at the end, kinetic energies within 1e-5 row by row up to 0.085 s (the
// channel: to its end). Returns the two runs of each case for the checks of the caller. Why those
// bars: in the test below, round-off alone moves the dam break's energies by 8e-10 up to 0.085 s
// and its fronts by 4e-10 at 0.1 s (release build; the ASan preset's arithmetic grows it to 9e-6
// of the energy at 0.1 s, and by then the splash has grown it to 2e-4), while a list or a reach
// one wall radius short (3.6 l0: the walls' own number densities and PPE rows lose sites) moves
// the energy by 4e-4 to 1.6e-3 from 0.075 s to 0.085 s and the front by 3.5e-4 at 0.1 s: each bar
// lies at least 40 times below a lost pair's figure and 1e4 times above the release build's
// round-off.
std::vector<std::pair<RunOutput, RunOutput>> same_flow_both_ways(const std::string& a,
                                                                 const std::string& b) {
  struct Run {
    std::string file;
    std::vector<std::string> sets;
    double energies_until;  // s
  };
  const std::vector<Run> runs = {
      {"dambreak.toml", {"case.end_time=0.1"}, 0.085},
      {"channel3d_a1.25.toml", {"numerics.spacing=1e-2", "case.end_time=0.15"}, 0.15}};
  std::vector<std::pair<RunOutput, RunOutput>> out;
  for (const auto& [file, sets, energies_until] : runs) {
    const std::string case_file = (kSourceDir / "cases" / file).string();
    std::vector<std::string> with_a = sets, with_b = sets;
    with_a.push_back(a);
    with_b.push_back(b);
    auto ra = run_and_load(parse_case(case_file, with_a), "a", 1);
    auto rb = run_and_load(parse_case(case_file, with_b), "b", 1);
    EXPECT_EQ(ra.summary.at("status"), "completed") << ra.failure;
    EXPECT_EQ(rb.summary.at("status"), "completed") << rb.failure;
    const double fa = ra.summary.at("front_m").get<double>(),
                 fb = rb.summary.at("front_m").get<double>();
    EXPECT_NEAR(fa, fb, 1e-6 * fb) << file;
    EXPECT_EQ(ra.summary.at("steps"), rb.summary.at("steps")) << file;
    const auto &ta = ra.series["t_s"], &ka = ra.series["kinetic_energy"],
               &kb = rb.series["kinetic_energy"];
    double worst = 0.0;
    for (std::size_t k = 0; k < std::min(ta.size(), kb.size()) && ta[k] <= energies_until + 1e-12;
         ++k)
      if (kb[k] > 0.0) worst = std::max(worst, std::abs(ka[k] - kb[k]) / kb[k]);
    std::printf(
        "  %s: front %.12g m with %s, %.12g m with %s; kinetic energies differ by at "
        "most %.2g of it up to %g s\n",
        file.c_str(), fa, a.c_str(), fb, b.c_str(), worst, energies_until);
    EXPECT_LT(worst, 1e-5) << file;
    out.emplace_back(std::move(ra), std::move(rb));
  }
  return out;
}

// The flow does not depend on which sites beyond reach are particles; only the order of the
// particles differs, so the operators' sums differ in round-off. The walls near the material
// are fewer particles than the whole tank's.
TEST(WallSites, TheFlowIsTheWholeTanksFlow) {
  for (const auto& [near, all] :
       same_flow_both_ways("numerics.wall_sites=near_material", "numerics.wall_sites=all"))
    EXPECT_LT(near.summary.at("particles").get<double>(),
              all.summary.at("particles").get<double>());
}

// Kept neighbour lists (numerics.neighbor_lists = "kept", Verlet lists) hold the same pairs within
// every radius as lists built every step; the runs differ only where the particles are sorted at
// other steps (the order of the sums). Kept, the lists are built at fewer steps than the run
// takes; built every step, at every one.
TEST(KeptNeighbourLists, GiveTheFlowOfListsBuiltEveryStep) {
  for (const auto& [kept, every] :
       same_flow_both_ways("numerics.neighbor_lists=kept", "numerics.neighbor_lists=every_step")) {
    const double steps = every.summary.at("steps").get<double>();
    const double built = kept.summary.at("neighbor_builds").get<double>();
    std::printf("  lists built at %.0f of %.0f steps kept\n", built, steps);
    EXPECT_EQ(every.summary.at("neighbor_builds").get<double>(), steps);
    EXPECT_LT(built, 0.9 * steps);
  }
}

// Without a skin no list outlasts its step: the kept lists are built at every step, and the step
// is not failed for moving a particle from where they were built (as with lists built every step).
TEST(KeptNeighbourLists, WithoutASkinAreBuiltEveryStep) {
  const auto p = parse_case((kSourceDir / "cases" / "column_a1.25.toml").string(),
                            {"numerics.spacing=5e-3", "case.end_time=0.05",
                             "numerics.neighbor_skin=0", "numerics.neighbor_lists=kept"});
  const auto run = run_and_load(p, "no_skin", 1);
  ASSERT_EQ(run.summary.at("status"), "completed") << run.failure;
  EXPECT_EQ(run.summary.at("neighbor_builds"), run.summary.at("steps"));
  EXPECT_EQ(run.summary.at("retried_steps").get<double>(), 0.0);
}

}  // namespace
}  // namespace granmps
