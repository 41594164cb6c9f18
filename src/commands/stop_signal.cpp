#include "commands/stop_signal.hpp"

#include <atomic>

namespace granmps {

namespace {

std::atomic<int> stop_signal{0};

extern "C" void request_stop(int sig) {
  stop_signal.store(sig);
}

}  // namespace

StopSignalGuard::StopSignalGuard(bool catch_signals) : active_(catch_signals) {
  stop_signal.store(0);
  if (!active_) return;
  struct sigaction sa {};
  sa.sa_handler = request_stop;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESETHAND;
  sigaction(SIGINT, &sa, &old_int_);
  sigaction(SIGTERM, &sa, &old_term_);
}

StopSignalGuard::~StopSignalGuard() {
  if (!active_) return;
  sigaction(SIGINT, &old_int_, nullptr);
  sigaction(SIGTERM, &old_term_, nullptr);
}

int stop_signal_received() {
  return stop_signal.load();
}

}  // namespace granmps
