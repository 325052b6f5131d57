// The names of the IDL's enums as the ground shows them (console, listener): one spelling each.
// Values are the idlc enums' (sm_ComponentState, sm_Severity, sm_EpisodeState), taken as int so
// that no generated header crosses this one.
#pragma once

namespace sm::ground {

const char* component_state_name(int state);  // "ACTIVE", ...; "UNKNOWN" for a value the IDL lacks
const char* severity_name(int severity);      // "INFO", ...
const char* episode_state_name(int state);    // "RUNNING", ...

}  // namespace sm::ground
