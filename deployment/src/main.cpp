// spacemind: the one command-line entry point. Its subcommands are the table in subcommands():
// each declares its options once, and the usage, `spacemind help [SUBCOMMAND]`, `spacemind
// SUBCOMMAND --help` (exit 0) and the "did you mean" refusal are made from it.
#include <unistd.h>

#include <climits>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <vector>

#include "deployment.hpp"
#include "launcher.hpp"
#include "spacemind/exit_codes.hpp"
#include "spacemind/cli.hpp"
#include "spacemind/core/bus.hpp"
#include "spacemind/core/container.hpp"
#include "spacemind/core/docs.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/tools/mcp_server.hpp"
#include "prompt_cmd.hpp"
#include "run_cmd.hpp"
#include "campaign_cmd.hpp"
#include "skills_cmd.hpp"
#include "operator_cmd.hpp"
#include "spacemind/codec/buffers.hpp"

#include <csignal>

namespace {

int usage(FILE* to = stderr);

std::string self_exe() {
  char buf[PATH_MAX];
  ssize_t n = ::readlink("/proc/self/exe", buf, sizeof buf - 1);
  if (n <= 0) return "spacemind";
  buf[n] = '\0';
  return buf;
}

struct Args {
  std::vector<std::string> positional;
  std::multimap<std::string, std::string> opts;
  std::string get(const std::string& k, const std::string& def = "") const {
    auto it = opts.find(k);
    return it == opts.end() ? def : it->second;
  }
};

// What each subcommand takes; anything else is refused (with "did you mean").
struct Subcommand {
  std::vector<sm::cli::Option> options;
  std::size_t positional = 0;
  std::string positional_name;
  std::string summary;  // one line for `spacemind help`
};
const std::map<std::string, Subcommand>& subcommands() {
  using O = sm::cli::Option;
  static const std::map<std::string, Subcommand> s = {
      {"launch", {{O{"domain", "N", "DDS domain 0-232 (overrides the file's)"}, O{"transport", "loopback|tuned|FILE", "transport profile"},
                   O{"duration", "S", "stop cleanly after S seconds"}, O{"arg", "NAME=VALUE", "a deployment <arg>", true},
                   O{"status", "FILE", "keep a machine-readable status of every process and service in FILE (JSON, rewritten atomically)"}},
                  1, "FILE.xml", "start a deployment: its services and processes, supervised, until SIGINT/SIGTERM"}},
      {"validate", {{O{"arg", "NAME=VALUE", "a deployment <arg>", true}}, 1, "FILE.xml", "check a deployment file; each error names file:line and what to write instead"}},
      {"components", {{O{"markdown", "TYPE", "the tables a component README embeds"}}, 0, "", "the component types; --markdown TYPE: the tables its README embeds"}},
      {"command", {{O{"domain", "N", "DDS domain"}, O{"target", "NAME|*", "component"}, O{"name", "CMD", "command"},
                    O{"args", "JSON", "arguments"}, O{"timeout", "S", "longest wait for the acknowledgement"}}, 0, "", "send a command to a component (or *) and print its acknowledgement"}},
      {"container", {{O{"deployment", "FILE", "deployment file"}, O{"process", "NAME", "the process to host"}, O{"domain", "N", "DDS domain"},
                      O{"profile", "FILE", "Fast DDS profile"}, O{"participant-id", "N", "RTPS participant id"},
                      O{"var", "K=V", "a substitution variable", true}}, 0, "", "host one process of a deployment (the launcher runs this)"}},
      {"mcp", {{O{"domain", "N", "DDS domain"}, O{"http", "PORT", "serve Streamable HTTP instead of stdio"},
                O{"bind", "ADDRESS", "HTTP bind address (127.0.0.1; any other needs --token)"}, O{"token", "T", "bearer token"},
                O{"timeout", "S", "longest wait for a tool"}, O{"max-sessions", "N", "HTTP sessions kept at once (64)"},
                O{"session-idle-s", "S", "an HTTP session unused this long expires (1800)"}}, 0, "", "the tools over MCP for an external host: stdio, or Streamable HTTP"}},
      {"prompt", {{O{"task", "T", "manifest task"}, O{"mode", "M", "standard, react or prospective"}, O{"role", "R", "main, planner or selector"},
                   O{"tool-profile", "P", "tool profile"}, O{"skills", "TASK,HELPER...", "skills instead of the declared ones"},
                   O{"satellite", "S", "target"}, O{"domain", "N", "private DDS domain for the tool layer"},
                   O{"skills-dirs", "DIRS", "skill roots"}, O{"manifest", "FILE", "manifest"}}, 0, "", "exactly what the model will see for a task and mode"}},
      {"run", {{O{"task", "T", "manifest task"}, O{"satellite", "S", "target"}, O{"mode", "M", "standard, react or prospective"},
                O{"condition", "C", "C1, C2 or C3"}, O{"stress", "E1,...", "stress presets"}, O{"anomaly", "NAME", "an anomaly variant of the target"},
                O{"tool-profile", "P", "tool profile"}, O{"model", "ALIAS", "model alias in config/models.json"},
                O{"vlm-url", "URL", "an OpenAI-compatible endpoint"}, O{"model-id", "NAME", "the model name that endpoint serves"},
                O{"out", "DIR", "episode folder"}, O{"episode-id", "ID", "episode name"}, O{"max-steps", "N", "step limit"},
                O{"max-wall-s", "S", "wall-clock limit of the episode (ends as wall_time_exceeded)"},
                O{"delta-v-budget", "B", "delta-v budget"}, O{"set", "ARG=VALUE", "any <arg> of the deployment", true},
                O{"domain", "N", "DDS domain"}, O{"timeout", "S", "longest wait for the verdict"}, O{"deployment", "FILE", "another deployment"},
                O{"console", "", "also start the ground console (sm-ground) with its recorder; prints its URL"},
                O{"console-port", "P", "the console's port (0: any free one)"}}, 0, "", "fly one closed-loop episode and print its steps and the referee's outcome"}},
      {"campaign", {{O{"jobs", "N", "episodes at once (1)"}, O{"executor", "local|slurm", "where episodes run: this machine, or a Slurm job array"},
                     O{"cold", "", "a deployment per episode (default: warm, one deployment per job runs episode after episode)"},
                     O{"batch", "N", "slurm: episodes per array task (default: the pending ones over --jobs; 1 with --cold)"},
                     O{"max-episodes", "N", "worker: stop after N episodes"}, O{"worker", "ID", "worker: its name in logs and timings"},
                     O{"resume", "", "continue a campaign's database: finished episodes are kept, the rest run"},
                     O{"out", "DIR", "campaign folder (runs/campaigns/NAME): results.sqlite, episodes/, report/"},
                     O{"retries", "N", "infrastructure failures retried per episode (2)"}, O{"model", "ALIAS", "model alias"},
                     O{"vlm-url", "URL", "an OpenAI-compatible endpoint every episode shares"}, O{"model-id", "NAME", "the model that endpoint serves"},
                     O{"limit", "N", "start at most N episodes this time"}, O{"timeout", "S", "each episode's longest wait for its verdict"}},
                    2, "list | run NAME|FILE | status NAME|DIR | report NAME|DIR | worker DIR", "the paper's experiments: run a campaign into SQLite, its status and its report"}},
      {"skills", {{O{"version", "N", "a version of the skill"}, O{"from", "N", "diff: the older version"}, O{"to", "N", "diff: the newer version"},
                   O{"reason", "TEXT", "disable: why (goes into the audit log)"}},
                  3, "list|show|diff|revert|disable|audit WORKSPACE [NAME]", "a learned-skill workspace: versions, diffs, revert, disable, the audit log"}},
      {"operator", {{O{"domain", "N", "DDS domain (SPACEMIND_DOMAIN_ID)"}, O{"name", "WHO", "the operator's name in every command"},
                     O{"id", "N", "approve/deny: the motion (default: the one waiting)"}, O{"reason", "TEXT", "deny, estop: why"},
                     O{"success", "", "verdict: the episode succeeded"}, O{"failure", "REASON", "verdict: it failed, and why"},
                     O{"distance", "M", "verdict: the distance measured, m"}, O{"score", "S", "verdict: inspection score 0-100"},
                     O{"notes", "TEXT", "verdict: notes"}, O{"episode", "ID", "verdict: the episode (default: the one waiting)"},
                     O{"duration", "S", "script: stop after S seconds (600)"},
                     O{"keep-going", "", "script: episode after episode until stopped (a campaign's operator)"},
                     O{"measure-from-truth", "", "script: measure the distance from the emulator's truth on the bus (rehearsal only)"},
                     O{"band", "MIN,MAX", "script: success band, m (0.5,1.5)"}},
                    2, "pending|approve|deny|estop|reset|verdict|script [FILE]", "the operator in the loop: motion approvals, the e-stop, a verdict where no truth exists"}},
  };
  return s;
}

// The overview, from the table: one line per subcommand.
int usage(FILE* to) {
  std::fprintf(to, "usage: spacemind SUBCOMMAND [options]   (spacemind SUBCOMMAND --help, or spacemind help SUBCOMMAND: its options)\n");
  for (const auto& [name, sub] : subcommands()) {
    std::string left = "  " + name;
    left.resize(14, ' ');
    std::fprintf(to, "%s%s\n", left.c_str(), sub.summary.c_str());
  }
  return to == stdout ? sm::exit_code::kOk : sm::exit_code::kUsage;
}

int sub_usage(const std::string& name, FILE* to) {
  const auto& sub = subcommands().at(name);
  std::fprintf(to, "spacemind %s: %s\n%s", name.c_str(), sub.summary.c_str(), sm::cli::usage("spacemind " + name, sub.options, sub.positional_name).c_str());
  return to == stdout ? sm::exit_code::kOk : sm::exit_code::kUsage;
}

bool to_int(const std::string& s, int* out) {
  try {
    std::size_t used = 0;
    *out = std::stoi(s, &used);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

// --arg NAME=VALUE, each.
bool deployment_args(const Args& a, std::map<std::string, std::string>* out) {
  auto range = a.opts.equal_range("arg");
  for (auto it = range.first; it != range.second; ++it) {
    auto eq = it->second.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "--arg needs NAME=VALUE, got '%s'\n", it->second.c_str());
      return false;
    }
    (*out)[it->second.substr(0, eq)] = it->second.substr(eq + 1);
  }
  return true;
}

int cmd_launch(const Args& a) {
  if (a.positional.size() != 1) return usage();
  sm::LaunchOptions o;
  o.deployment_file = a.positional[0];
  o.self_exe = self_exe();
  if (a.opts.count("domain")) {
    int d;
    if (!to_int(a.get("domain"), &d) || d < 0 || d > 232) {
      std::fprintf(stderr, "--domain must be an integer from 0 to 232\n");
      return sm::exit_code::kUsage;
    }
    o.domain_override = d;
  }
  if (a.opts.count("transport")) o.transport_override = a.get("transport");
  if (a.opts.count("duration")) o.duration_s = std::atof(a.get("duration").c_str());
  o.status_file = a.get("status");
  if (!deployment_args(a, &o.args)) return sm::exit_code::kUsage;
  return sm::launch(o);
}

int cmd_validate(const Args& a) {
  if (a.positional.size() != 1) return usage();
  std::map<std::string, std::string> args;
  if (!deployment_args(a, &args)) return sm::exit_code::kUsage;
  auto r = sm::load_deployment(a.positional[0], sm::Registry::instance(), args);
  if (!r.ok()) {
    std::fputs(r.report().c_str(), stderr);
    return 2;
  }
  std::printf("%s: valid (%zu process(es), %zu service(s))\n", a.positional[0].c_str(), r.deployment->processes.size(),
              r.deployment->services.size());
  return 0;
}

int cmd_components(const Args& a) {
  if (a.opts.count("markdown")) {
    const auto* e = sm::Registry::instance().find(a.get("markdown"));
    if (!e) {
      std::string known;
      for (const auto& t : sm::Registry::instance().types()) known += " " + t;
      std::fprintf(stderr, "spacemind components: no component type '%s' (types:%s)\n", a.get("markdown").c_str(), known.c_str());
      return 2;
    }
    std::fputs(sm::component_markdown(e->info).c_str(), stdout);
    return 0;
  }
  for (const auto& t : sm::Registry::instance().types()) {
    const auto* e = sm::Registry::instance().find(t);
    std::printf("%s\n    %s\n", t.c_str(), e->info.description.c_str());
    for (const auto& p : e->info.params) {
      std::printf("    param %-20s %-6s %-8s default %-10s %s\n", p.name.c_str(), sm::to_string(p.type),
                  p.unit.empty() ? "-" : p.unit.c_str(), p.default_text ? p.default_text->c_str() : "(required)",
                  p.description.c_str());
    }
  }
  return 0;
}

int cmd_command(const Args& a) {
  int domain = 0;
  if (!to_int(a.get("domain", "0"), &domain)) return usage();
  std::string target = a.get("target"), name = a.get("name");
  if (target.empty() || name.empty()) return usage();
  double timeout_s = std::atof(a.get("timeout", "5").c_str());
  sm::bus::Participant p({domain, "spacemind-command", ""});
  sm::bus::Client<sm::Command, sm::CommandAck> client(p, sm::topics::kCommandService);
  auto timeout = sm::bus::Millis(static_cast<long>(timeout_s * 1000));
  if (!client.wait_for_service(timeout)) {
    const auto [req, rep] = client.matched();
    std::fprintf(stderr, "no component answers commands on domain %d (within %.1f s: %zu server(s) matched the request writer, %zu the reply reader)\n",
                 domain, timeout_s, req, rep);
    return 1;
  }
  sm::Command c;
  c.target(target);
  c.name(name);
  c.args_json(a.get("args", "{}"));
  auto ack = client.call(c, timeout);
  if (!ack) {
    std::fprintf(stderr, "no acknowledgement from %s within %.1f s\n", target.c_str(), timeout_s);
    return 1;
  }
  std::printf("%s %s: %s\n", ack->responder().c_str(), ack->accepted() ? "ACCEPTED" : "REJECTED", ack->message().c_str());
  return ack->accepted() ? 0 : 1;
}

// An MCP server for external hosts, in front of the deployment's tools endpoint (tools.Tools).
volatile std::sig_atomic_t g_mcp_stop = 0;
int cmd_mcp(const Args& a) {
  int domain = 0;
  if (!to_int(a.get("domain", std::getenv("SPACEMIND_DOMAIN_ID") ? std::getenv("SPACEMIND_DOMAIN_ID") : "0"), &domain)) return usage();
  const double timeout_s = std::atof(a.get("timeout", "60").c_str());
  sm::tools::HttpOptions o;
  if (a.opts.count("http")) {  // refused before anything starts
    if (!to_int(a.get("http"), &o.port)) return usage();
    o.bind = a.get("bind", "127.0.0.1");
    o.bearer_token = a.get("token", std::getenv("SPACEMIND_MCP_TOKEN") ? std::getenv("SPACEMIND_MCP_TOKEN") : "");
    if (!to_int(a.get("max-sessions", "64"), &o.max_sessions)) return usage();
    o.session_idle_s = std::atof(a.get("session-idle-s", "1800").c_str());
    if (const std::string why = sm::tools::check_http_options(o); !why.empty()) {
      std::fprintf(stderr, "spacemind mcp: %s\n", why.c_str());
      return sm::exit_code::kUsage;
    }
  }
  sm::bus::Participant p({domain, "mcp-server", ""});
  sm::bus::Client<sm::ToolRequest, sm::ToolReply> client(p, sm::topics::kToolService);
  auto endpoint = [&](const nlohmann::json& request, bool* protocol_error) -> nlohmann::json {
    *protocol_error = false;
    if (!client.wait_for_service(sm::bus::Millis(5000))) {
      *protocol_error = true;
      return {{"error", {{"code", -32603}, {"message", "no tools endpoint (tools.Tools) on domain " + std::to_string(domain)}}}};
    }
    sm::ToolRequest req;
    const auto& params = request.contains("params") ? request["params"] : nlohmann::json();
    if (params.is_object() && params.contains("name") && params["name"].is_string()) req.tool(params["name"].get<std::string>());
    req.mcp_json(request.dump());
    auto rep = client.call(req, sm::bus::Millis(static_cast<long>(timeout_s * 1000)));
    if (!rep) {
      *protocol_error = true;
      return {{"error", {{"code", -32603}, {"message", "the tools endpoint did not answer in time"}}}};
    }
    nlohmann::json body = nlohmann::json::parse(rep->mcp_json(), nullptr, false);
    *protocol_error = rep->is_error();
    return body;
  };
  if (!a.opts.count("http")) return sm::tools::serve_stdio(endpoint);
  std::signal(SIGINT, [](int) { g_mcp_stop = 1; });
  std::signal(SIGTERM, [](int) { g_mcp_stop = 1; });
  return sm::tools::serve_http(endpoint, o, [] { return g_mcp_stop != 0; });
}

int cmd_container(const Args& a) {
  std::string file = a.get("deployment"), process = a.get("process");
  if (file.empty() || process.empty()) return usage();
  auto r = sm::load_deployment(file, sm::Registry::instance());
  if (!r.ok()) {
    std::fputs(r.report().c_str(), stderr);
    return 2;
  }
  const auto* p = r.deployment->process(process);
  if (!p) {
    std::fprintf(stderr, "%s: no process named '%s'\n", file.c_str(), process.c_str());
    return 2;
  }
  sm::ContainerOptions o;
  o.process = process;
  o.domain_id = r.deployment->domain_id;
  if (a.opts.count("domain") && !to_int(a.get("domain"), &o.domain_id)) return usage();
  o.profile_file = a.get("profile");
  if (a.opts.count("participant-id") && !to_int(a.get("participant-id"), &o.participant_id)) return usage();
  std::map<std::string, std::string> vars = sm::service_vars(*r.deployment, {});
  auto range = a.opts.equal_range("var");
  for (auto it = range.first; it != range.second; ++it) {
    auto eq = it->second.find('=');
    if (eq != std::string::npos) vars[it->second.substr(0, eq)] = it->second.substr(eq + 1);
  }
  for (const auto& proc : r.deployment->processes)
    for (const auto& c : proc.components) o.deployment_components.push_back(c.name);
  for (const auto& c : p->components) {
    sm::HostedComponent hc{c.name, c.type, {}};
    for (const auto& [k, v] : c.params) {
      std::string unknown;
      auto t = sm::substitute(v, vars, &unknown);
      if (!t) {
        std::fprintf(stderr, "%s: unknown variable '%s'\n", c.name.c_str(), unknown.c_str());
        return 2;
      }
      hc.params[k] = *t;
    }
    o.components.push_back(std::move(hc));
  }
  return sm::run_container(o);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  // Frames, PNGs and request bodies are MiB-sized and made per step: keep freed ones in the heap, so
  // each step does not pay fresh page faults (~10 ms per 3 MiB frame in a VM).
  sm::codec::keep_large_buffers_in_heap();
  std::string sub = argv[1];
  if (sub == "--help" || sub == "help") {
    if (argc >= 3 && subcommands().count(argv[2])) return sub_usage(argv[2], stdout);
    return usage(stdout);
  }
  auto it = subcommands().find(sub);
  if (it == subcommands().end()) {
    std::vector<std::string> names;
    for (const auto& [n, _] : subcommands()) names.push_back(n);
    const std::string near = sm::cli::closest(sub, names);
    std::fprintf(stderr, "spacemind: unknown subcommand '%s'%s\n", sub.c_str(), near.empty() ? "" : (" (did you mean '" + near + "'?)").c_str());
    return usage();
  }
  auto parsed = sm::cli::parse(argc, argv, 2, it->second.options, it->second.positional);
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "spacemind %s: %s\n", sub.c_str(), parsed.error.c_str());
    return sub_usage(sub, stderr);
  }
  if (parsed.help) return sub_usage(sub, stdout);
  Args a{parsed.positional, parsed.options};
  try {
    if (sub == "launch") return cmd_launch(a);
    if (sub == "validate") return cmd_validate(a);
    if (sub == "components") return cmd_components(a);
    if (sub == "command") return cmd_command(a);
    if (sub == "container") return cmd_container(a);
    if (sub == "mcp") return cmd_mcp(a);
    if (sub == "prompt") return sm::cli::cmd_prompt(a.opts);
    if (sub == "run") return sm::cli::cmd_run(a.opts, self_exe());
    if (sub == "campaign") return sm::cli::cmd_campaign(a.positional, a.opts, self_exe());
    if (sub == "skills") return sm::cli::cmd_skills(a.positional, a.opts);
    if (sub == "operator") return sm::cli::cmd_operator(a.positional, a.opts);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "spacemind %s: %s\n", sub.c_str(), e.what());
    return 1;
  }
  return usage();
}
