// Campaign files (libs/campaign load: the YAML matrix, groups, rounds, overrides, seeds), with the
// values the shipped config knows (tasks, satellites, modes, ...) and with "anything goes". A bad
// file must give nullopt and the reason, never an exception or an unbounded expansion.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <string>

#include "spacemind/campaign/campaign.hpp"

namespace {

std::string& file() {
  static std::string f;
  return f;
}
const sm::campaign::Known& shipped() {
  static const sm::campaign::Known k = sm::campaign::Known::shipped();
  return k;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  setenv("SPACEMIND_HOME", SM_FUZZ_SOURCE_DIR, 1);
  char tmpl[] = "/tmp/sm-fuzz-campaign-XXXXXX";
  const char* dir = mkdtemp(tmpl);
  if (!dir) std::abort();
  file() = std::string(dir) + "/fuzz-campaign.yaml";
  (void)shipped();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  {
    std::ofstream out(file(), std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  static const sm::campaign::Known anything;
  std::string error;
  auto c = sm::campaign::load(file(), size & 1 ? anything : shipped(), &error);
  if (!c && error.empty()) __builtin_trap();  // a refusal says why
  return 0;
}
