#include "server/glintd/events.h"

#include <gtest/gtest.h>

#include <thread>

namespace glint::glintd {
namespace {

TEST(EventLog, DeliversInOrderAfterAnId) {
  EventLog log(3);
  EXPECT_EQ(log.Publish("a", proto::Json{{"k", 1}}), 1u);
  EXPECT_EQ(log.Publish("b", proto::Json{{"k", 2}}), 2u);
  auto all = log.WaitAfter(0, std::chrono::milliseconds(0));
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].type, "a");
  EXPECT_EQ(all[1].data, "{\"k\":2}");
  EXPECT_EQ(log.WaitAfter(1, std::chrono::milliseconds(0)).size(), 1u);
  EXPECT_TRUE(log.WaitAfter(2, std::chrono::milliseconds(10)).empty());
  for (int i = 0; i < 5; ++i) log.Publish("c", proto::Json::object());
  EXPECT_EQ(log.WaitAfter(0, std::chrono::milliseconds(0)).size(), 3u);  // capacity
  EXPECT_EQ(log.LastId(), 7u);
}

TEST(EventLog, IdsFromTheWallClockIncreaseAcrossRestarts) {
  EventLog before(10, EventLog::IdFromWallClock());
  const uint64_t last_before = before.Publish("a", proto::Json::object());
  before.Publish("b", proto::Json::object());
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EventLog after(10, EventLog::IdFromWallClock());  // the daemon restarted
  const uint64_t first_after = after.Publish("c", proto::Json::object());
  EXPECT_GT(first_after, last_before + 1);
  // A client resuming with the last id it saw before the restart gets the new event.
  const auto got = after.WaitAfter(last_before + 1, std::chrono::milliseconds(0));
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].type, "c");
}

TEST(EventLog, WakesWaitersAndCloses) {
  EventLog log;
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    log.Publish("late", proto::Json::object());
  });
  const auto got = log.WaitAfter(0, std::chrono::seconds(10));
  t.join();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].type, "late");
  std::thread c([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    log.Close();
  });
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(log.WaitAfter(1, std::chrono::seconds(30)).empty());
  c.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(20));
  EXPECT_TRUE(log.Closed());
}

TEST(EventLog, SseFormat) {
  EXPECT_EQ(FormatSse(Event{7, "photo_stored", "{\"n\":1}"}), "id: 7\nevent: photo_stored\ndata: {\"n\":1}\n\n");
}

}  // namespace
}  // namespace glint::glintd
