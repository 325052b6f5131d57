// The reasoning modes, the one list (reference-spec: standard, ReAct, prospective/world-model). Each
// has code in the agent (components/agent/src/step.cpp) and skills in the manifest's "modes"; the
// manifest may name no other, the agent's mode param takes these, and the campaign files and reports
// use them in this order.
#pragma once

#include <string>
#include <vector>

namespace sm::skills {

inline const std::vector<std::string>& reasoning_modes() {
  static const std::vector<std::string> modes = {"standard", "react", "prospective"};
  return modes;
}

}  // namespace sm::skills
