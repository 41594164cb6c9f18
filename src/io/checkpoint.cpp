#include "io/checkpoint.hpp"

#include <omp.h>

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstring>

#include "io/atomic_file.hpp"

namespace granmps {

namespace {

constexpr char magic[8] = {'G', 'R', 'N', 'M', 'P', 'S', 'C', 'K'};
enum BlockType : std::uint8_t { real_block_type = 1, int_block_type = 2, text_block_type = 3 };

// FNV-1a, 64 bit: detects truncation and bit rot; not a defence against tampering. Continues
// the hash h over n more bytes.
constexpr std::uint64_t checksum_seed = 14695981039346656037ull;
std::uint64_t checksum(std::uint64_t h, const char* data, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

template <typename T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

class Reader {
 public:
  Reader(const std::string& buf, std::size_t begin, std::size_t end, std::filesystem::path file)
      : buf_(buf), pos_(begin), end_(end), file_(std::move(file)) {}
  template <typename T>
  T get() {
    T v;
    std::memcpy(&v, take(sizeof(T)), sizeof(T));
    return v;
  }
  const char* take(std::size_t n) {
    if (n > end_ - pos_)
      throw CheckpointError(file_.string() + ": checkpoint is truncated or malformed");
    const char* p = buf_.data() + pos_;
    pos_ += n;
    return p;
  }
  bool done() const { return pos_ == end_; }

 private:
  const std::string& buf_;
  std::size_t pos_, end_;
  std::filesystem::path file_;
};

// Flushes a written file to the disk, so that a checkpoint survives a crash of the machine too.
void sync_file(const std::filesystem::path& file) {
  const int fd = ::open(file.c_str(), O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

}  // namespace

const std::vector<double>& Checkpoint::real_block(const std::string& name) const {
  const auto it = reals.find(name);
  if (it == reals.end())
    throw CheckpointError(fmt::format("{}: checkpoint has no block '{}'", source.string(), name));
  return it->second;
}

double Checkpoint::real(const std::string& name) const {
  const auto& b = real_block(name);
  if (b.size() != 1)
    throw CheckpointError(fmt::format("{}: checkpoint block '{}' holds {} values, expected 1",
                                      source.string(), name, b.size()));
  return b[0];
}

long Checkpoint::integer(const std::string& name) const {
  const auto it = ints.find(name);
  if (it == ints.end() || it->second.size() != 1)
    throw CheckpointError(
        fmt::format("{}: checkpoint has no integer block '{}'", source.string(), name));
  return it->second[0];
}

const std::string& Checkpoint::text(const std::string& name) const {
  const auto it = texts.find(name);
  if (it == texts.end())
    throw CheckpointError(fmt::format("{}: checkpoint has no block '{}'", source.string(), name));
  return it->second;
}

namespace {

// The blocks of a checkpoint being written, by type and (as in the file) by name, viewing data
// that lives elsewhere: the particle fields are streamed from the particle set, not copied.
struct BlockView {
  const void* data;
  std::uint64_t count;
};
struct BlockViews {
  std::map<std::string, BlockView> reals, ints, texts;
  std::int32_t particle_count = 0;  // what the block "particle/count" points at
};

void add_views(const Checkpoint& c, BlockViews& b) {
  for (const auto& [name, v] : c.reals) b.reals[name] = {v.data(), v.size()};
  for (const auto& [name, v] : c.ints) b.ints[name] = {v.data(), v.size()};
  for (const auto& [name, s] : c.texts) b.texts[name] = {s.data(), s.size()};
}

template <typename T>
bool selected(const NamedField<T>& f, Fields which) {
  return which == Fields::all || f.lifetime == Lifetime::state;
}

// Every registered field (of `which`) as "particle/<name>"; a vector field is D doubles per
// particle in the order of the Vec<D> array itself.
template <int D>
void add_particle_views(const ParticleSet<D>& ps, BlockViews& b, Fields which = Fields::all) {
  static_assert(sizeof(Vec<D>) == D * sizeof(double), "Vec<D> must be D packed doubles");
  const std::size_t n = ps.size();
  b.particle_count = static_cast<std::int32_t>(n);
  b.ints["particle/count"] = {&b.particle_count, 1};
  for (const auto& f : ps.scalars())
    if (selected(f, which)) b.reals["particle/" + f.name] = {f.data.data(), n};
  for (const auto& f : ps.vectors())
    if (selected(f, which)) b.reals["particle/" + f.name] = {f.data.data(), n * D};
  for (const auto& f : ps.ints())
    if (selected(f, which)) b.ints["particle/" + f.name] = {f.data.data(), n};
}

// Streams the blocks to the file behind the header, checksumming as it goes: no copy of the
// payload is held in memory.
void write_views(const std::filesystem::path& file, const BlockViews& b) {
  struct Typed {
    BlockType type;
    std::size_t element_size;
    const std::map<std::string, BlockView>* blocks;
  };
  const Typed typed[] = {{real_block_type, sizeof(double), &b.reals},
                         {int_block_type, sizeof(std::int32_t), &b.ints},
                         {text_block_type, 1, &b.texts}};
  std::uint64_t payload_size = sizeof(std::uint32_t), block_count = 0;
  for (const auto& t : typed)
    for (const auto& [name, v] : *t.blocks) {
      payload_size += 1 + 4 + name.size() + 8 + v.count * t.element_size;
      ++block_count;
    }
  std::string head(magic, sizeof(magic));
  put(head, checkpoint_format_version);
  put(head, std::uint32_t{0});
  put(head, payload_size);
  write_file_atomically(file, [&](std::ostream& out) {
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    std::uint64_t hash = checksum_seed;
    const auto emit = [&](const void* data, std::size_t bytes) {
      out.write(static_cast<const char*>(data), static_cast<std::streamsize>(bytes));
      hash = checksum(hash, static_cast<const char*>(data), bytes);
    };
    std::string block_head;
    put(block_head, static_cast<std::uint32_t>(block_count));
    emit(block_head.data(), block_head.size());
    for (const auto& t : typed)
      for (const auto& [name, v] : *t.blocks) {
        block_head.clear();
        put(block_head, static_cast<std::uint8_t>(t.type));
        put(block_head, static_cast<std::uint32_t>(name.size()));
        block_head += name;
        put(block_head, v.count);
        emit(block_head.data(), block_head.size());
        emit(v.data, v.count * t.element_size);
      }
    out.write(reinterpret_cast<const char*>(&hash), sizeof(hash));
  });
  sync_file(file);
}

}  // namespace

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  BlockViews b;
  add_views(c, b);
  write_views(file, b);
}

template <int D>
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c,
                      const ParticleSet<D>& ps) {
  BlockViews b;
  add_views(c, b);
  add_particle_views(ps, b);
  write_views(file, b);
}

Checkpoint read_checkpoint(const std::filesystem::path& file) {
  std::string buf;
  try {
    buf = read_file(file);
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }
  const std::size_t head_size = sizeof(magic) + 4 + 4 + 8;
  if (buf.size() < head_size || std::memcmp(buf.data(), magic, sizeof(magic)) != 0)
    throw CheckpointError(file.string() + ": not a granmps checkpoint");
  Reader head(buf, sizeof(magic), head_size, file);
  const auto version = head.get<std::uint32_t>();
  head.get<std::uint32_t>();
  const auto payload_size = head.get<std::uint64_t>();
  if (version != checkpoint_format_version)
    throw CheckpointError(fmt::format("{}: checkpoint format version {}, this granmps reads {}",
                                      file.string(), version, checkpoint_format_version));
  if (buf.size() != head_size + payload_size + 8)
    throw CheckpointError(fmt::format("{}: checkpoint is truncated ({} bytes, expected {})",
                                      file.string(), buf.size(), head_size + payload_size + 8));
  std::uint64_t stored;
  std::memcpy(&stored, buf.data() + head_size + payload_size, 8);
  if (stored != checksum(checksum_seed, buf.data() + head_size, payload_size))
    throw CheckpointError(file.string() + ": checkpoint is corrupt (checksum mismatch)");

  Checkpoint c;
  c.source = file;
  Reader r(buf, head_size, head_size + payload_size, file);
  const auto blocks = r.get<std::uint32_t>();
  for (std::uint32_t b = 0; b < blocks; ++b) {
    const auto type = r.get<std::uint8_t>();
    const auto name_size = r.get<std::uint32_t>();
    const std::string name(r.take(name_size), name_size);
    const auto count = r.get<std::uint64_t>();
    if (type == real_block_type) {
      auto& v = c.reals[name];
      v.resize(count);
      std::memcpy(v.data(), r.take(count * sizeof(double)), count * sizeof(double));
    } else if (type == int_block_type) {
      auto& v = c.ints[name];
      v.resize(count);
      std::memcpy(v.data(), r.take(count * sizeof(std::int32_t)), count * sizeof(std::int32_t));
    } else if (type == text_block_type) {
      c.texts[name] = std::string(r.take(count), count);
    } else {
      throw CheckpointError(
          fmt::format("{}: checkpoint block '{}' has unknown type {}", file.string(), name, type));
    }
  }
  if (!r.done()) throw CheckpointError(file.string() + ": checkpoint has trailing data");
  return c;
}

template <int D>
void store_particles(const ParticleSet<D>& ps, Checkpoint& c, Fields which) {
  BlockViews b;
  add_particle_views(ps, b, which);
  // The copy runs under OpenMP, each thread a static share of every field, as most particle
  // loops share the particles, so that each core copies what it wrote last (docs/performance.md).
  struct Copy {
    const void* from;
    void* to;
    std::size_t bytes;
  };
  std::vector<Copy> copies;
  for (const auto& [name, v] : b.reals) {
    auto& to = c.reals[name];
    to.resize(v.count);
    copies.push_back({v.data, to.data(), v.count * sizeof(double)});
  }
  for (const auto& [name, v] : b.ints) {
    auto& to = c.ints[name];
    to.resize(v.count);
    copies.push_back({v.data, to.data(), v.count * sizeof(std::int32_t)});
  }
#pragma omp parallel
  {
    const auto nt = static_cast<std::size_t>(omp_get_num_threads());
    const auto t = static_cast<std::size_t>(omp_get_thread_num());
    for (const Copy& k : copies) {
      // shares of whole cache lines
      const std::size_t lines = (k.bytes + 63) / 64;
      const std::size_t from = std::min(k.bytes, lines * t / nt * 64);
      const std::size_t to = std::min(k.bytes, lines * (t + 1) / nt * 64);
      if (to > from)
        std::memcpy(static_cast<char*>(k.to) + from, static_cast<const char*>(k.from) + from,
                    to - from);
    }
  }
}

template <int D>
void load_particles(const Checkpoint& c, ParticleSet<D>& ps, Fields which) {
  const auto n = static_cast<std::size_t>(c.integer("particle/count"));
  const auto sized = [&](std::size_t got, std::size_t want, const std::string& name) {
    if (got != want)
      throw CheckpointError(fmt::format("{}: checkpoint field '{}' holds {} values, expected {}",
                                        c.source.string(), name, got, want));
  };
  ps.resize(n);
  for (auto& f : ps.scalars()) {
    if (!selected(f, which)) continue;
    const auto& v = c.real_block("particle/" + f.name);
    sized(v.size(), n, f.name);
    f.data = v;
  }
  for (auto& f : ps.vectors()) {
    if (!selected(f, which)) continue;
    const auto& v = c.real_block("particle/" + f.name);
    sized(v.size(), n * D, f.name);
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < D; ++k) f.data[i][k] = v[i * D + static_cast<std::size_t>(k)];
  }
  for (auto& f : ps.ints()) {
    if (!selected(f, which)) continue;
    const auto it = c.ints.find("particle/" + f.name);
    if (it == c.ints.end())
      throw CheckpointError(
          fmt::format("{}: checkpoint has no particle field '{}'", c.source.string(), f.name));
    sized(it->second.size(), n, f.name);
    f.data = it->second;
  }
}

template void write_checkpoint(const std::filesystem::path&, const Checkpoint&,
                               const ParticleSet<2>&);
template void write_checkpoint(const std::filesystem::path&, const Checkpoint&,
                               const ParticleSet<3>&);
template void store_particles(const ParticleSet<2>&, Checkpoint&, Fields);
template void store_particles(const ParticleSet<3>&, Checkpoint&, Fields);
template void load_particles(const Checkpoint&, ParticleSet<2>&, Fields);
template void load_particles(const Checkpoint&, ParticleSet<3>&, Fields);

}  // namespace granmps
