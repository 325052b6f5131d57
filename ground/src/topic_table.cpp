#include "topic_table.hpp"

#include <dds/dds.h>

#include <algorithm>

#include "spacemind/core/topics.hpp"

extern "C" {
#include <smtypes_c/Agent.h>
#include <smtypes_c/Commands.h>
#include <smtypes_c/Housekeeping.h>
#include <smtypes_c/Sensors.h>
}

namespace sm::ground {

namespace {

using bus::qos_spec;
using bus::QosPreset;

std::string req(const char* service) { return std::string(service) + "/request"; }
std::string rep(const char* service) { return std::string(service) + "/reply"; }

std::vector<GroundTopic> make_table() {
  const auto hk = TopicKind::Housekeeping;
  const auto sensor = TopicKind::Sensor;
  const auto cmd = TopicKind::Command;
  const auto rec = TopicKind::Record;
  return {
      {topics::kHeartbeat, "sm::Heartbeat", "Housekeeping.idl", &sm_Heartbeat_desc, qos_spec(QosPreset::Telemetry), hk},
      {topics::kEvent, "sm::Event", "Housekeeping.idl", &sm_Event_desc, qos_spec(QosPreset::Telemetry), hk},
      {topics::kTelemetry, "sm::TelemetryPoint", "Housekeeping.idl", &sm_TelemetryPoint_desc, qos_spec(QosPreset::Telemetry), hk},
      {req(topics::kCommandService), "sm::Command", "Housekeeping.idl", &sm_Command_desc, bus::request_qos(), hk},
      {rep(topics::kCommandService), "sm::CommandAck", "Housekeeping.idl", &sm_CommandAck_desc, bus::reply_qos(), hk},
      {topics::kImage, "sm::Image", "Sensors.idl", &sm_Image_desc, qos_spec(QosPreset::BulkImage), sensor},
      {topics::kSegmentation, "sm::Segmentation", "Sensors.idl", &sm_Segmentation_desc, qos_spec(QosPreset::BulkImage), sensor},
      {topics::kLidar, "sm::Lidar", "Sensors.idl", &sm_Lidar_desc, qos_spec(QosPreset::State), sensor},
      {topics::kFrameNotice, "sm::FrameNotice", "Sensors.idl", &sm_FrameNotice_desc, qos_spec(QosPreset::Telemetry), sensor},
      {topics::kPropulsion, "sm::PropulsionReport", "Sensors.idl", &sm_PropulsionReport_desc, qos_spec(QosPreset::Telemetry), sensor},
      {topics::kTargetEstimate, "sm::TargetEstimate", "Sensors.idl", &sm_TargetEstimate_desc, qos_spec(QosPreset::Sensor), sensor},
      {topics::kPoseTruth, "sm::PoseTruth", "Sensors.idl", &sm_PoseTruth_desc, qos_spec(QosPreset::State), TopicKind::Truth},
      {topics::kPoseChange, "sm::PoseChange", "Commands.idl", &sm_PoseChange_desc, qos_spec(QosPreset::Command), cmd},
      {topics::kAbsolutePose, "sm::AbsolutePose", "Commands.idl", &sm_AbsolutePose_desc, qos_spec(QosPreset::Command), cmd},
      {topics::kExposure, "sm::Exposure", "Commands.idl", &sm_Exposure_desc, qos_spec(QosPreset::Command), cmd},
      {topics::kDeltaVLedger, "sm::DeltaVLedger", "Commands.idl", &sm_DeltaVLedger_desc, qos_spec(QosPreset::State), cmd},
      {topics::kMotionStop, "sm::MotionStop", "Commands.idl", &sm_MotionStop_desc, qos_spec(QosPreset::State), cmd},
      {topics::kMotionApproval, "sm::MotionApproval", "Commands.idl", &sm_MotionApproval_desc, qos_spec(QosPreset::Record), cmd},
      {topics::kStepRecord, "sm::StepRecord", "Agent.idl", &sm_StepRecord_desc, qos_spec(QosPreset::Record), rec},
      {topics::kSkillRoute, "sm::SkillRoute", "Agent.idl", &sm_SkillRoute_desc, qos_spec(QosPreset::State), rec},
      {topics::kEpisodeStatus, "sm::EpisodeStatus", "Agent.idl", &sm_EpisodeStatus_desc, qos_spec(QosPreset::State), rec},
      {topics::kMutationRecord, "sm::MutationRecord", "Agent.idl", &sm_MutationRecord_desc, qos_spec(QosPreset::Record), rec},
      {topics::kEpisodeResult, "sm::EpisodeResult", "Agent.idl", &sm_EpisodeResult_desc, qos_spec(QosPreset::Result), rec},
      {req(topics::kToolService), "sm::ToolRequest", "Agent.idl", &sm_ToolRequest_desc, bus::request_qos(), rec},
      {rep(topics::kToolService), "sm::ToolReply", "Agent.idl", &sm_ToolReply_desc, bus::reply_qos(), rec},
      {req(topics::kRouteService), "sm::RouteRequest", "Agent.idl", &sm_RouteRequest_desc, bus::request_qos(), rec},
      {rep(topics::kRouteService), "sm::SkillRoute", "Agent.idl", &sm_SkillRoute_desc, bus::reply_qos(), rec},
      {req(topics::kMemoryService), "sm::MemoryRequest", "Agent.idl", &sm_MemoryRequest_desc, bus::request_qos(), rec},
      {rep(topics::kMemoryService), "sm::MemoryContext", "Agent.idl", &sm_MemoryContext_desc, bus::reply_qos(), rec},
  };
}

}  // namespace

const std::vector<GroundTopic>& ground_topics() {
  static const std::vector<GroundTopic> table = make_table();
  return table;
}

const GroundTopic* find_topic(const std::string& name) {
  const auto& t = ground_topics();
  auto it = std::find_if(t.begin(), t.end(), [&](const GroundTopic& g) { return g.name == name; });
  return it == t.end() ? nullptr : &*it;
}

bus::QosSpec ground_reader_qos(const GroundTopic& t) {
  bus::QosSpec q = t.qos;
  // frames are MiB each: a few seconds at 10 Hz; everything else is small
  q.depth = std::max(q.depth, t.kind == TopicKind::Sensor && t.qos.transient_local && t.qos.depth <= 2 ? 64 : 1024);
  q.keep_all = false;
  return q;
}

}  // namespace sm::ground
