#include "spacemind/vlm/endpoint.hpp"

#include "spacemind/paths.hpp"

namespace sm::vlm {

std::vector<ParamSpec> endpoint_params() {
  return {
      ParamSpec::String("models_file", "", "model endpoints file (empty: the shipped config/models.json)").fixed(),
      ParamSpec::String("model", "standin", "model alias in models_file"),
      ParamSpec::String("base_url", "", "overrides the model's base_url (empty: keep)"),
      ParamSpec::String("model_id", "", "overrides the model name sent to the endpoint: any model it serves (empty: keep)"),
      ParamSpec::Double("model_timeout_s", 0, "s", "overrides the model's request timeout (0: keep)").range(0, 3600),
      ParamSpec::Int("model_attempts", 0, "", "overrides the model's attempts per call (0: keep)").range(0, 20),
      ParamSpec::String("trace_dir", "", "model-call trace folder (empty: no trace)"),
  };
}

bool is_endpoint_param(const std::string& name) {
  static const std::vector<ParamSpec> all = endpoint_params();
  for (const auto& s : all)
    if (s.name == name) return true;
  return false;
}

ModelConfig endpoint_config(const Params& p) {
  ModelConfig cfg = load_model_config(paths::or_default(p.get_string("models_file"), "config/models.json"), p.get_string("model"));
  if (!p.get_string("base_url").empty()) cfg.base_url = p.get_string("base_url");
  if (!p.get_string("model_id").empty()) cfg.model = p.get_string("model_id");
  if (cfg.model.empty())
    throw ConfigError("model \"" + cfg.alias + "\" names no served model: give model_id (spacemind run --model-id NAME)");
  if (p.get_double("model_timeout_s") > 0) cfg.timeout_s = p.get_double("model_timeout_s");
  if (p.get_int("model_attempts") > 0) cfg.max_attempts = static_cast<int>(p.get_int("model_attempts"));
  return cfg;
}

std::unique_ptr<Client> endpoint_client(const Params& p) {
  std::shared_ptr<TraceWriter> trace;
  if (!p.get_string("trace_dir").empty()) trace = std::make_shared<TraceWriter>(p.get_string("trace_dir"));
  return std::make_unique<Client>(endpoint_config(p), trace);
}

}  // namespace sm::vlm
