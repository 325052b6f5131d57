// The launcher's machine-readable account of a deployment: one JSON file (spacemind launch
// --status FILE) rewritten atomically (temp + fsync + rename) whenever something changes, so that
// `spacemind run`, the campaign and a person read what happened instead of parsing log text. This
// file is its one writer and its one reader.
//
//   {"schema": "spacemind.launch_status/1", "deployment": "episode", "launcher_pid": 123,
//    "state": "starting" | "running" | "stopping" | "stopped",
//    "ended_by": null | {"kind": ..., "name": "sim", "detail": "exit code 1", "why": "restart limit reached"},
//    "children": [{"name": "io", "kind": "process" | "service", "state": ..., "pid": 456, "exits": 1,
//                  "restarts": 1, "last_exit": "killed by signal 9 (Killed)", "required": true}, ...]}
//
// ended_by.kind: service_failed (a service died), process_failed (a required process failed for
// good), start_failed (a service or the bus could not start), invalid (the deployment was refused),
// signal (SIGINT/SIGTERM), duration (--duration elapsed), all_exited (every process ended).
// A child's state: starting, running, restarting, exited (cleanly), failed, stopped.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace sm {

inline constexpr const char* kLaunchStatusSchema = "spacemind.launch_status/1";

struct LaunchChildStatus {
  std::string name;
  std::string kind;       // process | service
  std::string state;      // starting | running | restarting | exited | failed | stopped
  long pid = 0;           // the current or last pid (0: never started)
  int exits = 0;          // times it exited
  int restarts = 0;       // times the launcher restarted it
  std::string last_exit;  // "exit code 1", "killed by signal 9 (Killed)"; empty: none yet
  bool required = true;
};

struct LaunchEnd {
  std::string kind;    // service_failed | process_failed | start_failed | invalid | signal | duration | all_exited
  std::string name;    // the child it was about (empty: none)
  std::string detail;  // its exit status or the error
  std::string why;     // process_failed: "restart limit reached" | "restart policy is never"
};

struct LaunchStatus {
  std::string deployment;
  long launcher_pid = 0;
  std::string state = "starting";  // starting | running | stopping | stopped
  std::optional<LaunchEnd> ended_by;
  std::vector<LaunchChildStatus> children;
};

std::string launch_status_json(const LaunchStatus& s);
// False and *error when the file cannot be written (the old one stays whole).
bool write_launch_status(const std::string& path, const LaunchStatus& s, std::string* error);
// nullopt and *error when the file is missing, not JSON, or of another schema.
std::optional<LaunchStatus> read_launch_status(const std::string& path, std::string* error);

// A failure that ended the deployment, in words for a person ("service sim stopped unexpectedly
// (exit code 1); the launcher stopped the deployment"); nullopt when it did not end by a failure.
std::optional<std::string> launch_failure_text(const LaunchStatus& s);

}  // namespace sm
