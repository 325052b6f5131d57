// spacemind: the one command-line entry point. Its subcommands are the table in subcommands():
// each declares its options once, typed where they are numbers or choices (the same kind of spec
// as component params: type, range, unit, default), and its actions; the usage, `spacemind help
// [SUBCOMMAND]`, `spacemind SUBCOMMAND --help` (exit 0), the "did you mean" refusal and each
// handler's usage errors are made from it. The handlers live in commands/ and campaign/.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "campaign_cmd.hpp"
#include "commands.hpp"
#include "dds_security.hpp"
#include "operator_cmd.hpp"
#include "prompt_cmd.hpp"
#include "run_cmd.hpp"
#include "skills_cmd.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/codec/buffers.hpp"
#include "spacemind/exit_codes.hpp"

namespace {

using sm::cli::Option;
using sm::cli::Parsed;

std::string self_exe() {
  char buf[PATH_MAX];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "spacemind";
  buf[n] = '\0';
  return buf;
}

// One way of calling a subcommand that takes actions (`spacemind skills diff WORKSPACE NAME`): its
// words and the options it reads, for the usage.
struct Action {
  std::string words;                 // "diff WORKSPACE NAME"
  std::vector<std::string> options;  // the subcommand's options this action reads
  std::string note;
};

struct Subcommand {
  std::vector<Option> options;
  std::size_t positional = 0;
  std::string positional_name;
  std::string summary;  // one line for `spacemind help`
  int (*run)(const Parsed&, const std::string& self_exe);
  std::vector<Action> actions;  // none: one way of calling it
};

Option domain_option(const std::string& help) { return Option::Int("domain", "N", help, 0, 232); }

// Deployments and their processes: launch, check, inspect, command, host, serve the tools.
std::vector<std::pair<std::string, Subcommand>> deployment_subcommands() {
  using O = Option;
  return {
      {"launch",
       {{domain_option("DDS domain (overrides the file's)"), O::Text("transport", "loopback|tuned|FILE", "transport profile"),
         O::Number("duration", "S", "stop cleanly after S seconds", 0, 1e7, std::nullopt, "s"),
         O{"arg", "NAME=VALUE", "a deployment <arg>", true},
         O::Text("status", "FILE", "keep a machine-readable status of every process and service in FILE (JSON, rewritten atomically)"),
         O::Text("host", "NAME", "a deployment with <host>s: start this host's part (and check that the others answer)")},
        1,
        "FILE.xml",
        "start a deployment: its services and processes, supervised, until SIGINT/SIGTERM",
        sm::cli::cmd_launch}},
      {"validate",
       {{O{"arg", "NAME=VALUE", "a deployment <arg>", true}},
        1,
        "FILE.xml",
        "check a deployment file (and its host map); each error names file:line and what to write instead",
        sm::cli::cmd_validate}},
      {"components",
       {{O::Text("markdown", "TYPE", "the tables a component README embeds")},
        0,
        "",
        "the component types; --markdown TYPE: the tables its README embeds",
        sm::cli::cmd_components}},
      {"command",
       {{Option::Int("domain", "N", "DDS domain", 0, 232, 0), O::Text("target", "NAME|*", "component"), O::Text("name", "CMD", "command"),
         O::Text("args", "JSON", "arguments"), O::Number("timeout", "S", "longest wait for the acknowledgement", 0.1, 3600, 5, "s")},
        0,
        "",
        "send a command to a component (or *) and print its acknowledgement",
        sm::cli::cmd_command}},
      {"container",
       {{O::Text("deployment", "FILE", "deployment file"), O::Text("process", "NAME", "the process to host"), domain_option("DDS domain"),
         O::Text("profile", "FILE", "Fast DDS profile"), O::Int("participant-id", "N", "RTPS participant id", -1, 119),
         O{"var", "K=V", "a substitution variable", true}},
        0,
        "",
        "host one process of a deployment (the launcher runs this)",
        sm::cli::cmd_container}},
      {"mcp",
       {{domain_option("DDS domain (else $SPACEMIND_DOMAIN_ID, else 0)"),
         O::Int("http", "PORT", "serve Streamable HTTP instead of stdio", 0, 65535),
         O::Text("bind", "ADDRESS", "HTTP bind address (127.0.0.1; any other needs --token)"), O::Text("token", "T", "bearer token"),
         O::Number("timeout", "S", "longest wait for a tool", 0.1, 3600, 60, "s"),
         O::Int("max-sessions", "N", "HTTP sessions kept at once", 1, 100000, 64),
         O::Number("session-idle-s", "S", "an HTTP session unused this long expires", 1, 1e7, 1800, "s")},
        0,
        "",
        "the tools over MCP for an external host: stdio, or Streamable HTTP",
        sm::cli::cmd_mcp}}};
}

// Episodes and campaigns: what the model sees, one episode, many.
std::vector<std::pair<std::string, Subcommand>> episode_subcommands() {
  using O = Option;
  return {{"prompt",
           {{O::Text("task", "T", "manifest task"), O::Text("mode", "M", "reasoning mode: standard, react or prospective"),
             O::Choice("role", {"main", "planner", "selector"}, "the model call"), O::Text("tool-profile", "P", "tool profile"),
             O::Text("skills", "TASK,HELPER...", "skills instead of the declared ones"), O::Text("satellite", "S", "target"),
             domain_option("private DDS domain for the tool layer (default: one of 150-229 by process id)"),
             O::Text("skills-dirs", "DIRS", "skill roots"), O::Text("manifest", "FILE", "manifest")},
            0,
            "",
            "exactly what the model will see for a task and mode",
            [](const Parsed& o, const std::string&) { return sm::cli::cmd_prompt(o); }}},
          {"run",
           {{O::Text("task", "T", "manifest task"),
             O::Text("satellite", "S", "target"),
             O::Text("mode", "M", "reasoning mode: standard, react or prospective"),
             O::Text("condition", "C", "initial condition: C1, C2 or C3 (config/sim/scenarios.json)"),
             O::Text("stress", "E1,...", "stress presets"),
             O::Text("anomaly", "NAME", "an anomaly variant of the target"),
             O::Text("tool-profile", "P", "tool profile"),
             O::Text("model", "ALIAS", "model alias in config/models.json"),
             O::Text("vlm-url", "URL", "an OpenAI-compatible endpoint"),
             O::Text("model-id", "NAME", "the model name that endpoint serves"),
             O::Text("out", "DIR", "episode folder"),
             O::Text("episode-id", "ID", "episode name"),
             O::Int("max-steps", "N", "step limit", 1, 100000),
             O::Number("max-wall-s", "S", "wall-clock limit of the episode (ends as wall_time_exceeded)", 1, 1e6, std::nullopt, "s"),
             O::Number("delta-v-budget", "B", "delta-v budget (0: none)", 0, 1e6),
             O{"set", "ARG=VALUE", "any <arg> of the deployment", true},
             domain_option("DDS domain (default: a free one from the machine-wide allocator)"),
             O::Number("timeout", "S", "longest wait for the verdict (default: the episode's wall-clock limit + 120 s)", 1, 1e7,
                       std::nullopt, "s"),
             O::Text("deployment", "FILE", "another deployment"),
             O::Flag("console", "also start the ground console (sm-ground) with its recorder; prints its URL"),
             O::Int("console-port", "P", "the console's port (0: any free one)", 0, 65535, 0)},
            0,
            "",
            "fly one closed-loop episode and print its steps and the referee's outcome",
            sm::cli::cmd_run}},
          {"campaign",
           {{O::Int("jobs", "N", "episodes at once", 1, 1024, 1),
             O::Choice("executor", {"local", "slurm"}, "where episodes run: this machine, or a Slurm job array", "local"),
             O::Flag("cold", "a deployment per episode (default: warm, one deployment per job runs episode after episode)"),
             O::Int("batch", "N", "slurm: episodes per array task (default: the pending ones over --jobs; 1 with --cold)", 1, 1000000),
             O::Int("max-episodes", "N", "worker: stop after N episodes", 0, 100000000),
             O::Text("worker", "ID", "worker: its name in logs and timings"),
             O::Text("assignment", "FILE", "worker: the episodes a Slurm array task was given; results go to files, not the database"),
             O::Flag("resume", "continue a campaign's database: finished episodes are kept, the rest run"),
             O::Text("out", "DIR", "campaign folder (runs/campaigns/NAME): results.sqlite, episodes/, report/"),
             O::Int("retries", "N", "infrastructure failures retried per episode", 0, 100, 2), O::Text("model", "ALIAS", "model alias"),
             O::Text("vlm-url", "URL", "an OpenAI-compatible endpoint every episode shares"),
             O::Text("model-id", "NAME", "the model that endpoint serves"),
             O::Int("limit", "N", "start at most N episodes this time", 0, 100000000),
             O{"set", "ARG=VALUE", "run: a deployment <arg> for every episode (e.g. protocol=paper)", true},
             O::Number("timeout", "S", "each episode's longest wait for its verdict", 1, 1e7, std::nullopt, "s")},
            2,
            "ACTION [NAME|FILE|DIR]",
            "the paper's experiments: run a campaign into SQLite, its status and its report",
            [](const Parsed& o, const std::string& exe) { return sm::cli::cmd_campaign(o.positional, o, exe); },
            {{"list", {}, "the shipped campaigns"},
             {"run NAME|FILE",
              {"jobs", "executor", "cold", "batch", "resume", "out", "retries", "model", "vlm-url", "model-id", "limit", "timeout", "set"},
              ""},
             {"worker DIR",
              {"cold", "max-episodes", "worker", "assignment", "retries", "model", "vlm-url", "model-id", "timeout"},
              "what each job runs"},
             {"status NAME|DIR", {"out"}, ""},
             {"report NAME|DIR", {"out"}, ""}}}}};
}

// The skill workspace and the operator at the console.
std::vector<std::pair<std::string, Subcommand>> skill_and_operator_subcommands() {
  using O = Option;
  return {
      {"skills",
       {{O::Int("version", "N", "a version of the skill", 1, 1000000), O::Int("from", "N", "diff: the older version", 1, 1000000),
         O::Int("to", "N", "diff: the newer version", 1, 1000000), O::Text("reason", "TEXT", "disable: why (goes into the audit log)")},
        3,
        "ACTION WORKSPACE [NAME]",
        "a learned-skill workspace: versions, diffs, revert, disable, the audit log",
        [](const Parsed& o, const std::string&) { return sm::cli::cmd_skills(o.positional, o); },
        {{"list WORKSPACE", {}, ""},
         {"show WORKSPACE NAME", {"version"}, ""},
         {"diff WORKSPACE NAME", {"from", "to"}, "default: the last two versions"},
         {"revert WORKSPACE NAME", {"version"}, "--version is needed"},
         {"disable WORKSPACE NAME", {"reason"}, ""},
         {"audit WORKSPACE", {}, ""}}}},
      {"pki",
       {{O::Text("deployment", "FILE", "issue: the deployment whose processes get identities (one role per process)"),
         O::Int("days", "N", "validity of what is made", 1, 36500, 365, "days")},
        16,
        "ACTION DIR [ROLE...]",
        "DDS Security: a CA, identities and signed permissions per role, revocation",
        [](const Parsed& o, const std::string&) {
          return sm::security::pki_main(o.positional, o.get("deployment"), static_cast<int>(o.integer("days")));
        },
        {{"init DIR", {"days"}, "a CA, the governance and an empty revocation list"},
         {"issue DIR [ROLE...]",
          {"deployment", "days"},
          "identities and permissions: every process of --deployment and ground, operator, launcher; or the roles named"},
         {"revoke DIR ROLE", {}, "the role's identity into the revocation list"},
         {"list DIR", {}, "the identities issued and the serials revoked"}}}},
      {"operator",
       {{domain_option("DDS domain (else $SPACEMIND_DOMAIN_ID, else 0)"), O::Text("name", "WHO", "the operator's name in every command"),
         O::Int("id", "N", "approve/deny: the motion (default: the one waiting)", 0, 9.0e15), O::Text("reason", "TEXT", "deny, estop: why"),
         O::Flag("success", "verdict: the episode succeeded"), O::Text("failure", "REASON", "verdict: it failed, and why"),
         O::Number("distance", "M", "verdict: the distance measured", 0, 1e6, std::nullopt, "m"),
         O::Number("score", "S", "verdict: inspection score", 0, 100), O::Text("notes", "TEXT", "verdict: notes"),
         O::Text("episode", "ID", "verdict: the episode (default: the one waiting)"),
         O::Number("duration", "S", "script: stop after S seconds", 0, 1e7, 600, "s"),
         O::Flag("keep-going", "script: episode after episode until stopped (a campaign's operator)"),
         O::Flag("measure-from-truth", "script: measure the distance from the emulator's truth on the bus (rehearsal only)"),
         O::Text("band", "MIN,MAX", "script: success band, m (0.5,1.5)")},
        2,
        "ACTION [FILE]",
        "the operator in the loop: motion approvals, the e-stop, a verdict where no truth exists",
        [](const Parsed& o, const std::string&) { return sm::cli::cmd_operator(o.positional, o); },
        {{"pending", {}, "the motions waiting for approval"},
         {"approve", {"id", "name"}, ""},
         {"deny", {"id", "reason", "name"}, ""},
         {"estop", {"reason", "name"}, "stop all motion now"},
         {"reset", {"name"}, "release the e-stop"},
         {"verdict", {"success", "failure", "distance", "score", "notes", "episode", "name"}, ""},
         {"script FILE", {"duration", "keep-going", "measure-from-truth", "band", "name"}, "a scripted operator (rehearsals)"}}}}};
}

// What each subcommand takes; anything else is refused (with "did you mean").
const std::map<std::string, Subcommand>& subcommands() {
  static const std::map<std::string, Subcommand> s = [] {
    std::map<std::string, Subcommand> all;
    for (auto group : {deployment_subcommands, episode_subcommands, skill_and_operator_subcommands})
      for (auto& [name, sub] : group()) all.emplace(name, std::move(sub));
    return all;
  }();
  return s;
}

// The overview, from the table: one line per subcommand.
int overview(FILE* to) {
  std::fprintf(to, "usage: spacemind SUBCOMMAND [options]   (spacemind SUBCOMMAND --help, or spacemind help SUBCOMMAND: its options)\n");
  for (const auto& [name, sub] : subcommands()) {
    std::string left = "  " + name;
    left.resize(14, ' ');
    std::fprintf(to, "%s%s\n", left.c_str(), sub.summary.c_str());
  }
  std::fprintf(to, "exit codes: %s\n", sm::exit_code::legend());
  return to == stdout ? sm::exit_code::kOk : sm::exit_code::kUsage;
}

int sub_usage(const std::string& name, FILE* to) {
  const auto& sub = subcommands().at(name);
  std::string text = "spacemind " + name + ": " + sub.summary + "\n";
  if (sub.actions.empty()) {
    text += sm::cli::usage("spacemind " + name, sub.options, sub.positional_name);
  } else {
    for (const auto& a : sub.actions) {
      text += std::string(&a == &sub.actions.front() ? "usage: " : "       ") + "spacemind " + name + " " + a.words;
      for (const auto& o : a.options)
        for (const auto& opt : sub.options)
          if (opt.name == o) text += " [--" + o + (opt.value.empty() ? "" : " " + opt.value) + "]";
      text += a.note.empty() ? "\n" : "   (" + a.note + ")\n";
    }
    const std::string options = sm::cli::usage("spacemind " + name, sub.options, sub.positional_name);
    text += "options:\n" + options.substr(options.find('\n') + 1);
  }
  std::fputs(text.c_str(), to);
  return to == stdout ? sm::exit_code::kOk : sm::exit_code::kUsage;
}

}  // namespace

int sm::cli::usage_error(const std::string& subcommand, const std::string& why) {
  std::fprintf(stderr, "spacemind %s: %s\n", subcommand.c_str(), why.c_str());
  return subcommands().count(subcommand) ? sub_usage(subcommand, stderr) : overview(stderr);
}

int main(int argc, char** argv) {
  if (argc < 2) return overview(stderr);
  // Frames, PNGs and request bodies are MiB-sized and made per step: keep freed ones in the heap, so
  // each step does not pay fresh page faults (~10 ms per 3 MiB frame in a VM).
  sm::codec::keep_large_buffers_in_heap();
  const std::string sub = argv[1];
  if (sub == "--help" || sub == "help") {
    if (argc >= 3 && subcommands().count(argv[2])) return sub_usage(argv[2], stdout);
    return overview(stdout);
  }
  auto it = subcommands().find(sub);
  if (it == subcommands().end()) {
    std::vector<std::string> names;
    for (const auto& [n, _] : subcommands()) names.push_back(n);
    const std::string near = sm::cli::closest(sub, names);
    std::fprintf(stderr, "spacemind: unknown subcommand '%s'%s\n", sub.c_str(),
                 near.empty() ? "" : (" (did you mean '" + near + "'?)").c_str());
    return overview(stderr);
  }
  const Parsed parsed = sm::cli::parse(argc, argv, 2, it->second.options, it->second.positional);
  if (parsed.help) return sub_usage(sub, stdout);
  if (!parsed.error.empty()) return sm::cli::usage_error(sub, parsed.error);
  try {
    return it->second.run(parsed, self_exe());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spacemind %s: %s\n", sub.c_str(), e.what());
    return sm::exit_code::kFailed;
  }
}
