// What knowledge_base answers for one target's entry (config/knowledge/<satellite>.json), by
// protocol: `spacemind` serves the whole entry (type, mission, size, the components it is known to
// carry, notes); `paper` serves mission facts only (name, the entry's mission_facts, size): nothing
// that restates the inspection's component labels, which the paper's scores did not get from a tool.
#pragma once

#include <string>
#include <utility>

#include <nlohmann/json.hpp>

namespace sm::knowledge {

struct Answer {
  std::string text;
  nlohmann::json structured;  // what the tool's structured content holds: no more than the text says
};
Answer answer_for(const nlohmann::json& entry, bool paper);

}  // namespace sm::knowledge
