// JSON inside model text. Models wrap JSON in fences, tags or prose, and write near-JSON (a leading
// '+' on numbers, trailing commas, single-quoted strings, Python literals). These helpers find the
// object and repair only what cannot change its meaning.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace sm::vlm {

using nlohmann::json;

// Safe textual repairs outside strings: '+' before a number, trailing commas before } or ],
// single-quoted strings -> double-quoted, True/False/None -> true/false/null. Returns the input
// unchanged when there is nothing to repair.
std::string repair_json_text(const std::string& text);

// The deepest nesting of arrays and objects taken from a model (its reply, the tool-call arguments
// in it): deeper text is refused unparsed, since a json value recurses once per level.
inline constexpr int kMaxJsonDepth = 128;

// Parses text as JSON, first as is, then repaired. nullopt when neither parses or it nests deeper
// than kMaxJsonDepth.
std::optional<json> parse_lenient(const std::string& text);

// Candidate JSON texts in a model reply, best first: the whole reply, each ```json fenced block,
// each <tool_call>...</tool_call> body, each balanced {...} at top level, then the greedy span from
// the first '{' to the last '}'.
std::vector<std::string> json_candidates(const std::string& text);

// The first candidate that parses (leniently) to an object.
std::optional<json> extract_json_object(const std::string& text);

}  // namespace sm::vlm
