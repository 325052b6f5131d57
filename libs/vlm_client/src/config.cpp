#include "spacemind/vlm/config.hpp"

#include <fstream>
#include <set>

#include "spacemind/paths.hpp"

namespace sm::vlm {

std::string default_models_file() { return paths::config_file("models.json"); }

namespace {

json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError(path + ": cannot open");
  json j = json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw ConfigError(path + ": not a JSON object");
  if (!j.contains("models") || !j["models"].is_object()) throw ConfigError(path + ": needs an object \"models\"");
  return j;
}

std::string short_number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

std::vector<std::string> model_aliases(const std::string& path) {
  json j = read_json_file(path);
  std::vector<std::string> out;
  for (auto it = j["models"].begin(); it != j["models"].end(); ++it) out.push_back(it.key());
  return out;
}

ModelConfig load_model_config(const std::string& path, const std::string& alias) {
  json j = read_json_file(path);
  const json& models = j["models"];
  if (!models.contains(alias)) {
    std::string names;
    for (auto it = models.begin(); it != models.end(); ++it) names += (names.empty() ? "" : ", ") + it.key();
    throw ConfigError(path + ": no model \"" + alias + "\" (known: " + names + ")");
  }
  const json& m = models[alias];
  if (!m.is_object()) throw ConfigError(path + ": models." + alias + " must be an object");
  ModelConfig c;
  c.alias = alias;
  const std::string where = path + ": models." + alias;
  auto str = [&](const char* k, std::string& out, bool required) {
    if (!m.contains(k)) {
      if (required) throw ConfigError(where + ": missing \"" + k + "\"");
      return;
    }
    if (!m[k].is_string()) throw ConfigError(where + "." + k + " must be a string");
    out = m[k].get<std::string>();
  };
  auto num = [&](const char* k, double& out, double lo, double hi) {
    if (!m.contains(k)) return;
    if (!m[k].is_number() || m[k].get<double>() < lo || m[k].get<double>() > hi)
      throw ConfigError(where + "." + k + " must be a number in [" + short_number(lo) + ", " + short_number(hi) + "]");
    out = m[k].get<double>();
  };
  auto integer = [&](const char* k, int& out, int lo, int hi) {
    double v = out;
    num(k, v, lo, hi);
    if (m.contains(k) && !m[k].is_number_integer()) throw ConfigError(where + "." + k + " must be an integer");
    out = static_cast<int>(v);
  };
  static const std::set<std::string> known = {"comment",
                                              "base_url",
                                              "model",
                                              "api_key_env",
                                              "max_tokens",
                                              "temperature",
                                              "top_p",
                                              "extra_body",
                                              "supports_response_format",
                                              "tool_choice",
                                              "connect_timeout_s",
                                              "timeout_s",
                                              "max_attempts",
                                              "backoff_initial_s",
                                              "backoff_max_s",
                                              "retry_after_max_s",
                                              "max_image_side"};
  for (auto it = m.begin(); it != m.end(); ++it)
    if (!known.count(it.key())) throw ConfigError(where + ": unknown field \"" + it.key() + "\"");
  str("base_url", c.base_url, true);
  str("model", c.model, true);
  str("api_key_env", c.api_key_env, false);
  str("tool_choice", c.tool_choice, false);
  integer("max_tokens", c.max_tokens, 1, 1 << 20);
  num("temperature", c.temperature, 0, 2);
  num("top_p", c.top_p, 0, 1);
  num("connect_timeout_s", c.connect_timeout_s, 0.1, 600);
  num("timeout_s", c.timeout_s, 0.1, 3600);
  integer("max_attempts", c.max_attempts, 1, 20);
  num("backoff_initial_s", c.backoff_initial_s, 0, 60);
  num("backoff_max_s", c.backoff_max_s, 0, 600);
  num("retry_after_max_s", c.retry_after_max_s, 0, 3600);
  integer("max_image_side", c.max_image_side, 0, 16384);
  if (m.contains("extra_body")) {
    if (!m["extra_body"].is_object()) throw ConfigError(where + ".extra_body must be an object");
    c.extra_body = m["extra_body"];
  }
  if (m.contains("supports_response_format")) {
    if (!m["supports_response_format"].is_boolean()) throw ConfigError(where + ".supports_response_format must be true or false");
    c.supports_response_format = m["supports_response_format"].get<bool>();
  }
  if (c.base_url.rfind("http://", 0) != 0 && c.base_url.rfind("https://", 0) != 0)
    throw ConfigError(where + ".base_url must start with http:// or https://");
  while (!c.base_url.empty() && c.base_url.back() == '/') c.base_url.pop_back();
  return c;
}

}  // namespace sm::vlm
