#include "perception_tools.hpp"

#include <fstream>

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"

namespace sm::perception {

Brightness brightness(const cv::Mat& rgb) {
  cv::Mat grey;
  rgb.convertTo(grey, CV_32FC3);
  cv::transform(grey, grey, cv::Matx13f(0.2989f, 0.5870f, 0.1140f));
  Brightness b;
  double mn, mx;
  cv::minMaxLoc(grey, &mn, &mx);
  const double thr = cv::mean(grey)[0];
  cv::Mat fg = grey > thr;
  b.mean = cv::countNonZero(fg) > 0 ? cv::mean(grey, fg)[0] : thr;
  b.min = mn, b.max = mx, b.range = mx - mn;
  b.assessment = b.mean < 50 ? "Too dark, increase exposure" : b.mean > 200 ? "Too bright, reduce exposure" : "OK for analysis";
  return b;
}

std::string brightness_text(const Brightness& b) {
  char buf[200];
  std::snprintf(buf, sizeof buf, "Brightness: mean=%.1f, min=%.1f, max=%.1f, range=%.1f | %s", b.mean, b.min, b.max, b.range,
                b.assessment.c_str());
  return buf;
}

std::optional<cv::Mat> crop(const cv::Mat& rgb, int x1, int y1, int x2, int y2, std::string* error) {
  int l = std::clamp(std::min(x1, x2), 0, rgb.cols), r = std::clamp(std::max(x1, x2), 0, rgb.cols);
  int t = std::clamp(std::min(y1, y2), 0, rgb.rows), b = std::clamp(std::max(y1, y2), 0, rgb.rows);
  if (r - l <= 0 || b - t <= 0) {
    if (error)
      *error = "the crop (" + std::to_string(x1) + "," + std::to_string(y1) + ")-(" + std::to_string(x2) + "," + std::to_string(y2) +
               ") has no area inside the " + std::to_string(rgb.cols) + "x" + std::to_string(rgb.rows) + " image";
    return std::nullopt;
  }
  return rgb(cv::Rect(l, t, r - l, b - t)).clone();
}

std::optional<cv::Mat> zoom(const cv::Mat& rgb, double scale, std::string* error) {
  if (!(scale >= 0.1 && scale <= 16)) {
    if (error) *error = "scale must be between 0.1 (zoom out) and 16 (zoom in), got " + std::to_string(scale);
    return std::nullopt;
  }
  const int W = rgb.cols, H = rgb.rows;
  cv::Mat out;
  if (scale >= 1.0) {
    const int w = std::max(1, static_cast<int>(W / scale)), h = std::max(1, static_cast<int>(H / scale));
    cv::Mat centre = rgb(cv::Rect((W - w) / 2, (H - h) / 2, w, h));
    cv::resize(centre, out, cv::Size(W, H), 0, 0, cv::INTER_LINEAR);
  } else {
    const int w = std::max(1, static_cast<int>(std::lround(W * scale))), h = std::max(1, static_cast<int>(std::lround(H * scale)));
    cv::Mat small;
    cv::resize(rgb, small, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    out = cv::Mat::zeros(H, W, rgb.type());
    small.copyTo(out(cv::Rect((W - w) / 2, (H - h) / 2, w, h)));
  }
  return out;
}

std::string lidar_text(const lidar::Summary& s) { return lidar::text(s, lidar::TextForm::Tool); }

TargetEstimate estimate_target(const cv::Mat& src, bool is_segmentation, double hfov_deg) {
  TargetEstimate t;
  cv::Mat mask;
  if (is_segmentation) {
    cv::Mat grey;
    cv::cvtColor(src, grey, cv::COLOR_RGB2GRAY);
    mask = grey > 0;
  } else {
    cv::Mat grey;
    cv::cvtColor(src, grey, cv::COLOR_RGB2GRAY);
    mask = grey > 12;  // lit surface against the black sky
  }
  const int n = cv::countNonZero(mask);
  if (n == 0) return t;
  t.visible = true;
  t.box = cv::boundingRect(mask);
  cv::Moments m = cv::moments(mask, true);
  const double cu = m.m10 / m.m00, cv_ = m.m01 / m.m00;
  const double f = (src.cols / 2.0) / std::tan(hfov_deg * M_PI / 360.0);
  t.bearing_az_deg = std::atan2(cu - src.cols / 2.0, f) * 180 / M_PI;
  t.bearing_el_deg = -std::atan2(cv_ - src.rows / 2.0, f) * 180 / M_PI;
  t.apparent_size = static_cast<double>(n) / (static_cast<double>(src.cols) * src.rows);
  return t;
}

std::string png_base64(const cv::Mat& rgb) {
  cv::Mat c = rgb.isContinuous() ? rgb : rgb.clone();
  auto png = codec::encode_png(c.data, c.cols, c.rows, c.channels());
  return codec::base64_encode(png.data(), png.size());
}

std::optional<cv::Mat> decode_to_rgb(const std::string& encoding, int width, int height, int step, const std::vector<std::uint8_t>& data,
                                     std::string* error) {
  auto fail = [&](const std::string& e) -> std::optional<cv::Mat> {
    if (error) *error = e;
    return std::nullopt;
  };
  if (encoding == "png") {
    if (data.empty()) return fail("image data is empty");
    std::string why;
    cv::Mat rgb;  // decoded straight into the matrix: no copy of the frame
    auto into_mat = [&rgb](int w, int h) {
      rgb.create(h, w, CV_8UC3);
      return rgb.data;
    };
    if (!codec::decode_png_into(data.data(), data.size(), into_mat, &why)) return fail("image data is not a decodable PNG (" + why + ")");
    return rgb;
  }
  const int ch = encoding == "mono8"                            ? 1
                 : (encoding == "rgb8" || encoding == "bgr8")   ? 3
                 : (encoding == "rgba8" || encoding == "bgra8") ? 4
                                                                : 0;
  if (ch == 0) return fail("unsupported encoding '" + encoding + "'");
  if (width <= 0 || height <= 0 || step < width * ch || data.size() < static_cast<std::size_t>(step) * height)
    return fail("raw image size does not match width/height/step");
  cv::Mat raw(height, width, CV_8UC(ch), const_cast<std::uint8_t*>(data.data()), static_cast<std::size_t>(step));
  cv::Mat rgb;
  if (encoding == "rgb8")
    rgb = raw.clone();
  else if (encoding == "bgr8")
    cv::cvtColor(raw, rgb, cv::COLOR_BGR2RGB);
  else if (encoding == "mono8")
    cv::cvtColor(raw, rgb, cv::COLOR_GRAY2RGB);
  else if (encoding == "rgba8")
    cv::cvtColor(raw, rgb, cv::COLOR_RGBA2RGB);
  else
    cv::cvtColor(raw, rgb, cv::COLOR_BGRA2RGB);
  return rgb;
}

std::vector<LegendClass> load_legend(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open the segmentation legend " + path);
  auto j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded() || !j.contains("classes") || !j["classes"].is_array()) throw std::runtime_error(path + ": needs a list \"classes\"");
  std::vector<LegendClass> out;
  for (const auto& c : j["classes"]) {
    if (!c.contains("name") || !c.contains("seg_rgb") || !c["seg_rgb"].is_array() || c["seg_rgb"].size() != 3)
      throw std::runtime_error(path + ": each class needs a name and seg_rgb [r, g, b]");
    out.push_back({c["name"].get<std::string>(), cv::Vec3b(c["seg_rgb"][0].get<std::uint8_t>(), c["seg_rgb"][1].get<std::uint8_t>(),
                                                           c["seg_rgb"][2].get<std::uint8_t>())});
  }
  return out;
}

std::map<std::string, int> count_regions(const cv::Mat& seg, const std::vector<LegendClass>& legend, int min_area) {
  std::map<std::string, int> out;
  for (const auto& c : legend) {
    cv::Mat mask;
    cv::inRange(seg, cv::Scalar(c.rgb[0], c.rgb[1], c.rgb[2]), cv::Scalar(c.rgb[0], c.rgb[1], c.rgb[2]), mask);
    cv::Mat labels, stats, centroids;
    const int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8);
    int regions = 0;
    for (int i = 1; i < n; ++i) regions += stats.at<int>(i, cv::CC_STAT_AREA) >= min_area;
    if (regions > 0) out[c.name] = regions;
  }
  return out;
}

}  // namespace sm::perception
