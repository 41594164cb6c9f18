// Output files are written to a sibling ".tmp" file and renamed into place, so that a run killed
// mid-write, or a viewer reading while the solver writes, never sees a truncated file.
#pragma once
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>

namespace granmps {

// Calls writer on a binary stream to file + ".tmp", flushes and checks it, then renames it to
// file. Throws std::runtime_error naming file on any I/O failure; the .tmp file is removed on
// failure, and an exception from writer is rethrown after that cleanup.
void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(std::ostream&)>& writer);

void write_text_atomically(const std::filesystem::path& file, const std::string& text);

// The whole content of a file (binary-safe). Throws std::runtime_error "FILE: cannot open for
// reading" or "FILE: read error".
std::string read_file(const std::filesystem::path& file);

}  // namespace granmps
