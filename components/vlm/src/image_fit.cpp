// Image downscaling for model calls (OpenCV stays in this one file).
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "vlm_client.hpp"

namespace sm::vlm {

Image fit_image(const Image& image, int max_side) {
  if (max_side <= 0) return image;
  std::vector<unsigned char> buf(image.bytes.begin(), image.bytes.end());
  cv::Mat m = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  if (m.empty() || std::max(m.cols, m.rows) <= max_side) return image;
  double s = static_cast<double>(max_side) / std::max(m.cols, m.rows);
  cv::Mat small;
  cv::resize(m, small, cv::Size(std::max(1, static_cast<int>(m.cols * s + 0.5)), std::max(1, static_cast<int>(m.rows * s + 0.5))), 0, 0,
             cv::INTER_AREA);
  std::vector<unsigned char> out;
  cv::imencode(".png", small, out);
  return Image{std::string(out.begin(), out.end()), "image/png"};
}

}  // namespace sm::vlm
