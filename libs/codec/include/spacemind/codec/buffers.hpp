// Process-wide heap policy for programs that handle MiB-sized frames.
#pragma once

namespace sm::codec {

// Keeps freed MiB-sized buffers in the heap instead of returning them to the kernel: page faults on
// fresh buffers cost more than the work on them in a VM (see design/toolchain-notes.md). Call once
// at the start of a program that makes a frame buffer per capture.
void keep_large_buffers_in_heap();

}  // namespace sm::codec
