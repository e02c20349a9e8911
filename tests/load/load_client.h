// A small bounded load generator for a live semnav-server: WebSocket stream
// subscribers (well-behaved, slow and stalled readers) plus keep-alive REST connections, for a
// fixed wall-clock duration. Boost.Beast stays inside load_client.cpp.
//
// Well-behaved clients count every failure (non-2xx answer, socket error, timeout, a stream the
// server closed) as an error; slow and stalled subscribers are expected to be throttled (states
// replaced or the session closed by the server), which is reported, not counted as an error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "semnav/core/status.h"

namespace semnav::load {

struct LoadOptions {
  std::string host = "127.0.0.1";  // numeric address of the server
  std::uint16_t port = 0;          // the server's port (required)
  std::string stream_target = "/api/v1/stream";
  double duration = 60.0;  // s of wall time under load

  int subscribers = 50;           // WebSocket stream subscribers in total, of which:
  int slow_readers = 3;           //   read one message, then pause slow_read_pause
  int stalled_readers = 2;        //   never read after the handshake
  double slow_read_pause = 0.25;  // s between two reads of a slow reader (4 Hz vs the 10 Hz stream)
  // SO_RCVBUF of a slow reader's socket, bytes (0 = the OS default, autotuned up to megabytes):
  // a client that wants fresh states keeps its own receive queue short; the server bounds its
  // side (only ~16 KiB unsent per session), the client's receive window is the client's.
  int slow_receive_buffer = 16 * 1024;

  int rest_connections = 4;  // keep-alive REST connections, each cycling through rest_targets
  std::vector<std::string> rest_targets = {"/api/v1/state", "/api/v1/landmarks"};
  // Requests per second per connection; 0 = closed loop (the next request as soon as the answer
  // is in, the way wrk drives a server).
  double rest_rate = 0.0;

  double request_timeout = 5.0;  // s: a REST answer or handshake later than this is an error
  int io_threads = 1;  // client io threads (the client shares the machine with the server)

  Status Validate() const;
};

// Latency figures in seconds (nearest-rank percentiles; 0 when count == 0).
struct LatencySummary {
  std::size_t count = 0;
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};
LatencySummary Summarize(std::vector<double> samples);

struct EndpointReport {
  std::string target;
  std::uint64_t requests = 0;  // answered with a 2xx
  std::uint64_t errors = 0;    // non-2xx, socket errors, timeouts
  double rate = 0.0;           // 2xx answers per second of the run
  LatencySummary latency;      // request written to answer read, 2xx answers only
};

struct StreamReport {
  int subscribers = 0;              // of this class
  int connected = 0;                // handshakes that succeeded
  std::uint64_t states = 0;         // state messages received
  std::uint64_t events = 0;         // event messages received
  std::uint64_t min_states = 0;     // fewest states one subscriber of the class received
  int closed_by_server = 0;         // sessions the server ended before the run was over
  LatencySummary age;               // receive time minus the state's wall_time, s
  std::vector<std::string> closes;  // why the server closed sessions (first few)
};

struct LoadReport {
  double duration = 0.0;  // s actually run
  std::vector<EndpointReport> endpoints;
  StreamReport well_behaved, slow, stalled;
  std::uint64_t errors = 0;                // on well-behaved clients: REST + well-behaved stream
  std::vector<std::string> error_samples;  // the first few error texts
  double client_cpu_s = 0.0;               // CPU time of the load client process during the run
};

// Runs the load for options.duration and returns the figures (kInvalidArgument for bad options;
// connection failures are errors in the report, not a failed Result).
Result<LoadReport> RunLoad(const LoadOptions& options);

}  // namespace semnav::load
