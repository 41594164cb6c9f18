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

// The flow does not depend on which sites beyond reach are particles: the dam break (its water
// runs along the floor, away from the walls above it) and a 3D channel collapse (the side walls
// above the deposit, the floor ahead of the front) run with the walls near the material and with
// the whole tank's. Only the order of the particles differs, so the operators' sums differ in
// round-off, which the flow grows: the dam break's kinetic energies differ by at most 8e-10 up to
// 0.085 s and its fronts by 4e-10 at 0.1 s (release build), but by then the splash has grown the
// round-off to 2e-4 in energy. A reach one wall radius short (3.6 l0: the walls' own number
// densities and PPE rows lose sites) moves the energy by 4e-4 to 1.6e-3 from 0.075 s to 0.085 s
// and the front by 3.5e-4 at 0.1 s. So the energies are compared row by row up to 0.085 s (the
// channel: to its end) at 1e-5, the fronts at the end at 1e-6: each bar lies at least 40 times
// below the short reach's figure and 1e4 times above the release build's round-off, which the
// ASan preset's arithmetic grows further (9e-6 of the energy at 0.1 s).
TEST(WallSites, TheFlowIsTheWholeTanksFlow) {
  struct Run {
    std::string file;
    std::vector<std::string> sets;
    double energies_until;  // s
  };
  const std::vector<Run> runs = {
      {"dambreak.toml", {"case.end_time=0.1"}, 0.085},
      {"channel3d_a1.25.toml", {"numerics.spacing=1e-2", "case.end_time=0.15"}, 0.15}};
  for (const auto& [file, sets, energies_until] : runs) {
    const std::string case_file = (kSourceDir / "cases" / file).string();
    std::vector<std::string> near = sets, all = sets;
    near.push_back("numerics.wall_sites=near_material");
    all.push_back("numerics.wall_sites=all");
    const auto a = run_and_load(parse_case(case_file, near), "near", 1);
    const auto b = run_and_load(parse_case(case_file, all), "all", 1);
    ASSERT_EQ(a.summary.at("status"), "completed") << a.failure;
    ASSERT_EQ(b.summary.at("status"), "completed") << b.failure;
    const double fa = a.summary.at("front_m").get<double>(),
                 fb = b.summary.at("front_m").get<double>();
    std::printf(
        "  %s: front %.12g m near the material, %.12g m whole tank; %lld and %lld "
        "particles\n",
        file.c_str(), fa, fb, a.summary.at("particles").get<long long>(),
        b.summary.at("particles").get<long long>());
    EXPECT_NEAR(fa, fb, 1e-6 * fb) << file;
    ASSERT_EQ(a.summary.at("steps"), b.summary.at("steps")) << file;
    const auto &ta = a.series["t_s"], &ka = a.series["kinetic_energy"],
               &kb = b.series["kinetic_energy"];
    double worst = 0.0;
    for (std::size_t k = 0; k < ta.size() && ta[k] <= energies_until + 1e-12; ++k)
      if (kb[k] > 0.0) worst = std::max(worst, std::abs(ka[k] - kb[k]) / kb[k]);
    std::printf("  %s: kinetic energies differ by at most %.2g of it up to %g s\n", file.c_str(),
                worst, energies_until);
    EXPECT_LT(worst, 1e-5) << file;
    EXPECT_LT(a.summary.at("particles").get<double>(), b.summary.at("particles").get<double>())
        << file;
  }
}

// Kept neighbour lists (numerics.neighbor_lists = "kept", Verlet lists) hold the same pairs within
// every radius as lists built every step: the dam break and the 3D channel collapse of the test
// above run both ways, and differ only where the particles are sorted at other steps (the order
// of the sums), which the same bars as above separate from a lost pair (a list short of one wall
// radius moved the energy by 4e-4 and more). Kept, the lists are built at fewer steps than the
// run takes; built every step, at every one.
TEST(KeptNeighbourLists, GiveTheFlowOfListsBuiltEveryStep) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> runs = {
      {"dambreak.toml", {"case.end_time=0.1"}},
      {"channel3d_a1.25.toml", {"numerics.spacing=1e-2", "case.end_time=0.15"}}};
  for (const auto& [file, sets] : runs) {
    const std::string case_file = (kSourceDir / "cases" / file).string();
    std::vector<std::string> kept = sets, every = sets;
    kept.push_back("numerics.neighbor_lists=kept");
    every.push_back("numerics.neighbor_lists=every_step");
    const auto a = run_and_load(parse_case(case_file, kept), "kept", 1);
    const auto b = run_and_load(parse_case(case_file, every), "every", 1);
    ASSERT_EQ(a.summary.at("status"), "completed") << a.failure;
    ASSERT_EQ(b.summary.at("status"), "completed") << b.failure;
    const double steps = b.summary.at("steps").get<double>();
    const double built_kept = a.summary.at("neighbor_builds").get<double>();
    std::printf("  %s: lists built at %.0f of %.0f steps kept, %.0f of %.0f every step\n",
                file.c_str(), built_kept, a.summary.at("steps").get<double>(),
                b.summary.at("neighbor_builds").get<double>(), steps);
    EXPECT_EQ(b.summary.at("neighbor_builds").get<double>(), steps) << file;
    EXPECT_LT(built_kept, 0.9 * a.summary.at("steps").get<double>()) << file;
    const double fa = a.summary.at("front_m").get<double>(),
                 fb = b.summary.at("front_m").get<double>();
    EXPECT_NEAR(fa, fb, 1e-6 * fb) << file;
    const auto &ta = a.series["t_s"], &ka = a.series["kinetic_energy"],
               &kb = b.series["kinetic_energy"];
    double worst = 0.0;
    for (std::size_t k = 0; k < std::min(ta.size(), kb.size()) && ta[k] <= 0.085 + 1e-12; ++k)
      if (kb[k] > 0.0) worst = std::max(worst, std::abs(ka[k] - kb[k]) / kb[k]);
    std::printf("  %s: fronts %.12g and %.12g m; kinetic energies differ by at most %.2g of it\n",
                file.c_str(), fa, fb, worst);
    EXPECT_LT(worst, 1e-5) << file;
  }
}

}  // namespace
}  // namespace granmps
