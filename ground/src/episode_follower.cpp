#include "spacemind/ground/episode_follower.hpp"

#include <dds/dds.h>

#include <stdexcept>

#include "dds_entities.hpp"
#include "spacemind/core/qos.hpp"
#include "spacemind/core/topics.hpp"

extern "C" {
#include <smtypes_c/Agent.h>
}

namespace sm::ground {

namespace {

// The flight side's preset, with a history at least `depth` deep (a burst must not overwrite what
// is not yet taken).
dds_entity_t reader(dds_entity_t participant, const dds_topic_descriptor_t* desc, const char* topic, bus::QosPreset preset, int depth = 0) {
  bus::QosSpec q = bus::qos_spec(preset);
  if (depth > q.depth) q.depth = depth;
  return make_reader(participant, desc, topic, q);
}

// Takes every available sample of a reader and hands each valid one to fn.
template <class T, class F>
void take_all(dds_entity_t r, F fn) {
  constexpr int kMax = 16;
  for (;;) {
    void* samples[kMax] = {nullptr};
    dds_sample_info_t infos[kMax];
    const int n = dds_take(r, samples, infos, kMax, kMax);
    if (n <= 0) return;
    for (int i = 0; i < n; ++i)
      if (infos[i].valid_data) fn(*static_cast<const T*>(samples[i]));
    dds_return_loan(r, samples, n);
    if (n < kMax) return;
  }
}

}  // namespace

struct EpisodeFollower::Impl {
  std::string episode_id;
  Callbacks callbacks;
  dds_entity_t participant = 0, steps = 0, status = 0, results = 0, mutations = 0, waitset = 0;
  std::optional<FollowedVerdict> verdict;
};

EpisodeFollower::EpisodeFollower(int domain, std::string episode_id, Callbacks callbacks) : impl_(std::make_unique<Impl>()) {
  impl_->episode_id = std::move(episode_id);
  impl_->callbacks = std::move(callbacks);
  impl_->participant = make_participant(domain);
  try {
    using bus::QosPreset;
    impl_->steps = reader(impl_->participant, &sm_StepRecord_desc, topics::kStepRecord,
                          QosPreset::Record);  // the whole episode, however late discovery is
    // deeper than the writer keeps (1): the starting status must not be overwritten before it is taken
    impl_->status = reader(impl_->participant, &sm_EpisodeStatus_desc, topics::kEpisodeStatus, QosPreset::State, 32);
    impl_->results = reader(impl_->participant, &sm_EpisodeResult_desc, topics::kEpisodeResult, QosPreset::Result);
    impl_->mutations = reader(impl_->participant, &sm_MutationRecord_desc, topics::kMutationRecord, QosPreset::Record);
  } catch (...) {
    dds_delete(impl_->participant);
    throw;
  }
  impl_->waitset = dds_create_waitset(impl_->participant);
  for (dds_entity_t r : {impl_->steps, impl_->status, impl_->results, impl_->mutations})
    dds_waitset_attach(impl_->waitset, dds_create_readcondition(r, DDS_ANY_STATE), r);
}

EpisodeFollower::~EpisodeFollower() { dds_delete(impl_->participant); }

std::optional<FollowedVerdict> EpisodeFollower::poll(std::chrono::milliseconds wait) {
  Impl& m = *impl_;
  dds_waitset_wait(m.waitset, nullptr, 0, DDS_MSECS(wait.count()));
  take_all<sm_EpisodeStatus>(m.status, [&](const sm_EpisodeStatus& s) {
    // any status: the writer keeps only the last one, so a follower that joins late never sees the
    // starting one; every status carries the route
    if (m.episode_id == s.episode_id && m.callbacks.on_start) m.callbacks.on_start(s.summary_json);
  });
  take_all<sm_StepRecord>(m.steps, [&](const sm_StepRecord& r) {
    if (m.episode_id != r.episode_id || !m.callbacks.on_step) return;
    m.callbacks.on_step(FollowedStep{r.step, r.tool, r.arguments_json, r.range_m, r.tool_ok});
  });
  take_all<sm_EpisodeResult>(m.results, [&](const sm_EpisodeResult& r) {
    if (m.episode_id != r.episode_id) return;
    m.verdict = FollowedVerdict{r.success,          r.failure,      r.detail,      r.steps, r.final_surface_distance_m,
                                r.inspection_score, r.delta_v_used, r.delta_v_unit};
  });
  take_all<sm_MutationRecord>(m.mutations, [&](const sm_MutationRecord& r) {
    if (m.episode_id != r.episode_id || !m.callbacks.on_mutation) return;
    m.callbacks.on_mutation(FollowedMutation{r.action, r.skill_name, r.parent, r.reason, r.gate_result, r.version, r.applied});
  });
  return m.verdict;
}

}  // namespace sm::ground
