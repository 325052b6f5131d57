// Child programs of the `spacemind` commands (run, campaign): started without a shell, their
// output in a log file, optionally in a process group of their own, ended with their parent, or
// holding a descriptor across exec (a domain lease).
#pragma once

#include <signal.h>
#include <sys/types.h>

#include <string>
#include <vector>

namespace sm::cli {

struct SpawnOptions {
  std::string log;                        // stdout and stderr go here (truncated); stdin is /dev/null
  bool own_process_group = false;         // a terminal's Ctrl-C reaches the parent only
  int parent_death_signal = 0;            // sent to the child when the parent dies (0: none)
  int keep_fd = -1;                       // left open across exec
  const sigset_t* signal_mask = nullptr;  // the child's mask (default: the parent's)
};

// The child's pid, or -1 (errno set) when fork fails; exit 127 in the child when exec fails.
pid_t spawn(const std::vector<std::string>& argv, const SpawnOptions& o);

// Waits up to timeout_s for the child to exit (polling: waitpid has no timeout form); true, with
// its wait status in *status, when it has.
bool wait_exit(pid_t pid, int* status, double timeout_s);
// Stops a child: SIGINT, then SIGKILL when it has not exited after grace_s. Returns its wait status.
int stop_child(pid_t pid, double grace_s);

// A program's standard output, trailing white space trimmed; "" when it cannot run or fails.
std::string capture_stdout(const std::vector<std::string>& argv);

}  // namespace sm::cli
