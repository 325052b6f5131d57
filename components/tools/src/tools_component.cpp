// tools.Tools: the one tool endpoint the agent and the MCP server talk to (sm/agent/tool). It lists
// the tools of its backends (perception, control, knowledge, ...) plus its own (terminate_navigation,
// execute_code), shows only those the active tool profile allows, refuses calls outside the profile
// with a reason, and forwards each call to the backend that declared the tool. Calls run on a few
// workers, so one that waits (a motion waits for its observation, a script runs to its limit) does
// not hold the others; past the queue's bound a call is answered "busy", not queued without end.
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>

#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/tools/builtin_tools.hpp"
#include "spacemind/tools/tool_service.hpp"

namespace sm::tools {

class ToolsComponent : public Component {
 public:
  explicit ToolsComponent(Context ctx) : Component(std::move(ctx), info()) {}
  ~ToolsComponent() override {
    if (workers_) workers_->stop();
    stop();
  }
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "tools.Tools",
        "Tool endpoint: profile filtering and routing of MCP tools/list and tools/call to the tool backends",
        {
            ParamSpec::String("tool_profile", "hybrid_nav", "active tool profile (config/tool_profiles.json)"),
            ParamSpec::String("backends", "perception,control,knowledge", "components serving tools, comma-separated").fixed(),
            ParamSpec::String("profiles_file", "", "tool profile file (empty: the shipped config/tool_profiles.json)").fixed(),
            ParamSpec::Double("call_timeout_s", 30.0, "s", "longest wait for a backend's answer").range(0.1, 600),
            ParamSpec::Int("workers", 4, "", "calls handled at once").range(1, 64).fixed(),
            ParamSpec::Int("max_queued_calls", 64, "", "calls waiting for a worker beyond which a call is answered busy")
                .range(1, 4096)
                .fixed(),
        },
        {
            PortSpec::serves<::sm::ToolRequest, ::sm::ToolReply>(
                topics::kToolService, "the one tool endpoint: MCP tools/list and tools/call, filtered by the profile"),
            PortSpec::calls<::sm::ToolRequest, ::sm::ToolReply>(std::string(topics::kToolService) + "/{backend}",
                                                                "each backend named in backends"),
        },
        {},
        {},
        {{"tool_calls", "", "tools/call requests"},
         {"calls_refused_by_profile", "", "calls outside the active profile"},
         {"calls_timed_out", "", "calls a backend did not answer in time"},
         {"calls_refused_busy", "", "calls refused with every worker busy and the queue full"}},
        {roles::kServesTools},
    };
    return i;
  }

 protected:
  void on_configure() override {
    add_terminate_navigation(local_);
    add_execute_code(local_);
    const std::string file =
        params().get_string("profiles_file").empty() ? default_tool_profiles_file() : params().get_string("profiles_file");
    profiles_ = ToolProfiles::load(file, {});
    if (!profiles_.find(params().get_string("tool_profile")))
      throw std::runtime_error("unknown tool profile '" + params().get_string("tool_profile") + "'");
    std::istringstream in(params().get_string("backends"));
    for (std::string b; std::getline(in, b, ',');)
      if (!b.empty()) backends_.emplace(b, client<::sm::ToolRequest, ::sm::ToolReply>(topics::tool_backend_service(b)));
    workers_ = std::make_unique<WorkerPool>(static_cast<unsigned>(params().get_int("workers")),
                                            static_cast<std::size_t>(params().get_int("max_queued_calls")));
    workers_->on_error([this](const std::string& what) { emit_event(::sm::Severity::SEVERITY_ERROR, "handler_failed", what); });
    server_ = serve<::sm::ToolRequest, ::sm::ToolReply>(topics::kToolService, [this](const ::sm::ToolRequest& req,
                                                                                     std::function<void(::sm::ToolReply)> reply) {
      // Calls wait for the world (a motion waits for its observation): off the executor thread,
      // on a worker; whatever a handler throws is an error reply, never a lost call.
      const bool queued = workers_->post([this, req, reply] {
        ::sm::ToolReply out;
        try {
          out = handle(req);
        } catch (const std::exception& e) { out = make_reply(rpc_error(-32603, std::string("internal error: ") + e.what()), true); }
        reply(out);
      });
      if (!queued) {
        count("calls_refused_busy");
        reply(make_reply(ToolResult::error("the tool endpoint is busy (every worker and the queue are full); try again").to_mcp(), false));
      }
    });
  }
  void on_param_changed(const std::string& name) override {
    if (name == "tool_profile" && !profiles_.find(params().get_string("tool_profile")))
      throw std::runtime_error("unknown tool profile (known: " + join(profiles_.names()) + ")");
  }

 private:
  static std::string join(const std::vector<std::string>& v) {
    std::string s;
    for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
    return s;
  }

  ::sm::ToolReply make_reply(const json& body, bool protocol_error) {
    ::sm::ToolReply r;
    r.responder(name());
    r.is_error(protocol_error);
    r.mcp_json(body.dump());
    return r;
  }
  json rpc_error(int code, const std::string& message) { return {{"error", {{"code", code}, {"message", message}}}}; }

  // Asks every backend for its tools (once; backends that did not answer are asked again next time).
  // Under discover_mu_ (workers call it concurrently).
  void discover() {
    for (auto& [backend, client] : backends_) {
      if (listed_.count(backend)) continue;
      if (!client->wait_for_service(bus::Millis(2000))) continue;
      ::sm::ToolRequest req;
      req.mcp_json(R"({"method":"tools/list"})");
      auto rep = client->call(req, bus::Millis(5000));
      if (!rep) continue;
      json list = json::parse(rep->mcp_json(), nullptr, false);
      if (list.is_discarded() || !list.contains("tools")) continue;
      for (const auto& t : list["tools"]) remote_[t["name"].get<std::string>()] = {backend, t};
      listed_.insert(backend);
    }
  }

  ::sm::ToolReply handle(const ::sm::ToolRequest& req) {
    json request = json::parse(req.mcp_json(), nullptr, false);
    if (request.is_discarded() || !request.is_object()) return make_reply(rpc_error(-32700, "mcp_json is not valid JSON"), true);
    if (request.contains("method") && !request["method"].is_string()) return make_reply(rpc_error(-32600, "method must be a string"), true);
    const std::string method = request.value("method", "");
    std::unique_lock<std::mutex> lock(discover_mu_);
    discover();
    const ToolProfile& profile = *profiles_.find(params().get_string("tool_profile"));
    if (method == "tools/list") {
      json tools = json::array();
      std::map<std::string, json> all;
      for (const auto& n : local_.names()) all[n] = local_.find(n)->to_mcp();
      for (const auto& [n, r] : remote_) all[n] = r.second;
      for (const auto& [n, t] : all)
        if (profile.allows(n)) tools.push_back(t);
      return make_reply(
          {{"tools", tools},
           {"_meta",
            {{"profile", profile.name}, {"passive_lidar_text", profile.passive_lidar_text}, {"code_guidance", profile.code_guidance}}}},
          false);
    }
    if (method != "tools/call") return make_reply(rpc_error(-32601, "method '" + method + "' not found"), true);
    const json params_ = request.value("params", json::object());
    if (!params_.is_object()) return make_reply(rpc_error(-32602, "params must be an object"), true);
    if (!params_.contains("name") || !params_["name"].is_string())
      return make_reply(rpc_error(-32602, "params.name must be a string"), true);
    if (params_.contains("arguments") && !params_["arguments"].is_object())
      return make_reply(rpc_error(-32602, "params.arguments must be an object"), true);
    const std::string tool = params_.value("name", "");
    const bool known = local_.find(tool) || remote_.count(tool);
    if (!known) return make_reply(rpc_error(-32602, "unknown tool '" + tool + "'"), true);
    count("tool_calls");
    if (!profile.allows(tool)) {
      count("calls_refused_by_profile");
      return make_reply(ToolResult::error(not_allowed_message(tool, profile)).to_mcp(), false);
    }
    const std::string backend = local_.find(tool) ? "" : remote_.at(tool).first;
    lock.unlock();  // the call itself runs alongside others
    if (backend.empty()) return make_reply(local_.call(tool, params_.value("arguments", json::object())).to_mcp(), false);
    ::sm::ToolRequest fwd;
    fwd.tool(tool);
    fwd.mcp_json(request.dump());
    auto timeout = bus::Millis(static_cast<long>(params().get_double("call_timeout_s") * 1000));
    auto rep = backends_.at(backend)->call(fwd, timeout);
    if (!rep) {
      count("calls_timed_out");
      return make_reply(ToolResult::error(tool + ": no answer from " + backend + " within the call timeout").to_mcp(), false);
    }
    return make_reply(json::parse(rep->mcp_json(), nullptr, false), rep->is_error());
  }

  ToolRegistry local_;
  ToolProfiles profiles_;
  std::map<std::string, std::unique_ptr<bus::Client<::sm::ToolRequest, ::sm::ToolReply>>> backends_;
  std::map<std::string, std::pair<std::string, json>> remote_;  // tool -> (backend, tools/list entry)
  std::set<std::string> listed_;
  std::mutex discover_mu_;  // remote_ and listed_
  std::unique_ptr<WorkerPool> workers_;
  std::unique_ptr<bus::Server<::sm::ToolRequest, ::sm::ToolReply>> server_;
};
SM_REGISTER_COMPONENT(ToolsComponent)

}  // namespace sm::tools
