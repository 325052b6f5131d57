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

// Appends one record (a whole .jsonl line, newline included) or nothing: when the disk is full or a
// write fails part-way, the file is cut back to its size before the call, so that no reader ever
// finds a torn last line. fsync with sync. False and *error (naming the file and errno's text) on
// failure. Writers may share the file (O_APPEND: records never interleave); the cut is made only
// when nobody appended after the partial record, so it never takes another writer's line.
bool append_whole(const std::string& path, std::string_view record, bool sync, std::string* error);

}  // namespace sm::files
