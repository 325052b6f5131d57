#include "knowledge_text.hpp"

namespace sm::knowledge {

using nlohmann::json;

Answer answer_for(const json& entry, bool paper) {
  Answer a;
  const std::string diameter = json(entry.value("max_diameter_m", 0.0)).dump();
  if (paper) {
    // mission_facts: written not to name any part (the mission statement often does: "neutral atom", "descent")
    const std::string facts = entry.value("mission_facts", std::string("no mission facts are recorded for this target"));
    a.text = entry.value("name", "?") + ". Mission: " + facts + " Maximum diameter " + diameter + " m.";
    a.structured = {{"name", entry.value("name", "?")},
                    {"mission", facts},
                    {"max_diameter_m", entry.value("max_diameter_m", 0.0)},
                    {"available", true}};
    return a;
  }
  a.text = entry.value("name", "?") + ": " + entry.value("type", "?") + ". Mission: " + entry.value("mission", "?") +
           ". Maximum diameter " + diameter + " m. Known components: ";
  const json comps = entry.value("known_components", json::array());
  for (std::size_t i = 0; i < comps.size(); ++i) a.text += (i ? "; " : "") + comps[i].get<std::string>();
  a.text += ".";
  if (entry.contains("notes")) a.text += " Notes: " + entry["notes"].get<std::string>();
  a.structured = entry;
  a.structured["available"] = true;
  return a;
}

}  // namespace sm::knowledge
