// NeighborList<D>::build against a brute-force O(N^2) search with Box::displacement, on random
// particles with and without a periodic x axis, including particles outside the non-periodic
// sides (clamped into the edge cells) and pairs across the periodic seam.
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "core/particles.hpp"
#include "core/vec.hpp"
#include "neighbors/neighbor_list.hpp"

namespace granmps {
namespace tests {
namespace {

template <int D>
bool outside_box(const Vec<D>& x, const Box<D>& box) {
  for (int k = 0; k < D; ++k)
    if (x[k] < box.lo[k] || x[k] >= box.hi[k]) return true;
  return false;
}

// Random particles in the box; a fraction `stray` of them is moved outside the box along a
// random non-periodic axis, by up to `reach` (absolute length) beyond the side.
template <int D>
void fill_random(ParticleSet<D>& ps, const Box<D>& box, std::size_t n, double stray, double reach,
                 std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<int> open_axes;
  for (int k = 0; k < D; ++k)
    if (!box.periodic[k]) open_axes.push_back(k);
  for (std::size_t i = 0; i < n; ++i) {
    Vec<D> x;
    for (int k = 0; k < D; ++k) x[k] = box.lo[k] + unit(rng) * (box.hi[k] - box.lo[k]);
    if (!open_axes.empty() && unit(rng) < stray) {
      const int k =
          open_axes[static_cast<std::size_t>(unit(rng) * open_axes.size()) % open_axes.size()];
      const double out = (1e-9 + unit(rng)) * reach;
      x[k] = unit(rng) < 0.5 ? box.lo[k] - out : box.hi[k] + out;
    }
    box.wrap(x);
    ps.add(x, Kind::fluid);
  }
}

struct PairCounts {
  std::size_t pairs = 0;        // unordered pairs within the radius
  std::size_t seam_pairs = 0;   // of those, pairs that are neighbours only through the seam
  std::size_t stray_pairs = 0;  // of those, pairs with at least one particle outside the box
};

// Builds the list on ps and checks it against the brute-force search on the positions ps held
// before the build (indexed by the "id" field, which ParticleSet::add sets to the insertion index).
template <int D>
PairCounts check_against_brute_force(ParticleSet<D>& ps, const Box<D>& box, double radius,
                                     bool sort) {
  const std::size_t n = ps.size();
  // Positions by id, before build() permutes the fields.
  std::vector<Vec<D>> by_id(n);
  {
    const auto& ids = ps.integer("id");
    for (std::size_t i = 0; i < n; ++i) by_id[static_cast<std::size_t>(ids[i])] = ps.position()[i];
  }
  const double r2 = radius * radius;
  std::vector<std::vector<std::int32_t>> brute(n);
  PairCounts counts;
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = a + 1; b < n; ++b) {
      if (!(norm2(box.displacement(by_id[a], by_id[b])) < r2)) continue;
      brute[a].push_back(static_cast<std::int32_t>(b));
      brute[b].push_back(static_cast<std::int32_t>(a));
      ++counts.pairs;
      const Vec<D> raw = by_id[b] - by_id[a];
      if (!(norm2(raw) < r2)) ++counts.seam_pairs;
      if (outside_box(by_id[a], box) || outside_box(by_id[b], box)) ++counts.stray_pairs;
    }
  for (auto& s : brute) std::sort(s.begin(), s.end());

  NeighborList<D> list;
  list.build(ps, box, radius, sort);

  EXPECT_EQ(list.size(), n);
  EXPECT_EQ(list.pairs(), 2 * counts.pairs);
  EXPECT_EQ(list.radius(), radius);

  // build() permutes every field together: ids form a permutation, positions follow them.
  const auto& ids = ps.integer("id");
  std::vector<char> seen(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto id = static_cast<std::size_t>(ids[i]);
    EXPECT_LT(id, n);
    if (id >= n) return counts;
    EXPECT_EQ(seen[id], 0) << "id " << id << " appears twice";
    seen[id] = 1;
    if (!sort) {
      EXPECT_EQ(id, i) << "build(sort = false) must not reorder";
    }
    for (int k = 0; k < D; ++k) EXPECT_EQ(ps.position()[i][k], by_id[id][k]);
  }

  std::size_t mismatches = 0;
  for (std::size_t i = 0; i < n && mismatches < 10; ++i) {
    std::vector<std::int32_t> got;
    for (const std::int32_t* it = list.begin(i); it != list.end(i); ++it) {
      EXPECT_NE(static_cast<std::size_t>(*it), i) << "self pair listed";
      if (it + 1 != list.end(i)) {
        EXPECT_LT(*it, *(it + 1)) << "neighbours not ascending at " << i;
      }
      got.push_back(ids[static_cast<std::size_t>(*it)]);
    }
    EXPECT_EQ(list.count(i), got.size());
    std::sort(got.begin(), got.end());
    const auto& want = brute[static_cast<std::size_t>(ids[i])];
    if (got != want) {
      ++mismatches;
      ADD_FAILURE() << "particle id " << ids[i] << ": list has " << got.size()
                    << " neighbours, brute force " << want.size();
    }
  }

  // Symmetry: j lists i whenever i lists j (lists are ascending, so binary search).
  for (std::size_t i = 0; i < n; ++i)
    for (const std::int32_t* it = list.begin(i); it != list.end(i); ++it) {
      const auto j = static_cast<std::size_t>(*it);
      if (!std::binary_search(list.begin(j), list.end(j), static_cast<std::int32_t>(i))) {
        ADD_FAILURE() << "pair (" << i << ", " << j << ") not symmetric";
        return counts;
      }
    }
  return counts;
}

TEST(NeighborList, MatchesBruteForce2DClosedBox) {
  std::mt19937 rng(20240611u);
  Box<2> box;
  box.lo = Vec<2>{{-0.2, 0.0}};
  box.hi = Vec<2>{{0.8, 0.6}};
  const double radius = 0.05;  // 20 x 12 cells
  ParticleSet<2> ps;
  fill_random(ps, box, 3000, 0.1, 2.5 * radius, rng);
  const PairCounts c = check_against_brute_force(ps, box, radius, true);
  EXPECT_GT(c.pairs, 10000u);      // ~47k found (~39 neighbours each, fewer at edges): not vacuous
  EXPECT_GT(c.stray_pairs, 100u);  // clamped edge-cell particles were really exercised
  EXPECT_EQ(c.seam_pairs, 0u);     // no periodic axis, no seam
  // A second build on the already-sorted set must still be exact.
  check_against_brute_force(ps, box, radius, true);
}

TEST(NeighborList, MatchesBruteForce2DPeriodicX) {
  std::mt19937 rng(77u);
  Box<2> box;
  box.lo = Vec<2>{{0.0, -0.1}};
  box.hi = Vec<2>{{1.0, 0.5}};
  box.periodic[0] = true;
  const double radius = 0.047;  // 21 x 12 cells, cell size > radius on both axes
  ParticleSet<2> ps;
  fill_random(ps, box, 3500, 0.1, 1.5 * radius, rng);
  const PairCounts c = check_against_brute_force(ps, box, radius, true);
  EXPECT_GT(c.pairs, 10000u);
  EXPECT_GT(c.seam_pairs, 50u);    // pairs across x = lo / x = hi were exercised
  EXPECT_GT(c.stray_pairs, 100u);  // and particles below / above the open y sides
}

TEST(NeighborList, MatchesBruteForce2DUnsortedAndThinBox) {
  std::mt19937 rng(5u);
  Box<2> box;
  box.lo = Vec<2>{{0.0, 0.0}};
  box.hi = Vec<2>{{0.6, 0.07}};  // one cell high: the whole y range is one (clamped) row
  box.periodic[0] = true;
  const double radius = 0.05;
  ParticleSet<2> ps;
  fill_random(ps, box, 1500, 0.2, 2.0 * radius, rng);
  const PairCounts c = check_against_brute_force(ps, box, radius, false);
  EXPECT_GT(c.pairs, 1000u);
  EXPECT_GT(c.seam_pairs, 10u);
  EXPECT_GT(c.stray_pairs, 100u);
}

TEST(NeighborList, MatchesBruteForce3DClosedBox) {
  std::mt19937 rng(314159u);
  Box<3> box;
  box.lo = Vec<3>{{0.0, 0.0, 0.0}};
  box.hi = Vec<3>{{0.5, 0.4, 0.3}};
  const double radius = 0.08;  // 6 x 5 x 3 cells
  ParticleSet<3> ps;
  fill_random(ps, box, 1000, 0.1, 1.5 * radius, rng);
  const PairCounts c = check_against_brute_force(ps, box, radius, true);
  EXPECT_GT(c.pairs, 5000u);
  EXPECT_GT(c.stray_pairs, 100u);
  EXPECT_EQ(c.seam_pairs, 0u);
}

TEST(NeighborList, MatchesBruteForce3DPeriodicX) {
  std::mt19937 rng(2718u);
  Box<3> box;
  box.lo = Vec<3>{{-0.25, 0.0, 0.0}};
  box.hi = Vec<3>{{0.25, 0.4, 0.3}};
  box.periodic[0] = true;
  const double radius = 0.08;
  ParticleSet<3> ps;
  fill_random(ps, box, 1000, 0.1, 1.5 * radius, rng);
  const PairCounts c = check_against_brute_force(ps, box, radius, true);
  EXPECT_GT(c.pairs, 5000u);
  EXPECT_GT(c.seam_pairs, 200u);
  EXPECT_GT(c.stray_pairs, 100u);
}

TEST(NeighborList, OtherFieldsFollowTheSort) {
  std::mt19937 rng(9u);
  Box<2> box;
  box.lo = Vec<2>{{0.0, 0.0}};
  box.hi = Vec<2>{{1.0, 1.0}};
  ParticleSet<2> ps;
  ps.add_scalar("tag");
  fill_random(ps, box, 500, 0.0, 0.0, rng);
  for (std::size_t i = 0; i < ps.size(); ++i) {
    ps.scalar("tag")[i] = 10.0 * static_cast<double>(i);
    ps.velocity()[i] = Vec<2>{{static_cast<double>(i), -static_cast<double>(i)}};
  }
  NeighborList<2> list;
  list.build(ps, box, 0.1);
  const auto& ids = ps.integer("id");
  for (std::size_t i = 0; i < ps.size(); ++i) {
    const double id = ids[i];
    EXPECT_EQ(ps.scalar("tag")[i], 10.0 * id);
    EXPECT_EQ(ps.velocity()[i][0], id);
    EXPECT_EQ(ps.velocity()[i][1], -id);
  }
}

// The solver's build: the particles are re-sorted only when more than disorder_limit of them sit
// out of cell order. Either way the lists must be exact, and they must not depend on the number
// of threads that built them (each thread lists its own block of particles).
TEST(NeighborList, SortsWhenDisorderedAndListsDoNotDependOnThreads) {
  std::mt19937 rng(20261214u);
  Box<2> box;
  box.hi = Vec<2>{{1.0, 0.5}};
  const double radius = 0.04;
  ParticleSet<2> ps;
  fill_random(ps, box, 2000, 0.0, 0.0, rng);
  NeighborList<2> list;
  // Random insertion order: far more than 10% out of cell order, so the first build sorts.
  list.build(ps, box, radius, NeighborList<2>::Sort::when_disordered);
  const auto& ids = ps.integer("id");
  std::size_t moved = 0;
  for (std::size_t i = 0; i < ps.size(); ++i) moved += ids[i] != static_cast<int>(i) ? 1 : 0;
  EXPECT_GT(moved, ps.size() / 2) << "a disordered set was not sorted";
  // Now sorted: a second build leaves the order alone and is still exact.
  const std::vector<std::int32_t> before(ids.begin(), ids.end());
  list.build(ps, box, radius, NeighborList<2>::Sort::when_disordered);
  EXPECT_EQ(std::vector<std::int32_t>(ids.begin(), ids.end()), before);

  const auto lists_with = [&](int threads) {
    const int saved = omp_get_max_threads();
    omp_set_num_threads(threads);
    NeighborList<2> l;
    l.build(ps, box, radius, NeighborList<2>::Sort::never);
    omp_set_num_threads(saved);
    std::vector<std::vector<std::int32_t>> all(ps.size());
    for (std::size_t i = 0; i < ps.size(); ++i) all[i].assign(l.begin(i), l.end(i));
    return all;
  };
  // Sort::never lists are checked against brute force above; the lazy build's must equal them.
  std::vector<std::vector<std::int32_t>> lazy(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) lazy[i].assign(list.begin(i), list.end(i));
  const auto one = lists_with(1);
  EXPECT_EQ(lazy, one);
  EXPECT_EQ(one, lists_with(3));
}

// The loops' blocks (NeighborList::block): consecutive, covering every particle once, and each
// within one list of an equal share of the fluid particles' entries (a block ends at the first
// particle whose prefix reaches its share), on particles whose density varies fourfold across
// the box, so that equal particle counts would not be equal shares, with wall particles in the
// upper half, whose entries do not count (the loops that dominate a step work on the fluid).
TEST(NeighborList, BlocksCoverEveryParticleWithEqualSharesOfTheFluid) {
  std::mt19937 rng(20261217u);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Box<2> box;
  box.hi = Vec<2>{{1.0, 1.0}};
  ParticleSet<2> ps;
  for (int i = 0; i < 3000; ++i) {
    const double y = unit(rng);
    if (unit(rng) < 0.25 + 0.75 * y)
      ps.add(Vec<2>{{unit(rng), y}}, y > 0.5 && unit(rng) < 0.5 ? Kind::wall : Kind::fluid);
  }
  NeighborList<2> list;
  list.build(ps, box, 0.05);
  const auto& kind = ps.kind();
  std::size_t max_count = 0, fluid_entries = 0;
  for (std::size_t i = 0; i < list.size(); ++i) {
    max_count = std::max(max_count, list.count(i));
    if (is_fluid(kind[i])) fluid_entries += list.count(i);
  }
  ASSERT_LT(fluid_entries, list.pairs());  // the walls have entries that do not count
  for (const int blocks : {1, 2, 3, 7}) {
    std::size_t next = 0;
    for (int b = 0; b < blocks; ++b) {
      std::size_t entries = 0;
      for (const std::size_t i : list.block(b, blocks)) {
        EXPECT_EQ(i, next);
        ++next;
        if (is_fluid(kind[i])) entries += list.count(i);
      }
      const double share = static_cast<double>(fluid_entries) / blocks;
      EXPECT_NEAR(static_cast<double>(entries), share, static_cast<double>(max_count) + 1.0)
          << "block " << b << " of " << blocks;
    }
    EXPECT_EQ(next, list.size()) << blocks << " blocks";
  }
  NeighborList<2> empty;
  EXPECT_TRUE(empty.block(0, 2).empty());
}

// The loops that open their own parallel region (parallel_for_each, parallel_sum): every particle
// visited exactly once, on any thread count, and the per-thread sums added up.
TEST(NeighborList, ParallelLoopsVisitEveryParticleOnce) {
  std::mt19937 rng(7u);
  Box<2> box;
  box.hi = Vec<2>{{1.0, 0.5}};
  ParticleSet<2> ps;
  fill_random(ps, box, 1500, 0.0, 0.0, rng);
  NeighborList<2> list;
  list.build(ps, box, 0.04);
  const int saved = omp_get_max_threads();
  for (const int threads : {1, 2, 3}) {
    omp_set_num_threads(threads);
    std::vector<int> visits(list.size(), 0);
    list.parallel_for_each([&](std::size_t i) { ++visits[i]; });
    EXPECT_EQ(std::count(visits.begin(), visits.end(), 1), static_cast<long>(list.size()))
        << threads << " threads";
    const auto entries = list.parallel_sum<std::size_t>(
        [&](std::size_t i, std::size_t& sum) { sum += list.count(i); });
    EXPECT_EQ(entries, list.pairs()) << threads << " threads";
  }
  omp_set_num_threads(saved);
}

TEST(NeighborList, InvalidInputsThrow) {
  ParticleSet<2> ps;
  ps.add(Vec<2>{{0.5, 0.5}}, Kind::fluid);
  Box<2> box;
  box.lo = Vec<2>{{0.0, 0.0}};
  box.hi = Vec<2>{{1.0, 1.0}};
  NeighborList<2> list;
  EXPECT_THROW(list.build(ps, box, 0.0), std::invalid_argument);
  EXPECT_THROW(list.build(ps, box, -0.1), std::invalid_argument);
  Box<2> flat = box;
  flat.hi[1] = 0.0;
  EXPECT_THROW(list.build(ps, flat, 0.1), std::invalid_argument);
  Box<2> short_period = box;
  short_period.periodic[0] = true;
  // The period must hold 3 cells so that the 3-cell stencil does not visit a cell twice.
  EXPECT_THROW(list.build(ps, short_period, 0.4), std::invalid_argument);
  EXPECT_NO_THROW(list.build(ps, short_period, 0.33));
}

}  // namespace
}  // namespace tests
}  // namespace granmps
