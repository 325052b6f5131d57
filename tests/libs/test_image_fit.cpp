// The model client's area downscale against OpenCV's INTER_AREA (the reference), and the fitted
// frame a model receives.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "spacemind/codec/png.hpp"
#include "spacemind/vlm/client.hpp"

using namespace sm::vlm;

namespace {
// A frame like the simulator's: black space with a lit, textured body in the middle rows.
std::vector<std::uint8_t> frame(int w, int h, unsigned seed, bool full) {
  std::mt19937 g(seed);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 3, 0);
  for (int y = full ? 0 : h / 3; y < (full ? h : 2 * h / 3); ++y)
    for (int x = full ? 0 : w / 4; x < (full ? w : 3 * w / 4); ++x)
      for (int c = 0; c < 3; ++c) px[(static_cast<std::size_t>(y) * w + x) * 3 + c] = static_cast<std::uint8_t>(g());
  return px;
}
}  // namespace

TEST(ImageFit, AreaDownscaleMatchesOpenCvInterAreaWithinOneLevel) {
  struct Case {
    int w, h, ow, oh;
    bool full;
  };
  for (const Case& k : {Case{1024, 1024, 640, 640, false}, Case{1024, 1024, 640, 640, true}, Case{1000, 700, 333, 233, true},
                        Case{64, 48, 32, 24, true}, Case{640, 480, 640, 480, true}, Case{97, 53, 13, 7, true}}) {
    auto px = frame(k.w, k.h, 9u, k.full);
    auto ours = downscale_area_rgb(px.data(), k.w, k.h, k.ow, k.oh);
    cv::Mat ref;
    cv::resize(cv::Mat(k.h, k.w, CV_8UC3, px.data()), ref, cv::Size(k.ow, k.oh), 0, 0, cv::INTER_AREA);
    ASSERT_EQ(ours.size(), ref.total() * 3);
    int worst = 0;
    for (std::size_t i = 0; i < ours.size(); ++i) worst = std::max(worst, std::abs(int(ours[i]) - int(ref.data[i])));
    EXPECT_LE(worst, 1) << k.w << "x" << k.h << " -> " << k.ow << "x" << k.oh;
  }
}

TEST(ImageFit, BlackRowsStayBlackAndLitRowsKeepTheirMean) {
  std::vector<std::uint8_t> px(100 * 100 * 3, 0);
  for (int y = 40; y < 60; ++y)
    for (int x = 0; x < 100; ++x) px[(y * 100 + x) * 3 + 1] = 200;  // a green band
  auto out = downscale_area_rgb(px.data(), 100, 100, 50, 50);
  for (int y = 0; y < 50; ++y) {
    const int g = out[(y * 50 + 25) * 3 + 1];
    if (y < 20 || y >= 30)
      EXPECT_EQ(g, 0) << "row " << y;
    else
      EXPECT_EQ(g, 200) << "row " << y;
    EXPECT_EQ(out[(y * 50 + 25) * 3], 0);
  }
}

TEST(ImageFit, AFrameIsFittedToTheModelsSideAsPng) {
  auto px = frame(1024, 1024, 4u, false);
  auto png = sm::codec::encode_png(px.data(), 1024, 1024, 3);
  Image fitted = fit_image(Image{std::string(png.begin(), png.end()), "image/png"}, 640);
  EXPECT_EQ(fitted.mime, "image/png");
  std::string err;
  auto back = sm::codec::decode_png(reinterpret_cast<const std::uint8_t*>(fitted.bytes.data()), fitted.bytes.size(), &err);
  ASSERT_TRUE(back) << err;
  EXPECT_EQ(back->width, 640);
  EXPECT_EQ(back->height, 640);
  EXPECT_EQ(back->pixels, downscale_area_rgb(px.data(), 1024, 1024, 640, 640));
  // a frame that already fits is passed through untouched
  Image as_is{std::string(png.begin(), png.end()), "image/png"};
  EXPECT_EQ(fit_image(as_is, 1024).bytes, as_is.bytes);
}
