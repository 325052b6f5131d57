// The stand-in pilot: a deterministic, rule-based answerer for every call SpaceMind makes to a
// model. It is NOT a VLM. It reads only what a real model would receive — the image pixels and the
// prompt text (task, LiDAR block, memory, tool list, requested format) — and answers in the
// OpenAI chat-completions message format, so tests and demos can run the whole loop offline.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::standin {

using nlohmann::json;

enum class CallType { Decision, React, Plan, Select, Route, Reflect, Report, Score, Summary, Text };
const char* to_string(CallType t);

// What the camera shows, from the pixels alone (lit surface against black space).
struct View {
  bool decoded = false;
  bool visible = false;
  double az_deg = 0, el_deg = 0;  // bearing of the lit centroid: right +, up +
  double width_frac = 0, height_frac = 0, area_frac = 0;
  bool touches_edge = false;
  double mean_r = 0, mean_g = 0, mean_b = 0;  // colour of the lit pixels
};
View look(const std::string& encoded_image, double hfov_deg);

struct Action {
  std::string tool;
  json args = json::object();
  std::string reason;
};

struct PilotOptions {
  double hfov_deg = 50;
  double max_translation_m = 3.0;
  double max_rotation_deg = 30;
};

// The parsed request.
struct Prompt {
  std::string system, text;         // all system / user text joined
  std::vector<std::string> images;  // encoded bytes, in order
  std::vector<std::string> tools;   // names offered
  std::string schema_name;          // response_format json_schema name, "" when none
};
Prompt parse_request(const json& body);
CallType classify(const Prompt& p);

// The navigation decision for the first image (used by Decision, React, Plan and Select).
Action decide(const Prompt& p, const PilotOptions& o);

// The assistant message (role, content, tool_calls) for any call.
json answer(const json& body, const PilotOptions& o, CallType* type_out = nullptr);

}  // namespace sm::standin
