#include "spacemind/codec/base64.hpp"

#include <array>

namespace sm::codec {

namespace {

constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

template <class Out>
bool decode(std::string_view t, Out& out, std::string* error) {
  static const auto table = [] {
    std::array<int, 256> a{};
    a.fill(-1);
    for (int i = 0; i < 64; ++i) a[static_cast<unsigned char>(kB64[i])] = i;
    return a;
  }();
  if (t.size() % 4 != 0) {
    if (error) *error = "base64 length " + std::to_string(t.size()) + " is not a multiple of 4 (truncated?)";
    return false;
  }
  out.resize(t.size() / 4 * 3);
  std::size_t o = 0;
  for (std::size_t i = 0; i < t.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int k = 0; k < 4; ++k) {
      const unsigned char c = static_cast<unsigned char>(t[i + k]);
      if (c == '=' && i + 4 == t.size() && k >= 2) {
        v[k] = 0;
        ++pad;
        continue;
      }
      if (pad || table[c] < 0) {
        if (error) *error = "invalid base64 character at offset " + std::to_string(i + k);
        return false;
      }
      v[k] = table[c];
    }
    const std::uint32_t x = (v[0] << 18) | (v[1] << 12) | (v[2] << 6) | v[3];
    // The bits below the last byte must be zero (RFC 4648 3.5): else two texts decode to the same
    // bytes, and a corrupted last character goes unnoticed.
    if ((pad == 2 && (x & 0xFFFF) != 0) || (pad == 1 && (x & 0xFF) != 0)) {
      if (error) *error = "base64 character at offset " + std::to_string(i + 3 - pad) + " has padding bits set (not a canonical encoding)";
      return false;
    }
    out[o++] = static_cast<typename Out::value_type>(x >> 16);
    if (pad < 2) out[o++] = static_cast<typename Out::value_type>(x >> 8);
    if (pad < 1) out[o++] = static_cast<typename Out::value_type>(x);
  }
  out.resize(o);
  return true;
}

}  // namespace

std::string base64_encode(const std::uint8_t* d, std::size_t n) {
  std::string out;
  out.resize(4 * ((n + 2) / 3));
  std::size_t o = 0, i = 0;
  for (; i + 2 < n; i += 3) {
    const std::uint32_t v = (d[i] << 16) | (d[i + 1] << 8) | d[i + 2];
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

std::optional<std::vector<std::uint8_t>> base64_decode(std::string_view text, std::string* error) {
  std::vector<std::uint8_t> out;
  if (!decode(text, out, error)) return std::nullopt;
  return out;
}

std::optional<std::string> base64_decode_string(std::string_view text, std::string* error) {
  std::string out;
  if (!decode(text, out, error)) return std::nullopt;
  return out;
}

}  // namespace sm::codec
