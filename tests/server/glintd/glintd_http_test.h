#pragma once
// The fixture glintd's HTTP tests share: a GlintdServer on 127.0.0.1 (an ephemeral
// port) over a demo scene file in a fresh data folder, a viewer and an operator
// token, and a client for it. Each test's SetUp calls SetUpDaemon and then sets what
// it needs beyond these defaults (more threads, limits, tokens, client timeouts).
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "server/glintd/server.h"
#include "tests/server/glintd/glintd_test_util.h"

namespace glint::glintd::testing {

template <typename Base = ::testing::Test>
class GlintdHttpTest : public Base {
 protected:
  // `tag`: the data folder's name part (the current test's name is appended);
  // `scene_json`: the demo scene.
  void SetUpDaemon(const std::string& tag, const std::string& scene_json) {
    std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    for (char& c : name)
      if (c == '/') c = '-';  // parameterised tests
    dir_ = std::make_unique<TempDir>(tag + "-" + name);
    WriteText(dir_->File("scene.json"), scene_json);
    options_.port = 0;
    options_.data_dir = dir_->File("data");
    options_.demo_scene_file = dir_->File("scene.json");
    options_.planner_candidates = 40;
    options_.http_threads = 4;
    options_.min_free_bytes = 0;
    options_.auth.tokens = {{kViewerToken, Role::kViewer, "observer"}, {kOperatorToken, Role::kOperator, "tablet"}};
  }
  void TearDown() override {
    server_.reset();
    dir_.reset();
  }
  void StartServer() {
    server_ = std::make_unique<GlintdServer>(options_, hooks_);
    port_ = server_->StartInBackground();
  }
  httplib::Client Client() {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(read_timeout_s_, 0);
    if (write_timeout_s_ > 0) c.set_write_timeout(write_timeout_s_, 0);
    return c;
  }

  std::unique_ptr<TempDir> dir_;
  GlintdOptions options_;
  ServerHooks hooks_;
  std::unique_ptr<GlintdServer> server_;
  int port_ = 0;
  int read_timeout_s_ = 120;  // the client's
  int write_timeout_s_ = 0;   // 0: httplib's default
};

}  // namespace glint::glintd::testing
