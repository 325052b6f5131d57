// `spacemind run`: one closed-loop episode, end to end.
#pragma once

#include <map>
#include <string>

namespace sm::cli {
int cmd_run(const std::multimap<std::string, std::string>& opts, const std::string& self_exe);
}
