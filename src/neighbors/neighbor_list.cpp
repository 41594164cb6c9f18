#include "neighbors/neighbor_list.hpp"

#include <omp.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>
#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace granmps {

namespace {

// Appends to out (from out[count] on) the particles order[q], q0 <= q < q1, that lie closer than
// sqrt(r2) to xi, particle i itself excluded, and returns the new count. xs[k][q] is coordinate k
// of particle order[q]: the candidates' coordinates are read contiguously. Every candidate is
// written and the count advances only for a neighbour: no branch to mispredict on the one in
// three candidates that is in range. out needs room for q1 - q0 entries past count.
template <int D>
std::size_t append_within(const std::array<const double*, D>& xs, const std::uint32_t* order,
                          std::uint32_t q0, std::uint32_t q1, const Vec<D>& xi, std::uint32_t i,
                          double r2, const Box<D>& box, bool any_periodic, std::int32_t* out,
                          std::size_t count) {
  std::array<double, D> period{};
  for (int k = 0; k < D; ++k) period[k] = box.periodic[k] ? box.hi[k] - box.lo[k] : 0.0;
  std::uint32_t q = q0;
#if defined(__AVX2__)
  // Four candidates at a time: their distances in one vector, the in-range lanes' indices moved
  // to the front by a byte shuffle and stored together (the same list as the scalar loop below,
  // in the same order: the arithmetic is the same, lane by lane).
  static constexpr auto compaction = [] {
    std::array<std::array<std::uint8_t, 16>, 16> table{};
    for (int mask = 0; mask < 16; ++mask) {
      int slot = 0;
      for (int lane = 0; lane < 4; ++lane)
        if (mask >> lane & 1) {
          for (int b = 0; b < 4; ++b) table[mask][4 * slot + b] = std::uint8_t(4 * lane + b);
          ++slot;
        }
      for (; slot < 4; ++slot)
        for (int b = 0; b < 4; ++b) table[mask][4 * slot + b] = 0x80;  // zero
    }
    return table;
  }();
  using v4d = double __attribute__((vector_size(32)));
  const __m128i self = _mm_set1_epi32(static_cast<int>(i));
  for (; q + 4 <= q1; q += 4) {
    v4d d2 = {0.0, 0.0, 0.0, 0.0};
    for (int k = 0; k < D; ++k) {
      v4d d;
      std::memcpy(&d, xs[k] + q, sizeof d);
      d -= xi[k];
      if (any_periodic && period[k] > 0.0) {  // Box::displacement's minimum image, lane by lane
        const double L = period[k];
        d = d > 0.5 * L ? d - L : (d < -0.5 * L ? d + L : d);
      }
      d2 += d * d;
    }
    const __m128i j = _mm_loadu_si128(reinterpret_cast<const __m128i*>(order + q));
    const int in_range = _mm256_movemask_pd((__m256d)(d2 < r2)) &
                         ~_mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(j, self)));
    const __m128i shuffle =
        _mm_loadu_si128(reinterpret_cast<const __m128i*>(compaction[in_range].data()));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(out + count), _mm_shuffle_epi8(j, shuffle));
    count += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(in_range)));
  }
#endif
  for (; q < q1; ++q) {
    Vec<D> d;
    for (int k = 0; k < D; ++k) d[k] = xs[k][q];
    d = any_periodic ? box.displacement(xi, d) : d - xi;
    out[count] = static_cast<std::int32_t>(order[q]);
    count += static_cast<std::size_t>((norm2(d) < r2) & (order[q] != i));
  }
  return count;
}

}  // namespace

template <int D>
std::size_t NeighborList<D>::cell_of(const Vec<D>& x) const {
  std::size_t c = 0;
  for (int k = D - 1; k >= 0; --k) {
    int ic = static_cast<int>(std::floor((x[k] - grid_lo_[k]) / cell_size_[k]));
    // Clamping is monotone and contracts distances, so two particles within the radius still
    // land in the same or adjacent cells: the search stays exact for stray particles.
    ic = std::clamp(ic, 0, ncell_[k] - 1);
    c = c * static_cast<std::size_t>(ncell_[k]) + static_cast<std::size_t>(ic);
  }
  return c;
}

template <int D>
void NeighborList<D>::build(ParticleSet<D>& particles, const Box<D>& box, double radius, Sort sort,
                            double cell) {
  if (!(radius > 0.0)) throw std::invalid_argument("neighbour radius must be positive");
  radius_ = radius;
  box_ = box;
  const std::size_t ncells = size_cells(particles, cell);
  sort_by_cell(particles, ncells, sort);
  const std::size_t n = particles.size();
  const auto& kind = particles.kind();
  // The cells whose stencil holds material: only there can a wall or dummy particle have a
  // neighbour that is material, so only there are their lists made.
  near_material_.assign(ncells, 0);
  {
    std::vector<char> holds(ncells, 0);
    for (std::size_t i = 0; i < n; ++i)
      if (is_fluid(kind[i])) holds[cell_of_particle_[i]] = 1;
    for (std::size_t c = 0; c < ncells; ++c)
      if (holds[c])
        for_each_stencil_run(c, [&](std::size_t c0, std::size_t c1) {
          std::fill(near_material_.begin() + static_cast<std::ptrdiff_t>(c0),
                    near_material_.begin() + static_cast<std::ptrdiff_t>(c1) + 1, 1);
        });
  }
  const auto& x = particles.position();
  const double r2 = radius * radius;
  const bool any_periodic =
      std::find(box.periodic.begin(), box.periodic.end(), true) != box.periodic.end();
  // One search, in blocks_per_thread blocks of equal particle counts a thread, claimed as
  // claim_blocks says (the walls above the fluid and the spray have short lists, so equal
  // counts are not equal work). Each block lists its particles' neighbours into an array of its
  // own, so that the search runs once and writes where it will be read (no count pass, no copy).
  offsets_.assign(n + 1, 0);
  const int threads = omp_get_max_threads();
  blocks_.resize(static_cast<std::size_t>(threads * blocks_per_thread));
  row_begin_.resize(n);
  std::size_t used_blocks = 0;
#pragma omp parallel num_threads(threads)
  {
    const auto nblocks = static_cast<std::size_t>(omp_get_num_threads() * blocks_per_thread);
    if (omp_get_thread_num() == 0) used_blocks = nblocks;
    claim_blocks([&](int b) {
      list_block(static_cast<std::size_t>(b), nblocks, x, kind, r2, any_periodic);
    });
  }
  // A team smaller than asked for: the unused blocks hold nothing.
  for (std::size_t b = used_blocks; b < blocks_.size(); ++b) blocks_[b] = IndexBlock{};
  work_.resize(n + 1);
  work_[0] = 0;
  for (std::size_t i = 0; i < n; ++i) {
    work_[i + 1] = work_[i] + (is_fluid(kind[i]) ? offsets_[i + 1] : 0);
    offsets_[i + 1] += offsets_[i];
  }
  mean_count_ = n > 0 ? static_cast<double>(offsets_[n]) / static_cast<double>(n) : 0.0;
}

template <int D>
std::size_t NeighborList<D>::size_cells(const ParticleSet<D>& particles, double cell) {
  const Box<D>& box = box_;
  const double radius = radius_;
  const double width =
      cell > 0.0 ? std::clamp(cell, radius / max_reach, radius) : radius;  // at least
  // The grid spans the particles (their extent within the box; NaN coordinates are left out
  // and clamp into the edge cells): cells of one spacing over the room left above the
  // material for splashes would outnumber the particles.
  Vec<D> lo = box.lo, hi = box.hi;
  {
    const auto& x = particles.position();
    const std::size_t n = x.size();
    for (int k = 0; k < D; ++k) {
      if (box.periodic[k] || n == 0) continue;
      double a = std::numeric_limits<double>::infinity(), b = -a;
#pragma omp parallel for schedule(static) reduction(min : a) reduction(max : b)
      for (std::size_t i = 0; i < n; ++i) {
        if (!(x[i][k] >= box.lo[k] && x[i][k] <= box.hi[k])) continue;  // strays clamp
        a = std::min(a, x[i][k]);
        b = std::max(b, x[i][k]);
      }
      // On whole cells from the box's corner, so that the cells stay where they were as the
      // extent changes from step to step (shifted cells would put the particles out of order).
      if (b >= a) {
        lo[k] = box.lo[k] + std::floor((a - box.lo[k]) / width) * width;
        hi[k] = std::min(box.hi[k], lo[k] + (std::floor((b - lo[k]) / width) + 1.0) * width);
      }
    }
  }
  grid_lo_ = lo;
  std::size_t ncells = 1;
  double smallest = radius;
  for (int k = 0; k < D; ++k) {
    const double L = hi[k] - lo[k];
    if (!(box.hi[k] - box.lo[k] > 0.0))
      throw std::invalid_argument("neighbour box has zero extent");
    if (box.periodic[k] && L < 3.0 * radius)
      throw std::invalid_argument("a periodic length must be at least 3 neighbour radii");
    // Along a periodic axis the cells divide the period; along the others they are `width`
    // wide (the last one up to twice that where the box ends).
    ncell_[k] = std::max(1, static_cast<int>(std::floor(L / width + 1e-9)));
    cell_size_[k] = box.periodic[k] ? L / ncell_[k] : width;
    smallest = std::min(smallest, cell_size_[k]);
    ncells *= static_cast<std::size_t>(ncell_[k]);
  }
  reach_ = std::max(1, static_cast<int>(std::ceil(radius / smallest - 1e-9)));
  // The stencil's rows closer than the radius (the gap between two cells d cells apart along an
  // axis is (|d| - 1) cells), each with the cells along x that stay within it.
  const double r2 = radius * radius;
  const auto gap = [&](int k, int d) {
    const double g = std::max(0, std::abs(d) - 1) * cell_size_[k];
    return g * g;
  };
  stencil_rows_.clear();
  for (int dz = D == 3 ? -reach_ : 0; dz <= (D == 3 ? reach_ : 0); ++dz)
    for (int dy = -reach_; dy <= reach_; ++dy) {
      const double off_axis = gap(1, dy) + (D == 3 ? gap(D - 1, dz) : 0.0);
      if (off_axis > r2) continue;
      int along = reach_;
      while (along > 0 && off_axis + gap(0, along) > r2) --along;
      stencil_rows_.push_back({dy, dz, along});
    }
  return ncells;
}

template <int D>
void NeighborList<D>::sort_by_cell(ParticleSet<D>& particles, std::size_t ncells, Sort sort) {
  const std::size_t n = particles.size();
  auto& x = particles.position();
  cell_of_particle_.resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t i = 0; i < n; ++i)
    cell_of_particle_[i] = static_cast<std::uint32_t>(cell_of(x[i]));

  // Counting sort by cell: stable, so the order is reproducible.
  cell_start_.assign(ncells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++cell_start_[cell_of_particle_[i] + 1];
  for (std::size_t c = 0; c < ncells; ++c) cell_start_[c + 1] += cell_start_[c];
  order_.resize(n);
  {
    std::vector<std::uint32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      order_[fill[cell_of_particle_[i]]++] = static_cast<std::uint32_t>(i);
  }
  bool sort_now = sort == Sort::always;
  if (sort == Sort::when_disordered) {
    std::size_t descents = 0;
#pragma omp parallel for schedule(static) reduction(+ : descents)
    for (std::size_t i = 1; i < n; ++i)
      descents += cell_of_particle_[i] < cell_of_particle_[i - 1] ? 1 : 0;
    sort_now = static_cast<double>(descents) > disorder_limit * static_cast<double>(n);
  }
  if (sort_now) {
    particles.permute(order_);
    std::vector<std::uint32_t> sorted(n);
    for (std::size_t i = 0; i < n; ++i) sorted[i] = cell_of_particle_[order_[i]];
    cell_of_particle_.swap(sorted);
    for (std::size_t i = 0; i < n; ++i) order_[i] = static_cast<std::uint32_t>(i);
  }
  for (int k = 0; k < D; ++k) sorted_x_[k].resize(n);
#pragma omp parallel for schedule(static)
  for (std::size_t q = 0; q < n; ++q)
    for (int k = 0; k < D; ++k) sorted_x_[k][q] = x[order_[q]][k];
}

// The cells around a cell that hold candidates: within reach_ cells along each axis, and
// closer to the cell than the radius (the gap between two cells d cells apart along an axis is
// (|d| - 1) cells), with wrap-around on periodic axes. Along axis 0 the cells of a stencil row
// are consecutive, and after a sort by cell so are their particles: each row is one range of
// cells (two where a periodic seam cuts it), in ascending order, and so are the rows.
template <int D>
template <typename Run>
void NeighborList<D>::for_each_candidate_run(std::size_t i, Run&& run) const {
  for_each_stencil_run(cell_of_particle_[i], [&](std::size_t c0, std::size_t c1) {
    run(cell_start_[c0], cell_start_[c1 + 1]);
  });
}

template <int D>
template <typename Run>
void NeighborList<D>::for_each_stencil_run(std::size_t cell, Run&& run) const {
  std::size_t ci = cell;
  std::array<int, D> idx{};
  for (int k = 0; k < D; ++k) {
    idx[k] = static_cast<int>(ci % static_cast<std::size_t>(ncell_[k]));
    ci /= static_cast<std::size_t>(ncell_[k]);
  }
  const int nx = ncell_[0];
  const auto wrapped = [&](int k, int j, bool& inside) {
    if (j >= 0 && j < ncell_[k]) return j;
    inside = inside && box_.periodic[k];
    return (j + ncell_[k]) % ncell_[k];
  };
  for (const auto& [dy, dz, along] : stencil_rows_) {
    bool inside = true;
    std::size_t row =
        static_cast<std::size_t>(wrapped(1, idx[1] + dy, inside)) * static_cast<std::size_t>(nx);
    if constexpr (D == 3)
      row += static_cast<std::size_t>(wrapped(2, idx[D - 1] + dz, inside)) *
             static_cast<std::size_t>(nx) * static_cast<std::size_t>(ncell_[1]);
    if (!inside) continue;
    const int lo = idx[0] - along, hi = idx[0] + along;
    if (!box_.periodic[0]) {
      run(row + static_cast<std::size_t>(std::max(lo, 0)),
          row + static_cast<std::size_t>(std::min(hi, nx - 1)));
    } else if (lo < 0) {
      run(row, row + static_cast<std::size_t>(hi));
      run(row + static_cast<std::size_t>(lo + nx), row + static_cast<std::size_t>(nx - 1));
    } else if (hi >= nx) {
      run(row, row + static_cast<std::size_t>(hi - nx));
      run(row + static_cast<std::size_t>(lo), row + static_cast<std::size_t>(nx - 1));
    } else {
      run(row + static_cast<std::size_t>(lo), row + static_cast<std::size_t>(hi));
    }
  }
}

// The lists of block ub of nblocks (equal particle counts), into the block's own array.
template <int D>
void NeighborList<D>::list_block(std::size_t ub, std::size_t nblocks, const std::vector<Vec<D>>& x,
                                 const std::vector<std::int32_t>& kind, double r2,
                                 bool any_periodic) {
  const std::size_t n = x.size();
  std::array<const double*, D> xs;
  for (int k = 0; k < D; ++k) xs[k] = sorted_x_[k].data();
  const std::size_t lo = n * ub / nblocks, hi = n * (ub + 1) / nblocks;
  // The block's array, moved out while it is filled: the blocks' headers sit side by side
  // in blocks_, and writing through them would share a cache line between threads. Sized
  // from the block's own count at the last build (its particles' lists are longer or
  // shorter than the mean: bulk, walls, spray) with 10% to spare, the old array freed
  // first: growth by doubling would hold up to three times the list while it copies.
  IndexBlock mine = std::move(blocks_[ub]);
  const double per_particle =
      mine.particles > 0 ? static_cast<double>(mine.entries) / static_cast<double>(mine.particles)
                         : mean_count_;
  const auto expected = static_cast<std::size_t>(1.1 * per_particle * static_cast<double>(hi - lo));
  if (expected > 0 && (mine.capacity < expected || mine.capacity > 2 * expected)) {
    mine.data.reset();
    mine.data.reset(new std::int32_t[expected]);
    mine.capacity = expected;
  }
  std::size_t count = 0;
  for (std::size_t i = lo; i < hi; ++i) {
    const std::size_t start = count;
    if (!is_fluid(kind[i]) && !near_material_[cell_of_particle_[i]]) {
      offsets_[i + 1] = 0;  // a wall or dummy particle far from the material: no list
      continue;
    }
    const Vec<D> xi = x[i];
    for_each_candidate_run(i, [&](std::uint32_t q0, std::uint32_t q1) {
      const std::size_t room = count + (q1 - q0);  // append_within writes every candidate
      if (room > mine.capacity) {                  // rare: more neighbours than expected
        const std::size_t capacity = std::max(2 * mine.capacity, room);
        std::unique_ptr<std::int32_t[]> grown(new std::int32_t[capacity]);
        std::copy_n(mine.data.get(), count, grown.get());
        mine.data = std::move(grown);
        mine.capacity = capacity;
      }
      count = append_within<D>(xs, order_.data(), q0, q1, xi, static_cast<std::uint32_t>(i), r2,
                               box_, any_periodic, mine.data.get(), count);
    });
    // Ascending neighbour order, independent of the cell visit order. After a sort by cell
    // the visit order is already ascending (away from periodic seams), and between sorts the
    // particles stay nearly in cell order (Sort::when_disordered), so that a row has few
    // entries out of place: an insertion sort moves only those (std::sort partitions first).
    std::int32_t* row = mine.data.get() + start;
    std::int32_t* row_end = mine.data.get() + count;
    for (std::int32_t* a = row + 1; a < row_end; ++a) {
      const std::int32_t v = *a;
      std::int32_t* c = a;
      for (; c > row && c[-1] > v; --c) *c = c[-1];
      *c = v;
    }
    offsets_[i + 1] = count - start;
  }
  std::size_t start = 0;  // the array no longer grows: point each particle at its list
  for (std::size_t i = lo; i < hi; ++i) {
    row_begin_[i] = mine.data.get() + start;
    start += offsets_[i + 1];
  }
  mine.entries = count;
  mine.particles = hi - lo;
  blocks_[ub] = std::move(mine);
}

template <int D>
std::size_t NeighborList<D>::memory_bytes() const {
  return cell_start_.capacity() * sizeof(std::uint32_t) +
         cell_of_particle_.capacity() * sizeof(std::uint32_t) +
         order_.capacity() * sizeof(std::uint32_t) +
         (offsets_.capacity() + work_.capacity()) * sizeof(std::size_t) +
         D * sorted_x_[0].capacity() * sizeof(double) +
         std::accumulate(blocks_.begin(), blocks_.end(), std::size_t{0},
                         [](std::size_t s, const IndexBlock& b) {
                           return s + b.capacity * sizeof(std::int32_t);
                         }) +
         row_begin_.capacity() * sizeof(const std::int32_t*);
}

template class NeighborList<2>;
template class NeighborList<3>;

}  // namespace granmps
