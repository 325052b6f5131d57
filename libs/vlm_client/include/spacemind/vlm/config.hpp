// Model endpoints: config/models.json, one entry per alias (base_url, model, sampling, timeouts,
// retries, image size). Read and checked field by field; errors name the file, the alias and the field.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::vlm {

using nlohmann::json;

// One model endpoint (config/models.json -> models.<alias>). The API key is read from the
// environment variable named by api_key_env at call time; it is never stored, traced or logged.
struct ModelConfig {
  std::string alias;
  std::string base_url;  // ".../v1"; /chat/completions is appended
  std::string model;
  std::string api_key_env;  // "" = no Authorization header
  int max_tokens = 1024;
  double temperature = 0.2;
  double top_p = 0.2;
  json extra_body = json::object();      // merged into the request body (e.g. chat_template_kwargs)
  bool supports_response_format = true;  // send response_format {type: json_schema} for JSON calls
  std::string tool_choice = "auto";
  double connect_timeout_s = 5;
  double timeout_s = 120;  // whole request
  int max_attempts = 4;
  double backoff_initial_s = 0.5;
  double backoff_max_s = 8;
  double retry_after_max_s = 30;  // Retry-After above this is capped
  int max_image_side = 0;         // >0: images larger than this are downscaled (aspect kept, PNG)
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reads config/models.json (or another file) and returns the named model. Errors name the file,
// the alias and the field.
ModelConfig load_model_config(const std::string& path, const std::string& alias);
std::vector<std::string> model_aliases(const std::string& path);
// The shipped config/models.json in the SpaceMind home.
std::string default_models_file();

}  // namespace sm::vlm
