openapi: 3.0.3
info:
  title: semnav robot server API
  version: 0.1.0
  description: |
    REST + WebSocket API of semnav-server (api/ in the source tree). One TCP port serves the
    REST endpoints under /api/v1, the WebSocket stream at /api/v1/stream and, when the server
    has a web root, the browser viewer's static files at / (index.html) and /<file>.

    Conventions: SI units, radians, map frame (x forward, z up, angles counter-clockwise).
    Every response body is JSON (`Content-Type: application/json`) except static files.
    Non-finite numbers are encoded as null. HTTP/1.1 keep-alive is supported.

    Errors always have the shape `{"error": {"code": "<snake_case>", "message": "..."}}`.
    HTTP status by error code: invalid_argument / invalid_json / bad_request 400,
    not_found 404, method_not_allowed 405 (with an `Allow` header), payload_too_large 413
    (request body over the server's body limit, default 64 KiB, or a request over 2 x that
    + 80 KiB on the wire), misdirected_request 421 (a foreign Host without a token),
    request_header_fields_too_large 431 (request line + headers over 16 KiB),
    upgrade_required 426,
    failed_precondition / conflict 409, unavailable 503 (also: the robot loop did not answer a
    command within the command timeout, default 2 s), every other code (io_error, corrupt,
    internal, ...) 500. The server keeps serving after any error; 400 for an unparseable
    HTTP request (also a chunk-size line with extensions, or a trailer, over 32 KiB), 413 and
    431 close the connection.

    Input validation (hostile input). Request bodies must be JSON objects of the documented
    shape: numbers finite and within the documented ranges (`NaN` / `Infinity` literals are not
    JSON: 400 invalid_json), fields of their documented types (400 invalid_argument), required
    fields present. Unknown-fields policy: a body field an endpoint does not take is refused
    with 400 invalid_argument ("unknown field 'x'"), never ignored (every request schema has
    `additionalProperties: false`); likewise an /api query parameter an endpoint does not take
    is refused with 400 invalid_argument ("unknown query parameter 'x'"). Static files ignore
    query strings. Path ids that are not decimal integers in range are 404.

    Static files: GET/HEAD `/` serves index.html from the web root, `/<path>` the file at that
    path, only of the viewer's types (.html .js .mjs .css .png .svg .ico .jpg .jpeg .webp
    .woff2 .wasm) and never a hidden file (a path segment starting with `.`): anything else is
    404, so a database or token file under the web root is never served. A path with a `..`
    segment (also percent-encoded) is refused with 400; anything outside the web root or
    missing is 404. Every answer carries `X-Frame-Options: DENY`, a Content-Security-Policy
    (`default-src 'self'`, `frame-ancestors 'none'`, ...), `X-Content-Type-Options: nosniff`,
    `Referrer-Policy: no-referrer` and `Cache-Control: no-store`.

    Access control. A server bound to 127.0.0.1, ::1 or localhost needs no credentials
    (unless started with --require-token); it then answers only requests whose Host names the
    loopback (127.0.0.1, [::1], localhost, any port) or an --allow-origin host, else 421
    misdirected_request (DNS rebinding). Bound to any other address it requires its API
    token (`bearer` below; generated at the first start, stored with mode 0600 next to the
    database, printed once) on every /api request except GET /api/v1/health — with
    --open-reads, GET/HEAD requests need none — else 401 unauthorized (with
    `WWW-Authenticate: Bearer realm="semnav"`). The WebSocket accepts the header or a
    single-use ticket from POST /api/v1/auth/ticket as `?ticket=`. Independently of the token,
    a request with an `Origin` header that is neither the server's own (`http(s)://` + Host)
    nor on the --allow-origin list is refused with 403 forbidden_origin when it is a
    WebSocket upgrade or not a GET/HEAD (no cross-site request forgery, no cross-site
    WebSocket hijacking); no `Access-Control-Allow-Origin` header is ever sent. Over the
    connection limit (default 128, 64 per client address) a new connection may send one
    POST /api/v1/estop within 2 s; any other request is answered 503 too_many_connections, and
    the connection is closed. Limits: request line + headers 16 KiB (431) within 5 s of the
    connection (or of a keep-alive request's first byte), body 64 KiB (413), WebSocket client
    message 4 KiB, read/write and idle timeout 30 s; deadlines are fixed, not renewed by bytes
    that trickle in.
security:
  - {}
  - bearer: []
servers:
  - url: http://127.0.0.1:8080
paths:
  /api/v1/health:
    get:
      operationId: getHealth
      summary: Liveness and server information
      security: []
      responses:
        "200":
          description: The server is serving.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headHealth
      summary: "The headers of GET /api/v1/health, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "unavailable or too_many_connections, without a body."}
  /api/v1/state:
    get:
      operationId: getState
      summary: The latest robot-loop snapshot
      parameters:
        - {$ref: "#/components/parameters/StateScan"}
      responses:
        "200":
          description: The latest snapshot.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/State"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headState
      summary: "The headers of GET /api/v1/state, without a body"
      parameters:
        - {$ref: "#/components/parameters/StateScan"}
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/map:
    get:
      operationId: getMap
      summary: The metric occupancy grid used for planning
      responses:
        "200":
          description: The occupancy grid.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/OccupancyGrid"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headMap
      summary: "The headers of GET /api/v1/map, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/map/export:
    get:
      operationId: getMapExport
      summary: The semantic map as GeoJSON (landmarks, hulls, lines, points, labels, regions)
      description: |
        A GeoJSON FeatureCollection (RFC 7946 structure). Coordinates are map-frame metres
        `[x, y, z]` (lines `[x, y]`), not WGS84: a local frame by prior arrangement, stated in the
        top-level `semnav` member. One Feature per landmark (`id` "landmark/<id>"; geometry: a
        plane's closed hull as a Polygon, or null without a hull; a line as a LineString from ->
        to; a point or door sign as a Point), then one Feature per label shared by two or more
        landmarks (`id` "region/<label>", a GeometryCollection of the members' geometries).
      responses:
        "200":
          description: The semantic map.
          headers:
            Content-Disposition: {schema: {type: string}, description: attachment; filename="semantic_map.geojson"}
          content:
            application/geo+json:
              schema: {$ref: "#/components/schemas/SemanticMapGeoJson"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headMapExport
      summary: "The headers of GET /api/v1/map/export, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/map/grid.pgm:
    get:
      operationId: getMapGridPgm
      summary: The metric map as a ROS map_server image (8-bit binary PGM, P5)
      description: |
        Top image row = largest y. Pixels as map_saver writes them: 254 free (cell < 100 *
        free_thresh), 0 occupied (cell > 100 * occupied_thresh), 205 unknown or in between.
        Save it as `grid.pgm` next to `grid.yaml` (the YAML names it); load it with
        `semnav-server --map grid.yaml` or ROS map_server.
      responses:
        "200":
          description: The image.
          headers:
            Content-Disposition: {schema: {type: string}, description: attachment; filename="grid.pgm"}
          content:
            image/x-portable-graymap:
              schema: {type: string, format: binary}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headMapGridPgm
      summary: "The headers of GET /api/v1/map/grid.pgm, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/map/grid.yaml:
    get:
      operationId: getMapGridYaml
      summary: The ROS map_server YAML of the metric map
      description: |
        `image: grid.pgm`, `mode: trinary`, `resolution` (m/pixel), `origin: [x, y, 0.0]` (map-frame
        pose of the lower-left pixel), `negate: 0`, `occupied_thresh: 0.65`, `free_thresh: 0.196`.
      responses:
        "200":
          description: The YAML text.
          headers:
            Content-Disposition: {schema: {type: string}, description: attachment; filename="grid.yaml"}
          content:
            application/yaml:
              schema: {type: string}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headMapGridYaml
      summary: "The headers of GET /api/v1/map/grid.yaml, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/cmd_vel:
    post:
      operationId: sendCmdVel
      summary: Teleoperation velocity command
      description: |
        Submits a body-velocity command to the robot loop and waits until the loop has executed
        it. The loop clamps it to the velocity limits; a teleop command lapses after the deadman
        timeout (0.5 s), so clients resend it periodically (e.g. every 0.2 s).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/CmdVel"}
      responses:
        "200":
          description: Executed by the robot loop.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Ok"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/estop:
    post:
      operationId: engageEstop
      summary: Engage the (latched) emergency stop
      description: |
        Stops the robot and cancels the running task (reason `emergency stop`); velocity
        commands and new tasks are refused (409) until the stop is released. The request body,
        if any, is ignored.
      responses:
        "200":
          description: Engaged.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EstopState"}
              example: {engaged: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    delete:
      operationId: releaseEstop
      summary: Release the emergency stop
      responses:
        "200":
          description: Released.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EstopState"}
              example: {engaged: false}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/landmarks:
    get:
      operationId: listLandmarks
      summary: The semantic map (paper §3) — landmarks and the optimized trajectory
      description: |
        Plane landmarks (n = [a, b, c, d] with the convex hull of everything seen of them), wall
        lines from the laser, and point landmarks, in the map frame, as the graph SLAM currently
        estimates them; plus the optimized keyframe poses. Updated at keyframes (a `map_changed`
        stream event each time) and persisted in the database as it changes.
      parameters:
        - {$ref: "#/components/parameters/LandmarkKind"}
        - {$ref: "#/components/parameters/LandmarkLabel"}
      responses:
        "200":
          description: The semantic map.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/SemanticMap"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headListLandmarks
      summary: "The headers of GET /api/v1/landmarks, without a body"
      parameters:
        - {$ref: "#/components/parameters/LandmarkKind"}
        - {$ref: "#/components/parameters/LandmarkLabel"}
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "As GET (bad_request / invalid_argument), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/landmarks/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 0}}
    get:
      operationId: getLandmark
      summary: One landmark
      responses:
        "200":
          description: The landmark.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Landmark"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headLandmark
      summary: "The headers of GET /api/v1/landmarks/{id}, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "404": {description: "As GET (not_found), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "unavailable or too_many_connections, without a body."}
    patch:
      operationId: labelLandmark
      summary: Label a landmark (paper §4.3), or remove its label with `null`
      description: |
        Labels are free text ("Table", "Joe's Room"): normalized to Unicode NFC, trimmed of
        surrounding whitespace, then 1–128 bytes of UTF-8 without C0/C1 control, bidirectional
        control (U+202A-202E, U+2066-2069, U+200E, U+200F, U+061C) or zero-width (U+200B-200D,
        U+2060, U+FEFF) characters (400 naming the code point and its position). At most 16
        label writes wait for the disk; more are answered 503 at once. Several landmarks may share a label (a region,
        e.g. two walls labeled "Hallway"). The change is committed to the database (an fsynced
        SQLite transaction) before the 2xx answer and announced with a `landmark_labeled` stream
        event; a write that could not be stored answers 500 (`io_error`, `corrupt`) or 503
        (`unavailable`: the database stayed locked by another process for `--db-busy-timeout`),
        and then nothing changed. A 503 "did not answer in time; the command was not executed"
        was never written; only a 503 "the command started but its answer did not come in time"
        leaves the outcome open: read the landmark back. With `--map`, a robot whose laser scans
        do not agree with the building's map (health `map_agreement`) writes no label: 409
        (`failed_precondition`) naming why.
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/LabelRequest"}
      responses:
        "200":
          description: The landmark with its new label.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Landmark"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/StorageFailed"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/landmarks/{id}/label:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 0}}
    delete:
      operationId: removeLandmarkLabel
      summary: Remove a landmark's label (committed before the answer)
      responses:
        "200":
          description: The landmark, now unlabeled (label "").
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Landmark"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/StorageFailed"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/nav/costs:
    get:
      operationId: getSocialCosts
      summary: The planner's social costs around the tracked people (paper §6.1.2)
      description: |
        The cost layer the go_to planner adds to path length: a Gaussian personal-space (safety)
        cost around each tracked person (a cell takes the maximum over people) plus the
        disturbance cost between pairs of people near each other, growing as they face each
        other. On a grid like /api/v1/map at twice its cell size; `cells` 0..100 scale linearly
        to `max_cost` (cost per metre).
      responses:
        "200":
          description: The cost layer.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/CostLayer"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headSocialCosts
      summary: "The headers of GET /api/v1/nav/costs, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/labeling:
    get:
      operationId: listLabelingSessions
      summary: Labeling sessions, newest first
      responses:
        "200":
          description: The sessions.
          content:
            application/json:
              schema:
                type: object
                required: [sessions]
                properties:
                  sessions: {type: array, items: {$ref: "#/components/schemas/LabelingSession"}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headListLabelingSessions
      summary: "The headers of GET /api/v1/labeling, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
    post:
      operationId: startLabeling
      summary: Label what the user points at (paper §4.3, Fig. 3)
      description: |
        Starts a session that arms the pointing-gesture detector and waits (30 s) for the user to
        point: forearm away from the vertical, elbow and hand still for 1 s. The corrected
        head-hand ray (paper Table 2 statistics) is scored against every plane landmark's hull by
        Mahalanobis distance (D_thresh 2, ratio test). `kind: object` ("Label Object", paper §4.3):
        after the gesture the session is `locating` while the newest RGB-D frame is segmented
        (supporting table plane found and removed, Euclidean clusters above it), every cluster
        scored by the corrected D_mah of its nearest point (same threshold and ratio test), and
        the ORB features of the chosen cluster's image region extracted; the label then lands on
        a new `object` landmark (centroid, box, ORB model, stored in SQLite before `labeled`).
        The session then ends `labeled` (the label is on disk first; `landmark_id`), `no_target`
        (also: no table or nothing on it in view), or waits in `ambiguous` for
        `POST /api/v1/labeling/{id}/confirm`; without a gesture it ends `timed_out`. A new
        request supersedes a waiting one (`canceled`, reason `superseded`). Each step is a
        `labeling_update` stream event. 503 without semantic mapping (`--no-camera`); 409 while
        the robot's laser scans do not agree with the building's map (`--map`, health
        `map_agreement`): its label could not be written.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [label]
              additionalProperties: false
              properties:
                label: {type: string, maxLength: 1024, example: Table, description: "free text; trimmed, 1-128 bytes of UTF-8"}
                kind: {type: string, enum: [plane, object], default: plane, description: "plane: a planar surface of the map; object: an object standing on a table in view"}
      responses:
        "202":
          description: The session (state `waiting`).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/LabelingSession"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/labeling/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getLabelingSession
      summary: One labeling session
      responses:
        "200":
          description: The session.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/LabelingSession"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headLabelingSession
      summary: "The headers of GET /api/v1/labeling/{id}, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "404": {description: "As GET (not_found), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/labeling/{id}/confirm:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: confirmLabeling
      summary: Choose one of an ambiguous session's candidates
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              description: "exactly one of landmark_id (plane sessions) and candidate_id (any session; object sessions only take candidate_id, 400 otherwise)"
              additionalProperties: false
              properties:
                landmark_id: {type: integer, minimum: 0}
                candidate_id: {type: integer, minimum: 0, description: "a listed candidate's candidate_id"}
      responses:
        "200":
          description: The session (state `committing`, then `labeled`).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/LabelingSession"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/labeling/{id}/cancel:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: cancelLabeling
      summary: Cancel a waiting or ambiguous session
      responses:
        "200":
          description: The session (state `canceled`).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/LabelingSession"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/sim/user/point:
    post:
      operationId: simUserPoint
      summary: "Simulation: the user points at a map point"
      description: The simulated user raises the right arm at the target, with the user's own pointing error (drawn per user from the spread the paper reports, never the estimator's statistics). Simulation only, like every /api/v1/sim endpoint; on a real robot (server flag --robot ros or replay) it answers 404 not_found, there is no simulator.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [target]
              additionalProperties: false
              properties:
                target: {type: array, items: {type: number, minimum: -1000000, maximum: 1000000}, minItems: 3, maxItems: 3, description: "[x, y, z], m, map frame; finite, |v| <= 1e6"}
                duration: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 60, default: 4, description: s the arm is held}
      responses:
        "200":
          description: The user points.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Ok"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/initial_pose:
    post:
      operationId: setInitialPose
      summary: Place the robot at a pose in the map frame
      description: "The robot is at this pose now (as RViz's 2D Pose Estimate): its SLAM frame is placed anew in the map frame (the building's, server flag --map), so its pose, landmarks and goals follow. The scan agreement (health map_agreement) starts afresh; landmarks held while the scans disagreed are written once they agree. The request is the same for a real robot and the simulator (whose true pose it does not move)."
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [x, y, theta]
              additionalProperties: false
              properties:
                x: {type: number, minimum: -1000000, maximum: 1000000, description: "m, map frame; finite"}
                y: {type: number, minimum: -1000000, maximum: 1000000, description: "m, map frame; finite"}
                theta: {type: number, minimum: -1000, maximum: 1000, description: "rad, heading; finite"}
            example: {x: 1.5, y: -0.5, theta: 0}
      responses:
        "200":
          description: Placed.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Ok"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/sim/user/walk:
    post:
      operationId: simUserWalk
      summary: "Simulation: the user walks to a map position"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [to]
              additionalProperties: false
              properties:
                to: {type: array, items: {type: number, minimum: -1000000, maximum: 1000000}, minItems: 2, maxItems: 2, description: "[x, y], m, map frame; finite, |v| <= 1e6"}
      responses:
        "200":
          description: The user walks there.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Ok"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/sim/user/hold_door:
    post:
      operationId: simUserHoldDoor
      summary: "Simulation: the user holds a door open (and points through it)"
      description: "The simulated user holds the named door open where they stand (within 1.5 m of its opening), pointing at `point` for the first `point_duration` s: \"opens the door, points through it and holds it\" (paper Fig. 16, door passing). A spring door (door_211 in the office world) closes again when released. A walk or point request ends the hold. The doors and who holds them are in the state's `sim.doors` and `sim.people[].holding_door`."
      requestBody:
        required: true
        content:
          application/json:
            schema:
              type: object
              required: [door]
              additionalProperties: false
              properties:
                door: {type: string, minLength: 1, maxLength: 64, description: "a world door's name (SimDoor.name), e.g. door_211"}
                duration: {type: number, exclusiveMinimum: true, minimum: 0, maximum: 120, default: 10, description: s the door is held}
                point: {type: array, items: {type: number, minimum: -1000000, maximum: 1000000}, minItems: 3, maxItems: 3, description: "[x, y, z], m, map frame: pointed at while holding; finite, |v| <= 1e6"}
                point_duration: {type: number, minimum: 0, maximum: 120, default: 3, description: "s of pointing at the start of the hold (capped at duration)"}
      responses:
        "200":
          description: The user holds the door.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Ok"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/tasks:
    get:
      operationId: listTasks
      summary: List tasks (the running one first, then recent finished ones)
      responses:
        "200":
          description: Task records.
          content:
            application/json:
              schema:
                type: object
                required: [tasks]
                properties:
                  tasks:
                    type: array
                    items: {$ref: "#/components/schemas/Task"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headListTasks
      summary: "The headers of GET /api/v1/tasks, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
    post:
      operationId: startTask
      summary: Start a motion task
      description: |
        One motion task runs at a time: a new task preempts the running one, which ends
        `canceled` with reason `preempted`. The task starts at the robot loop's next tick; its
        state changes are `task_update` stream events. Known types: `follow` (follow a tracked
        person; `person_id` optional, default the tracked person nearest in front of the robot;
        context-aware by default, paper §6.2: a four-phase machine signal -> approach ->
        execution -> release on top of following with two behaviours, `labeling_stop` (the user
        stops at an unlabeled table: the robot samples poses in the p-space of user and landmark,
        Score(p) = 1 - Cost_vis(p) - Cost_obs(p), drives to the best one facing the group and
        holds it while the user labels) and `door_passing` (the user stops at a door known from a
        door sign and points through it: the robot drives to a goal on the other side that does
        not block the doorway and waits until the user has passed); `"context_aware": false`
        switches both off. Feedback strings `behavior` (none, labeling_stop, door_passing) and
        `phase` (following, signal, approach, execution, release), `scored_poses` (the sampled
        approach poses with score and validity), paths `approach_goal`, `approach_path`; every
        phase change is a `task_phase` stream event; losing the person in a phase ends it with
        reason `tracking lost` and the task aborts `target lost during <behavior> <phase>`)
        and `go_to` (navigation by name, paper §6.1: the goal from a labeled landmark, a landmark
        id or a pose; a human-aware path around the tracked people, tracked by DWA; feedback
        values `distance_remaining_m`, `eta_s`, `path_length_m`, `replans`, `blocked_s`, paths
        `static_path`, `dynamic_path`, `local_trajectory`, `goal`; it ends `succeeded` (reason
        `arrived`) or `aborted` with the reason, e.g. no path, blocked).
        A follow task needs a heartbeat by default (see TaskRequest.heartbeat and POST
        /api/v1/tasks/{id}/heartbeat); without one for 2 s it aborts `heartbeat lapsed`.
        Refused with 409 while the emergency stop is engaged; 404 when the label or landmark is
        unknown (the message lists the known labels).
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/TaskRequest"}
      responses:
        "202":
          description: Accepted; the task record (state `accepted`).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Task"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/tasks/{id}:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    get:
      operationId: getTask
      summary: One task (state, feedback, reason)
      responses:
        "200":
          description: The task record.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Task"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headTask
      summary: "The headers of GET /api/v1/tasks/{id}, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "404": {description: "As GET (not_found), without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "As GET (unavailable), without a body."}
  /api/v1/tasks/{id}/cancel:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: cancelTask
      summary: Cancel a task
      description: The request body, if any, is ignored. 409 if the task has already ended.
      responses:
        "200":
          description: Canceled; the task record (state `canceled`).
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Task"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/tasks/{id}/heartbeat:
    parameters:
      - {name: id, in: path, required: true, schema: {type: integer, minimum: 1}}
    post:
      operationId: taskHeartbeat
      summary: Renew a task's heartbeat
      description: |
        A task started with `heartbeat` (follow, by default) aborts with reason `heartbeat
        lapsed`, and the robot stops, when no renewal arrived for 2 s of robot time: the app that
        asked the robot to follow its user must keep saying so (the web client pings every 0.5 s
        while its stream is live). The request body, if any, is ignored; renewing a task without
        a heartbeat is accepted and changes nothing. 409 once the task has ended (the message says
        how, e.g. `aborted: heartbeat lapsed`).
      responses:
        "200":
          description: Renewed; the task record.
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Task"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "409": {$ref: "#/components/responses/Conflict"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/auth/ticket:
    post:
      operationId: createStreamTicket
      summary: A single-use WebSocket ticket
      description: |
        Browsers cannot send an Authorization header on a WebSocket, so the page asks for a
        ticket with its token and opens `/api/v1/stream?ticket=<ticket>`. A ticket works once,
        for `expires_in` seconds (default 30), and only for the stream. Without a token on the
        server this still answers 200 (the stream does not need the ticket then).
      responses:
        "200":
          description: The ticket.
          content:
            application/json:
              schema:
                type: object
                required: [ticket, expires_in]
                properties:
                  ticket: {type: string, description: 32 hex characters}
                  expires_in: {type: number, description: "s"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
  /api/v1/stream:
    get:
      operationId: openStream
      summary: WebSocket stream of state and events
      description: |
        WebSocket upgrade (RFC 6455, no extensions: permessage-deflate is off). After the
        handshake the server pushes text messages, each one JSON object:

        * `StateMessage` (`"type":"state"`) right after the handshake and then at the server's
          stream rate (default 10 Hz, wall clock): the GET /api/v1/state fields plus `scan`. A client that reads slower than the
          rate only gets the newest state (older unsent ones are dropped).
        * `EventMessage` (`"type":"event"`) for every event emitted after the upgrade request,
          in `seq` order; events are never dropped, but a client that falls more than 256
          events behind is disconnected (close code 1013, try again later).

        Messages from the client are read and ignored (at most 4 KiB each; larger ones close the
        connection). Pings are answered; the server pings an idle client and drops it after the
        request timeout (default 30 s) without an answer. On shutdown the server sends a close
        frame with code 1001 (going away). A plain GET without an upgrade gets 426; an upgrade
        request on any other path gets 404; another method 405 (Allow: GET, HEAD). With a token on
        the server the upgrade needs `Authorization: Bearer` or `?ticket=` (401 otherwise); a foreign Origin gets 403.
      parameters:
        - {name: ticket, in: query, required: false, schema: {type: string}, description: "single-use ticket from POST /api/v1/auth/ticket"}
      responses:
        "101":
          description: Switching protocols; then StateMessage and EventMessage frames.
          content:
            application/json:
              schema:
                oneOf:
                  - {$ref: "#/components/schemas/StateMessage"}
                  - {$ref: "#/components/schemas/EventMessage"}
                discriminator:
                  propertyName: type
                  mapping:
                    state: "#/components/schemas/StateMessage"
                    event: "#/components/schemas/EventMessage"
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "426":
          description: "upgrade_required: not a WebSocket upgrade request."
          headers:
            Upgrade:
              description: The protocol to upgrade to.
              schema: {type: string, enum: [websocket]}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Error"}
    head:
      operationId: headStream
      summary: "The headers of a plain GET /api/v1/stream (426), without a body"
      responses:
        "400": {description: "invalid_argument (an unknown query parameter), without a body."}
        "401": {description: "unauthorized (the server needs its API token), without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "426":
          description: "upgrade_required, without a body."
          headers:
            Upgrade:
              description: The protocol to upgrade to.
              schema: {type: string, enum: [websocket]}
        "503": {description: "unavailable or too_many_connections, without a body."}
  /:
    get:
      operationId: getViewer
      summary: The web viewer (index.html of the web root)
      responses:
        "200":
          description: index.html
          content:
            text/html: {schema: {type: string}}
        "404": {$ref: "#/components/responses/NotFound"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headViewer
      summary: "The headers of GET /, without a body"
      responses:
        "200": {description: "As GET, without a body."}
        "404": {description: "As GET (not_found), without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "unavailable or too_many_connections, without a body."}
  /{file}:
    get:
      operationId: getStaticFile
      summary: A static file of the web viewer
      parameters:
        - name: file
          in: path
          required: true
          description: Path below the web root (may contain `/`; `..` segments are refused).
          schema: {type: string}
      responses:
        "200":
          description: The file, with a Content-Type from its extension.
          content:
            "*/*": {schema: {type: string, format: binary}}
        "400": {$ref: "#/components/responses/BadRequest"}
        "404": {$ref: "#/components/responses/NotFound"}
        "405": {$ref: "#/components/responses/MethodNotAllowed"}
        "421": {$ref: "#/components/responses/MisdirectedRequest"}
        "431": {$ref: "#/components/responses/HeaderFieldsTooLarge"}
        "500": {$ref: "#/components/responses/InternalError"}
        "503": {$ref: "#/components/responses/Unavailable"}
    head:
      operationId: headStaticFile
      summary: "The headers of GET /{file}, without a body"
      parameters:
        - name: file
          in: path
          required: true
          description: Path below the web root (may contain `/`; `..` segments are refused).
          schema: {type: string}
      responses:
        "200": {description: "As GET, without a body."}
        "400": {description: "As GET (bad_request / invalid_argument), without a body."}
        "404": {description: "As GET (not_found), without a body."}
        "421": {description: "misdirected_request (a Host that is not the loopback, without a token), without a body."}
        "431": {description: "request_header_fields_too_large, without a body."}
        "405": {description: "method_not_allowed, without a body."}
        "500": {description: "As GET (internal), without a body."}
        "503": {description: "unavailable or too_many_connections, without a body."}
components:
  parameters:
    StateScan:
      name: scan
      in: query
      required: false
      description: "`1` or `true` includes the latest front laser scan as `scan`."
      schema: {type: string, enum: ["0", "1", "true", "false"]}
    LandmarkKind:
      name: kind
      in: query
      required: false
      description: only landmarks of this kind
      schema: {type: string, enum: [plane, line, point, door_sign, object]}
    LandmarkLabel:
      name: label
      in: query
      required: false
      description: "exact label match (percent-encoded, `+` for a space)"
      schema: {type: string}
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: The server's API token (required when it listens on a non-loopback address).
  responses:
    Unauthorized:
      description: "unauthorized: the server needs its API token (Authorization: Bearer <token>)."
      headers:
        WWW-Authenticate: {schema: {type: string}, description: 'Bearer realm="semnav"'}
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Forbidden:
      description: "forbidden_origin: a browser page of another origin may not command the robot."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    BadRequest:
      description: "Malformed input: invalid_json, invalid_argument or bad_request."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    NotFound:
      description: not_found
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    MethodNotAllowed:
      description: method_not_allowed; the `Allow` header lists the allowed methods.
      headers:
        Allow:
          schema: {type: string}
          description: e.g. "GET, HEAD", "POST" or "POST, DELETE"
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Conflict:
      description: failed_precondition (e.g. e-stop engaged) or conflict.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    MisdirectedRequest:
      description: "misdirected_request: without a token (a loopback server), a Host header that names neither the loopback (127.0.0.1, [::1], localhost, any port) nor an --allow-origin host is refused, files and WebSocket upgrades alike (DNS rebinding)."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    HeaderFieldsTooLarge:
      description: "request_header_fields_too_large: the request line and headers exceed 16 KiB; the connection is closed afterwards."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    PayloadTooLarge:
      description: payload_too_large; the connection is closed afterwards.
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    InternalError:
      description: "internal (an unexpected failure), io_error or corrupt (the database)."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    StorageFailed:
      description: io_error or corrupt - the database could not store the change (nothing changed).
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
    Unavailable:
      description: "unavailable (no snapshot/map yet, or the robot loop did not answer in time), or too_many_connections (the server's connection limit, answered on a new connection to any path)."
      content:
        application/json:
          schema: {$ref: "#/components/schemas/Error"}
  schemas:
    JsonNull:
      description: "JSON null (OpenAPI 3.0 has no null type: a nullable type whose only value is null)."
      type: object
      nullable: true
      enum: [null]
    SemanticMapGeoJson:
      type: object
      required: [type, semnav, features]
      properties:
        type: {type: string, enum: [FeatureCollection]}
        semnav:
          type: object
          properties:
            world: {type: string}
            frame: {type: string, enum: [map]}
            units: {type: string, enum: [m]}
            axes: {type: string}
            map_version: {type: integer}
        features:
          type: array
          items:
            type: object
            required: [type, id, geometry, properties]
            properties:
              type: {type: string, enum: [Feature]}
              id: {type: string, description: '"landmark/<id>" or "region/<label>"'}
              geometry:
                type: object
                nullable: true
                description: Point, LineString, Polygon (landmarks) or GeometryCollection (regions)
              properties:
                type: object
                properties:
                  feature_type: {type: string, enum: [landmark, region]}
                  landmark_id: {type: integer}
                  kind: {type: string, enum: [plane, line, point, door_sign, object]}
                  label: {type: string}
                  observations: {type: integer}
                  first_seen: {type: number}
                  last_seen: {type: number}
                  plane: {type: array, items: {type: number}, minItems: 4, maxItems: 4}
                  line: {type: object, properties: {alpha: {type: number}, range: {type: number}}}
                  text: {type: string}
                  landmark_ids: {type: array, items: {type: integer}}
    Error:
      type: object
      required: [error]
      properties:
        error:
          type: object
          required: [code, message]
          properties:
            code:
              type: string
              description: Stable snake_case name.
              enum: [bad_request, invalid_json, invalid_argument, not_found, method_not_allowed,
                     payload_too_large, upgrade_required, failed_precondition, conflict,
                     unavailable, io_error, corrupt, internal, unauthorized, forbidden_origin,
                     too_many_connections, misdirected_request, request_header_fields_too_large]
            message: {type: string, description: Human-readable.}
      example: {error: {code: failed_precondition, message: e-stop engaged}}
    Ok:
      type: object
      required: [ok]
      properties:
        ok: {type: boolean, enum: [true]}
    EstopState:
      type: object
      required: [engaged]
      properties:
        engaged: {type: boolean}
    Health:
      type: object
      description: >-
        Liveness and load figures. The loop_* fields summarize the robot loop's timing over a
        sliding window of wall time (the last 60 s, `loop_stats_window_s`): the period between
        tick starts (nominal: the simulator step over the realtime factor, 25 ms at 1x) and the
        work time of one tick, as nearest-rank percentiles; 0 until the loop has ticked twice.
        The stream_* counters cover all WebSocket sessions since the start.
      required: [status, version, uptime_s, sim_time, loop_rate_hz, realtime_factor,
                 loop_period_nominal_ms, loop_period_p50_ms, loop_period_p99_ms, loop_period_max_ms,
                 loop_work_p50_ms, loop_work_p99_ms, loop_work_max_ms, loop_stats_window_s,
                 loop_stats_ticks, loop_scheduling, loop_cpu_p50_ms, loop_cpu_p99_ms, loop_cpu_max_ms, loop_stages,
                 camera_delivery, camera_frames_rendered, camera_frames_dropped,
                 camera_render_p50_ms, camera_render_p99_ms, camera_render_max_ms,
                 camera_frame_age_p50_ms, camera_frame_age_p99_ms, stream_subscribers, stream_state_frames_sent,
                 stream_state_frames_dropped, stream_events_sent, stream_slow_disconnects, world,
                 database, database_state, robot, map_agreement]
      properties:
        status: {type: string, enum: [ok]}
        version: {type: string}
        uptime_s: {type: number, nullable: true, description: wall-clock s since the server started}
        sim_time: {type: number, nullable: true, description: "s, robot clock"}
        loop_rate_hz: {type: number, nullable: true, description: measured robot-loop ticks per wall second}
        realtime_factor: {type: number, nullable: true, description: measured sim seconds per wall second}
        loop_period_nominal_ms: {type: number, nullable: true, description: "ms, the paced tick period; 0 when unpaced (--realtime-factor 0)"}
        loop_period_p50_ms: {type: number, nullable: true, description: "ms, median period between tick starts in the window"}
        loop_period_p99_ms: {type: number, nullable: true, description: "ms, 99th percentile of the period"}
        loop_period_max_ms: {type: number, nullable: true, description: "ms, longest period in the window (a stall shows here)"}
        loop_work_p50_ms: {type: number, nullable: true, description: "ms, median work time of a tick"}
        loop_work_p99_ms: {type: number, nullable: true, description: "ms, 99th percentile of the work time"}
        loop_work_max_ms: {type: number, nullable: true, description: "ms, longest tick"}
        loop_stats_window_s: {type: number, nullable: true, description: "s of wall time the loop_* figures cover (at most 60)"}
        loop_stats_ticks: {type: integer, minimum: 0, description: periods in the window}
        loop_scheduling: {type: string, description: "the loop thread's scheduling: normal, \"fifo N\" (SCHED_FIFO priority N, server flag --loop-priority, paced only) or \"normal (SCHED_FIFO refused: reason)\""}
        loop_cpu_p50_ms: {type: number, nullable: true, description: "ms, median CPU time the loop thread used in a tick (work minus waiting for a core)"}
        loop_cpu_p99_ms: {type: number, nullable: true, description: "ms, 99th percentile of the CPU time of a tick"}
        loop_cpu_max_ms: {type: number, nullable: true, description: "ms, most CPU time of a tick"}
        loop_stages:
          type: array
          description: "wall time of each stage of a tick over the same window, in tick order: commands (API commands executed), perception (lasers, people tracking), camera_mapping (camera frames to the mapper), tasks (labeling, context, the task's planner), gate (camera aim, motion gate), robot_step (the robot steps: the simulator moves and senses and its camera exposure is handed to its driver, a replay advances its clock; the robot is handed what semnav knows), publish (the state snapshot)"
          items:
            type: object
            required: [name, p50_ms, p99_ms, max_ms]
            properties:
              name: {type: string}
              p50_ms: {type: number, nullable: true}
              p99_ms: {type: number, nullable: true}
              max_ms: {type: number, nullable: true}
        camera_delivery:
          type: string
          enum: ["off", inline, next_tick, when_ready, robot]
          description: "where RGB-D frames are rendered and how they reach the loop (server flag --camera-frames): robot on a real robot (its camera's newest frame each tick); inline in the loop's simulator step; next_tick on the camera-driver thread, the loop waiting for each frame at the tick after its exposure (deterministic: unpaced or --sim-mapping-lag); when_ready on the driver thread, the loop taking finished frames and never waiting; off without camera or semantic mapping"
        camera_frames_rendered: {type: integer, minimum: 0, description: frames the camera driver rendered since the start (0 unless next_tick / when_ready)}
        camera_frames_dropped: {type: integer, minimum: 0, description: "exposures replaced before the driver could render them, or frames the loop skipped (never queued)"}
        camera_render_p50_ms: {type: number, nullable: true, description: "ms, median wall time of one render on the driver thread"}
        camera_render_p99_ms: {type: number, nullable: true, description: "ms, 99th percentile render time"}
        camera_render_max_ms: {type: number, nullable: true, description: "ms, longest render"}
        camera_frame_age_p50_ms: {type: number, nullable: true, description: "ms of sim time, median age of a frame when the loop received it (its stamp is when it was taken)"}
        camera_frame_age_p99_ms: {type: number, nullable: true, description: "ms of sim time, 99th percentile frame age"}
        stream_subscribers: {type: integer, minimum: 0, description: open WebSocket stream sessions}
        stream_state_frames_sent: {type: integer, minimum: 0, description: state messages written to subscribers}
        stream_state_frames_dropped: {type: integer, minimum: 0, description: "state messages replaced by a newer one before a slow subscriber could take them (never buffered)"}
        stream_events_sent: {type: integer, minimum: 0, description: event messages written to subscribers}
        stream_slow_disconnects: {type: integer, minimum: 0, description: "sessions closed for falling more than 256 events behind (1013) or not answering within the request timeout"}
        world: {type: string, description: name of the loaded world}
        database: {type: string, description: "database path; \"\" without the API token when the server needs one (health then names no file: robot.link is its kind only, robot.notes empty)"}
        database_state: {$ref: "#/components/schemas/DatabaseHealth"}
        robot: {$ref: "#/components/schemas/RobotHealth"}
        map_agreement: {$ref: "#/components/schemas/MapAgreement"}
    DatabaseHealth:
      type: object
      description: "The link to the database. An SQLite file is always connected. A shared PostgreSQL database may be away: label and landmark writes are then queued durably in the server's outbox file (server flag --db-outbox; still answered 2xx) and replayed in order when it is back."
      required: [state, unavailable_since, queued_writes, dropped_writes, last_error]
      properties:
        state: {type: string, enum: [connected, unavailable], description: "unavailable from a write the database could not take until the outbox has drained"}
        unavailable_since: {type: string, nullable: true, description: "ISO-8601 UTC time the database became unavailable; null while connected"}
        queued_writes: {type: integer, minimum: 0, description: "acknowledged writes in the outbox, not yet in the database"}
        dropped_writes: {type: integer, minimum: 0, description: "queued writes the database refused when they were replayed (e.g. the landmark was removed meanwhile), since the start"}
        last_error: {type: string, description: "the last failure to reach the database or to replay a write; \"\" if none, and without the API token when the server needs one"}
    MapAgreement:
      type: object
      description: "Whether the robot's front laser scans, placed at its believed pose, agree with the building's occupancy map (server flag --map; the same file for every robot of a fleet): the fraction of beam end points within 0.15 m of an occupied map cell over the last 10 scans, agreeing from 80 %, disagreeing again below 60 %. While they do not agree, the robot may be misplaced (a wrong --initial-pose): its landmarks are held, not written to the database, and label requests are answered 409; POST /api/v1/initial_pose places it anew. Held landmarks are written once the scans agree."
      required: [state, fraction, reason, writes_held, landmarks_held]
      properties:
        state:
          type: string
          enum: ["off", unknown, agreeing, disagreeing]
          description: "off without --map (nothing checked, nothing held); unknown until 5 of the last 10 scans had 30 beam end points the map can judge"
        fraction: {type: number, nullable: true, minimum: 0, maximum: 1, description: "agreeing beam end points over those the map can judge, recent scans pooled"}
        reason: {type: string, description: "the figures behind the state, e.g. \"31% of 4120 beam end points within 0.15 m of an occupied map cell (agreeing from 80%, disagreeing below 60%)\""}
        writes_held: {type: boolean, description: "landmark and label writes to the database are held"}
        landmarks_held: {type: integer, minimum: 0, description: landmarks waiting to be written}
    RobotHealth:
      type: object
      description: "The robot behind the loop (server flag --robot): which backend, its link, and each sensor stream as the backend received it."
      required: [backend, link_up, link, commands_executed, pose_source, streams, notes, progress, clock_origin]
      properties:
        backend: {type: string, enum: [sim, ros, replay], description: "sim: the built-in simulator; ros: a live ROS 1 robot; replay: a recorded ROS 1 bag"}
        link_up: {type: boolean, description: "the robot's data can arrive (ros: the master answers)"}
        link: {type: string, description: "human-readable: simulator, the ROS master's URI and state, the bag's path"}
        commands_executed: {type: boolean, description: "false: velocity commands are computed and shown but reach no base (replay)"}
        pose_source: {type: string, enum: [odometry, fixed], description: "odometry, or fixed: no odometry, the robot pose stays at the origin of its own frame"}
        streams:
          type: array
          items:
            type: object
            required: [name, source, received, rate_hz, age_s]
            properties:
              name: {type: string, description: "front_scan, back_scan, odometry, rgbd, skeletons"}
              source: {type: string, description: "where it comes from: simulator, a topic"}
              received: {type: integer, minimum: 0, description: messages since the start}
              rate_hz: {type: number, nullable: true, description: "messages per second of the robot clock over the last 5 s"}
              age_s: {type: number, nullable: true, description: "s of robot clock since the newest message; null before the first"}
        notes:
          type: array
          items: {type: string}
          description: "what the operator should know, e.g. that a bag ended"
        progress: {type: number, nullable: true, description: "replay: fraction of the recording played (0..1); null otherwise"}
        clock_origin: {type: number, nullable: true, description: "replay: the bag's receipt time (ROS time, s since the Unix epoch; the time line of rosbag info and of labels recorded in the bag) at robot clock 0 of the current pass, to match robot-clock stamps with the bag's; null otherwise"}
    CmdVel:
      type: object
      additionalProperties: false
      required: [linear, angular]
      properties:
        linear: {type: number, minimum: -100, maximum: 100, description: "m/s, +x forward; finite, |linear| <= 100 (the robot loop then clamps to the base's limits)"}
        angular: {type: number, minimum: -100, maximum: 100, description: "rad/s, counter-clockwise; finite, |angular| <= 100 (clamped likewise)"}
      example: {linear: 0.3, angular: 0.0}
    Pose:
      type: object
      required: [x, y, theta]
      properties:
        x: {type: number, nullable: true, description: m}
        y: {type: number, nullable: true, description: m}
        theta: {type: number, nullable: true, description: rad}
    Twist:
      type: object
      required: [linear, angular]
      properties:
        linear: {type: number, nullable: true, description: m/s}
        angular: {type: number, nullable: true, description: rad/s}
    PersonView:
      type: object
      description: A person as the robot perceives it (tracker output).
      required: [track_id, x, y, heading, vx, vy]
      properties:
        track_id: {type: integer}
        x: {type: number, nullable: true, description: "m, map frame"}
        y: {type: number, nullable: true, description: "m, map frame"}
        heading: {type: number, nullable: true, description: "rad, map frame: direction of motion, held while the person stands"}
        vx: {type: number, nullable: true, description: m/s}
        vy: {type: number, nullable: true, description: m/s}
    SimPerson:
      type: object
      required: [id, name, is_user, x, y, theta, vx, vy]
      properties:
        id: {type: integer, description: world-file person index}
        name: {type: string}
        is_user: {type: boolean, description: the person the app drives}
        x: {type: number, nullable: true, description: m}
        y: {type: number, nullable: true, description: m}
        theta: {type: number, nullable: true, description: "rad, body facing"}
        vx: {type: number, nullable: true, description: m/s}
        vy: {type: number, nullable: true, description: m/s}
        holding_door: {type: string, nullable: true, description: "the door this person holds open (a SimDoor name), null if none"}
    SimDoor:
      type: object
      required: [name, angle, held, closed]
      properties:
        name: {type: string, description: "the world's door name, e.g. door_211"}
        angle: {type: number, nullable: true, description: "rad, leaf yaw in the map frame"}
        held: {type: boolean, description: a person holds it open}
        closed: {type: boolean, description: "the leaf is at its closed angle (a spring door closes unless held)"}
    SimTruth:
      type: object
      description: Simulator ground truth (viewer/evaluation only; nothing in core reads it).
      required: [robot_pose, people, doors, contacts]
      properties:
        robot_pose: {$ref: "#/components/schemas/Pose"}
        people:
          type: array
          items: {$ref: "#/components/schemas/SimPerson"}
        doors:
          type: array
          items: {$ref: "#/components/schemas/SimDoor"}
        contacts: {type: integer, minimum: 0, description: "contact events of the robot base with walls, furniture or people since the start"}
    Scan:
      type: object
      description: A planar laser scan; beam i points at angle_min + i * angle_increment (sensor frame).
      required: [stamp, mount, height, angle_min, angle_increment, range_min, range_max, ranges]
      properties:
        stamp: {type: number, nullable: true, description: "s, robot clock"}
        mount: {$ref: "#/components/schemas/Pose"}
        height: {type: number, nullable: true, description: "m, scan plane above the floor"}
        angle_min: {type: number, nullable: true, description: rad}
        angle_increment: {type: number, nullable: true, description: rad}
        range_min: {type: number, nullable: true, description: m}
        range_max: {type: number, nullable: true, description: m}
        ranges:
          type: array
          description: m, rounded to mm; null for a beam without a return.
          items: {type: number, nullable: true}
    CameraView:
      type: object
      description: "The RGB-D camera's pose on the pan mast and its field of view, in the robot base frame (x forward, y left)."
      required: [x, y, z, yaw, hfov, range_min, range_max, pan, aim_track]
      properties:
        x: {type: number, description: "m, optical centre, base frame"}
        y: {type: number, description: "m, optical centre, base frame"}
        z: {type: number, description: "m, optical centre above the floor"}
        yaw: {type: number, description: "rad, viewing direction relative to the robot heading (mast pan)"}
        hfov: {type: number, description: "rad, horizontal field of view"}
        range_min: {type: number, description: "m, nearest measured depth"}
        range_max: {type: number, description: "m, farthest measured depth"}
        pan:
          type: number
          description: "rad, the mast's pan angle relative to the robot heading (+ = left). While a labeling session waits for the pointing gesture the mast turns toward the user (at most 1.5 rad/s, within +-2.6 rad), otherwise back to 0."
        aim_track:
          type: integer
          nullable: true
          description: "Track id of the person the camera turns toward while a labeling session waits (the followed person, else the nearest tracked person within 4.5 m); null otherwise."
    State:
      type: object
      required: [sim_time, wall_time, tick, robot, command, estop, teleop_active, safety, people, camera, tasks, labeling, simulated]
      properties:
        sim_time: {type: number, nullable: true, description: "s, robot clock"}
        wall_time: {type: number, nullable: true, description: "s since the Unix epoch (server clock) when the robot loop published this state; a stream subscriber's receive time minus it is the state's age on arrival"}
        tick: {type: integer, minimum: 0, description: robot-loop tick counter}
        robot:
          type: object
          required: [pose, velocity, backend, commands_executed, pose_source]
          properties:
            pose: {$ref: "#/components/schemas/Pose"}
            velocity: {$ref: "#/components/schemas/Twist"}
            backend: {type: string, enum: [sim, ros, replay], description: "the robot behind the loop (server flag --robot)"}
            commands_executed: {type: boolean, description: "false: `command` is computed and shown but reaches no base (replay)"}
            pose_source: {type: string, enum: [odometry, fixed], description: "odometry, or fixed: no odometry (the pose stays at the origin of the robot's own frame)"}
        command: {$ref: "#/components/schemas/Twist"}
        estop:
          type: object
          required: [engaged]
          properties:
            engaged: {type: boolean}
        teleop_active: {type: boolean}
        safety: {$ref: "#/components/schemas/Safety"}
        people:
          type: array
          items: {$ref: "#/components/schemas/PersonView"}
        camera:
          oneOf: [{$ref: "#/components/schemas/CameraView"}, {$ref: "#/components/schemas/JsonNull"}]
          description: "Where the RGB-D camera looks (its field of view); null without a camera (--no-camera)."
        sim:
          oneOf: [{$ref: "#/components/schemas/SimTruth"}, {$ref: "#/components/schemas/JsonNull"}]
          description: "Simulator ground truth; only when the robot is simulated (absent on a real robot)."
        tasks:
          type: array
          description: the running task first, then the most recent finished ones (at most 16)
          items: {$ref: "#/components/schemas/Task"}
        labeling:
          type: array
          description: labeling sessions, newest first
          items: {$ref: "#/components/schemas/LabelingSession"}
        simulated: {type: boolean, description: "the robot is the built-in simulator (the /sim endpoints work)"}
        scan:
          oneOf: [{$ref: "#/components/schemas/Scan"}, {$ref: "#/components/schemas/JsonNull"}]
          description: "Only with ?scan=1; null if no scan was received yet."
    Safety:
      type: object
      description: |
        What the command gate (the last stage before the base; every command source passes it)
        did to this tick's command. In order: velocity and acceleration limits (1.2 m/s, -0.3 m/s,
        1.5 rad/s; 1 m/s^2, 3 rad/s^2); the latched e-stop; stale sensors: the newest front scan
        or odometry older than 0.3 s (robot clock) stops the robot; the collision check: the
        command is forward-simulated along its arc (held 0.05 s, then braked within the limits)
        against the newest front and back scans and the tracked people's bodies (0.3 m around
        each track: a 0.25 m body plus the tracker's error; a walking person also where they will
        be while the robot stops), and scaled down (v and w together) so the footprint grown by
        0.02 m can stop before a return; if it cannot move at all, the translation stops
        (`stopped`) and the rotation is kept. Rotating in place and moving away are never
        blocked. The robot drives again by itself once the cause is
        gone (the e-stop excepted: it needs DELETE /api/v1/estop).
      required: [stopped, reason, scale, clearance_m, laser_age_s, odometry_age_s]
      properties:
        stopped: {type: boolean, description: "the gate stopped the command's translation (its rotation in place is kept; an e-stop or stale sensors zero both)"}
        reason:
          type: string
          description: "why the gate changed the command, empty if it did not"
          enum: ["", emergency stop, stale laser, stale odometry, obstacle ahead]
        scale: {type: number, nullable: true, description: "collision-check factor applied to (v, w); 1 unchanged"}
        clearance_m: {type: number, nullable: true, description: "m, footprint rim to the nearest laser return (null: none)"}
        laser_age_s: {type: number, nullable: true, description: "s, age of the newest front scan (null: none yet)"}
        odometry_age_s: {type: number, nullable: true, description: "s, age of the newest odometry"}
    StateMessage:
      description: Stream message; the State fields plus type and scan (always present).
      allOf:
        - {$ref: "#/components/schemas/State"}
        - type: object
          required: [type, scan]
          properties:
            type: {type: string, enum: [state]}
            scan:
              oneOf: [{$ref: "#/components/schemas/Scan"}, {$ref: "#/components/schemas/JsonNull"}]
              description: "The latest front laser scan; null if no scan was received yet."
    EventMessage:
      type: object
      description: Stream message for one event.
      required: [type, seq, sim_time, event, message]
      properties:
        type: {type: string, enum: [event]}
        seq: {type: integer, minimum: 1, description: strictly increasing}
        sim_time: {type: number, nullable: true, description: s}
        event:
          type: string
          description: "stable snake_case name; task_update and task_phase (a context-aware following phase change) carry `task`, labeling_update `labeling`; events_missed stands for events the subscriber did not read before the 256-event history dropped them (its message gives the count and the seq range; its seq is the last of them)"
          enum: [server_started, estop_engaged, estop_released, teleop_timeout, safety_stop, task_update, task_phase, map_changed, landmark_labeled, labeling_update, map_agreement, robot_placed, events_missed]
        message: {type: string, description: human-readable}
        task:
          allOf: [{$ref: "#/components/schemas/TaskEvent"}]
          description: "present for task_update events and task_phase events (context-aware following phase changes: task.notice)"
        labeling:
          type: object
          description: present for labeling_update events
          required: [id, state, label, reason]
          properties:
            id: {type: integer, minimum: 1}
            state: {type: string, enum: [waiting, locating, committing, ambiguous, labeled, no_target, timed_out, canceled, failed]}
            label: {type: string}
            reason: {type: string}
    Landmark:
      type: object
      required: [id, kind, label, first_seen, last_seen, observations, covariance_diag]
      properties:
        id: {type: integer, minimum: 0}
        kind: {type: string, enum: [plane, line, point, door_sign, object]}
        label: {type: string, description: "empty until a user labels it; a door sign's starts as its text; an object is created with its label"}
        first_seen: {type: number, nullable: true, description: "s, robot clock"}
        last_seen: {type: number, nullable: true, description: "s, robot clock"}
        observations: {type: integer, minimum: 0}
        covariance_diag:
          type: array
          description: "marginal variances: plane [a,b,c,d], line [alpha, range], point / door_sign [x,y,z]; empty for objects (not in the SLAM graph)"
          items: {type: number, nullable: true}
        plane:
          type: array
          description: "plane only: [a, b, c, d], unit normal, a x + b y + c z + d = 0 (map frame)"
          minItems: 4
          maxItems: 4
          items: {type: number, nullable: true}
        hull:
          type: array
          description: "plane only: ordered convex hull vertices [x, y, z], m"
          items:
            type: array
            minItems: 3
            maxItems: 3
            items: {type: number, nullable: true}
        line:
          type: object
          description: "line only: wall segment in the floor plane"
          required: [from, to, alpha, range]
          properties:
            from: {type: array, minItems: 2, maxItems: 2, items: {type: number, nullable: true}}
            to: {type: array, minItems: 2, maxItems: 2, items: {type: number, nullable: true}}
            alpha: {type: number, nullable: true, description: "rad, normal direction"}
            range: {type: number, nullable: true, description: "m, distance from the origin"}
        point:
          type: array
          description: "point, door_sign and object: [x, y, z], m (a door sign's plate centre, its floor projection marks the door; an object's centroid of its visible surface)"
          minItems: 3
          maxItems: 3
          items: {type: number, nullable: true}
        text:
          type: string
          description: "door_sign only: the decoded text read most often, e.g. \"214 Robotics Lab\"; goal labels may name it, its room number or its name"
        object:
          type: object
          description: "object only (paper 4.3): a summary of its ORB model (keypoints and descriptors are stored in SQLite)"
          required: [box, descriptor_type, keypoints, descriptor_bytes, image_size, roi, stamp]
          properties:
            box:
              type: object
              description: "axis-aligned box of the cluster's points, m, map frame"
              required: [min, max]
              properties:
                min: {type: array, minItems: 3, maxItems: 3, items: {type: number, nullable: true}}
                max: {type: array, minItems: 3, maxItems: 3, items: {type: number, nullable: true}}
            descriptor_type: {type: string, example: orb}
            keypoints: {type: integer, minimum: 0}
            descriptor_bytes: {type: integer, minimum: 0, description: "bytes per descriptor (ORB 32)"}
            image_size: {type: array, minItems: 2, maxItems: 2, items: {type: integer}, description: "px, width and height"}
            roi: {type: array, minItems: 4, maxItems: 4, items: {type: integer}, description: "px, u0 v0 u1 v1 inclusive: the region the features come from"}
            stamp: {type: number, nullable: true, description: "s, the frame's stamp"}
    SemanticMap:
      type: object
      required: [version, keyframes, last_update_ms, landmarks, trajectory]
      properties:
        version: {type: integer, minimum: 0, description: increments when a keyframe changed the map}
        keyframes: {type: integer, minimum: 0}
        last_update_ms: {type: number, nullable: true, description: "wall ms of the last keyframe (front end + SLAM)"}
        landmarks:
          type: array
          items: {$ref: "#/components/schemas/Landmark"}
        trajectory:
          type: array
          description: optimized keyframe poses, map frame
          items: {$ref: "#/components/schemas/Pose"}
    CostLayer:
      type: object
      required: [resolution, origin, width, height, cells, max_cost]
      properties:
        resolution: {type: number, description: m per cell}
        origin:
          type: object
          required: [x, y]
          properties:
            x: {type: number, description: m}
            y: {type: number, description: m}
        width: {type: integer, minimum: 0}
        height: {type: integer, minimum: 0}
        cells: {type: array, items: {type: integer, minimum: 0, maximum: 100}, description: "row-major, row 0 at the lowest y"}
        max_cost: {type: number, minimum: 0, description: "cost per metre that cell value 100 stands for"}
    LabelingSession:
      type: object
      required: [id, label, kind, state, reason, created, updated, deadline, landmark_id, candidates, method, ray]
      properties:
        id: {type: integer, minimum: 1}
        label: {type: string}
        kind: {type: string, enum: [plane, object]}
        state: {type: string, enum: [waiting, locating, committing, ambiguous, labeled, no_target, timed_out, canceled, failed]}
        reason: {type: string}
        created: {type: number, nullable: true, description: "s, robot clock"}
        updated: {type: number, nullable: true, description: "s, robot clock"}
        deadline: {type: number, nullable: true, description: "s, robot clock: waiting/ambiguous sessions time out then"}
        landmark_id: {type: integer, nullable: true, description: "the labeled landmark (labeled; for objects the new object landmark), or the best guess (planes)"}
        candidates:
          type: array
          description: "ranked by corrected Mahalanobis distance (those within D_thresh when ambiguous)"
          items:
            type: object
            required: [candidate_id, landmark_id, d_mah, d_mah_uncorrected, inside_hull]
            properties:
              candidate_id: {type: integer, description: "what confirm takes: plane sessions the landmark id, object sessions the cluster's index"}
              landmark_id: {type: integer, nullable: true, description: "plane sessions; null for object candidates (not landmarks yet)"}
              d_mah: {type: number, nullable: true}
              d_mah_uncorrected: {type: number, nullable: true}
              inside_hull: {type: boolean}
              position: {type: array, minItems: 3, maxItems: 3, items: {type: number, nullable: true}, description: "object candidates: the cluster centroid, m"}
              box:
                type: object
                description: "object candidates: the cluster's box, m"
                properties:
                  min: {type: array, minItems: 3, maxItems: 3, items: {type: number, nullable: true}}
                  max: {type: array, minItems: 3, maxItems: 3, items: {type: number, nullable: true}}
        method: {type: string, enum: [elbow_hand, head_hand]}
        ray:
          type: object
          nullable: true
          description: "the corrected pointing ray once a gesture was seen (map frame)"
          required: [origin, direction]
          properties:
            origin: {type: array, items: {type: number, nullable: true}, minItems: 3, maxItems: 3}
            direction: {type: array, items: {type: number, nullable: true}, minItems: 3, maxItems: 3}
    LabelRequest:
      type: object
      required: [label]
      additionalProperties: false
      properties:
        label: {type: string, nullable: true, maxLength: 1024, description: "the new label; null removes it", example: Table}
    TaskRequest:
      type: object
      required: [type]
      additionalProperties: false
      description: |
        `follow`: `person_id`, `context_aware` optional. `go_to`: exactly one of `label`,
        `landmark_id`, `pose`. Both: `heartbeat` optional. Fields of another task type are
        refused (400).
      properties:
        type: {type: string, description: "task type: follow or go_to", example: go_to}
        person_id: {type: integer, minimum: 0, nullable: true, description: "follow: track id to follow"}
        context_aware:
          type: boolean
          nullable: true
          default: true
          description: "follow: run the context behaviours (labeling stop, door passing, paper §6.2)"
        label:
          type: string
          nullable: true
          description: |
            go_to: a landmark label (case-insensitive for ASCII). One plane: the goal is 1 m from its
            hull vertex nearest the robot, facing it; several landmarks with the label are a region:
            the centroid of their floor-projected convex hull, orientation free. An unknown label
            is a 404 whose message lists the known labels.
          example: Table
        landmark_id: {type: integer, minimum: 0, nullable: true, description: "go_to: one landmark by id"}
        heartbeat:
          type: boolean
          nullable: true
          description: |
            The client must renew the task with POST /api/v1/tasks/{id}/heartbeat at least every
            2 s (robot clock), else it aborts with reason `heartbeat lapsed` and the robot stops.
            Default (unset or null): true for follow (the app that asked the robot to follow its
            user pings while it follows), false for go_to. `false` opts a scripted client out.
        pose:
          type: object
          nullable: true
          additionalProperties: false
          required: [x, y]
          description: "go_to: a map-frame goal; without theta the orientation is free"
          properties:
            x: {type: number, minimum: -1000000, maximum: 1000000, description: "m; finite"}
            y: {type: number, minimum: -1000000, maximum: 1000000, description: "m; finite"}
            theta: {type: number, nullable: true, minimum: -1000, maximum: 1000, description: "rad; finite, wrapped to [-pi, pi]"}
    Task:
      type: object
      required: [id, type, state, reason, created, updated, heartbeat, last_heartbeat, feedback]
      properties:
        id: {type: integer, minimum: 1}
        type: {type: string}
        state: {type: string, enum: [accepted, executing, succeeded, canceled, aborted]}
        reason: {type: string, description: "why it ended, e.g. preempted, target lost, heartbeat lapsed; empty otherwise"}
        created: {type: number, nullable: true, description: "s, robot clock"}
        updated: {type: number, nullable: true, description: "s, robot clock"}
        heartbeat: {type: boolean, description: "the client must renew the task (POST .../heartbeat) within 2 s"}
        last_heartbeat: {type: number, nullable: true, description: "s, robot clock, the latest renewal (the start counts); null without heartbeat"}
        feedback:
          type: object
          required: [values, text, target_person, paths, strings, scored_poses]
          properties:
            strings:
              type: object
              description: "named words, e.g. follow: behavior (none, labeling_stop, door_passing) and phase (following, signal, approach, execution, release)"
              additionalProperties: {type: string}
            scored_poses:
              type: array
              description: "sampled candidate poses with their scores (follow: the approach poses of the current / last context event; the chosen one is the best valid)"
              items:
                type: object
                required: [x, y, theta, score, valid]
                properties:
                  x: {type: number, description: m}
                  y: {type: number, description: m}
                  theta: {type: number, description: rad}
                  score: {type: number, nullable: true}
                  valid: {type: boolean, description: "admissible: collision-free, out of personal space / the doorway"}
            values:
              type: object
              description: "named numbers with units in the name, e.g. distance_m"
              additionalProperties: {type: number, nullable: true}
            text: {type: string}
            target_person: {type: integer, nullable: true, description: track id the task is about}
            paths:
              type: object
              description: "named map-frame paths, e.g. planned_trajectory"
              additionalProperties:
                type: array
                items: {$ref: "#/components/schemas/Pose"}
    TaskEvent:
      type: object
      required: [id, type, state, reason]
      properties:
        id: {type: integer, minimum: 1}
        type: {type: string}
        state: {type: string, enum: [accepted, executing, succeeded, canceled, aborted]}
        reason: {type: string}
        notice:
          type: object
          description: "task_phase events only: kind phase, fields behavior, from, to, reason"
          required: [kind, fields]
          properties:
            kind: {type: string, example: phase}
            fields:
              type: object
              additionalProperties: {type: string}
    OccupancyGrid:
      type: object
      required: [resolution, origin, width, height, cells]
      properties:
        resolution: {type: number, description: m per cell}
        origin:
          type: object
          description: map-frame position of cell (0, 0)'s lower-left corner, m
          required: [x, y]
          properties:
            x: {type: number}
            y: {type: number}
        width: {type: integer, description: cells}
        height: {type: integer, description: cells}
        cells:
          type: array
          description: "width*height values, row-major, row 0 at the lowest y: 0 free, 100 occupied, -1 unknown"
          items: {type: integer, enum: [-1, 0, 100]}
