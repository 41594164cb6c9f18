#include "neighbors/migrate.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <utility>

namespace granmps {

namespace {

// The displacements of counts (an exclusive prefix sum).
std::vector<int> offsets_of(const std::vector<int>& counts) {
  std::vector<int> off(counts.size(), 0);
  for (std::size_t r = 1; r < counts.size(); ++r) off[r] = off[r - 1] + counts[r - 1];
  return off;
}

// Sends particle sends[k].first to process sends[k].second (sorted by process, then particle;
// a particle may go to several) with all its fields; this process then holds, after its own
// particles where keep_own (or instead of them), the ones received from process 0, 1, ... in
// turn, each sender's in its order. Collective over comm. Returns how many it sent to and
// received from each process.
struct ExchangeCounts {
  std::vector<int> sent, received;
};
template <int D>
ExchangeCounts exchange(ParticleSet<D>& ps, const std::vector<std::pair<std::size_t, int>>& sends,
                        bool keep_own, MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  // A particle's record: its scalars and vector components (doubles), and its integers.
  const int reals = static_cast<int>(ps.scalars().size() + D * ps.vectors().size()),
            ints = static_cast<int>(ps.ints().size());
  int shape[2] = {reals, ints}, lo[2] = {0, 0}, hi[2] = {0, 0};
  MPI_Allreduce(shape, lo, 2, MPI_INT, MPI_MIN, comm);
  MPI_Allreduce(shape, hi, 2, MPI_INT, MPI_MAX, comm);
  if (lo[0] != hi[0] || lo[1] != hi[1])
    throw std::runtime_error("exchange: the processes' particles have different fields");

  std::vector<int> send_count(static_cast<std::size_t>(size), 0);
  for (const auto& [i, to] : sends) ++send_count[static_cast<std::size_t>(to)];
  std::vector<double> send_reals(sends.size() * static_cast<std::size_t>(reals));
  std::vector<std::int32_t> send_ints(sends.size() * static_cast<std::size_t>(ints));
  for (std::size_t k = 0; k < sends.size(); ++k) {
    const std::size_t i = sends[k].first;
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

  const std::size_t first = keep_own ? ps.size() : 0;
  ps.resize(first + m);
  for (std::size_t k = 0; k < m; ++k) {
    const double* r = receive_reals.data() + k * static_cast<std::size_t>(reals);
    for (auto& f : ps.scalars()) f.data[first + k] = *r++;
    for (auto& f : ps.vectors())
      for (int a = 0; a < D; ++a) f.data[first + k][a] = *r++;
    const std::int32_t* q = receive_ints.data() + k * static_cast<std::size_t>(ints);
    for (auto& f : ps.ints()) f.data[first + k] = *q++;
  }
  return {std::move(send_count), std::move(receive_count)};
}

}  // namespace

template <int D>
void migrate(ParticleSet<D>& ps, const std::vector<int>& owners, MPI_Comm comm) {
  int size = 1;
  MPI_Comm_size(comm, &size);
  if (owners.size() != ps.size()) throw std::invalid_argument("migrate: one owner per particle");
  std::vector<std::pair<std::size_t, int>> sends;
  sends.reserve(owners.size());
  for (std::size_t i = 0; i < owners.size(); ++i) {
    if (owners[i] < 0 || owners[i] >= size)
      throw std::invalid_argument("migrate: owner outside the processes");
    sends.emplace_back(i, owners[i]);
  }
  std::stable_sort(sends.begin(), sends.end(),
                   [](const auto& a, const auto& b) { return a.second < b.second; });
  exchange(ps, sends, false, comm);
}

template <int D>
void gather(const ParticleSet<D>& from, bool walls, ParticleSet<D>& to, int root, MPI_Comm comm) {
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  const int reals = static_cast<int>(from.scalars().size() + D * from.vectors().size()),
            ints = static_cast<int>(from.ints().size());
  std::vector<std::size_t> picked;
  picked.reserve(from.size());
  for (std::size_t i = 0; i < from.size(); ++i)
    if (walls || is_fluid(from.kind()[i])) picked.push_back(i);
  // Field by field: each field's values of the picked particles lie together.
  const std::size_t n = picked.size();
  std::vector<double> send_reals(n * static_cast<std::size_t>(reals));
  std::vector<std::int32_t> send_ints(n * static_cast<std::size_t>(ints));
  {
    double* r = send_reals.data();
    for (const auto& f : from.scalars())
      for (const std::size_t i : picked) *r++ = f.data[i];
    for (const auto& f : from.vectors())
      for (int a = 0; a < D; ++a)
        for (const std::size_t i : picked) *r++ = f.data[i][a];
    std::int32_t* q = send_ints.data();
    for (const auto& f : from.ints())
      for (const std::size_t i : picked) *q++ = f.data[i];
  }
  int count = static_cast<int>(n);
  std::vector<int> counts(static_cast<std::size_t>(size), 0);
  MPI_Gather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, root, comm);
  const std::size_t total =
      static_cast<std::size_t>(std::accumulate(counts.begin(), counts.end(), 0));
  const auto scaled = [](std::vector<int> v, int by) {
    for (int& c : v) c *= by;
    return v;
  };
  std::vector<double> reals_in(rank == root ? total * static_cast<std::size_t>(reals) : 0);
  std::vector<std::int32_t> ints_in(rank == root ? total * static_cast<std::size_t>(ints) : 0);
  {
    const auto rc = scaled(counts, reals);
    MPI_Gatherv(send_reals.data(), count * reals, MPI_DOUBLE, reals_in.data(), rc.data(),
                offsets_of(rc).data(), MPI_DOUBLE, root, comm);
    const auto ic = scaled(counts, ints);
    MPI_Gatherv(send_ints.data(), count * ints, MPI_INT32_T, ints_in.data(), ic.data(),
                offsets_of(ic).data(), MPI_INT32_T, root, comm);
  }
  if (rank != root) {
    to.resize(0);
    return;
  }
  for (const auto& f : from.scalars())
    if (!to.has(f.name)) to.add_scalar(f.name, f.output, f.lifetime);
  for (const auto& f : from.vectors())
    if (!to.has(f.name)) to.add_vector(f.name, f.output, f.lifetime);
  for (const auto& f : from.ints())
    if (!to.has(f.name)) to.add_int(f.name, f.output, f.lifetime);
  to.resize(0);
  to.resize(total);
  // Process q's block of a field starts at its offset times the field's width.
  const std::vector<int> first = offsets_of(counts);
  const auto unpack = [&](auto& into, const auto* block, std::size_t width, std::size_t field,
                          int component) {
    for (int q = 0; q < size; ++q) {
      const auto m = static_cast<std::size_t>(counts[static_cast<std::size_t>(q)]);
      const auto f0 = static_cast<std::size_t>(first[static_cast<std::size_t>(q)]);
      const auto* src = block + f0 * width + field * m;
      for (std::size_t k = 0; k < m; ++k) {
        if constexpr (requires { into[0][0]; })
          into[f0 + k][component] = src[k];
        else
          into[f0 + k] = src[k];
      }
    }
  };
  std::size_t field = 0;
  for (const auto& f : from.scalars())
    unpack(to.scalar(f.name), reals_in.data(), static_cast<std::size_t>(reals), field++, 0);
  for (const auto& f : from.vectors())
    for (int a = 0; a < D; ++a)
      unpack(to.vector(f.name), reals_in.data(), static_cast<std::size_t>(reals), field++, a);
  field = 0;
  for (const auto& f : from.ints())
    unpack(to.integer(f.name), ints_in.data(), static_cast<std::size_t>(ints), field++, 0);
}

template <int D>
void Halo<D>::build(ParticleSet<D>& ps, double radius, MPI_Comm comm) {
  const double t0 = MPI_Wtime();
  comm_ = comm;
  int rank = 0, size = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &size);
  if (ghosts_ > 0) ps.resize(own_);  // the ghosts of the last build
  const std::size_t own = ps.size();
  // Every process's bounding box of its own particles (empty: lo > hi), grown by the radius.
  std::vector<double> box(2 * D, 0.0);
  for (int a = 0; a < D; ++a) {
    box[a] = std::numeric_limits<double>::infinity();
    box[D + a] = -std::numeric_limits<double>::infinity();
  }
  for (const Vec<D>& x : ps.position())
    for (int a = 0; a < D; ++a) {
      box[a] = std::min(box[a], x[a]);
      box[D + a] = std::max(box[D + a], x[a]);
    }
  std::vector<double> boxes(static_cast<std::size_t>(2 * D * size));
  MPI_Allgather(box.data(), 2 * D, MPI_DOUBLE, boxes.data(), 2 * D, MPI_DOUBLE, comm);
  // A particle within the radius of another process's particle lies within the radius of that
  // process's box: it goes there (a superset of the halo, the box test being cheap).
  std::vector<std::pair<std::size_t, int>> sends;
  for (int q = 0; q < size; ++q) {
    if (q == rank) continue;
    const double* b = boxes.data() + static_cast<std::size_t>(2 * D * q);
    for (std::size_t i = 0; i < own; ++i) {
      double d2 = 0.0;
      for (int a = 0; a < D; ++a) {
        const double x = ps.position()[i][a];
        const double out = std::max({b[a] - x, x - b[D + a], 0.0});
        d2 += out * out;
      }
      if (d2 <= radius * radius) sends.emplace_back(i, q);
    }
  }
  send_particles_.clear();
  for (const auto& send : sends) send_particles_.push_back(send.first);
  ExchangeCounts counts = exchange(ps, sends, true, comm);
  send_count_ = std::move(counts.sent);
  receive_count_ = std::move(counts.received);
  own_ = own;
  ghosts_ = built_ = ps.size() - own;
  bytes_built_ = static_cast<double>(sends.size()) * ps.field_bytes_per_particle();
  bytes_refreshed_ = 0.0;
  seconds_ += MPI_Wtime() - t0;
}

template <int D>
template <typename T>
void Halo<D>::refresh(std::vector<T>& values) const {
  if (values.size() != own_ + ghosts_)
    throw std::invalid_argument("Halo::refresh: one value per particle, own and ghosts");
  const double t0 = MPI_Wtime();
  std::vector<T> out(send_particles_.size());
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = values[send_particles_[k]];
  const auto bytes = [](std::vector<int> counts) {
    for (int& c : counts) c *= static_cast<int>(sizeof(T));
    return counts;
  };
  const auto sc = bytes(send_count_), rc = bytes(receive_count_);
  const auto so = offsets_of(sc), ro = offsets_of(rc);
  MPI_Alltoallv(out.data(), sc.data(), so.data(), MPI_BYTE, values.data() + own_, rc.data(),
                ro.data(), MPI_BYTE, comm_);
  bytes_refreshed_ += static_cast<double>(out.size() * sizeof(T));
  seconds_ += MPI_Wtime() - t0;
}

template <int D>
void Halo<D>::refresh(ParticleSet<D>& ps, const std::vector<std::string>& fields) const {
  for (const std::string& name : fields) {
    // The field's kind: a name is registered once, in one of the three registries.
    if (std::any_of(ps.scalars().begin(), ps.scalars().end(),
                    [&](const auto& f) { return f.name == name; }))
      refresh(ps.scalar(name));
    else if (std::any_of(ps.vectors().begin(), ps.vectors().end(),
                         [&](const auto& f) { return f.name == name; }))
      refresh(ps.vector(name));
    else
      refresh(ps.integer(name));  // throws std::logic_error naming an unknown field
  }
}

template <int D>
GlobalRows global_rows(const Halo<D>& halo, const std::vector<char>& unknown, MPI_Comm comm) {
  const std::size_t own = halo.own(), n = own + halo.ghosts();
  if (unknown.size() < own) throw std::invalid_argument("global_rows: one flag per own particle");
  GlobalRows g;
  g.row.assign(n, -1);
  for (std::size_t i = 0; i < own; ++i)
    if (unknown[i]) ++g.count;
  MPI_Exscan(&g.count, &g.first, 1, MPI_INT, MPI_SUM, comm);
  int rank = 0;
  MPI_Comm_rank(comm, &rank);
  if (rank == 0) g.first = 0;  // MPI_Exscan leaves the first process's result undefined
  MPI_Allreduce(&g.count, &g.total, 1, MPI_INT, MPI_SUM, comm);
  int next = g.first;
  for (std::size_t i = 0; i < own; ++i)
    if (unknown[i]) g.row[i] = next++;
  halo.refresh(g.row);
  return g;
}

template void migrate<2>(ParticleSet<2>&, const std::vector<int>&, MPI_Comm);
template void migrate<3>(ParticleSet<3>&, const std::vector<int>&, MPI_Comm);
template void gather<2>(const ParticleSet<2>&, bool, ParticleSet<2>&, int, MPI_Comm);
template void gather<3>(const ParticleSet<3>&, bool, ParticleSet<3>&, int, MPI_Comm);
template class Halo<2>;
template class Halo<3>;
template void Halo<2>::refresh(std::vector<double>&) const;
template void Halo<3>::refresh(std::vector<double>&) const;
template void Halo<2>::refresh(std::vector<Vec<2>>&) const;
template void Halo<3>::refresh(std::vector<Vec<3>>&) const;
template void Halo<2>::refresh(std::vector<std::int32_t>&) const;
template void Halo<3>::refresh(std::vector<std::int32_t>&) const;
template GlobalRows global_rows<2>(const Halo<2>&, const std::vector<char>&, MPI_Comm);
template GlobalRows global_rows<3>(const Halo<3>&, const std::vector<char>&, MPI_Comm);

}  // namespace granmps
