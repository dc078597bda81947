#pragma once
#include <cstddef>
#include <functional>

namespace glint {

// Number of worker threads ParallelFor uses (hardware concurrency, at least 1).
int NumThreads();

// Calls fn(begin, end) on disjoint chunks covering [0, n), on up to NumThreads()
// threads (the calling one among them). Returns when all chunks are done. Exceptions
// from fn are rethrown (the first; no chunk starts after it).
//
// The chunks (at least min_chunk items, the last one excepted; about
// kParallelChunksPerThread per thread) are handed out in turn to whichever thread is
// free, so a thread that shares its core with another process takes fewer of them:
// fn may run several times on one thread, in no particular order.
constexpr std::size_t kParallelChunksPerThread = 8;
void ParallelFor(std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn,
                 std::size_t min_chunk = 256);

}  // namespace glint
