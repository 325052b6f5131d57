#include "replay.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>

#include <chrono>
#include <cstring>
#include <map>
#include <stdexcept>
#include <thread>
#include <vector>

#include "dds_entities.hpp"
#include "spacemind/mcap/mcap.hpp"
#include "topic_table.hpp"

namespace sm::ground {

namespace {

// Checks the recorded CDR against the type (bounds, lengths) before decoding it: a damaged
// recording is skipped, never read past its end.
bool decode(const GroundTopic& t, const std::string& cdr, void* sample) {
  if (cdr.size() < 4 || cdr[0] != 0 || (cdr[1] != 0 && cdr[1] != 1)) return false;
  const bool little = cdr[1] == 1;
  std::vector<char> body(cdr.begin() + 4, cdr.end());
  uint32_t off = 0;
  const bool bswap = little != (DDSRT_ENDIAN == DDSRT_LITTLE_ENDIAN);
  if (!dds_stream_normalize_data(body.data(), &off, static_cast<uint32_t>(body.size()), bswap, 1, t.descriptor->m_ops)) return false;
  dds_istream_t is;
  is.m_buffer = reinterpret_cast<const unsigned char*>(body.data());
  is.m_size = static_cast<uint32_t>(body.size());
  is.m_index = 0;
  is.m_xcdr_version = 1;
  dds_stream_read(&is, static_cast<char*>(sample), t.descriptor->m_ops);
  return true;
}

bool all_matched(const std::vector<dds_entity_t>& writers) {
  for (dds_entity_t w : writers) {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(w, &st) < 0 || st.current_count == 0) return false;
  }
  return true;
}

}  // namespace

ReplayStats replay(const ReplayOptions& options, const std::atomic<bool>& stop) {
  mcap::Reader reader(options.file);
  dds_entity_t participant = make_participant(options.domain);
  struct Closer {
    dds_entity_t p;
    ~Closer() { dds_delete(p); }
  } closer{participant};

  // every writer first, so that discovery runs once for all of them
  std::map<std::string, dds_entity_t> writers;
  std::vector<dds_entity_t> all;
  for (const GroundTopic& t : ground_topics()) all.push_back(writers[t.name] = make_writer(participant, t.descriptor, t.name, t.qos));
  ReplayStats stats;
  if (options.wait_readers_s > 0) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.wait_readers_s);
    while (!all_matched(all) && std::chrono::steady_clock::now() < deadline && !stop)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling a status, bounded
    stats.readers_matched = all_matched(all);
  }

  mcap::Message m;
  std::uint64_t first_log = 0;
  const auto start = std::chrono::steady_clock::now();
  while (!stop && reader.next(m)) {
    const auto& ch = reader.channels().at(m.channel_id);
    const auto& schema = reader.schemas().at(ch.schema_id);
    const GroundTopic* t = find_topic(ch.topic);
    if (!t || schema.encoding != "omgidl" || ch.message_encoding != "cdr" || schema.name != t->type_name) {
      ++stats.skipped;
      continue;
    }
    if (first_log == 0) first_log = m.log_time_ns;
    if (options.rate > 0 && m.log_time_ns > first_log) {
      const auto due = start + std::chrono::nanoseconds(static_cast<std::int64_t>((m.log_time_ns - first_log) / options.rate));
      std::this_thread::sleep_until(due);  // the recorded pace
    }
    void* sample = dds_alloc(t->descriptor->m_size);
    std::memset(sample, 0, t->descriptor->m_size);
    if (decode(*t, m.data, sample)) {
      if (dds_write(writers[t->name], sample) >= 0) ++stats.published;
    } else {
      ++stats.malformed;
    }
    dds_sample_free(sample, t->descriptor, DDS_FREE_ALL);
  }
  stats.truncated = reader.truncated();
  // a reliable writer's last samples still in flight: wait (bounded) until they are acknowledged
  for (dds_entity_t w : all) dds_wait_for_acks(w, DDS_SECS(2));
  // then the writers stay for a while with their transient-local history (the last episode
  // status, verdict, scan, truth), as the flight side's do: a subscriber whose match completes late
  // still gets the recorded end state
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(options.linger_s);
  while (!stop && std::chrono::steady_clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  return stats;
}

}  // namespace sm::ground
