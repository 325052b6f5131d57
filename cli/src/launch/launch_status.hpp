// The launcher's machine-readable account of a deployment: one JSON file (spacemind launch
// --status FILE) rewritten atomically (temp + fsync + rename) whenever something changes, so that
// `spacemind run`, the campaign and a person read what happened instead of parsing log text. This
// file is its one writer and its one reader.
//
//   {"schema": "spacemind.launch_status/1", "deployment": "episode", "launcher_pid": 123,
//    "state": "starting" | "running" | "stopping" | "stopped",
//    "ended_by": null | {"kind": ..., "name": "sim", "detail": "exit code 1", "why": "restart limit reached"},
//    "host": "" | "flight", "peers": [{"name": "io", "address": "10.0.0.2", "reachable": "yes", "rtt_ms": 0.1}],
//    "children": [{"name": "io", "kind": "process" | "service", "state": ..., "pid": 456, "exits": 1,
//                  "restarts": 1, "last_exit": "killed by signal 9 (Killed)", "required": true,
//                  "killed_for": "" | "silent: camera" | "never heard: camera"}, ...]}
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
  // Why the launcher last killed it (health's report: "silent: camera", "never heard: camera"); empty: never.
  std::string killed_for;
};

struct LaunchEnd {
  std::string kind;    // service_failed | process_failed | start_failed | invalid | signal | duration | all_exited
  std::string name;    // the child it was about (empty: none)
  std::string detail;  // its exit status or the error
  std::string why;     // process_failed: "restart limit reached" | "restart policy is never"
};

// Another host of a deployment that spans several, as this launcher sees it.
struct LaunchPeerStatus {
  std::string name, address;
  std::string reachable = "unchecked";  // yes | no | unknown (no ICMP socket here) | unchecked
  double rtt_ms = -1;                   // the last echo's round trip (yes only)
};

struct LaunchStatus {
  std::string deployment;
  long launcher_pid = 0;
  std::string state = "starting";  // starting | running | stopping | stopped
  std::optional<LaunchEnd> ended_by;
  std::vector<LaunchChildStatus> children;
  std::string host;                     // --host: the part of the deployment this launcher runs (empty: all of it)
  std::vector<LaunchPeerStatus> peers;  // the deployment's other hosts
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
