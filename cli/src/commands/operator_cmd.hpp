// `spacemind operator`: approve or deny the motions control holds, the e-stop, the operator's
// verdict, and a scripted operator for rehearsals (operator_cmd.cpp says how).
#pragma once

#include <map>
#include <string>
#include <vector>

#include "spacemind/cli.hpp"

namespace sm::cli {
int cmd_operator(const std::vector<std::string>& positional, const Parsed& options);
}
