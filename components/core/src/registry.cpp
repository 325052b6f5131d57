#include "spacemind/core/registry.hpp"

#include <stdexcept>

namespace sm {

Registry& Registry::instance() {
  static Registry r;
  return r;
}

void Registry::add(ComponentInfo info, Factory factory) {
  const std::string type = info.type;
  if (entries_.count(type)) throw std::logic_error("component type registered twice: " + type);
  entries_.emplace(type, Entry{std::move(info), std::move(factory)});
}

const Registry::Entry* Registry::find(const std::string& type) const {
  auto it = entries_.find(type);
  return it == entries_.end() ? nullptr : &it->second;
}

std::vector<std::string> Registry::types() const {
  std::vector<std::string> out;
  for (const auto& kv : entries_) out.push_back(kv.first);
  return out;
}

}  // namespace sm
