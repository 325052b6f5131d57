#include "spacemind/sim/codec.hpp"

#include <malloc.h>
#include <png.h>
#include <zlib.h>

#include <array>
#include <cstring>
#include <memory>

namespace sm::sim {

namespace {
void put_u32(std::vector<std::uint8_t>& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<std::uint8_t>(v >> s));
}
void chunk(std::vector<std::uint8_t>& out, const char type[4], const std::uint8_t* data, std::size_t n) {
  put_u32(out, static_cast<std::uint32_t>(n));
  std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (n) out.insert(out.end(), data, data + n);
  put_u32(out, static_cast<std::uint32_t>(crc32(0, out.data() + start, static_cast<uInt>(n + 4))));
}
}  // namespace

std::vector<std::uint8_t> encode_png(const std::uint8_t* px, int w, int h, int channels, int level) {
  const std::size_t row = static_cast<std::size_t>(w) * channels;
  const std::size_t raw_size = (row + 1) * h;
  std::unique_ptr<std::uint8_t[]> raw(new std::uint8_t[raw_size]);  // fully written: no zeroing
  for (int y = 0; y < h; ++y) {
    std::uint8_t* __restrict dst = &raw[(row + 1) * y];
    const std::uint8_t* __restrict src = px + row * y;
    if (y == 0) {
      dst[0] = 0;  // none
      std::memcpy(dst + 1, src, row);
    } else {
      dst[0] = 2;  // up
      const std::uint8_t* __restrict prev = src - row;
      for (std::size_t i = 0; i < row; ++i) dst[1 + i] = static_cast<std::uint8_t>(src[i] - prev[i]);
    }
  }
  // Run-length deflate: rendered frames are runs of black and of flat shading, which RLE finds at a
  // fraction of the cost of the usual string matching.
  z_stream zs{};
  deflateInit2(&zs, level, Z_DEFLATED, 15, 8, level <= 1 ? Z_RLE : Z_DEFAULT_STRATEGY);
  const std::size_t zcap = deflateBound(&zs, static_cast<uLong>(raw_size));
  std::unique_ptr<std::uint8_t[]> z(new std::uint8_t[zcap]);
  zs.next_in = raw.get();
  zs.avail_in = static_cast<uInt>(raw_size);
  zs.next_out = z.get();
  zs.avail_out = static_cast<uInt>(zcap);
  deflate(&zs, Z_FINISH);
  const std::size_t zlen = zs.total_out;
  deflateEnd(&zs);
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::uint8_t ihdr[13];
  for (int i = 0; i < 4; ++i) ihdr[i] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(w) >> (24 - 8 * i));
  for (int i = 0; i < 4; ++i) ihdr[4 + i] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(h) >> (24 - 8 * i));
  ihdr[8] = 8;                       // bit depth
  ihdr[9] = channels == 3 ? 2 : 0;   // colour type: truecolour or grey
  ihdr[10] = ihdr[11] = ihdr[12] = 0;
  chunk(out, "IHDR", ihdr, 13);
  chunk(out, "IDAT", z.get(), zlen);
  chunk(out, "IEND", nullptr, 0);
  return out;
}

std::optional<DecodedImage> decode_png(const std::uint8_t* data, std::size_t size, std::string* error) {
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&img, data, size)) {
    if (error) *error = std::string("not a PNG: ") + img.message;
    return std::nullopt;
  }
  img.format = PNG_FORMAT_RGB;
  DecodedImage out;
  out.width = static_cast<int>(img.width);
  out.height = static_cast<int>(img.height);
  out.channels = 3;
  out.pixels.resize(PNG_IMAGE_SIZE(img));
  if (!png_image_finish_read(&img, nullptr, out.pixels.data(), 0, nullptr)) {
    if (error) *error = std::string("corrupt PNG: ") + img.message;
    png_image_free(&img);
    return std::nullopt;
  }
  return out;
}

void keep_large_buffers_in_heap() {
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TOP_PAD, 64 * 1024 * 1024);
}

static const char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64_encode(const std::uint8_t* d, std::size_t n) {
  std::string out;
  out.resize(4 * ((n + 2) / 3));
  std::size_t o = 0, i = 0;
  for (; i + 2 < n; i += 3) {
    std::uint32_t v = (d[i] << 16) | (d[i + 1] << 8) | d[i + 2];
    out[o++] = kB64[v >> 18], out[o++] = kB64[(v >> 12) & 63], out[o++] = kB64[(v >> 6) & 63], out[o++] = kB64[v & 63];
  }
  if (i < n) {
    std::uint32_t v = d[i] << 16;
    if (i + 1 < n) v |= d[i + 1] << 8;
    out[o++] = kB64[v >> 18];
    out[o++] = kB64[(v >> 12) & 63];
    out[o++] = i + 1 < n ? kB64[(v >> 6) & 63] : '=';
    out[o++] = '=';
  }
  return out;
}

std::optional<std::vector<std::uint8_t>> base64_decode(const std::string& t, std::string* error) {
  static const auto table = [] {
    std::array<int, 256> a{};
    a.fill(-1);
    for (int i = 0; i < 64; ++i) a[static_cast<unsigned char>(kB64[i])] = i;
    return a;
  }();
  if (t.size() % 4 != 0) {
    if (error) *error = "base64 length " + std::to_string(t.size()) + " is not a multiple of 4 (truncated?)";
    return std::nullopt;
  }
  std::vector<std::uint8_t> out;
  out.reserve(t.size() / 4 * 3);
  for (std::size_t i = 0; i < t.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      unsigned char c = static_cast<unsigned char>(t[i + k]);
      if (c == '=' && i + 4 == t.size() && k >= 2) {
        v[k] = 0;
        ++pad;
        continue;
      }
      if (pad || table[c] < 0) {
        if (error) *error = "invalid base64 character at offset " + std::to_string(i + k);
        return std::nullopt;
      }
      v[k] = table[c];
    }
    std::uint32_t x = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    out.push_back(static_cast<std::uint8_t>(x >> 16));
    if (pad < 2) out.push_back(static_cast<std::uint8_t>(x >> 8));
    if (pad < 1) out.push_back(static_cast<std::uint8_t>(x));
  }
  return out;
}

}  // namespace sm::sim
