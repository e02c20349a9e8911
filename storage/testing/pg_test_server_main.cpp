// semnav-pg-test-server: a throw-away PostgreSQL server (PgTestServer) for tests that are not
// C++ (the browser tests). It starts the server, creates the databases named on the command line
// and prints one line per database, "database NAME postgresql://...", then "ready". It stops the
// server and removes its folder when its standard input closes (the test that spawned it exited,
// however it exited) or on SIGTERM / SIGINT. Exit codes: 0 stopped cleanly, 77 PostgreSQL's
// server programs (or, as root, the postgres user) are missing (the test skips), 1 otherwise.
#include <poll.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "pg_test_server.h"

namespace {

constexpr int kSkip = 77;
volatile sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> names;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      std::cout << "usage: semnav-pg-test-server DBNAME...\n"
                   "Starts a throw-away PostgreSQL server on a free loopback port, creates the\n"
                   "databases, prints 'database NAME URL' per database and 'ready', and stops\n"
                   "when stdin closes or on SIGTERM/SIGINT (exit 77: PostgreSQL is missing).\n";
      return 0;
    }
    names.push_back(a);  // PgTestServer::CreateDatabase checks the name
  }
  if (names.empty()) names.push_back("semnav");
  struct sigaction sa {};
  sa.sa_handler = OnSignal;
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  signal(SIGPIPE, SIG_IGN);

  auto pg = semnav::testing::PgTestServer::Start();
  if (!pg) {
    std::cerr << "semnav-pg-test-server: " << pg.error().message << "\n";
    return pg.error().code == semnav::ErrorCode::kNotFound ? kSkip : 1;
  }
  for (const auto& n : names) {
    auto url = (*pg)->CreateDatabase(n);
    if (!url) {
      std::cerr << "semnav-pg-test-server: cannot create database " << n << ": "
                << url.error().message << "\n";
      return 1;  // the destructor stops the server
    }
    std::cout << "database " << n << " " << *url << "\n";
  }
  std::cout << "ready" << std::endl;

  // Until stdin reaches its end (or fails) or a stop signal arrives.
  char buf[256];
  while (!g_stop) {
    pollfd p{STDIN_FILENO, POLLIN, 0};
    const int r = ::poll(&p, 1, 200);
    if (r < 0 && errno != EINTR) break;
    if (r > 0) {
      const ssize_t n = ::read(STDIN_FILENO, buf, sizeof buf);
      if (n <= 0) break;
    }
  }
  if (auto s = (*pg)->Stop(); !s) {
    std::cerr << "semnav-pg-test-server: stopping: " << s.error().message << "\n";
    return 1;
  }
  std::cout << "stopped" << std::endl;
  return 0;
}
