// `spacemind prompt`: prints exactly what the decision model receives for an episode.
#pragma once

#include <map>
#include <string>

#include "spacemind/cli.hpp"

namespace sm::cli {
int cmd_prompt(const Parsed& opts);
}
