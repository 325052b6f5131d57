// The project's PNG decoder against libpng as the independent reference: every filter type, grey,
// RGB, opaque and translucent RGBA, BGR order, multiple IDAT chunks, and damaged files.
#include <gtest/gtest.h>
#include <png.h>
#include <zlib.h>

#include <cstring>
#include <random>
#include <vector>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"

using namespace sm::codec;

namespace {

void put32(std::vector<std::uint8_t>& o, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) o.push_back(static_cast<std::uint8_t>(v >> s));
}
void chunk(std::vector<std::uint8_t>& o, const char* type, const std::uint8_t* d, std::size_t n) {
  put32(o, static_cast<std::uint32_t>(n));
  const std::size_t at = o.size();
  o.insert(o.end(), type, type + 4);
  o.insert(o.end(), d, d + n);
  put32(o, static_cast<std::uint32_t>(crc32(0, o.data() + at, static_cast<uInt>(n + 4))));
}
int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// A PNG whose row y uses filter (y % 5): None, Sub, Up, Average, Paeth; IDAT split in `parts`.
std::vector<std::uint8_t> png_with_every_filter(const std::vector<std::uint8_t>& px, int w, int h, int colour_type, int parts = 1) {
  const int bpp = colour_type == 0 ? 1 : colour_type == 2 ? 3 : 4;
  const std::size_t row = static_cast<std::size_t>(w) * bpp;
  std::vector<std::uint8_t> raw;
  for (int y = 0; y < h; ++y) {
    const int f = y % 5;
    raw.push_back(static_cast<std::uint8_t>(f));
    const std::uint8_t* cur = px.data() + row * y;
    const std::uint8_t* up = y ? cur - row : nullptr;
    for (std::size_t i = 0; i < row; ++i) {
      const int a = i >= static_cast<std::size_t>(bpp) ? cur[i - bpp] : 0, b = up ? up[i] : 0,
                c = (up && i >= static_cast<std::size_t>(bpp)) ? up[i - bpp] : 0;
      const int pred = f == 0 ? 0 : f == 1 ? a : f == 2 ? b : f == 3 ? (a + b) / 2 : paeth(a, b, c);
      raw.push_back(static_cast<std::uint8_t>(cur[i] - pred));
    }
  }
  uLongf zn = compressBound(static_cast<uLong>(raw.size()));
  std::vector<std::uint8_t> z(zn);
  compress2(z.data(), &zn, raw.data(), static_cast<uLong>(raw.size()), 6);
  z.resize(zn);
  std::vector<std::uint8_t> o = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  put32(ihdr, static_cast<std::uint32_t>(w));
  put32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {8, static_cast<std::uint8_t>(colour_type), 0, 0, 0});
  chunk(o, "IHDR", ihdr.data(), ihdr.size());
  const std::size_t step = (z.size() + parts - 1) / parts;
  for (std::size_t at = 0; at < z.size(); at += step) chunk(o, "IDAT", z.data() + at, std::min(step, z.size() - at));
  chunk(o, "IEND", nullptr, 0);
  return o;
}

// libpng's simplified reader: the reference answer.
std::vector<std::uint8_t> libpng_decode(const std::vector<std::uint8_t>& file, bool bgr) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  EXPECT_TRUE(png_image_begin_read_from_memory(&img, file.data(), file.size())) << img.message;
  img.format = bgr ? PNG_FORMAT_BGR : PNG_FORMAT_RGB;
  std::vector<std::uint8_t> out(PNG_IMAGE_SIZE(img));
  EXPECT_TRUE(png_image_finish_read(&img, nullptr, out.data(), 0, nullptr)) << img.message;
  return out;
}

std::vector<std::uint8_t> noise(std::size_t n, unsigned seed, bool opaque_alpha_every4 = false) {
  std::mt19937 g(seed);
  std::vector<std::uint8_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint8_t>((i % 97 < 40) ? 0 : g());  // runs of black and noise
  if (opaque_alpha_every4)
    for (std::size_t i = 3; i < n; i += 4) v[i] = 255;
  return v;
}

PixelSink into(std::vector<std::uint8_t>& v) {
  return [&v](int w, int h) {
    v.resize(static_cast<std::size_t>(w) * h * 3);
    return v.data();
  };
}

}  // namespace

TEST(PngDecode, EveryFilterTypeMatchesLibpngForGreyRgbAndOpaqueRgba) {
  const int w = 37, h = 23;  // odd sizes: no row is a multiple of a vector width
  for (int type : {0, 2, 6}) {
    const int bpp = type == 0 ? 1 : type == 2 ? 3 : 4;
    auto px = noise(static_cast<std::size_t>(w) * h * bpp, 7u + type, type == 6);
    for (int parts : {1, 3}) {
      auto file = png_with_every_filter(px, w, h, type, parts);
      for (bool bgr : {false, true}) {
        std::string err;
        auto got = decode_png(file.data(), file.size(), &err, bgr ? PixelOrder::bgr : PixelOrder::rgb);
        ASSERT_TRUE(got) << "colour type " << type << ": " << err;
        EXPECT_EQ(got->width, w);
        EXPECT_EQ(got->height, h);
        EXPECT_EQ(got->channels, 3);
        EXPECT_EQ(got->pixels, libpng_decode(file, bgr)) << "colour type " << type << ", " << parts << " IDAT, bgr " << bgr;
        std::vector<std::uint8_t> fast;
        EXPECT_TRUE(detail::decode_png_fast(file.data(), file.size(), into(fast), bgr ? PixelOrder::bgr : PixelOrder::rgb))
            << "colour type " << type << " takes the libdeflate path, not the libpng fallback";
        EXPECT_EQ(fast, got->pixels);
      }
    }
  }
}

TEST(PngDecode, TranslucentRgbaIsCompositedLikeLibpng) {
  const int w = 16, h = 9;
  auto px = noise(static_cast<std::size_t>(w) * h * 4, 3u);  // alpha varies
  auto file = png_with_every_filter(px, w, h, 6);
  std::string err;
  auto got = decode_png(file.data(), file.size(), &err);
  ASSERT_TRUE(got) << err;
  EXPECT_EQ(got->pixels, libpng_decode(file, false));
  std::vector<std::uint8_t> fast;
  EXPECT_FALSE(detail::decode_png_fast(file.data(), file.size(), into(fast), PixelOrder::rgb)) << "translucent pixels are left to libpng";
}

TEST(PngDecode, OwnEncoderRoundTripsAtFrameSize) {
  auto px = noise(1024 * 1024 * 3, 11u);
  auto file = encode_png(px.data(), 1024, 1024, 3);
  std::string err;
  auto got = decode_png(file.data(), file.size(), &err);
  ASSERT_TRUE(got) << err;
  EXPECT_EQ(got->pixels, px);
}

TEST(PngEncode, EveryLevelIsReadByLibpngExactly) {
  // long runs (> 258), runs of exactly 3, 1-2 byte tails after a run, noise (worst case), flat
  std::vector<std::vector<std::uint8_t>> images;
  images.push_back(std::vector<std::uint8_t>(300 * 200 * 3, 0));
  images.push_back(noise(300 * 200 * 3, 21u));
  std::vector<std::uint8_t> runs(300 * 200 * 3);
  for (std::size_t i = 0; i < runs.size(); ++i) runs[i] = static_cast<std::uint8_t>((i / ((i % 7) + 1)) % 5 == 0 ? 9 : (i * 31) % 11);
  images.push_back(runs);
  std::vector<std::uint8_t> ramp(300 * 200 * 3);
  for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<std::uint8_t>(i / 261);  // runs of 261 = 258 + 3
  images.push_back(ramp);
  for (std::size_t k = 0; k < images.size(); ++k)
    for (int level : {1, 6}) {
      auto file = encode_png(images[k].data(), 300, 200, 3, level);
      EXPECT_EQ(libpng_decode(file, false), images[k]) << "image " << k << ", level " << level;
    }
  const std::uint8_t one[3] = {200, 100, 50};
  auto tiny = encode_png(one, 1, 1, 3);
  EXPECT_EQ(libpng_decode(tiny, false), std::vector<std::uint8_t>(one, one + 3));
  std::vector<std::uint8_t> grey(33 * 17);
  for (std::size_t i = 0; i < grey.size(); ++i) grey[i] = static_cast<std::uint8_t>(i < 300 ? 0 : i);
  auto g = encode_png(grey.data(), 33, 17, 1);
  std::vector<std::uint8_t> rgb;
  for (auto v : grey) rgb.insert(rgb.end(), {v, v, v});
  EXPECT_EQ(libpng_decode(g, false), rgb);
}

TEST(PngDecode, DamagedFilesAreRejectedWithAReason) {
  auto px = noise(40 * 30 * 3, 5u);
  auto good = png_with_every_filter(px, 40, 30, 2);
  std::string err;
  auto bad_crc = good;
  bad_crc[good.size() - 20] ^= 0x55;  // inside the IDAT data: its CRC no longer matches
  EXPECT_FALSE(decode_png(bad_crc.data(), bad_crc.size(), &err)) << "IDAT CRC mismatch";
  EXPECT_FALSE(err.empty());
  err.clear();
  EXPECT_FALSE(decode_png(good.data(), good.size() - 30, &err)) << "truncated";
  EXPECT_FALSE(err.empty());
  err.clear();
  EXPECT_FALSE(decode_png(good.data() + 1, good.size() - 1, &err)) << "no signature";
  EXPECT_NE(err.find("not a PNG"), std::string::npos) << err;
  const std::uint8_t junk[4] = {1, 2, 3, 4};
  EXPECT_FALSE(decode_png(junk, 4, &err));
}

// Found by the fuzzer (fuzz/regressions/png_base64/base64-nonzero-pad-bits): "IQ5=" decoded to the
// same two bytes as "IQ4=", the set bits below the last byte dropped without a word. A strict
// decoder has one spelling per value, so a corrupted last character is an error.
TEST(Base64, RejectsPaddingBitsThatAreNotZero) {
  std::string err;
  auto ok = sm::codec::base64_decode("U3BhY2VNaW5kIQ==", &err);
  ASSERT_TRUE(ok) << err;
  EXPECT_EQ(std::string(ok->begin(), ok->end()), "SpaceMind!");
  EXPECT_TRUE(sm::codec::base64_decode("U3BhY2VNaW5kISE=", &err)) << err;
  EXPECT_FALSE(sm::codec::base64_decode("U3BhY2VNaW5kIR==", &err)) << "one byte, bits left in the second character";
  EXPECT_NE(err.find("offset 13 has padding bits set"), std::string::npos) << err;
  EXPECT_FALSE(sm::codec::base64_decode("U3BhY2VNaW5kIQ5=", &err)) << "two bytes, bits left in the third character";
  EXPECT_NE(err.find("offset 14 has padding bits set"), std::string::npos) << err;
  EXPECT_FALSE(sm::codec::base64_decode_string("U3BhY2VNaW5kIQ5=", &err));
}
