// Process-wide allocator tuning for the command and the benchmarks.
#include "pave/core.hpp"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace pave {

void retainFreedMemory() {
#if defined(__GLIBC__)
  // glibc returns blocks above 128 KiB–32 MiB straight to the kernel and trims the heap top on
  // free; the next grid of the same size then costs a page fault per 4 KiB (measured: a stitched
  // section 40 % slower). Keep freed memory for reuse instead; the process is short-lived.
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

} // namespace pave
