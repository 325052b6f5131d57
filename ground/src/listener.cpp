// sm-ground-listen: ground-side listener written with Cyclone DDS (C API, idlc-generated types).
// Prints the heartbeats and events that the flight components (Fast DDS) publish; proves that the
// two vendors interoperate on the wire, and seeds the ground console.
//
//   sm-ground-listen [--domain N] [--count N] [--timeout S] [--source NAME]
//     --count N    exit 0 after N heartbeats (from --source when given)
//     --timeout S  exit 1 if that has not happened after S seconds (0 = run until SIGINT/SIGTERM)
// Transport: $CYCLONEDDS_URI (deployment/profiles/cyclonedds_loopback.xml for one machine).
#include <dds/dds.h>
#include <signal.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "dds_entities.hpp"
#include "enum_names.hpp"
#include "spacemind/cli.hpp"

extern "C" {
#include <smtypes_c/Housekeeping.h>
}

namespace {
volatile sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

// The flight side's Telemetry preset (qos.hpp); exits with 2 when Cyclone refuses.
dds_entity_t telemetry_reader(dds_entity_t participant, const dds_topic_descriptor_t* desc, const char* name) {
  try {
    return sm::ground::make_reader(participant, desc, name, sm::bus::qos_spec(sm::bus::QosPreset::Telemetry));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    std::exit(2);
  }
}
}  // namespace

int main(int argc, char** argv) {
  long want = 0;
  double timeout_s = 0;
  std::string source;
  static const std::vector<sm::cli::Option> options = {
      sm::cli::Option::Int("domain", "N", "DDS domain (else $SPACEMIND_DOMAIN_ID, else 0)", 0, 232),
      sm::cli::Option::Int("count", "N", "exit 0 after N heartbeats (from --source when given)", 0, 1e12, 0),
      sm::cli::Option::Number("timeout", "S", "exit 1 if that has not happened after S seconds (0: run until a signal)", 0, 1e8, 0, "s"),
      {"source", "NAME", "count only this component's heartbeats"}};
  const auto parsed = sm::cli::parse(argc, argv, 1, options);
  if (!parsed.error.empty()) {
    std::fprintf(stderr, "sm-ground-listen: %s\n%s", parsed.error.c_str(), sm::cli::usage("sm-ground-listen", options).c_str());
    return 64;
  }
  if (parsed.help) return std::fputs(sm::cli::usage("sm-ground-listen", options).c_str(), stdout), 0;
  int domain = 0;
  try {
    domain = static_cast<int>(parsed.has("domain") ? parsed.integer("domain") : sm::cli::env_integer("SPACEMIND_DOMAIN_ID", 0, 232, 0));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sm-ground-listen: %s\n", e.what());
    return 64;
  }
  want = static_cast<long>(parsed.integer("count", 0));
  timeout_s = parsed.number("timeout", 0);
  source = parsed.get("source", "");
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);

  dds_entity_t participant = -1;
  try {
    participant = sm::ground::make_participant(domain);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sm-ground-listen: %s\n", e.what());
    return 2;
  }
  dds_entity_t hb_reader = telemetry_reader(participant, &sm_Heartbeat_desc, "sm/hk/heartbeat");
  dds_entity_t ev_reader = telemetry_reader(participant, &sm_Event_desc, "sm/hk/event");
  dds_entity_t waitset = dds_create_waitset(participant);
  dds_entity_t hb_cond = dds_create_readcondition(hb_reader, DDS_ANY_STATE);
  dds_entity_t ev_cond = dds_create_readcondition(ev_reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, hb_cond, hb_reader);
  dds_waitset_attach(waitset, ev_cond, ev_reader);
  std::printf("ground listener (Cyclone DDS) on domain %d\n", domain);
  std::fflush(stdout);

  auto start = std::chrono::steady_clock::now();
  long heard = 0;
  int rc = 0;
  constexpr int kMax = 16;
  while (!g_stop) {
    if (timeout_s > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > timeout_s) {
      std::fprintf(stderr, "timeout: %ld of %ld heartbeat(s) after %.1f s\n", heard, want, timeout_s);
      rc = 1;
      break;
    }
    dds_waitset_wait(waitset, nullptr, 0, DDS_MSECS(200));
    void* samples[kMax] = {nullptr};
    dds_sample_info_t infos[kMax];
    int n = dds_take(hb_reader, samples, infos, kMax, kMax);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* hb = static_cast<const sm_Heartbeat*>(samples[i]);
      std::printf(
          "heartbeat source=%s type=%s process=%s pid=%d seq=%llu state=%s uptime=%.1fs commands=%llu/%llu "
          "events=%llu errors=%llu",
          hb->header.source, hb->component_type, hb->process, hb->pid, static_cast<unsigned long long>(hb->header.seq),
          sm::ground::component_state_name(hb->state), hb->uptime_s, static_cast<unsigned long long>(hb->commands_accepted),
          static_cast<unsigned long long>(hb->commands_rejected), static_cast<unsigned long long>(hb->events_emitted),
          static_cast<unsigned long long>(hb->errors));
      for (uint32_t k = 0; k < hb->counters._length; ++k)
        std::printf(" %s=%llu", hb->counters._buffer[k].name, static_cast<unsigned long long>(hb->counters._buffer[k].value));
      std::printf("\n");
      if (source.empty() || source == hb->header.source) ++heard;
    }
    if (n > 0) dds_return_loan(hb_reader, samples, n);
    void* evs[kMax] = {nullptr};
    n = dds_take(ev_reader, evs, infos, kMax, kMax);
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      const auto* e = static_cast<const sm_Event*>(evs[i]);
      std::printf("event severity=%s source=%s id=%s subject=%s process=%s: %s\n", sm::ground::severity_name(e->severity), e->header.source,
                  e->id, e->subject, e->process, e->message);
    }
    if (n > 0) dds_return_loan(ev_reader, evs, n);
    std::fflush(stdout);
    if (want > 0 && heard >= want) break;
  }
  dds_delete(participant);
  return rc;
}
