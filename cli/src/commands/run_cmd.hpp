// `spacemind run`: one closed-loop episode, end to end.
#pragma once

#include <map>
#include <string>

#include "spacemind/cli.hpp"

namespace sm::cli {
int cmd_run(const Parsed& opts, const std::string& self_exe);
// The deployment args --model, --vlm-url and --model-id stand for (a --model that is no alias in
// config/models.json, with --vlm-url, is the served model id); say: print that on stdout.
std::map<std::string, std::string> model_args(const Parsed& opts, bool say);
}  // namespace sm::cli
