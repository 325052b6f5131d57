// knowledge.Knowledge: the knowledge_base tool. Answers with what the mission knows about the current
// target from config/knowledge/<satellite>.json (src/knowledge_text.hpp: the whole entry, or under the
// paper's protocol mission facts only); the reference always answered "empty". Whether it answers is
// a deployment param, so ablations can switch it off.
#include <fstream>

#include "knowledge_text.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/safe_name.hpp"
#include "spacemind/tool_backend.hpp"

namespace sm::knowledge {

using tools::json;
using tools::ToolResult;

class Knowledge : public tools::ToolBackend {
 public:
  explicit Knowledge(Context ctx) : ToolBackend(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "knowledge.Knowledge",
        "knowledge_base tool: mission knowledge about the current target",
        {
            ParamSpec::String("satellite", "CAPSTONE", "the current target"),
            ParamSpec::Bool("enabled", true, "answer with the mission's knowledge (false: report that none is available)"),
            ParamSpec::String("protocol", "spacemind",
                              "spacemind: the whole entry (type, components, notes); paper: mission facts only (name, mission, size)")
                .one_of({"paper", "spacemind"}),
            ParamSpec::String("knowledge_dir", "", "folder with one <satellite>.json per target (empty: the shipped config/knowledge)")
                .fixed(),
        },
        {tool_port()},
        {},
        {},
        {{"tool_requests", "", "MCP requests served"}},
    };
    return i;
  }

 protected:
  void on_configure() override {
    load();
    tools().add({"knowledge_base",
                 "Mission knowledge about the target",
                 "What the mission knows about the current target before looking: its type, mission, maximum "
                 "diameter and the components it is known to carry. Use it to know what to look for; confirm what "
                 "you report with the images.",
                 {{"type", "object"}, {"properties", json::object()}, {"additionalProperties", false}},
                 nullptr,
                 [this](const json&) { return answer(); }});
    serve_tools();
  }
  void on_param_changed(const std::string& name) override {
    if (name == "satellite") load();  // throws (and the old value stays) when there is no such file
  }

 private:
  void load() {
    // the satellite names a file in the knowledge folder (and set_param can change it at run time)
    if (const std::string why = paths::name_problem("satellite", params().get_string("satellite")); !why.empty())
      throw std::runtime_error(why);
    const std::string path =
        paths::or_default(params().get_string("knowledge_dir"), "config/knowledge") + "/" + params().get_string("satellite") + ".json";
    std::ifstream in(path);
    if (!in) throw std::runtime_error("no knowledge file " + path);
    json j = json::parse(in, nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw std::runtime_error(path + " is not a JSON object");
    entry_ = j;
  }
  ToolResult answer() const {
    if (!params().get_bool("enabled"))
      return ToolResult::text(
          "The knowledge base has no entry for this target. Do not assume its type, size or "
          "components: rely on what you observe.",
          {{"available", false}});
    const Answer a = answer_for(entry_, params().get_string("protocol") == "paper");
    return ToolResult::text(a.text, a.structured);
  }

  json entry_;
};
SM_REGISTER_COMPONENT(Knowledge)

}  // namespace sm::knowledge
