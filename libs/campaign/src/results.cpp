#include "spacemind/campaign/results.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <set>
#include <stdexcept>

namespace sm::campaign {

namespace {

double now_s() { return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count(); }

struct Stmt {
  sqlite3_stmt* s = nullptr;
  Stmt(sqlite3* db, const std::string& sql) {
    if (sqlite3_prepare_v2(db, sql.c_str(), -1, &s, nullptr) != SQLITE_OK)
      throw std::runtime_error(std::string("results database: ") + sqlite3_errmsg(db) + " in: " + sql);
  }
  ~Stmt() { sqlite3_finalize(s); }
  Stmt& bind(int i, const std::string& v) {
    sqlite3_bind_text(s, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Stmt& bind(int i, long long v) {
    sqlite3_bind_int64(s, i, v);
    return *this;
  }
  Stmt& bind(int i, double v) {
    if (std::isfinite(v))
      sqlite3_bind_double(s, i, v);
    else
      sqlite3_bind_null(s, i);
    return *this;
  }
  Stmt& null(int i) {
    sqlite3_bind_null(s, i);
    return *this;
  }
  int step() { return sqlite3_step(s); }
  std::string text(int i) const {
    auto p = sqlite3_column_text(s, i);
    return p ? reinterpret_cast<const char*>(p) : "";
  }
  bool is_null(int i) const { return sqlite3_column_type(s, i) == SQLITE_NULL; }
  long long integer(int i) const { return sqlite3_column_int64(s, i); }
  double real(int i) const { return sqlite3_column_double(s, i); }
};

const char* kColumns =
    "key, grp, round, repetition, ord, state, attempts, infra_attempts, args, summary, steps, timing, infra_error, folder, domain, "
    "started_at, finished_at, success, failure, task, satellite, mode, condition, tool_profile, distance_m, inspection_score, "
    "delta_v_used, steps_taken, overclaim, verdict_source, protocol";

Row read_row(const Stmt& q) {
  Row r;
  r.key = q.text(0);
  r.group = q.text(1);
  r.round = static_cast<int>(q.integer(2));
  r.repetition = static_cast<int>(q.integer(3));
  r.order = static_cast<std::size_t>(q.integer(4));
  r.state = q.text(5);
  r.attempts = static_cast<int>(q.integer(6));
  r.infra_attempts = static_cast<int>(q.integer(7));
  auto js = [&](int i) { return q.is_null(i) ? nlohmann::json() : nlohmann::json::parse(q.text(i), nullptr, false); };
  r.args = js(8);
  r.summary = js(9);
  r.steps = js(10);
  r.timing = js(11);
  r.infra_error = q.text(12);
  r.folder = q.text(13);
  r.domain = q.is_null(14) ? -1 : static_cast<int>(q.integer(14));
  r.started_at = q.real(15);
  r.finished_at = q.real(16);
  if (!q.is_null(17)) r.success = q.integer(17) != 0;
  r.failure = q.text(18);
  r.task = q.text(19);
  r.satellite = q.text(20);
  r.mode = q.text(21);
  r.condition = q.text(22);
  r.tool_profile = q.text(23);
  if (!q.is_null(24)) r.distance_m = q.real(24);
  if (!q.is_null(25)) r.inspection_score = q.real(25);
  if (!q.is_null(26)) r.delta_v_used = q.real(26);
  r.steps_taken = static_cast<int>(q.integer(27));
  r.overclaim = q.integer(28) != 0;
  r.verdict_source = q.is_null(29) ? "referee" : q.text(29);
  r.protocol = q.text(30);
  return r;
}

}  // namespace

ResultsDb::ResultsDb(const std::string& path) : path_(path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    std::string why = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw std::runtime_error(path + ": cannot open the results database: " + why);
  }
  sqlite3_busy_timeout(db_, 30000);  // parallel writers wait for each other, they do not fail
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=FULL");
  exec("CREATE TABLE IF NOT EXISTS meta (k TEXT PRIMARY KEY, v TEXT NOT NULL)");
  exec(
      "CREATE TABLE IF NOT EXISTS episodes (key TEXT PRIMARY KEY, grp TEXT NOT NULL, round INTEGER NOT NULL, repetition INTEGER NOT NULL, "
      "ord INTEGER NOT NULL UNIQUE, state TEXT NOT NULL CHECK (state IN ('pending','running','done','infra_failed')), "
      "attempts INTEGER NOT NULL DEFAULT 0, infra_attempts INTEGER NOT NULL DEFAULT 0, args TEXT NOT NULL, summary TEXT, steps TEXT, "
      "timing TEXT, infra_error TEXT, folder TEXT, domain INTEGER, started_at REAL, finished_at REAL, success INTEGER, failure TEXT, "
      "task TEXT, satellite TEXT, mode TEXT, condition TEXT, tool_profile TEXT, distance_m REAL, inspection_score REAL, "
      "delta_v_used REAL, steps_taken INTEGER, overclaim INTEGER, verdict_source TEXT, protocol TEXT)");
  // a database from before verdict sources (referee | operator | none) or protocols (paper |
  // spacemind): the column is added
  std::set<std::string> columns;
  {
    Stmt q(db_, "PRAGMA table_info(episodes)");
    while (q.step() == SQLITE_ROW) columns.insert(q.text(1));
  }
  for (const char* c : {"verdict_source", "protocol"})
    if (!columns.count(c)) exec(std::string("ALTER TABLE episodes ADD COLUMN ") + c + " TEXT");
  // every host that opened the file: SQLite's WAL needs one host (shared memory), so a campaign's
  // database is opened by its runner's host only; a second host here says something broke that rule
  exec("CREATE TABLE IF NOT EXISTS opened_by (host TEXT PRIMARY KEY, first_at REAL NOT NULL, last_at REAL NOT NULL)");
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) std::snprintf(host, sizeof host, "unknown");
  Stmt q(db_, "INSERT INTO opened_by (host, first_at, last_at) VALUES (?, ?, ?) ON CONFLICT(host) DO UPDATE SET last_at=excluded.last_at");
  q.bind(1, std::string(host)).bind(2, now_s()).bind(3, now_s());
  q.step();
}

std::vector<std::string> ResultsDb::opened_by() const {
  std::vector<std::string> out;
  Stmt q(db_, "SELECT host FROM opened_by ORDER BY first_at");
  while (q.step() == SQLITE_ROW) out.push_back(q.text(0));
  return out;
}

ResultsDb::~ResultsDb() { sqlite3_close(db_); }

void ResultsDb::exec(const std::string& sql) const {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    std::string why = err ? err : "unknown error";
    sqlite3_free(err);
    throw std::runtime_error(path_ + ": " + why + " in: " + sql);
  }
}

std::string ResultsDb::register_campaign(const Campaign& c, const nlohmann::json& provenance) {
  exec("BEGIN IMMEDIATE");
  try {
    {
      Stmt q(db_, "SELECT v FROM meta WHERE k='campaign'");
      if (q.step() == SQLITE_ROW) {
        auto old = nlohmann::json::parse(q.text(0), nullptr, false);
        if (!old.is_discarded() && old.value("name", "") != c.name) {
          exec("ROLLBACK");
          return "this database holds campaign '" + old.value("name", "") + "', not '" + c.name + "'";
        }
      }
    }
    for (const auto& e : c.episodes) {
      nlohmann::json args(e.args);
      Stmt q(db_, "SELECT args, ord FROM episodes WHERE key=?");
      q.bind(1, e.key);
      if (q.step() == SQLITE_ROW) {
        if (nlohmann::json::parse(q.text(0), nullptr, false) != args || static_cast<std::size_t>(q.integer(1)) != e.order) {
          exec("ROLLBACK");
          return "episode " + e.key + " differs from the one this database holds (the campaign file changed; run it into a new --out)";
        }
        continue;
      }
      Stmt ins(db_, "INSERT INTO episodes (key, grp, round, repetition, ord, state, args) VALUES (?,?,?,?,?,'pending',?)");
      ins.bind(1, e.key).bind(2, e.group).bind(3, static_cast<long long>(e.round)).bind(4, static_cast<long long>(e.repetition));
      ins.bind(5, static_cast<long long>(e.order)).bind(6, args.dump());
      if (ins.step() != SQLITE_DONE) throw std::runtime_error(path_ + ": " + sqlite3_errmsg(db_));
    }
    {
      Stmt n(db_, "SELECT COUNT(*) FROM episodes");
      n.step();
      if (static_cast<std::size_t>(n.integer(0)) != c.episodes.size()) {
        exec("ROLLBACK");
        return "this database holds episodes the campaign file no longer has (the file changed; run it into a new --out)";
      }
    }
    nlohmann::json m = {{"name", c.name},
                        {"file", c.file},
                        {"file_hash", c.file_hash},
                        {"layout", c.layout},
                        {"description", c.description},
                        {"episodes", c.episodes.size()},
                        {"axes", c.axes},
                        {"deployment", c.deployment},
                        {"evolution", c.needs_evolution},
                        {"operator", c.operator_script}};
    Stmt up(db_, "INSERT OR REPLACE INTO meta (k, v) VALUES ('campaign', ?)");
    up.bind(1, m.dump());
    up.step();
    Stmt pv(db_, "INSERT OR REPLACE INTO meta (k, v) VALUES ('provenance', ?)");
    pv.bind(1, provenance.dump());
    pv.step();
    exec("COMMIT");
  } catch (...) {
    sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
    throw;
  }
  return "";
}

nlohmann::json ResultsDb::meta() const {
  nlohmann::json out = nlohmann::json::object();
  Stmt q(db_, "SELECT k, v FROM meta");
  while (q.step() == SQLITE_ROW) out[q.text(0)] = nlohmann::json::parse(q.text(1), nullptr, false);
  return out;
}

namespace {
const char* kReady =
    "state='pending' AND NOT EXISTS (SELECT 1 FROM episodes p WHERE p.grp=e.grp AND p.round>0 AND p.round<e.round "
    "AND p.state IN ('pending','running'))";
}

std::optional<Row> ResultsDb::claim_next(const std::string& folder_root, int domain) {
  Stmt q(db_, std::string("UPDATE episodes SET state='running', attempts=attempts+1, started_at=?, domain=?, folder=?||'/'||key "
                          "WHERE key=(SELECT key FROM episodes e WHERE ") +
                  kReady + " ORDER BY ord LIMIT 1) RETURNING " + kColumns);
  q.bind(1, now_s()).bind(2, static_cast<long long>(domain)).bind(3, folder_root);
  if (q.step() != SQLITE_ROW) return std::nullopt;
  return read_row(q);
}

void ResultsDb::finish(const std::string& key, const nlohmann::json& s, const nlohmann::json& steps, const nlohmann::json& timing) {
  auto num = [&](const char* k) { return s.contains(k) && s[k].is_number() ? s[k].get<double>() : NAN; };
  auto str = [&](const char* k) { return s.contains(k) && s[k].is_string() ? s[k].get<std::string>() : std::string(); };
  Stmt q(db_,
         "UPDATE episodes SET state='done', summary=?, steps=?, timing=?, finished_at=?, success=?, failure=?, task=?, satellite=?, "
         "mode=?, condition=?, tool_profile=?, distance_m=?, inspection_score=?, delta_v_used=?, steps_taken=?, overclaim=?, "
         "verdict_source=?, "
         "protocol=? "
         "WHERE key=?");
  q.bind(1, s.dump()).bind(2, steps.dump()).bind(3, timing.dump()).bind(4, now_s());
  q.bind(5, static_cast<long long>(s.value("success", false) ? 1 : 0)).bind(6, str("failure"));
  q.bind(7, str("task")).bind(8, str("satellite")).bind(9, str("mode")).bind(10, str("condition")).bind(11, str("tool_profile"));
  q.bind(12, num("final_surface_distance_m")).bind(13, num("inspection_score")).bind(14, num("delta_v_used"));
  q.bind(15, static_cast<long long>(s.value("steps", 0))).bind(16, static_cast<long long>(s.value("overclaim", false) ? 1 : 0));
  q.bind(17, s.value("verdict_source", std::string("referee")));
  if (s.contains("protocol") && s["protocol"].is_string())
    q.bind(18, s["protocol"].get<std::string>());
  else
    q.null(18);  // a summary from before protocols were recorded
  q.bind(19, key);
  if (q.step() != SQLITE_DONE) throw std::runtime_error(path_ + ": " + sqlite3_errmsg(db_));
}

void ResultsDb::infra_failure(const std::string& key, const std::string& why, int max_attempts) {
  Stmt q(db_,
         "UPDATE episodes SET infra_attempts=infra_attempts+1, infra_error=?, finished_at=?, "
         "state=CASE WHEN infra_attempts+1 >= ? THEN 'infra_failed' ELSE 'pending' END WHERE key=?");
  q.bind(1, why).bind(2, now_s()).bind(3, static_cast<long long>(max_attempts)).bind(4, key);
  q.step();
}

void ResultsDb::release(const std::string& key) {
  Stmt q(db_, "UPDATE episodes SET state='pending', attempts=MAX(attempts-1,0) WHERE key=? AND state='running'");
  q.bind(1, key);
  q.step();
}

std::vector<Row> ResultsDb::rows() const {
  std::vector<Row> out;
  Stmt q(db_, std::string("SELECT ") + kColumns + " FROM episodes ORDER BY ord");
  while (q.step() == SQLITE_ROW) out.push_back(read_row(q));
  return out;
}

std::vector<Row> ResultsDb::running() const {
  std::vector<Row> out;
  Stmt q(db_, std::string("SELECT ") + kColumns + " FROM episodes WHERE state='running' ORDER BY ord");
  while (q.step() == SQLITE_ROW) out.push_back(read_row(q));
  return out;
}

Counts ResultsDb::counts() const {
  Counts c;
  Stmt q(db_, "SELECT state, COUNT(*), SUM(COALESCE(success,0)) FROM episodes GROUP BY state");
  while (q.step() == SQLITE_ROW) {
    const std::string st = q.text(0);
    const auto n = static_cast<std::size_t>(q.integer(1));
    c.total += n;
    if (st == "pending") c.pending = n;
    if (st == "running") c.running = n;
    if (st == "done") c.done = n, c.successes = static_cast<std::size_t>(q.integer(2));
    if (st == "infra_failed") c.infra_failed = n;
  }
  return c;
}

}  // namespace sm::campaign
