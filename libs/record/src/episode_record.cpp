#include "spacemind/record/episode_record.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>

#include "spacemind/atomic_file.hpp"

namespace sm::record {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

constexpr const char* kRequiredStrings[] = {"episode_id", "task"};
constexpr const char* kOptionalStrings[] = {"satellite", "mode", "condition", "failure", "detail", "verdict_source"};
// the fields Summary holds by name; everything else goes to Summary::fields
constexpr const char* kOwn[] = {"schema_version", "episode_id", "task",   "satellite", "mode",          "condition",
                                "success",        "failure",    "detail", "steps",     "verdict_source"};

std::string dump_line(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace) + "\n"; }

}  // namespace

json to_json(const Summary& s) {
  json j = s.fields.is_object() ? s.fields : json::object();
  j["schema_version"] = kSummaryVersion;
  j["episode_id"] = s.episode_id;
  j["task"] = s.task;
  j["satellite"] = s.satellite;
  j["mode"] = s.mode;
  j["condition"] = s.condition;
  j["success"] = s.success;
  j["failure"] = s.failure.empty() ? json(nullptr) : json(s.failure);  // null on success, as the referee has always written it
  j["detail"] = s.detail;
  j["steps"] = s.steps;
  j["verdict_source"] = s.verdict_source;
  return j;
}

std::optional<Summary> summary_from_json(const json& j, std::string* error) {
  auto fail = [&](const std::string& why) -> std::optional<Summary> {
    if (error) *error = why;
    return std::nullopt;
  };
  if (!j.is_object()) return fail("summary.json is not a JSON object");
  if (j.contains("schema_version")) {
    if (!j["schema_version"].is_number_integer()) return fail("summary.json: schema_version is not an integer");
    const int v = j["schema_version"].get<int>();
    if (v < 1 || v > kSummaryVersion)
      return fail("summary.json: schema_version " + std::to_string(v) + " (this build reads 1 to " + std::to_string(kSummaryVersion) + ")");
  }
  for (const char* k : kRequiredStrings)
    if (!j.contains(k) || !j[k].is_string()) return fail(std::string("summary.json: '") + k + "' is missing or not a string");
  if (!j.contains("success") || !j["success"].is_boolean()) return fail("summary.json: 'success' is missing or not true/false");
  for (const char* k : kOptionalStrings)
    if (j.contains(k) && !j[k].is_string() && !j[k].is_null()) return fail(std::string("summary.json: '") + k + "' is not a string");
  if (j.contains("steps") && !j["steps"].is_number_unsigned() && !(j["steps"].is_number_integer() && j["steps"].get<long long>() >= 0))
    return fail("summary.json: 'steps' is not a non-negative integer");
  auto str = [&](const char* k) { return j.contains(k) && j[k].is_string() ? j[k].get<std::string>() : std::string(); };
  Summary s;
  s.episode_id = str("episode_id");
  s.task = str("task");
  s.satellite = str("satellite");
  s.mode = str("mode");
  s.condition = str("condition");
  s.success = j["success"].get<bool>();
  s.failure = str("failure");
  s.detail = str("detail");
  s.steps = j.contains("steps") ? j["steps"].get<unsigned>() : 0;
  s.verdict_source = str("verdict_source");
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::none_of(std::begin(kOwn), std::end(kOwn), [&](const char* k) { return it.key() == k; })) s.fields[it.key()] = it.value();
  }
  return s;
}

bool write_summary(const fs::path& dir, const Summary& s, std::string* error) {
  return files::write_atomic((dir / kSummaryFile).string(), to_json(s).dump(2) + "\n", error);
}

SummaryRead read_summary(const fs::path& dir) {
  SummaryRead r;
  std::ifstream in(dir / kSummaryFile);
  if (!in) return r;
  r.present = true;
  const json j = json::parse(in, nullptr, false);
  if (j.is_discarded()) {
    r.error = "summary.json is not valid JSON";
    return r;
  }
  r.summary = summary_from_json(j, &r.error);
  return r;
}

bool append_line(const fs::path& file, const json& line, bool sync, std::string* error) {
  return files::append_whole(file.string(), dump_line(line), sync, error);
}

bool append_step(const fs::path& dir, const json& step, bool sync, std::string* error) {
  return append_line(dir / kStepsFile, step, sync, error);
}

StepsRead read_jsonl(const fs::path& file) {
  StepsRead r;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    json j = json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.is_object())
      ++r.unreadable;
    else
      r.steps.push_back(std::move(j));
  }
  return r;
}

StepsRead read_steps(const fs::path& dir) { return read_jsonl(dir / kStepsFile); }

std::size_t count_steps(const fs::path& dir) { return read_steps(dir).steps.size(); }

StepStats step_stats(const fs::path& dir) {
  StepStats s;
  std::map<std::string, int> tools;
  int n = 0, refused = 0;
  double model_sum = 0, prompt_sum = 0;
  std::vector<double> model;
  for (const json& j : read_steps(dir).steps) {
    ++n;
    const std::string tool = j.value("tool", "");
    ++tools[tool.empty() ? "(no action)" : tool];
    if (!tool.empty() && !j.value("tool_ok", true)) ++refused;
    if (j.contains("model_latency_s") && j["model_latency_s"].is_number()) {
      model.push_back(j["model_latency_s"].get<double>());
      model_sum += model.back();
    }
    if (j.contains("prompt_bytes") && j["prompt_bytes"].is_number()) prompt_sum += j["prompt_bytes"].get<double>();
    if (j.contains("stamp_ns") && j["stamp_ns"].is_number()) {
      const double t = j["stamp_ns"].get<double>() / 1e9;
      if (!s.first_stamp_s) {
        s.first_stamp_s = t;
        if (!model.empty()) s.first_model_s = model.back();
      }
      s.last_stamp_s = t;
    }
  }
  std::sort(model.begin(), model.end());
  s.stats = {{"records", n},
             {"tools", tools},
             {"refused_or_failed", refused},
             {"model_latency_mean_s", n && !model.empty() ? json(model_sum / model.size()) : json(nullptr)},
             {"model_latency_median_s", model.empty() ? json(nullptr) : json(model[model.size() / 2])},
             {"prompt_bytes_mean", n ? json(prompt_sum / n) : json(nullptr)}};
  return s;
}

std::string frame_name(unsigned step, std::string_view mime) {
  char name[32];
  std::snprintf(name, sizeof name, "step_%03u.%s", step, mime == "image/png" ? "png" : "jpg");
  return name;
}

bool write_frame(const fs::path& dir, const std::string& name, std::string_view bytes, std::string* error) {
  return files::write_atomic((dir / kFramesDir / name).string(), bytes, error);
}

}  // namespace sm::record
