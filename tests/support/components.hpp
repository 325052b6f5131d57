// Starting a registered component in a test process (header-only: needs sm_core and gtest).
#pragma once

#include <gtest/gtest.h>

#include <map>
#include <memory>
#include <string>

#include "spacemind/core/registry.hpp"

namespace sm::test {

// Creates, starts, configures and activates a component; nullptr (and a test failure) on error.
inline std::unique_ptr<sm::Component> start_component(sm::bus::Participant& participant, const std::string& type, const std::string& name,
                                                      const std::map<std::string, std::string>& params = {},
                                                      const std::string& process = "test") {
  const auto* entry = sm::Registry::instance().find(type);
  if (!entry) {
    ADD_FAILURE() << "no component type " << type;
    return nullptr;
  }
  sm::Params p(entry->info.params);
  auto errors = p.load(params);
  if (!errors.empty()) {
    ADD_FAILURE() << type << ": " << errors.front();
    return nullptr;
  }
  auto c = entry->factory(sm::Context{&participant, name, process, std::move(p), {}});
  c->start();
  if (!c->configure() || !c->activate()) {
    ADD_FAILURE() << type << " did not start";
    c->stop();
    return nullptr;
  }
  return c;
}

}  // namespace sm::test
