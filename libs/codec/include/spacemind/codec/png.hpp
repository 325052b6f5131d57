// The one PNG path of the project (the Redis contract, perception, the model client, the stand-in,
// the simulator): encode 8-bit RGB or grey, decode any 8-bit PNG to 3 channels.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace sm::codec {

// 8-bit RGB (channels = 3) or grey (channels = 1) PNG, "up" filter. Level 1: our run-length
// deflate with the fixed Huffman code (~0.2-0.6 ms for a 1024x1024 frame, 10-20x faster than zlib,
// files 2-4x larger); levels 2-9: zlib, smaller and slower.
std::vector<std::uint8_t> encode_png(const std::uint8_t* pixels, int width, int height, int channels, int level = 1);

struct DecodedImage {
  int width = 0, height = 0, channels = 0;
  std::vector<std::uint8_t> pixels;
};
enum class PixelOrder { rgb, bgr };  // bgr: OpenCV's order
// Width and height from a PNG's signature and IHDR, without decoding. False when it is not a PNG.
bool png_dimensions(const std::uint8_t* data, std::size_t size, int* width, int* height);
// Where decoded pixels go: called with the size, returns room for width * height * 3 bytes (it may
// be called again with the same size if the fast path gives up), or nullptr to stop.
using PixelSink = std::function<std::uint8_t*(int width, int height)>;
// Decodes any 8-bit PNG to 3 channels straight into the sink's memory (a cv::Mat, a vector). 8-bit
// non-interlaced grey/RGB/opaque RGBA (every frame the backends send) goes through libdeflate, CRCs
// and Adler-32 checked; everything else, and anything that path rejects, through libpng, whose
// message says what is wrong. False and *error on failure.
bool decode_png_into(const std::uint8_t* data, std::size_t size, const PixelSink& sink, std::string* error,
                     PixelOrder order = PixelOrder::rgb);
// decode_png_into into a DecodedImage.
std::optional<DecodedImage> decode_png(const std::uint8_t* data, std::size_t size, std::string* error, PixelOrder order = PixelOrder::rgb);
namespace detail {
// The fast path alone: 8-bit, non-interlaced grey, RGB or opaque RGBA. libdeflate inflates these
// mostly-black frames ~30x faster than zlib. False: not handled here (libpng then decides).
bool decode_png_fast(const std::uint8_t* data, std::size_t size, const PixelSink& sink, PixelOrder order);
}  // namespace detail

}  // namespace sm::codec
