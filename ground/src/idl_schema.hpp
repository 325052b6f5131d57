// The OMG IDL schemas a recording embeds: for each type, one self-contained text (no #include) that
// Foxglove's omgidl parser and any other IDL reader can decode the type's CDR messages with.
#pragma once

#include <string>

namespace sm::ground {

// The IDL file (e.g. "Sensors.idl") flattened with Common.idl into one module; throws
// std::invalid_argument for a file that is not one of ours.
std::string idl_schema_text(const std::string& idl_file);

}  // namespace sm::ground
