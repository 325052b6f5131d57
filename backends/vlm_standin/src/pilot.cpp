#include "pilot.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <regex>
#include <set>
#include <sstream>

#include "pilot_parts.hpp"
#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"
#include "spacemind/vlm/json_text.hpp"

namespace sm::standin {

const char* to_string(CallType t) {
  switch (t) {
    case CallType::Decision: return "decision";
    case CallType::React: return "react";
    case CallType::Plan: return "plan";
    case CallType::Select: return "select";
    case CallType::Route: return "route";
    case CallType::Reflect: return "reflect";
    case CallType::Report: return "report";
    case CallType::Score: return "score";
    case CallType::Summary: return "summary";
    case CallType::Text: return "text";
  }
  return "?";
}

View look(const std::string& bytes, double hfov_deg) {
  View v;
  cv::Mat bgr;
  auto into_mat = [&bgr](int w, int h) {
    bgr.create(h, w, CV_8UC3);
    return bgr.data;
  };
  if (!codec::decode_png_into(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size(), into_mat, nullptr,
                              codec::PixelOrder::bgr) &&
      !bytes.empty()) {  // JPEG and the rest
    std::vector<unsigned char> buf(bytes.begin(), bytes.end());
    bgr = cv::imdecode(buf, cv::IMREAD_COLOR);
  }
  if (bgr.empty()) return v;
  v.decoded = true;
  cv::Mat grey, mask;
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  mask = grey > 12;  // lit surface against the black sky
  const int n = cv::countNonZero(mask);
  if (n < 12) return v;
  v.visible = true;
  cv::Rect box = cv::boundingRect(mask);
  cv::Moments m = cv::moments(mask, true);
  const double cu = m.m10 / m.m00, cv_ = m.m01 / m.m00;
  const double f = (bgr.cols / 2.0) / std::tan(hfov_deg * M_PI / 360.0);
  v.az_deg = std::atan2(cu - bgr.cols / 2.0, f) * 180 / M_PI;
  v.el_deg = -std::atan2(cv_ - bgr.rows / 2.0, f) * 180 / M_PI;
  v.width_frac = static_cast<double>(box.width) / bgr.cols;
  v.height_frac = static_cast<double>(box.height) / bgr.rows;
  v.area_frac = static_cast<double>(n) / (static_cast<double>(bgr.cols) * bgr.rows);
  v.touches_edge = box.x <= 0 || box.y <= 0 || box.x + box.width >= bgr.cols || box.y + box.height >= bgr.rows;
  cv::Scalar mean = cv::mean(bgr, mask);
  v.mean_b = mean[0];
  v.mean_g = mean[1];
  v.mean_r = mean[2];
  return v;
}

Prompt parse_request(const json& body) {
  Prompt p;
  if (body.contains("messages") && body["messages"].is_array())
    for (const auto& m : body["messages"]) {
      if (!m.is_object()) continue;
      const std::string role = m.value("role", "");
      std::string& dst = role == "system" ? p.system : p.text;
      const json& c = m.contains("content") ? m["content"] : json();
      if (c.is_string())
        dst += c.get<std::string>() + "\n";
      else if (c.is_array())
        for (const auto& part : c) {
          if (!part.is_object()) continue;
          if (part.value("type", "") == "text" && part.contains("text") && part["text"].is_string())
            dst += part["text"].get<std::string>() + "\n";
          if (part.value("type", "") == "image_url" && part.contains("image_url")) {
            std::string url = part["image_url"].is_object()   ? part["image_url"].value("url", "")
                              : part["image_url"].is_string() ? part["image_url"].get<std::string>()
                                                              : "";
            auto comma = url.find(',');
            if (url.rfind("data:", 0) != 0 || comma == std::string::npos) continue;
            // a data URL that is not base64 is an image the pilot cannot see (it does not guess)
            if (auto bytes = codec::base64_decode_string(std::string_view(url).substr(comma + 1), nullptr))
              p.images.push_back(std::move(*bytes));
          }
        }
    }
  if (body.contains("tools") && body["tools"].is_array())
    for (const auto& t : body["tools"]) {
      const json& f = t.contains("function") ? t["function"] : t;
      if (f.is_object() && f.contains("name") && f["name"].is_string()) p.tools.push_back(f["name"]);
    }
  if (body.contains("response_format") && body["response_format"].is_object()) {
    const json& rf = body["response_format"];
    if (rf.contains("json_schema") && rf["json_schema"].is_object()) p.schema_name = rf["json_schema"].value("name", "");
  }
  return p;
}

namespace {}  // namespace

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

namespace {

std::optional<double> find_number(const std::string& text, const std::regex& re) {
  std::smatch m;
  // the last occurrence wins: the current observation comes after memory
  std::optional<double> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator(); ++it) out = std::stod((*it)[1].str());
  (void)m;
  return out;
}

double clamp(double v, double lim) { return std::max(-lim, std::min(lim, v)); }
int count_of(const std::string& hay, const std::string& needle) {
  int n = 0;
  for (std::size_t pos = 0; (pos = hay.find(needle, pos)) != std::string::npos; pos += needle.size()) ++n;
  return n;
}

// Each call its own buffer: the server answers on several threads at once.
template <class... A>
std::string fmt(const char* f, A... a) {
  char buf[512];
  std::snprintf(buf, sizeof buf, f, a...);
  return buf;
}

// The user text without the memory block: the task and the current observation.
std::string current_part(const std::string& text) {
  auto pos = text.find("Mission:");
  return pos == std::string::npos ? text : text.substr(pos);
}

std::string colour_name(const View& v) {
  double r = v.mean_r, g = v.mean_g, b = v.mean_b;
  double mx = std::max({r, g, b}), mn = std::min({r, g, b});
  if (mx - mn < 20) return mx > 170 ? "white/silver" : "grey";
  if (r >= g && r >= b) return g > 0.7 * r ? "gold" : "red";
  if (b >= r && b >= g) return "blue";
  return "green";
}

Action motion(double dx, double dy, double dz, std::string reason) {
  return {"set_position", {{"dx", r2(dx)}, {"dy", r2(dy)}, {"dz", r2(dz)}}, std::move(reason)};
}
Action turn(double dpitch, double dyaw, std::string reason) {
  return {"set_attitude", {{"dpitch", r2(dpitch)}, {"droll", 0.0}, {"dyaw", r2(dyaw)}}, std::move(reason)};
}
Action terminate(std::string reason) { return {"terminate_navigation", {{"reason", reason}}, reason}; }

// Words for a segmentation part class, singular and plural.
std::pair<std::string, std::string> part_words(const std::string& cls) {
  static const std::map<std::string, std::pair<std::string, std::string>> w = {
      {"solar_panel", {"solar array wing", "solar array wings"}},
      {"omni_antenna", {"omni antenna", "omni antennas"}},
      {"dish_antenna", {"high-gain dish antenna", "high-gain dish antennas"}},
      {"payload", {"payload instrument", "payload instruments"}},
      {"thruster", {"thruster", "thrusters"}},
      {"adapter_ring", {"adapter ring", "adapter rings"}},
      {"rtg", {"RTG", "RTGs"}},
      {"heat_shield", {"heat shield", "heat shields"}},
      {"boom", {"boom", "booms"}},
      {"body", {"bus", "bus sections"}}};
  auto it = w.find(cls);
  return it != w.end() ? it->second : std::make_pair(cls, cls + "s");
}

// The segmentation class a knowledge-base component phrase is about ("two deployable solar array
// wings" -> solar_panel), and the count it states (-1: none).
std::pair<std::string, int> stated_part(const std::string& phrase) {
  const std::string l = lower(phrase);
  static const std::vector<std::pair<std::string, std::string>> keys = {
      {"solar", "solar_panel"}, {"dish", "dish_antenna"}, {"high-gain", "dish_antenna"}, {"antenna", "omni_antenna"},
      {"thruster", "thruster"}, {"ring", "adapter_ring"}, {"thermoelectric", "rtg"},     {"heat shield", "heat_shield"}};
  std::string cls;
  for (const auto& [k, c] : keys)
    if (has(l, k)) {
      cls = c;
      break;
    }
  // a count, never a size: "2 wings" and "two wings" are 2, "a 2.1 m dish" is one dish
  static const std::vector<std::pair<std::regex, int>> numbers = [] {
    std::vector<std::pair<std::regex, int>> out;
    for (auto [w, v] : std::vector<std::pair<std::string, int>>{{"two", 2}, {"three", 3}, {"four", 4}})
      out.emplace_back(std::regex("\\b" + w + "\\b"), v);
    for (auto [w, v] : std::vector<std::pair<std::string, int>>{{"2", 2}, {"3", 3}, {"4", 4}})
      out.emplace_back(std::regex("(^|[^0-9.])" + w + "(?![0-9.])(?!\\s*(m|cm|mm|km|kg|w|u)\\b)"), v);
    return out;
  }();
  int n = -1;
  for (const auto& [re, v] : numbers)
    if (std::regex_search(l, re)) n = v;
  return {cls, n};
}

}  // namespace

std::string inspection_report(const Prompt& p, const View& v) {
  // what the knowledge base told us and what part_segmentation counted (both in the memory text),
  // plus what the image shows; a part the mission says it has twice and the segmentation shows once
  // is reported missing
  std::smatch m;
  std::string type = "unidentified spacecraft", mission = "not known", known;
  static const std::regex kb(R"(([A-Za-z0-9_\-]+): ([^.:>]+)\. Mission: ([^.]+)\.[^\n]*?Known components: ([^\n]*?)\.(\s|$))");
  if (std::regex_search(p.text, m, kb)) type = m[2].str(), mission = m[3].str(), known = m[4].str();
  std::map<std::string, int> seen;
  static const std::regex regions(R"(visible part regions: ([a-z_]+ [0-9]+(?:, [a-z_]+ [0-9]+)*))");
  std::string last;
  for (auto it = std::sregex_iterator(p.text.begin(), p.text.end(), regions); it != std::sregex_iterator(); ++it) last = (*it)[1].str();
  static const std::regex one(R"(([a-z_]+) ([0-9]+))");
  for (auto it = std::sregex_iterator(last.begin(), last.end(), one); it != std::sregex_iterator(); ++it)
    seen[(*it)[1].str()] = std::stoi((*it)[2].str());
  std::string components, damage;
  if (!seen.empty()) {
    for (const auto& [cls, n] : seen) {
      if (cls == "body") continue;
      const auto [one_word, many] = part_words(cls);
      components += (components.empty() ? "" : "; ") + std::to_string(n) + " " + (n == 1 ? one_word : many);
    }
    std::istringstream in(known);
    for (std::string item; std::getline(in, item, ';');) {
      const auto [cls, stated] = stated_part(item);
      if (cls.empty() || stated < 0) continue;
      const int got = seen.count(cls) ? seen.at(cls) : 0;
      if (got < stated)
        damage += (damage.empty() ? "" : "; ") + std::string("only ") + std::to_string(got) + " of the " + std::to_string(stated) + " " +
                  part_words(cls).second + " the mission lists are there (the others are missing)";
    }
  } else {
    components = known.empty() ? "parts not identified" : known;
  }
  return "Type: " + type + ". Components: " + components + ". Appearance: " + colour_name(v) + " body, " +
         (v.width_frac > v.height_frac * 1.3 ? "wider than tall (deployed panels)" : "compact") + ". Function: " + mission +
         ". Status: " + (damage.empty() ? "intact, no visible damage or debris." : "damaged: " + damage + ".");
}

CallType classify(const Prompt& p) {
  const std::string s = p.schema_name;
  if (s == "skill_route") return CallType::Route;
  if (s == "prospective_plan") return CallType::Plan;
  if (s == "prospective_selection") return CallType::Select;
  if (s == "skill_mutation") return CallType::Reflect;
  if (s == "inspection_report") return CallType::Report;
  if (s == "inspection_score") return CallType::Score;
  const std::string sys = lower(p.system), txt = lower(p.text);
  if (!p.tools.empty()) return has(sys, "begin skill mode-react") ? CallType::React : CallType::Decision;
  if (has(sys, "skill gateway")) return CallType::Route;
  if (has(sys, "condense the older steps")) return CallType::Summary;
  if (has(sys, "reflector") || has(txt, "episode summary")) return CallType::Reflect;
  if (has(sys, "evaluator") && has(txt, "diagnosis")) return CallType::Score;
  if (has(sys, "inspection report") || has(txt, "inspection report")) return CallType::Report;
  if (has(txt, "\"candidates\"") && has(txt, "select")) return CallType::Select;
  if (has(sys, "begin skill mode-prospective-planner") || has(txt, "three candidate")) return CallType::Plan;
  if (has(sys, "begin skill mode-prospective-selector") || has(txt, "select one action")) return CallType::Select;
  return CallType::Text;
}

// No LiDAR text: the distance judged by the target's apparent size (decide()'s last resort).
// Exposure, as the paper's Example 2 has it: a frame whose lit target is very dark is measured with
// image_bright, and image_bright's verdict in the memory (the last step) is acted on with
// set_exposure, 2 EV at a time from the exposure the memory says was last set. Only the pixels and
// the tool results in the prompt; at most three corrections an episode.
static std::optional<Action> correct_exposure(const Prompt& p, const View& v) {
  const double lum = 0.299 * v.mean_r + 0.587 * v.mean_g + 0.114 * v.mean_b;
  // image_bright's own limit, as its description says; a bright target is still one to fly by
  // (the shipped targets at nominal exposure reach 190 and more), so only a dark one is corrected
  if (!v.visible || lum >= 50) return std::nullopt;
  if (count_of(p.text, "set_exposure {") >= 3) return std::nullopt;
  std::string last;  // the memory's newest step
  {
    std::istringstream in(p.text);
    bool recent = false;
    for (std::string line; std::getline(in, line);) {
      if (line.rfind("Recent steps:", 0) == 0) recent = true;
      if (recent && line.rfind("Step ", 0) == 0) last = line;
    }
  }
  const bool measured = has(last, "image_bright {") && (has(last, "Too dark") || has(last, "Too bright"));
  if (!measured)
    return Action{"image_bright", json::object(),
                  fmt("The target looks very dark in this frame (mean %.0f of 255); measuring the brightness before judging it.", lum)};
  double ev = 0;
  static const std::regex set_re(R"(set_exposure \{"exposure_value":(-?[0-9]+(?:\.[0-9]+)?)\})");
  for (auto it = std::sregex_iterator(p.text.begin(), p.text.end(), set_re); it != std::sregex_iterator(); ++it) ev = std::stod((*it)[1]);
  const double next = std::clamp(ev + (has(last, "Too dark") ? 2.0 : -2.0), -3.0, 3.0);
  if (next == ev) return std::nullopt;  // at the end of the range: fly with what there is
  return Action{"set_exposure",
                {{"exposure_value", next}},
                fmt("image_bright says the frame is %s; setting the exposure from %.1f to %.1f EV.",
                    has(last, "Too dark") ? "too dark" : "too bright", ev, next)};
}

static Action by_apparent_size(const Prompt& p, const View& v, bool inspect, double hold, const PilotOptions& o) {
  // The base policy's documented weakness: it stops
  // when the target spans 60% of the image width, which for a large target (Huygens) is still out
  // of the hold band. It fixes that only by reading a learned rule in its prompt that says how much
  // of the image width the target must fill ("... fills at least N% of the image width").
  double goal_width = inspect ? 0.45 : 0.6;
  static const std::regex learned_width(R"(fills at least ([0-9]{2})% of the image width)");
  std::smatch lw;
  if (!inspect && std::regex_search(p.system, lw, learned_width)) goal_width = std::stod(lw[1]) / 100.0;
  // A step table in the skills ("Step table (...): under 35% -> 0.20 m; 35-45% -> 0.10 m; ...; over
  // 50% -> stop."), as the lab's navigation policy gives one: its steps and its stop width win.
  std::vector<std::pair<double, double>> table;  // upper width bound (fraction), step (m)
  std::smatch st;
  static const std::regex table_re(R"(Step table[^:\n]*:([^\n]*))");
  if (std::regex_search(p.system, st, table_re)) {
    const std::string row = st[1].str();
    static const std::regex under(R"(under ([0-9]+)% -> ([0-9.]+) m)"), band(R"(([0-9]+)-([0-9]+)% -> ([0-9.]+) m)"),
        over(R"(over ([0-9]+)% -> stop)");
    std::smatch m;
    if (std::regex_search(row, m, under)) table.push_back({std::stod(m[1]) / 100, std::stod(m[2])});
    for (auto it = std::sregex_iterator(row.begin(), row.end(), band); it != std::sregex_iterator(); ++it)
      table.push_back({std::stod((*it)[2]) / 100, std::stod((*it)[3])});
    if (std::regex_search(row, m, over) && !inspect) goal_width = std::stod(m[1]) / 100;
    std::sort(table.begin(), table.end());
  }
  if (v.width_frac >= goal_width || (v.touches_edge && v.area_frac > 0.3)) {
    if (inspect) return terminate(inspection_report(p, v));
    return terminate(
        fmt("Target fills %.0f%% of the image width and is centred: holding about %.1f m in front of it.", v.width_frac * 100, hold));
  }
  double dx = v.width_frac < 0.15 ? 2.0 : v.width_frac < 0.35 ? 1.0 : 0.4;
  for (const auto& [upto, step] : table)
    if (v.width_frac < upto) {
      dx = step;
      break;
    }
  if (!table.empty() && v.width_frac >= table.back().first) dx = table.back().second;
  // The operator denied the last motion (the memory's newest step says so): half the step, and say why.
  std::string newest;
  if (auto recent = p.text.rfind("Recent steps:"); recent != std::string::npos) {
    std::istringstream in(p.text.substr(recent + 13));
    for (std::string line; std::getline(in, line);) {
      if (line.empty() && newest.empty()) continue;  // the newline after the heading
      if (line.empty() || line.rfind("Step ", 0) != 0) break;
      newest = line;
    }
  }
  if (has(newest, "set_position") && has(newest, "Denied by the operator")) {
    dx = r2(std::max(0.01, dx / 2));
    return motion(std::min(dx, o.max_translation_m), 0, 0,
                  fmt("The operator denied my last move; the target spans %.0f%% of the image width, so I try a smaller step of %.2f m.",
                      v.width_frac * 100, dx));
  }
  return motion(std::min(dx, o.max_translation_m), 0, 0,
                fmt("No range reading; the target spans %.0f%% of the image width, approaching %.2f m.", v.width_frac * 100, dx));
}

Action decide(const Prompt& p, const PilotOptions& o) {
  std::set<std::string> tools(p.tools.begin(), p.tools.end());
  const bool any_tools = !tools.empty();  // planner calls list no tools; assume the navigation set
  auto offered = [&](const std::string& t) { return !any_tools || tools.count(t) > 0; };
  const std::string now = current_part(p.text);
  const std::string lnow = lower(now);
  View v = p.images.empty() ? View{} : look(p.images[0], o.hfov_deg);
  static const std::regex range_re(R"(nearest surface distance=([0-9]+(?:\.[0-9]+)?)m)");
  static const std::regex hold_re(R"(about ([0-9]+(?:\.[0-9]+)?) m)");
  std::optional<double> range = find_number(now, range_re);
  double hold = find_number(now, hold_re).value_or(2.0);
  const bool inspect = has(lnow, "inspect");
  const bool above = has(lnow, "above") && has(lnow, "fly");
  const bool must_move = has(lnow, "must move");
  // a planar robot (the task says so, or control refused a pitch): turn in yaw only
  const bool planar = has(lnow, "planar") || has(p.text, "moves in the plane only");
  if (inspect) hold = 4.0;

  if (!v.decoded) return motion(0, 0, 0, "No readable image in this observation; holding position and waiting for a new frame.");
  if (offered("image_bright") && offered("set_exposure"))
    if (auto a = correct_exposure(p, v)) return *a;
  if (!v.visible) {
    if (range && *range < hold)
      return motion(-1.0, 0, 0, fmt("Target not visible but LiDAR sees a surface at %.2f m; backing off.", *range));
    int turns = count_of(p.text, "set_attitude");
    if (turns >= 16 && offered("terminate_navigation")) return terminate("Target lost: not found after a full turn of searching.");
    return turn(0, std::min(25.0, o.max_rotation_deg), "Target not in view; turning right to search for it.");
  }
  const double tol = 3.0;
  if (std::fabs(v.az_deg) > tol || (!planar && std::fabs(v.el_deg) > tol))
    return turn(planar ? 0.0 : clamp(v.el_deg, o.max_rotation_deg), clamp(v.az_deg, o.max_rotation_deg),
                fmt("Target visible %s of centre (azimuth %.1f deg, elevation %.1f deg); turning to centre it.",
                    v.az_deg > 0 ? "right" : "left", v.az_deg, v.el_deg));
  if (above) {
    // orbit in the vertical plane: climb along body -z, re-centre by pitching down; the pitch
    // turned so far (from the memory text) is the arc flown
    double pitched = 0;
    static const std::regex net(R"(net dpitch (-?[0-9]+(?:\.[0-9]+)?) deg)");
    static const std::regex one(R"(set_attitude \{"dpitch":(-?[0-9]+(?:\.[0-9]+)?))");
    for (auto it = std::sregex_iterator(p.text.begin(), p.text.end(), net); it != std::sregex_iterator(); ++it)
      pitched += std::stod((*it)[1]);
    auto recent = p.text.find("Recent steps:");
    if (recent != std::string::npos)
      for (auto it = std::sregex_iterator(p.text.begin() + static_cast<long>(recent), p.text.end(), one); it != std::sregex_iterator();
           ++it)
        pitched += std::stod((*it)[1]);
    if (range && *range > 4.5)
      return motion(std::min(*range - 3.5, o.max_translation_m), 0, 0,
                    fmt("Centred, %.2f m away; closing to about 3.5 m before climbing.", *range));
    if (range && *range < 2.5) return motion(-1.0, 0, 0, fmt("Only %.2f m from the surface; backing off before climbing.", *range));
    if (pitched <= -80)
      return terminate(fmt("Above the target, looking down at it: pitched %.0f deg while climbing around it, range %.2f m.", pitched,
                           range.value_or(-1)));
    return motion(0, 0, -1.5, fmt("Centred; climbing (dz < 0) around the target, %.0f deg of the arc flown.", -pitched));
  }
  if (range) {
    const double err = *range - hold;
    if (std::fabs(err) <= 0.3) {
      if (inspect) {
        if (offered("knowledge_base") && !has(p.text, "knowledge_base {") && !has(p.text, "Known components") && !must_move)
          return {"knowledge_base", json::object(), "At inspection distance; asking the knowledge base what this target should carry."};
        if (offered("part_segmentation") && !has(p.text, "part_segmentation {") && !has(p.text, "visible part regions") && !must_move)
          return {"part_segmentation", json::object(), "Counting the parts I can see in the segmentation before reporting."};
        return terminate(inspection_report(p, v));
      }
      return terminate(
          fmt("Holding about %.1f m from the target's nearest surface (LiDAR %.2f m), target centred: goal met.", hold, *range));
    }
    double dx = clamp(*range < 5.0 ? err * 0.8 : err, o.max_translation_m);
    if (std::fabs(dx) < 0.1) dx = err > 0 ? 0.1 : -0.1;
    return motion(dx, 0, 0,
                  fmt("Target centred, nearest surface %.2f m, goal %.1f m; moving %s %.2f m.", *range, hold, dx > 0 ? "forward" : "back",
                      std::fabs(dx)));
  }
  return by_apparent_size(p, v, inspect, hold, o);
}

}  // namespace sm::standin
