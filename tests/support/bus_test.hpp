// A test on a bus of its own: a private loopback domain and two participants, the host of the
// components under test and the world around them (the test's own writers and readers).
// Header-only; needs sm_core and gtest.
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "spacemind/core/bus.hpp"
#include "support/test_support.hpp"

namespace sm::test {

class BusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    use_loopback_transport();
    domain_ = unique_domain();
    host_ = std::make_unique<bus::Participant>(bus::ParticipantOptions{domain_, "host", ""});
    world_ = std::make_unique<bus::Participant>(bus::ParticipantOptions{domain_, "world", ""});
  }
  template <class T, class Qos>
  std::unique_ptr<bus::Writer<T>> writer(const std::string& topic, Qos qos) {
    return std::make_unique<bus::Writer<T>>(*world_, topic, qos);
  }
  template <class T, class Qos>
  std::unique_ptr<bus::Reader<T>> reader(const std::string& topic, Qos qos) {
    return std::make_unique<bus::Reader<T>>(*world_, topic, qos);
  }
  template <class T, class Qos, class F>
  std::unique_ptr<bus::Reader<T>> reader(const std::string& topic, Qos qos, F on_sample) {
    return std::make_unique<bus::Reader<T>>(*world_, topic, qos, std::function<void(const T&)>(std::move(on_sample)));
  }

  int domain_ = 0;
  std::unique_ptr<bus::Participant> host_, world_;
};

}  // namespace sm::test
