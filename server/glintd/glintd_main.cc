// glintd: the capture daemon. Parses its configuration, serves until SIGINT/SIGTERM.
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "core/util/error.h"
#include "server/glintd/options.h"
#include "server/glintd/server.h"

namespace {
glint::glintd::GlintdServer* g_server = nullptr;
void OnSignal(int) {
  // httplib's stop() only flips flags and shuts the listening socket: safe enough here.
  if (g_server) g_server->Stop();
}
}  // namespace

int main(int argc, char** argv) {
  using namespace glint::glintd;
  std::vector<std::string> args(argv + 1, argv + argc);
  GlintdOptions options;
  try {
    bool help = false;
    options = ParseGlintdArgs(args, std::getenv("GLINTD_TOKENS"), &help);
    if (help) {
      std::cout << GlintdUsage();
      return 0;
    }
  } catch (const glint::InputError& e) {
    std::cerr << "glintd: error: " << e.what() << "\n\n" << GlintdUsage();
    return 2;
  }
  std::signal(SIGPIPE, SIG_IGN);
  try {
    GlintdServer server(options);
    const int port = server.Start();
    if (options.auth.tokens.empty())
      std::cerr << "glintd: no tokens configured: the daemon is read-only (set --tokens or GLINTD_TOKENS)\n";
    if (options.bind_address != "127.0.0.1" && options.bind_address != "localhost" && options.bind_address != "::1")
      std::cerr << "glintd: listening on " << options.bind_address << ": reachable from the network\n";
    std::cout << "glintd: listening on http://" << options.bind_address << ":" << port << " (data in "
              << options.data_dir << ")" << std::endl;
    g_server = &server;
    std::signal(SIGINT, OnSignal);
    std::signal(SIGTERM, OnSignal);
    server.Run();
    g_server = nullptr;
    std::cout << "glintd: stopped" << std::endl;
    return 0;
  } catch (const glint::InputError& e) {
    std::cerr << "glintd: error: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "glintd: " << e.what() << "\n";
    return 1;
  }
}
