// Type support for every bus type: the only TU that sees the generated PubSubTypes headers.
#include "spacemind/core/types.hpp"

#include <smtypes/AgentPubSubTypes.h>
#include <smtypes/CommandsPubSubTypes.h>
#include <smtypes/HousekeepingPubSubTypes.h>
#include <smtypes/Ros2PubSubTypes.h>
#include <smtypes/SensorsPubSubTypes.h>

namespace sm::bus::detail {

// The registered name is the type's scoped IDL name, as fastddsgen and idlc both spell it.
#define SM_DEFINE_TYPE_OPS_IN(NS, T)                                                                                                   \
  template <>                                                                                                                          \
  const TypeOps& type_ops<::NS::T>() {                                                                                                 \
    static const TypeOps ops{#NS "::" #T,                                                                                              \
                             []() -> void* { return static_cast<eprosima::fastdds::dds::TopicDataType*>(new ::NS::T##PubSubType()); }, \
                             []() -> void* { return new ::NS::T(); }, [](void* p) { delete static_cast<::NS::T*>(p); }};               \
    return ops;                                                                                                                        \
  }
#define SM_DEFINE_TYPE_OPS(T) SM_DEFINE_TYPE_OPS_IN(sm, T)
SM_BUS_TYPES(SM_DEFINE_TYPE_OPS)
SM_BUS_FOREIGN_TYPES(SM_DEFINE_TYPE_OPS_IN)
#undef SM_DEFINE_TYPE_OPS
#undef SM_DEFINE_TYPE_OPS_IN

}  // namespace sm::bus::detail
