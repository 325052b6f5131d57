#include "spacemind/codec/png.hpp"

#include <libdeflate.h>
#include <png.h>
#include <zlib.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>

namespace sm::codec {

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

// Run-length deflate with the fixed Huffman code (RFC 1951, 3.2.6): one block, a literal or a
// distance-1 match at each position. 10-20x faster than zlib's Z_RLE on rendered frames (long
// runs of black and of flat shading after the "up" filter), at 2-4x its size.
struct FixedCode {
  std::uint32_t bits;  // bit-reversed, ready for an LSB-first stream
  std::uint8_t len;
};
struct FixedTables {
  FixedCode literal[257];  // 0-255 and end-of-block
  FixedCode match[259];    // length 3-258: length code, extra bits, distance code 0 (distance 1)
};
std::uint32_t reversed(std::uint32_t c, int n) {
  std::uint32_t r = 0;
  for (int i = 0; i < n; ++i) r = (r << 1) | ((c >> i) & 1u);
  return r;
}
const FixedTables& fixed_tables() {
  static const FixedTables t = [] {
    FixedTables f{};
    auto code = [](int sym) -> FixedCode {
      if (sym < 144) return {reversed(0x30 + sym, 8), 8};
      if (sym < 256) return {reversed(0x190 + sym - 144, 9), 9};
      if (sym < 280) return {reversed(sym - 256, 7), 7};
      return {reversed(0xC0 + sym - 280, 8), 8};
    };
    for (int v = 0; v <= 256; ++v) f.literal[v] = code(v);
    static const int base[29] = {3,  4,  5,  6,  7,  8,  9,  10, 11,  13,  15,  17,  19,  23, 27,
                                 31, 35, 43, 51, 59, 67, 83, 99, 115, 131, 163, 195, 227, 258};
    static const int extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
    for (int len = 3; len <= 258; ++len) {
      int k = 0;
      for (int j = 0; j < 28; ++j)
        if (base[j] <= len) k = j;
      if (len == 258) k = 28;
      const FixedCode lc = code(257 + k);
      // length code, then its extra bits (LSB first), then the 5-bit distance code 0
      f.match[len] = {lc.bits | (static_cast<std::uint32_t>(len - base[k]) << lc.len), static_cast<std::uint8_t>(lc.len + extra[k] + 5)};
    }
    return f;
  }();
  return t;
}
// Returns the bytes written to `out` (capacity >= n * 9 / 8 + 16).
std::size_t rle_deflate_fixed(const std::uint8_t* in, std::size_t n, std::uint8_t* out) {
  const FixedTables& t = fixed_tables();
  std::uint8_t* o = out;
  std::uint64_t buf = 0;
  int bits = 0;
  auto put = [&](std::uint32_t v, int k) {
    buf |= static_cast<std::uint64_t>(v) << bits;
    bits += k;
    if (bits >= 32) {  // byte by byte: the stream is the same on any endianness
      o[0] = static_cast<std::uint8_t>(buf), o[1] = static_cast<std::uint8_t>(buf >> 8);
      o[2] = static_cast<std::uint8_t>(buf >> 16), o[3] = static_cast<std::uint8_t>(buf >> 24);
      o += 4;
      buf >>= 32;
      bits -= 32;
    }
  };
  put(3, 3);  // BFINAL = 1, BTYPE = 01 (fixed Huffman)
  std::size_t i = 0;
  while (i < n) {
    if (i > 0) {
      const std::uint8_t v = in[i - 1];
      const std::uint64_t pattern = 0x0101010101010101ull * v;
      std::size_t j = i;
      for (std::uint64_t w; j + 8 <= n; j += 8) {
        std::memcpy(&w, in + j, 8);
        if (w != pattern) break;
      }
      while (j < n && in[j] == v) ++j;
      if (j - i >= 3) {
        for (std::size_t left = j - i; left >= 3;) {
          const std::size_t len = std::min<std::size_t>(left, 258);
          put(t.match[len].bits, t.match[len].len);
          left -= len, i += len;
        }
        continue;  // a 1-2 byte tail goes out as literals
      }
    }
    put(t.literal[in[i]].bits, t.literal[in[i]].len);
    ++i;
  }
  put(t.literal[256].bits, t.literal[256].len);  // end of block
  while (bits > 0) *o++ = static_cast<std::uint8_t>(buf), buf >>= 8, bits -= 8;
  return static_cast<std::size_t>(o - out);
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
  // Level 1: our run-length encoder (fast; rendered frames are runs of black and of flat shading).
  // Higher levels: zlib. Either way raw deflate in a zlib wrapper written here, with libdeflate's
  // Adler-32 (several times faster than zlib's).
  const std::size_t zcap = raw_size + raw_size / 8 + 64;
  std::unique_ptr<std::uint8_t[]> z(new std::uint8_t[zcap]);
  z[0] = 0x78, z[1] = level <= 1 ? 0x01 : 0x9c;  // 32 KiB window, level hint; (z0 * 256 + z1) % 31 == 0
  std::size_t zlen = 2;
  if (level <= 1) {
    zlen += rle_deflate_fixed(raw.get(), raw_size, z.get() + 2);
  } else {
    z_stream zs{};
    deflateInit2(&zs, level, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY);
    zs.next_in = raw.get();
    zs.avail_in = static_cast<uInt>(raw_size);
    zs.next_out = z.get() + 2;
    zs.avail_out = static_cast<uInt>(zcap - 6);
    deflate(&zs, Z_FINISH);
    zlen += zs.total_out;
    deflateEnd(&zs);
  }
  const std::uint32_t adler = libdeflate_adler32(1, raw.get(), raw_size);
  for (int sh = 24; sh >= 0; sh -= 8) z[zlen++] = static_cast<std::uint8_t>(adler >> sh);
  std::vector<std::uint8_t> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::uint8_t ihdr[13];
  for (int i = 0; i < 4; ++i) ihdr[i] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(w) >> (24 - 8 * i));
  for (int i = 0; i < 4; ++i) ihdr[4 + i] = static_cast<std::uint8_t>(static_cast<std::uint32_t>(h) >> (24 - 8 * i));
  ihdr[8] = 8;                      // bit depth
  ihdr[9] = channels == 3 ? 2 : 0;  // colour type: truecolour or grey
  ihdr[10] = ihdr[11] = ihdr[12] = 0;
  chunk(out, "IHDR", ihdr, 13);
  chunk(out, "IDAT", z.get(), zlen);
  chunk(out, "IEND", nullptr, 0);
  return out;
}

namespace {
std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

// Reverses one PNG row filter: `in` is the filtered row (after its filter byte), `up` the previous
// unfiltered row (nullptr for the first), `out` receives the unfiltered row.
bool unfilter_row(std::uint8_t filter, const std::uint8_t* __restrict in, const std::uint8_t* __restrict up, std::uint8_t* __restrict out,
                  std::size_t n, std::size_t bpp) {
  switch (filter) {
    case 0: std::memcpy(out, in, n); return true;
    case 1:
      for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(in[i] + (i >= bpp ? out[i - bpp] : 0));
      return true;
    case 2:
      if (!up)
        std::memcpy(out, in, n);
      else
        for (std::size_t i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(in[i] + up[i]);
      return true;
    case 3:
      for (std::size_t i = 0; i < n; ++i) {
        const int l = i >= bpp ? out[i - bpp] : 0, u = up ? up[i] : 0;
        out[i] = static_cast<std::uint8_t>(in[i] + ((l + u) >> 1));
      }
      return true;
    case 4:
      for (std::size_t i = 0; i < n; ++i) {
        const bool left = i >= bpp;
        const int l = left ? out[i - bpp] : 0, u = up ? up[i] : 0, c = left && up ? up[i - bpp] : 0;
        const int p = l + u - c, pa = std::abs(p - l), pb = std::abs(p - u), pc = std::abs(p - c);
        out[i] = static_cast<std::uint8_t>(in[i] + (pa <= pb && pa <= pc ? l : pb <= pc ? u : c));
      }
      return true;
    default: return false;
  }
}
}  // namespace

bool png_dimensions(const std::uint8_t* d, std::size_t n, int* width, int* height) {
  if (n < 33 || std::memcmp(d, "\x89PNG\r\n\x1a\n", 8) != 0 || be32(d + 8) != 13 || std::memcmp(d + 12, "IHDR", 4) != 0) return false;
  const std::uint32_t w = be32(d + 16), h = be32(d + 20);
  if (w == 0 || h == 0 || w > 0x7fffffffu || h > 0x7fffffffu) return false;
  *width = static_cast<int>(w), *height = static_cast<int>(h);
  return true;
}

namespace detail {
bool decode_png_fast(const std::uint8_t* d, std::size_t n, const PixelSink& sink, PixelOrder order) {
  int w = 0, h = 0;
  if (!png_dimensions(d, n, &w, &h)) return false;
  const int depth = d[24], type = d[25], interlace = d[28];
  const std::size_t bpp = type == 0 ? 1 : type == 2 ? 3 : type == 6 ? 4 : 0;
  if (depth != 8 || bpp == 0 || interlace != 0 || d[26] != 0 || d[27] != 0 || w > 16384 || h > 16384) return false;
  // IDAT chunks, CRC-checked; one (the usual case) is inflated in place, several are joined first
  const std::uint8_t* zdata = nullptr;
  std::size_t zsize = 0;
  std::vector<std::uint8_t> joined;
  int idats = 0;
  bool ended = false;
  for (std::size_t o = 8; o + 12 <= n;) {
    const std::uint32_t len = be32(d + o);
    if (len > n - o - 12) return false;
    if (libdeflate_crc32(0, d + o + 4, len + 4) != be32(d + o + 8 + len)) return false;
    const std::uint8_t* type_p = d + o + 4;
    if (std::memcmp(type_p, "IDAT", 4) == 0) {
      if (++idats == 2) joined.assign(zdata, zdata + zsize);
      if (idats >= 2)
        joined.insert(joined.end(), d + o + 8, d + o + 8 + len);
      else
        zdata = d + o + 8, zsize = len;
    }
    if (std::memcmp(type_p, "IEND", 4) == 0) {
      ended = true;
      break;
    }
    o += 12 + len;
  }
  if (!ended || idats == 0) return false;
  if (idats >= 2) zdata = joined.data(), zsize = joined.size();
  const std::size_t row = static_cast<std::size_t>(w) * bpp, raw_size = (row + 1) * h;
  std::unique_ptr<std::uint8_t[]> raw(new std::uint8_t[raw_size]);
  thread_local std::unique_ptr<libdeflate_decompressor, void (*)(libdeflate_decompressor*)> inflater(libdeflate_alloc_decompressor(),
                                                                                                     libdeflate_free_decompressor);
  std::size_t got = 0;
  if (!inflater || libdeflate_zlib_decompress(inflater.get(), zdata, zsize, raw.get(), raw_size, &got) != LIBDEFLATE_SUCCESS ||
      got != raw_size)
    return false;
  std::uint8_t* out = sink(w, h);
  if (!out) return false;
  // RGB in RGB order unfilters straight into the caller's rows; the rest through two scratch rows
  const bool direct = bpp == 3 && order == PixelOrder::rgb, bgr = order == PixelOrder::bgr;
  std::vector<std::uint8_t> rows(direct ? 0 : 2 * row);
  const std::uint8_t* up = nullptr;
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* in = raw.get() + (row + 1) * y;
    std::uint8_t* dst = out + static_cast<std::size_t>(w) * 3 * y;
    std::uint8_t* cur = direct ? dst : rows.data() + (y % 2) * row;
    if (!unfilter_row(in[0], in + 1, up, cur, row, bpp)) return false;
    up = cur;
    if (direct) continue;
    if (bpp == 1) {
      for (int x = 0; x < w; ++x) dst[3 * x] = dst[3 * x + 1] = dst[3 * x + 2] = cur[x];
      continue;
    }
    for (int x = 0; x < w; ++x) {
      const std::uint8_t* p = cur + bpp * x;
      if (bpp == 4 && p[3] != 255) return false;  // translucent: libpng composites it
      dst[3 * x] = bgr ? p[2] : p[0], dst[3 * x + 1] = p[1], dst[3 * x + 2] = bgr ? p[0] : p[2];
    }
  }
  return true;
}
}  // namespace detail

bool decode_png_into(const std::uint8_t* data, std::size_t size, const PixelSink& sink, std::string* error, PixelOrder order) {
  if (detail::decode_png_fast(data, size, sink, order)) return true;
  png_image img;
  std::memset(&img, 0, sizeof img);
  img.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&img, data, size)) {
    if (error) *error = std::string("not a PNG: ") + img.message;
    return false;
  }
  img.format = order == PixelOrder::bgr ? PNG_FORMAT_BGR : PNG_FORMAT_RGB;
  std::uint8_t* out = sink(static_cast<int>(img.width), static_cast<int>(img.height));
  if (!out || !png_image_finish_read(&img, nullptr, out, 0, nullptr)) {
    if (error) *error = std::string("corrupt PNG: ") + (out ? img.message : "no memory for the pixels");
    png_image_free(&img);
    return false;
  }
  return true;
}

std::optional<DecodedImage> decode_png(const std::uint8_t* data, std::size_t size, std::string* error, PixelOrder order) {
  DecodedImage img;
  auto sink = [&img](int w, int h) {
    img.width = w, img.height = h, img.channels = 3;
    img.pixels.resize(static_cast<std::size_t>(w) * h * 3);
    return img.pixels.data();
  };
  if (!decode_png_into(data, size, sink, error, order)) return std::nullopt;
  return img;
}

}  // namespace sm::codec
