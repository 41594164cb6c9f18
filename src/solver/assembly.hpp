// The row-by-row assembly shared by the solver's two systems, the implicit viscous prediction
// (solver/viscosity.cpp) and the pressure Poisson equation (solver/pressure.cpp); internal to
// src/solver/.
#pragma once
#include "solver/solver.hpp"

namespace granmps {

// Numbers the particles that are unknowns of a system (row_of_, column_of_) and sizes its rows:
// the diagonal and one entry per unknown neighbour within the Laplacian radius. Distributed, the
// rows are the own unknowns and the columns their global numbers (global_rows), the ghosts'
// through the halo; is_unknown must then hold for the ghosts as for their owners.
template <int D>
template <typename IsUnknown>
int Solver<D>::number_rows(const Neighborhood<D>& nb, IsUnknown&& is_unknown, SpdSystem& system) {
  const std::size_t n = ps_.size();
  row_of_.assign(n, -1);
  int rows = 0, columns = -1;
  if (dist_) {
    std::vector<char> unknown(own_count());
    for (std::size_t i = 0; i < unknown.size(); ++i) unknown[i] = is_unknown(i) ? 1 : 0;
    GlobalRows g = global_rows(dist_->halo, unknown, dist_->comm);
    for (std::size_t i = 0; i < unknown.size(); ++i)
      if (unknown[i]) row_of_[i] = g.row[i] - g.first;
    column_of_ = std::move(g.row);
    rows = g.count;
    columns = g.total;
    system.set_row_block(RowBlock{dist_->comm, g.first});
  } else {
    for (std::size_t i = 0; i < n; ++i)
      if (is_unknown(i)) row_of_[i] = rows++;
    column_of_ = row_of_;
  }
  row_sizes_.assign(static_cast<std::size_t>(rows), 0);
  neighbors_.parallel_for_each([&](std::size_t i) {
    if (row_of_[i] < 0) return;
    int c = 1;
    nb.for_each(i, k_laplacian_.re, is_unknown,
                [&](std::size_t, const Vec<D>&, double, double) { ++c; });
    row_sizes_[static_cast<std::size_t>(row_of_[i])] = c;
  });
  system.set_row_sizes(row_sizes_, columns);
  return rows;
}

template <int D>
template <typename Row>
void Solver<D>::fill_rows(Row&& row) {
  neighbors_.parallel_for_each([&](std::size_t i) {
    const int r = row_of_[i];
    if (r < 0) return;
    int* col = system_.columns(r);
    const RowValues val = system_.values(r);
    // The neighbours come in ascending order, and so do their columns (numbered in particle
    // order on one process): the diagonal's slot is left at the first column beyond its own.
    // (Distributed, a ghost's column may come before it; hypre takes the entries in any order.)
    const int self = column_of_[i];
    int k = 0, diagonal = -1;
    const auto add = [&](int c, double v) {
      if (diagonal < 0 && c > self) diagonal = k++;
      col[k] = c;
      val.set(k++, v);
    };
    const double d = row(i, r, add);
    if (diagonal < 0) diagonal = k;
    col[diagonal] = self;
    val.set(diagonal, d);
  });
}

}  // namespace granmps
