// Cell list built by counting sort, and CSR neighbour lists for one radius (the largest one any
// operator uses). Built once per step; every operator filters the same list by its own radius.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <ranges>
#include <vector>

#include <omp.h>

#include "core/particles.hpp"
#include "core/vec.hpp"

namespace granmps {

// The box that the cell grid covers. Along a periodic axis the box is the period; along the
// others particles outside it are clamped into the edge cells (still exact, see build()).
template <int D>
struct Box {
  Vec<D> lo = Vec<D>::zero();
  Vec<D> hi = Vec<D>::zero();
  std::array<bool, D> periodic{};

  // Displacement from a to b with the minimum-image convention along periodic axes.
  // Inlined by force: it sits in every neighbour loop, where a call costs more than the work
  // (GCC's heuristics do not always inline it, docs/performance.md).
  [[gnu::always_inline]] Vec<D> displacement(const Vec<D>& a, const Vec<D>& b) const {
    Vec<D> d = b - a;
    for (int k = 0; k < D; ++k) {
      if (!periodic[k]) continue;
      const double L = hi[k] - lo[k];
      if (d[k] > 0.5 * L)
        d[k] -= L;
      else if (d[k] < -0.5 * L)
        d[k] += L;
    }
    return d;
  }
  // Whether x lies in the box along every non-periodic axis (a NaN coordinate does not).
  bool contains(const Vec<D>& x) const {
    for (int k = 0; k < D; ++k)
      if (!periodic[k] && !(x[k] >= lo[k] && x[k] <= hi[k])) return false;
    return true;
  }
  // Maps a position back into the period along periodic axes.
  void wrap(Vec<D>& x) const {
    for (int k = 0; k < D; ++k) {
      if (!periodic[k]) continue;
      const double L = hi[k] - lo[k];
      while (x[k] >= hi[k]) x[k] -= L;
      while (x[k] < lo[k]) x[k] += L;
    }
  }
};

template <int D>
class NeighborList {
 public:
  // Builds the lists of all pairs closer than radius (self pairs not listed), after sorting the
  // particles by cell (every registered field follows) as `sort` says. A wall or dummy particle
  // whose cell's stencil holds no material (fluid) particle gets an empty list: it has no pair
  // with the material, and what it would list (other walls) no operator of the step reads. Every
  // pair with a material particle stays listed on both sides.
  enum class Sort {
    always,
    never,
    // when more than disorder_limit of the particles sit out of cell order: a sort costs a
    // pass over every field, and locality decays slowly as particles cross cells.
    when_disordered,
  };
  static constexpr double disorder_limit = 0.1;
  // The cells: `cell` wide (at least radius / max_reach; 0: one radius), searched over a
  // stencil of `reach` = ceil(radius / cell) cells each way, less the rows and cells of it that
  // lie beyond the radius. Particles are sorted by cell, x fastest: with cells of one spacing
  // they lie along x in rows one particle high (and deep), as on their lattice, a particle's
  // candidates are a few runs of consecutive particles in ascending order (no row needs
  // sorting), and the loops over the lists read short runs that the next particle reads again.
  // In 3D that ran the loops over the material 1.3-2x faster than cells of one radius; the
  // search reads a third of the candidates in shorter runs and takes a little longer
  // (docs/performance.md).
  static constexpr int max_reach = 8;
  void build(ParticleSet<D>& particles, const Box<D>& box, double radius, Sort sort,
             double cell = 0.0);
  void build(ParticleSet<D>& particles, const Box<D>& box, double radius, bool sort = true) {
    build(particles, box, radius, sort ? Sort::always : Sort::never);
  }

  std::size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  const std::int32_t* begin(std::size_t i) const { return row_begin_[i]; }
  const std::int32_t* end(std::size_t i) const { return row_begin_[i] + count(i); }
  std::size_t count(std::size_t i) const { return offsets_[i + 1] - offsets_[i]; }
  std::size_t pairs() const { return offsets_.empty() ? 0 : offsets_.back(); }
  // Block b of `blocks` of the particles: equal shares of the fluid particles' list entries,
  // which is how the work of a loop over the neighbours divides: lists are full in the bulk and
  // along walls, short at the free surface and in spray, and the loops that dominate the step
  // (the PPE's rows, the pressure gradient, the viscous term) work on the fluid, while the walls
  // above it sit mostly in the last block. Loops over the neighbours run parallel_for_each.
  auto block(int b, int blocks) const {
    const auto first_of = [&](int k) {
      if (work_.empty()) return std::size_t{0};
      if (k >= blocks) return size();
      const std::size_t target =
          work_.back() * static_cast<std::size_t>(k) / static_cast<std::size_t>(blocks);
      return static_cast<std::size_t>(std::lower_bound(work_.begin(), work_.end() - 1, target) -
                                      work_.begin());
    };
    return std::views::iota(first_of(b), first_of(b + 1));
  }
  // Called by every thread of an OpenMP parallel region: f(b) for each of the blocks_per_thread
  // blocks of every thread (b = blocks_per_thread u + c for thread u's block c). Thread t takes
  // its own blocks first, in order, which hold about the same particles in every loop and in the
  // search (their data stay in its cache), then whatever blocks the other threads have not yet
  // taken, so that a core that runs slower takes fewer (shared cores drift apart in speed),
  // without `schedule(dynamic)`'s moving the particles between the cores' caches
  // (docs/performance.md). Each block is claimed once, by an atomic count per thread. Kept out of
  // line, so that each loop's body is compiled as a function of its own whatever the region
  // around it (inlined into parallel_for_each's region, the explicit viscous loop ran slower,
  // docs/performance.md).
  static constexpr int blocks_per_thread = 4;
  template <typename F>
  [[gnu::noinline]] void claim_blocks(F&& f) const {
    const int nt = omp_get_num_threads(), t = omp_get_thread_num();
#pragma omp single
    {
      if (claim_count_ < nt) {
        claims_.reset(new Claim[static_cast<std::size_t>(nt)]);
        claim_count_ = nt;
      }
      for (int u = 0; u < nt; ++u) claims_[u].next.store(0, std::memory_order_relaxed);
    }  // the single's barrier: every thread sees the counts reset
    for (int k = 0; k < nt; ++k) {
      const int owner = (t + k) % nt;
      for (;;) {
        const int c = claims_[owner].next.fetch_add(1, std::memory_order_relaxed);
        if (c >= blocks_per_thread) break;
        f(owner * blocks_per_thread + c);
      }
    }
#pragma omp barrier  // all blocks done before the counts can be reset by a next call
  }
  // Called by every thread of an OpenMP parallel region: visit(i) for every particle,
  // block(b, blocks) by block through claim_blocks. Each particle's result is its own: the same
  // output however the blocks fall.
  template <typename Visit>
  void for_each_in_blocks(Visit&& visit) const {
    const int blocks = omp_get_num_threads() * blocks_per_thread;
    claim_blocks([&](int b) {
      for (const std::size_t i : block(b, blocks)) visit(i);
    });
  }
  // The neighbour loops: opens a parallel region (all threads) and runs for_each_in_blocks in it.
  template <typename Visit>
  void parallel_for_each(Visit&& visit) const {
#pragma omp parallel
    for_each_in_blocks(visit);
  }
  // The same, returning the sum of what visit(i, sum) adds to its thread's sum (an integer
  // count: exact in any order of the threads).
  template <typename T, typename Visit>
  T parallel_sum(Visit&& visit) const {
    T total{};
#pragma omp parallel reduction(+ : total)
    for_each_in_blocks([&](std::size_t i) { visit(i, total); });
    return total;
  }
  double radius() const {
    return radius_;
  }
  const Box<D>& box() const {
    return box_;
  }
  std::size_t memory_bytes() const;

 private:
  std::size_t cell_of(const Vec<D>& x) const;
  // The steps of build(): the cell grid over the particles' extent within box_ (along periodic
  // axes the period) with cells `cell` wide (returns the number of cells); the
  // particles' cells, their order by cell and, as `sort` says, the particles sorted by it, with
  // the coordinates in cell order (sorted_x_); run(q0, q1) for each range of candidates of
  // particle i (its stencil's cells); and the lists of one search block.
  std::size_t size_cells(const ParticleSet<D>& particles, double cell);
  void sort_by_cell(ParticleSet<D>& particles, std::size_t ncells, Sort sort);
  template <typename Run>
  void for_each_candidate_run(std::size_t i, Run&& run) const;
  // run(c0, c1) for each range of cells c0..c1 (inclusive) of a cell's stencil.
  template <typename Run>
  void for_each_stencil_run(std::size_t cell, Run&& run) const;
  void list_block(std::size_t ub, std::size_t nblocks, const std::vector<Vec<D>>& x,
                  const std::vector<std::int32_t>& kind, double r2, bool any_periodic);

  double radius_ = 0.0;
  Box<D> box_;
  Vec<D> grid_lo_ = Vec<D>::zero();  // the cell grid's corner
  int reach_ = 1;
  // The stencil's rows within the radius: offsets along y and z, and the cells each way along x.
  std::vector<std::array<int, 3>> stencil_rows_;
  std::array<int, D> ncell_{};
  Vec<D> cell_size_ = Vec<D>::zero();
  std::vector<std::uint32_t> cell_start_;  // counting sort: first particle of each cell
  std::vector<std::uint32_t> cell_of_particle_;
  std::vector<char> near_material_;  // cells whose stencil holds a fluid particle
  std::vector<std::uint32_t> order_;
  // Coordinate k of particle order_[q] at [k][q]: the search reads its candidates contiguously.
  std::array<std::vector<double>, D> sorted_x_;
  std::vector<std::size_t> offsets_;
  std::vector<std::size_t> work_;  // prefix sums of the fluid particles' list entries (block())
  // The lists of one search block's particles each, in an array allocated without zero-filling:
  // pages beyond the lists in use are never touched and cost no resident memory.
  struct IndexBlock {
    std::unique_ptr<std::int32_t[]> data;
    std::size_t capacity = 0;
    std::size_t entries = 0, particles = 0;  // at the last build, to size the next
  };
  std::vector<IndexBlock> blocks_;
  std::vector<const std::int32_t*> row_begin_;  // where particle i's list starts
  double mean_count_ = 0.0;  // neighbours per particle at the last build (a new block's size)
  // claim_blocks: per thread, how many of its blocks have been taken (a cache line each).
  struct alignas(64) Claim {
    std::atomic<int> next{0};
  };
  mutable std::unique_ptr<Claim[]> claims_;
  mutable int claim_count_ = 0;
};

extern template class NeighborList<2>;
extern template class NeighborList<3>;

}  // namespace granmps
