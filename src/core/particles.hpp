// Particle storage: structure of arrays. Every per-particle quantity is a named field in one
// registry, so that output, checkpoints and the sort by cell iterate the registry and never miss
// one.
#pragma once
#include <cstdint>
#include <deque>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/vec.hpp"

namespace granmps {

// What a particle is. Fluid particles move with the flow (water or granular material); wall
// particles carry a prescribed velocity and take part in the pressure solve; dummy particles only
// complete the number density near walls.
enum class Kind : std::int32_t { fluid = 0, wall = 1, dummy = 2 };

inline bool is_fluid(std::int32_t k) {
  return k == static_cast<std::int32_t>(Kind::fluid);
}
inline bool is_wall(std::int32_t k) {
  return k == static_cast<std::int32_t>(Kind::wall);
}
inline bool is_dummy(std::int32_t k) {
  return k == static_cast<std::int32_t>(Kind::dummy);
}
inline bool is_boundary(std::int32_t k) {
  return !is_fluid(k);
}

// The wall groups that the case builders assign: the tank's walls (which face is which, the
// particles' wall_faces say) and a gate, which may move and always holds.
enum WallGroup : int { tank_walls = 0, gate_walls = 1 };

// Whether a field is written to the VTU files; every field is always in checkpoints.
enum class Output { yes, no };
// Whether a field carries state from one step to the next (positions, velocities, the pressure
// that warm-starts the PPE, the surface flags that the rheology reads), or is recomputed by every
// step before it is read (number density, rheology, diagnostics). The retry backup of a step
// keeps only the state: at 1e6 particles the rest would cost 64 bytes a particle.
enum class Lifetime { state, step };

// The index of the wall face whose inward normal is sign e_axis, and its bit in wall_faces.
constexpr int wall_face_index(int axis, int sign) {
  return 2 * axis + (sign > 0 ? 0 : 1);
}
constexpr std::int32_t wall_face(int axis, int sign) {
  return std::int32_t{1} << wall_face_index(axis, sign);
}

template <typename T>
struct NamedField {
  std::string name;
  Output output;
  Lifetime lifetime;
  std::vector<T> data;
};

template <int D>
class ParticleSet {
 public:
  ParticleSet() {
    add_vector("position");
    add_vector("velocity");
    add_scalar("pressure");
    add_int("kind");
    add_int("id", Output::no);
    add_int("material", Output::no);
    add_int("group", Output::no);  // WallGroup of a wall or dummy particle
    // The faces of the lattice walls a wall particle belongs to (a corner's to two or three):
    // bit wall_face(a, +1) for a wall whose inward normal is +e_a, wall_face(a, -1) for -e_a.
    add_int("wall_faces", Output::no);
  }
  ParticleSet(const ParticleSet&) = delete;
  ParticleSet& operator=(const ParticleSet&) = delete;

  std::size_t size() const { return n_; }
  // The bytes of one particle's registered fields.
  double field_bytes_per_particle() const {
    return static_cast<double>(scalars_.size() * sizeof(double) + vectors_.size() * sizeof(Vec<D>) +
                               ints_.size() * sizeof(std::int32_t));
  }

  std::vector<double>& add_scalar(const std::string& name, Output out = Output::yes,
                                  Lifetime life = Lifetime::state) {
    return add_to(scalars_, name, out, life).data;
  }
  std::vector<Vec<D>>& add_vector(const std::string& name, Output out = Output::yes,
                                  Lifetime life = Lifetime::state) {
    return add_to(vectors_, name, out, life).data;
  }
  std::vector<std::int32_t>& add_int(const std::string& name, Output out = Output::yes,
                                     Lifetime life = Lifetime::state) {
    return add_to(ints_, name, out, life).data;
  }

  std::vector<double>& scalar(const std::string& name) { return find(scalars_, name).data; }
  const std::vector<double>& scalar(const std::string& name) const {
    return find(scalars_, name).data;
  }
  std::vector<Vec<D>>& vector(const std::string& name) { return find(vectors_, name).data; }
  const std::vector<Vec<D>>& vector(const std::string& name) const {
    return find(vectors_, name).data;
  }
  std::vector<std::int32_t>& integer(const std::string& name) { return find(ints_, name).data; }
  const std::vector<std::int32_t>& integer(const std::string& name) const {
    return find(ints_, name).data;
  }
  bool has(const std::string& name) const {
    return has_in(scalars_, name) || has_in(vectors_, name) || has_in(ints_, name);
  }

  std::vector<Vec<D>>& position() { return vectors_[0].data; }
  std::vector<Vec<D>>& velocity() { return vectors_[1].data; }
  std::vector<double>& pressure() { return scalars_[0].data; }
  std::vector<std::int32_t>& kind() { return ints_[0].data; }
  const std::vector<Vec<D>>& position() const { return vectors_[0].data; }
  const std::vector<Vec<D>>& velocity() const { return vectors_[1].data; }
  const std::vector<std::int32_t>& kind() const { return ints_[0].data; }
  const std::vector<double>& pressure() const { return scalars_[0].data; }

  // Appends one particle; every other field gets zero.
  std::size_t add(const Vec<D>& x, Kind k, std::int32_t group = 0, std::int32_t material = 0) {
    resize(n_ + 1);
    const std::size_t i = n_ - 1;
    position()[i] = x;
    kind()[i] = static_cast<std::int32_t>(k);
    integer("id")[i] = static_cast<std::int32_t>(i);
    integer("group")[i] = group;
    integer("material")[i] = material;
    return i;
  }

  void resize(std::size_t n) {
    n_ = n;
    for (auto& f : scalars_) f.data.resize(n, 0.0);
    for (auto& f : vectors_) f.data.resize(n, Vec<D>::zero());
    for (auto& f : ints_) f.data.resize(n, 0);
  }

  // Reorders every field: new particle i is old particle order[i]. An order shorter than size()
  // keeps only the particles it names.
  void permute(const std::vector<std::uint32_t>& order) {
    permute_all(scalars_, order, scratch_s_);
    permute_all(vectors_, order, scratch_v_);
    permute_all(ints_, order, scratch_i_);
    n_ = order.size();
  }

  std::deque<NamedField<double>>& scalars() { return scalars_; }
  std::deque<NamedField<Vec<D>>>& vectors() { return vectors_; }
  std::deque<NamedField<std::int32_t>>& ints() { return ints_; }
  const std::deque<NamedField<double>>& scalars() const { return scalars_; }
  const std::deque<NamedField<Vec<D>>>& vectors() const { return vectors_; }
  const std::deque<NamedField<std::int32_t>>& ints() const { return ints_; }

 private:
  template <typename T>
  NamedField<T>& add_to(std::deque<NamedField<T>>& fields, const std::string& name, Output out,
                        Lifetime life) {
    if (has(name)) throw std::logic_error("particle field registered twice: " + name);
    fields.push_back(NamedField<T>{name, out, life, std::vector<T>(n_, T{})});
    return fields.back();
  }
  template <typename T>
  static NamedField<T>& find(std::deque<NamedField<T>>& fields, const std::string& name) {
    return const_cast<NamedField<T>&>(
        find(static_cast<const std::deque<NamedField<T>>&>(fields), name));
  }
  template <typename T>
  static const NamedField<T>& find(const std::deque<NamedField<T>>& fields,
                                   const std::string& name) {
    for (const auto& f : fields)
      if (f.name == name) return f;
    throw std::logic_error("no particle field named " + name);
  }
  template <typename T>
  static bool has_in(const std::deque<NamedField<T>>& fields, const std::string& name) {
    for (const auto& f : fields)
      if (f.name == name) return true;
    return false;
  }
  template <typename T>
  static void permute_all(std::deque<NamedField<T>>& fields,
                          const std::vector<std::uint32_t>& order, std::vector<T>& scratch) {
    for (auto& f : fields) {
      const std::size_t n = order.size();
      scratch.resize(n);
#pragma omp parallel for schedule(static)
      for (std::size_t i = 0; i < n; ++i) scratch[i] = f.data[order[i]];
      f.data.swap(scratch);
    }
  }

  std::size_t n_ = 0;
  std::deque<NamedField<double>> scalars_;
  std::deque<NamedField<Vec<D>>> vectors_;
  std::deque<NamedField<std::int32_t>> ints_;
  std::vector<double> scratch_s_;
  std::vector<Vec<D>> scratch_v_;
  std::vector<std::int32_t> scratch_i_;
};

}  // namespace granmps
