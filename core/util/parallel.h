#pragma once
#include <cstddef>
#include <functional>

namespace glint {

// Number of worker threads ParallelFor uses (hardware concurrency, at least 1).
int NumThreads();

// Calls fn(begin, end) on disjoint chunks covering [0, n), on up to NumThreads()
// threads. Returns when all chunks are done. Exceptions from fn are rethrown.
void ParallelFor(std::size_t n, const std::function<void(std::size_t, std::size_t)>& fn,
                 std::size_t min_chunk = 256);

}  // namespace glint
