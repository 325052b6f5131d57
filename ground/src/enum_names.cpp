#include "enum_names.hpp"

extern "C" {
#include <smtypes_c/Agent.h>
#include <smtypes_c/Housekeeping.h>
}

namespace sm::ground {

const char* component_state_name(int state) {
  switch (static_cast<sm_ComponentState>(state)) {
    case sm_STATE_UNCONFIGURED: return "UNCONFIGURED";
    case sm_STATE_CONFIGURED: return "CONFIGURED";
    case sm_STATE_ACTIVE: return "ACTIVE";
    case sm_STATE_INACTIVE: return "INACTIVE";
    case sm_STATE_FINALIZED: return "FINALIZED";
  }
  return "UNKNOWN";
}

const char* severity_name(int severity) {
  switch (static_cast<sm_Severity>(severity)) {
    case sm_SEVERITY_DEBUG: return "DEBUG";
    case sm_SEVERITY_INFO: return "INFO";
    case sm_SEVERITY_WARNING: return "WARNING";
    case sm_SEVERITY_ERROR: return "ERROR";
    case sm_SEVERITY_FATAL: return "FATAL";
  }
  return "UNKNOWN";
}

const char* episode_state_name(int state) {
  switch (static_cast<sm_EpisodeState>(state)) {
    case sm_EPISODE_STARTING: return "STARTING";
    case sm_EPISODE_RUNNING: return "RUNNING";
    case sm_EPISODE_SUCCEEDED: return "SUCCEEDED";
    case sm_EPISODE_FAILED: return "FAILED";
    case sm_EPISODE_ABORTED: return "ABORTED";
  }
  return "UNKNOWN";
}

}  // namespace sm::ground
