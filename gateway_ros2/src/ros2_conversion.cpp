#include "ros2_conversion.hpp"

#include <cmath>
#include <cstring>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "spacemind/codec/png.hpp"

namespace sm::gateway_ros2 {

namespace {

constexpr double kPi = 3.14159265358979323846;

template <class T>
std::optional<T> fail(std::string* error, const std::string& why) {
  if (error) *error = why;
  return std::nullopt;
}

bool is_png(const std::vector<std::uint8_t>& d) {
  static const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  return d.size() >= 8 && std::memcmp(d.data(), sig, 8) == 0;
}
bool is_jpeg(const std::vector<std::uint8_t>& d) { return d.size() >= 3 && d[0] == 0xff && d[1] == 0xd8 && d[2] == 0xff; }

Frame png_frame(const std::uint8_t* rgb_or_grey, std::uint32_t width, std::uint32_t height, int channels) {
  Frame f;
  f.width = width, f.height = height, f.encoding = "png";
  f.data = codec::encode_png(rgb_or_grey, static_cast<int>(width), static_cast<int>(height), channels);
  return f;
}

Frame rgb8_frame(const cv::Mat& rgb) {
  Frame f;
  f.width = static_cast<std::uint32_t>(rgb.cols), f.height = static_cast<std::uint32_t>(rgb.rows);
  f.encoding = "rgb8";
  f.step = f.width * 3;
  f.data.resize(static_cast<std::size_t>(f.step) * f.height);
  for (int r = 0; r < rgb.rows; ++r) std::memcpy(f.data.data() + static_cast<std::size_t>(r) * f.step, rgb.ptr(r), f.step);
  return f;
}

}  // namespace

std::optional<std::string> dds_topic_name(const std::string& ros_name, std::string* error) {
  const std::string name = !ros_name.empty() && ros_name[0] == '/' ? ros_name.substr(1) : ros_name;
  if (name.empty()) return fail<std::string>(error, "a ROS 2 topic name must not be empty");
  if (name.back() == '/') return fail<std::string>(error, "ROS 2 topic name '" + ros_name + "' ends with '/'");
  bool token_start = true;
  for (char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '/';
    if (!ok)
      return fail<std::string>(error,
                               "ROS 2 topic name '" + ros_name + "' has '" + std::string(1, c) + "' (letters, digits, '_' and '/' only)");
    if (c == '/' && token_start) return fail<std::string>(error, "ROS 2 topic name '" + ros_name + "' has an empty token ('//')");
    if (token_start && c >= '0' && c <= '9')
      return fail<std::string>(error, "ROS 2 topic name '" + ros_name + "' has a token starting with a digit");
    token_start = c == '/';
  }
  return "rt/" + name;
}

std::optional<std::uint64_t> stamp_ns(std::int32_t sec, std::uint32_t nanosec) {
  if (sec < 0 || nanosec >= 1000000000u) return std::nullopt;
  return static_cast<std::uint64_t>(sec) * 1000000000ull + nanosec;
}

std::optional<Frame> convert_raw_image(const std::string& encoding, std::uint32_t width, std::uint32_t height, std::uint32_t step,
                                       const std::vector<std::uint8_t>& data, bool to_png, std::string* error) {
  const int ch = encoding == "mono8" ? 1 : (encoding == "rgb8" || encoding == "bgr8") ? 3 : 0;
  if (ch == 0)
    return fail<Frame>(error, "encoding '" + encoding + "' is not supported (rgb8, bgr8, mono8; or use camera_format=compressed)");
  if (width == 0 || height == 0) return fail<Frame>(error, "image of " + std::to_string(width) + "x" + std::to_string(height) + " pixels");
  const std::uint64_t row = static_cast<std::uint64_t>(width) * ch;
  if (step < row) return fail<Frame>(error, "step " + std::to_string(step) + " is less than width * channels = " + std::to_string(row));
  if (data.size() != static_cast<std::uint64_t>(step) * height)
    return fail<Frame>(error, "data holds " + std::to_string(data.size()) +
                                  " bytes, step * height = " + std::to_string(static_cast<std::uint64_t>(step) * height));
  if (!to_png) {
    Frame f;
    f.width = width, f.height = height, f.encoding = encoding, f.step = step, f.data = data;
    return f;
  }
  // tightly packed rows in RGB (or grey) order for the PNG encoder
  std::vector<std::uint8_t> px(static_cast<std::size_t>(row) * height);
  for (std::uint32_t r = 0; r < height; ++r) {
    const std::uint8_t* src = data.data() + static_cast<std::size_t>(r) * step;
    std::uint8_t* dst = px.data() + static_cast<std::size_t>(r) * row;
    if (encoding == "bgr8") {
      for (std::uint32_t c = 0; c < width; ++c) dst[3 * c] = src[3 * c + 2], dst[3 * c + 1] = src[3 * c + 1], dst[3 * c + 2] = src[3 * c];
    } else {
      std::memcpy(dst, src, row);
    }
  }
  return png_frame(px.data(), width, height, ch);
}

std::optional<Frame> convert_compressed_image(const std::string& format, const std::vector<std::uint8_t>& data, bool to_png,
                                              std::string* error) {
  if (is_png(data) && to_png) {
    int w = 0, h = 0;
    if (!codec::png_dimensions(data.data(), data.size(), &w, &h) || w <= 0 || h <= 0)
      return fail<Frame>(error, "a PNG without a readable header (format '" + format + "')");
    Frame f;
    f.width = static_cast<std::uint32_t>(w), f.height = static_cast<std::uint32_t>(h), f.encoding = "png", f.data = data;
    return f;
  }
  if (!is_png(data) && !is_jpeg(data))
    return fail<Frame>(error,
                       "compressed data of " + std::to_string(data.size()) + " bytes is neither PNG nor JPEG (format '" + format + "')");
  cv::Mat bgr;
  try {
    bgr = cv::imdecode(cv::Mat(1, static_cast<int>(data.size()), CV_8UC1, const_cast<std::uint8_t*>(data.data())), cv::IMREAD_COLOR);
  } catch (const cv::Exception& e) { return fail<Frame>(error, std::string("the compressed image does not decode: ") + e.what()); }
  if (bgr.empty() || bgr.type() != CV_8UC3) return fail<Frame>(error, "the compressed image does not decode (format '" + format + "')");
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  if (!to_png) return rgb8_frame(rgb);
  return png_frame(rgb.data, static_cast<std::uint32_t>(rgb.cols), static_cast<std::uint32_t>(rgb.rows), 3);
}

ScanPoints scan_to_points(float angle_min, float angle_max, float angle_increment, float range_min, float range_max,
                          const std::vector<float>& ranges) {
  ScanPoints s;
  s.angle_min = -angle_max, s.angle_max = -angle_min, s.angle_increment = angle_increment;
  s.xyz.reserve(ranges.size() * 3);
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const float r = ranges[i];
    if (!std::isfinite(r) || !(r >= range_min && r <= range_max)) {
      ++s.dropped;
      continue;
    }
    const double a = static_cast<double>(angle_min) + static_cast<double>(i) * angle_increment;
    s.xyz.push_back(static_cast<float>(r * std::cos(a)));
    s.xyz.push_back(static_cast<float>(-r * std::sin(a)));
    s.xyz.push_back(0.0f);
  }
  return s;
}

std::vector<Leg> plan_legs(double dx_m, double dy_m, double dyaw_rad, const motion::Speeds& speeds) {
  std::vector<Leg> legs;
  for (const auto& l : motion::plan(dx_m, dy_m, dyaw_rad, speeds)) {
    const double v = speeds.linear_mps, w = speeds.angular_degps * kPi / 180.0;
    Velocity vel;
    switch (l.axis) {
      case motion::Axis::X: vel.vx = l.direction() * v; break;
      case motion::Axis::Y: vel.vy = -l.direction() * v; break;    // right is ROS's -y
      case motion::Axis::Yaw: vel.wz = -l.direction() * w; break;  // turning right is ROS's -z
    }
    legs.push_back({motion::axis_name(l.axis), vel, l.duration_s});
  }
  return legs;
}

}  // namespace sm::gateway_ros2
