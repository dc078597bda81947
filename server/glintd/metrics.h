#pragma once
// Counters and gauges of the daemon in the Prometheus text format (GET /metrics).
#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>

namespace glint::glintd {

// Values read at scrape time from the parts that own them.
struct MetricsGauges {
  int sessions = 0;
  int fit_queue_depth = 0;     // photos and removals waiting in every session's fit
  int camera_queue_depth = 0;  // jobs waiting for the camera thread
  bool camera_connected = false;
  uint64_t data_free_bytes = 0;
  int replay_pending = 0;      // stored photos not yet replayed into their session's fit
  int replay_problems = 0;     // stored photos a replay could not read or fit (left for a person)
  int sessions_unopened = 0;   // stored sessions that could not be opened at start
};

class Metrics {
 public:
  std::atomic<uint64_t> photos_stored{0};     // acknowledged (durable) photos, uploads and captures
  std::atomic<uint64_t> photos_replayed{0};   // fed into a fit when a session was reopened
  std::atomic<uint64_t> photos_removed{0};
  std::atomic<uint64_t> photos_rejected{0};   // refused uploads (bad image, size, light)
  std::atomic<uint64_t> storage_full{0};      // refusals for a full disk
  std::atomic<uint64_t> camera_frames{0};     // frames the camera delivered
  std::atomic<uint64_t> camera_errors{0};     // failed captures
  std::atomic<uint64_t> handler_exceptions{0};  // 500s from an exception in a handler

  // Time from a photo's fit job start to its snapshot (LiveFit's last_photo_ms).
  void ObserveFitSeconds(double seconds);
  void CountResponse(int status);
  std::string Render(const MetricsGauges& gauges) const;

 private:
  static constexpr std::array<double, 10> kFitBuckets = {0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
  mutable std::mutex mu_;
  std::array<uint64_t, kFitBuckets.size()> fit_bucket_counts_{};
  uint64_t fit_count_ = 0;
  double fit_sum_ = 0;
  std::array<std::atomic<uint64_t>, 6> responses_{};  // by status class 1xx..5xx (index 1-5)
};

}  // namespace glint::glintd
