#include "router.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <exception>
#include <fstream>
#include <future>
#include <optional>
#include <sstream>
#include <system_error>

#include "semnav/api/json_codec.h"
#include "semnav/mapio/ros_map.h"
#include "unicode_text.h"

namespace semnav::api::internal {
namespace {

namespace fs = std::filesystem;

constexpr std::uintmax_t kMaxStaticFileBytes = 32u * 1024u * 1024u;

// The file types of the web client; anything else under the web root (a database, a token
// file, configuration, sources) is never served, whatever --web-root points at.
bool ServableType(const fs::path& p) {
  static constexpr std::string_view kTypes[] = {".html", ".js",   ".mjs",   ".css",
                                                ".png",  ".svg",  ".ico",   ".jpg",
                                                ".jpeg", ".webp", ".woff2", ".wasm"};
  const std::string ext = p.extension().string();
  return std::find(std::begin(kTypes), std::end(kTypes), ext) != std::end(kTypes);
}

// True if a path segment is hidden (".git", ".env", ".token"): never served.
bool HasDotSegment(const fs::path& rel) {
  for (const auto& seg : rel) {
    const std::string s = seg.string();
    if (!s.empty() && s.front() == '.' && s != ".") return true;
  }
  return false;
}

std::string_view MimeType(const fs::path& p) {
  const std::string ext = p.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Percent-decodes a URL path; nullopt-like empty optional on a malformed escape.
std::optional<std::string> PercentDecode(std::string_view in) {
  std::string out;
  out.reserve(in.size());
  for (size_t i = 0; i < in.size(); ++i) {
    if (in[i] != '%') {
      out.push_back(in[i]);
      continue;
    }
    if (i + 2 >= in.size()) return std::nullopt;
    const int hi = HexValue(in[i + 1]), lo = HexValue(in[i + 2]);
    if (hi < 0 || lo < 0) return std::nullopt;
    out.push_back(static_cast<char>(hi * 16 + lo));
    i += 2;
  }
  return out;
}

// Value of `key` in a query string "a=1&b=2", or nullopt.
std::optional<std::string_view> QueryValue(std::string_view query, std::string_view key) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    std::string_view item = query.substr(0, amp);
    const size_t eq = item.find('=');
    if (item.substr(0, eq) == key) {
      return eq == std::string_view::npos ? std::string_view() : item.substr(eq + 1);
    }
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

// True if `s` is well-formed UTF-8 (no overlongs, no surrogates, <= U+10FFFF).
bool ValidUtf8(std::string_view s) {
  size_t i = 0;
  while (i < s.size()) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    int n = 0;
    unsigned cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      n = 1, cp = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2, cp = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3, cp = c & 0x07;
    } else {
      return false;
    }
    if (s.size() - i <= static_cast<size_t>(n)) return false;
    for (int k = 1; k <= n; ++k) {
      const unsigned char cc = static_cast<unsigned char>(s[i + k]);
      if ((cc & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (cc & 0x3F);
    }
    if ((n == 2 && (cp < 0x800 || (cp >= 0xD800 && cp <= 0xDFFF))) ||
        (n == 3 && (cp < 0x10000 || cp > 0x10FFFF)))
      return false;
    i += n + 1;
  }
  return true;
}

// The unknown-fields policy for query strings: a parameter the endpoint does not take is
// refused (400 invalid_argument), as unknown JSON fields are. Empty items ("a=1&&b=2") are
// ignored.
std::optional<std::string> UnknownQueryParameter(std::string_view query,
                                                 std::initializer_list<std::string_view> allowed) {
  while (!query.empty()) {
    const size_t amp = query.find('&');
    const std::string_view item = query.substr(0, amp);
    const std::string_view key = item.substr(0, item.find('='));
    if (!item.empty() && std::find(allowed.begin(), allowed.end(), key) == allowed.end())
      return std::string(key);
    if (amp == std::string_view::npos) break;
    query.remove_prefix(amp + 1);
  }
  return std::nullopt;
}

HttpResponse Json(int status, const nlohmann::json& body) {
  HttpResponse r;
  r.status = status;
  r.body = Dump(body);
  return r;
}

HttpResponse MethodNotAllowed(std::string_view allow) {
  HttpResponse r = ErrorResponse(405, "method_not_allowed",
                                 "method not allowed; allowed: " + std::string(allow));
  r.headers.emplace_back("Allow", std::string(allow));
  return r;
}

HttpResponse FromError(const Error& e) {
  return ErrorResponse(HttpStatusFor(e.code), ErrorCodeName(e.code), e.message);
}

// 400 for a query parameter an /api endpoint does not know; nullopt otherwise.
std::optional<HttpResponse> CheckApiQuery(std::string_view path, std::string_view query) {
  if (path != "/api" && !path.starts_with("/api/")) return std::nullopt;
  const auto unknown = path == "/api/v1/state" ? UnknownQueryParameter(query, {"scan"})
                       : path == "/api/v1/landmarks"
                           ? UnknownQueryParameter(query, {"kind", "label"})
                       : path == "/api/v1/stream" ? UnknownQueryParameter(query, {"ticket"})
                                                  : UnknownQueryParameter(query, {});
  if (!unknown) return std::nullopt;
  return ErrorResponse(400, "invalid_argument",
                       "unknown query parameter '" + *unknown + "' for " + std::string(path));
}

// GET /api/v1/stream without a WebSocket upgrade.
HttpResponse StreamWithoutUpgrade() {
  HttpResponse r = ErrorResponse(426, "upgrade_required",
                                 "this endpoint is a WebSocket; send an Upgrade request");
  r.headers.emplace_back("Upgrade", "websocket");
  return r;
}

}  // namespace

void RedactPaths(HealthInfo* health) {
  health->database.clear();
  health->database_state.last_error.clear();  // it names the database server
  // The robot's link names a bag's path (replay) or the ROS master's URI: the kind only.
  const std::string& link = health->robot.link;
  health->robot.link = link.substr(0, link.find(' '));
  health->robot.notes.clear();
}

int HttpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return 400;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kFailedPrecondition:
    case ErrorCode::kConflict:
      return 409;
    case ErrorCode::kUnavailable:
      return 503;
    default:
      return 500;
  }
}

HttpResponse ErrorResponse(int status, std::string_view code, std::string_view message) {
  return Json(status, ErrorJson(code, message));
}

Router::Router(Backend& backend, const ServerOptions& options, const std::atomic<bool>& stopping)
    : backend_(backend),
      options_(options),
      stopping_(stopping),
      tickets_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(options.ticket_ttl))) {
  if (!options_.web_root.empty()) {
    std::error_code ec;
    web_root_ = fs::weakly_canonical(fs::absolute(options_.web_root, ec), ec);
    if (ec) web_root_.clear();
  }
}

std::optional<HttpResponse> Router::Admit(const HttpRequest& req) {
  const std::string_view target(req.target);
  const size_t q = target.find('?');
  const std::string_view path = target.substr(0, q);
  const std::string_view query =
      q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
  const bool read = (req.method == "GET" || req.method == "HEAD") && !req.websocket_upgrade;
  // Without a token, being on the loopback is the only credential: a page of another site whose
  // name now resolves to 127.0.0.1 (DNS rebinding) would pass it, and its own Origin matches its
  // own Host. Its Host names that site, so only the loopback's names (and --allow-origin hosts)
  // are served, files and API alike.
  if (options_.api_token.empty() && !LoopbackOrAllowedHost(req.host, options_.allowed_origins)) {
    const std::string shown = req.host.size() > 100 ? req.host.substr(0, 100) + "..." : req.host;
    return ErrorResponse(421, "misdirected_request",
                         "Host '" + shown +
                             "' does not name this server: without a token it answers only "
                             "127.0.0.1, [::1] and localhost (or a --allow-origin host)");
  }
  // Browsers send Origin on cross-site requests; a page of another site must not drive the
  // robot through the user's browser, whatever the credentials. Reads stay readable: the
  // same-origin policy already keeps their answers from that page.
  if (!req.origin.empty() && !read &&
      !OriginAllowed(req.origin, req.host, options_.allowed_origins)) {
    return ErrorResponse(403, "forbidden_origin",
                         "requests from origin '" + req.origin +
                             "' are refused (allow it with --allow-origin)");
  }
  if (options_.api_token.empty()) return std::nullopt;
  if (!(path == "/api" || path.starts_with("/api/")) || path == "/api/v1/health")
    return std::nullopt;  // the web client's files and the liveness probe hold no data
  if (const auto token = BearerToken(req.authorization)) {
    if (ConstantTimeEquals(*token, options_.api_token)) return std::nullopt;
  } else if (req.websocket_upgrade) {
    const auto ticket = QueryValue(query, "ticket");
    if (ticket && tickets_.Redeem(*ticket, std::chrono::steady_clock::now())) return std::nullopt;
  } else if (read && options_.open_reads) {
    return std::nullopt;
  }
  HttpResponse r = ErrorResponse(
      401, "unauthorized",
      req.websocket_upgrade
          ? "the stream needs 'Authorization: Bearer <token>' or a valid ?ticket= from POST "
            "/api/v1/auth/ticket"
          : "this server needs 'Authorization: Bearer <token>' (the token semnav-server printed "
            "at its first start)");
  r.headers.emplace_back("WWW-Authenticate", "Bearer realm=\"semnav\"");
  return r;
}

Routed Router::Dispatch(const HttpRequest& req) {
  try {
    if (auto refused = Admit(req)) return std::move(*refused);
    const size_t q = req.target.find('?');
    const std::string_view target(req.target);
    const std::string_view path = target.substr(0, q);
    const std::string_view query =
        q == std::string_view::npos ? std::string_view() : target.substr(q + 1);
    if (auto bad = CheckApiQuery(path, query)) return std::move(*bad);
    return Route(req, path, query);
  } catch (const std::exception& e) {
    return ErrorResponse(500, "internal", std::string("unexpected failure: ") + e.what());
  }
}

Routed Router::Route(const HttpRequest& req, std::string_view path, std::string_view query) {
  const bool get = req.method == "GET" || req.method == "HEAD";
  if (path == "/api/v1/health") return get ? Health(req) : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/state") return get ? State(query) : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/map") return get ? Map() : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/map/export") return get ? MapExport() : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/map/grid.pgm" || path == "/api/v1/map/grid.yaml")
    return get ? GridFile(path.ends_with(".pgm")) : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/stream") return get ? StreamWithoutUpgrade() : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/cmd_vel") return PostJsonCommand(req, CmdVelFromJson);
  if (path == "/api/v1/estop") {
    if (req.method == "POST") return RunCommand(EngageEstop{}, R"({"engaged":true})");
    if (req.method == "DELETE") return RunCommand(ReleaseEstop{}, R"({"engaged":false})");
    return MethodNotAllowed("POST, DELETE");
  }
  if (path == "/api/v1/initial_pose") return PostJsonCommand(req, SetInitialPoseFromJson);
  if (path == "/api/v1/landmarks") return get ? Landmarks(query) : MethodNotAllowed("GET, HEAD");
  if (path.starts_with("/api/v1/landmarks/")) return LandmarkById(req, path.substr(18));
  if (path == "/api/v1/nav/costs") return get ? SocialCosts() : MethodNotAllowed("GET, HEAD");
  if (path == "/api/v1/labeling") return Labeling(req);
  if (path.starts_with("/api/v1/labeling/")) return LabelingById(req, path.substr(17));
  if (path.starts_with("/api/v1/sim/")) {
    // Simulation only: a real robot has no simulator (state "simulated": false).
    const auto state = backend_.Snapshot();
    if (state && !state->simulated) {
      return ErrorResponse(404, "not_found",
                           "there is no simulator: this server drives a real robot (backend '" +
                               state->robot.backend + "'), so " + std::string(path) +
                               " does not exist");
    }
  }
  if (path == "/api/v1/sim/user/point") return PostJsonCommand(req, SimUserPointFromJson);
  if (path == "/api/v1/sim/user/walk") return PostJsonCommand(req, SimUserWalkFromJson);
  if (path == "/api/v1/sim/user/hold_door") return PostJsonCommand(req, SimUserHoldDoorFromJson);
  if (path == "/api/v1/auth/ticket") {
    if (req.method != "POST") return MethodNotAllowed("POST");
    nlohmann::json j = {{"ticket", tickets_.Issue(std::chrono::steady_clock::now())},
                        {"expires_in", options_.ticket_ttl}};
    return Json(200, j);
  }
  if (path == "/api/v1/tasks") return Tasks(req);
  if (path.starts_with("/api/v1/tasks/")) return TaskById(req, path.substr(14));
  if (path == "/api" || path.starts_with("/api/")) {
    return ErrorResponse(404, "not_found", "no such endpoint: " + std::string(path));
  }
  return Static(req, path);
}

template <class Parse>
Routed Router::PostJsonCommand(const HttpRequest& req, Parse parse) {
  if (req.method != "POST") return MethodNotAllowed("POST");
  auto json = ParseJsonBody(req.body);
  if (!json) return ErrorResponse(400, "invalid_json", json.error().message);
  auto cmd = parse(*json);
  if (!cmd) return FromError(cmd.error());
  return RunCommand(*cmd, R"({"ok":true})");
}

HttpResponse Router::SocialCosts() {
  auto layer = backend_.SocialCosts();
  if (!layer) return FromError(layer.error());
  nlohmann::json j = ToJson(layer->grid);
  j["max_cost"] = layer->max_cost;
  return Json(200, j);
}

HttpResponse Router::Health(const HttpRequest& req) {
  HealthInfo health = backend_.Health();
  // Health is open to anyone when the server needs a token (a liveness probe holds no data):
  // without the token it names no file (database, bag); with it, it does.
  if (!options_.api_token.empty()) {
    const auto token = BearerToken(req.authorization);
    if (!token || !ConstantTimeEquals(*token, options_.api_token)) RedactPaths(&health);
  }
  nlohmann::json j = ToJson(health);
  j["stream_subscribers"] = std::max<std::int64_t>(0, stream_stats_.subscribers.load());
  j["stream_state_frames_sent"] = stream_stats_.state_frames_sent.load();
  j["stream_state_frames_dropped"] = stream_stats_.state_frames_dropped.load();
  j["stream_events_sent"] = stream_stats_.events_sent.load();
  j["stream_slow_disconnects"] = stream_stats_.slow_disconnects.load();
  return Json(200, j);
}

HttpResponse Router::State(std::string_view query) {
  const auto snapshot = backend_.Snapshot();
  if (!snapshot) return ErrorResponse(503, "unavailable", "no state published yet");
  const auto scan = QueryValue(query, "scan");
  if (scan && *scan != "1" && *scan != "true" && *scan != "0" && *scan != "false")
    return ErrorResponse(400, "invalid_argument", "scan must be 1, true, 0 or false");
  const bool include_scan = scan && (*scan == "1" || *scan == "true");
  return Json(200, ToJson(*snapshot, include_scan));
}

HttpResponse Router::Map() {
  const auto grid = backend_.Map();
  if (!grid) return ErrorResponse(503, "unavailable", "no metric map: the robot provides none; start the server with --map FILE.yaml");
  std::shared_ptr<const std::string> body;
  {
    std::lock_guard lock(cache_mutex_);
    if (map_body_ && map_key_.lock() == grid) body = map_body_;
  }
  if (!body) {
    body = std::make_shared<const std::string>(Dump(ToJson(*grid)));
    std::lock_guard lock(cache_mutex_);
    map_key_ = grid;
    map_body_ = body;
  }
  HttpResponse r;
  r.body = *body;
  return r;
}

HttpResponse Router::MapExport() {
  const auto map = backend_.SemanticMap();
  if (!map) return ErrorResponse(503, "unavailable", "no semantic map yet");
  HttpResponse r;
  r.content_type = "application/geo+json";
  r.body = Dump(ToGeoJson(*map, backend_.Health().world));
  r.headers.emplace_back("Content-Disposition", "attachment; filename=\"semantic_map.geojson\"");
  return r;
}

HttpResponse Router::GridFile(bool pgm) {
  const auto grid = backend_.Map();
  if (!grid) return ErrorResponse(503, "unavailable", "no metric map: the robot provides none; start the server with --map FILE.yaml");
  HttpResponse r;
  if (pgm) {
    auto bytes = mapio::EncodePgm(*grid);
    if (!bytes) return FromError(bytes.error());
    r.content_type = "image/x-portable-graymap";
    r.body = std::move(*bytes);
  } else {
    r.content_type = "application/yaml";
    r.body = mapio::EncodeYaml(*grid, "grid.pgm");
  }
  r.headers.emplace_back("Content-Disposition", std::string("attachment; filename=\"grid.") +
                                                    (pgm ? "pgm" : "yaml") + "\"");
  return r;
}

std::shared_ptr<const std::string> Router::StateFrame(
    const std::shared_ptr<const StateSnapshot>& s) {
  if (!s) return nullptr;
  {
    std::lock_guard lock(cache_mutex_);
    if (frame_body_ && frame_key_.lock() == s) return frame_body_;
  }
  nlohmann::json j = ToJson(*s, /*include_scan=*/true);
  j["type"] = "state";
  auto body = std::make_shared<const std::string>(Dump(j));
  std::lock_guard lock(cache_mutex_);
  frame_key_ = s;
  frame_body_ = body;
  return body;
}

HttpResponse Router::Landmarks(std::string_view query) {
  const auto map = backend_.SemanticMap();
  if (!map) return ErrorResponse(503, "unavailable", "no semantic map yet");
  const auto kind = QueryValue(query, "kind");
  const auto label_raw = QueryValue(query, "label");
  std::optional<std::string> label;
  if (label_raw) {
    std::string plus_as_space(*label_raw);
    std::replace(plus_as_space.begin(), plus_as_space.end(), '+', ' ');
    label = PercentDecode(plus_as_space);
    if (!label || !ValidUtf8(*label))
      return ErrorResponse(400, "invalid_argument", "malformed label in the query (percent-encoded UTF-8)");
    label = ToNfc(*label);  // stored labels are NFC
    if (!label) return ErrorResponse(400, "invalid_argument", "label is not valid Unicode");
  }
  if (kind && *kind != "plane" && *kind != "line" && *kind != "point" && *kind != "door_sign" &&
      *kind != "object")
    return ErrorResponse(400, "invalid_argument",
                         "kind must be one of plane, line, point, door_sign, object (got '" +
                             std::string(*kind) + "')");
  nlohmann::json list = nlohmann::json::array();
  for (const auto& l : map->landmarks) {
    if (kind && *kind != slam::LandmarkKindName(l.kind)) continue;
    if (label && *label != l.label) continue;
    list.push_back(ToJson(l));
  }
  nlohmann::json trajectory = nlohmann::json::array();
  for (const auto& p : map->trajectory) trajectory.push_back(ToJson(p));
  return Json(200, {{"version", map->version},
                    {"keyframes", map->keyframes},
                    {"last_update_ms", map->last_update_ms},
                    {"landmarks", std::move(list)},
                    {"trajectory", std::move(trajectory)}});
}

Routed Router::LandmarkById(const HttpRequest& req, std::string_view rest) {
  const size_t slash = rest.find('/');
  const std::string_view id_text = rest.substr(0, slash);
  const std::string_view sub =
      slash == std::string_view::npos ? std::string_view() : rest.substr(slash + 1);
  int id = 0;
  const auto parsed = std::from_chars(id_text.data(), id_text.data() + id_text.size(), id);
  if (id_text.empty() || parsed.ec != std::errc() ||
      parsed.ptr != id_text.data() + id_text.size() ||
      (slash != std::string_view::npos && sub != "label")) {
    return ErrorResponse(404, "not_found", "no such endpoint: /api/v1/landmarks/" + std::string(rest));
  }
  if (sub == "label") {
    if (req.method != "DELETE") return MethodNotAllowed("DELETE");
    auto claim = std::make_shared<CommandClaim>();
    return Await(backend_.SetLandmarkLabel(id, std::nullopt, claim), claim, "{}");
  }
  if (req.method == "PATCH") {
    auto json = ParseJsonBody(req.body);
    if (!json) return ErrorResponse(400, "invalid_json", json.error().message);
    auto label = LabelFromJson(*json);
    if (!label) return FromError(label.error());
    auto claim = std::make_shared<CommandClaim>();
    return Await(backend_.SetLandmarkLabel(id, std::move(*label), claim), claim, "{}");
  }
  if (req.method != "GET" && req.method != "HEAD") return MethodNotAllowed("GET, HEAD, PATCH");
  const auto map = backend_.SemanticMap();
  if (map)
    for (const auto& l : map->landmarks)
      if (l.id == id) return Json(200, ToJson(l));
  return ErrorResponse(404, "not_found", "no landmark with id " + std::to_string(id));
}

Routed Router::Labeling(const HttpRequest& req) {
  if (req.method == "GET" || req.method == "HEAD") {
    const auto snapshot = backend_.Snapshot();
    if (!snapshot) return ErrorResponse(503, "unavailable", "no state published yet");
    nlohmann::json list = nlohmann::json::array();
    for (const auto& r : snapshot->labeling) list.push_back(ToJson(r));
    return Json(200, {{"sessions", std::move(list)}});
  }
  if (req.method != "POST") return MethodNotAllowed("GET, HEAD, POST");
  auto json = ParseJsonBody(req.body);
  if (!json) return ErrorResponse(400, "invalid_json", json.error().message);
  auto request = LabelingRequestFromJson(*json);
  if (!request) return FromError(request.error());
  return RunCommand(std::move(*request), "{}", 202);
}

Routed Router::LabelingById(const HttpRequest& req, std::string_view rest) {
  const size_t slash = rest.find('/');
  const std::string_view id_text = rest.substr(0, slash);
  const std::string_view action =
      slash == std::string_view::npos ? std::string_view() : rest.substr(slash + 1);
  std::uint64_t id = 0;
  const auto parsed = std::from_chars(id_text.data(), id_text.data() + id_text.size(), id);
  if (id_text.empty() || parsed.ec != std::errc() ||
      parsed.ptr != id_text.data() + id_text.size() ||
      (slash != std::string_view::npos && action != "confirm" && action != "cancel")) {
    return ErrorResponse(404, "not_found", "no such endpoint: /api/v1/labeling/" + std::string(rest));
  }
  if (action == "confirm") {
    if (req.method != "POST") return MethodNotAllowed("POST");
    auto json = ParseJsonBody(req.body);
    if (!json) return ErrorResponse(400, "invalid_json", json.error().message);
    auto confirm = ConfirmLabelingFromJson(id, *json);
    if (!confirm) return FromError(confirm.error());
    return RunCommand(std::move(*confirm), "{}");
  }
  if (action == "cancel") {
    if (req.method != "POST") return MethodNotAllowed("POST");
    return RunCommand(CancelLabeling{id}, "{}");
  }
  if (req.method != "GET" && req.method != "HEAD") return MethodNotAllowed("GET, HEAD");
  const auto snapshot = backend_.Snapshot();
  if (!snapshot) return ErrorResponse(503, "unavailable", "no state published yet");
  for (const auto& r : snapshot->labeling)
    if (r.id == id) return Json(200, ToJson(r));
  return ErrorResponse(404, "not_found", "no labeling session with id " + std::to_string(id));
}

Routed Router::Tasks(const HttpRequest& req) {
  if (req.method == "GET" || req.method == "HEAD") {
    const auto snapshot = backend_.Snapshot();
    if (!snapshot) return ErrorResponse(503, "unavailable", "no state published yet");
    nlohmann::json list = nlohmann::json::array();
    for (const auto& t : snapshot->tasks) list.push_back(ToJson(t));
    return Json(200, {{"tasks", std::move(list)}});
  }
  if (req.method != "POST") return MethodNotAllowed("GET, HEAD, POST");
  auto json = ParseJsonBody(req.body);
  if (!json) return ErrorResponse(400, "invalid_json", json.error().message);
  auto request = TaskRequestFromJson(*json);
  if (!request) return FromError(request.error());
  return RunCommand(StartTask{std::move(*request)}, "{}", 202);
}

Routed Router::TaskById(const HttpRequest& req, std::string_view rest) {
  const size_t slash = rest.find('/');
  const std::string_view id_text = rest.substr(0, slash);
  const std::string_view action =
      slash == std::string_view::npos ? std::string_view() : rest.substr(slash + 1);
  std::uint64_t id = 0;
  const auto parsed = std::from_chars(id_text.data(), id_text.data() + id_text.size(), id);
  if (id_text.empty() || parsed.ec != std::errc() ||
      parsed.ptr != id_text.data() + id_text.size() ||
      (slash != std::string_view::npos && action != "cancel" && action != "heartbeat")) {
    return ErrorResponse(404, "not_found", "no such endpoint: /api/v1/tasks/" + std::string(rest));
  }
  if (action == "cancel") {
    if (req.method != "POST") return MethodNotAllowed("POST");
    return RunCommand(CancelTask{id}, "{}");
  }
  if (action == "heartbeat") {
    if (req.method != "POST") return MethodNotAllowed("POST");
    return RunCommand(TaskHeartbeat{id}, "{}");
  }
  if (req.method != "GET" && req.method != "HEAD") return MethodNotAllowed("GET, HEAD");
  const auto snapshot = backend_.Snapshot();
  if (!snapshot) return ErrorResponse(503, "unavailable", "no state published yet");
  for (const auto& t : snapshot->tasks)
    if (t.id == id) return Json(200, ToJson(t));
  return ErrorResponse(404, "not_found", "no task with id " + std::to_string(id));
}

Routed Router::RunCommand(Command command, std::string ok_body, int ok_status) {
  auto claim = std::make_shared<CommandClaim>();
  return Await(backend_.Submit(std::move(command), claim), claim, std::move(ok_body), ok_status);
}

Routed Router::Await(std::future<Result<CommandReply>> future, std::shared_ptr<CommandClaim> claim,
                     std::string ok_body, int ok_status) {
  PendingCommand p;
  p.ok_status = ok_status;
  p.future = std::move(future);
  p.claim = std::move(claim);
  if (!p.future.valid()) {
    return ErrorResponse(503, "unavailable", "robot loop did not accept the command");
  }
  p.ok_body = std::move(ok_body);
  p.started = std::chrono::steady_clock::now();
  p.deadline = p.started + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(options_.command_timeout));
  return p;
}

std::optional<HttpResponse> Router::Poll(PendingCommand& p) {
  if (p.future.wait_for(std::chrono::seconds(0)) != std::future_status::ready) {
    const bool stopping = stopping_.load();
    const auto now = std::chrono::steady_clock::now();
    if (!stopping && now < p.deadline) return std::nullopt;
    // Told it failed, the client must be right: the command is canceled, never run later.
    if (!p.claim || p.claim->Cancel()) {
      return ErrorResponse(503, "unavailable",
                           stopping ? "server is shutting down; the command was not executed"
                                    : "robot loop did not answer in time; the command was not "
                                      "executed");
    }
    // Already taken: it is running now and its answer is due within the tick (or the write).
    // Waiting once more than the timeout; then its outcome is unknown.
    if (!stopping && now < p.deadline + (p.deadline - p.started)) return std::nullopt;
    return ErrorResponse(503, "unavailable",
                         "the command started but its answer did not come in time; it may "
                         "have taken effect (read the state)");
  }
  Result<CommandReply> reply;
  try {
    reply = p.future.get();
  } catch (const std::future_error&) {
    return ErrorResponse(503, "unavailable", "robot loop dropped the command");
  }
  if (!reply) return FromError(reply.error());
  HttpResponse r;
  r.status = p.ok_status;
  r.body = reply->task       ? Dump(ToJson(*reply->task))
           : reply->landmark ? Dump(ToJson(*reply->landmark))
           : reply->labeling ? Dump(ToJson(*reply->labeling))
                             : std::move(p.ok_body);
  return r;
}

HttpResponse Router::Handle(const HttpRequest& request) {
  Routed routed = Dispatch(request);
  if (auto* r = std::get_if<HttpResponse>(&routed)) return std::move(*r);
  auto& pending = std::get<PendingCommand>(routed);
  for (;;) {
    if (auto r = Poll(pending)) return std::move(*r);
    pending.future.wait_for(std::chrono::milliseconds(10));
  }
}

HttpResponse Router::Static(const HttpRequest& req, std::string_view raw_path) {
  if (web_root_.empty()) return ErrorResponse(404, "not_found", "not found");
  const auto decoded = PercentDecode(raw_path);
  if (!decoded || decoded->empty() || decoded->front() != '/' ||
      decoded->find('\0') != std::string::npos || decoded->find('\\') != std::string::npos) {
    return ErrorResponse(400, "bad_request", "malformed path");
  }
  fs::path rel;
  std::string_view rest(*decoded);
  while (!rest.empty()) {
    const size_t slash = rest.find('/');
    const std::string_view seg = rest.substr(0, slash);
    if (seg == "..") return ErrorResponse(400, "bad_request", "path traversal is not allowed");
    if (seg.starts_with('.') && seg != ".") return ErrorResponse(404, "not_found", "not found");
    if (!seg.empty() && seg != ".") rel /= std::string(seg);
    if (slash == std::string_view::npos) break;
    rest.remove_prefix(slash + 1);
  }
  if (rel.empty() || decoded->back() == '/') rel /= "index.html";

  std::error_code ec;
  const fs::path full = fs::weakly_canonical(web_root_ / rel, ec);
  if (ec) return ErrorResponse(404, "not_found", "not found");
  // Symlinks must not lead out of the web root either.
  const auto [root_end, full_rest] =
      std::mismatch(web_root_.begin(), web_root_.end(), full.begin(), full.end());
  if (root_end != web_root_.end()) return ErrorResponse(404, "not_found", "not found");
  // Only the viewer's file types, and no hidden file even behind a symlink.
  fs::path inside;
  for (auto it = full_rest; it != full.end(); ++it) inside /= *it;
  if (!ServableType(full) || HasDotSegment(inside))
    return ErrorResponse(404, "not_found", "not found");
  if (!fs::is_regular_file(full, ec)) return ErrorResponse(404, "not_found", "not found");
  if (req.method != "GET" && req.method != "HEAD") return MethodNotAllowed("GET, HEAD");
  const auto size = fs::file_size(full, ec);
  if (ec || size > kMaxStaticFileBytes)
    return ErrorResponse(500, "internal", "file cannot be served");

  std::ifstream in(full, std::ios::binary);
  if (!in) return ErrorResponse(500, "io_error", "cannot read file");
  std::ostringstream ss;
  ss << in.rdbuf();
  HttpResponse r;
  r.content_type = std::string(MimeType(full));
  r.body = std::move(ss).str();
  return r;
}

}  // namespace semnav::api::internal
