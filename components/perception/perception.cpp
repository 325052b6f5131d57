// perception.Perception: keeps the latest image, segmentation and LiDAR scan from the bus, serves the
// perception tools on them, and publishes a target estimate for every frame.
#include <cmath>
#include <limits>

#include "perception_tools.hpp"
#include "spacemind/codec/base64.hpp"
#include "spacemind/core/registry.hpp"
#include "spacemind/core/topics.hpp"
#include "spacemind/paths.hpp"
#include "spacemind/tool_backend.hpp"

namespace sm::perception {

using tools::json;
using tools::ToolResult;

class Perception : public tools::ToolBackend {
 public:
  explicit Perception(Context ctx) : ToolBackend(std::move(ctx), info()) {}
  static const ComponentInfo& info() {
    static const ComponentInfo i{
        "perception.Perception",
        "Perception tools on the latest frames (brightness, segmentation, crop, zoom, LiDAR) and a target estimate",
        {
            ParamSpec::Double("hfov_deg", 50.0, "deg", "camera horizontal field of view").range(1, 179),
            ParamSpec::String("segmentation_legend", "",
                              "part class colours of the backend's segmentation (empty: the shipped config/segmentation_legend.json)")
                .fixed(),
            ParamSpec::Int("min_region_px", 30, "px", "smallest region part_segmentation counts as a part").range(1, 100000),
            ParamSpec::String("protocol", "spacemind",
                              "spacemind: part_segmentation also counts the visible regions of each class; paper: the image only")
                .one_of({"paper", "spacemind"}),
        },
        {
            PortSpec::publishes<::sm::TargetEstimate>(topics::kTargetEstimate, bus::QosPreset::Sensor, "where the target is in each frame"),
            PortSpec::subscribes<::sm::Image>(topics::kImage, bus::QosPreset::BulkImage, "the latest frame (PNG or raw)"),
            PortSpec::subscribes<::sm::Segmentation>(topics::kSegmentation, bus::QosPreset::BulkImage, "the latest part segmentation"),
            PortSpec::subscribes<::sm::Lidar>(topics::kLidar, bus::QosPreset::State, "the latest scan (lidar_info, the estimate's range)"),
            tool_port(),
        },
        {},
        {{"frame_rejected", ::sm::Severity::SEVERITY_WARNING, "a frame could not be decoded (the message says why)"}},
        {{"frames", "", "frames decoded"},
         {"frames_rejected", "", "frames that could not be"},
         {"tool_requests", "", "MCP requests served"}},
    };
    return i;
  }

 protected:
  void on_configure() override {
    legend_ = load_legend(paths::or_default(params().get_string("segmentation_legend"), "config/segmentation_legend.json"));
    estimate_ = advertise<::sm::TargetEstimate>(topics::kTargetEstimate);
    images_ = subscribe<::sm::Image>(topics::kImage, [this](const ::sm::Image& m) { on_image(m); });
    segs_ = subscribe<::sm::Segmentation>(topics::kSegmentation, [this](const ::sm::Segmentation& s) {
      if (s.header().stamp_ns() < not_before_ns_) return;
      std::string err;
      auto rgb = decode_to_rgb(s.encoding(), static_cast<int>(s.width()), static_cast<int>(s.height()), static_cast<int>(s.step()),
                               s.data(), &err);
      if (!rgb) return reject("segmentation", err);
      seg_ = *rgb;
      seg_stamp_ = s.header().stamp_ns();
      // part_segmentation returns the backend's PNG as it came (no re-encoding); raw frames are encoded once.
      seg_png_b64_ = s.encoding() == "png" ? codec::base64_encode(s.data().data(), s.data().size()) : png_base64(seg_);
    });
    lidar_ = subscribe<::sm::Lidar>(topics::kLidar, [this](const ::sm::Lidar& l) {
      if (l.header().stamp_ns() < not_before_ns_) return;
      scan_ = lidar::summarize(l.xyz());
      scan_stamp_ = l.header().stamp_ns();
    });
    declare_tools();
    serve_tools();
  }

 private:
  void reject(const char* what, const std::string& err) {
    count("frames_rejected");
    emit_event(::sm::Severity::SEVERITY_WARNING, "frame_rejected", std::string(what) + ": " + err);
  }

  // Warm episodes: the tools never answer from the last episode's frame or scan.
  void on_begin_episode(const nlohmann::json&, std::uint64_t not_before_ns) override {
    not_before_ns_ = not_before_ns;
    if (rgb_stamp_ < not_before_ns) rgb_ = cv::Mat(), rgb_stamp_ = 0;
    if (seg_stamp_ < not_before_ns) seg_ = cv::Mat(), seg_png_b64_.clear(), seg_stamp_ = 0;
    if (scan_stamp_ < not_before_ns) scan_.reset(), scan_stamp_ = 0;
  }

  void on_image(const ::sm::Image& m) {
    if (m.header().stamp_ns() < not_before_ns_) return;
    std::string err;
    auto rgb =
        decode_to_rgb(m.encoding(), static_cast<int>(m.width()), static_cast<int>(m.height()), static_cast<int>(m.step()), m.data(), &err);
    if (!rgb) return reject("image", err);
    rgb_ = *rgb;
    rgb_stamp_ = m.header().stamp_ns();
    count("frames");
    const bool seg_matches = !seg_.empty() && seg_stamp_ == rgb_stamp_;
    TargetEstimate t = estimate_target(seg_matches ? seg_ : rgb_, seg_matches, params().get_double("hfov_deg"));
    ::sm::TargetEstimate e;
    e.header().stamp_ns(rgb_stamp_);
    e.visible(t.visible);
    e.bearing_az_deg(t.bearing_az_deg);
    e.bearing_el_deg(t.bearing_el_deg);
    e.apparent_size(t.apparent_size);
    e.box_x(t.box.x), e.box_y(t.box.y), e.box_w(t.box.width), e.box_h(t.box.height);
    e.lidar_range_m(scan_ && scan_->nearest_m ? *scan_->nearest_m : std::numeric_limits<double>::quiet_NaN());
    estimate_->write(e);
  }

  std::optional<std::string> no_image() const {
    if (rgb_.empty()) return std::string("Error: no image received yet; take a step (or set_position 0,0,0) to get one.");
    return std::nullopt;
  }

  json frame_info(const cv::Mat& m) const { return {{"width", m.cols}, {"height", m.rows}, {"stamp_ns", rgb_stamp_}}; }

  void declare_tools() {
    const json no_args = {{"type", "object"}, {"properties", json::object()}, {"additionalProperties", false}};
    tools().add({"image_bright",
                 "Image brightness",
                 "Brightness of the latest camera image: mean of the pixels brighter than the image average (the lit "
                 "target, not the black sky), min, max and range on 0-255, and an assessment: below 50 too dark "
                 "(raise set_exposure), above 200 too bright (lower it).",
                 no_args,
                 {{"type", "object"},
                  {"properties",
                   {{"mean", {{"type", "number"}}},
                    {"min", {{"type", "number"}}},
                    {"max", {{"type", "number"}}},
                    {"range", {{"type", "number"}}},
                    {"assessment", {{"type", "string"}}}}},
                  {"required", {"mean", "min", "max", "range", "assessment"}}},
                 [this](const json&) {
                   if (auto e = no_image()) return ToolResult::error(*e);
                   Brightness b = brightness(rgb_);
                   return ToolResult::text(
                       brightness_text(b),
                       {{"mean", b.mean}, {"min", b.min}, {"max", b.max}, {"range", b.range}, {"assessment", b.assessment}});
                 }});
    tools().add({"part_segmentation", "Part segmentation",
                 "The latest part-segmentation image: each part class of the target in one flat colour on black "
                 "(body, solar panels, antennas, payload, thrusters, adapter ring, ...), and how many separate regions of "
                 "each class are visible (parts hidden behind others are not counted). Use it to find and count parts.",
                 no_args, nullptr, [this](const json&) {
                   if (seg_.empty()) return ToolResult::error("Error: no segmentation image available from this backend.");
                   if (params().get_string("protocol") == "paper") {  // the reference's tool: the image, no counts
                     ToolResult r = ToolResult::text("segmentation " + std::to_string(seg_.cols) + "x" + std::to_string(seg_.rows),
                                                     {{"image_width", seg_.cols}, {"image_height", seg_.rows}});
                     r.add_image(seg_png_b64_, "image/png");
                     return r;
                   }
                   const auto parts = count_regions(seg_, legend_, static_cast<int>(params().get_int("min_region_px")));
                   std::string seen;
                   for (const auto& [cls, n] : parts) seen += (seen.empty() ? "" : ", ") + cls + " " + std::to_string(n);
                   ToolResult r = ToolResult::text("segmentation " + std::to_string(seg_.cols) + "x" + std::to_string(seg_.rows) +
                                                       "; visible part regions: " + (seen.empty() ? "none" : seen),
                                                   {{"image_width", seg_.cols}, {"image_height", seg_.rows}, {"parts", parts}});
                   r.add_image(seg_png_b64_, "image/png");
                   return r;
                 }});
    tools().add(
        {"image_crop",
         "Crop the image",
         "Crop the latest image between two pixel corners (x to the right, y down, origin top-left; any order; "
         "clamped to the image). Example: x1=412, y1=412, x2=612, y2=612 is the 200 px square at the centre of a "
         "1024x1024 image.",
         {{"type", "object"},
          {"properties",
           {{"x1", {{"type", "integer"}}}, {"y1", {{"type", "integer"}}}, {"x2", {{"type", "integer"}}}, {"y2", {{"type", "integer"}}}}},
          {"required", {"x1", "y1", "x2", "y2"}},
          {"additionalProperties", false}},
         nullptr,
         [this](const json& a) {
           if (auto e = no_image()) return ToolResult::error(*e);
           std::string err;
           auto c = crop(rgb_, a["x1"].get<int>(), a["y1"].get<int>(), a["x2"].get<int>(), a["y2"].get<int>(), &err);
           if (!c) return ToolResult::error("Error: " + err);
           ToolResult r = ToolResult::text("crop " + std::to_string(c->cols) + "x" + std::to_string(c->rows), frame_info(*c));
           r.add_image(png_base64(*c), "image/png");
           return r;
         }});
    tools().add({"image_zoom",
                 "Zoom the image",
                 "Zoom the latest image about its centre, keeping its size: scale 2 shows the central half magnified, "
                 "scale 0.5 zooms out (the whole frame shrunk, black around it). Range 0.1 to 16.",
                 {{"type", "object"},
                  {"properties", {{"scale", {{"type", "number"}, {"minimum", 0.1}, {"maximum", 16}}}}},
                  {"required", {"scale"}},
                  {"additionalProperties", false}},
                 nullptr,
                 [this](const json& a) {
                   if (auto e = no_image()) return ToolResult::error(*e);
                   std::string err;
                   auto z = zoom(rgb_, a["scale"].get<double>(), &err);
                   if (!z) return ToolResult::error("Error: " + err);
                   ToolResult r = ToolResult::text("zoom x" + a["scale"].dump(), frame_info(*z));
                   r.add_image(png_base64(*z), "image/png");
                   return r;
                 }});
    tools().add({"lidar_info", "LiDAR summary",
                 "Summary of the latest LiDAR scan in the camera frame (x forward, y right, z down, metres): number of "
                 "points, nearest surface distance, centre of the points and their x extent.",
                 no_args, nullptr, [this](const json&) {
                   if (!scan_) return ToolResult::error("Error: No LiDAR data. Take a step to get a scan.");
                   const lidar::Summary& s = *scan_;
                   json st = s.nearest_m ? json{{"points", s.points},
                                                {"nearest_m", *s.nearest_m},
                                                {"centre", {s.centre.x, s.centre.y, s.centre.z}},
                                                {"min_x", s.min.x},
                                                {"max_x", s.max.x}}
                                         : json{{"points", 0}};
                   return ToolResult::text(lidar_text(s), st);
                 }});
  }

  std::unique_ptr<bus::Writer<::sm::TargetEstimate>> estimate_;
  std::unique_ptr<bus::Reader<::sm::Image>> images_;
  std::unique_ptr<bus::Reader<::sm::Segmentation>> segs_;
  std::unique_ptr<bus::Reader<::sm::Lidar>> lidar_;
  std::vector<LegendClass> legend_;
  cv::Mat rgb_, seg_;
  std::string seg_png_b64_;
  std::uint64_t rgb_stamp_ = 0, seg_stamp_ = 0, scan_stamp_ = 0, not_before_ns_ = 0;
  std::optional<lidar::Summary> scan_;
};
SM_REGISTER_COMPONENT(Perception)

}  // namespace sm::perception
