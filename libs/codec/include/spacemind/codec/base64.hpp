// Standard base64 (RFC 4648, with padding): the one implementation in the project. The Redis
// contract carries PNGs in it, MCP image content and OpenAI data URLs too.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sm::codec {

std::string base64_encode(const std::uint8_t* data, std::size_t size);
inline std::string base64_encode(std::string_view bytes) {
  return base64_encode(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size());
}

// Strict: rejects characters outside the alphabet, bad padding and truncated input; *error says
// which and where.
std::optional<std::vector<std::uint8_t>> base64_decode(std::string_view text, std::string* error);
// The same, into a byte string (the model client and the tools keep encoded images in strings).
std::optional<std::string> base64_decode_string(std::string_view text, std::string* error);

}  // namespace sm::codec
