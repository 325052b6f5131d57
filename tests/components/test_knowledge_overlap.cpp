// Protocol row "knowledge" (README): what knowledge_base hands the model, set beside the labels the
// inspection is scored against. For each satellite with an annotation and both protocols, the share
// of each label field's content words that the tool's answer contains is printed (the target's own
// name left out: the task names it); under `paper` it must be zero for the component list: the
// paper's scores did not come from a tool. (A mission's name can say what kind of craft it is, so
// the type is printed, not required to be zero.)
#include <gtest/gtest.h>

#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>

#include <nlohmann/json.hpp>

#include "knowledge_text.hpp"
#include "support/test_support.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// lower-case words of four letters or more, digits kept ("12u"), common words dropped
std::set<std::string> content_words(const std::string& text) {
  static const std::set<std::string> stop = {"with",  "from",  "that",  "this",   "each",  "into",  "their", "them",  "they", "over",
                                             "under", "about", "after", "before", "which", "while", "small", "large", "other"};
  std::set<std::string> out;
  std::string w;
  auto flush = [&] {
    if (w.size() >= 4 && !stop.count(w)) out.insert(w);
    w.clear();
  };
  for (char c : text) {
    if (std::isalnum(static_cast<unsigned char>(c)))
      w += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    else
      flush();
  }
  flush();
  return out;
}

double overlap(const std::string& label, const std::set<std::string>& answer, const std::set<std::string>& name) {
  auto l = content_words(label);
  for (const auto& w : name) l.erase(w);
  if (l.empty()) return 0;
  int n = 0;
  for (const auto& w : l) n += answer.count(w) > 0;
  return static_cast<double>(n) / static_cast<double>(l.size());
}

json read(const fs::path& f) {
  std::ifstream in(f);
  return json::parse(in, nullptr, false);
}

}  // namespace

TEST(KnowledgeOverlap, UnderThePaperProtocolNoToolAnswerRestatesTheComponentLabels) {
  const fs::path root = sm::test::source_dir();
  int compared = 0;
  std::printf("%-14s %-10s %10s %10s %10s\n", "satellite", "protocol", "components", "type", "function");
  for (const auto& e : fs::directory_iterator(root / "config" / "annotations")) {
    const json a = read(e.path());
    if (!a.is_object() || !a.contains("satellites")) continue;
    for (const auto& [name, sat] : a["satellites"].items()) {
      const fs::path kf = root / "config" / "knowledge" / (name + ".json");
      if (!fs::exists(kf)) continue;
      const json labels = sat.value("inspection_labels", json::object());
      std::string components;
      for (const auto& c : labels.value("key_components", json::array())) components += c.get<std::string>() + " ";
      for (const bool paper : {false, true}) {
        const auto words = content_words(sm::knowledge::answer_for(read(kf), paper).text), own = content_words(name);
        const double comp = overlap(components, words, own), type = overlap(labels.value("type", ""), words, own),
                     func = overlap(labels.value("function", ""), words, own);
        std::printf("%-14s %-10s %9.0f%% %9.0f%% %9.0f%%\n", name.c_str(), paper ? "paper" : "spacemind", 100 * comp, 100 * type,
                    100 * func);
        if (paper) EXPECT_EQ(comp, 0.0) << name << ": the paper protocol's knowledge restates the component labels";
      }
      ++compared;
    }
  }
  EXPECT_GE(compared, 5) << "the five UE5 satellites at least";
}
