#include "execution_model.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace sm::control {

double modelled_execution_s(const ExecutionModel& m, const Vec& d, double dyaw_deg) {
  return motion::modelled_duration_s(motion::plan(d.x, d.y, dyaw_deg * M_PI / 180.0, m.speeds), m.speeds, m.latency_s);
}

std::optional<std::string> planar_problem(const Vec& d, const Vec& r) {
  if (d.z == 0 && r.x == 0 && r.y == 0) return std::nullopt;
  char b[320];
  std::snprintf(b, sizeof b,
                "Refused: this robot moves in the plane only (forward dx, lateral dy, yaw dyaw); it cannot execute "
                "dz=%.3f m, dpitch=%.3f deg, droll=%.3f deg. Nothing was sent. Send the motion again with dz, dpitch "
                "and droll set to 0.",
                d.z, r.x, r.y);
  return std::string(b);
}

Approval parse_approval(const std::string& t) {
  if (t == "none") return Approval::None;
  if (t == "each") return Approval::Each;
  if (t == "translations") return Approval::Translations;
  throw std::invalid_argument("approval must be each, translations or none, not '" + t + "'");
}

bool needs_approval(Approval a, const Vec& d, const Vec& r) {
  const bool translates = d.x != 0 || d.y != 0 || d.z != 0;
  const bool rotates = r.x != 0 || r.y != 0 || r.z != 0;
  switch (a) {
    case Approval::None: return false;
    case Approval::Each: return translates || rotates;
    case Approval::Translations: return translates;
  }
  return true;
}

std::string motion_summary(const Vec& d, const Vec& r) {
  std::string out;
  char b[48];
  auto add = [&](const char* name, double v, const char* unit, const char* f) {
    if (v == 0) return;
    std::snprintf(b, sizeof b, f, name, v, unit);
    out += (out.empty() ? "" : ", ") + std::string(b);
  };
  add("dx", d.x, "m", "%s %+.3f %s");
  add("dy", d.y, "m", "%s %+.3f %s");
  add("dz", d.z, "m", "%s %+.3f %s");
  add("dpitch", r.x, "deg", "%s %+.1f %s");
  add("droll", r.y, "deg", "%s %+.1f %s");
  add("dyaw", r.z, "deg", "%s %+.1f %s");
  return out.empty() ? "no motion" : out;
}

}  // namespace sm::control
