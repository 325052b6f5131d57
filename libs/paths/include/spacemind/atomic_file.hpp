// Writing a file so that a reader (or a crash) never sees it half-written: temp file in the same
// folder, every byte written, fsync, rename over the target. The project's one way to write
// summaries, frames and images.
#pragma once

#include <string>
#include <string_view>

namespace sm::files {

// Creates the parent folder when missing. False and *error (what failed, with errno's text) when
// anything fails; the target is then untouched and no temp file is left behind.
bool write_atomic(const std::string& path, std::string_view bytes, std::string* error);

}  // namespace sm::files
