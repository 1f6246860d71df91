// Process-wide allocator tuning for the command and the benchmarks.
#include "pave/core.hpp"

#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <new>

#if defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace pave {
namespace {

// Set by retainFreedMemory: large blocks are then backed by transparent huge pages.
std::atomic<bool> gHugePages{false};

constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
constexpr std::size_t kMmapThreshold = std::size_t{32} << 20; // blocks glibc maps by themselves

#if defined(__GLIBC__) && defined(MADV_HUGEPAGE)
std::uintptr_t down(std::uintptr_t a, std::uintptr_t to) { return a & ~(to - 1); }

void advise(std::uintptr_t first, std::uintptr_t last) {
  if (last > first) (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

// Where glibc puts a block, and the advice for each place. A huge page is only given to a 2 MiB
// range that no 4 KiB page of it has been touched in, and malloc writes the next chunk's header
// just past each block it hands out: advising the block alone would leave the page its header
// falls in to small pages. So the memory glibc takes from the kernel is advised as it grows, before
// it is touched (what glibc's own glibc.malloc.hugetlb=1 does, which only the environment sets):
//  - the main heap (below the break), to its break, at any allocation after it has grown (sbrk(0)
//    reads glibc's cached value);
//  - a thread's arena, at a large block: the 64 MiB heap glibc aligns to 64 MiB on 64-bit systems,
//    once per thread and heap;
//  - a block mapped by itself (≥ M_MMAP_THRESHOLD): its own pages.
std::atomic<std::uintptr_t> gHeapAdvised{0};
constexpr std::uintptr_t kArenaHeap = std::uintptr_t{64} << 20;

void adviseHugePages(void* p, std::size_t n) {
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  const auto brk = reinterpret_cast<std::uintptr_t>(sbrk(0));
  if (a < brk) {
    std::uintptr_t done = gHeapAdvised.load(std::memory_order_relaxed);
    if (brk > done && gHeapAdvised.compare_exchange_strong(done, brk)) advise(down(done, kHugePage), brk);
    return;
  }
  if (n < kHugePage / 2) return;
  if (n >= kMmapThreshold) return advise(down(a, kHugePage), a + n);
  thread_local std::uintptr_t arena = 0;
  if (down(a, kArenaHeap) != arena) {
    arena = down(a, kArenaHeap);
    advise(arena, arena + kArenaHeap);
  }
}
#else
void adviseHugePages(void*, std::size_t) {}
#endif

} // namespace

void retainFreedMemory() {
#if defined(__GLIBC__)
  // glibc returns blocks above 128 KiB–32 MiB straight to the kernel and trims the heap top on
  // free; the next grid of the same size then costs a page fault per 4 KiB (measured: a stitched
  // section 40 % slower). Keep freed memory for reuse instead; the process is short-lived.
  mallopt(M_MMAP_THRESHOLD, static_cast<int>(kMmapThreshold));
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
  // First touches are the rest of the faults: on the project's virtual machine each 4 KiB fault
  // costs ~5 µs, and a cold `pavecloud stitch` of 8 frames spent a third of its time in them
  // (1.50 s; 0.89 s with glibc's own huge-page tunable, which only the environment can set).
#if defined(__GLIBC__) && defined(MADV_HUGEPAGE)
  gHeapAdvised.store(reinterpret_cast<std::uintptr_t>(sbrk(0)), std::memory_order_relaxed);
#endif
  gHugePages.store(true, std::memory_order_relaxed);
}

} // namespace pave

// The global allocation function, as the standard library's (malloc, the new-handler loop), but
// with the memory it comes from advised to huge pages once retainFreedMemory has been called.
// libstdc++'s array and nothrow forms call this one; its deallocation functions call free.
void* operator new(std::size_t n) {
  if (n == 0) n = 1;
  void* p;
  while ((p = std::malloc(n)) == nullptr) {
    const std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
  if (pave::gHugePages.load(std::memory_order_relaxed)) pave::adviseHugePages(p, n);
  return p;
}
