// The MCAP writer (layout and crash behaviour: mcap.hpp).
#include <fcntl.h>
#include <lz4frame.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <exception>
#include <limits>
#include <stdexcept>

#include "spacemind/mcap/mcap.hpp"

namespace sm::mcap {
namespace {

using namespace format;

// Little-endian serialisation of the spec's field types.
class Out {
 public:
  Out& u8(std::uint8_t v) { return le(v, 1); }
  Out& u16(std::uint16_t v) { return le(v, 2); }
  Out& u32(std::uint32_t v) { return le(v, 4); }
  Out& u64(std::uint64_t v) { return le(v, 8); }
  Out& bytes(const void* p, std::size_t n) {
    s_.append(static_cast<const char*>(p), n);
    return *this;
  }
  Out& bytes(const std::string& v) { return bytes(v.data(), v.size()); }
  // String, and Bytes / Array / Map with their uint32 length prefix.
  Out& str(const std::string& v) {
    if (v.size() > std::numeric_limits<std::uint32_t>::max()) throw std::length_error("mcap: field over 4 GiB");
    return u32(static_cast<std::uint32_t>(v.size())).bytes(v);
  }
  Out& map(const std::map<std::string, std::string>& m) {
    Out entries;
    for (const auto& [k, v] : m) entries.str(k).str(v);
    return str(entries.s_);
  }
  Out& map(const std::map<std::uint16_t, std::uint64_t>& m) {
    Out entries;
    for (const auto& [k, v] : m) entries.u16(k).u64(v);
    return str(entries.s_);
  }
  const std::string& data() const { return s_; }

 private:
  Out& le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) s_.push_back(static_cast<char>(v >> (8 * i)));
    return *this;
  }
  std::string s_;
};

// <opcode><uint64 length><content>
std::string record(Opcode op, const Out& content) {
  Out r;
  r.u8(op).u64(content.data().size()).bytes(content.data());
  return r.data();
}

std::uint32_t crc(std::uint32_t running, const std::string& bytes) {
  return static_cast<std::uint32_t>(crc32_z(running, reinterpret_cast<const Bytef*>(bytes.data()), bytes.size()));
}

const char* compression_name(Compression c) {
  switch (c) {
    case Compression::Zstd: return "zstd";
    case Compression::Lz4: return "lz4";
    case Compression::None: break;
  }
  return "";
}

std::string compress(const WriterOptions& o, const std::string& in) {
  if (o.compression == Compression::Zstd) {
    std::string out(ZSTD_compressBound(in.size()), '\0');
    const std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), o.zstd_level);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("mcap: zstd compression failed: ") + ZSTD_getErrorName(n));
    out.resize(n);
    return out;
  }
  if (o.compression == Compression::Lz4) {  // the LZ4 frame format, which MCAP's "lz4" means
    LZ4F_preferences_t prefs{};
    prefs.frameInfo.contentSize = in.size();
    std::string out(LZ4F_compressFrameBound(in.size(), &prefs), '\0');
    const std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), &prefs);
    if (LZ4F_isError(n)) throw std::runtime_error(std::string("mcap: lz4 compression failed: ") + LZ4F_getErrorName(n));
    out.resize(n);
    return out;
  }
  return in;
}

std::string schema_record(const Schema& s) {
  Out c;
  c.u16(s.id).str(s.name).str(s.encoding).str(s.data);
  return record(kSchema, c);
}

std::string channel_record(const Channel& ch) {
  Out c;
  c.u16(ch.id).u16(ch.schema_id).str(ch.topic).str(ch.message_encoding).map(ch.metadata);
  return record(kChannel, c);
}

}  // namespace

Writer::Writer(const std::string& path, WriterOptions options) : path_(path), options_(std::move(options)) {
  fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw std::runtime_error("mcap: cannot create " + path + ": " + std::strerror(errno));
  Out header;
  header.str(options_.profile).str(options_.library);
  try {
    append(std::string(kMagic, sizeof kMagic) + record(kHeader, header));
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

Writer::~Writer() {
  try {
    close();
  } catch (...) {
    // A destructor must not throw; a caller who wants the error calls close() itself.
  }
}

void Writer::check_writable() const {
  if (fd_ < 0) throw std::runtime_error("mcap: " + path_ + " is closed");
  if (failed_) throw std::runtime_error("mcap: " + path_ + ": an earlier write failed; nothing more is written");
}

// One write loop per call: a record is either whole in the file or, after a failure, cut off again.
void Writer::append(const std::string& bytes) {
  check_writable();
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : EIO;
      failed_ = true;
      // Back to the last whole record, so that what follows it cannot be taken for one.
      if (::ftruncate(fd_, static_cast<off_t>(offset_)) != 0) {
        // Best effort (a device cannot be truncated): the record stays torn, its length runs past the end.
      }
      throw std::runtime_error("mcap: writing " + path_ + ": " + std::strerror(err));
    }
    done += static_cast<std::size_t>(n);
  }
  data_crc_ = crc(data_crc_, bytes);
  offset_ += bytes.size();
}

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding, const std::string& data) {
  if (schemas_.size() >= std::numeric_limits<std::uint16_t>::max()) throw std::length_error("mcap: too many schemas");
  Schema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  append(schema_record(s));
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                                  const std::map<std::string, std::string>& metadata) {
  if (schema_id > schemas_.size())
    throw std::invalid_argument("mcap: add_channel(" + topic + "): unknown schema id " + std::to_string(schema_id));
  if (channels_.size() >= std::numeric_limits<std::uint16_t>::max()) throw std::length_error("mcap: too many channels");
  Channel ch{static_cast<std::uint16_t>(channels_.size() + 1), schema_id, topic, message_encoding, metadata};
  append(channel_record(ch));
  channels_.push_back(std::move(ch));
  return channels_.back().id;
}

void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   const void* data, std::size_t size) {
  check_writable();
  if (channel_id == 0 || channel_id > channels_.size())
    throw std::invalid_argument("mcap: write: unknown channel id " + std::to_string(channel_id));
  OpenChunk& c = chunk_;
  const bool first_in_chunk = c.records.empty();
  c.start_time = first_in_chunk ? log_time_ns : std::min(c.start_time, log_time_ns);
  c.end_time = first_in_chunk ? log_time_ns : std::max(c.end_time, log_time_ns);
  c.index[channel_id].emplace_back(log_time_ns, c.records.size());
  Out m;
  m.u16(channel_id).u32(sequence).u64(log_time_ns).u64(publish_time_ns).bytes(data, size);
  c.records += record(kMessage, m);

  start_time_ = message_count_ == 0 ? log_time_ns : std::min(start_time_, log_time_ns);
  end_time_ = message_count_ == 0 ? log_time_ns : std::max(end_time_, log_time_ns);
  ++message_count_;
  ++channel_message_counts_[channel_id];
  if (c.records.size() >= options_.chunk_size) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.records.empty()) return;
  ChunkIndex index{};
  const std::string bytes = encode_chunk(index);
  append(bytes);
  chunk_indexes_.push_back(std::move(index));
  chunk_ = OpenChunk{};
}

// The Chunk record and its MessageIndex records, as they will lie at offset_; fills index.
std::string Writer::encode_chunk(ChunkIndex& index) const {
  const std::string& records = chunk_.records;
  const std::string compressed = compress(options_, records);
  Out c;
  c.u64(chunk_.start_time).u64(chunk_.end_time).u64(records.size()).u32(crc(0, records));
  c.str(compression_name(options_.compression)).u64(compressed.size()).bytes(compressed);
  std::string out = record(kChunk, c);
  index = {chunk_.start_time, chunk_.end_time, offset_, out.size(), {}, 0, compressed.size(), records.size()};
  for (const auto& [channel, entries] : chunk_.index) {
    index.message_index_offsets[channel] = offset_ + out.size();
    Out tuples;
    for (const auto& [log_time, at] : entries) tuples.u64(log_time).u64(at);
    Out mi;
    mi.u16(channel).str(tuples.data());
    out += record(kMessageIndex, mi);
  }
  index.message_index_length = out.size() - index.length;
  return out;
}

std::string Writer::statistics_record() const {
  Out s;
  s.u64(message_count_).u16(static_cast<std::uint16_t>(schemas_.size())).u32(static_cast<std::uint32_t>(channels_.size()));
  s.u32(0).u32(0);  // attachments, metadata: this writer makes none
  s.u32(static_cast<std::uint32_t>(chunk_indexes_.size())).u64(start_time_).u64(end_time_).map(channel_message_counts_);
  return record(kStatistics, s);
}

std::string Writer::chunk_index_record(const ChunkIndex& ci) const {
  Out c;
  c.u64(ci.start_time).u64(ci.end_time).u64(ci.offset).u64(ci.length).map(ci.message_index_offsets);
  c.u64(ci.message_index_length).str(compression_name(options_.compression)).u64(ci.compressed_size).u64(ci.uncompressed_size);
  return record(kChunkIndex, c);
}

// DataEnd, the summary grouped by opcode, one SummaryOffset per group, Footer, magic.
std::string Writer::summary_and_footer() const {
  Out data_end;
  data_end.u32(data_crc_);
  std::string out = record(kDataEnd, data_end);
  const std::uint64_t summary_start = offset_ + out.size();

  std::string summary, offsets;
  auto group = [&](Opcode op, std::string records) {
    if (records.empty()) return;
    Out so;
    so.u8(op).u64(summary_start + summary.size()).u64(records.size());
    offsets += record(kSummaryOffset, so);
    summary += records;
  };
  std::string records;
  for (const Schema& s : schemas_) records += schema_record(s);
  group(kSchema, std::move(records));
  records.clear();
  for (const Channel& ch : channels_) records += channel_record(ch);
  group(kChannel, std::move(records));
  group(kStatistics, statistics_record());
  records.clear();
  for (const ChunkIndex& ci : chunk_indexes_) records += chunk_index_record(ci);
  group(kChunkIndex, std::move(records));
  const std::uint64_t summary_offset_start = summary_start + summary.size();
  summary += offsets;

  // The summary CRC covers the summary and summary offset sections and the Footer up to the CRC.
  Out footer;
  footer.u8(kFooter).u64(8 + 8 + 4).u64(summary_start).u64(summary_offset_start);
  const std::uint32_t summary_crc = crc(crc(0, summary), footer.data());
  footer.u32(summary_crc);
  return out + summary + footer.data() + std::string(kMagic, sizeof kMagic);
}

void Writer::close() {
  if (fd_ < 0) return;
  std::exception_ptr error;
  if (!failed_) {
    try {
      flush_chunk();
      append(summary_and_footer());
      if (::fsync(fd_) != 0) throw std::runtime_error("mcap: syncing " + path_ + ": " + std::strerror(errno));
    } catch (...) { error = std::current_exception(); }
  }
  if (::close(fd_) != 0 && !error && !failed_)
    error = std::make_exception_ptr(std::runtime_error("mcap: closing " + path_ + ": " + std::strerror(errno)));
  fd_ = -1;
  if (error) std::rethrow_exception(error);
}

}  // namespace sm::mcap
