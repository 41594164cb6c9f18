#include "io/checkpoint.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cstring>

#include "io/atomic_file.hpp"

namespace granmps {

namespace {

constexpr char magic[8] = {'G', 'R', 'N', 'M', 'P', 'S', 'C', 'K'};
enum BlockType : std::uint8_t { real_block_type = 1, int_block_type = 2, text_block_type = 3 };

// FNV-1a, 64 bit: detects truncation and bit rot; not a defence against tampering.
std::uint64_t checksum(const char* data, std::size_t n) {
  std::uint64_t h = 14695981039346656037ull;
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

void put_block(std::string& out, BlockType type, const std::string& name, const void* data,
               std::uint64_t count, std::size_t element_size) {
  put(out, static_cast<std::uint8_t>(type));
  put(out, static_cast<std::uint32_t>(name.size()));
  out += name;
  put(out, count);
  out.append(static_cast<const char*>(data), count * element_size);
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

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c) {
  std::string payload;
  put(payload, static_cast<std::uint32_t>(c.reals.size() + c.ints.size() + c.texts.size()));
  for (const auto& [name, v] : c.reals)
    put_block(payload, real_block_type, name, v.data(), v.size(), sizeof(double));
  for (const auto& [name, v] : c.ints)
    put_block(payload, int_block_type, name, v.data(), v.size(), sizeof(std::int32_t));
  for (const auto& [name, s] : c.texts)
    put_block(payload, text_block_type, name, s.data(), s.size(), 1);

  std::string head(magic, sizeof(magic));
  put(head, checkpoint_format_version);
  put(head, std::uint32_t{0});
  put(head, static_cast<std::uint64_t>(payload.size()));
  std::string tail;
  put(tail, checksum(payload.data(), payload.size()));
  write_file_atomically(file, [&](std::ostream& out) {
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    out.write(payload.data(), static_cast<std::streamsize>(payload.size()));
    out.write(tail.data(), static_cast<std::streamsize>(tail.size()));
  });
  sync_file(file);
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
  if (stored != checksum(buf.data() + head_size, payload_size))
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
void store_particles(const ParticleSet<D>& ps, Checkpoint& c) {
  const std::size_t n = ps.size();
  c.ints["particle/count"] = {static_cast<std::int32_t>(n)};
  for (const auto& f : ps.scalars()) c.reals["particle/" + f.name] = f.data;
  for (const auto& f : ps.vectors()) {
    auto& v = c.reals["particle/" + f.name];
    v.resize(n * D);
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < D; ++k) v[i * D + static_cast<std::size_t>(k)] = f.data[i][k];
  }
  for (const auto& f : ps.ints()) c.ints["particle/" + f.name] = f.data;
}

template <int D>
void load_particles(const Checkpoint& c, ParticleSet<D>& ps) {
  const auto n = static_cast<std::size_t>(c.integer("particle/count"));
  const auto sized = [&](std::size_t got, std::size_t want, const std::string& name) {
    if (got != want)
      throw CheckpointError(fmt::format("{}: checkpoint field '{}' holds {} values, expected {}",
                                        c.source.string(), name, got, want));
  };
  ps.resize(n);
  for (auto& f : ps.scalars()) {
    const auto& v = c.real_block("particle/" + f.name);
    sized(v.size(), n, f.name);
    f.data = v;
  }
  for (auto& f : ps.vectors()) {
    const auto& v = c.real_block("particle/" + f.name);
    sized(v.size(), n * D, f.name);
    for (std::size_t i = 0; i < n; ++i)
      for (int k = 0; k < D; ++k) f.data[i][k] = v[i * D + static_cast<std::size_t>(k)];
  }
  for (auto& f : ps.ints()) {
    const auto it = c.ints.find("particle/" + f.name);
    if (it == c.ints.end())
      throw CheckpointError(
          fmt::format("{}: checkpoint has no particle field '{}'", c.source.string(), f.name));
    sized(it->second.size(), n, f.name);
    f.data = it->second;
  }
}

template void store_particles(const ParticleSet<2>&, Checkpoint&);
template void store_particles(const ParticleSet<3>&, Checkpoint&);
template void load_particles(const Checkpoint&, ParticleSet<2>&);
template void load_particles(const Checkpoint&, ParticleSet<3>&);

}  // namespace granmps
