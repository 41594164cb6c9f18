#include "commands/run_ranks.hpp"

#include <fmt/format.h>

#include <algorithm>

#include "io/vtu.hpp"
#include "linear/amg.hpp"
#include "neighbors/migrate.hpp"
#include "neighbors/partition.hpp"

namespace granmps {

MPI_Comm launched_comm() {
  int initialised = 0;
  MPI_Initialized(&initialised);
  if (!initialised) return MPI_COMM_NULL;
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return size > 1 ? MPI_COMM_WORLD : MPI_COMM_NULL;
}

void start_launched_mpi() {
  ensure_mpi_and_hypre();
}

template <int D>
RunRanks<D>::RunRanks(MPI_Comm comm) : comm_(comm) {
  if (!distributed()) return;
  MPI_Comm_rank(comm_, &rank_);
  MPI_Comm_size(comm_, &size_);
}

namespace {

template <int D>
std::vector<double> split_weights(const ParticleSet<D>& ps, double wall_weight) {
  std::vector<double> w(ps.size());
  for (std::size_t i = 0; i < ps.size(); ++i) w[i] = is_fluid(ps.kind()[i]) ? 1.0 : wall_weight;
  return w;
}

// The sum of split_weights.
template <int D>
double total_weight(const ParticleSet<D>& ps, double wall_weight) {
  double material = 0.0;
  for (const auto k : ps.kind()) material += is_fluid(k) ? 1.0 : 0.0;
  return material + wall_weight * (static_cast<double>(ps.size()) - material);
}

// The largest of the processes' values over their mean.
double largest_over_mean(double mine, MPI_Comm comm, int size) {
  double largest = 0.0, total = 0.0;
  MPI_Allreduce(&mine, &largest, 1, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(&mine, &total, 1, MPI_DOUBLE, MPI_SUM, comm);
  return total > 0.0 ? largest * size / total : 1.0;
}

}  // namespace

template <int D>
void RunRanks<D>::split(ParticleSet<D>& ps) {
  if (!distributed()) return;
  if (!root()) ps.resize(0);
  resplit(ps);
}

template <int D>
void RunRanks<D>::resplit(ParticleSet<D>& ps) {
  migrate(ps, rcb_owners(ps.position(), split_weights(ps, wall_weight), comm_, &boxes_), comm_);
  ++splits_;
}

template <int D>
bool RunRanks<D>::rebalance(ParticleSet<D>& ps) {
  if (!distributed()) return false;
  // The particles that left this process's box go to the process whose box holds them.
  std::vector<int> owners(ps.size());
  bool moved = false;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    owners[i] = box_owner(boxes_, ps.position()[i]);
    moved = moved || owners[i] != rank_;
  }
  if (any(moved)) migrate(ps, owners, comm_);
  if (largest_over_mean(total_weight(ps, wall_weight), comm_, size_) <= 1.0 + imbalance_tolerance)
    return false;
  resplit(ps);
  return true;
}

template <int D>
typename RunRanks<D>::Balance RunRanks<D>::balance(const ParticleSet<D>& ps) const {
  Balance b;
  b.splits = splits_;
  if (!distributed()) return b;
  double material = 0.0;
  for (const auto k : ps.kind()) material += is_fluid(k) ? 1.0 : 0.0;
  b.material = largest_over_mean(material, comm_, size_);
  b.particles = largest_over_mean(static_cast<double>(ps.size()), comm_, size_);
  return b;
}

template <int D>
ParticleSet<D>& RunRanks<D>::whole(ParticleSet<D>& own, bool walls) {
  if (!distributed()) return own;
  gather(own, walls, whole_, 0, comm_);
  return whole_;
}

template <int D>
void RunRanks<D>::write_frame_particles(const ParticleSet<D>& own, const std::filesystem::path& dir,
                                        const std::string& stem, double time, PvdSeries& pvd) {
  if (!distributed()) {
    write_vtu(dir / "frames" / (stem + ".vtu"), own, time);
    pvd.add(time, "frames/" + stem + ".vtu");
    return;
  }
  const auto piece = [&](int rank) { return fmt::format("{}_p{}.vtu", stem, rank); };
  on_each([&] { write_vtu(dir / "frames" / piece(rank_), own, time); });
  on_root([&] {
    std::vector<std::string> pieces;
    for (int r = 0; r < size_; ++r) pieces.push_back(piece(r));
    write_pvtu(dir / "frames" / (stem + ".pvtu"), own, pieces);
    pvd.add(time, "frames/" + stem + ".pvtu");
  });
}

template <int D>
bool RunRanks<D>::from_root(bool value) const {
  if (!distributed()) return value;
  int v = value ? 1 : 0;
  MPI_Bcast(&v, 1, MPI_INT, 0, comm_);
  return v != 0;
}

template <int D>
void RunRanks<D>::sum(std::vector<double>& values) const {
  if (!distributed()) return;
  MPI_Allreduce(MPI_IN_PLACE, values.data(), static_cast<int>(values.size()), MPI_DOUBLE, MPI_SUM,
                comm_);
}

template <int D>
bool RunRanks<D>::any(bool value) const {
  if (!distributed()) return value;
  int v = value ? 1 : 0;
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_MAX, comm_);
  return v != 0;
}

template <int D>
void RunRanks<D>::agree_on(const std::string& failure) const {
  int failing = failure.empty() ? size_ : rank_;
  MPI_Allreduce(MPI_IN_PLACE, &failing, 1, MPI_INT, MPI_MIN, comm_);
  if (failing == size_) return;
  int length = static_cast<int>(failure.size());
  MPI_Bcast(&length, 1, MPI_INT, failing, comm_);
  std::string message =
      rank_ == failing ? failure : std::string(static_cast<std::size_t>(length), ' ');
  MPI_Bcast(message.data(), length, MPI_CHAR, failing, comm_);
  throw SharedFailure(failing == 0 ? message : fmt::format("on process {}: {}", failing, message));
}

template <int D>
void RunRanks<D>::open_balance(const std::filesystem::path& file, bool resumed, double time) {
  if (!distributed() || !root()) return;
  const std::vector<std::string> columns = {"t_s", "t_star", "splits", "material_largest_over_mean",
                                            "particles_largest_over_mean"};
  if (resumed && std::filesystem::exists(file)) {
    std::size_t keep = 0;
    const CsvTable rows = read_csv(file);
    for (const double t : rows["t_s"]) keep += t <= time + 1e-12 ? 1 : 0;
    balance_.emplace(CsvWriter::resume(file, columns, keep));
  } else {
    balance_.emplace(file, columns);
  }
}

template <int D>
void RunRanks<D>::record_balance(const ParticleSet<D>& ps, double time, double t_star) {
  if (!distributed()) return;
  const Balance b = balance(ps);
  largest_imbalance_ = std::max(largest_imbalance_, b.material);
  on_root([&] { balance_->row({time, t_star, double(b.splits), b.material, b.particles}); });
}

template <int D>
StepStats RunRanks<D>::summed(StepStats s) const {
  if (!distributed()) return s;
  std::vector<double> v = {s.work.particles,         s.work.list_entries,
                           s.work.ppe_entries,       s.wall_work.particles,
                           s.wall_work.list_entries, s.wall_work.ppe_entries,
                           double(s.escaped),        double(s.surface_particles)};
  sum(v);
  s.work = {v[0], v[1], v[2]};
  s.wall_work = {v[3], v[4], v[5]};
  s.escaped = static_cast<int>(v[6]);
  s.surface_particles = static_cast<int>(v[7]);
  return s;
}

template class RunRanks<2>;
template class RunRanks<3>;

}  // namespace granmps
