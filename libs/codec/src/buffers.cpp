#include "spacemind/codec/buffers.hpp"

#include <malloc.h>

namespace sm::codec {

void keep_large_buffers_in_heap() {
  mallopt(M_MMAP_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TRIM_THRESHOLD, 256 * 1024 * 1024);
  mallopt(M_TOP_PAD, 64 * 1024 * 1024);
}

}  // namespace sm::codec
