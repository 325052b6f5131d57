// `spacemind prompt`: prints exactly what the decision model receives for an episode.
#pragma once

#include <map>
#include <string>

namespace sm::cli {
int cmd_prompt(const std::multimap<std::string, std::string>& opts);
}
