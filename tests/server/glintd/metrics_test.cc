#include "server/glintd/metrics.h"

#include <gtest/gtest.h>

namespace glint::glintd {
namespace {

TEST(Metrics, PrometheusText) {
  Metrics m;
  m.photos_stored += 3;
  ++m.camera_errors;
  m.ObserveFitSeconds(0.03);
  m.ObserveFitSeconds(3.0);
  m.CountResponse(201);
  m.CountResponse(404);
  MetricsGauges g;
  g.sessions = 2;
  g.fit_queue_depth = 5;
  g.replay_pending = 7;
  g.replay_problems = 1;
  g.sessions_unopened = 4;
  const std::string text = m.Render(g);
  for (const std::string line :
       {"glintd_photos_stored_total 3\n", "glintd_camera_errors_total 1\n", "glintd_camera_frames_total 0\n",
        "glintd_fit_seconds_bucket{le=\"0.05\"} 1\n", "glintd_fit_seconds_bucket{le=\"5\"} 2\n",
        "glintd_fit_seconds_bucket{le=\"+Inf\"} 2\n", "glintd_fit_seconds_count 2\n", "glintd_fit_seconds_sum 3.03\n",
        "glintd_fit_queue_depth 5\n", "glintd_sessions 2\n", "glintd_replay_pending 7\n",
        "glintd_replay_problems 1\n", "glintd_sessions_unopened 4\n", "glintd_http_responses_total{code=\"4xx\"} 1\n",
        "# TYPE glintd_fit_seconds histogram\n"})
    EXPECT_NE(text.find(line), std::string::npos) << line << "\nin:\n" << text;
}

}  // namespace
}  // namespace glint::glintd
