#pragma once

#include <map>
#include <string>
#include <vector>

namespace sm::cli {

// spacemind campaign list | run NAME|FILE | status NAME|DIR | report NAME|DIR | worker ...
int cmd_campaign(const std::vector<std::string>& positional, const std::multimap<std::string, std::string>& options,
                 const std::string& self_exe);

}  // namespace sm::cli
