#pragma once
/// \file
/// The heap's thresholds, and giving its free pages back to the system.
#include <cstdlib> // first: it defines __GLIBC__
#include <cstring>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mw {

/// Fixes glibc's mmap threshold at 1 MiB and its trim threshold at 2 MiB, unless the user set
/// either (MALLOC_MMAP_THRESHOLD_, MALLOC_TRIM_THRESHOLD_ or a glibc.malloc tunable). Called once,
/// first thing in main(). Left dynamic, glibc raises both after the first large block is freed
/// (the mmap threshold to that block's size, up to 32 MiB, and the trim threshold to twice it),
/// so from then on the rebuild's large temporaries come from the heap and their freed pages stay
/// resident between rebuilds, under the next peak (docs/performance.md §5, "The heap").
/// Fixed, a block of 1 MiB or more is its own mapping, given back when it is freed.
inline void configure_heap() {
#if defined(__GLIBC__)
    const char* tunables = std::getenv("GLIBC_TUNABLES");
    if (std::getenv("MALLOC_MMAP_THRESHOLD_") != nullptr ||
        std::getenv("MALLOC_TRIM_THRESHOLD_") != nullptr ||
        (tunables != nullptr && std::strstr(tunables, "glibc.malloc.") != nullptr))
        return;
    mallopt(M_MMAP_THRESHOLD, 1 << 20);
    mallopt(M_TRIM_THRESHOLD, 2 << 20);
#endif
}

/// Gives the heap's free pages back to the system (glibc's malloc_trim; elsewhere nothing):
/// the free chunks inside the heap, which the trim threshold (configure_heap()) cannot reach
/// because live blocks lie above them.
inline void release_free_heap() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

} // namespace mw
