// The PNG decoder (libs/codec: our libdeflate fast path, then libpng) and strict base64. The first
// byte picks the entry: a PNG file, the fast path alone, base64 text, or base64 of a PNG as the
// Redis contract carries it. Decoded images are encoded again and must decode to the same pixels.
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "spacemind/codec/base64.hpp"
#include "spacemind/codec/png.hpp"

namespace cd = sm::codec;

namespace {

void must(bool ok) {
  if (!ok) __builtin_trap();
}

// A sink that refuses absurd frames the way the callers do (the contract's 16384 side bound) and
// keeps the memory of one decode bounded for the fuzzer.
void decode(const std::uint8_t* data, std::size_t size, bool fast_only) {
  std::vector<std::uint8_t> pixels;
  int w = 0, h = 0;
  const cd::PixelSink sink = [&](int width, int height) -> std::uint8_t* {
    must(width > 0 && height > 0);
    if (static_cast<long long>(width) * height > 4'000'000) return nullptr;
    w = width;
    h = height;
    pixels.assign(static_cast<std::size_t>(width) * height * 3, 0);
    return pixels.data();
  };
  std::string error;
  const bool ok = fast_only ? cd::detail::decode_png_fast(data, size, sink, cd::PixelOrder::rgb)
                            : cd::decode_png_into(data, size, sink, &error, (size & 1) ? cd::PixelOrder::bgr : cd::PixelOrder::rgb);
  if (!ok) {
    must(fast_only || !error.empty());  // a failure says why
    return;
  }
  int dw = 0, dh = 0;
  must(cd::png_dimensions(data, size, &dw, &dh) && dw == w && dh == h);
  if (!fast_only && !(size & 1)) {  // rgb: our encoder's output decodes to the same pixels
    const auto png = cd::encode_png(pixels.data(), w, h, 3, 1);
    auto back = cd::decode_png(png.data(), png.size(), &error);
    must(back && back->width == w && back->height == h && back->pixels == pixels);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::uint8_t* body = data + 1;
  const std::size_t n = size - 1;
  int w = 0, h = 0;
  (void)cd::png_dimensions(body, n, &w, &h);
  switch (data[0] % 4) {
    case 0: decode(body, n, false); break;
    case 1: decode(body, n, true); break;
    case 2: {
      std::string error;
      const std::string_view text(reinterpret_cast<const char*>(body), n);
      auto bytes = cd::base64_decode(text, &error);
      auto str = cd::base64_decode_string(text, &error);
      must(bytes.has_value() == str.has_value());
      if (bytes) {
        must(std::string(bytes->begin(), bytes->end()) == *str);
        must(cd::base64_encode(bytes->data(), bytes->size()) == text);  // strict: one spelling per value
      }
      // And any bytes encode to text that decodes back to them.
      const std::string enc = cd::base64_encode(body, n);
      auto round = cd::base64_decode(enc, &error);
      must(round && round->size() == n && (n == 0 || std::memcmp(round->data(), body, n) == 0));
      break;
    }
    case 3: {
      std::string error;
      auto png = cd::base64_decode(std::string_view(reinterpret_cast<const char*>(body), n), &error);
      if (png) decode(png->data(), png->size(), false);
      break;
    }
  }
  return 0;
}
