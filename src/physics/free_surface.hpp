// Free-surface detection (docs/method.md, Time step: step 5).
#pragma once
#include <vector>

#include "core/particles.hpp"
#include "mps/operators.hpp"

namespace granmps {

// Computes n_i at the current positions and flags surface particles: n_i < beta n0, confirmed by
// a neighbour count below count_ratio times the lattice count. The number density alone flags
// interior particles whenever the packing fluctuates; the count is far less noisy (Tanaka &
// Masunaga 2010), so requiring both removes false interior surface particles. Dummy particles
// are never surface particles. Returns the number of material particles on the surface (a wall
// particle far from the material has no neighbour list and reads as surface: nothing uses it).
template <int D>
int mark_free_surface(const Neighborhood<D>& nb, const std::vector<std::int32_t>& kind,
                      const KernelRadius& kr, double beta, double count_ratio,
                      std::vector<double>& number_density, std::vector<std::int32_t>& surface) {
  const double count_limit = count_ratio * kr.lattice_neighbors;
  return nb.list.template parallel_sum<int>([&](std::size_t i, int& total) {
    int count = 0;
    number_density[i] = number_density_at(nb, i, kr.re, count);
    const bool flagged =
        !is_dummy(kind[i]) && number_density[i] < beta * kr.n0 && count < count_limit;
    surface[i] = flagged ? 1 : 0;
    total += flagged && is_fluid(kind[i]) ? 1 : 0;
  });
}

}  // namespace granmps
