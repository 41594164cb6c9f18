// VTK XML output of the particles for ParaView: one UnstructuredGrid (.vtu) per snapshot, or, from
// the processes of a distributed run, one .vtu piece each and a parallel .pvtu that lists them.
#pragma once
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "core/particles.hpp"

namespace granmps {

// Writes the particles as VTK_VERTEX cells, with binary data in raw appended format
// (header_type UInt64, little endian): Points (Float64 x 3, z = 0 in 2D), PointData for every
// field marked Output::yes (vectors padded to 3 components), and FieldData "TimeValue" = time in
// seconds. Written atomically; throws std::runtime_error naming the file on I/O failure.
template <int D>
void write_vtu(const std::filesystem::path& file, const ParticleSet<D>& ps, double time);

// The parallel frame (.pvtu) of a distributed run: its pieces (paths relative to file's
// directory) are the processes' .vtu files of one time, each written by write_vtu; ps gives the
// point data arrays they hold (any process's particles: every process has the same fields).
// Written atomically; throws std::runtime_error naming the file on I/O failure.
template <int D>
void write_pvtu(const std::filesystem::path& file, const ParticleSet<D>& ps,
                const std::vector<std::string>& pieces);

// Escapes &, <, >, " and ' for use inside an XML attribute value.
std::string xml_escape(std::string_view s);

}  // namespace granmps
