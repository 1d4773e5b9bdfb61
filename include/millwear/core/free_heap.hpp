#pragma once
/// \file
/// Giving the heap's free pages back to the system.
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace mw {

/// Gives the heap's free pages back to the system (glibc's malloc_trim; elsewhere nothing).
/// The MPI library turns off glibc's mmap of large blocks and its heap trimming, so the freed
/// temporaries of a rebuild or a checkpoint stay resident otherwise, and a later peak (a
/// rebuild's widened contacts, a landing charge's growth) stacks on top of them
/// (docs/performance.md §5).
inline void release_free_heap() {
#if defined(__GLIBC__)
    malloc_trim(0);
#endif
}

} // namespace mw
