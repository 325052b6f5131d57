// Type support for every bus type: the only TU that sees the generated PubSubTypes headers.
#include "spacemind/core/types.hpp"

#include <smtypes/AgentPubSubTypes.h>
#include <smtypes/CommandsPubSubTypes.h>
#include <smtypes/HousekeepingPubSubTypes.h>
#include <smtypes/SensorsPubSubTypes.h>

namespace sm::bus::detail {

#define SM_DEFINE_TYPE_OPS(T)                                                                   \
  template <>                                                                                   \
  const TypeOps& type_ops<::sm::T>() {                                                          \
    static const TypeOps ops{                                                                   \
        "sm::" #T,                                                                              \
        []() -> void* { return static_cast<eprosima::fastdds::dds::TopicDataType*>(new ::sm::T##PubSubType()); }, \
        []() -> void* { return new ::sm::T(); },                                               \
        [](void* p) { delete static_cast<::sm::T*>(p); }};                                     \
    return ops;                                                                                 \
  }
SM_BUS_TYPES(SM_DEFINE_TYPE_OPS)
#undef SM_DEFINE_TYPE_OPS

}  // namespace sm::bus::detail
