// Tests of core/util/parallel.h: ParallelFor covers [0, n) exactly once, in
// disjoint chunks, and rethrows a worker's exception.
#include "core/util/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>
#include <vector>

namespace glint {
namespace {

TEST(ParallelFor, CoversEveryIndexExactlyOnce) {
  EXPECT_GE(NumThreads(), 1);
  for (std::size_t n : {0, 1, 2, 7, 255, 256, 257, 1000, 100003}) {
    for (std::size_t min_chunk : {0, 1, 16, 256, 1000000}) {
      std::vector<std::atomic<int>> hits(n);
      std::mutex mutex;
      std::vector<std::pair<std::size_t, std::size_t>> chunks;
      ParallelFor(n, [&](std::size_t b, std::size_t e) {
        ASSERT_LE(b, e);
        ASSERT_LE(e, n);
        for (std::size_t i = b; i < e; ++i) ++hits[i];
        std::lock_guard<std::mutex> lock(mutex);
        chunks.emplace_back(b, e);
      }, min_chunk);
      for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(hits[i].load(), 1) << "n " << n << " index " << i;
      if (n == 0) {
        EXPECT_TRUE(chunks.empty());
      }
      // About kParallelChunksPerThread per thread, none (but the last) under min_chunk.
      EXPECT_LE(chunks.size(), static_cast<std::size_t>(NumThreads()) * kParallelChunksPerThread);
      for (const auto& [b, e] : chunks) {
        if (e < n) {
          EXPECT_GE(e - b, min_chunk) << "n " << n << " chunk " << b;
        }
      }
    }
  }
}

TEST(ParallelFor, AThreadHeldUpLeavesTheOtherChunksToTheRest) {
  // The first chunk to start waits until every other chunk is done: with the chunks
  // split among the threads up front, the rest of its thread's share would never run.
  if (NumThreads() < 2) GTEST_SKIP() << "one hardware thread: ParallelFor runs on the caller alone";
  const std::size_t n = 1000;
  std::atomic<int> started{0}, done{0};
  std::atomic<int> total{-1};
  std::atomic<bool> waited_out{false};
  std::mutex mutex;
  std::condition_variable cv;
  ParallelFor(n, [&](std::size_t b, std::size_t e) {
    if (started++ == 0) {
      // Chunks of about n / (threads * kParallelChunksPerThread): every chunk but this
      // one is n / its size - 1.
      const std::size_t per = static_cast<std::size_t>(NumThreads()) * kParallelChunksPerThread;
      EXPECT_LE(e - b, (n + per - 1) / per);
      std::unique_lock<std::mutex> lock(mutex);
      const int others = static_cast<int>((n + (e - b) - 1) / (e - b)) - 1;
      if (!cv.wait_for(lock, std::chrono::seconds(20), [&] { return done.load() >= others; })) waited_out = true;
      total = others + 1;
    } else {
      {
        std::lock_guard<std::mutex> lock(mutex);  // no wake-up lost between the check and the wait
        ++done;
      }
      cv.notify_all();
    }
  }, 1);
  EXPECT_FALSE(waited_out) << "the held-up thread's other chunks did not run elsewhere";
  EXPECT_EQ(done.load() + 1, total.load());
}

TEST(ParallelFor, SmallRangesRunOnTheCallingThread) {
  const auto caller = std::this_thread::get_id();
  bool same = false;
  ParallelFor(10, [&](std::size_t, std::size_t) { same = std::this_thread::get_id() == caller; }, 256);
  EXPECT_TRUE(same) << "10 items with min_chunk 256 need no worker thread";
}

TEST(ParallelFor, RethrowsAWorkersException) {
  for (std::size_t n : {5, 100000}) {
    EXPECT_THROW(ParallelFor(n, [&](std::size_t b, std::size_t e) {
      if (b <= n / 2 && n / 2 < e) throw std::runtime_error("boom");
    }, 1), std::runtime_error) << n;
  }
}

}  // namespace
}  // namespace glint
