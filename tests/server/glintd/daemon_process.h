#pragma once
// A child process for glintd's subprocess tests: the glintd binary (GLINTD_BINARY,
// defined by the test target) or any other program, its stdout read through a pipe.
#include <gtest/gtest.h>

#include <csignal>
#include <regex>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

namespace glint::glintd::testing {

// A child process (glintd by default); its stdout is read until it says where it listens.
class Daemon {
 public:
  explicit Daemon(std::vector<std::string> args, std::vector<std::string> env = {}, std::string binary = GLINTD_BINARY) {
    int out[2];
    EXPECT_EQ(::pipe(out), 0);
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(out[1], 1);
      ::close(out[0]);
      ::close(out[1]);
      for (const auto& e : env) ::putenv(const_cast<char*>(e.c_str()));
      std::vector<char*> argv;
      argv.push_back(binary.data());
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(binary.c_str(), argv.data());
      ::_exit(127);
    }
    ::close(out[1]);
    fd_ = out[0];
  }
  ~Daemon() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      Wait();
    }
    if (fd_ >= 0) ::close(fd_);
  }
  // The port from "glintd: listening on http://127.0.0.1:PORT"; -1 if it exits first.
  int Port() {
    std::string text;
    char buf[256];
    const std::regex re("listening on http://127\\.0\\.0\\.1:([0-9]+)");
    std::smatch m;
    while (!std::regex_search(text, m, re)) {
      const ssize_t n = ::read(fd_, buf, sizeof buf);
      if (n <= 0) return -1;
      text.append(buf, n);
    }
    return std::stoi(m[1]);
  }
  // SIGTERM: the daemon stops gracefully; returns the exit status.
  int Term() {
    ::kill(pid_, SIGTERM);
    return Wait();
  }
  void Kill9() {
    ::kill(pid_, SIGKILL);
    Wait();
  }
  int Wait() {
    int status = 0;
    if (pid_ > 0) ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return status;
  }
  std::string ReadAll() {
    std::string text;
    char buf[4096];
    ssize_t n;
    while ((n = ::read(fd_, buf, sizeof buf)) > 0) text.append(buf, n);
    return text;
  }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
};

}  // namespace glint::glintd::testing
