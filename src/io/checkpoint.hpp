// Checkpoints: everything a bit-identical continuation needs, as named binary blocks behind a
// magic word and a format version, closed by a checksum over the payload. Written atomically
// (temporary file, flush, fsync, rename), so that a run killed at any moment leaves the previous
// checkpoint whole.
#pragma once
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/particles.hpp"

namespace granmps {

// A checkpoint that cannot be used: missing, truncated, corrupt, foreign, or from another case.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Raised with every change of the blocks a run writes: a file of another version is refused by
// name.
inline constexpr std::uint32_t checkpoint_format_version = 2;

struct Checkpoint {
  std::map<std::string, std::vector<double>> reals;
  std::map<std::string, std::vector<std::int32_t>> ints;
  std::map<std::string, std::string> texts;

  // Typed access that names the checkpoint file and the block when it is missing or mis-sized.
  const std::vector<double>& real_block(const std::string& name) const;
  double real(const std::string& name) const;  // a block of exactly one value
  long integer(const std::string& name) const;
  const std::string& text(const std::string& name) const;
  std::filesystem::path source;  // the file it was read from, for messages
};

void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c);
// The blocks of c and, as store_particles would name them, every field of ps, streamed from the
// particle set without a copy (a checkpoint then costs no memory beyond the run's own).
template <int D>
void write_checkpoint(const std::filesystem::path& file, const Checkpoint& c,
                      const ParticleSet<D>& ps);
// Throws CheckpointError naming the file and what is wrong with it.
Checkpoint read_checkpoint(const std::filesystem::path& file);

// Which particle fields a copy holds: all of them (checkpoints), or those of Lifetime::state (the
// backup from which a failed step is retried; the others are recomputed before they are read).
enum class Fields { all, state };
// Every registered particle field (of `which`) goes in as "particle/<name>", vectors as D values
// per particle.
template <int D>
void store_particles(const ParticleSet<D>& ps, Checkpoint& c, Fields which = Fields::all);
// Resizes ps to the checkpoint's particle count and fills every registered field (of `which`; the
// others keep their values, resized); a field that the checkpoint lacks, or holds with another
// size, is a CheckpointError.
template <int D>
void load_particles(const Checkpoint& c, ParticleSet<D>& ps, Fields which = Fields::all);

}  // namespace granmps
