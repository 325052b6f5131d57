// Encoders and decoders the Redis contract needs (also used by perception, the model client and the
// stand-in: the one PNG path of the project): PNG (8-bit RGB, zlib) and standard base64.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace sm::sim {

// 8-bit RGB (channels = 3) or grey (channels = 1) PNG, "up" filter. Level 1: our run-length
// deflate with the fixed Huffman code (~0.2-0.6 ms for a 1024x1024 frame, 10-20x faster than zlib,
// files 2-4x larger); levels 2-9: zlib, smaller and slower.
std::vector<std::uint8_t> encode_png(const std::uint8_t* pixels, int width, int height, int channels, int level = 1);

struct DecodedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
};
enum class PixelOrder { rgb, bgr };  // bgr: OpenCV's order
// Decodes any 8-bit PNG to 3 channels. 8-bit non-interlaced grey/RGB/opaque RGBA (every frame the
// backends send) goes through libdeflate, CRCs and Adler-32 checked; everything else, and anything
// that path rejects, through libpng, whose message says what is wrong. nullopt and *error on failure.
std::optional<DecodedImage> decode_png(const std::uint8_t* data, std::size_t size, std::string* error,
                                       PixelOrder order = PixelOrder::rgb);
namespace detail {
// decode_png's fast path alone: the common case without libpng: 8-bit, non-interlaced grey, RGB or
// opaque RGBA. libdeflate inflates these mostly-black frames ~30x faster than zlib. nullopt: not
// handled here (libpng then decides, and says what is wrong with a bad file).
std::optional<DecodedImage> decode_png_fast(const std::uint8_t* data, std::size_t size, PixelOrder order);
}  // namespace detail

// Keeps freed MiB-sized buffers in the heap instead of returning them to the kernel: page faults on
// fresh buffers cost more than the work on them in a VM (see design/toolchain-notes.md). Call once
// at the start of a program that makes a frame buffer per capture.
void keep_large_buffers_in_heap();

std::string base64_encode(const std::uint8_t* data, std::size_t size);
// Strict: rejects characters outside the alphabet, bad padding and truncated input.
std::optional<std::vector<std::uint8_t>> base64_decode(const std::string& text, std::string* error);

}  // namespace sm::sim
