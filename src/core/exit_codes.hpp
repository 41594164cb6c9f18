// Exit codes of the granmps command (documented in the README and in `granmps --help`).
#pragma once

namespace granmps {

enum ExitCode : int {
  exit_ok = 0,
  exit_usage = 1,        // bad command line
  exit_bad_case = 2,     // case file malformed or inconsistent
  exit_numerical = 3,    // the simulation failed (state written for inspection)
  exit_io = 4,           // output could not be written
  exit_interrupted = 5,  // stopped by SIGINT or SIGTERM; a checkpoint was written
};

}  // namespace granmps
