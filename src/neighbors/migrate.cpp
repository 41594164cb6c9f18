#include "neighbors/migrate.hpp"

#include <cstdint>
#include <numeric>
#include <stdexcept>

namespace granmps {

namespace {

// The displacements of counts (an exclusive prefix sum).
std::vector<int> offsets_of(const std::vector<int>& counts) {
  std::vector<int> off(counts.size(), 0);
  for (std::size_t r = 1; r < counts.size(); ++r) off[r] = off[r - 1] + counts[r - 1];
  return off;
}

}  // namespace

template <int D>
void migrate(ParticleSet<D>& ps, const std::vector<int>& owners, MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  const std::size_t n = ps.size();
  if (owners.size() != n) throw std::invalid_argument("migrate: one owner per particle");
  for (int o : owners)
    if (o < 0 || o >= size) throw std::invalid_argument("migrate: owner outside the processes");
  // A particle's record: its scalars and vector components (doubles), and its integers.
  const int reals = static_cast<int>(ps.scalars().size() + D * ps.vectors().size()),
            ints = static_cast<int>(ps.ints().size());
  int shape[2] = {reals, ints}, lo[2] = {0, 0}, hi[2] = {0, 0};
  MPI_Allreduce(shape, lo, 2, MPI_INT, MPI_MIN, comm);
  MPI_Allreduce(shape, hi, 2, MPI_INT, MPI_MAX, comm);
  if (lo[0] != hi[0] || lo[1] != hi[1])
    throw std::runtime_error("migrate: the processes' particles have different fields");

  // This process's particles in the order of their owners (stable), packed record by record.
  std::vector<int> send_count(static_cast<std::size_t>(size), 0);
  for (int o : owners) ++send_count[static_cast<std::size_t>(o)];
  std::vector<int> next = offsets_of(send_count);
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[static_cast<std::size_t>(next[owners[i]]++)] = i;
  std::vector<double> send_reals(n * static_cast<std::size_t>(reals));
  std::vector<std::int32_t> send_ints(n * static_cast<std::size_t>(ints));
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = order[k];
    double* r = send_reals.data() + k * static_cast<std::size_t>(reals);
    for (const auto& f : ps.scalars()) *r++ = f.data[i];
    for (const auto& f : ps.vectors())
      for (int a = 0; a < D; ++a) *r++ = f.data[i][a];
    std::int32_t* q = send_ints.data() + k * static_cast<std::size_t>(ints);
    for (const auto& f : ps.ints()) *q++ = f.data[i];
  }

  std::vector<int> receive_count(static_cast<std::size_t>(size), 0);
  MPI_Alltoall(send_count.data(), 1, MPI_INT, receive_count.data(), 1, MPI_INT, comm);
  const std::size_t m =
      static_cast<std::size_t>(std::accumulate(receive_count.begin(), receive_count.end(), 0));
  const auto scaled = [](std::vector<int> v, int by) {
    for (int& c : v) c *= by;
    return v;
  };
  std::vector<double> receive_reals(m * static_cast<std::size_t>(reals));
  std::vector<std::int32_t> receive_ints(m * static_cast<std::size_t>(ints));
  {
    const auto sc = scaled(send_count, reals), rc = scaled(receive_count, reals);
    const auto so = offsets_of(sc), ro = offsets_of(rc);
    MPI_Alltoallv(send_reals.data(), sc.data(), so.data(), MPI_DOUBLE, receive_reals.data(),
                  rc.data(), ro.data(), MPI_DOUBLE, comm);
  }
  {
    const auto sc = scaled(send_count, ints), rc = scaled(receive_count, ints);
    const auto so = offsets_of(sc), ro = offsets_of(rc);
    MPI_Alltoallv(send_ints.data(), sc.data(), so.data(), MPI_INT32_T, receive_ints.data(),
                  rc.data(), ro.data(), MPI_INT32_T, comm);
  }

  ps.resize(m);
  for (std::size_t k = 0; k < m; ++k) {
    const double* r = receive_reals.data() + k * static_cast<std::size_t>(reals);
    for (auto& f : ps.scalars()) f.data[k] = *r++;
    for (auto& f : ps.vectors())
      for (int a = 0; a < D; ++a) f.data[k][a] = *r++;
    const std::int32_t* q = receive_ints.data() + k * static_cast<std::size_t>(ints);
    for (auto& f : ps.ints()) f.data[k] = *q++;
  }
}

template void migrate<2>(ParticleSet<2>&, const std::vector<int>&, MPI_Comm);
template void migrate<3>(ParticleSet<3>&, const std::vector<int>&, MPI_Comm);

}  // namespace granmps
