// The perception tools' logic on plain images and point clouds (OpenCV), testable without DDS:
// brightness statistics and assessment, crop, zoom in and out, LiDAR summary, target estimate.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "spacemind/lidar/summary.hpp"
#include "spacemind/tools/tool_registry.hpp"

namespace sm::perception {

struct Brightness {
  double mean = 0, min = 0, max = 0, range = 0;  // of the grey image; mean over pixels above the global mean
  std::string assessment;                        // "Too dark, increase exposure" / "Too bright, reduce exposure" / "OK for analysis"
};
// grey = 0.2989 R + 0.5870 G + 0.1140 B; the mean is taken over the pixels brighter than the image
// mean (the lit target, not the black sky); < 50 too dark, > 200 too bright.
Brightness brightness(const cv::Mat& rgb);
std::string brightness_text(const Brightness& b);

// Crop between two corners in any order, clamped to the image. nullopt and *error for zero area.
std::optional<cv::Mat> crop(const cv::Mat& rgb, int x1, int y1, int x2, int y2, std::string* error);
// scale > 1 zooms in on the centre (crop W/s x H/s, resized back); scale < 1 zooms out (the whole
// image shrunk by s, centred on black); result is always W x H. Valid scales: 0.1 .. 16.
std::optional<cv::Mat> zoom(const cv::Mat& rgb, double scale, std::string* error);

// lidar_info's text for the one LiDAR summary (libs/lidar).
std::string lidar_text(const lidar::Summary& s);

struct TargetEstimate {
  bool visible = false;
  double bearing_az_deg = 0, bearing_el_deg = 0;  // centroid direction: az > 0 right, el > 0 up
  double apparent_size = 0;                       // fraction of the image area covered
  cv::Rect box;                                   // pixel bounding box
};
// From the segmentation image (non-black pixels) when given, else from the lit pixels of the RGB image.
TargetEstimate estimate_target(const cv::Mat& mask_source, bool is_segmentation, double hfov_deg);

// The segmentation legend: part class -> flat colour (config/segmentation_legend.json).
struct LegendClass {
  std::string name;
  cv::Vec3b rgb;
};
std::vector<LegendClass> load_legend(const std::string& path);
// Regions of each class colour in a segmentation image (RGB), each at least min_area pixels: what
// a part count from the segmentation can say (occluded parts are not seen).
std::map<std::string, int> count_regions(const cv::Mat& seg_rgb, const std::vector<LegendClass>& legend, int min_area);

std::string png_base64(const cv::Mat& rgb);
// Decodes a PNG (or raw rgb8/bgr8/mono8/rgba8/bgra8 bytes) into an RGB Mat.
std::optional<cv::Mat> decode_to_rgb(const std::string& encoding, int width, int height, int step, const std::vector<std::uint8_t>& data,
                                     std::string* error);

}  // namespace sm::perception
