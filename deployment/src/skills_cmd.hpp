// `spacemind skills`: a learned-skill workspace for the operator.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace sm::cli {
int cmd_skills(const std::vector<std::string>& positional, const std::multimap<std::string, std::string>& options);
}
