// The bus: SpaceMind's DDS abstraction. Components use only this header and the generated types;
// the vendor (Fast DDS) headers appear in the backend .cpp files alone.
//
//   Participant p({.domain_id = 7, .name = "perception"});
//   Writer<sm::Image> w(p, topics::kImage, QosPreset::BulkImage);
//   Reader<sm::Image> r(p, topics::kImage, QosPreset::BulkImage, [](const sm::Image& img) { ... });
//
// Lifetimes: a Participant must outlive every Writer, Reader, Client and Server made from it.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "spacemind/core/qos.hpp"
#include "spacemind/core/types.hpp"

namespace sm::bus {

using Millis = std::chrono::milliseconds;

// "reliable, transient local, keep last 8" (the preset's name when it is one).
std::string describe(const QosSpec& qos);

// Wall clock in ns since the Unix epoch (the stamp every header carries).
std::uint64_t now_ns();

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ParticipantOptions {
  int domain_id = 0;
  std::string name = "spacemind";
  // Fast DDS XML profile file whose default participant profile is used. Empty: the file named by
  // $FASTRTPS_DEFAULT_PROFILES_FILE if set, else vendor defaults. The file must define
  // <participant profile_name="spacemind">, as the shipped ones in deployment/profiles do.
  std::string profile_file;
  // RTPS participant id (selects the UDP and shared-memory ports); -1 lets the middleware pick the
  // first free one. The launcher gives every process start a fresh id, so a restarted process
  // never reopens the ports its dead predecessor left in an unknown state.
  int participant_id = -1;
};

class Participant {
 public:
  explicit Participant(const ParticipantOptions& options);
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  int domain_id() const;
  const std::string& name() const;

  struct Impl;
  Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

namespace detail {

class WriterCore {
 public:
  WriterCore(Participant& participant, const std::string& topic, const TypeOps& ops, const QosSpec& qos);
  ~WriterCore();
  bool write(const void* sample);  // false: the middleware refused (backpressure or timeout)
  std::size_t matched() const;
  bool wait_for_match(std::size_t count, Millis timeout) const;
  const std::string& topic() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

class ReaderCore {
 public:
  // Called on the middleware's listener thread with a sample owned by the reader (valid during the call).
  using OnSample = std::function<void(void* sample)>;
  // With on_sample empty the reader is in take mode.
  ReaderCore(Participant& participant, const std::string& topic, const TypeOps& ops, const QosSpec& qos, OnSample on_sample);
  ~ReaderCore();
  bool take(void* sample);             // non-blocking; true when a valid sample was copied out
  bool wait_for_data(Millis timeout);  // take mode: true when unread data is available
  std::size_t matched() const;
  bool wait_for_match(std::size_t count, Millis timeout) const;
  const std::string& topic() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace detail

// Typed writer. write() fills the header: seq (per writer, from 1), stamp_ns when 0, source when empty.
template <class T>
class Writer {
 public:
  // source: header.source for samples that leave it empty (default: the participant's name).
  Writer(Participant& participant, const std::string& topic, QosPreset preset, std::string source = {})
      : Writer(participant, topic, qos_spec(preset), std::move(source)) {}
  Writer(Participant& participant, const std::string& topic, const QosSpec& qos, std::string source = {})
      : core_(participant, topic, detail::type_ops<T>(), qos), source_(source.empty() ? participant.name() : std::move(source)) {}

  bool write(T& sample) {
    auto& h = sample.header();
    h.seq(seq_.fetch_add(1) + 1);
    if (h.stamp_ns() == 0) h.stamp_ns(now_ns());
    if (h.source().empty()) h.source(source_);
    return core_.write(&sample);
  }
  // Writes the sample unchanged, header included: for relays that keep the original stamp and source.
  bool forward(const T& sample) { return core_.write(&sample); }
  std::size_t matched() const { return core_.matched(); }
  bool wait_for_match(std::size_t count, Millis timeout) const { return core_.wait_for_match(count, timeout); }
  const std::string& topic() const { return core_.topic(); }

 private:
  detail::WriterCore core_;
  std::string source_;
  std::atomic<std::uint64_t> seq_{0};
};

// Typed reader: callback mode (callback on the middleware thread; components re-post it to their
// executor) or take mode.
template <class T>
class Reader {
 public:
  using Callback = std::function<void(const T&)>;

  Reader(Participant& participant, const std::string& topic, QosPreset preset)
      : core_(participant, topic, detail::type_ops<T>(), qos_spec(preset), {}) {}
  Reader(Participant& participant, const std::string& topic, QosPreset preset, Callback callback)
      : Reader(participant, topic, qos_spec(preset), std::move(callback)) {}
  Reader(Participant& participant, const std::string& topic, const QosSpec& qos, Callback callback)
      : core_(participant, topic, detail::type_ops<T>(), qos, [cb = std::move(callback)](void* s) { cb(*static_cast<const T*>(s)); }) {}

  std::optional<T> take() {
    T sample;
    if (core_.take(&sample)) return sample;
    return std::nullopt;
  }
  // Waits up to timeout for a sample and takes it.
  std::optional<T> take_wait(Millis timeout) {
    auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      if (auto s = take()) return s;
      auto left = std::chrono::duration_cast<Millis>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0 || !core_.wait_for_data(left)) return take();
    }
  }
  std::size_t matched() const { return core_.matched(); }
  bool wait_for_match(std::size_t count, Millis timeout) const { return core_.wait_for_match(count, timeout); }

 private:
  detail::ReaderCore core_;
};

// Request/reply over a pair of topics "<service>/request" and "<service>/reply". Req and Rep have
// correlation_id(); Req also has requester(). Their QoS (qos.hpp): replies are kept transient-local so a
// reply written before discovery completed still reaches the client; the client filters by correlation id.
// Requests are volatile (never replayed to a late server), so a request written while the server's
// reader has not yet matched the client's writer (discovery is not symmetric: the client may see the
// server first) would be lost: the client sends the same request again, same correlation id, after
// 250 ms, 500 ms, 1 s, 2 s, then every 4 s until its timeout, and the server handles each
// (requester, correlation id) once: a repeat of one it is still handling is dropped, a repeat of one it
// answered gets the same reply again. At most once, answered once the request gets through.

template <class Req, class Rep>
class Client {
 public:
  Client(Participant& participant, const std::string& service)
      : requests_(participant, service + "/request", request_qos()),
        replies_(participant, service + "/reply", reply_qos(), [this](const Rep& r) { on_reply(r); }),
        requester_(participant.name()) {
    std::random_device rd;
    id_base_ = (static_cast<std::uint64_t>(rd()) << 32);
  }

  // Both directions matched with at least one server.
  bool wait_for_service(Millis timeout) {
    auto deadline = std::chrono::steady_clock::now() + timeout;
    if (!requests_.wait_for_match(1, timeout)) return false;
    auto left = std::chrono::duration_cast<Millis>(deadline - std::chrono::steady_clock::now());
    return replies_.wait_for_match(1, left.count() > 0 ? left : Millis(0));
  }
  // For a diagnosis when wait_for_service fails: servers matched by the request writer, by the reply reader.
  std::pair<std::size_t, std::size_t> matched() const { return {requests_.matched(), replies_.matched()}; }

  // Sends the request (its correlation_id and requester are set here) and waits for the reply.
  // nullopt on timeout, or when the request could not be written.
  std::optional<Rep> call(Req request, Millis timeout) {
    const auto id = id_base_ | (++counter_ & 0xffffffffu);
    request.correlation_id(id);
    request.requester(requester_);
    std::unique_lock<std::mutex> lock(mu_);
    pending_.emplace(id, std::nullopt);
    lock.unlock();
    bool written = requests_.write(request);
    lock.lock();
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    Millis gap(250);
    while (written && !pending_[id].has_value()) {
      const auto resend_at = std::min(deadline, std::chrono::steady_clock::now() + gap);
      if (cv_.wait_until(lock, resend_at, [&] { return pending_[id].has_value(); })) break;
      if (resend_at >= deadline) break;
      lock.unlock();
      requests_.write(request);  // the same id: the server answers it once (a lost first copy, or a repeat)
      lock.lock();
      gap = std::min(gap * 2, Millis(4000));
    }
    auto result = std::move(pending_[id]);
    pending_.erase(id);
    return result;
  }

 private:
  void on_reply(const Rep& reply) {
    std::lock_guard<std::mutex> lock(mu_);
    auto it = pending_.find(reply.correlation_id());
    if (it == pending_.end() || it->second) return;  // not ours, late, or a duplicate
    it->second = reply;
    cv_.notify_all();
  }

  Writer<Req> requests_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::unordered_map<std::uint64_t, std::optional<Rep>> pending_;
  Reader<Rep> replies_;
  std::string requester_;
  std::uint64_t id_base_ = 0;
  std::atomic<std::uint64_t> counter_{0};
};

template <class Req, class Rep>
class Server {
 public:
  using Reply = std::function<void(Rep)>;  // may be called later, from any thread, at most once
  using Handler = std::function<void(const Req&, Reply)>;

  Server(Participant& participant, const std::string& service, Handler handler)
      : replies_(participant, service + "/reply", reply_qos()),
        handler_(std::move(handler)),
        requests_(participant, service + "/request", request_qos(), [this](const Req& r) { on_request(r); }) {}

  std::size_t matched_clients() const { return replies_.matched(); }

 private:
  // A request seen before (the client sends again until it hears the reply): not handled twice.
  void on_request(const Req& request) {
    const auto id = request.correlation_id();
    const std::string key = request.requester() + "#" + std::to_string(id);
    {
      std::lock_guard<std::mutex> lock(write_mu_);
      auto seen = seen_.find(key);
      if (seen != seen_.end()) {
        if (seen->second) replies_.write(*seen->second);  // answered: the same reply again
        return;                                           // still being handled
      }
      seen_.emplace(key, std::nullopt);
      order_.push_back(key);
      while (order_.size() > kRemembered) seen_.erase(order_.front()), order_.pop_front();
    }
    handler_(request, [this, id, key](Rep reply) {
      reply.correlation_id(id);
      std::lock_guard<std::mutex> lock(write_mu_);
      if (auto it = seen_.find(key); it != seen_.end()) it->second = reply;
      replies_.write(reply);
    });
  }

  static constexpr std::size_t kRemembered = 1024;  // requests remembered for repeats, newest kept
  Writer<Rep> replies_;
  std::mutex write_mu_;
  std::unordered_map<std::string, std::optional<Rep>> seen_;  // (requester, id): its reply once answered
  std::deque<std::string> order_;
  Handler handler_;
  Reader<Req> requests_;  // last: no callback can arrive before the rest is built
};

}  // namespace sm::bus
