#include "io/process.hpp"

#include <fmt/format.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string_view>

extern char** environ;

namespace granmps {

pid_t spawn_process(const std::vector<std::string>& argv) {
  if (argv.empty()) throw std::logic_error("spawn_process needs a program");
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawnp(&pid, args[0], nullptr, nullptr, args.data(), environ);
  if (spawned != 0)
    throw std::runtime_error(fmt::format("cannot run {}: {}", argv[0], std::strerror(spawned)));
  return pid;
}

ProcessResult wait_process(pid_t pid, const std::string& name) {
  int status = 0;
  struct rusage usage {};
  while (wait4(pid, &status, 0, &usage) < 0) {
    if (errno != EINTR)
      throw std::runtime_error(fmt::format("waiting for {}: {}", name, std::strerror(errno)));
  }
  ProcessResult r;
  r.status = WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
  r.peak_memory_bytes = static_cast<double>(usage.ru_maxrss) * 1024.0;  // ru_maxrss is in KiB
  return r;
}

int run_external(const std::vector<std::string>& argv) {
  return wait_process(spawn_process(argv), argv.at(0)).status;
}

std::string self_executable() {
  // A build that replaced the executable while it ran (a sweep's later runs) leaves the link
  // naming the old file with " (deleted)": the path is the new one's.
  std::string path = std::filesystem::read_symlink("/proc/self/exe").string();
  constexpr std::string_view deleted = " (deleted)";
  if (path.ends_with(deleted)) path.resize(path.size() - deleted.size());
  return path;
}

std::vector<std::string> mpi_launcher(int processes) {
  if (processes <= 1) return {};
  const char* env = std::getenv("GRANMPS_MPIEXEC");
  std::vector<std::string> words;
  std::istringstream in(env ? env : "mpiexec");
  for (std::string w; in >> w;) words.push_back(w);
  if (words.empty())
    throw std::runtime_error(
        "GRANMPS_MPIEXEC is set but blank: give the MPI launcher, e.g. "
        "\"mpiexec --oversubscribe\", or unset it for \"mpiexec\"");
  words.insert(words.end(), {"-n", std::to_string(processes)});
  return words;
}

}  // namespace granmps
