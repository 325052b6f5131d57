// The exit codes of every SpaceMind program and subcommand, in one place (README: "Exit codes").
// A program that starts another reads its result by these names, never by a bare number, and
// never by parsing what it printed.
#pragma once

namespace sm::exit_code {

inline constexpr int kOk = 0;             // done (an episode: flown, judged, and a success)
inline constexpr int kFailed = 1;         // a run-time failure: a required process or service failed, no verdict, a record not written
inline constexpr int kInvalid = 2;        // the deployment, campaign or configuration is invalid: nothing was started
inline constexpr int kEpisodeFailed = 3;  // an episode was flown and judged, and it failed (the verdict is in its summary.json)
inline constexpr int kUsage = 64;         // the command line is wrong (EX_USAGE): the usage was printed
inline constexpr int kTempFail = 75;      // could not run now, try again (EX_TEMPFAIL): e.g. no free DDS domain
inline constexpr int kInterrupted = 130;  // stopped by SIGINT/SIGTERM before it finished (128 + SIGINT)

// An episode's exit code says what kind of result it is: flown and judged (success or failure), or
// refused before it flew (bad options or deployment: the same refusal would repeat).
inline bool judged(int code) { return code == kOk || code == kEpisodeFailed; }
inline bool refused(int code) { return code == kUsage || code == kInvalid; }

// The legend, for usage texts.
inline const char* legend() {
  return "0 ok, 1 failed, 2 invalid input (nothing started), 3 episode judged a failure, 64 usage, 75 try again later, 130 interrupted";
}

}  // namespace sm::exit_code
