#include "spacemind/core/container.hpp"

#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <memory>

#include "spacemind/core/registry.hpp"

namespace sm {

int run_container(const ContainerOptions& options) {
  Logger log(options.process);
  // Block the stop signals before any middleware thread exists; the main thread waits for them.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  std::unique_ptr<bus::Participant> participant;
  try {
    participant = std::make_unique<bus::Participant>(
        bus::ParticipantOptions{options.domain_id, options.process, options.profile_file, options.participant_id});
  } catch (const std::exception& e) {
    log.error(std::string("cannot join the bus: ") + e.what());
    return 2;
  }

  std::atomic<bool> shutdown{false};
  std::vector<std::unique_ptr<Component>> components;
  int rc = 0;
  for (const auto& hc : options.components) {
    const auto* entry = Registry::instance().find(hc.type);
    if (!entry) {
      log.error("unknown component type '" + hc.type + "' for '" + hc.name + "'");
      rc = 2;
      break;
    }
    Params params(entry->info.params);
    auto errors = params.load(hc.params);
    if (!errors.empty()) {
      for (const auto& e : errors) log.error(hc.name + ": " + e);
      rc = 2;
      break;
    }
    try {
      auto c = entry->factory(Context{participant.get(), hc.name, options.process, std::move(params), options.deployment_components});
      c->on_shutdown_requested([&shutdown] { shutdown = true; });
      c->start();
      components.push_back(std::move(c));
    } catch (const std::exception& e) {
      log.error("cannot create '" + hc.name + "': " + e.what());
      rc = 2;
      break;
    }
  }
  if (rc == 0) {
    for (auto& c : components) {
      if (!c->configure()) {
        rc = 2;
        break;
      }
    }
  }
  if (rc == 0) {
    for (auto& c : components) {
      if (!c->activate()) {
        rc = 2;
        break;
      }
    }
  }
  if (rc == 0) {
    log.info("process up: " + std::to_string(components.size()) + " component(s) active on domain " + std::to_string(options.domain_id));
    timespec tick{0, 100 * 1000 * 1000};
    while (!shutdown) {
      int sig = sigtimedwait(&stop_signals, nullptr, &tick);
      if (sig == SIGINT || sig == SIGTERM) {
        log.info(std::string("stopping on ") + (sig == SIGINT ? "SIGINT" : "SIGTERM"));
        break;
      }
    }
    if (shutdown) log.info("stopping: shutdown command accepted");
  }
  for (auto it = components.rbegin(); it != components.rend(); ++it) (*it)->deactivate();
  for (auto it = components.rbegin(); it != components.rend(); ++it) (*it)->stop();
  components.clear();
  participant.reset();
  return rc;
}

}  // namespace sm
