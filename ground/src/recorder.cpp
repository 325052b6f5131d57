#include "recorder.hpp"

#include <cctype>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "idl_schema.hpp"
#include "spacemind/core/topics.hpp"

extern "C" {
#include <smtypes_c/Agent.h>
#include <smtypes_c/Sensors.h>
}

namespace sm::ground {

namespace fs = std::filesystem;

namespace {

std::uint64_t steady_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count());
}

// Little-endian CDR (XCDR1, as ROS 2 writes it), enough for the two image messages.
class CdrOut {
 public:
  CdrOut() { bytes_ = {0x00, 0x01, 0x00, 0x00}; }  // encapsulation: CDR_LE
  void u8(std::uint8_t v) { bytes_.push_back(v); }
  void u32(std::uint32_t v) {
    align(4);
    for (int i = 0; i < 4; ++i) bytes_.push_back(static_cast<unsigned char>(v >> (8 * i)));
  }
  void i32(std::int32_t v) { u32(static_cast<std::uint32_t>(v)); }
  void str(const std::string& s) {
    u32(static_cast<std::uint32_t>(s.size() + 1));
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    bytes_.push_back(0);
  }
  void octets(const unsigned char* p, std::size_t n) {
    u32(static_cast<std::uint32_t>(n));
    bytes_.insert(bytes_.end(), p, p + n);
  }
  const std::vector<unsigned char>& bytes() const { return bytes_; }

 private:
  void align(std::size_t a) {
    while ((bytes_.size() - 4) % a) bytes_.push_back(0);  // offsets count from after the encapsulation
  }
  std::vector<unsigned char> bytes_;
};

const char* kRosHeader =
    "================================================================================\n"
    "MSG: std_msgs/Header\n"
    "builtin_interfaces/Time stamp\n"
    "string frame_id\n"
    "================================================================================\n"
    "MSG: builtin_interfaces/Time\n"
    "int32 sec\n"
    "uint32 nanosec\n";

std::string ros_schema(const std::string& fields) { return fields + kRosHeader; }

std::string encoding_for_ros(const std::string& e) {
  if (e == "mono8" || e == "rgb8" || e == "bgr8" || e == "rgba8" || e == "bgra8") return e;
  return {};
}

}  // namespace

std::string safe_file_part(const std::string& s) {
  std::string out;
  for (char c : s) out += (std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.') ? c : '_';
  while (!out.empty() && out.front() == '.') out.erase(out.begin());
  if (out.size() > 80) out.resize(80);
  return out.empty() ? "episode" : out;
}

Recorder::Recorder(RecorderOptions options) : options_(std::move(options)) {
  std::error_code ec;
  fs::create_directories(options_.dir, ec);
  if (ec) throw std::runtime_error("cannot create the recording folder " + options_.dir + ": " + ec.message());
  open_next("");
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {}
}

void Recorder::open_next(const std::string& episode) {
  std::string name = options_.prefix + "-" + std::to_string(files_.size() + 1);
  if (!episode.empty()) name += "-" + safe_file_part(episode);
  const std::string path = (fs::path(options_.dir) / (name + ".mcap")).string();
  mcap::WriterOptions wo;
  wo.profile = "";  // not a ROS profile: the channels carry OMG IDL types
  wo.library = "spacemind sm-ground";
  wo.compression = options_.compression;
  writer_ = std::make_unique<mcap::Writer>(path, wo);
  channels_ = Channels{};
  chunk_opened_ns_ = 0;
  messages_in_file_ = 0;
  files_.push_back(path);
}

// A file that got no message is removed rather than kept empty (the first one, before any episode).
void Recorder::rotate(const std::string& episode) {
  const bool empty = messages_in_file_ == 0;
  close_current();
  if (empty && !files_.empty()) {
    std::error_code ec;
    fs::remove(files_.back(), ec);
    files_.pop_back();
  }
  open_next(episode);
}

void Recorder::close_current() {
  if (!writer_) return;
  writer_->close();
  closed_bytes_ += writer_->bytes_written();
  writer_.reset();
}

std::uint16_t Recorder::channel_for(std::size_t topic_index) {
  auto it = channels_.by_topic.find(topic_index);
  if (it != channels_.by_topic.end()) return it->second;
  const GroundTopic& t = ground_topics()[topic_index];
  const std::uint16_t schema = writer_->add_schema(t.type_name, "omgidl", idl_schema_text(t.idl_file));
  const std::map<std::string, std::string> meta = {{"qos.reliable", t.qos.reliable ? "true" : "false"},
                                                   {"qos.transient_local", t.qos.transient_local ? "true" : "false"},
                                                   {"qos.depth", std::to_string(t.qos.depth)},
                                                   {"dds.vendor.received", "Cyclone DDS"}};
  const std::uint16_t id = writer_->add_channel(schema, t.name, "cdr", meta);
  channels_.by_topic[topic_index] = id;
  return id;
}

void Recorder::write(std::uint16_t channel, std::uint32_t seq, const CapturedSample& s, const void* data, std::size_t size) {
  if (chunk_opened_ns_ == 0) chunk_opened_ns_ = steady_ns();
  writer_->write(channel, seq, s.receive_ns, s.source_ns, data, size);
  ++messages_;
  ++messages_in_file_;
}

void Recorder::write_foxglove_image(const CapturedSample& s) {
  const auto* decoded = static_cast<const sm_Image*>(s.sample());
  if (!decoded) return;
  const auto& img = *decoded;
  const std::string enc = img.encoding ? img.encoding : "";
  const bool compressed = enc == "png" || enc == "jpeg";
  const std::string raw_enc = encoding_for_ros(enc);
  if (!compressed && raw_enc.empty()) return;  // nothing Foxglove could show
  CdrOut c;
  c.i32(static_cast<std::int32_t>(img.header.stamp_ns / 1000000000ull));
  c.u32(static_cast<std::uint32_t>(img.header.stamp_ns % 1000000000ull));
  c.str("camera");
  std::uint16_t* channel;
  if (compressed) {
    c.str(enc);
    channel = &channels_.compressed_image_channel;
  } else {
    c.u32(img.height);
    c.u32(img.width);
    c.str(raw_enc);
    c.u8(0);
    c.u32(img.step);
    channel = &channels_.image_channel;
  }
  c.octets(img.data._buffer, img.data._length);
  if (*channel == 0) {
    const std::string type = compressed ? "sensor_msgs/msg/CompressedImage" : "sensor_msgs/msg/Image";
    const std::string fields =
        compressed
            ? "std_msgs/Header header\nstring format\nuint8[] data\n"
            : "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n";
    const std::uint16_t schema = writer_->add_schema(type, "ros2msg", ros_schema(fields));
    *channel = writer_->add_channel(schema, compressed ? "/camera/compressed" : "/camera/image", "cdr", {{"of", "sm/sensor/image"}});
  }
  write(*channel, ++channels_.image_sequence, s, c.bytes().data(), c.bytes().size());
}

void Recorder::on_sample(const CapturedSample& s) {
  std::lock_guard<std::mutex> lock(mu_);
  if (!error_.empty()) return;
  try {
    if (options_.split_per_episode && s.topic->name == topics::kEpisodeStatus) {
      const auto* status = static_cast<const sm_EpisodeStatus*>(s.sample());
      const char* id = status ? status->episode_id : nullptr;
      const std::string episode = id ? id : "";
      if (!episode.empty() && episode != episode_) {
        episode_ = episode;
        rotate(episode_);
      }
    } else if (options_.split_bytes > 0 && writer_->bytes_written() >= options_.split_bytes) {
      rotate(episode_);
    }
    write(channel_for(s.topic_index), ++channels_.sequence[s.topic_index], s, s.cdr, s.cdr_size);
    if (options_.foxglove_images && s.topic->name == topics::kImage) write_foxglove_image(s);
  } catch (const std::exception& e) { error_ = e.what(); }
}

void Recorder::tick() {
  std::lock_guard<std::mutex> lock(mu_);
  if (!writer_ || !error_.empty() || chunk_opened_ns_ == 0) return;
  if (steady_ns() - chunk_opened_ns_ < static_cast<std::uint64_t>(options_.flush_period_s * 1e9)) return;
  try {
    writer_->flush_chunk();
  } catch (const std::exception& e) { error_ = e.what(); }
  chunk_opened_ns_ = 0;
}

void Recorder::close() {
  std::lock_guard<std::mutex> lock(mu_);
  try {
    close_current();
  } catch (const std::exception& e) {
    if (error_.empty()) error_ = e.what();
  }
}

RecorderStats Recorder::stats() const {
  std::lock_guard<std::mutex> lock(mu_);
  RecorderStats st;
  st.messages = messages_;
  st.bytes = closed_bytes_ + (writer_ ? writer_->bytes_written() : 0);
  st.files = files_.size();
  st.current_file = writer_ ? files_.back() : "";
  return st;
}

std::vector<std::string> Recorder::files() const {
  std::lock_guard<std::mutex> lock(mu_);
  return files_;
}

std::string Recorder::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

}  // namespace sm::ground
