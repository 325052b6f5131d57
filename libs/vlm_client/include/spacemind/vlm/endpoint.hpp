// The one model-endpoint parameter set: every component that calls a model declares these params,
// under these names, and builds its client from them.
//   models_file      the endpoints file (empty: the shipped config/models.json)
//   model            alias in models_file
//   base_url         overrides the alias's base_url (empty: keep)
//   model_id         overrides the served model name (empty: keep): any model an endpoint serves
//   model_timeout_s  overrides the alias's request timeout (0: keep)
//   model_attempts   overrides the alias's attempts (0: keep)
//   trace_dir        folder of the model-call trace (empty: no trace)
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "spacemind/params/params.hpp"
#include "spacemind/vlm/client.hpp"

namespace sm::vlm {

std::vector<ParamSpec> endpoint_params();
// Whether a param is one of endpoint_params(): a component that keeps a client rebuilds it when one
// of these changes (set_param, or a warm episode's begin_episode), so that none is forgotten.
bool is_endpoint_param(const std::string& name);
// ConfigError when the file or the alias is wrong.
ModelConfig endpoint_config(const Params& params);
// A client (with its trace when trace_dir is set) for the params' endpoint.
std::unique_ptr<Client> endpoint_client(const Params& params);

// A component's params followed by the endpoint set.
inline std::vector<ParamSpec> with_endpoint_params(std::vector<ParamSpec> own) {
  auto e = endpoint_params();
  own.insert(own.end(), e.begin(), e.end());
  return own;
}

}  // namespace sm::vlm
