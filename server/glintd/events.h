#pragma once
// A session's event log for its Server-Sent Events stream: photo_stored, photo_removed,
// fit_updated (with the fit's error), coverage_changed, camera_error, session_deleted.
// Events carry increasing ids, so a client that reconnects with Last-Event-ID gets
// what it missed (the last `capacity` events are kept).
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <vector>

#include "proto/strict_json.h"

namespace glint::glintd {

struct Event {
  uint64_t id = 0;
  std::string type;  // the SSE "event:" field
  std::string data;  // one line of JSON
};

// "id: 7\nevent: photo_stored\ndata: {...}\n\n"
std::string FormatSse(const Event& e);

class EventLog {
 public:
  // `first_id`: the first event's id. A session starts at the wall clock's microseconds,
  // so ids stay increasing across daemon restarts and a client resuming with an id
  // from before the restart gets every new event.
  explicit EventLog(std::size_t capacity = 1000, uint64_t first_id = 1) : capacity_(capacity), next_id_(first_id) {}
  static uint64_t IdFromWallClock();
  uint64_t Publish(const std::string& type, const proto::Json& data);
  // Events with id > after; waits up to `timeout` for the first one. Empty on timeout
  // or once closed.
  std::vector<Event> WaitAfter(uint64_t after, std::chrono::milliseconds timeout) const;
  uint64_t LastId() const;
  void Close();  // wakes every waiter; later waits return at once
  bool Closed() const;

 private:
  std::size_t capacity_;
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  std::deque<Event> events_;
  uint64_t next_id_ = 1;
  bool closed_ = false;
};

}  // namespace glint::glintd
