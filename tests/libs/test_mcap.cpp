// The MCAP writer and reader (libs/mcap): round trips in each compression, files cut short by a
// killed recorder or a full disk, CRC checks, and the official MCAP readers and CDR decoders
// (tests/ground_js/mcap_check.mjs) reading what the writer wrote.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>

#include "spacemind/mcap/mcap.hpp"
#include "support/test_support.hpp"

using namespace std::chrono_literals;
using nlohmann::json;
namespace mcap = sm::mcap;

namespace {

// A fresh directory under /tmp, removed with the object.
class TempDir {
 public:
  TempDir() {
    char name[] = "/tmp/sm-mcap-test-XXXXXX";
    if (!::mkdtemp(name)) throw std::runtime_error("mkdtemp failed");
    path_ = name;
  }
  ~TempDir() { std::filesystem::remove_all(path_); }
  std::string file(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void write_bytes(const std::string& path, const std::string& bytes) { std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes; }

// XCDR1 little endian as a @final struct is encoded: the encapsulation header 00 01 00 00, then
// each field aligned to its size, counted from the end of the header.
class Cdr {
 public:
  Cdr& u64(std::uint64_t v) { return put(v, 8); }
  Cdr& f64(double v) {
    std::uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    return put(bits, 8);
  }
  Cdr& str(const std::string& v) {  // uint32 length counting the terminating NUL
    put(v.size() + 1, 4);
    s_ += v;
    s_.push_back('\0');
    return *this;
  }
  const std::string& bytes() const { return s_; }

 private:
  Cdr& put(std::uint64_t v, std::size_t n) {
    while ((s_.size() - 4) % n != 0) s_.push_back('\0');
    for (std::size_t i = 0; i < n; ++i) s_.push_back(static_cast<char>(v >> (8 * i)));
    return *this;
  }
  std::string s_{"\x00\x01\x00\x00", 4};
};

const char* const kTelemetryIdl = R"(module sm {
  @final struct SampleHeader { unsigned long long stamp_ns; string source; unsigned long long seq; };
  @final struct TelemetryPoint { SampleHeader header; string name; double value; string unit; };
};
)";

constexpr std::uint64_t kEpoch = 1'700'000'000'000'000'000ull;
std::uint64_t log_time(std::uint32_t i) { return kEpoch + i * 1'000'000ull; }
std::uint64_t publish_time(std::uint32_t i) { return log_time(i) - 500; }
double telemetry_value(std::uint32_t i) { return i * 0.5; }

// A recording on three channels in turn: an omgidl struct, a ros2msg String, JSON without schema.
struct Sample {
  explicit Sample(const std::string& path, mcap::WriterOptions options = {}) : writer(path, std::move(options)) {
    telemetry =
        writer.add_channel(writer.add_schema("sm::TelemetryPoint", "omgidl", kTelemetryIdl), "/telemetry", "cdr", {{"source", "test"}});
    chatter = writer.add_channel(writer.add_schema("std_msgs/msg/String", "ros2msg", "string data\n"), "/chatter", "cdr");
    events = writer.add_channel(0, "/events", "json");
  }

  mcap::Message message(std::uint32_t i) const {
    mcap::Message m{telemetry, i, log_time(i), publish_time(i), {}};
    if (i % 3 == 0) {
      m.data = Cdr().u64(log_time(i)).str("imu").u64(i).str("point-" + std::to_string(i)).f64(telemetry_value(i)).str("K").bytes();
    } else if (i % 3 == 1) {
      m.channel_id = chatter;
      m.data = Cdr().str("hello " + std::to_string(i)).bytes();
    } else {
      m.channel_id = events;
      m.data = json{{"event", "tick"}, {"i", i}}.dump();
    }
    return m;
  }

  // Writes messages [from, to); returns them.
  std::vector<mcap::Message> write(std::uint32_t from, std::uint32_t to) {
    std::vector<mcap::Message> out;
    for (std::uint32_t i = from; i < to; ++i) {
      out.push_back(message(i));
      const mcap::Message& m = out.back();
      writer.write(m.channel_id, m.sequence, m.log_time_ns, m.publish_time_ns, m.data.data(), m.data.size());
    }
    return out;
  }

  mcap::Writer writer;
  std::uint16_t telemetry = 0, chatter = 0, events = 0;
};

// Writer options for a test: its compression and chunk size (0: the default).
mcap::WriterOptions options_of(mcap::Compression c, std::size_t chunk_size = 0) {
  mcap::WriterOptions o;
  o.compression = c;
  if (chunk_size) o.chunk_size = chunk_size;
  return o;
}

std::vector<mcap::Message> read_all(mcap::Reader& reader) {
  std::vector<mcap::Message> out;
  for (mcap::Message m; reader.next(m);) out.push_back(m);
  return out;
}

void expect_equal(const std::vector<mcap::Message>& actual, const std::vector<mcap::Message>& expected) {
  ASSERT_EQ(actual.size(), expected.size());
  for (std::size_t i = 0; i < actual.size(); ++i) {
    SCOPED_TRACE("message " + std::to_string(i));
    EXPECT_EQ(actual[i].channel_id, expected[i].channel_id);
    EXPECT_EQ(actual[i].sequence, expected[i].sequence);
    EXPECT_EQ(actual[i].log_time_ns, expected[i].log_time_ns);
    EXPECT_EQ(actual[i].publish_time_ns, expected[i].publish_time_ns);
    EXPECT_EQ(actual[i].data, expected[i].data);
  }
}

// Messages 0..39 and 40..69 in two flushed chunks, 70..94 still buffered when SIGKILL arrives.
constexpr std::uint32_t kFlushedBeforeKill = 70;

std::string killed_recording(const TempDir& dir) {
  const std::string path = dir.file("killed.mcap");
  int ready[2];
  if (::pipe(ready) != 0) throw std::runtime_error("pipe failed");
  const pid_t child = ::fork();
  if (child == 0) {
    ::close(ready[0]);
    try {
      mcap::WriterOptions options;
      options.chunk_size = 1u << 30;  // only flush_chunk() closes a chunk
      Sample sample(path, options);
      sample.write(0, 40);
      sample.writer.flush_chunk();
      sample.write(40, kFlushedBeforeKill);
      sample.writer.flush_chunk();
      sample.write(kFlushedBeforeKill, 95);
      if (::write(ready[1], "k", 1) != 1) ::_exit(3);
      for (;;) ::pause();  // with the writer open, until SIGKILL
    } catch (...) { ::_exit(2); }
  }
  ::close(ready[1]);
  char c = 0;
  const bool signalled = ::read(ready[0], &c, 1) == 1;
  ::close(ready[0]);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  if (!signalled || !WIFSIGNALED(status)) throw std::runtime_error("the recording child failed before it was killed");
  return path;
}

std::string compression_name(const testing::TestParamInfo<mcap::Compression>& info) {
  switch (info.param) {
    case mcap::Compression::Zstd: return "Zstd";
    case mcap::Compression::Lz4: return "Lz4";
    case mcap::Compression::None: break;
  }
  return "None";
}

}  // namespace

// What gtest prints for a parameter (and ctest shows in the test's name).
namespace sm::mcap {
void PrintTo(Compression c, std::ostream* os) { *os << compression_name({c, 0}); }
}  // namespace sm::mcap

namespace {

class McapRoundTrip : public testing::TestWithParam<mcap::Compression> {};

TEST_P(McapRoundTrip, ReaderReturnsTheSchemasChannelsAndMessagesWrittenOverSeveralChunks) {
  TempDir dir;
  const std::string path = dir.file("round.mcap");
  const mcap::WriterOptions options = options_of(GetParam(), 2048);
  std::vector<mcap::Message> written;
  std::uint64_t bytes = 0, chunks = 0;
  {
    Sample sample(path, options);
    written = sample.write(0, 100);
    sample.writer.flush_chunk();
    const auto more = sample.write(100, 300);
    written.insert(written.end(), more.begin(), more.end());
    sample.writer.close();
    EXPECT_EQ(sample.writer.messages(), 300u);
    bytes = sample.writer.bytes_written();
    chunks = sample.writer.chunks();
  }
  EXPECT_GT(chunks, 3u);
  EXPECT_EQ(bytes, std::filesystem::file_size(path));

  mcap::Reader reader(path);
  expect_equal(read_all(reader), written);
  EXPECT_FALSE(reader.truncated());
  ASSERT_EQ(reader.schemas().size(), 2u);
  EXPECT_EQ(reader.schemas().at(1).name, "sm::TelemetryPoint");
  EXPECT_EQ(reader.schemas().at(1).encoding, "omgidl");
  EXPECT_EQ(reader.schemas().at(1).data, kTelemetryIdl);
  EXPECT_EQ(reader.schemas().at(2).name, "std_msgs/msg/String");
  ASSERT_EQ(reader.channels().size(), 3u);
  const mcap::Channel& telemetry = reader.channels().at(1);
  EXPECT_EQ(telemetry.topic, "/telemetry");
  EXPECT_EQ(telemetry.schema_id, 1);
  EXPECT_EQ(telemetry.message_encoding, "cdr");
  EXPECT_EQ(telemetry.metadata, (std::map<std::string, std::string>{{"source", "test"}}));
  EXPECT_EQ(reader.channels().at(3).schema_id, 0);
  EXPECT_EQ(reader.channels().at(3).message_encoding, "json");
}

INSTANTIATE_TEST_SUITE_P(EachCompression, McapRoundTrip,
                         testing::Values(mcap::Compression::None, mcap::Compression::Zstd, mcap::Compression::Lz4), compression_name);

TEST(McapWriter, AKilledWritersFileReadsExactlyTheFlushedMessagesAndIsTruncated) {
  TempDir dir;
  const std::string path = killed_recording(dir);
  Sample expected(dir.file("expected.mcap"));
  std::vector<mcap::Message> flushed;
  for (std::uint32_t i = 0; i < kFlushedBeforeKill; ++i) flushed.push_back(expected.message(i));

  mcap::Reader reader(path);
  expect_equal(read_all(reader), flushed);
  EXPECT_TRUE(reader.truncated());
  EXPECT_EQ(reader.channels().size(), 3u);
}

// A kill can land between any two bytes of a write: every prefix of a file must read as the
// messages of its whole chunks, without an error.
TEST(McapReader, EveryPrefixOfAFileReadsAsTheMessagesOfItsWholeChunks) {
  TempDir dir;
  const std::string path = dir.file("whole.mcap");
  std::vector<std::uint64_t> flushed_at;  // file size after each chunk of 10 messages
  std::vector<mcap::Message> written;
  {
    mcap::WriterOptions options;
    options.chunk_size = 1u << 30;
    Sample sample(path, options);
    for (std::uint32_t i = 0; i < 60; i += 10) {
      const auto batch = sample.write(i, i + 10);
      written.insert(written.end(), batch.begin(), batch.end());
      sample.writer.flush_chunk();
      flushed_at.push_back(sample.writer.bytes_written());
    }
  }
  const std::string whole = read_bytes(path);
  const std::string cut = dir.file("cut.mcap");
  for (std::size_t size = whole.size(); size >= 8; --size) {
    SCOPED_TRACE("first " + std::to_string(size) + " bytes");
    write_bytes(cut, whole.substr(0, size));
    mcap::Reader reader(cut);
    std::vector<mcap::Message> got;
    ASSERT_NO_THROW(got = read_all(reader));
    // Whole chunk-and-index groups are read; a chunk whose index records were cut off is too.
    std::size_t whole_groups = 0;
    while (whole_groups < flushed_at.size() && flushed_at[whole_groups] <= size) ++whole_groups;
    ASSERT_GE(got.size(), 10 * whole_groups);
    ASSERT_LE(got.size(), std::min<std::size_t>(written.size(), 10 * (whole_groups + 1)));
    expect_equal(got, std::vector<mcap::Message>(written.begin(), written.begin() + got.size()));
    ASSERT_EQ(reader.truncated(), size != whole.size());
  }
}

TEST(McapReader, AFlippedByteInAChunkThrowsNamingTheCrc) {
  TempDir dir;
  const std::string path = dir.file("crc.mcap");
  {
    Sample sample(path, options_of(mcap::Compression::None));  // so the payload can be found in the file
    sample.write(0, 5);
  }
  std::string bytes = read_bytes(path);
  const std::size_t at = bytes.find("hello 4");
  ASSERT_NE(at, std::string::npos);
  bytes[at] ^= 0x20;
  write_bytes(path, bytes);

  mcap::Reader reader(path);
  try {
    read_all(reader);
    FAIL() << "a corrupted chunk was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("CRC mismatch"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

// Writers other than ours may put Schema and Channel records inside chunks and leave CRCs out.
TEST(McapReader, ReadsSchemasAndChannelsInsideAChunkAndMessagesOutsideOne) {
  auto le = [](std::uint64_t v, int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s.push_back(static_cast<char>(v >> (8 * i)));
    return s;
  };
  auto str = [&](const std::string& s) { return le(s.size(), 4) + s; };
  auto rec = [&](std::uint8_t op, const std::string& content) {
    return std::string(1, static_cast<char>(op)) + le(content.size(), 8) + content;
  };
  const std::string records = rec(0x03, le(7, 2) + str("S") + str("jsonschema") + str("{}")) +
                              rec(0x04, le(9, 2) + le(7, 2) + str("/t") + str("json") + le(0, 4)) +
                              rec(0x05, le(9, 2) + le(1, 4) + le(5, 8) + le(6, 8) + "{\"a\":1}");
  const std::string chunk = le(5, 8) + le(5, 8) + le(records.size(), 8) + le(0, 4) + str("") + le(records.size(), 8) + records;
  TempDir dir;
  const std::string path = dir.file("hand.mcap");
  write_bytes(path, std::string(mcap::format::kMagic, 8) + rec(0x01, str("") + str("by hand")) + rec(0x06, chunk) +
                        rec(0x05, le(9, 2) + le(2, 4) + le(8, 8) + le(9, 8) + "{\"a\":2}"));

  mcap::Reader reader(path);
  const auto got = read_all(reader);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].data, "{\"a\":1}");
  EXPECT_EQ(got[1].sequence, 2u);
  EXPECT_EQ(got[1].publish_time_ns, 9u);
  EXPECT_EQ(reader.schemas().at(7).encoding, "jsonschema");
  EXPECT_EQ(reader.channels().at(9).topic, "/t");
  EXPECT_TRUE(reader.truncated());
}

TEST(McapReader, RefusesAFileWithoutTheMagic) {
  TempDir dir;
  const std::string path = dir.file("not.mcap");
  write_bytes(path, "PK\x03\x04 not an mcap file");
  EXPECT_THROW(mcap::Reader{path}, std::runtime_error);
  EXPECT_THROW(mcap::Reader{dir.file("missing.mcap")}, std::runtime_error);
}

TEST(McapWriter, CreateAndWriteErrorsNameTheFileAndTheCause) {
  try {
    mcap::Writer w("/nonexistent-dir/x.mcap");
    FAIL() << "created a file in a missing directory";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent-dir/x.mcap: No such file or directory"), std::string::npos) << e.what();
  }
  try {
    mcap::Writer w("/dev/full");
    FAIL() << "wrote to /dev/full";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full: No space left on device"), std::string::npos) << e.what();
  }
}

// A disk that fills up mid-chunk (here RLIMIT_FSIZE): the write throws, later ones refuse, and the
// file ends at its last whole record, readable as a truncated recording.
TEST(McapWriter, AFailedWriteLeavesNoTornRecordAndStopsTheWriter) {
  TempDir dir;
  const std::string path = dir.file("full.mcap");
  constexpr rlim_t kLimit = 3000;
  const pid_t child = ::fork();
  if (child == 0) {
    std::signal(SIGXFSZ, SIG_IGN);  // so that write(2) fails with EFBIG instead of killing us
    const rlimit limit{kLimit, kLimit};
    if (::setrlimit(RLIMIT_FSIZE, &limit) != 0) ::_exit(10);
    const mcap::WriterOptions options = options_of(mcap::Compression::None, 700);
    Sample sample(path, options);
    std::uint32_t i = 0;
    try {
      for (;; ++i) sample.write(i, i + 1);
    } catch (const std::runtime_error& e) {
      if (!std::strstr(e.what(), "File too large")) ::_exit(11);
    }
    try {
      sample.write(i + 1, i + 2);
      ::_exit(12);
    } catch (const std::runtime_error& e) {
      if (!std::strstr(e.what(), "an earlier write failed")) ::_exit(13);
    }
    sample.writer.close();  // after a failure: closes the file, writes nothing
    ::_exit(0);
  }
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 0) << "10: setrlimit, 11: first error's text, 12: wrote after a failure, 13: later error's text";

  EXPECT_LE(std::filesystem::file_size(path), kLimit);
  mcap::Reader reader(path);
  std::vector<mcap::Message> got;
  ASSERT_NO_THROW(got = read_all(reader));
  EXPECT_TRUE(reader.truncated());
  EXPECT_GT(got.size(), 0u);
  Sample expected(dir.file("expected.mcap"));
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].data, expected.message(static_cast<std::uint32_t>(i)).data);
}

// --- The official MCAP readers (tests/ground_js, installed by `npm ci`) --------------------------

std::string ground_js() { return std::string(SM_SOURCE_DIR) + "/tests/ground_js"; }

bool ground_js_installed() { return ::access((ground_js() + "/node_modules/@mcap/core").c_str(), F_OK) == 0; }

// Runs mcap_check.mjs; returns its JSON lines (stderr, mixed in, is not JSON).
std::vector<json> mcap_check(const std::vector<std::string>& args) {
  std::vector<std::string> argv = {"/usr/bin/env", "node", ground_js() + "/mcap_check.mjs"};
  argv.insert(argv.end(), args.begin(), args.end());
  sm::test::Subprocess node(argv);
  EXPECT_EQ(node.wait_exit(60s), 0) << node.output();
  std::vector<json> lines;
  std::istringstream out(node.output());
  for (std::string line; std::getline(out, line);)
    if (!line.empty() && line[0] == '{') lines.push_back(json::parse(line));
  return lines;
}

// Each message line as mcap_check prints it, against what Sample wrote for that sequence number.
void expect_decoded(const json& line) {
  const std::uint32_t i = line.at("sequence").get<std::uint32_t>();
  SCOPED_TRACE(line.dump());
  EXPECT_EQ(line.at("log_time"), std::to_string(log_time(i)));
  EXPECT_EQ(line.at("publish_time"), std::to_string(publish_time(i)));
  const json& d = line.at("decoded");
  if (i % 3 == 0) {
    EXPECT_EQ(line.at("topic"), "/telemetry");
    EXPECT_EQ(line.at("schema"), "sm::TelemetryPoint");
    EXPECT_EQ(d.at("header").at("stamp_ns"), std::to_string(log_time(i)));
    EXPECT_EQ(d.at("header").at("source"), "imu");
    EXPECT_EQ(d.at("header").at("seq"), std::to_string(i));
    EXPECT_EQ(d.at("name"), "point-" + std::to_string(i));
    EXPECT_EQ(d.at("value").get<double>(), telemetry_value(i));
    EXPECT_EQ(d.at("unit"), "K");
  } else if (i % 3 == 1) {
    EXPECT_EQ(line.at("topic"), "/chatter");
    EXPECT_EQ(d, (json{{"data", "hello " + std::to_string(i)}}));
  } else {
    EXPECT_EQ(line.at("topic"), "/events");
    EXPECT_EQ(line.at("schema"), "");
    EXPECT_EQ(d, (json{{"event", "tick"}, {"i", i}}));
  }
}

// The lines for messages 0..count-1 in order, then the summary.
void expect_check_output(const std::vector<json>& lines, std::uint32_t count, bool indexed) {
  ASSERT_EQ(lines.size(), count + 1u);
  for (std::uint32_t i = 0; i < count; ++i) {
    EXPECT_EQ(lines[i].at("sequence"), i);
    expect_decoded(lines[i]);
  }
  const json& summary = lines.back().at("summary");
  EXPECT_EQ(summary.at("messages"), count);
  EXPECT_EQ(summary.at("channels"), (json{{"/telemetry", (count + 2) / 3}, {"/chatter", (count + 1) / 3}, {"/events", count / 3}}));
  EXPECT_EQ(summary.at("crc_checked"), true);
  EXPECT_EQ(summary.at("indexed"), indexed);
}

class McapOfficialReaders : public testing::Test {
 protected:
  void SetUp() override {
    if (!ground_js_installed()) GTEST_SKIP() << "npm packages missing: run `npm ci` in tests/ground_js (scripts/test.sh does)";
  }
};
class McapOfficialReadersEach : public McapOfficialReaders, public testing::WithParamInterface<mcap::Compression> {};

TEST_P(McapOfficialReadersEach, IndexedAndStreamReadersCheckTheCrcsAndDecodeEveryMessage) {
  TempDir dir;
  const std::string path = dir.file("official.mcap");
  {
    mcap::WriterOptions options = options_of(GetParam(), 4096);
    options.profile = "x-spacemind";
    Sample sample(path, options);
    sample.write(0, 200);
  }
  expect_check_output(mcap_check({path}), 200, true);
}

INSTANTIATE_TEST_SUITE_P(Compression, McapOfficialReadersEach,
                         testing::Values(mcap::Compression::None, mcap::Compression::Zstd, mcap::Compression::Lz4), compression_name);

TEST_F(McapOfficialReaders, StreamReaderReadsAKilledWritersFileUpToItsLastChunk) {
  TempDir dir;
  expect_check_output(mcap_check({killed_recording(dir), "--truncated"}), kFlushedBeforeKill, false);
}

TEST_F(McapOfficialReaders, CheckerFailsOnACompleteFileCalledTruncatedAndOnACorruptOne) {
  TempDir dir;
  const std::string path = dir.file("complete.mcap");
  {
    Sample sample(path, options_of(mcap::Compression::None));
    sample.write(0, 5);
  }
  sm::test::Subprocess called_truncated({"/usr/bin/env", "node", ground_js() + "/mcap_check.mjs", path, "--truncated"});
  EXPECT_EQ(called_truncated.wait_exit(60s), 1) << called_truncated.output();
  std::string bytes = read_bytes(path);
  bytes[bytes.find("hello 4")] ^= 0x20;
  write_bytes(path, bytes);
  sm::test::Subprocess corrupt({"/usr/bin/env", "node", ground_js() + "/mcap_check.mjs", path});
  EXPECT_EQ(corrupt.wait_exit(60s), 1) << corrupt.output();
  EXPECT_NE(corrupt.output().find("CRC"), std::string::npos) << corrupt.output();
}

}  // namespace
