// Image downscaling for model calls (OpenCV stays in this one file).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "spacemind/sim/codec.hpp"
#include "vlm_client.hpp"

namespace sm::vlm {

namespace {
// Width and height from a PNG's IHDR, without decoding.
bool png_size(const std::string& b, int* w, int* h) {
  if (b.size() < 24 || b.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0 || b.compare(12, 4, "IHDR") != 0) return false;
  auto be = [&](std::size_t o) {
    return (static_cast<unsigned char>(b[o]) << 24) | (static_cast<unsigned char>(b[o + 1]) << 16) |
           (static_cast<unsigned char>(b[o + 2]) << 8) | static_cast<unsigned char>(b[o + 3]);
  };
  *w = be(16), *h = be(20);
  return true;
}
}  // namespace

Image fit_image(const Image& image, int max_side) {
  if (max_side <= 0) return image;
  int w = 0, h = 0;
  if (png_size(image.bytes, &w, &h) && std::max(w, h) <= max_side) return image;
  // PNG (every frame the backends send): the project's codec, ~3x faster than OpenCV's libpng path
  if (w > 0 && h > 0) {
    auto px = sim::decode_png(reinterpret_cast<const std::uint8_t*>(image.bytes.data()), image.bytes.size(), nullptr);
    if (px) {
      const cv::Mat m(px->height, px->width, CV_8UC3, px->pixels.data());
      const double s = static_cast<double>(max_side) / std::max(m.cols, m.rows);
      cv::Mat small;
      cv::resize(m, small, cv::Size(std::max(1, static_cast<int>(m.cols * s + 0.5)), std::max(1, static_cast<int>(m.rows * s + 0.5))), 0,
                 0, cv::INTER_AREA);
      auto out = sim::encode_png(small.data, small.cols, small.rows, 3);
      return Image{std::string(out.begin(), out.end()), "image/png"};
    }
  }
  // anything else OpenCV reads (JPEG, WebP, 16-bit or palette PNG)
  std::vector<unsigned char> buf(image.bytes.begin(), image.bytes.end());
  cv::Mat m = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  if (m.empty() || std::max(m.cols, m.rows) <= max_side) return image;
  double s = static_cast<double>(max_side) / std::max(m.cols, m.rows);
  cv::Mat small;
  cv::resize(m, small, cv::Size(std::max(1, static_cast<int>(m.cols * s + 0.5)), std::max(1, static_cast<int>(m.rows * s + 0.5))), 0, 0,
             cv::INTER_AREA);
  std::vector<unsigned char> out;
  cv::imencode(".png", small, out);  // OpenCV's default (level 1) is the fastest measured here (~2 ms at 640 px)
  return Image{std::string(out.begin(), out.end()), "image/png"};
}

}  // namespace sm::vlm
