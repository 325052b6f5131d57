// One decision step, as plain logic: the three reasoning modes over a model client and a tool
// executor. No DDS, no simulator: the agent component supplies the observation and executes the
// tools on the bus; tests supply a scripted model over HTTP and a recording executor.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/agent/prompt.hpp"
#include "spacemind/vlm/client.hpp"

namespace sm::agent {

using nlohmann::json;

struct ToolOutcome {
  bool ok = false;  // false: refused, failed or not executed
  std::string text;
  json structured;
  std::vector<vlm::Image> images;  // derived views (segmentation, crop, zoom)
};
// MCP CallToolResult -> ToolOutcome (image content decoded).
ToolOutcome outcome_from_mcp(const json& result);

using ToolExecutor = std::function<ToolOutcome(const std::string& tool, const json& arguments)>;

bool is_motion(const std::string& tool);      // set_position, set_attitude
bool is_terminate(const std::string& tool);   // terminate_navigation
bool returns_image(const std::string& tool);  // part_segmentation, image_crop, image_zoom
inline bool is_sensing(const std::string& t) { return !t.empty() && !is_motion(t) && !is_terminate(t); }

struct ModePrompts {
  EpisodePrompt main, planner, selector;
};

struct StepInput {
  unsigned step = 1;
  std::string mode = "standard";  // standard | react | prospective
  std::string task_text;
  std::string memory;
  vlm::Image image;
  const ModePrompts* prompts = nullptr;
  bool sensing_blocked = false;  // the consecutive-sensing limit is reached: sensing calls are refused
  json metadata = json::object();

  // A model call of this step: its type and system prompt, the memory (when there is one) as the
  // first text, then `text`, the step's image and metadata.
  vlm::ChatRequest request(const std::string& call_type, const std::string& system, std::string text) const {
    vlm::ChatRequest r;
    r.call_type = call_type;
    r.system = system;
    if (!memory.empty()) r.text.push_back(memory);
    r.text.push_back(std::move(text));
    r.images = {image};
    r.metadata = metadata;
    return r;
  }
};

struct Executed {
  std::string tool;
  json arguments;
  ToolOutcome outcome;
};

struct StepResult {
  std::optional<Executed> action;  // the step's last executed call (the motion or termination when there is one)
  std::vector<Executed> calls;     // every executed call, in order
  std::vector<std::string> refusals;
  std::string analysis;     // the model's text
  std::string hold_reason;  // set when nothing was executed
  bool model_failed = false;
  int model_calls = 0;
  double model_latency_s = 0;
  double tool_s = 0;         // wall time in tool executions
  double client_prep_s = 0;  // wall time in the model client outside its HTTP round trips
  unsigned prompt_tokens = 0, completion_tokens = 0;
  std::size_t prompt_bytes = 0;  // text bytes sent (system + user), images excluded
};

// JSON schemas of the text-JSON calls (also the stand-in's call-type markers).
json plan_schema();
json selection_schema();
json direct_selection_schema();
json report_schema();

class StepRunner {
 public:
  StepRunner(vlm::Model& model, ToolExecutor exec, int react_rounds = 3)
      : client_(model), exec_(std::move(exec)), react_rounds_(react_rounds) {}
  StepResult run(const StepInput& in);

 private:
  StepResult standard(const StepInput& in);
  StepResult react(const StepInput& in);
  StepResult prospective(const StepInput& in);
  vlm::ChatResponse call(StepResult& r, const vlm::ChatRequest& req, bool with_tools);
  // Executes one call unless it is refused (sensing limit). Returns false when refused.
  bool execute(StepResult& r, const StepInput& in, const std::string& tool, const json& args);

  vlm::Model& client_;
  ToolExecutor exec_;
  int react_rounds_;
};

}  // namespace sm::agent
