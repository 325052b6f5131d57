// Image downscaling for model calls (OpenCV stays in this one file).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "spacemind/codec/png.hpp"
#include "spacemind/vlm/client.hpp"

namespace sm::vlm {

std::string detect_mime(const std::string& b) {
  if (b.size() >= 8 && b.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0) return "image/png";
  if (b.size() >= 3 && static_cast<unsigned char>(b[0]) == 0xFF && static_cast<unsigned char>(b[1]) == 0xD8 &&
      static_cast<unsigned char>(b[2]) == 0xFF)
    return "image/jpeg";
  if (b.size() >= 6 && (b.compare(0, 6, "GIF87a") == 0 || b.compare(0, 6, "GIF89a") == 0)) return "image/gif";
  if (b.size() >= 12 && b.compare(0, 4, "RIFF") == 0 && b.compare(8, 4, "WEBP") == 0) return "image/webp";
  return "";
}

namespace {
// Source taps of each output index for an area (box) filter from n to m samples (m <= n): output i
// averages [i*n/m, (i+1)*n/m), each source sample weighted by its overlap.
struct Taps {
  std::vector<int> first, count;
  std::vector<float> weight;  // count[i] weights per output, in order
  std::vector<int> offset;    // into weight
};
Taps area_taps(int n, int m) {
  Taps t;
  const double r = static_cast<double>(n) / m;
  for (int i = 0; i < m; ++i) {
    const double a = i * r, b = std::min<double>(n, (i + 1) * r);
    const int j0 = static_cast<int>(std::floor(a)), j1 = std::min(n, static_cast<int>(std::ceil(b - 1e-9)));
    t.first.push_back(j0);
    t.offset.push_back(static_cast<int>(t.weight.size()));
    int c = 0;
    for (int j = j0; j < j1; ++j) {
      const double w = (std::min<double>(j + 1, b) - std::max<double>(j, a)) / r;
      if (w <= 1e-12) continue;
      if (c == 0 && j > j0) t.first.back() = j;
      t.weight.push_back(static_cast<float>(w));
      ++c;
    }
    t.count.push_back(c);
  }
  return t;
}
}  // namespace

std::vector<std::uint8_t> downscale_area_rgb(const std::uint8_t* src, int w, int h, int out_w, int out_h) {
  std::vector<std::uint8_t> out(static_cast<std::size_t>(out_w) * out_h * 3, 0);
  if (w <= 0 || h <= 0 || out_w <= 0 || out_h <= 0 || out_w > w || out_h > h) return out;
  const Taps tx = area_taps(w, out_w), ty = area_taps(h, out_h);
  const std::size_t row = static_cast<std::size_t>(w) * 3;
  // rows that are all black (most of a frame of space) make black output rows without arithmetic
  std::vector<char> lit(h);
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* p = src + row * y;
    lit[y] = std::any_of(p, p + row, [](std::uint8_t v) { return v != 0; });
  }
  std::vector<float> acc(row);
  for (int oy = 0; oy < out_h; ++oy) {
    bool any = false;
    for (int k = 0; k < ty.count[oy]; ++k) any = any || lit[ty.first[oy] + k];
    if (!any) continue;
    std::fill(acc.begin(), acc.end(), 0.0f);
    for (int k = 0; k < ty.count[oy]; ++k) {  // vertical: whole rows, vectorised
      const int y = ty.first[oy] + k;
      if (!lit[y]) continue;
      const float wy = ty.weight[ty.offset[oy] + k];
      const std::uint8_t* __restrict p = src + row * y;
      float* __restrict a = acc.data();
      for (std::size_t i = 0; i < row; ++i) a[i] += wy * p[i];
    }
    std::uint8_t* o = out.data() + static_cast<std::size_t>(out_w) * 3 * oy;
    for (int ox = 0; ox < out_w; ++ox) {  // horizontal
      float r = 0, g = 0, b = 0;
      const float* a = acc.data() + static_cast<std::size_t>(tx.first[ox]) * 3;
      const float* wx = tx.weight.data() + tx.offset[ox];
      for (int k = 0; k < tx.count[ox]; ++k) r += wx[k] * a[3 * k], g += wx[k] * a[3 * k + 1], b += wx[k] * a[3 * k + 2];
      o[3 * ox] = static_cast<std::uint8_t>(std::min(255.0f, r + 0.5f));
      o[3 * ox + 1] = static_cast<std::uint8_t>(std::min(255.0f, g + 0.5f));
      o[3 * ox + 2] = static_cast<std::uint8_t>(std::min(255.0f, b + 0.5f));
    }
  }
  return out;
}

Image fit_image(const Image& image, int max_side) {
  if (max_side <= 0) return image;
  int w = 0, h = 0;
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(image.bytes.data());
  const bool png = codec::png_dimensions(bytes, image.bytes.size(), &w, &h);
  if (png && std::max(w, h) <= max_side) return image;
  // PNG (every frame the backends send): the project's codec, ~3x faster than OpenCV's libpng path
  if (png) {
    auto px = codec::decode_png(bytes, image.bytes.size(), nullptr);
    if (px) {
      const double s = static_cast<double>(max_side) / std::max(px->width, px->height);
      const int ow = std::max(1, static_cast<int>(px->width * s + 0.5)), oh = std::max(1, static_cast<int>(px->height * s + 0.5));
      auto small = downscale_area_rgb(px->pixels.data(), px->width, px->height, ow, oh);
      auto out = codec::encode_png(small.data(), ow, oh, 3);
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
