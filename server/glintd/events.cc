#include "server/glintd/events.h"

namespace glint::glintd {

std::string FormatSse(const Event& e) {
  return "id: " + std::to_string(e.id) + "\nevent: " + e.type + "\ndata: " + e.data + "\n\n";
}

uint64_t EventLog::Publish(const std::string& type, const proto::Json& data) {
  uint64_t id;
  {
    std::lock_guard<std::mutex> lock(mu_);
    id = next_id_++;
    events_.push_back(Event{id, type, proto::DumpJson(data)});  // never emits a newline
    while (events_.size() > capacity_) events_.pop_front();
  }
  cv_.notify_all();
  return id;
}

std::vector<Event> EventLog::WaitAfter(uint64_t after, std::chrono::milliseconds timeout) const {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return closed_ || (!events_.empty() && events_.back().id > after); });
  std::vector<Event> out;
  if (closed_) return out;
  for (const auto& e : events_)
    if (e.id > after) out.push_back(e);
  return out;
}

uint64_t EventLog::LastId() const {
  std::lock_guard<std::mutex> lock(mu_);
  return next_id_ - 1;
}

void EventLog::Close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool EventLog::Closed() const {
  std::lock_guard<std::mutex> lock(mu_);
  return closed_;
}

uint64_t EventLog::IdFromWallClock() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

}  // namespace glint::glintd
