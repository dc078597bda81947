#include "server/cli/process.h"

#include <malloc.h>

namespace glint::cli {

bool KeepFreedMemoryForReuse() {
  constexpr int kMmapThreshold = 256 << 20;  // blocks at least this big still get their own mapping
  constexpr int kTrimThreshold = 1 << 30;    // free heap kept mapped at the top
  // (Setting either also stops glibc's dynamic mmap threshold.)
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, kMmapThreshold) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, kTrimThreshold) == 1;
  return mmap_ok && trim_ok;
}

}  // namespace glint::cli
