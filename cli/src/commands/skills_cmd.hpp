// `spacemind skills`: a learned-skill workspace for the operator.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "spacemind/cli.hpp"

namespace sm::cli {
int cmd_skills(const std::vector<std::string>& positional, const Parsed& options);
}
