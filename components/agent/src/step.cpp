#include "step.hpp"

#include <algorithm>
#include <chrono>

#include "spacemind/codec/base64.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::agent {

namespace {

std::string collapse(const std::string& s, std::size_t n) {
  std::string out;
  for (char c : s) {
    char d = (c == '\n' || c == '\r' || c == '\t') ? ' ' : c;
    if (!(d == ' ' && !out.empty() && out.back() == ' ')) out += d;
  }
  if (out.size() > n) out = out.substr(0, n - 3) + "...";
  return out;
}

const char* followup_prefix(const std::string& tool) {
  if (tool == "part_segmentation") return "Original image plus segmentation image.";
  if (tool == "image_crop") return "Original image plus cropped local view.";
  return "Original image plus zoomed local view.";
}

std::string thought_of(const std::string& text) {
  auto p = text.find("Thought:");
  if (p == std::string::npos) return collapse(text, 400);
  std::string t = text.substr(p + 8);
  while (!t.empty() && (t.front() == ' ' || t.front() == '\n')) t.erase(t.begin());
  for (const char* cut : {"\nNext step I will", "\nObservation:", "\nAction:", "\nTool:", "<tool_call>"}) {
    auto c = t.find(cut);
    if (c != std::string::npos) t = t.substr(0, c);
  }
  return collapse(t, 400);
}

const vlm::ToolCall* first_usable(const vlm::ChatResponse& r) {
  for (const auto& c : r.tool_calls)
    if (c.problem.empty()) return &c;
  return nullptr;
}

std::vector<std::string> tool_names(const json& tools) {
  std::vector<std::string> out;
  for (const auto& t : tools)
    if (t.contains("function")) out.push_back(t["function"].value("name", ""));
  return out;
}

}  // namespace

ToolOutcome outcome_from_mcp(const json& result) {
  ToolOutcome o;
  if (!result.is_object()) {
    o.text = "the tool layer returned no result";
    return o;
  }
  if (result.contains("error")) {
    o.text = result["error"].is_object() ? result["error"].value("message", "tool error") : result["error"].dump();
    return o;
  }
  o.ok = !result.value("isError", false);
  for (const auto& c : result.value("content", json::array())) {
    if (!c.is_object()) continue;
    const std::string type = c.value("type", "");
    if (type == "text") o.text += (o.text.empty() ? "" : "\n") + c.value("text", "");
    if (type == "image" && c.contains("data") && c["data"].is_string()) {
      std::string err;
      auto bytes = codec::base64_decode_string(c["data"].get_ref<const std::string&>(), &err);
      if (bytes)
        o.images.push_back({std::move(*bytes), c.value("mimeType", "")});
      else
        o.text += (o.text.empty() ? "" : "\n") + std::string("(an image the tool returned is unreadable: ") + err + ")";
    }
  }
  if (result.contains("structuredContent")) o.structured = result["structuredContent"];
  return o;
}

bool is_motion(const std::string& t) { return t == "set_position" || t == "set_attitude"; }
bool is_terminate(const std::string& t) { return t == "terminate_navigation"; }
bool returns_image(const std::string& t) { return t == "part_segmentation" || t == "image_crop" || t == "image_zoom"; }

json plan_schema() {
  json cand = {{"type", "object"},
               {"properties",
                {{"action", {{"type", "string"}}},
                 {"args", {{"type", "object"}}},
                 {"predicted_outcome", {{"type", "string"}}},
                 {"risk", {{"type", "string"}, {"enum", {"low", "medium", "high"}}}},
                 {"score", {{"type", "number"}}}}},
               {"required", {"action", "args", "predicted_outcome", "risk"}}};
  return {{"type", "object"},
          {"properties",
           {{"candidates", {{"type", "array"}, {"items", cand}, {"minItems", 3}, {"maxItems", 3}}}, {"reasoning", {{"type", "string"}}}}},
          {"required", {"candidates", "reasoning"}}};
}
json selection_schema() {
  return {{"type", "object"},
          {"properties", {{"selected", {{"type", "integer"}, {"minimum", 0}, {"maximum", 2}}}, {"reasoning", {{"type", "string"}}}}},
          {"required", {"selected", "reasoning"}}};
}
json direct_selection_schema() {
  return {{"type", "object"},
          {"properties", {{"action", {{"type", "string"}}}, {"args", {{"type", "object"}}}, {"reasoning", {{"type", "string"}}}}},
          {"required", {"action", "args", "reasoning"}}};
}
json report_schema() {
  json s = {{"type", "string"}};
  return {{"type", "object"},
          {"properties", {{"type", s}, {"components", s}, {"appearance", s}, {"function", s}, {"status", s}}},
          {"required", {"type", "components", "appearance", "function", "status"}}};
}

vlm::ChatResponse StepRunner::call(StepResult& r, const vlm::ChatRequest& given, bool with_tools) {
  // Memory, tool results and knowledge reach the user text: none of it may forge a skill block or a
  // chat-template role token (skills::neutralise_prompt_markers). Copied only when something changes.
  std::optional<vlm::ChatRequest> escaped;
  for (std::size_t i = 0; i < given.text.size(); ++i) {
    std::string t = skills::neutralise_prompt_markers(given.text[i]);
    if (t == given.text[i]) continue;
    if (!escaped) escaped = given;
    escaped->text[i] = std::move(t);
  }
  const vlm::ChatRequest& req = escaped ? *escaped : given;
  r.prompt_bytes += req.system.size();
  for (const auto& t : req.text) r.prompt_bytes += t.size();
  const auto t0 = std::chrono::steady_clock::now();
  vlm::ChatResponse resp = with_tools ? client_.decide(req) : client_.chat(req);
  r.client_prep_s += std::max(0.0, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() - resp.latency_s);
  r.model_calls += 1 + (resp.repaired ? 1 : 0);
  r.model_latency_s += resp.latency_s;
  r.prompt_tokens += resp.prompt_tokens;
  r.completion_tokens += resp.completion_tokens;
  if (!resp.ok) {
    r.model_failed = true;
    r.hold_reason = "model call failed: " + resp.error;
  }
  return resp;
}

bool StepRunner::execute(StepResult& r, const StepInput& in, const std::string& tool, const json& args) {
  if (in.sensing_blocked && is_sensing(tool)) {
    r.refusals.push_back(tool + ": refused, the consecutive sensing limit is reached; move or terminate");
    return false;
  }
  const auto t0 = std::chrono::steady_clock::now();
  Executed e{tool, args, exec_(tool, args)};
  r.tool_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.calls.push_back(e);
  r.action = std::move(e);
  return true;
}

StepResult StepRunner::run(const StepInput& in) {
  StepResult r;
  if (in.mode == "react")
    r = react(in);
  else if (in.mode == "prospective")
    r = prospective(in);
  else
    r = standard(in);
  if (!r.action && r.hold_reason.empty()) r.hold_reason = r.refusals.empty() ? "the model chose no usable action" : r.refusals.back();
  return r;
}

StepResult StepRunner::standard(const StepInput& in) {
  StepResult r;
  vlm::ChatRequest req = in.request("decision", in.prompts->main.system, in.task_text);
  req.tools = in.prompts->main.tools;
  vlm::ChatResponse resp = call(r, req, true);
  if (!resp.ok) return r;
  r.analysis = resp.content;
  const vlm::ToolCall* c = first_usable(resp);
  if (!c) return r;
  if (!execute(r, in, c->name, c->arguments)) return r;
  // perception-then-motion: the same step sees the derived view and decides with both images
  if (returns_image(c->name) && r.action->outcome.ok && !r.action->outcome.images.empty()) {
    vlm::ChatRequest follow = req;
    follow.call_type = "decision_followup";
    follow.text.clear();
    if (!in.memory.empty()) follow.text.push_back(in.memory);
    follow.text.push_back(std::string(followup_prefix(c->name)) + " Task: " + in.task_text + "\n" + c->name +
                          " said: " + collapse(r.action->outcome.text, 500) + "\nDecide next action.");
    follow.images = {in.image, r.action->outcome.images.front()};
    vlm::ChatResponse second = call(r, follow, true);
    if (!second.ok) {
      r.model_failed = false;  // the perception call stands as this step's action
      r.hold_reason.clear();
      return r;
    }
    r.analysis += "\nVisual follow-up (" + c->name + "): " + second.content;
    if (const vlm::ToolCall* c2 = first_usable(second)) execute(r, in, c2->name, c2->arguments);
  }
  return r;
}

StepResult StepRunner::react(const StepInput& in) {
  StepResult r;
  std::vector<std::string> context;
  std::optional<vlm::Image> derived;
  std::string derived_tool;
  for (int round = 1; round <= react_rounds_; ++round) {
    std::string text = in.task_text;
    if (round > 1) {
      text += "\n\nReAct context from previous rounds:\n";
      for (const auto& l : context) text += l + "\n";
      text += "Choose the single best next action.";
    }
    if (derived) text = std::string(followup_prefix(derived_tool)) + " " + text;
    vlm::ChatRequest req = in.request("react", in.prompts->main.system, text);
    if (derived) req.images.push_back(*derived);
    req.tools = in.prompts->main.tools;
    req.metadata["react_round"] = round;
    vlm::ChatResponse resp = call(r, req, true);
    if (!resp.ok) {
      if (r.action) r.model_failed = false, r.hold_reason.clear();  // keep what earlier rounds did
      break;
    }
    r.analysis += (r.analysis.empty() ? "" : "\n\n") + std::string("Round ") + std::to_string(round) + ": " + resp.content;
    context.push_back("Thought " + std::to_string(round) + ": " + thought_of(resp.content));
    const vlm::ToolCall* c = first_usable(resp);
    if (!c) break;
    if (!execute(r, in, c->name, c->arguments)) {
      context.push_back("Observation " + std::to_string(round) + ": " + r.refusals.back());
      continue;
    }
    const ToolOutcome& o = r.action->outcome;
    std::string obs = returns_image(c->name) && !o.images.empty() ? "produced a derived local image view" : collapse(o.text, 500);
    context.push_back("Observation " + std::to_string(round) + ": " + c->name + ": " + obs);
    if (is_motion(c->name) || is_terminate(c->name)) break;
    derived.reset();
    if (returns_image(c->name) && !o.images.empty()) derived = o.images.front(), derived_tool = c->name;
  }
  return r;
}

// The prospective plan's three candidates, or why the plan is not usable.
static std::optional<json> plan_candidates(const std::string& content, std::string* problem) {
  auto j = vlm::extract_json_object(content);
  if (!j) return *problem = "the plan is not JSON", std::nullopt;
  if (!j->contains("candidates") || !(*j)["candidates"].is_array()) return *problem = "the plan has no candidates list", std::nullopt;
  if ((*j)["candidates"].size() != 3)
    return *problem = "the plan has " + std::to_string((*j)["candidates"].size()) + " candidates, not 3", std::nullopt;
  for (const auto& c : (*j)["candidates"])
    if (!c.is_object() || !c.contains("action") || !c["action"].is_string() || !c.contains("predicted_outcome") || !c.contains("risk") ||
        !c["risk"].is_string())
      return *problem = "a candidate lacks action, predicted_outcome or risk", std::nullopt;
  return (*j)["candidates"];
}

StepResult StepRunner::prospective(const StepInput& in) {
  StepResult r;
  const json& tools = in.prompts->main.tools;  // what the actions may be: the visible tools
  std::string names;
  for (const auto& n : tool_names(tools)) names += (names.empty() ? "" : ", ") + n;
  std::string state = "No LiDAR summary available.";
  auto lp = in.task_text.find("[Sensor] LiDAR:");
  if (lp != std::string::npos) state = in.task_text.substr(lp);
  auto validate = [&](const std::string& action, const json& args, std::string* why) -> std::optional<vlm::ToolCall> {
    vlm::ToolCall c;
    c.name = action;
    c.raw_arguments = args.is_object() ? args.dump() : "{}";
    vlm::check_tool_call(c, tools);
    if (!c.problem.empty()) {
      *why = c.problem;
      return std::nullopt;
    }
    return c;
  };

  vlm::ChatRequest plan = in.request("plan", in.prompts->planner.system,
                                     "Task: " + in.task_text + "\n\nCurrent state:\n" + state + "\n\nAvailable tool actions: " + names +
                                         "\n\nPropose exactly three candidate actions (action = a tool name, args = its arguments), "
                                         "predict the outcome of each and rate its risk (low, medium, high). Output JSON only.");
  plan.schema_name = "prospective_plan";
  plan.response_schema = plan_schema();
  vlm::ChatResponse p = call(r, plan, false);
  std::optional<json> candidates;
  std::string plan_problem;
  if (p.ok) {
    candidates = plan_candidates(p.content, &plan_problem);
    auto pj = vlm::extract_json_object(p.content);
    r.analysis =
        "Plan: " + (pj && pj->contains("reasoning") && (*pj)["reasoning"].is_string() ? collapse((*pj)["reasoning"].get<std::string>(), 600)
                                                                                      : collapse(p.content, 600));
  } else {
    plan_problem = p.error;
  }
  r.model_failed = false;  // a failed plan degrades to a direct selection
  r.hold_reason.clear();

  vlm::ChatRequest sel;
  sel.system = in.prompts->selector.system;
  if (!in.memory.empty()) sel.text.push_back(in.memory);
  sel.images = {in.image};
  sel.metadata = in.metadata;
  std::string action;
  json args = json::object();
  std::string reasoning;
  if (candidates) {
    sel.call_type = "select";
    sel.text.push_back("Task: " + in.task_text + "\n\nCurrent state:\n" + state + "\n\nCandidates:\n" +
                       json({{"candidates", *candidates}}).dump(2) +
                       "\n\nEvaluate each candidate's predicted outcome and risk against the image and the task, and select the "
                       "best one. Output JSON only: {\"selected\": <index 0-2>, \"reasoning\": \"...\"}.");
    sel.schema_name = "prospective_selection";
    sel.response_schema = selection_schema();
    vlm::ChatResponse s = call(r, sel, false);
    if (!s.ok) return r;  // model failure: hold
    auto j = vlm::extract_json_object(s.content);
    if (!j || !j->contains("selected") || !(*j)["selected"].is_number_integer()) {
      r.hold_reason = "invalid selection: " + collapse(s.content, 200) + "; holding";
      return r;
    }
    const long idx = (*j)["selected"].get<long>();
    if (idx < 0 || idx >= 3) {
      r.hold_reason = "invalid selection index " + std::to_string(idx) + "; holding";
      return r;
    }
    action = (*candidates)[idx].value("action", "");
    args = (*candidates)[idx].value("args", json::object());
    reasoning = j->value("reasoning", "");
    r.analysis += "\nSelected " + std::to_string(idx) + ": " + reasoning;
  } else {
    sel.call_type = "select_direct";
    sel.text.push_back("Task: " + in.task_text + "\n\nCurrent state:\n" + state + "\n\nAvailable tool actions: " + names +
                       "\n\nNo usable plan was produced (" + plan_problem +
                       "). Select one action. Output JSON only: "
                       "{\"action\": \"<tool>\", \"args\": {...}, \"reasoning\": \"...\"}.");
    sel.schema_name = "prospective_direct_selection";
    sel.response_schema = direct_selection_schema();
    vlm::ChatResponse s = call(r, sel, false);
    if (!s.ok) return r;
    auto j = vlm::extract_json_object(s.content);
    if (!j || !j->contains("action") || !(*j)["action"].is_string()) {
      r.hold_reason = "invalid direct selection: " + collapse(s.content, 200) + "; holding";
      return r;
    }
    action = (*j)["action"].get<std::string>();
    args = j->value("args", json::object());
    reasoning = j->value("reasoning", "");
    r.analysis += (r.analysis.empty() ? "" : "\n") + std::string("Direct selection (") + plan_problem + "): " + reasoning;
  }
  auto paren = action.find('(');
  if (paren != std::string::npos) action = action.substr(0, paren);
  std::string why;
  auto c = validate(action, args, &why);
  if (!c) {
    r.hold_reason = "invalid action: " + why + "; holding";
    return r;
  }
  execute(r, in, c->name, c->arguments);
  return r;
}

}  // namespace sm::agent
