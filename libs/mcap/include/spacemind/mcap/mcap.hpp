// MCAP recordings (https://mcap.dev/spec), written so that a recorder killed at any moment leaves a
// file readable up to its last written chunk, and read back sequentially, tolerating such a file.
//
// Writer layout: magic, Header, then Schema/Channel records as they are added (outside chunks, so
// they precede every chunk that uses them), Chunks each followed by their MessageIndex records;
// close() adds DataEnd, the summary (Schema, Channel, Statistics, ChunkIndex, SummaryOffset),
// Footer and magic. Every CRC the format has is filled in.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace sm::mcap {

enum class Compression { None, Zstd, Lz4 };

// The spec's constants, shared by the writer and the reader.
namespace format {
inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};
}  // namespace format

struct WriterOptions {
  std::string profile;  // the Header's profile ("" is allowed)
  std::string library = "spacemind";
  Compression compression = Compression::Zstd;
  int zstd_level = 1;
  std::size_t chunk_size = 4u << 20;  // uncompressed bytes after which the open chunk is written
};

struct Schema {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  // 0: no schema
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};

struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::string data;
};

// Thread-compatible: one thread at a time (the caller locks). Every write error throws
// std::runtime_error naming the file; after one, nothing more is written (the file is cut back to
// its last whole record), so readers never see a torn record as valid.
class Writer {
 public:
  // Creates or truncates path and writes magic + Header.
  explicit Writer(const std::string& path, WriterOptions options = {});
  ~Writer();  // close() unless closed; never throws
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Ids start at 1. The record goes to the file at once.
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::string& data);
  // schema_id: one add_schema returned, or 0 for none.
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  // Buffers the message into the open chunk; writes the chunk when it reaches chunk_size.
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time_ns, std::uint64_t publish_time_ns, const void* data,
             std::size_t size);
  // Writes the open chunk (if any) and its MessageIndex records. Call it on a timer: what it has
  // written survives the process being killed.
  void flush_chunk();
  // flush_chunk, DataEnd, summary, Footer, magic; fsync; closes the file. Idempotent.
  void close();

  std::uint64_t bytes_written() const { return offset_; }
  std::uint64_t messages() const { return message_count_; }
  std::uint64_t chunks() const { return chunk_indexes_.size(); }

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
    std::uint64_t message_index_length, compressed_size, uncompressed_size;
  };
  struct OpenChunk {
    std::string records;
    std::uint64_t start_time = 0, end_time = 0;
    std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;  // (log_time, offset)
  };

  void append(const std::string& bytes);
  void check_writable() const;
  std::string encode_chunk(ChunkIndex& index) const;
  std::string statistics_record() const;
  std::string chunk_index_record(const ChunkIndex& ci) const;
  std::string summary_and_footer() const;

  std::string path_;
  WriterOptions options_;
  int fd_ = -1;
  bool failed_ = false;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;  // over every byte written so far (DataEnd records it)
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  OpenChunk chunk_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts_;
};

// Sequential reader of the data section: decompresses chunks and checks their CRCs, skips index
// records, stops at DataEnd or Footer. A file cut short (a recorder killed mid-way) reads up to its
// last complete record; truncated() then says so.
class Reader {
 public:
  explicit Reader(const std::string& path);  // throws on an unreadable file or bad magic
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  // The next message in file order; false at the end. Throws std::runtime_error on a chunk whose
  // CRC does not match, undecodable compression or a malformed record.
  bool next(Message& out);
  // Those seen so far (all of them once next() returned false).
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  // True when the file ended without a footer.
  bool truncated() const { return truncated_; }

 private:
  bool read_record(std::uint8_t& opcode, std::string& content);
  bool next_in_chunk(Message& out);
  bool take(std::uint8_t opcode, std::string_view content, Message& out);
  void open_chunk(std::string_view content);
  bool ends_with_footer();

  std::string path_;
  std::FILE* file_ = nullptr;
  std::uint64_t offset_ = 0;         // of the next top-level record
  std::uint64_t record_offset_ = 0;  // of the last one read
  std::uint64_t size_ = 0;
  bool done_ = false, truncated_ = false;
  std::string chunk_;  // the open chunk's decompressed records
  std::size_t chunk_pos_ = 0;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
};

}  // namespace sm::mcap
