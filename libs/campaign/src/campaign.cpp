#include "spacemind/campaign/campaign.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "spacemind/cli.hpp"
#include "spacemind/codec/hash.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/safe_name.hpp"
#include "spacemind/skills/modes.hpp"

namespace sm::campaign {

namespace fs = std::filesystem;

namespace {

// The most episodes one campaign file may expand to (the paper's campaigns have tens to hundreds).
constexpr int kMaxEpisodes = 100000;

nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_discarded() ? nlohmann::json() : j;
}

std::vector<std::string> keys_of(const nlohmann::json& j) {
  std::vector<std::string> out;
  if (j.is_object())
    for (auto it = j.begin(); it != j.end(); ++it) out.push_back(it.key());
  else if (j.is_array())
    for (const auto& e : j)
      if (e.is_object() && e.contains("name")) out.push_back(e["name"].get<std::string>());
  return out;
}

// A value safe in a folder name: letters, digits, '.', '_' and '-'; others become '_'.
std::string safe(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-') ? c : '_';
  return out.empty() ? "_" : out;
}

struct Loader {
  const Known* known_ptr;
  const Known& k() const { return *known_ptr; }
  std::string file;
  std::vector<std::string> errors;
  nlohmann::json scenarios = read_json(paths::config_file("sim/scenarios.json"));

  void error(const YAML::Node& n, const std::string& what) {
    std::ostringstream o;
    o << file;
    if (n.IsDefined() && n.Mark().line >= 0) o << ":" << n.Mark().line + 1;
    o << ": " << what;
    errors.push_back(o.str());
  }

  std::string scalar(const YAML::Node& n, const std::string& what) {
    if (!n.IsScalar()) {
      error(n, what + " must be a single value");
      return "";
    }
    return n.as<std::string>();
  }

  // args: {NAME: VALUE}
  std::map<std::string, std::string> args(const YAML::Node& n, const std::string& where) {
    std::map<std::string, std::string> out;
    if (!n.IsDefined() || n.IsNull()) return out;
    if (!n.IsMap()) {
      error(n, where + " must be a map of deployment args");
      return out;
    }
    for (const auto& kv : n) out[kv.first.as<std::string>()] = scalar(kv.second, where + "." + kv.first.as<std::string>());
    return out;
  }

  // matrix: {AXIS: [VALUES]} in file order
  std::vector<std::pair<std::string, std::vector<std::string>>> matrix(const YAML::Node& n, const std::string& where) {
    std::vector<std::pair<std::string, std::vector<std::string>>> out;
    if (!n.IsDefined() || n.IsNull()) return out;
    if (!n.IsMap()) {
      error(n, where + " must be a map of axis: [values]");
      return out;
    }
    for (const auto& kv : n) {
      const std::string axis = kv.first.as<std::string>();
      std::vector<std::string> values;
      if (kv.second.IsSequence()) {
        for (YAML::Node v : kv.second) values.push_back(scalar(v, where + "." + axis));
      } else {
        values.push_back(scalar(kv.second, where + "." + axis));
      }
      if (values.empty()) error(kv.second, where + "." + axis + " has no values");
      std::set<std::string> seen;
      for (const auto& v : values)
        if (!seen.insert(v).second) error(kv.second, where + "." + axis + " lists '" + v + "' twice");
      out.emplace_back(axis, values);
    }
    return out;
  }

  void check_value(const YAML::Node& at, const std::string& arg, const std::string& value) {
    if (!k().args.empty() && std::find(k().args.begin(), k().args.end(), arg) == k().args.end()) {
      const std::string near = cli::closest(arg, k().args);
      error(at, "'" + arg + "' is not an arg of the deployment" + (near.empty() ? "" : " (did you mean '" + near + "'?)"));
      return;
    }
    if (const std::string why = k().problem(arg, value); !why.empty()) error(at, why);
  }

  // delta_v_budget: e2 -> the reference's stress budget, 1.5 x (initial distance - 2 m) from the
  // start pose of the episode's task and condition (fly-around: 1.5 x the distance to (0,0,-5)).
  std::optional<std::string> e2_budget(const std::map<std::string, std::string>& a) {
    const std::string task = a.count("task") ? a.at("task") : "rendezvous-hold-front";
    const std::string cond = a.count("condition") ? a.at("condition") : "C1";
    if (!scenarios.contains("conditions") || !scenarios["conditions"].contains(cond) || !scenarios["conditions"][cond].contains(task))
      return std::nullopt;
    const auto& p = scenarios["conditions"][cond][task]["position"];
    const double x = p[0].get<double>(), y = p[1].get<double>(), z = p[2].get<double>();
    const double budget =
        task == "fly-around-above" ? 1.5 * std::sqrt(x * x + y * y + (z + 5) * (z + 5)) : 1.5 * (std::sqrt(x * x + y * y + z * z) - 2.0);
    char b[32];
    std::snprintf(b, sizeof b, "%.1f", budget);
    return std::string(b);
  }
};

}  // namespace

std::string Known::problem(const std::string& arg, const std::string& value) const {
  auto check = [](const std::vector<std::string>& list, const std::string& what, const std::string& v) -> std::string {
    if (list.empty() || std::find(list.begin(), list.end(), v) != list.end()) return "";
    std::string near = cli::closest(v, list);
    auto lower = [](std::string t) {
      for (auto& ch : t) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
      return t;
    };
    for (const auto& k : list)
      if (lower(k) == lower(v)) near = k;  // a case slip
    std::string all;
    for (const auto& k : list) all += (all.empty() ? "" : ", ") + k;
    return "unknown " + what + " '" + v + "' (known: " + all + ")" + (near.empty() ? "" : "; did you mean '" + near + "'?");
  };
  if (arg == "task") return check(tasks, "task", value);
  if (arg == "satellite") return check(satellites, "satellite", value);
  if (arg == "mode") return check(modes, "mode", value);
  if (arg == "condition") return check(conditions, "condition", value);
  if (arg == "tool_profile") return check(tool_profiles, "tool profile", value);
  if (arg == "stress" && value != "none") {
    std::string out;
    std::stringstream ss(value);
    for (std::string p; std::getline(ss, p, ',');)
      if (std::string w = check(stress, "stress preset", p); !w.empty()) out += (out.empty() ? "" : "\n") + w;
    return out;
  }
  return "";
}

Known Known::shipped() {
  Known k;
  k.tasks = keys_of(read_json(paths::config_file("manifest.json")).value("tasks", nlohmann::json()));
  k.satellites = keys_of(read_json(paths::config_file("sim/satellites.json")).value("satellites", nlohmann::json()));
  auto sc = read_json(paths::config_file("sim/scenarios.json"));
  k.conditions = keys_of(sc.value("conditions", nlohmann::json()));
  k.stress = keys_of(sc.value("stress", nlohmann::json()));
  auto tp = read_json(paths::config_file("tool_profiles.json"));
  k.tool_profiles = keys_of(tp.contains("profiles") ? tp["profiles"] : tp);
  k.modes = skills::reasoning_modes();
  return k;
}

std::string resolve(const std::string& name_or_file) {
  std::error_code ec;
  if (name_or_file.find('/') != std::string::npos || fs::exists(name_or_file, ec)) return name_or_file;
  return paths::home() + "/campaigns/" + name_or_file + ".yaml";
}

std::vector<std::string> shipped_names() {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(paths::home() + "/campaigns", ec))
    if (e.path().extension() == ".yaml") out.push_back(e.path().stem().string());
  std::sort(out.begin(), out.end());
  return out;
}

namespace {

struct Override {
  std::map<std::string, std::string> match, args;
};
struct Group {
  std::string name;
  std::map<std::string, std::string> args;
  std::vector<std::pair<std::string, std::vector<std::string>>> matrix;
  int rounds = 0;
  YAML::Node at;
};

// The file as YAML: nullopt and *error when it cannot be read or is not YAML.
std::optional<YAML::Node> read_yaml(const std::string& path, std::string* text, std::string* error) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::string names;
    for (const auto& n : shipped_names()) names += (names.empty() ? "" : ", ") + n;
    if (error) *error = path + ": cannot read the campaign file (shipped campaigns: " + names + ")";
    return std::nullopt;
  }
  std::stringstream buf;
  buf << in.rdbuf();
  *text = buf.str();
  try {
    return YAML::Load(*text);
  } catch (const YAML::Exception& e) {
    if (error) *error = path + ":" + std::to_string(e.mark.line + 1) + ": not YAML: " + e.msg;
    return std::nullopt;
  }
}

// The campaign's own keys: name, description, layout, deployment, evolution, operator.
void read_header(Loader& L, const YAML::Node& root, const std::string& path, Campaign& c) {
  static const std::set<std::string> top = {"name",   "description", "layout", "deployment", "evolution", "args",
                                            "matrix", "repetitions", "seed",   "overrides",  "groups",    "operator"};
  for (const auto& kv : root) {
    const std::string k = kv.first.as<std::string>();
    if (!top.count(k)) {
      const std::string near = cli::closest(k, std::vector<std::string>(top.begin(), top.end()));
      L.error(kv.first, "unknown key '" + k + "'" + (near.empty() ? "" : " (did you mean '" + near + "'?)"));
    }
  }
  c.name = root["name"] ? L.scalar(root["name"], "name") : fs::path(path).stem().string();
  // the name is the results folder (runs/campaigns/<name>) and the first part of every episode id
  if (const std::string why = paths::name_problem("campaign name", c.name); !why.empty()) L.error(root["name"] ? root["name"] : root, why);
  c.description = root["description"] ? L.scalar(root["description"], "description") : "";
  c.layout = root["layout"] ? L.scalar(root["layout"], "layout") : "none";
  static const std::vector<std::string> layouts = {"none", "tools", "reasoning", "evolution", "lab", "stress"};
  if (std::find(layouts.begin(), layouts.end(), c.layout) == layouts.end())
    L.error(root["layout"], "layout '" + c.layout + "' is none of none, tools, reasoning, evolution, lab, stress");
  if (root["deployment"]) c.deployment = L.scalar(root["deployment"], "deployment");
  // values are checked against what the embedded simulator's deployment knows; another deployment
  // (the lab) checks its own when it starts
  static const Known anything;
  if (c.deployment != "episode.xml") L.known_ptr = &anything;
  c.needs_evolution = root["evolution"] && root["evolution"].as<bool>(false);
  if (root["operator"]) {  // a scripted operator's file, relative to the campaign file
    fs::path op = L.scalar(root["operator"], "operator");
    if (op.is_relative()) op = fs::absolute(fs::path(path).parent_path() / op);
    std::error_code ec;
    if (!fs::is_regular_file(op, ec)) L.error(root["operator"], "operator: no such file " + op.string());
    c.operator_script = op.string();
  }
}

std::vector<Override> read_overrides(Loader& L, const YAML::Node& root) {
  std::vector<Override> overrides;
  if (root["overrides"]) {
    if (!root["overrides"].IsSequence())
      L.error(root["overrides"], "overrides is a list of {match, args}");
    else
      for (YAML::Node o : root["overrides"])
        overrides.push_back({L.args(o["match"], "overrides.match"), L.args(o["args"], "overrides.args")});
  }
  return overrides;
}

// The groups: "main" (the top-level matrix) and each of groups:, with its args, matrix and rounds.
std::vector<Group> read_groups(Loader& L, const YAML::Node& root,
                               const std::vector<std::pair<std::string, std::vector<std::string>>>& base_matrix) {
  std::vector<Group> groups;
  if (!base_matrix.empty() || !root["groups"]) groups.push_back({"main", {}, base_matrix, 0, root});
  if (!root["groups"]) return groups;
  if (!root["groups"].IsSequence()) {
    L.error(root["groups"], "groups is a list of {name, args, matrix, rounds}");
    return groups;
  }
  for (YAML::Node g : root["groups"]) {
    Group G;
    G.at = g;
    G.name = g["name"] ? L.scalar(g["name"], "groups.name") : "";
    if (G.name.empty() || safe(G.name) != G.name || !paths::is_safe_name(G.name))
      L.error(g, "a group needs a name of letters, digits, '.', '_' or '-', starting with a letter or a digit (" +
                     paths::name_problem("group name", G.name) + ")");
    G.args = L.args(g["args"], "groups." + G.name + ".args");
    G.matrix = L.matrix(g["matrix"], "groups." + G.name + ".matrix");
    if (G.matrix.empty()) G.matrix = base_matrix;
    G.rounds = g["rounds"] ? g["rounds"].as<int>(0) : 0;
    for (const auto& other : groups)
      if (other.name == G.name) L.error(g, "two groups are named '" + G.name + "'");
    groups.push_back(std::move(G));
  }
  return groups;
}

// The args of one combination of a group's matrix (idx: each axis's value), with the overrides
// that match applied and an E2 delta-v budget resolved; *key the episode key's stem.
std::map<std::string, std::string> combination(Loader& L, const Group& g, const std::vector<std::size_t>& idx,
                                               const std::map<std::string, std::string>& base_args, const std::vector<Override>& overrides,
                                               std::string* key) {
  std::map<std::string, std::string> a = base_args;
  for (const auto& [k, v] : g.args) a[k] = v;
  *key = g.name == "main" ? "" : g.name;
  for (std::size_t i = 0; i < g.matrix.size(); ++i) {
    a[g.matrix[i].first] = g.matrix[i].second[idx[i]];
    *key += (key->empty() ? "" : "-") + safe(g.matrix[i].second[idx[i]]);
  }
  for (const auto& o : overrides) {
    bool all = true;
    for (const auto& [k, v] : o.match) all = all && a.count(k) && a[k] == v;
    if (all)
      for (const auto& [k, v] : o.args) a[k] = v;
  }
  if (a.count("delta_v_budget") && a["delta_v_budget"] == "e2") {
    auto b = L.e2_budget(a);
    if (!b) L.error(g.at, "delta_v_budget e2 needs a known task and condition start pose");
    a["delta_v_budget"] = b.value_or("0");
  }
  return a;
}

// Every episode of a group: every combination of its matrix (the first axis slowest), each round
// and repetition, with its key and seed.
void expand(Loader& L, const Group& g, const std::map<std::string, std::string>& base_args, const std::vector<Override>& overrides,
            int reps, std::uint64_t base_seed, std::set<std::string>& keys, Campaign& c) {
  std::vector<std::size_t> idx(g.matrix.size(), 0);
  const int rounds = std::max(1, g.rounds);
  for (bool more = true; more;) {
    std::string key;
    const auto a = combination(L, g, idx, base_args, overrides, &key);
    for (int r = 1; r <= rounds; ++r)
      for (int rep = 1; rep <= reps; ++rep) {
        EpisodeSpec e;
        e.group = g.name;
        e.round = g.rounds > 0 ? r : 0;
        e.repetition = rep;
        e.key = (key.empty() ? "episode" : key) + (g.rounds > 0 ? "-round" + std::to_string(r) : "") +
                (reps > 1 ? "-rep" + std::to_string(rep) : "");
        e.args = a;
        // the seed is the campaign's and the episode's: the same key always gets the same seed
        e.seed = codec::fnv1a(std::to_string(base_seed) + "/" + e.key) >> 32;  // 32 bits: any backend takes it
        e.args["seed"] = std::to_string(e.seed);
        e.order = c.episodes.size();
        if (!keys.insert(e.key).second) L.error(g.at, "two episodes get the key '" + e.key + "' (vary an axis or name the groups apart)");
        // the key is the episode's folder (<out>/episodes/<key>) and, after "<campaign>.", its id
        if (std::string why = paths::name_problem("episode key", e.key); !why.empty())
          L.error(g.at, why + " (it comes from the group's name and its matrix values)");
        else if (why = paths::name_problem("episode id", c.name + "." + e.key); !why.empty() && paths::is_safe_name(c.name))
          L.error(g.at, why);
        c.episodes.push_back(std::move(e));
      }
    std::size_t i = g.matrix.size();
    while (i > 0) {
      --i;
      if (++idx[i] < g.matrix[i].second.size()) break;
      idx[i] = 0;
      if (i == 0) more = false;
    }
    if (g.matrix.empty()) more = false;
  }
}

std::optional<Campaign> load_file(const std::string& path, const Known& known, std::string* error) {
  std::string text;
  const auto parsed = read_yaml(path, &text, error);
  if (!parsed) return std::nullopt;
  const YAML::Node& root = *parsed;
  Loader L{&known, path, {}};
  Campaign c;
  c.file = path;
  c.file_hash = codec::fnv1a_hex(text);
  if (!root.IsMap()) {
    if (error) *error = path + ": a campaign file is a YAML map (name, args, matrix, ...)";
    return std::nullopt;
  }
  read_header(L, root, path, c);
  const auto base_args = L.args(root["args"], "args");
  const auto base_matrix = L.matrix(root["matrix"], "matrix");
  int reps = 1;
  std::uint64_t base_seed = 1;
  try {
    if (root["repetitions"]) reps = root["repetitions"].as<int>();
    if (root["seed"]) base_seed = root["seed"].as<std::uint64_t>();
  } catch (const YAML::Exception&) {
    L.error(root["repetitions"] ? root["repetitions"] : root["seed"], "repetitions and seed are whole numbers");
  }
  if (reps < 1 || reps > 1000) L.error(root["repetitions"], "repetitions must be 1-1000");
  const std::vector<Override> overrides = read_overrides(L, root);
  const std::vector<Group> groups = read_groups(L, root, base_matrix);

  std::set<std::string> axes_seen, keys;
  for (const auto& g : groups) {
    for (const auto& [axis, values] : g.matrix) {
      if (axes_seen.insert(axis).second) c.axes.push_back(axis);
      for (const auto& v : values) L.check_value(g.at, axis, v);
    }
    for (const auto& [k, v] : g.args) L.check_value(g.at, k, v);
  }
  for (const auto& [k, v] : base_args) L.check_value(root["args"], k, v);
  for (const auto& o : overrides)
    for (const auto& [k, v] : o.args) L.check_value(root["overrides"], k, v);

  // Expand only a campaign that is valid so far (an axis without values has nothing to expand) and
  // of a size that can be run: the count is known before a single episode is made.
  double total = 0;
  for (const auto& g : groups) {
    double n = static_cast<double>(std::max(1, g.rounds)) * std::max(1, reps);
    for (const auto& axis : g.matrix) n *= static_cast<double>(axis.second.size());
    total += n;
  }
  if (total > kMaxEpisodes)
    L.error(root, "the campaign expands to " +
                      (total < 1e15 ? std::to_string(static_cast<unsigned long long>(total)) : std::string("over 10^15")) +
                      " episodes, more than " + std::to_string(kMaxEpisodes) + " (fewer axis values, rounds or repetitions)");
  for (const auto& g : groups)
    if (L.errors.empty()) expand(L, g, base_args, overrides, reps, base_seed, keys, c);
  if (c.episodes.empty() && L.errors.empty()) L.error(root, "the campaign has no episodes (give a matrix or groups)");
  if (!L.errors.empty()) {
    if (error) {
      error->clear();
      for (const auto& e : L.errors) *error += e + "\n";
    }
    return std::nullopt;
  }
  return c;
}
}  // namespace

// A node of the wrong shape where the loader expects another (a list as a map key, a scalar where a
// map is indexed) makes yaml-cpp throw: that is a malformed file, said as such, never an exception
// out of load.
std::optional<Campaign> load(const std::string& path, const Known& known, std::string* error) {
  try {
    return load_file(path, known, error);
  } catch (const YAML::Exception& e) {
    if (error)
      *error =
          path + (e.mark.line >= 0 ? ":" + std::to_string(e.mark.line + 1) : std::string()) + ": malformed campaign file: " + e.msg + "\n";
    return std::nullopt;
  }
}

}  // namespace sm::campaign
