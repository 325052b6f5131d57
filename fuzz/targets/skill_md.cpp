// The SKILL.md loader (libs/skills parse_skill), base and learned skills (the files libs/evolution
// writes), and what is made of a parsed skill: the compact learned form and the system prompt.
// Malformed files must give a SkillError naming the file and line, never anything else.
#include <cstddef>
#include <cstdint>
#include <string>

#include "spacemind/skills/manifest.hpp"
#include "spacemind/skills/skill.hpp"

namespace {

// The directory name the file claims (its "name:" line), so the name check does not stop the
// fuzzer at the first field.
std::string claimed_name(const std::string& text) {
  std::size_t at = text.find("\nname:");
  if (at == std::string::npos) return "fuzz-skill";
  at += 6;
  std::size_t end = text.find('\n', at);
  std::string v = text.substr(at, end == std::string::npos ? std::string::npos : end - at);
  while (!v.empty() && (v.front() == ' ' || v.front() == '"' || v.front() == '\'')) v.erase(v.begin());
  while (!v.empty() && (v.back() == ' ' || v.back() == '"' || v.back() == '\'' || v.back() == '\r')) v.pop_back();
  return v.empty() ? "fuzz-skill" : v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::string dir = claimed_name(text);
  try {
    const sm::skills::Skill s = sm::skills::parse_skill(text, "fuzz/" + dir + "/SKILL.md", dir);
    (void)sm::skills::to_string(s.kind);
    if (s.source != "base") (void)sm::skills::compact_learned(s);
    (void)sm::skills::assemble_system_prompt({&s});
  } catch (const sm::skills::SkillError&) {
    // the expected answer to a malformed file
  }
  return 0;
}
