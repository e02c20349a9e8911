// HTTP + WebSocket server for the semnav REST API (one port, Boost.Beast behind a pimpl).
// Endpoints and message shapes are documented in /openapi.yaml; the server only reads
// Backend snapshots and submits Backend commands, it never touches core objects.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "semnav/api/backend.h"
#include "semnav/core/status.h"

namespace semnav::api {

struct ServerOptions {
  std::string host = "127.0.0.1";      // numeric IPv4/IPv6 address or "localhost"
  std::uint16_t port = 8080;           // 0 = pick a free port
  std::string web_root;                // directory served at "/" (index.html); empty = none
  std::size_t body_limit = 64 * 1024;  // bytes, request body limit (413 above)
  double request_timeout = 30.0;       // s, per HTTP read/write (also WebSocket idle timeout)
  double stream_rate_hz = 10.0;        // Hz, WebSocket state push rate (wall clock)
  int threads = 2;                     // io threads
  double command_timeout = 2.0;        // s, wait for the robot loop to answer a command (503)

  Status Validate() const;
};

class HttpServer {
 public:
  // Binds (kUnavailable if the port is taken), starts the io threads and returns immediately.
  // `backend` must outlive the server.
  static Result<std::unique_ptr<HttpServer>> Start(Backend& backend, const ServerOptions& options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // The bound port.
  std::uint16_t port() const;
  // Stops accepting, closes sessions (WebSocket close frame "going away"), joins the io
  // threads. Returns in well under a second; idempotent; also called by the destructor.
  void Stop();

  struct Impl;

 private:
  explicit HttpServer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace semnav::api
