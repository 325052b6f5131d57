// The message types generated from idl/ (fastddsgen data classes only: no DDS headers here),
// and the one list of types the bus can carry.
#pragma once

#include <smtypes/Agent.h>
#include <smtypes/Commands.h>
#include <smtypes/Common.h>
#include <smtypes/Housekeeping.h>
#include <smtypes/Ros2.h>
#include <smtypes/Sensors.h>

// X-macro: every topic type. Adding a struct to idl/ that travels on its own topic means adding it here.
#define SM_BUS_TYPES(X) \
  X(Image)              \
  X(Segmentation)       \
  X(Lidar)              \
  X(FrameNotice)        \
  X(PropulsionReport)   \
  X(PoseTruth)          \
  X(TargetEstimate)     \
  X(PoseChange)         \
  X(AbsolutePose)       \
  X(Exposure)           \
  X(DeltaVLedger)       \
  X(MotionStop)         \
  X(MotionApproval)     \
  X(ToolRequest)        \
  X(ToolReply)          \
  X(StepRecord)         \
  X(SkillRoute)         \
  X(RouteRequest)       \
  X(MemoryRequest)      \
  X(MemoryContext)      \
  X(EpisodeResult)      \
  X(EpisodeStatus)      \
  X(MutationRecord)     \
  X(Heartbeat)          \
  X(Event)              \
  X(Command)            \
  X(CommandAck)         \
  X(TelemetryPoint)

// X-macro: topic types of other systems, named on the wire by their own module (not "sm::"):
// X(module path, type) -> ::module::path::type, registered as "module::path::type". ROS 2's
// messages (idl/Ros2.idl, for gateway_ros2). Their samples have no SampleHeader: write them with
// Writer::forward().
#define SM_BUS_FOREIGN_TYPES(X)               \
  X(sensor_msgs::msg::dds_, Image_)           \
  X(sensor_msgs::msg::dds_, CompressedImage_) \
  X(sensor_msgs::msg::dds_, LaserScan_)       \
  X(geometry_msgs::msg::dds_, Twist_)

namespace sm::bus::detail {

// Type-erased operations on one generated type; defined in the backend (types_fast.cpp).
struct TypeOps {
  const char* type_name;        // "sm::Heartbeat", "sensor_msgs::msg::dds_::Image_": as both vendors register it
  void* (*new_type_support)();  // a new vendor TopicDataType, owned by the caller
  void* (*new_sample)();
  void (*delete_sample)(void*);
};

template <class T>
const TypeOps& type_ops();

#define SM_DECLARE_TYPE_OPS_IN(NS, T) \
  template <>                         \
  const TypeOps& type_ops<::NS::T>();
#define SM_DECLARE_TYPE_OPS(T) SM_DECLARE_TYPE_OPS_IN(sm, T)
SM_BUS_TYPES(SM_DECLARE_TYPE_OPS)
SM_BUS_FOREIGN_TYPES(SM_DECLARE_TYPE_OPS_IN)
#undef SM_DECLARE_TYPE_OPS
#undef SM_DECLARE_TYPE_OPS_IN

}  // namespace sm::bus::detail
