// sm-sim's parts around the simulator process (scene.cpp): its options (declared once, typed),
// the options as parsed, the scene they describe, and the truth log.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "spacemind/cli.hpp"
#include "spacemind/sim/simulator.hpp"

namespace sm::sim_main {

// "LEVEL sm-sim: text" on stderr.
void log(const char* level, const std::string& text);
std::uint64_t wall_ns();
// The options, each declared once (typed where a number or a choice): --help lists them.
const std::vector<sm::cli::Option>& options();

// The --truth-log file (the episode record's sim-truth.jsonl): each line appended whole or not at
// all (a full disk never leaves a torn line; the failure is logged once per spell).
class TruthLog {
 public:
  explicit TruthLog(std::string path) : path_(std::move(path)) {}
  void write(const nlohmann::json& line);

 private:
  std::string path_;
  bool warned_ = false;
};

// The options as parsed (typed ones checked against options()): kept whole, because a scene reset
// builds the next scene from a new set and keeps some of the old.
struct Args {
  std::map<std::string, std::string> kv;
  std::map<std::string, sm::ParamValue> typed;
  explicit Args(const sm::cli::Parsed& p = {}) : typed(p.typed) {
    for (const auto& [k, v] : p.options) kv[k] = v;
  }
  std::string get(const std::string& k, const std::string& d = "") const {
    auto it = kv.find(k);
    return it == kv.end() ? d : it->second;
  }
  bool has(const std::string& k) const { return kv.count(k) > 0; }
  double number(const std::string& k, double fallback) const {  // a typed option's value, or its default
    auto it = typed.find(k);
    if (it == typed.end()) return fallback;
    if (const auto* d = std::get_if<double>(&it->second)) return *d;
    if (const auto* i = std::get_if<std::int64_t>(&it->second)) return static_cast<double>(*i);
    return fallback;
  }
  void keep(const Args& old, const std::string& k) {  // k as the old set has it (or absent)
    if (old.has(k))
      kv[k] = old.get(k);
    else
      kv.erase(k);
    if (auto it = old.typed.find(k); it != old.typed.end())
      typed[k] = it->second;
    else
      typed.erase(k);
  }
};

// The scene the options describe: the target (with its anomaly variant) and the simulator's
// configuration. Used at start and by a scene reset, so both read the options the same way.
struct Scene {
  sm::sim::SatelliteModel model;
  sm::sim::SimConfig cfg;
};
Scene build_scene(const Args& a);

}  // namespace sm::sim_main
