// The learned-skill store: see store.hpp.
#include "spacemind/evolution/store.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "spacemind/atomic_file.hpp"
#include "spacemind/safe_name.hpp"
#include "text.hpp"

namespace sm::evolution {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

std::string read(const fs::path& f) {
  std::ifstream in(f);
  return in ? std::string((std::istreambuf_iterator<char>(in)), {}) : std::string();
}

// [a-z0-9]+ tokens of three or more characters (the spec's retrieval tokens).
std::set<std::string> tokens(const std::string& text) {
  std::set<std::string> out;
  std::string w;
  for (char ch : lower(text) + " ") {
    if ((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9')) {
      w += ch;
    } else {
      if (w.size() >= 3) out.insert(w);
      w.clear();
    }
  }
  return out;
}

std::string quoted(const std::string& s) { return json(s).dump(); }  // a JSON string is a YAML double-quoted scalar

std::string body_of(const Mutation& m, const std::string& evidence_default) {
  auto or_default = [](const std::string& s, const std::string& d) { return s.empty() ? d : s; };
  return "# Intent\n" + or_default(m.intent, "Apply what an earlier episode of this task learned.") + "\n\n# Trigger\n" +
         m.trigger_condition + "\n\n# Rule\n" + m.rule + "\n\n# Constraints\n" + m.constraints + "\n\n# Evidence\n" +
         or_default(m.evidence, evidence_default) + "\n";
}

// A rewritten base skill: its front matter (name, description, metadata: still routable) with the
// learned fields set, and the new body.
std::string render_rewrite(const skills::Skill& base, const Mutation& m, int version, const std::string& origin,
                           const std::string& snapshot) {
  const std::string text = read(base.path);
  const auto a = text.find("---"), b = text.find("\n---", a + 3);
  if (a != 0 || b == std::string::npos) throw std::runtime_error(base.path + ": no front matter to keep");
  YAML::Node fm = YAML::Load(text.substr(3, b - 3));
  fm["source"] = "rewrite";
  fm["decision_type"] = "rewrite";
  fm["parent_skill"] = m.parent_skill;
  fm["trigger_condition"] = m.trigger_condition;
  fm["task_scope"] = m.task_scope;
  fm["run_mode_scope"] = m.run_mode_scope;
  fm["version"] = version;
  fm["origin_episode_id"] = origin;
  fm["base_snapshot_id"] = snapshot;
  fm["status"] = "active";
  YAML::Emitter out;
  out << fm;
  return "---\n" + std::string(out.c_str()) + "\n---\n" + body_of(m, "");
}

// Writers of one workspace (campaign workers sharing a group's) take turns: an exclusive flock on
// <ws>/.lock, released by the kernel when a writer dies.
class WriteLock {
 public:
  explicit WriteLock(const std::string& dir) {
    fd_ = ::open((fs::path(dir) / ".lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd_ < 0 || ::flock(fd_, LOCK_EX) != 0) throw std::runtime_error(dir + "/.lock: " + std::strerror(errno));
  }
  ~WriteLock() { ::close(fd_); }
  WriteLock(const WriteLock&) = delete;
  WriteLock& operator=(const WriteLock&) = delete;

 private:
  int fd_ = -1;
};

// What a writer killed mid-write left: its temp files (the files they were for are intact).
void remove_temp_files(const fs::path& root) {
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(root, ec); !ec && it != fs::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file(ec) && it->path().filename().string().find(".tmp.") != std::string::npos) fs::remove(it->path(), ec);
  // a writer killed during a skill's first write leaves its folder without a SKILL.md: once the temp
  // file is gone the folder is empty, and the skill loader would refuse the whole catalogue for it
  for (const char* sub : {"learned_skills", "active_skills", "history"})
    for (auto it = fs::directory_iterator(root / sub, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      if (it->is_directory(ec) && fs::is_empty(it->path(), ec)) fs::remove(it->path(), ec);
}

}  // namespace

std::string render_learned(const Mutation& m, int version, const std::string& origin_episode, const std::string& base_snapshot,
                           const std::string& status) {
  const std::string task = m.task_scope.empty() ? "" : m.task_scope[0];
  std::string fm = "---\nname: " + m.target_skill +
                   "\ndescription: " + quoted(m.description.empty() ? "Learned " + m.decision_type + " skill for " + task : m.description) +
                   "\nsource: " + (m.decision_type == "overlay" ? "overlay" : "learned") + "\ntask_scope: " + json(m.task_scope).dump() +
                   "\nrun_mode_scope: " + json(m.run_mode_scope).dump() + "\ntrigger_condition: " + quoted(m.trigger_condition) +
                   "\ndecision_type: " + m.decision_type + "\n";
  if (!m.parent_skill.empty()) fm += "parent_skill: " + m.parent_skill + "\n";
  fm += "version: " + std::to_string(version) + "\norigin_episode_id: " + quoted(origin_episode) +
        "\nbase_snapshot_id: " + quoted(base_snapshot) + "\nstatus: " + status + "\n---\n";
  return fm + body_of(m, "From episode " + origin_episode + ".");
}

LearnedStore::LearnedStore(std::string dir, const std::string& task) : dir_(std::move(dir)), task_(task) {
  std::error_code ec;
  fs::create_directories(fs::path(dir_) / "learned_skills", ec);
  if (ec) throw std::runtime_error(dir_ + ": cannot create the workspace: " + ec.message());
  const fs::path meta = fs::path(dir_) / "workspace.json";
  WriteLock lock(dir_);
  remove_temp_files(dir_);  // no writer is mid-write while we hold the lock
  if (fs::exists(meta)) {
    auto j = json::parse(read(meta), nullptr, false);
    if (j.is_discarded() || !j.is_object()) throw std::runtime_error(meta.string() + ": not a workspace file");
    if (j.value("task", "") != task)
      throw std::runtime_error(dir_ + " is bound to task '" + j.value("task", "") + "', not '" + task +
                               "' (one workspace per task, or one shared with task \"\")");
    base_snapshot_ = j.value("base_snapshot_id", "");
  } else {
    char t[32];
    const std::time_t now = std::time(nullptr);
    std::strftime(t, sizeof t, "base_%Y%m%d_%H%M%S", std::gmtime(&now));
    base_snapshot_ = t;
    std::string err;
    if (!files::write_atomic(meta.string(),
                             json({{"task", task}, {"created_at", now_s()}, {"base_snapshot_id", base_snapshot_}}).dump(2) + "\n", &err))
      throw std::runtime_error(err);
  }
}

std::vector<skills::Skill> LearnedStore::learned() const {
  const fs::path root = fs::path(dir_) / "learned_skills";
  std::error_code ec;
  if (!fs::is_directory(root, ec) || fs::is_empty(root, ec)) return {};
  return skills::load_catalogue(std::vector<std::string>{root.string()});
}

std::vector<skills::Skill> LearnedStore::rewrites() const {
  const fs::path root = fs::path(dir_) / "active_skills";
  std::error_code ec;
  if (!fs::is_directory(root, ec) || fs::is_empty(root, ec)) return {};
  return skills::load_catalogue(std::vector<std::string>{root.string()});
}

std::vector<std::string> LearnedStore::roots() const {
  std::vector<std::string> r;
  std::error_code ec;
  if (fs::is_directory(fs::path(dir_) / "active_skills", ec) && !fs::is_empty(fs::path(dir_) / "active_skills", ec))
    r.push_back((fs::path(dir_) / "active_skills").string());
  return r;
}

int LearnedStore::current_version(const std::string& name, bool* rewrite) const {
  if (!paths::is_safe_name(name)) return 0;
  for (const bool rw : {false, true}) {
    const fs::path f = fs::path(dir_) / (rw ? "active_skills" : "learned_skills") / name / "SKILL.md";
    if (!fs::exists(f)) continue;
    if (rewrite) *rewrite = rw;
    try {
      return skills::load_skill(f.parent_path().string()).version;
    } catch (const std::exception&) { return 0; }
  }
  return 0;
}

std::vector<int> LearnedStore::versions(const std::string& name) const {
  std::vector<int> v;
  if (!paths::is_safe_name(name)) return v;  // never list a folder outside history/
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(fs::path(dir_) / "history" / name, ec)) {
    const std::string f = e.path().filename().string();
    if (f.size() > 4 && f[0] == 'v' && f.substr(f.size() - 3) == ".md") v.push_back(std::atoi(f.substr(1, f.size() - 4).c_str()));
  }
  std::sort(v.begin(), v.end());
  return v;
}

std::optional<std::string> LearnedStore::version_text(const std::string& name, int version) const {
  if (!paths::is_safe_name(name)) return std::nullopt;
  const fs::path f = fs::path(dir_) / "history" / name / ("v" + std::to_string(version) + ".md");
  if (!fs::exists(f)) return std::nullopt;
  return read(f);
}

// History first, then the current file: a crash between the two leaves the previous version current.
std::string LearnedStore::write_version(const std::string& name, bool rewrite, const std::string& text, int version, std::string* error) {
  // the model names its skills: the name is one folder under the workspace, or nothing is written
  if (const std::string why = paths::name_problem("learned skill name", name); !why.empty()) {
    *error = why;
    return "";
  }
  try {
    skills::parse_skill(text, name + "/SKILL.md", name);  // never write what the skill loader would refuse
  } catch (const std::exception& e) {
    *error = std::string("the rendered skill would not load: ") + e.what();
    return "";
  }
  const fs::path hist = fs::path(dir_) / "history" / name / ("v" + std::to_string(version) + ".md");
  const fs::path cur = fs::path(dir_) / (rewrite ? "active_skills" : "learned_skills") / name / "SKILL.md";
  if (!files::write_atomic(hist.string(), text, error) || !files::write_atomic(cur.string(), text, error)) return "";
  return cur.string();
}

void LearnedStore::append(const std::string& file, const json& line) const {
  const std::string path = (fs::path(dir_) / file).string();
  const std::string bytes = line.dump() + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error("cannot open " + path + ": " + std::strerror(errno));
  const ssize_t n = ::write(fd, bytes.data(), bytes.size());  // one write: an O_APPEND line is never interleaved
  const bool ok = n == static_cast<ssize_t>(bytes.size()) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) throw std::runtime_error("cannot append to " + path + ": " + std::strerror(errno));
}

json LearnedStore::apply(const Mutation& proposed, const GateVerdict& v, const std::string& episode_id, const skills::Skill* rewrite_base,
                         const std::string& origin) {
  WriteLock lock(dir_);
  json entry = {
      {"at", now_s()},
      {"episode_id", episode_id},
      {"origin", origin},
      {"proposal", proposed.to_json()},
      {"verdict",
       {{"accepted", v.accepted}, {"code", v.code}, {"reason", v.reason}, {"similar_to", v.similar_to}, {"similarity", v.similarity}}},
      {"base_snapshot_id", base_snapshot_}};
  const Mutation& m = v.final;
  if (v.accepted && m.decision_type != "no_change" && !paths::is_safe_name(m.target_skill)) {
    entry["verdict"]["accepted"] = false;
    entry["verdict"]["code"] = "bad_name";
    entry["verdict"]["reason"] = paths::name_problem("learned skill name", m.target_skill);
  } else if (v.accepted && m.decision_type != "no_change") {
    entry["applied"] = m.to_json();
    bool rw = false;
    const int before = current_version(m.target_skill, &rw);
    const int after = std::max(before, versions(m.target_skill).empty() ? 0 : versions(m.target_skill).back()) + 1;
    std::string text, err;
    try {
      if (m.decision_type == "rewrite") {
        if (!rewrite_base) throw std::runtime_error("no base skill to rewrite");
        text = render_rewrite(*rewrite_base, m, after, episode_id, base_snapshot_);
      } else if (m.decision_type == "disable") {
        const std::string cur = read(fs::path(dir_) / "learned_skills" / m.target_skill / "SKILL.md");
        const auto at = cur.find("\nstatus: active\n");
        if (at == std::string::npos) throw std::runtime_error("'" + m.target_skill + "' is not an active learned skill");
        text = cur;
        text.replace(at, 16, "\nstatus: disabled\n");
        const auto vpos = text.find("\nversion: ");
        if (vpos != std::string::npos) text.replace(vpos, text.find('\n', vpos + 1) - vpos, "\nversion: " + std::to_string(after));
      } else {
        text = render_learned(m, after, episode_id, base_snapshot_);
      }
    } catch (const std::exception& e) { err = e.what(); }
    const std::string file = err.empty() ? write_version(m.target_skill, m.decision_type == "rewrite", text, after, &err) : "";
    if (file.empty()) {
      entry["verdict"]["accepted"] = false;
      entry["verdict"]["code"] = "not_written";
      entry["verdict"]["reason"] = err;
      entry.erase("applied");
    } else {
      entry["before_version"] = before;
      entry["after_version"] = after;
      entry["file"] = file;
    }
  }
  append("audit.jsonl", entry);
  return entry;
}

std::string LearnedStore::bound_task(const std::string& dir) {
  auto j = json::parse(read(fs::path(dir) / "workspace.json"), nullptr, false);
  return j.is_object() ? j.value("task", "") : "";
}

std::string LearnedStore::recent_failures(const std::string& task, const std::string& mode, std::size_t last) const {
  std::vector<std::string> f;
  for (const auto& o : outcomes())
    if (o.value("task", "") == task && o.value("mode", "") == mode)
      f.push_back(o.value("success", false) ? "success" : o.value("failure", ""));
  std::string out;
  for (std::size_t i = f.size() > last ? f.size() - last : 0; i < f.size(); ++i) out += f[i] + " ";
  return out;
}

void LearnedStore::record_outcome(const std::string& episode_id, const std::string& task, const std::string& mode, bool success,
                                  const std::string& failure, const std::vector<AppliedSkill>& applied) {
  WriteLock lock(dir_);
  json a = json::array();
  for (const auto& s : applied) a.push_back({{"name", s.name}, {"version", s.version}});
  append("outcomes.jsonl", {{"at", now_s()},
                            {"episode_id", episode_id},
                            {"task", task},
                            {"mode", mode},
                            {"success", success},
                            {"failure", failure},
                            {"applied", a}});
}

std::vector<AppliedSkill> LearnedStore::retrieve(const std::string& task, const std::string& mode, const std::string& query,
                                                 std::size_t k) const {
  const auto q = tokens(task + " " + mode + " " + query);
  std::vector<AppliedSkill> out;
  for (const auto& s : learned()) {
    if (s.status == "disabled" || (s.source != "learned" && s.source != "overlay")) continue;
    auto has = [](const std::vector<std::string>& v, const std::string& x) {
      for (const auto& e : v)
        if (lower(e) == lower(x)) return true;
      return false;
    };
    if (!has(s.task_scope, task) || !has(s.run_mode_scope, mode)) continue;
    const auto t = tokens(s.trigger_condition);
    std::size_t shared = 0;
    for (const auto& w : t) shared += q.count(w);
    const double trig = t.empty() ? 0.5 : std::min(1.5 * static_cast<double>(shared), 6.0);
    out.push_back({s.name, s.version, 4.0 + trig + std::min(0.1 * s.version, 1.0)});
  }
  std::sort(out.begin(), out.end(),
            [](const AppliedSkill& a, const AppliedSkill& b) { return a.score != b.score ? a.score > b.score : a.name < b.name; });
  if (out.size() > k) out.resize(k);
  return out;
}

std::vector<std::pair<std::string, std::string>> LearnedStore::auto_disable(const std::string& task, const std::string& mode,
                                                                            std::size_t window, std::size_t min_each) {
  auto all = outcomes();
  std::vector<json> recent;
  for (const auto& o : all)
    if (o.value("task", "") == task && o.value("mode", "") == mode) recent.push_back(o);
  if (recent.size() > window) recent.erase(recent.begin(), recent.end() - static_cast<long>(window));
  std::vector<std::pair<std::string, std::string>> disabled;
  for (const auto& s : learned()) {
    if (s.status == "disabled") continue;
    std::size_t with = 0, with_ok = 0, without = 0, without_ok = 0;
    for (const auto& o : recent) {
      bool applied = false;
      for (const auto& a : o.value("applied", json::array())) applied = applied || a.value("name", "") == s.name;
      const bool ok = o.value("success", false);
      (applied ? with : without) += 1;
      (applied ? with_ok : without_ok) += ok ? 1 : 0;
    }
    if (with < min_each || without < min_each) continue;
    const double rw = static_cast<double>(with_ok) / with, rwo = static_cast<double>(without_ok) / without;
    if (rw >= rwo) continue;
    char why[160];
    std::snprintf(why, sizeof why, "outcome: %zu/%zu episodes succeeded with it, %zu/%zu without (last %zu of %s/%s)", with_ok, with,
                  without_ok, without, recent.size(), task.c_str(), mode.c_str());
    std::string err;
    if (disable(s.name, why, &err, "outcome")) disabled.emplace_back(s.name, why);
  }
  return disabled;
}

bool LearnedStore::disable(const std::string& name, const std::string& why, std::string* error, const std::string& origin) {
  if (const std::string bad = paths::name_problem("learned skill name", name); !bad.empty()) {
    *error = bad;
    return false;
  }
  Mutation m;
  m.decision_type = "disable";
  m.target_skill = name;
  m.reason = why;
  GateVerdict v;
  v.accepted = true;
  v.code = "ok";
  v.reason = why;
  v.final = m;
  const std::string cur = read(fs::path(dir_) / "learned_skills" / name / "SKILL.md");
  if (cur.find("\nstatus: active\n") == std::string::npos) {
    *error = "'" + name + "' is not an active learned skill";
    return false;
  }
  json e = apply(m, v, "", nullptr, origin);
  if (!e["verdict"].value("accepted", false)) {
    *error = e["verdict"].value("reason", "");
    return false;
  }
  return true;
}

bool LearnedStore::revert(const std::string& name, int version, std::string* error) {
  if (const std::string bad = paths::name_problem("learned skill name", name); !bad.empty()) {
    *error = bad;
    return false;
  }
  WriteLock lock(dir_);
  auto text = version_text(name, version);
  if (!text) {
    *error = "no version " + std::to_string(version) + " of '" + name + "' (versions: " + std::to_string(versions(name).size()) + ")";
    return false;
  }
  bool rw = false;
  const int before = current_version(name, &rw);
  const int after = versions(name).back() + 1;
  std::string t = *text;
  const auto vpos = t.find("\nversion: ");
  if (vpos != std::string::npos) t.replace(vpos, t.find('\n', vpos + 1) - vpos, "\nversion: " + std::to_string(after));
  if (write_version(name, rw, t, after, error).empty()) return false;
  append("audit.jsonl", {{"at", now_s()},
                         {"origin", "operator"},
                         {"command", "revert"},
                         {"target_skill", name},
                         {"restored_version", version},
                         {"before_version", before},
                         {"after_version", after}});
  return true;
}

std::vector<json> LearnedStore::audit(std::size_t* torn) const {
  std::vector<json> out;
  if (torn) *torn = 0;
  std::ifstream in(fs::path(dir_) / "audit.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_object())
      out.push_back(j);
    else if (torn)
      ++*torn;
  }
  return out;
}

std::vector<json> LearnedStore::outcomes() const {
  std::vector<json> out;
  std::ifstream in(fs::path(dir_) / "outcomes.jsonl");
  for (std::string line; std::getline(in, line);) {
    auto j = json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(j);
  }
  return out;
}

}  // namespace sm::evolution
