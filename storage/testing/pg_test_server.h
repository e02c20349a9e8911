// A throw-away PostgreSQL server for tests: initdb in a temporary folder, pg_ctl on a free
// loopback port (its socket in that folder), as the `postgres` user when run as root
// (PostgreSQL refuses to run as root). Stopped and removed by Stop() or the destructor, and
// also when the test process dies any other way (SIGKILL, a crash, a CTest timeout): a watchdog
// process of its own session waits on a pipe the test process holds and stops the server when
// the pipe closes.
#pragma once

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>

#include "semnav/core/status.h"

namespace semnav::testing {

// The folder of PostgreSQL's server programs (initdb, pg_ctl): $SEMNAV_PG_BINDIR, else the
// newest /usr/lib/postgresql/*/bin holding both; nullopt if there is none.
std::optional<std::string> FindPostgresBinDir();

class PgTestServer {
 public:
  // kNotFound (the caller skips, with the message) when the server programs or, as root, the
  // `postgres` user are missing; kUnavailable when the server does not start (the message
  // holds the end of its log).
  static Result<std::unique_ptr<PgTestServer>> Start();
  ~PgTestServer();  // Stop()
  PgTestServer(const PgTestServer&) = delete;
  PgTestServer& operator=(const PgTestServer&) = delete;

  int port() const { return port_; }
  // Creates database `name` (letters, digits, '_') and returns its postgresql:// URL.
  Result<std::string> CreateDatabase(const std::string& name);
  // The URL of database `name` (superuser `postgres`, trust authentication on the loopback).
  std::string Url(const std::string& name) const;
  // pg_ctl stop -m fast, then the folder is removed. Idempotent.
  Status Stop();
  // pg_ctl stop / start on the same folder and port (a database restart).
  Status Restart();
  // The two halves of Restart, with time between them (the database away): pg_ctl stop -m fast
  // (the folder stays), and pg_ctl start on the same folder and port.
  Status Pause();
  Status Resume();

 private:
  PgTestServer() = default;
  Status RunAsServerUser(const std::string& command) const;
  Status StartServer();

  std::string bindir_;
  std::string dir_;
  int port_ = 0;
  bool as_root_ = false;
  bool running_ = false;
  int watchdog_fd_ = -1;  // write end of the watchdog's pipe
  pid_t watchdog_ = -1;
};

}  // namespace semnav::testing
