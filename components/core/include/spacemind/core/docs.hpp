// A component type's documentation, generated from its ComponentInfo: the tables every component
// README embeds (`spacemind components --markdown TYPE`), so the README is the code's own account.
#pragma once

#include <string>

#include "spacemind/core/component.hpp"

namespace sm {

// The marker lines around the generated block in a README.
std::string docs_begin_marker(const std::string& type);
std::string docs_end_marker();
// Ports, params, commands, events and telemetry as Markdown tables, between the two markers.
std::string component_markdown(const ComponentInfo& info);

}  // namespace sm
