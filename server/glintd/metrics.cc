#include "server/glintd/metrics.h"

#include <sstream>

namespace glint::glintd {

void Metrics::ObserveFitSeconds(double seconds) {
  std::lock_guard<std::mutex> lock(mu_);
  for (std::size_t i = 0; i < kFitBuckets.size(); ++i)
    if (seconds <= kFitBuckets[i]) ++fit_bucket_counts_[i];
  ++fit_count_;
  fit_sum_ += seconds;
}

void Metrics::CountResponse(int status) {
  const int cls = status / 100;
  if (cls >= 1 && cls <= 5) ++responses_[cls];
}

namespace {
void Counter(std::ostream& out, const char* name, const char* help, uint64_t v) {
  out << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n" << name << " " << v << "\n";
}
void Gauge(std::ostream& out, const char* name, const char* help, double v) {
  out << "# HELP " << name << " " << help << "\n# TYPE " << name << " gauge\n" << name << " " << v << "\n";
}
}  // namespace

std::string Metrics::Render(const MetricsGauges& g) const {
  std::ostringstream out;
  out.precision(9);
  Counter(out, "glintd_photos_stored_total", "Photos acknowledged after they were durably stored.", photos_stored);
  Counter(out, "glintd_photos_replayed_total", "Stored photos fed into a fit when a session was reopened.",
          photos_replayed);
  Counter(out, "glintd_photos_removed_total", "Photos marked bad and moved to removed/.", photos_removed);
  Counter(out, "glintd_photos_rejected_total", "Photo uploads or captures refused as bad input.", photos_rejected);
  Counter(out, "glintd_storage_full_total", "Photos refused because the disk was full.", storage_full);
  Counter(out, "glintd_camera_frames_total", "Frames delivered by the camera.", camera_frames);
  Counter(out, "glintd_camera_errors_total", "Failed camera captures.", camera_errors);
  Counter(out, "glintd_handler_exceptions_total", "Requests answered 500 after an exception in a handler.",
          handler_exceptions);
  {
    std::lock_guard<std::mutex> lock(mu_);
    out << "# HELP glintd_fit_seconds Time from a photo's fit job start to its published snapshot.\n"
        << "# TYPE glintd_fit_seconds histogram\n";
    for (std::size_t i = 0; i < kFitBuckets.size(); ++i)
      out << "glintd_fit_seconds_bucket{le=\"" << kFitBuckets[i] << "\"} " << fit_bucket_counts_[i] << "\n";
    out << "glintd_fit_seconds_bucket{le=\"+Inf\"} " << fit_count_ << "\n"
        << "glintd_fit_seconds_sum " << fit_sum_ << "\nglintd_fit_seconds_count " << fit_count_ << "\n";
  }
  out << "# HELP glintd_http_responses_total HTTP responses by status class.\n"
      << "# TYPE glintd_http_responses_total counter\n";
  for (int c = 1; c <= 5; ++c) out << "glintd_http_responses_total{code=\"" << c << "xx\"} " << responses_[c] << "\n";
  Gauge(out, "glintd_sessions", "Open sessions.", g.sessions);
  Gauge(out, "glintd_fit_queue_depth", "Fit jobs waiting, over every session.", g.fit_queue_depth);
  Gauge(out, "glintd_camera_queue_depth", "Camera jobs waiting.", g.camera_queue_depth);
  Gauge(out, "glintd_camera_connected", "1 when the camera is open.", g.camera_connected ? 1 : 0);
  Gauge(out, "glintd_data_free_bytes", "Free bytes on the data folder's disk.", static_cast<double>(g.data_free_bytes));
  Gauge(out, "glintd_replay_pending", "Stored photos not yet replayed into the fit after a restart.", g.replay_pending);
  Gauge(out, "glintd_replay_problems", "Stored photos a replay could not read or fit (kept on disk).",
        g.replay_problems);
  Gauge(out, "glintd_sessions_unopened", "Stored sessions that could not be opened at start.", g.sessions_unopened);
  return out.str();
}

}  // namespace glint::glintd
