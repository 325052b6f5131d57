// The sequential MCAP reader (what it reads and tolerates: mcap.hpp).
#include <lz4frame.h>
#include <sys/stat.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "spacemind/mcap/mcap.hpp"

namespace sm::mcap {
namespace {

using namespace format;

std::uint64_t le(const char* p, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = v << 8 | static_cast<std::uint8_t>(p[i]);
  return v;
}

// Little-endian fields of one record's content; a field past its end means a malformed record.
class In {
 public:
  In(std::string_view s, const std::string& path, std::uint8_t opcode) : s_(s), path_(path), opcode_(opcode) {}
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(take(2).data(), 2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(take(4).data(), 4)); }
  std::uint64_t u64() { return le(take(8).data(), 8); }
  std::string_view bytes(std::uint64_t n) { return take(n); }
  std::string str() { return std::string(take(u32())); }  // also Bytes with a uint32 prefix
  std::string_view rest() { return take(s_.size() - pos_); }
  std::map<std::string, std::string> string_map() {
    In entries(take(u32()), path_, opcode_);
    std::map<std::string, std::string> m;
    while (entries.pos_ < entries.s_.size()) {
      std::string key = entries.str();
      m[std::move(key)] = entries.str();
    }
    return m;
  }

 private:
  std::string_view take(std::uint64_t n) {
    if (n > s_.size() - pos_) {
      char op[8];
      std::snprintf(op, sizeof op, "0x%02x", opcode_);
      throw std::runtime_error("mcap: " + path_ + ": malformed record (opcode " + op + "): a field runs past its end");
    }
    const std::string_view v = s_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  std::string_view s_;
  std::size_t pos_ = 0;
  const std::string& path_;
  std::uint8_t opcode_;
};

std::string zstd_decompress(std::string_view in, std::uint64_t size) {
  std::string out(size, '\0');
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
  if (n != size) throw std::runtime_error("zstd: " + std::to_string(n) + " bytes, the chunk says " + std::to_string(size));
  return out;
}

std::string lz4_decompress(std::string_view in, std::uint64_t size) {
  LZ4F_dctx* raw = nullptr;
  const std::size_t made = LZ4F_createDecompressionContext(&raw, LZ4F_VERSION);
  if (LZ4F_isError(made)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(made));
  std::unique_ptr<LZ4F_dctx, decltype(&LZ4F_freeDecompressionContext)> ctx(raw, LZ4F_freeDecompressionContext);
  std::string out(size, '\0');
  std::size_t in_pos = 0, out_pos = 0, hint = 1;
  while (hint != 0) {
    std::size_t src = in.size() - in_pos, dst = out.size() - out_pos;
    hint = LZ4F_decompress(ctx.get(), out.data() + out_pos, &dst, in.data() + in_pos, &src, nullptr);
    if (LZ4F_isError(hint)) throw std::runtime_error(std::string("lz4: ") + LZ4F_getErrorName(hint));
    in_pos += src;
    out_pos += dst;
    if (src == 0 && dst == 0) break;  // no progress: the frame is cut short or larger than the chunk says
  }
  if (hint != 0 || out_pos != size)
    throw std::runtime_error("lz4: " + std::to_string(out_pos) + " bytes, the chunk says " + std::to_string(size));
  return out;
}

std::string decompress(const std::string& compression, std::string_view in, std::uint64_t size) {
  if (compression == "zstd") return zstd_decompress(in, size);
  if (compression == "lz4") return lz4_decompress(in, size);
  if (!compression.empty()) throw std::runtime_error("unsupported compression \"" + compression + "\"");
  if (in.size() != size) throw std::runtime_error(std::to_string(in.size()) + " bytes, the chunk says " + std::to_string(size));
  return std::string(in);
}

}  // namespace

Reader::Reader(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "rbe");
  if (!file_) throw std::runtime_error("mcap: cannot open " + path + ": " + std::strerror(errno));
  struct stat st {};
  char magic[sizeof kMagic];
  if (::fstat(fileno(file_), &st) != 0 || std::fread(magic, 1, sizeof magic, file_) != sizeof magic ||
      std::memcmp(magic, kMagic, sizeof magic) != 0) {
    std::fclose(file_);
    throw std::runtime_error("mcap: " + path + " is not an MCAP file (no MCAP magic at its start)");
  }
  size_ = static_cast<std::uint64_t>(st.st_size);
  offset_ = sizeof kMagic;
}

Reader::~Reader() { std::fclose(file_); }

bool Reader::next(Message& out) {
  for (;;) {
    if (chunk_pos_ < chunk_.size()) {
      if (next_in_chunk(out)) return true;
      continue;
    }
    if (done_) return false;
    std::uint8_t opcode = 0;
    std::string content;
    if (!read_record(opcode, content)) {  // the file ends inside a record or between two
      done_ = truncated_ = true;
      return false;
    }
    if (opcode == kChunk) {
      open_chunk(content);
    } else if (opcode == kDataEnd || opcode == kFooter) {
      done_ = true;
      truncated_ = !ends_with_footer();
    } else if (take(opcode, content, out)) {
      return true;
    }
  }
}

// False when the file has no whole record left at offset_.
bool Reader::read_record(std::uint8_t& opcode, std::string& content) {
  char head[9];
  if (size_ - offset_ < sizeof head || std::fread(head, 1, sizeof head, file_) != sizeof head) return false;
  const std::uint64_t length = le(head + 1, 8);
  if (length > size_ - offset_ - sizeof head) return false;
  content.resize(length);
  if (std::fread(content.data(), 1, length, file_) != length) return false;
  opcode = static_cast<std::uint8_t>(head[0]);
  record_offset_ = offset_;
  offset_ += sizeof head + length;
  return true;
}

void Reader::open_chunk(std::string_view content) {
  In in(content, path_, kChunk);
  in.u64();  // message start and end times: not needed reading in file order
  in.u64();
  const std::uint64_t uncompressed_size = in.u64();
  const std::uint32_t crc = in.u32();
  const std::string compression = in.str();
  const std::string_view records = in.bytes(in.u64());
  const std::string where = "mcap: " + path_ + ": chunk at offset " + std::to_string(record_offset_) + ": ";
  try {
    chunk_ = decompress(compression, records, uncompressed_size);
  } catch (const std::exception& e) { throw std::runtime_error(where + e.what()); }
  chunk_pos_ = 0;
  const auto actual = static_cast<std::uint32_t>(crc32_z(0, reinterpret_cast<const Bytef*>(chunk_.data()), chunk_.size()));
  if (crc != 0 && actual != crc) {
    chunk_.clear();
    char numbers[64];
    std::snprintf(numbers, sizeof numbers, "records have CRC32 %08x, the chunk says %08x", actual, crc);
    throw std::runtime_error(where + "CRC mismatch: " + numbers);
  }
}

bool Reader::next_in_chunk(Message& out) {
  const std::string_view rest = std::string_view(chunk_).substr(chunk_pos_);
  const std::uint64_t length = rest.size() < 9 ? 0 : le(rest.data() + 1, 8);
  if (rest.size() < 9 || length > rest.size() - 9)
    throw std::runtime_error("mcap: " + path_ + ": chunk at offset " + std::to_string(record_offset_) +
                             ": a record runs past the chunk's end");
  chunk_pos_ += 9 + length;
  return take(static_cast<std::uint8_t>(rest[0]), rest.substr(9, length), out);
}

// Schema, Channel and Message, in or outside chunks; true for a message. Index, attachment and
// metadata records are not needed to replay in file order.
bool Reader::take(std::uint8_t opcode, std::string_view content, Message& out) {
  In in(content, path_, opcode);
  if (opcode == kSchema) {
    Schema s;
    s.id = in.u16();
    s.name = in.str();
    s.encoding = in.str();
    s.data = in.str();
    if (s.id != 0) schemas_[s.id] = std::move(s);  // id 0 is invalid: the spec says to ignore it
  } else if (opcode == kChannel) {
    Channel ch;
    ch.id = in.u16();
    ch.schema_id = in.u16();
    ch.topic = in.str();
    ch.message_encoding = in.str();
    ch.metadata = in.string_map();
    channels_[ch.id] = std::move(ch);
  } else if (opcode == kMessage) {
    out.channel_id = in.u16();
    out.sequence = in.u32();
    out.log_time_ns = in.u64();
    out.publish_time_ns = in.u64();
    out.data.assign(in.rest());
    return true;
  }
  return false;
}

// A recorder killed while closing leaves DataEnd but no Footer and trailing magic.
bool Reader::ends_with_footer() {
  constexpr std::size_t kFooterRecord = 1 + 8 + 8 + 8 + 4;
  char tail[kFooterRecord + sizeof kMagic];
  if (size_ < sizeof kMagic + sizeof tail) return false;
  if (std::fseek(file_, static_cast<long>(size_ - sizeof tail), SEEK_SET) != 0 || std::fread(tail, 1, sizeof tail, file_) != sizeof tail)
    return false;
  return static_cast<std::uint8_t>(tail[0]) == kFooter && le(tail + 1, 8) == kFooterRecord - 9 &&
         std::memcmp(tail + kFooterRecord, kMagic, sizeof kMagic) == 0;
}

}  // namespace sm::mcap
