#include "io/atomic_file.hpp"

#include <sstream>

#include <fstream>
#include <stdexcept>
#include <system_error>

namespace granmps {

namespace {

[[noreturn]] void fail(const std::filesystem::path& file, const std::string& what) {
  throw std::runtime_error("cannot write " + file.string() + ": " + what);
}

}  // namespace

void write_file_atomically(const std::filesystem::path& file,
                           const std::function<void(std::ostream&)>& writer) {
  std::filesystem::path tmp = file;
  tmp += ".tmp";
  std::error_code ignored;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out.is_open()) fail(file, "cannot open " + tmp.string());
    try {
      writer(out);
    } catch (...) {
      out.close();
      std::filesystem::remove(tmp, ignored);
      throw;
    }
    out.flush();
    out.close();
    if (!out) {
      std::filesystem::remove(tmp, ignored);
      fail(file, "write to " + tmp.string() + " failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::filesystem::remove(tmp, ignored);
    fail(file, "rename from " + tmp.string() + " failed: " + ec.message());
  }
}

void write_text_atomically(const std::filesystem::path& file, const std::string& text) {
  write_file_atomically(file, [&](std::ostream& out) {
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
  });
}

std::string read_file(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw std::runtime_error(file.string() + ": cannot open for reading");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw std::runtime_error(file.string() + ": read error");
  return std::move(s).str();
}

}  // namespace granmps
