// The spacemind program's subcommands, each a handler of the table in main.cpp. A handler gets the
// options as parsed and checked against that table (typed values already in range) and the path of
// the spacemind binary (to start its own children: the launcher, containers, episodes, workers).
#pragma once

#include <string>

#include "spacemind/cli.hpp"

namespace sm::cli {

int cmd_launch(const Parsed& a, const std::string& self_exe);
int cmd_validate(const Parsed& a, const std::string& self_exe);
int cmd_components(const Parsed& a, const std::string& self_exe);
int cmd_command(const Parsed& a, const std::string& self_exe);
int cmd_container(const Parsed& a, const std::string& self_exe);
int cmd_mcp(const Parsed& a, const std::string& self_exe);

// A subcommand was called wrongly: prints "spacemind SUB: why" and SUB's usage (made from the
// table) on stderr; returns the usage exit code.
int usage_error(const std::string& subcommand, const std::string& why);

}  // namespace sm::cli
