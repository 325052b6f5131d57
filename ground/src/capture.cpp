#include "capture.hpp"

#include "dds_entities.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <optional>
#include <stdexcept>

namespace sm::ground {

std::uint64_t wall_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

namespace {

// A decoded sample that frees what idlc's deserializer allocated.
struct Decoded {
  const dds_topic_descriptor_t* desc;
  void* sample;
  explicit Decoded(const dds_topic_descriptor_t* d) : desc(d), sample(dds_alloc(d->m_size)) { std::memset(sample, 0, d->m_size); }
  ~Decoded() { dds_sample_free(sample, desc, DDS_FREE_ALL); }
  Decoded(const Decoded&) = delete;
  Decoded& operator=(const Decoded&) = delete;
};

}  // namespace

Capture::Capture(int domain, std::vector<Sink> sinks) : sinks_(std::move(sinks)) {
  participant_ = make_participant(domain);
  try {
    waitset_ = dds_create_waitset(participant_);
    const auto& table = ground_topics();
    for (std::size_t i = 0; i < table.size(); ++i) {
      readers_.push_back(make_reader(participant_, table[i].descriptor, table[i].name, ground_reader_qos(table[i])));
      dds_set_status_mask(readers_.back(), DDS_SAMPLE_LOST_STATUS | DDS_SAMPLE_REJECTED_STATUS);
      dds_waitset_attach(waitset_, dds_create_readcondition(readers_.back(), DDS_ANY_STATE), static_cast<dds_attach_t>(i));
    }
  } catch (...) {
    dds_delete(participant_);
    throw;
  }
}

Capture::~Capture() {
  stop();
  dds_delete(participant_);
}

void Capture::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { loop(); });
}

void Capture::stop() {
  stop_ = true;
  if (thread_.joinable()) {
    dds_waitset_set_trigger(waitset_, true);
    thread_.join();
    dds_waitset_set_trigger(waitset_, false);
  }
}

std::vector<std::uint64_t> Capture::lost() const {
  std::vector<std::uint64_t> out;
  for (dds_entity_t r : readers_) {
    dds_sample_lost_status_t l{};
    dds_sample_rejected_status_t j{};
    dds_get_sample_lost_status(r, &l);
    dds_get_sample_rejected_status(r, &j);
    out.push_back(static_cast<std::uint64_t>(l.total_count) + static_cast<std::uint64_t>(j.total_count));
  }
  return out;
}

void Capture::loop() {
  constexpr std::size_t kMaxTriggers = 64;
  dds_attach_t triggered[kMaxTriggers];
  while (!stop_) {
    const dds_return_t n = dds_waitset_wait(waitset_, triggered, kMaxTriggers, DDS_MSECS(200));
    if (stop_) break;
    for (dds_return_t k = 0; k < n && k < static_cast<dds_return_t>(kMaxTriggers); ++k) {
      const auto i = static_cast<std::size_t>(triggered[k]);
      if (i < readers_.size()) drain(i);
    }
  }
}

void Capture::drain(std::size_t index) {
  const GroundTopic& t = ground_topics()[index];
  constexpr uint32_t kMax = 16;
  for (;;) {
    struct ddsi_serdata* data[kMax] = {nullptr};
    dds_sample_info_t infos[kMax];
    const dds_return_t n = dds_takecdr(readers_[index], data, kMax, infos, DDS_ANY_STATE);
    if (n <= 0) return;
    for (dds_return_t i = 0; i < n; ++i) {
      if (infos[i].valid_data) {
        const uint32_t size = ddsi_serdata_size(data[i]);
        buffer_.resize(size);
        ddsi_serdata_to_ser(data[i], 0, size, buffer_.data());
        std::optional<Decoded> decoded;
        bool decodes = false;
        auto decode = [&]() -> const void* {
          if (!decoded) decoded.emplace(t.descriptor), decodes = ddsi_serdata_to_sample(data[i], decoded->sample, nullptr, nullptr);
          return decodes ? decoded->sample : nullptr;
        };
        const CapturedSample s{index, &t, buffer_.data(), size, static_cast<std::uint64_t>(infos[i].source_timestamp), wall_ns(), decode};
        ++taken_;
        for (const Sink& sink : sinks_) {
          try {
            sink(s);
          } catch (const std::exception& e) {  // one bad sample never stops the capture
            std::fprintf(stderr, "sm-ground: a %s sample was not handled: %s\n", t.name.c_str(), e.what());
          }
        }
      }
      ddsi_serdata_unref(data[i]);
    }
    if (n < static_cast<dds_return_t>(kMax)) return;
  }
}

}  // namespace sm::ground
