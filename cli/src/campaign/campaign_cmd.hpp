// `spacemind campaign`: list | run NAME|FILE | status NAME|DIR | report NAME|DIR | worker DIR.
#pragma once

#include <string>
#include <vector>

#include "spacemind/cli.hpp"

namespace sm::cli {

int cmd_campaign(const std::vector<std::string>& positional, const Parsed& options, const std::string& self_exe);

}  // namespace sm::cli
