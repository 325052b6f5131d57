// Fast DDS backend of the bus. Vendor headers stay in this file (and types_fast.cpp).
#include "spacemind/core/bus.hpp"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>

namespace fdds = eprosima::fastdds::dds;

namespace sm::bus {

std::string describe(const QosSpec& q) {
  for (QosPreset p : {QosPreset::Sensor, QosPreset::State, QosPreset::Command, QosPreset::BulkImage, QosPreset::Telemetry,
                      QosPreset::Record, QosPreset::Result}) {
    const QosSpec s = qos_spec(p);
    if (s.reliable == q.reliable && s.transient_local == q.transient_local && s.depth == q.depth && s.keep_all == q.keep_all)
      return to_string(p);
  }
  return std::string(q.reliable ? "reliable" : "best effort") + (q.transient_local ? ", transient local" : ", volatile") +
         (q.keep_all ? ", keep all " : ", keep last ") + std::to_string(q.depth);
}

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

namespace {
eprosima::fastrtps::Duration_t to_duration(Millis ms) {
  if (ms.count() < 0) ms = Millis(0);
  return eprosima::fastrtps::Duration_t(static_cast<int32_t>(ms.count() / 1000), static_cast<uint32_t>((ms.count() % 1000) * 1000000));
}

// Waits on a counter that listener callbacks update.
struct MatchCounter {
  mutable std::mutex mu;
  mutable std::condition_variable cv;
  std::size_t count = 0;
  void set(std::size_t n) {
    {
      std::lock_guard<std::mutex> l(mu);
      count = n;
    }
    cv.notify_all();
  }
  std::size_t get() const {
    std::lock_guard<std::mutex> l(mu);
    return count;
  }
  bool wait(std::size_t n, Millis timeout) const {
    std::unique_lock<std::mutex> l(mu);
    return cv.wait_for(l, timeout, [&] { return count >= n; });
  }
};
}  // namespace

namespace {

// DDS Security (cli/src/security/dds_security.hpp): $SPACEMIND_SECURITY_DIR names the PKI folder and
// $SPACEMIND_SECURITY_ROLE this participant's identity (the launcher sets both for each process; a
// tool run by hand is `operator`). A file that is missing is an error: a participant meant to be
// secure never joins open. The builtin plugins: PKI-DH, Access-Permissions, AES-GCM-GMAC.
void apply_security(fdds::DomainParticipantQos& qos) {
  const char* dir = std::getenv("SPACEMIND_SECURITY_DIR");
  if (!dir || !*dir) return;
  const char* role_env = std::getenv("SPACEMIND_SECURITY_ROLE");
  const std::string d = dir, role = role_env && *role_env ? role_env : "operator";
  const std::pair<const char*, std::string> files[] = {
      {"dds.sec.auth.builtin.PKI-DH.identity_ca", d + "/ca.pem"},
      {"dds.sec.auth.builtin.PKI-DH.identity_certificate", d + "/identities/" + role + ".pem"},
      {"dds.sec.auth.builtin.PKI-DH.private_key", d + "/identities/" + role + ".key"},
      {"dds.sec.auth.builtin.PKI-DH.identity_crl", d + "/crl.pem"},
      {"dds.sec.access.builtin.Access-Permissions.permissions_ca", d + "/ca.pem"},
      {"dds.sec.access.builtin.Access-Permissions.governance", d + "/governance.p7s"},
      {"dds.sec.access.builtin.Access-Permissions.permissions", d + "/permissions/" + role + ".p7s"},
  };
  auto& props = qos.properties().properties();
  for (const auto& [name, path] : files) {
    if (!std::filesystem::exists(path))
      throw Error("DDS Security: " + path + " is missing (role " + role + "; spacemind pki issue " + d + " " + role + ")");
    props.emplace_back(name, "file://" + path);
  }
  props.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  props.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  props.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

// A participant that failed authentication is refused by the plugins; we say so (once per peer).
struct SecurityListener : fdds::DomainParticipantListener {
  std::string name;
  void onParticipantAuthentication(fdds::DomainParticipant*, eprosima::fastrtps::rtps::ParticipantAuthenticationInfo&& info) override {
    if (info.status != eprosima::fastrtps::rtps::ParticipantAuthenticationInfo::UNAUTHORIZED_PARTICIPANT) return;
    std::ostringstream guid;
    guid << info.guid;
    std::fprintf(stderr, "W %s: DDS Security refused participant %s: authentication failed (no valid identity of this CA)\n", name.c_str(),
                 guid.str().c_str());
  }
};

}  // namespace

struct Participant::Impl {
  SecurityListener security_listener;
  int domain_id = 0;
  std::string name;
  fdds::DomainParticipant* participant = nullptr;
  fdds::Publisher* publisher = nullptr;
  fdds::Subscriber* subscriber = nullptr;
  std::mutex mu;
  std::map<std::string, std::pair<fdds::Topic*, int>> topics;  // name -> (topic, users)

  fdds::Topic* acquire_topic(const std::string& topic, const detail::TypeOps& ops) {
    std::lock_guard<std::mutex> l(mu);
    auto it = topics.find(topic);
    if (it != topics.end()) {
      if (it->second.first->get_type_name() != ops.type_name)
        throw Error("topic '" + topic + "' already carries " + it->second.first->get_type_name() + ", not " + ops.type_name);
      ++it->second.second;
      return it->second.first;
    }
    if (!participant->find_type(ops.type_name).get()) {
      fdds::TypeSupport ts(static_cast<fdds::TopicDataType*>(ops.new_type_support()));
      if (ts.register_type(participant) != ReturnCode_t::RETCODE_OK) throw Error(std::string("cannot register type ") + ops.type_name);
    }
    fdds::Topic* t = participant->create_topic(topic, ops.type_name, fdds::TOPIC_QOS_DEFAULT);
    if (!t) throw Error("cannot create topic '" + topic + "'");
    topics.emplace(topic, std::make_pair(t, 1));
    return t;
  }

  void release_topic(const std::string& topic) {
    std::lock_guard<std::mutex> l(mu);
    auto it = topics.find(topic);
    if (it == topics.end()) return;
    if (--it->second.second == 0) {
      participant->delete_topic(it->second.first);
      topics.erase(it);
    }
  }
};

Participant::Participant(const ParticipantOptions& options) : impl_(std::make_unique<Impl>()) {
  // Middleware messages go to stderr, never stdout (stdout may carry a protocol, e.g. MCP over stdio).
  static std::once_flag logs_once;
  std::call_once(logs_once, [] {
    fdds::Log::ClearConsumers();
    auto consumer = std::make_unique<fdds::StdoutErrConsumer>();
    consumer->stderr_threshold(fdds::Log::Kind::Info);
    fdds::Log::RegisterConsumer(std::move(consumer));
    // SPACEMIND_DDS_VERBOSITY=warning|info shows the middleware's own warnings (default: errors only).
    if (const char* v = std::getenv("SPACEMIND_DDS_VERBOSITY")) {
      const std::string level = v;
      if (level == "warning")
        fdds::Log::SetVerbosity(fdds::Log::Kind::Warning);
      else if (level == "info")
        fdds::Log::SetVerbosity(fdds::Log::Kind::Info);
    }
  });
  impl_->domain_id = options.domain_id;
  impl_->name = options.name;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::string profile = options.profile_file;
  if (profile.empty()) {
    if (const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE")) profile = env;
  }
  // Our profile files name their participant profile "spacemind". (get_default_participant_qos
  // alone would ignore the XML: the default profile is only applied by load_profiles().)
  fdds::DomainParticipantQos qos;
  if (!profile.empty()) {
    if (factory->load_XML_profiles_file(profile) != ReturnCode_t::RETCODE_OK)
      throw Error("cannot load Fast DDS profile file '" + profile + "'");
    if (factory->get_participant_qos_from_profile("spacemind", qos) != ReturnCode_t::RETCODE_OK)
      throw Error("Fast DDS profile file '" + profile + "' has no <participant profile_name=\"spacemind\">");
  } else {
    factory->get_default_participant_qos(qos);
  }
  qos.name(options.name);
  if (options.participant_id >= 0) qos.wire_protocol().participant_id = options.participant_id;
  apply_security(qos);
  impl_->security_listener.name = options.name;
  impl_->participant = factory->create_participant(options.domain_id, qos, &impl_->security_listener, fdds::StatusMask::none());
  if (!impl_->participant)
    throw Error("cannot create DDS participant '" + options.name + "' on domain " + std::to_string(options.domain_id));
  impl_->publisher = impl_->participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  impl_->subscriber = impl_->participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (!impl_->publisher || !impl_->subscriber) throw Error("cannot create publisher/subscriber");
}

Participant::~Participant() {
  if (impl_->participant) {
    impl_->participant->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(impl_->participant);
  }
}

int Participant::domain_id() const { return impl_->domain_id; }
const std::string& Participant::name() const { return impl_->name; }

namespace detail {

// ---------------------------------------------------------------------------------------------- writer

struct WriterCore::Impl : fdds::DataWriterListener {
  Participant::Impl* p = nullptr;
  std::string topic_name;
  fdds::DataWriter* writer = nullptr;
  MatchCounter matches;

  void on_publication_matched(fdds::DataWriter*, const fdds::PublicationMatchedStatus& s) override {
    matches.set(static_cast<std::size_t>(s.current_count));
  }
};

// What a writer's and a reader's QoS share, from the spec: reliability, durability, history and
// its preallocated limits, no data sharing. Always set explicitly: the vendors' defaults differ.
template <class Qos>
void apply_common_qos(Qos& qos, const QosSpec& spec) {
  qos.reliability().kind = spec.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos.durability().kind = spec.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = spec.keep_all ? fdds::KEEP_ALL_HISTORY_QOS : fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = spec.depth;
  qos.resource_limits().max_instances = 1;
  qos.resource_limits().max_samples_per_instance = spec.depth;
  qos.resource_limits().max_samples = spec.depth;
  qos.resource_limits().allocated_samples = spec.depth;
  qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
  qos.data_sharing().off();
}

WriterCore::WriterCore(Participant& participant, const std::string& topic, const TypeOps& ops, const QosSpec& spec)
    : impl_(std::make_unique<Impl>()) {
  impl_->p = &participant.impl();
  impl_->topic_name = topic;
  fdds::Topic* t = impl_->p->acquire_topic(topic, ops);
  fdds::DataWriterQos qos = fdds::DATAWRITER_QOS_DEFAULT;
  apply_common_qos(qos, spec);
  qos.reliability().max_blocking_time = to_duration(Millis(200));
  qos.publish_mode().kind = fdds::SYNCHRONOUS_PUBLISH_MODE;
  // Faster repair of lost fragments than the 3 s default.
  qos.reliable_writer_qos().times.heartbeatPeriod = to_duration(Millis(100));
  impl_->writer = impl_->p->publisher->create_datawriter(t, qos, impl_.get(), fdds::StatusMask::publication_matched());
  if (!impl_->writer) {
    impl_->p->release_topic(topic);
    throw Error("cannot create writer on '" + topic + "'");
  }
}

WriterCore::~WriterCore() {
  impl_->writer->set_listener(nullptr);
  impl_->p->publisher->delete_datawriter(impl_->writer);
  impl_->p->release_topic(impl_->topic_name);
}

bool WriterCore::write(const void* sample) { return impl_->writer->write(const_cast<void*>(sample)); }
std::size_t WriterCore::matched() const { return impl_->matches.get(); }
bool WriterCore::wait_for_match(std::size_t count, Millis timeout) const { return impl_->matches.wait(count, timeout); }
const std::string& WriterCore::topic() const { return impl_->topic_name; }

// ---------------------------------------------------------------------------------------------- reader

struct ReaderCore::Impl : fdds::DataReaderListener {
  Participant::Impl* p = nullptr;
  std::string topic_name;
  const TypeOps* ops = nullptr;
  fdds::DataReader* reader = nullptr;
  MatchCounter matches;
  OnSample on_sample;
  void* scratch = nullptr;  // callback mode: the sample the listener takes into

  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    matches.set(static_cast<std::size_t>(s.current_count));
  }
  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    while (r->take_next_sample(scratch, &info) == ReturnCode_t::RETCODE_OK) {
      if (info.valid_data) on_sample(scratch);
    }
  }
};

ReaderCore::ReaderCore(Participant& participant, const std::string& topic, const TypeOps& ops, const QosSpec& spec, OnSample on_sample)
    : impl_(std::make_unique<Impl>()) {
  impl_->p = &participant.impl();
  impl_->topic_name = topic;
  impl_->ops = &ops;
  impl_->on_sample = std::move(on_sample);
  fdds::Topic* t = impl_->p->acquire_topic(topic, ops);
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  apply_common_qos(qos, spec);
  fdds::StatusMask mask = fdds::StatusMask::subscription_matched();
  if (impl_->on_sample) {
    impl_->scratch = ops.new_sample();
    mask << fdds::StatusMask::data_available();
  }
  impl_->reader = impl_->p->subscriber->create_datareader(t, qos, impl_.get(), mask);
  if (!impl_->reader) {
    if (impl_->scratch) ops.delete_sample(impl_->scratch);
    impl_->p->release_topic(topic);
    throw Error("cannot create reader on '" + topic + "'");
  }
}

ReaderCore::~ReaderCore() {
  impl_->reader->set_listener(nullptr);  // waits for a running callback to return
  impl_->p->subscriber->delete_datareader(impl_->reader);
  impl_->p->release_topic(impl_->topic_name);
  if (impl_->scratch) impl_->ops->delete_sample(impl_->scratch);
}

bool ReaderCore::take(void* sample) {
  fdds::SampleInfo info;
  while (impl_->reader->take_next_sample(sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (info.valid_data) return true;
  }
  return false;
}

bool ReaderCore::wait_for_data(Millis timeout) { return impl_->reader->wait_for_unread_message(to_duration(timeout)); }
std::size_t ReaderCore::matched() const { return impl_->matches.get(); }
bool ReaderCore::wait_for_match(std::size_t count, Millis timeout) const { return impl_->matches.wait(count, timeout); }
const std::string& ReaderCore::topic() const { return impl_->topic_name; }

}  // namespace detail
}  // namespace sm::bus
