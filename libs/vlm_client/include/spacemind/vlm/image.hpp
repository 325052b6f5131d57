// Images as the model client sends them: encoded bytes plus a MIME type, and the downscale that
// fits a frame to the endpoint's largest side.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace sm::vlm {

struct Image {
  std::string bytes;  // encoded (PNG or JPEG)
  std::string mime;   // "" = detected from the bytes
};
std::string detect_mime(const std::string& bytes);  // image/png, image/jpeg, image/gif, image/webp or ""
// Downscales so that max(width, height) <= max_side (PNG out); returns the input when it fits or
// cannot be decoded.
Image fit_image(const Image& image, int max_side);
// Area (box-filter) downscale of 8-bit RGB, the weights of OpenCV's INTER_AREA; all-black rows are
// skipped. out_w <= w and out_h <= h.
std::vector<std::uint8_t> downscale_area_rgb(const std::uint8_t* rgb, int w, int h, int out_w, int out_h);

}  // namespace sm::vlm
