// Creates components by type name. Each component .cpp registers itself with SM_REGISTER_COMPONENT;
// component libraries are linked whole-archive so the registration survives.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "spacemind/core/component.hpp"

namespace sm {

class Registry {
 public:
  using Factory = std::function<std::unique_ptr<Component>(Context)>;
  struct Entry {
    ComponentInfo info;
    Factory factory;
  };

  static Registry& instance();
  void add(ComponentInfo info, Factory factory);
  const Entry* find(const std::string& type) const;
  std::vector<std::string> types() const;
  // Whether a registered type declares the role (ComponentInfo::roles); false for an unknown type.
  bool has_role(const std::string& type, const std::string& role) const {
    const Entry* e = find(type);
    return e && e->info.has_role(role);
  }

 private:
  std::map<std::string, Entry> entries_;
};

template <class T>
struct Registration {
  Registration() {
    Registry::instance().add(T::info(), [](Context ctx) -> std::unique_ptr<Component> { return std::make_unique<T>(std::move(ctx)); });
  }
};

}  // namespace sm

// The class provides `static const ComponentInfo& info();` and a constructor taking Context.
#define SM_REGISTER_COMPONENT(Class) static const ::sm::Registration<Class> sm_registration_##Class;
