openapi: 3.1.0

info:
  title: telar
  version: 0.1.0
  summary: A mass-spring cloth simulation server (Provot 1995).
  description: |
    `telar serve` runs cloth simulations as **sessions**. Each session owns
    one cloth, described by a [cloth spec](#/components/schemas/ClothSpec),
    and steps it on its own worker thread. A client creates a session with
    `POST /api/v1/sessions`, watches it over the WebSocket stream
    `GET /api/v1/sessions/{id}/stream` (the protocol is in
    [`api/stream.md`](stream.md)), changes it while it runs (pause, resume,
    reset, wind, pins, drag) and deletes it when done.

    **Two modes.** A `realtime` session is paced to the wall clock: every
    `1 / fps` s of wall time it advances `speed / fps` s of simulated time
    (in whole steps of `dt`) and publishes a frame; it runs until it is deleted, diverges,
    goes idle or the server shuts down (`run.duration` does not end it). A
    `batch` session steps as fast as it can, publishes a frame every
    `run.record_interval` s of simulated time, and ends as `finished` after
    `run.duration` (or earlier, with `run.stop_at_rest`, once the cloth is
    at rest). A session created with `record: true` writes its run to
    `trajectory.xyz`, `series.csv` and `summary.json` (a batch session every
    frame, a realtime one the first frame at or past each multiple of
    `run.record_interval`); every session keeps its log (`session.json`,
    `controls.jsonl`, `hashes.csv`). All are downloadable from
    `/api/v1/sessions/{id}/files/{name}`.

    **Units** are SI throughout: metres, seconds, kilograms, newtons (N),
    joules (J), N/m for stiffness, kg/s for damping and viscosity.

    **Grid indices.** Particle `(i, j)` is column `i` (0 to `nx - 1`) and row
    `j` (0 to `ny - 1`); its flat index, used in `pinned` lists, `triangles`
    and the binary frame, is `j * nx + i`.

    **Errors.** Every error has one JSON shape,
    [`Error`](#/components/schemas/Error):
    `{"error": {"code": "...", "message": "...", "field": "..."}}`.
    `code` is stable and meant for programs; `message` is for people and
    may change; `field`, when present, names the offending field by its
    path (`spec.grid.nx`, `velocity[2]`, `i`). The codes and their statuses:

    | status | code | when |
    |---|---|---|
    | 307 | `elsewhere` | the id names another replica, which a peer answers to; `Location` is the same path and query there (see **Many replicas**) |
    | 400 | `malformed_json` | the body is not JSON (syntax error, empty, not UTF-8, text after the object); `field` is the path of the value where the syntax breaks (`body` at the top level, `spec.grid` inside the spec's `grid`), absent when the body is not UTF-8 |
    | 400 | `bad_body` | the body could not be read |
    | 400 | `bad_path` | a path segment is not what it must be: not UTF-8 once percent-decoded (`%FF`; `field` names the parameter, or `path` off the routes), or `{i}` or `{j}` not an integer of 0 or more |
    | 400 | `not_websocket` | the stream route was asked without a WebSocket upgrade |
    | 401 | `unauthorized` | with `--auth tokens`: no `Authorization: Bearer <token>` (or, on the stream, no `ticket`), a malformed header, or a token that is unknown, revoked or mistyped; with `WWW-Authenticate: Bearer realm="telar"` (see **Who may do what**) |
    | 403 | `forbidden_host` | the `Host` is not one this server answers to (DNS rebinding; see **Cross-site requests**) |
    | 403 | `forbidden_origin` | a browser origin that may not change state or open the stream (see **Cross-site requests**) |
    | 404 | `not_found` | no such session, study, file or route |
    | 404 | `replica_gone` | the id names another replica that no peer answers to now: it stopped, and its sessions ended with it |
    | 409 | `session_ended` | a control operation sent to a session that has ended |
    | 409 | `not_ready` | `summary.json` asked for before the session has ended, or a study's file while it runs |
    | 409 | `no_checkpoint` | a restore of a session that wrote no checkpoint, or none that reads |
    | 409 | `not_finished` | a mesh cache of a run that has not ended |
    | 409 | `unreadable` | a mesh cache of a run whose folder has no finished recording (`summary.json`, `trajectory.xyz`) or one that does not read |
    | 413 | `body_too_large` | the body is over the server's limit (1 MiB by default) |
    | 415 | `unsupported_media_type` | a body sent without `Content-Type: application/json`, or a body-less POST, PUT or DELETE with a `Content-Type` other than `application/json` |
    | 422 | `invalid_body` | JSON of the wrong shape: unknown field, missing field, wrong type, `null` (see **Integers and null**) |
    | 422 | `invalid_spec` | a cloth or study spec that breaks a rule; the message lists every problem, `field` names the first |
    | 422 | `invalid_value` | a value out of its range (`speed`, `fps`, `threads`, a grid index, a wind or drag value, an unknown built-in study, a query parameter of `GET /api/v1/runs`) or over a per-session or per-study limit |
    | 422 | `cannot_keep_up` | a realtime session asked with `strict_realtime` that its realtime estimate says cannot keep up (`field` is `strict_realtime`; the message has the figures) |
    | 422 | `too_large` | a mesh cache of more than 16 777 216 position values (frames x particles x 3) |
    | 405 | `method_not_allowed` | a method the path does not take (`PUT /api/v1/sessions`, or an unknown method) |
    | 429 | `limit_reached` | a server-wide limit: sessions, total particles, clients of a session, studies running, equilibrium solves running |
    | 429 | `busy` | a session has too many control operations waiting (64) |
    | 429 | `quota_exceeded` | a quota of the token (`field` names it: `max_sessions`, `max_particles`, `max_studies`, `max_stored_bytes`) |
    | 429 | `rate_limited` | more requests a second from this address or token than `--rate-limit`; `Retry-After` says in how many seconds to try again |
    | 502 | `bad_peer` | the id names another replica, whose advertised URL cannot be put into `Location` |
    | 503 | `limit_reached` | a new connection past `--max-connections` (answered and closed before any request is read) |
    | 500 | `internal` | the server failed on the request (its log says why; the body never does) |
    | 503 | `unavailable` | a session did not answer a control operation within 10 s, or the server is shutting down |
    | 503 | `store_unavailable` | the run catalogue (SQLite or PostgreSQL) failed; nothing was started |
    | 503 | `shutting_down` | `/readyz`, or a new session or study, while the server shuts down |

    Every other error the HTTP layer produces is answered in the same
    JSON shape too, with the code of its status (`bad_request` for a 400
    of no other code, `internal` for a 5xx).

    **Cross-site requests.** A POST, PUT, PATCH or DELETE, and a
    WebSocket upgrade, carrying an `Origin` that is neither the server's
    own (the scheme, host and port of `Host`) nor one of `--allow-origin`
    is `403 forbidden_origin`; so is one without `Origin` whose
    `Sec-Fetch-Site` is `cross-site` or `same-site`. Such a request with a
    body must be `Content-Type: application/json`; one without a body may
    send no `Content-Type` or `application/json` only (else 415). Every
    request but `/healthz` and `/readyz` must name in `Host` a name this
    server answers to: loopback, the bound address (any IP literal when
    bound to `0.0.0.0` or `::`), the `--advertise-url` host, or one of
    `--allow-host` (else `403 forbidden_host`). Allowed foreign origins get
    CORS headers and preflight answers. The whole rule is in
    `docs/limits.md`.

    **Who may do what.** With `telar serve --auth tokens` every route
    under `/api/v1` but `GET /api/v1/replica` takes `Authorization: Bearer
    <token>` (`bearerAuth`), a token from `telar token create` or the
    admin token of `TELAR_ADMIN_TOKEN`; the stream also opens with a
    single-use `ticket` in its query, from
    [`POST /api/v1/sessions/{id}/ticket`](#/paths/~1api~1v1~1sessions~1{id}~1ticket),
    since a browser cannot set headers on a WebSocket upgrade. Everything a
    token makes is its own: another token gets 404 for it, as if it did
    not exist, and lists show only one's own; an admin token sees and
    manages all. A token may have quotas (429 `quota_exceeded`), and
    requests are rate-limited per address and per token (429
    `rate_limited`). Without auth (`--auth none`, the default, for a
    server on a loopback address only unless `--insecure-no-auth`), no
    token is needed and every route is open. The viewer's files, `/healthz`,
    `/readyz`, `/metrics` and `/api/v1/replica` never need one.

    **Integers and null.** A field of type `integer` takes a number written
    without a fraction or exponent: `1.0` and `1e0` are refused (422
    `invalid_body`), unlike JSON Schema, which counts `1.0` as an integer.
    No request field is nullable: `null` anywhere in a request body is
    refused (422 `invalid_body`, `field` the path to the `null`); leave the
    field out for its default. Minimums (`minimum`) are kept by the server
    as written here.

    **Many replicas.** A session or study lives in the memory of the
    replica that created it. A replica started with `--replica NAME`
    (`TELAR_REPLICA`) puts its name into every id (`NAME.s1`, `NAME.st1`);
    a request under `/api/v1/sessions/{id}` or `/api/v1/studies/{id}` whose
    id names another replica is answered before anything else: `307
    elsewhere` with `Location` on that replica's advertised URL (307 keeps
    the method and the body), or `404 replica_gone`. Replicas find each
    other through `--peers` (`TELAR_PEERS`: base URLs, or `dns:HOST:PORT`
    for every address of a headless Service) and
    [`GET /api/v1/replica`](#/paths/~1api~1v1~1replica). A session view
    gives its `replica` and, with `--advertise-url`, its absolute `url` and
    `stream_url`, so that a client talks to the right replica from the
    start. A server alone (no `--replica`) uses ids `s1`, `st1`. The design
    is drawn in `docs/deploy.md`.

    **Bodies** are checked in this order: content type (415), size (413),
    JSON syntax (400), shape (422 `invalid_body`); only then the session
    (404, 409) and the values (422 `invalid_spec` or `invalid_value`).
    Unknown fields are refused everywhere, so a typo is an error, not a
    silent default.

    **Limits.** Every limit is a flag of `telar serve` and an environment
    variable:

    | limit | flag | variable | default |
    |---|---|---|---|
    | sessions alive at once (running, paused, or ended and not deleted) | `--max-sessions` | `TELAR_MAX_SESSIONS` | 32 |
    | particles in one session | `--max-particles` | `TELAR_MAX_PARTICLES` | 65 536 |
    | particles over all sessions | `--max-total-particles` | `TELAR_MAX_TOTAL_PARTICLES` | 262 144 |
    | WebSocket clients of one session | `--max-clients` | `TELAR_MAX_CLIENTS` | 16 |
    | request body, bytes | `--max-body-bytes` | `TELAR_MAX_BODY_BYTES` | 1 048 576 |
    | WebSocket message from a client, bytes | `--max-ws-message-bytes` | `TELAR_MAX_WS_MESSAGE_BYTES` | 65 536 |
    | time a WebSocket client may take to accept a message or answer a ping (past it: close 1008), s | `--ws-send-timeout` | `TELAR_WS_SEND_TIMEOUT` | 10 |
    | time between the server's pings to each WebSocket client, s | `--ws-ping-interval` | `TELAR_WS_PING_INTERVAL` | 20 |
    | idle timeout, s | `--idle-timeout` | `TELAR_IDLE_TIMEOUT` | 600 |
    | extra origins for state-changing requests and the stream | `--allow-origin` | `TELAR_ALLOW_ORIGINS` | none |
    | extra host names the server answers to | `--allow-host` | `TELAR_ALLOW_HOSTS` | none |
    | studies running at once | `--max-studies-running` | `TELAR_MAX_STUDIES_RUNNING` | 1 |
    | studies kept (running, or ended and not deleted; past it the oldest ended one is dropped, its folder removed) | `--max-studies-kept` | `TELAR_MAX_STUDIES_KEPT` | 32 |
    | runs in one study | `--max-study-runs` | `TELAR_MAX_STUDY_RUNS` | 2000 |
    | worker threads of each study (0: all cores) | `--study-threads` | `TELAR_STUDY_THREADS` | 0 |

    The realtime `speed` is at most 100.

    **Idle sessions.** A session with no WebSocket client and no request
    about it (any route with its `{id}`) for the idle timeout is stopped
    and removed; later requests for it answer 404.

    **Studies.** `POST /api/v1/studies` starts one of the report's
    built-in studies, or a sweep from a study spec, as `telar study` does:
    many batch runs on a thread pool of their own, reduced to CSV series,
    SVG and PNG plots, `report.md` and `summary.json` under
    `DATA_DIR/studies/{id}/`, downloadable once the study is `done`.
  license:
    name: MIT OR Apache-2.0
    identifier: MIT OR Apache-2.0

security:
  - bearerAuth: []

servers:
  - url: http://127.0.0.1:8080
    description: "`telar serve` with its default `--addr`"

tags:
  - name: health
    description: Liveness, readiness and Prometheus metrics, for operators.
  - name: sessions
    description: Create, list, inspect and delete sessions.
  - name: control
    description: |
      Live control of a running or paused session. Each operation is queued
      to the session's worker and applied between two steps; the answer, an
      [`Ack`](#/components/schemas/Ack), comes once it has taken effect and
      names the step before which it did. The same operations can be sent
      over the WebSocket stream (see `api/stream.md`). WebSocket clients of
      the session hear an `applied` event for each (and `pinned` or
      `status` events where the operation changed those).
  - name: data
    description: The latest frame, and the files of a recorded session.
  - name: stream
    description: The WebSocket stream of a session; protocol in `api/stream.md`.
  - name: equilibrium
    description: The rest shape of a cloth, found by minimising its energy instead of stepping to rest.
  - name: studies
    description: Start, watch, cancel and delete studies (sweeps of many batch runs), and download their files.
  - name: runs
    description: |
      The catalogue of every session and study, live or ended, kept across
      restarts (SQLite in the data directory, or a PostgreSQL database that
      replicas share: `--database`). Ids are never reused.

paths:
  /:
    get:
      tags: [viewer]
      operationId: viewer
      security: []
      summary: The browser viewer
      description: The viewer's page, embedded in the binary.
      responses:
        '200':
          description: The page.
          content:
            text/html:
              schema:
                type: string

  /static/{name}:
    get:
      tags: [viewer]
      operationId: viewerFile
      security: []
      summary: One of the viewer's files
      description: A script, style sheet or other file of the viewer, by name (never a path).
      parameters:
        - name: name
          in: path
          required: true
          description: The file's name, e.g. `app.js`.
          schema:
            type: string
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '200':
          description: The file, with its content type.
          content:
            text/javascript:
              schema:
                type: string
            text/css:
              schema:
                type: string
            text/html:
              schema:
                type: string
        '404':
          description: No viewer file of that name.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, message: 'no viewer file "x.js"' }

  /healthz:
    get:
      tags: [health]
      operationId: healthz
      security: []
      summary: Liveness
      description: Answers 200 while the process serves HTTP at all.
      responses:
        '200':
          description: The server is alive.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
              example: { status: ok }

  /readyz:
    get:
      tags: [health]
      operationId: readyz
      security: []
      summary: Readiness
      description: |
        Answers 200 while the server takes new sessions, and 503
        `shutting_down` once it has begun to shut down (after SIGINT or
        SIGTERM), so a load balancer stops sending it work.
      responses:
        '200':
          description: The server takes new sessions.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Ready'
              example: { status: ready }
        '503':
          description: The server is shutting down.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: shutting_down, message: the server is shutting down }

  /api/v1/replica:
    get:
      tags: [health]
      operationId: getReplica
      security: []
      summary: This replica
      description: |
        The replica's name and advertised URL (both null for a server
        alone), how many sessions and studies it holds, and whether it takes
        new ones. Peers ask it to learn which replica answers to which name.
      responses:
        '200':
          description: This replica.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ReplicaView'
              example: { name: telar-6f9c4d7b8-x2x7q, url: 'http://10.42.0.17:8080', sessions: 3, studies: 0, ready: true }

  /metrics:
    get:
      tags: [health]
      operationId: metrics
      security: []
      summary: Prometheus metrics
      description: |
        Metrics in the Prometheus text exposition format, version 0.0.4:

        | metric | type | what |
        |---|---|---|
        | `telar_sessions{status}` | gauge | sessions by status (`running`, `paused`, `finished`, `diverged`, `stopped`) |
        | `telar_steps_per_second{session}` | gauge | steps per second of each session, over the last second or so |
        | `telar_studies{status}` | gauge | studies by status (`running`, `done`, `failed`, `cancelled`) |
        | `telar_frames_sent_total` | counter | frames sent to WebSocket clients (as a binary frame, an `observables` message, or both) |
        | `telar_frames_dropped_total` | counter | frames that clients skipped because they were slower than their session |
        | `telar_websocket_clients` | gauge | WebSocket clients connected now |
        | `telar_sessions_created_total` | counter | sessions created since the server started |
        | `telar_equilibrium_solves` | gauge | equilibrium solves running now |
        | `telar_connections` | gauge | open connections, WebSocket streams included |
        | `telar_connections_refused_total` | counter | connections turned away at `--max-connections` |
        | `telar_ws_slow_clients_closed_total` | counter | WebSocket clients closed (1008) for taking no message, or answering no ping, within `--ws-send-timeout` |
        | `http_server_request_duration_seconds{http_request_method,http_route,http_response_status_code}` | histogram | each HTTP request's time to its response's head (OpenTelemetry's `http.server.request.duration`); the route is its pattern (`/api/v1/sessions/{id}`), empty when none matched; a method outside the standard nine is `_OTHER` |
        | `telar_step_duration_seconds` | histogram | the wall time of one step, averaged over each slice of steps a session's worker takes at once (one observation per slice) |
        | `telar_build_info{version,target_arch,target_os,profile}` | gauge | 1: what is running |
      responses:
        '200':
          description: The metrics.
          content:
            text/plain; version=0.0.4:
              schema:
                type: string
              example: |
                # HELP telar_sessions Sessions by status.
                # TYPE telar_sessions gauge
                telar_sessions{status="running"} 1
                telar_sessions{status="paused"} 0
                telar_sessions{status="finished"} 0
                telar_sessions{status="diverged"} 0
                telar_sessions{status="stopped"} 0
                # HELP telar_steps_per_second Steps per second of each session.
                # TYPE telar_steps_per_second gauge
                telar_steps_per_second{session="s1"} 1000
                # HELP telar_frames_sent_total Binary frames sent to WebSocket clients.
                # TYPE telar_frames_sent_total counter
                telar_frames_sent_total 5230
                # HELP telar_frames_dropped_total Frames a client skipped because it was slower than the session.
                # TYPE telar_frames_dropped_total counter
                telar_frames_dropped_total 12
                # HELP telar_websocket_clients WebSocket clients connected.
                # TYPE telar_websocket_clients gauge
                telar_websocket_clients 1
                # HELP telar_sessions_created_total Sessions created.
                # TYPE telar_sessions_created_total counter
                telar_sessions_created_total 1
                # HELP telar_equilibrium_solves Equilibrium solves running.
                # TYPE telar_equilibrium_solves gauge
                telar_equilibrium_solves 0
                # HELP telar_connections Open connections, WebSocket streams included.
                # TYPE telar_connections gauge
                telar_connections 2
                # HELP telar_connections_refused_total Connections turned away at --max-connections.
                # TYPE telar_connections_refused_total counter
                telar_connections_refused_total 0
                # HELP telar_ws_slow_clients_closed_total WebSocket clients closed (1008) for taking no message, or answering no ping, within --ws-send-timeout.
                # TYPE telar_ws_slow_clients_closed_total counter
                telar_ws_slow_clients_closed_total 0

  /api/v1/sessions:
    get:
      tags: [sessions]
      operationId: listSessions
      summary: List sessions
      description: |
        Every session the server holds, oldest first: running, paused, and
        ended ones that have not been deleted (or reaped as idle).
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The sessions.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionList'
        4XX:
          description: |
            This route has no client error of its own; like every route, a
            client error would use the Error shape (a mistyped path, such as
            `/api/v1/session`, answers 404 `not_found`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, message: no such route }
    post:
      tags: [sessions]
      operationId: createSession
      summary: Create a session
      description: |
        Validates the spec and the options against the spec rules and the
        server's limits, then starts the session's worker. The session is
        `running` from the start (a first frame, at step 0, is published
        right away); its stream URL is in the answer's `stream`.

        Every session keeps its log in `DATA_DIR/sessions/{id}/`:
        `session.json` (what was asked), `controls.jsonl` (each control with
        the step and frame it was applied at) and `hashes.csv` (each frame's
        state hash). A body `{"replay": ID}` ([ReplayRequest](#/components/schemas/ReplayRequest))
        runs session ID again from its log: the same spec, its controls at
        the same steps, every frame's state hash compared with the
        original's (`replay` in the view); it ends `finished` with the
        original's last frame.

        Refused with 422 `invalid_spec` for a spec that breaks a rule (every
        problem is in the message, the first one's path, prefixed `spec.`, in
        `field`), 404 `not_found` for a replay of a session with no log
        here, 422 `invalid_value` for `speed`, `fps` or `threads`
        out of range, a `replay` that is not a session id, or more particles than the per-session limit
        (`field` `spec.grid`), 429 `limit_reached` when the session or
        total-particle limit would be passed, and 503 `shutting_down` once the
        server has begun to shut down.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - $ref: '#/components/schemas/CreateRequest'
                - $ref: '#/components/schemas/ReplayRequest'
            examples:
              replay:
                summary: Session s4 again, as fast as it goes, on two threads
                value: { replay: s4, mode: batch, threads: 2 }
              realtime:
                summary: A realtime cloth hanging from two corners
                value:
                  spec:
                    version: 1
                    grid: { nx: 15, ny: 15, spacing: 0.1, orientation: vertical }
                    springs: { topology: 8, stiffness: 10000 }
                    damping: 0.99
                    pins: { preset: top_corners }
                    integrator: { method: beeman, dt: 1.0e-5 }
                  mode: realtime
                  speed: 0.5
                  fps: 30
              batch:
                summary: A recorded batch run of a flag in gusty wind
                value:
                  spec:
                    version: 1
                    grid: { nx: 30, ny: 20, spacing: 0.1, orientation: vertical }
                    springs: { topology: 12, stiffness: 5000 }
                    damping: 0.05
                    wind:
                      viscosity: 0.5
                      velocity: [2.0, 0.0, 1.0]
                      gusts: { every_steps: 1000, step: [0.2, 0.05, 0.3], max: [4.0, 1.0, 3.0] }
                    pins: { preset: left_edge }
                    integrator: { method: beeman, dt: 1.0e-4 }
                    run: { duration: 10.0, record_interval: 0.02 }
                    seed: 1
                  mode: batch
                  record: true
                  threads: 2
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '201':
          description: The session was created and is running.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionView'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: |
            The body has the wrong shape (`invalid_body`), the spec breaks a
            rule (`invalid_spec`), or an option is out of range
            (`invalid_value`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                invalid_body:
                  summary: An unknown field
                  value:
                    error:
                      code: invalid_body
                      message: "spec.grid.nz: is not a field of this spec; expected one of `nx`, `ny`, `spacing`, `orientation` (at line 1 column 40)"
                      field: spec.grid.nz
                invalid_spec:
                  summary: Two broken rules
                  value:
                    error:
                      code: invalid_spec
                      message: "spec.grid.nx: must be between 1 and 2048, got 0; spec.springs.topology: must be 4, 8 or 12, got 6"
                      field: spec.grid.nx
                invalid_value:
                  summary: Too many worker threads
                  value:
                    error:
                      code: invalid_value
                      message: "threads: must be between 1 and 16, got 17"
                      field: threads
        '404':
          description: 'A replay (`{"replay": ID}`) of a session with no log on this server (or another token''s).'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, message: no session s4 with a log on this server }
        '429':
          description: |
            A server-wide limit would be passed (`limit_reached`), or a quota
            of the token (`quota_exceeded`, `field` names it), or the rate
            limit (`rate_limited`, with `Retry-After`).
          headers:
            Retry-After:
              description: Seconds to wait (the rate limit only).
              schema:
                type: integer
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                limit:
                  value:
                    error:
                      code: limit_reached
                      message: 32 sessions are open, the limit; delete one first
                quota:
                  value:
                    error: { code: quota_exceeded, field: max_sessions, message: 'this token has 1 sessions, its quota max_sessions = 1; delete one first' }
        '503':
          description: The server is shutting down and takes no new sessions.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: shutting_down, message: the server is shutting down }

  /api/v1/sessions/{id}:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      tags: [sessions]
      operationId: getSession
      summary: Show a session
      description: The session's settings and live state. Counts as activity for the idle timeout.
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The session.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionView'
        '404':
          $ref: '#/components/responses/NoSession'
    delete:
      tags: [sessions]
      operationId: deleteSession
      summary: Delete a session
      description: |
        Removes the session and stops its worker, waiting for it to end. A
        recording is closed whole, its `summary.json` marked `interrupted`
        (the files stay on disk under the data directory, but can no longer
        be downloaded through the API). WebSocket clients get a `status`
        message and close code 1000. The answer gives the final status:
        `stopped`, or the status the session had already ended with. A
        worker looks at its stop flag every few milliseconds of stepping,
        so the answer normally comes at once; if the worker has not stopped
        within 2 s the answer is 202 with status `stopping`. Either way the
        session is no longer listed or found from the moment of the
        request, and its place (in `--max-sessions` and
        `--max-total-particles`) is freed only once its worker has stopped.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The session is gone.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Deleted'
              example: { id: s1, status: stopped, step: 48200 }
        '202':
          description: |
            The session is gone from the API and its worker is stopping; its
            place is freed when the worker has stopped.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Deleted'
              example: { id: s1, status: stopping, step: 48200 }
        '404':
          $ref: '#/components/responses/NoSession'

  /api/v1/sessions/{id}/pause:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [control]
      operationId: pause
      summary: Pause
      description: |
        Stops stepping; the session becomes `paused` and keeps its state.
        Pausing a paused session does nothing and still answers 200. No body.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/resume:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [control]
      operationId: resume
      summary: Resume
      description: |
        Steps again from where the session was paused; it becomes
        `running`. Resuming a running session does nothing and still
        answers 200. No body.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/reset:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [control]
      operationId: reset
      summary: Reset
      description: |
        Starts the cloth afresh from its spec: step 0, the initial
        positions, the spec's pins and wind; pins, wind changes and drags
        made since are dropped. A paused session stays paused. A frame of
        the new state and a `pinned` event are published at once. No body.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/wind:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    put:
      tags: [control]
      operationId: setWind
      summary: Change the wind
      description: |
        Changes any of the fluid's velocity, its viscosity, and whether the
        gusts move it; what the body leaves out stays as it is (`{}` changes
        nothing and is still acknowledged). The wind force on a particle is
        `k_f [n · (u - v)] n`, with `k_f` the viscosity, `u` the fluid
        velocity, `v` the particle's velocity and `n` its unit normal.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/WindBody'
            examples:
              breeze:
                summary: A breeze along +x
                value: { velocity: [3.0, 0.0, 0.5], viscosity: 0.5 }
              calm:
                summary: Stop the gusts and the wind force
                value: { viscosity: 0, gusts: false }
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: The body has the wrong shape, or a value is out of range.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                invalid_value:
                  summary: A velocity component out of range
                  value:
                    error:
                      code: invalid_value
                      message: "velocity[0]: must be within +-1e9, got 2e10"
                      field: velocity[0]
                invalid_body:
                  summary: A velocity with two components
                  value:
                    error:
                      code: invalid_body
                      message: "velocity: invalid length 2, expected an array of length 3 (at line 1 column 20)"
                      field: velocity
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/pins:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [control]
      operationId: pin
      summary: Pin a particle
      description: |
        Holds particle `(i, j)` fixed where it is now (its velocity becomes
        zero). Pinning a pinned particle does nothing. WebSocket clients get
        a `pinned` event with the whole new list.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/PinBody'
            example: { i: 7, j: 0 }
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidIndex'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/pins/{i}/{j}:
    parameters:
      - $ref: '#/components/parameters/SessionId'
      - $ref: '#/components/parameters/GridI'
      - $ref: '#/components/parameters/GridJ'
    delete:
      tags: [control]
      operationId: unpin
      summary: Unpin a particle
      description: |
        Frees particle `(i, j)`, whether the spec or a later pin held it.
        Unpinning a free particle does nothing. WebSocket clients get a
        `pinned` event with the whole new list.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '400':
          $ref: '#/components/responses/BadPath'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '422':
          $ref: '#/components/responses/InvalidIndex'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/drag:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [control]
      operationId: drag
      summary: Drag a particle
      description: |
        Pulls particle `(i, j)` toward `target` with a critically damped
        spring until it is released: a handle as stiff as the structural
        springs, but at most `m (0.5 / dt)^2` N/m so the step stays stable.
        Dragging a dragged particle moves its target. Dragging a pinned
        particle does nothing until it is unpinned. The handle's work is
        outside the energy books, so `energy_balance` moves while it pulls.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/DragBody'
            example: { i: 7, j: 14, target: [0.7, -1.0, 0.5] }
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: The body has the wrong shape, the particle is off the grid, or the target is out of range.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                off_grid:
                  summary: A column past the grid
                  value:
                    error:
                      code: invalid_value
                      message: "i: must be below nx = 15, got 15"
                      field: i
                target:
                  summary: A target too far away
                  value:
                    error:
                      code: invalid_value
                      message: "target[2]: must be finite and within +-1e6 m, got 2000000"
                      field: target[2]
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/drag/{i}/{j}:
    parameters:
      - $ref: '#/components/parameters/SessionId'
      - $ref: '#/components/parameters/GridI'
      - $ref: '#/components/parameters/GridJ'
    delete:
      tags: [control]
      operationId: release
      summary: Release a dragged particle
      description: Removes the drag handle of particle `(i, j)`. Releasing a particle that is not dragged does nothing.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          $ref: '#/components/responses/Acked'
        '400':
          $ref: '#/components/responses/BadPath'
        '404':
          $ref: '#/components/responses/NoSession'
        '409':
          $ref: '#/components/responses/SessionEnded'
        '422':
          $ref: '#/components/responses/InvalidIndex'
        '429':
          $ref: '#/components/responses/Busy'
        '503':
          $ref: '#/components/responses/Unavailable'

  /api/v1/sessions/{id}/fork:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [sessions]
      operationId: forkSession
      summary: A new live session from a session's state at a step
      description: |
        Starts a new session from session `id`'s newest checkpoint before
        its frame at `at_step` (or, with none, from the state it started
        at), and the controls it applied from there up to that frame,
        stepped unseen to that step (`fork_of.from_step` says where the
        catch-up began); its first frame is the original's there, bit for
        bit (checked: `replay` in the view), and from then on it runs live
        on its own. The original is untouched. 422 `invalid_value`
        (`field` `at_step`) when the original published no frame at that
        step; 404 for a session with no log here.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/ForkRequest'
            example: { at_step: 1200 }
      responses:
        '503':
          description: 'The server is shutting down (`shutting_down`), or the run catalogue failed (`store_unavailable`); nothing was started.'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '201':
          description: The fork.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionView'
        '404':
          description: No session with a log here.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '422':
          description: No frame at that step, or a bad setting.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: invalid_value, field: at_step, message: 'session s1 published no frame at step 7; its frames are at steps 0, 33, 66, 99, 132, ... (its hashes.csv lists them all)' }
  /api/v1/sessions/{id}/ticket:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [stream]
      operationId: streamTicket
      summary: A single-use ticket to open the stream from a browser
      description: |
        A browser cannot set `Authorization` on a WebSocket upgrade, so
        with `--auth tokens` it asks for a ticket (with its token, here)
        and opens `stream` (`/api/v1/sessions/{id}/stream?ticket=...`)
        within `expires_in` seconds. A ticket opens that session's stream
        once, for the token that asked; it lives in the server's memory
        only and is never logged. Why a ticket and not the token in
        `Sec-WebSocket-Protocol`: see `api/stream.md`.
      requestBody:
        required: false
        description: 'Not read: send none, or `{}` (a body sent must be `Content-Type: application/json`, as on every POST).'
        content:
          application/json:
            schema: {}
            example: {}
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '201':
          description: The ticket.
          content:
            application/json:
              schema:
                type: object
                required: [ticket, expires_in, stream]
                properties:
                  ticket: { type: string }
                  expires_in: { type: integer, description: Seconds. }
                  stream: { type: string, description: 'The stream''s path with the ticket in its query.' }
              example: { ticket: 3f9c..., expires_in: 30, stream: '/api/v1/sessions/s1/stream?ticket=3f9c...' }
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '404':
          description: No such session (or another token's).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '429':
          $ref: '#/components/responses/TooMany'
  /api/v1/sessions/{id}/restore:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    post:
      tags: [sessions]
      operationId: restoreSession
      summary: A new live session from a session's last checkpoint
      description: |
        Starts a new session from the newest checkpoint of session `id`
        that reads (a damaged one gives way to the one before): for a
        session interrupted by a crash, stopped by a `DELETE` or a
        shutdown, or still running. Sessions write checkpoints every
        `--checkpoint-every-steps` steps or `--checkpoint-every-seconds`
        seconds, just after a frame, and whenever they are stopped; each
        holds the whole simulation state (integrator history, gust
        generator, torn springs, pins, drag handles, energy books), so the
        new session's first frame is the state at that step, bit for bit.
        `restore_of` in the view names the session and the step. 409
        `no_checkpoint` when the session wrote none; 404 for a session with
        no log here.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RestoreRequest'
            example: {}
      responses:
        '503':
          description: 'The server is shutting down (`shutting_down`), or the run catalogue failed (`store_unavailable`); nothing was started.'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '201':
          description: The restored session.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SessionView'
        '404':
          description: No session with a log here.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '409':
          description: The session has no checkpoint.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: no_checkpoint, message: 'session s3 has no checkpoint to restore: it wrote none (see --checkpoint-every-seconds and --checkpoint-every-steps)' }
        '422':
          description: A bad setting.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /api/v1/sessions/{id}/frame:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      tags: [data]
      operationId: getFrame
      summary: The latest frame, as JSON
      description: |
        The session's most recent frame: positions, per-particle strain
        energy and observables. For watching a session continuously use the
        stream, whose binary frames carry the same numbers far more
        compactly. Works on ended sessions too (their last frame).
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The latest frame.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Frame'
        '404':
          description: No such session, or it has not published a frame yet.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                no_session:
                  value:
                    error: { code: not_found, message: no session s9, field: id }
                no_frame:
                  value:
                    error: { code: not_found, message: session s1 has no frame yet }

  /api/v1/sessions/{id}/files/{name}:
    parameters:
      - $ref: '#/components/parameters/SessionId'
      - $ref: '#/components/parameters/FileName'
    get:
      tags: [data]
      operationId: getFile
      summary: Download a file of a session
      description: |
        One of the three files a recorded (`record: true`) session writes,
        or one of the three files of the log every session keeps, sent
        whole with `Content-Disposition: attachment;
        filename="{id}-{name}"`:

        | name | type | what |
        |---|---|---|
        | `trajectory.xyz` | `chemical/x-xyz` | extended XYZ, one frame per recorded step (positions, velocities, strain energy, pinned), for OVITO or ASE; holds whole frames at any moment |
        | `series.csv` | `text/csv` | one row per recorded step: every observable (the columns of [`Observables`](#/components/schemas/Observables), vectors as `_x`, `_y`, `_z`) |
        | `summary.json` | `application/json` | written when the session ends: the spec with defaults filled in, status (`finished`, `at_rest`, `diverged`, `interrupted`), steps, times, counts, `dt_max`, `time_to_rest`, the final observables |
        | `session.json` | `application/json` | every session: what was asked (spec, mode, speed, fps, threads; what it replays, forks or restores; `start_step` when it started from a state of its own, its `start.ckpt`) |
        | `controls.jsonl` | `application/jsonl` | every session: each control applied, one JSON line `{"step", "frame", "control"}`, as it happens |
        | `hashes.csv` | `text/csv` | every session: `step,time,state_hash` of each published frame |

        `trajectory.xyz` and `series.csv` may be fetched while the session
        runs (what has been written so far); `summary.json` only once it has
        ended (409 `not_ready` before). The log's files may be fetched at any
        moment.
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The file.
          headers:
            Content-Disposition:
              description: '`attachment; filename="{id}-{name}"`, for example `attachment; filename="s3-series.csv"`.'
              schema:
                type: string
          content:
            chemical/x-xyz:
              schema:
                type: string
              example: |
                225
                Properties=species:S:1:pos:R:3:velo:R:3:strain_energy:R:1:pinned:I:1 Time=0 Step=0 pbc="F F F"
                X 0 0 0 0 0 0 0 1
                ...
            text/csv:
              schema:
                type: string
              example: |
                step,time,kinetic,elastic,gravitational,mechanical,dissipated_drag,dissipated_damper,wind_work,dissipated_limit,dissipated_tearing,energy_balance,mean_separation,max_strain,strain_p95,broken_springs,cg_iterations,force_internal_x,force_internal_y,force_internal_z,force_external_x,force_external_y,force_external_z,force_net_x,force_net_y,force_net_z,pin_reaction_x,pin_reaction_y,pin_reaction_z,wind_velocity_x,wind_velocity_y,wind_velocity_z
                0,0,0,0,0,0,0,0,0,0,0,0,0.1,0,0,0,0,0,0,0,0,-2185.4,0,0,-2185.4,0,0,19.6,0,0,0,0
            application/json:
              schema:
                type: object
                description: The run's summary, or what was asked (`session.json`; see the table above).
                additionalProperties: true
            application/jsonl:
              schema:
                type: string
              example: |
                {"step":1200,"frame":13,"control":{"op":"pause"}}
        '404':
          description: |
            No such session; a name that is not one of the six; a recording
            file of a session that does not record; or the file is not there.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                name:
                  summary: Not one of the six names
                  value:
                    error:
                      code: not_found
                      message: no file "run.log"; the files are trajectory.xyz, series.csv and summary.json (when it records) and session.json, controls.jsonl, hashes.csv
                      field: name
                not_recorded:
                  summary: A session that does not record
                  value:
                    error: { code: not_found, message: session s1 does not record }
        '409':
          description: '`summary.json` of a session that has not ended yet.'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_ready, message: summary.json is written when session s3 ends }

  /api/v1/sessions/{id}/stream:
    parameters:
      - $ref: '#/components/parameters/SessionId'
    get:
      tags: [stream]
      operationId: stream
      summary: Open the WebSocket stream
      description: |
        Upgrades to a WebSocket (RFC 6455) over which the server sends a
        `hello` message, then binary frames and JSON messages as the session
        runs, and takes `subscribe` and `control` messages. The protocol is
        in full in [`api/stream.md`](stream.md).

        The upgrade is refused, with an ordinary HTTP error and no
        WebSocket, when the session does not exist (404), when a browser's
        `Origin` is neither the server's own (the `Host` header) nor one
        allowed with `--allow-origin` (403), when the request is not a
        WebSocket upgrade (400), or when the session already has its limit
        of clients (429; 16 by default). Connecting counts as activity: a
        session with a client is never reaped as idle.

        With `--auth tokens` the upgrade carries `Authorization: Bearer
        <token>` (programs) or `?ticket=` from `POST
        /api/v1/sessions/{id}/ticket` (browsers, which cannot set headers
        on an upgrade); without either, or with a ticket used already,
        expired or for another session, 401.
      parameters:
        - name: ticket
          in: query
          required: false
          description: A single-use ticket from `POST /api/v1/sessions/{id}/ticket` (30 s).
          schema:
            type: string
        - name: Upgrade
          in: header
          required: true
          description: Must be `websocket`.
          schema:
            type: string
            const: websocket
        - name: Connection
          in: header
          required: true
          description: Must contain `Upgrade`.
          schema:
            type: string
        - name: Sec-WebSocket-Key
          in: header
          required: true
          description: The client's handshake key (RFC 6455).
          schema:
            type: string
        - name: Sec-WebSocket-Version
          in: header
          required: true
          schema:
            type: string
            const: '13'
        - name: Origin
          in: header
          required: false
          description: |
            Sent by browsers. Without it (a program that is not a browser)
            the stream is always allowed. With it, it must be the server's
            own origin (`http://` or `https://` followed by the `Host`
            header) or one of the `--allow-origin` list, or that list must
            hold `*`.
          schema:
            type: string
          example: http://localhost:5173
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '101':
          description: Switching Protocols; the WebSocket is open and the server sends `hello` first.
          headers:
            Upgrade:
              schema:
                type: string
                const: websocket
            Sec-WebSocket-Accept:
              description: The handshake answer (RFC 6455).
              schema:
                type: string
        '400':
          description: Not a WebSocket upgrade request (`not_websocket`), or the id is not UTF-8 once percent-decoded (`bad_path`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: not_websocket
                  message: "expected a WebSocket upgrade: Connection header did not include 'upgrade'"
        '403':
          description: The browser origin may not open the stream.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: forbidden_origin
                  message: this origin may not open the stream; start the server with --allow-origin to allow it
        '404':
          $ref: '#/components/responses/NoSession'
        '429':
          description: The session already has its limit of WebSocket clients (`limit_reached`), or the rate limit (`rate_limited`, with `Retry-After`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: limit_reached
                  message: session s1 already has 16 clients, the limit

  /api/v1/equilibrium:
    post:
      tags: [equilibrium]
      operationId: solveEquilibrium
      summary: Find the rest shape of a cloth
      description: |
        The static shape of the cloth a spec describes, found directly by
        minimising its total potential energy (elastic + gravitational)
        over the free particles' positions, pinned ones held: Newton's
        method with Levenberg-Marquardt regularisation, a backtracking line
        search and conjugate gradient inner solves (the energy method of
        `docs/model.md` section 8; what `telar equilibrium` writes). Drag and
        dampers do no work at rest and play no part; the spec's integrator
        and run are ignored. The answer comes once the solve ends (it runs
        off the request threads).

        A solve is a bounded job (`docs/limits.md`): at most
        `--max-equilibrium-solves` run at once (429 past it); one that runs
        for `--equilibrium-timeout` seconds stops and is answered 200 with
        the shape so far, `converged: false`, `cancelled: true` and
        `stopped: time_limit`; one whose client closes the connection stops
        within a second; at shutdown a running solve stops and is answered
        503.

        Refused with 422 `invalid_body` for a body of the wrong shape, 422
        `invalid_spec` for a spec that breaks a rule, that has a wind force
        (`spec.wind.viscosity`: the wind's force along the surface normal
        is the gradient of no potential) or that pins nothing under gravity
        (`spec.pins`), or for bad options (`tolerance`, `max_iterations`),
        and 422 `invalid_value` for a cloth over `--max-particles`
        (`spec.grid`).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/EquilibriumRequest'
            example:
              spec:
                version: 1
                grid: { nx: 15, ny: 15, spacing: 0.1, orientation: vertical }
                springs: { topology: 8, stiffness: 10000 }
                pins: { preset: top_corners }
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '200':
          description: The solve ended (see `converged`), or reached the time limit (`stopped`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EquilibriumReport'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '429':
          description: '`--max-equilibrium-solves` solves are running (`limit_reached`), or the rate limit (`rate_limited`, with `Retry-After`).'
          headers:
            Retry-After:
              description: Seconds to wait (the rate limit only).
              schema:
                type: integer
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: limit_reached
                  message: 2 equilibrium solves are running, this server's limit (--max-equilibrium-solves); try again when one ends
        '503':
          description: The server is shutting down (a running solve is stopped and answered so).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: The body has the wrong shape, the spec breaks a rule or has no rest shape this solver finds, or an option is out of range.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: invalid_spec
                  message: 'spec.wind.viscosity: must be 0 for the rest-shape solver (the wind''s force along the surface normal is the gradient of no potential), got 0.5'
                  field: spec.wind.viscosity

  /api/v1/runs:
    get:
      tags: [runs]
      operationId: listRuns
      summary: List runs, newest first
      description: |
        Every session and study from the catalogue, newest first, live or
        ended, after any number of restarts. Filters combine; a page holds
        `limit` runs (default 50, at most 500), and `next_cursor`, when not
        null, is the `cursor` of the next page. Unknown or wrong parameters
        are 422 `invalid_value` naming the parameter in `field`; a catalogue
        that cannot be read is 503 `store_unavailable`.
      parameters:
        - name: status
          in: query
          schema:
            type: string
            enum: [running, paused, finished, diverged, stopped, done, failed, cancelled, interrupted]
        - name: kind
          in: query
          schema: { type: string, enum: [session, study] }
        - name: mode
          in: query
          schema: { type: string, enum: [realtime, batch] }
        - name: since
          in: query
          description: Created at or after this UTC time (`2026-01-31` or `2026-01-31T12:00:00Z`).
          schema: { type: string }
        - name: cursor
          in: query
          description: The `next_cursor` of the previous page.
          schema: { type: string }
        - name: limit
          in: query
          schema: { type: integer, minimum: 1, maximum: 500, default: 50 }
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: A page of runs.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RunList'
        '422':
          description: A filter that is unknown or has a wrong value.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: invalid_value, field: kind, message: 'kind: "job" is neither session nor study' }
        '503':
          description: The catalogue cannot be read.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /api/v1/runs/{id}:
    parameters:
      - $ref: '#/components/parameters/RunId'
    get:
      tags: [runs]
      operationId: getRun
      summary: One run from the catalogue, with its spec
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The run.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Run'
        '404':
          description: No run with this id in the catalogue.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, field: id, message: no run s9 }
        '503':
          description: The catalogue cannot be read.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /api/v1/runs/{id}/files/{name}:
    parameters:
      - $ref: '#/components/parameters/RunId'
      - $ref: '#/components/parameters/RunFileName'
    get:
      tags: [runs]
      operationId: getRunFile
      summary: Download a file of a run
      description: |
        One of the files the run's `files` lists (a session's log,
        `session.json`, `controls.jsonl` and `hashes.csv`, and a recorded
        one's `trajectory.xyz`, `series.csv`, `summary.json`; a study's
        tables, plots and report), sent whole with `Content-Disposition: attachment;
        filename="{id}-{name}"` and a type by extension. Files are listed
        once the run has ended. Any other name is 404 (names, never paths).
      responses:
        '503':
          description: The catalogue cannot be read.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: 'The file, typed by its extension: `.csv` `text/csv`, `.xyz` `chemical/x-xyz`, `.json` `application/json`, `.jsonl` `application/jsonl`, `.svg` `image/svg+xml`, `.png` `image/png`, `.md` `text/markdown`, any other `application/octet-stream`.'
          headers:
            Content-Disposition:
              description: '`attachment; filename="{id}-{name}"`.'
              schema:
                type: string
          content:
            text/csv:
              schema:
                type: string
            chemical/x-xyz:
              schema:
                type: string
            application/json:
              schema:
                type: object
                additionalProperties: true
            application/jsonl:
              schema:
                type: string
            image/svg+xml:
              schema:
                type: string
            image/png:
              schema:
                type: string
                contentEncoding: binary
            text/markdown:
              schema:
                type: string
            application/octet-stream:
              schema:
                type: string
                contentEncoding: binary
        '404':
          description: No such run, or a name the run did not list.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, field: name, message: 'run s1 has no file "x.csv": it has no such file' }
  /api/v1/runs/{id}/cache/{name}:
    parameters:
      - $ref: '#/components/parameters/RunId'
      - name: name
        in: path
        required: true
        description: '`cloth.usda`, `cloth.glb`, `rest.obj`, `last.obj` or `frame-N.obj` (N from 0).'
        schema:
          type: string
          example: cloth.glb
    get:
      tags: [runs]
      operationId: getRunCache
      summary: A finished run's mesh cache
      description: |
        Made on request from the run's folder (its spec's triangles and
        rest shape, its `trajectory.xyz` frames), as `telar export` makes
        it: USD text with a time sample of points per frame, a binary glTF
        whose motion is a morph-target animation (at most 1000 frames), or
        an OBJ of the rest shape, the last frame or frame N. Sent with
        `Content-Disposition: attachment; filename="{id}-{name}"`. A run of
        more than 16 777 216 position values (frames x particles x 3) is
        refused (422 `too_large`).
      responses:
        '503':
          description: The catalogue cannot be read.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The cache.
          content:
            model/vnd.usda:
              schema: { type: string }
            model/gltf-binary:
              schema: { type: string, contentEncoding: binary }
            model/obj:
              schema: { type: string }
        '404':
          description: No such run, no such cache name, or no such frame.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, field: name, message: 'no cache "x.fbx": the caches are cloth.usda, cloth.glb, rest.obj, last.obj or frame-N.obj' }
        '409':
          description: The run has not ended, or its folder does not read (`not_finished`, `unreadable`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
        '422':
          description: More frames than a cache holds (`too_large`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
  /api/v1/studies:
    get:
      tags: [studies]
      operationId: listStudies
      summary: List studies
      description: |
        Every study the server keeps, oldest first: running ones, and ended
        ones (`done`, `failed`, `cancelled`) that have not been deleted or
        dropped to make room (`--max-studies-kept`).
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The studies.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StudyList'
        4XX:
          description: |
            This route has no client error of its own; like every route, a
            client error would use the Error shape.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_found, message: no such route }
    post:
      tags: [studies]
      operationId: createStudy
      summary: Start a study
      description: |
        Starts one of the built-in studies by name, or a sweep from a
        [study spec](#/components/schemas/StudySpec) (the document
        `telar study FILE` reads). Everything is checked before it starts:
        the body's shape, the built-in's name, every point of the sweep as a
        cloth spec, and the server's limits. The study then runs on a thread
        of its own (with `--study-threads` workers, one run each), writing
        `DATA_DIR/studies/{id}/`; poll `GET /api/v1/studies/{id}` for its
        progress and, once it is `done`, its findings and files.

        Refused with 422 `invalid_body` for a body of the wrong shape
        (neither or both of `builtin` and `spec`, an unknown field, a wrong
        type: `field` gives the path, e.g. `spec.repetitions`), 422
        `invalid_value` for an unknown built-in (`field` `builtin`), `quick`
        with a spec (`field` `quick`), more runs than `--max-study-runs`
        (`field` `spec.repetitions`, or `builtin`) or a cloth over
        `--max-particles` (`field` `spec.base.grid` or `spec.vary`), 422
        `invalid_spec` for a study that breaks a rule (every problem in the
        message, the first one's path, prefixed `spec.`, in `field`), 429
        `limit_reached` while `--max-studies-running` studies run (or when
        `--max-studies-kept` are kept and none has ended), and 503
        `shutting_down` once the server has begun to shut down.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CreateStudyRequest'
            examples:
              builtin:
                summary: A built-in study, shortened
                value: { builtin: forces-over-time, quick: true }
              spec:
                summary: A sweep of the spring constant, three repetitions each
                value:
                  spec:
                    version: 1
                    name: stiffness-sweep
                    title: Mean separation against K
                    base:
                      version: 1
                      grid: { nx: 10, ny: 10, spacing: 0.1, orientation: horizontal }
                      springs: { topology: 8, stiffness: 1000 }
                      damping: 1.0
                      pins: { preset: top_corners }
                      integrator: { method: beeman, dt: 1.0e-4 }
                      run: { duration: 2.0, record_interval: 0.01 }
                    vary:
                      - { parameter: springs.stiffness, symbol: K, unit: N/m, values: [1000, 3000, 10000] }
                    repetitions: 3
                    jitter: 1.0e-4
                    series: [kinetic, mean_separation]
                    seed: 7
      responses:
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '201':
          description: The study was checked and is running.
          headers:
            Location:
              description: The study's path, `/api/v1/studies/{id}`.
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StudyView'
        '400':
          $ref: '#/components/responses/MalformedJson'
        '413':
          $ref: '#/components/responses/BodyTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          description: |
            The body has the wrong shape (`invalid_body`), a value is out of
            range or over a limit (`invalid_value`), or the study breaks a
            rule (`invalid_spec`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                unknown_builtin:
                  summary: No such built-in study
                  value:
                    error:
                      code: invalid_value
                      message: 'builtin: no built-in study "nope"; one of separation-vs-k, damping-vs-kinetic-energy, forces-over-time, rest-time-vs-support'
                      field: builtin
                invalid_spec:
                  summary: A study that breaks a rule
                  value:
                    error:
                      code: invalid_spec
                      message: 'spec.repetitions: must be between 1 and 10000, got 0'
                      field: spec.repetitions
                too_many_runs:
                  summary: More runs than the server allows
                  value:
                    error:
                      code: invalid_value
                      message: "spec.repetitions: 10 points x 500 repetitions = 5000 runs, more than this server's limit of 2000 runs per study (--max-study-runs)"
                      field: spec.repetitions
        '429':
          description: |
            As many studies as the server runs at once are running, or as many
            are kept and none has ended (`limit_reached`); a quota of the token
            (`quota_exceeded`); or the rate limit (`rate_limited`, with
            `Retry-After`).
          headers:
            Retry-After:
              description: Seconds to wait (the rate limit only).
              schema:
                type: integer
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: limit_reached
                  message: 1 studies are running, this server's limit (--max-studies-running); wait for one to end or delete it
        '503':
          description: The server is shutting down and takes no new studies.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: shutting_down, message: the server is shutting down }

  /api/v1/studies/{id}:
    parameters:
      - $ref: '#/components/parameters/StudyId'
    get:
      tags: [studies]
      operationId: getStudy
      summary: Show a study
      description: Its status and progress; once `done`, its findings and files; once `failed`, why.
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The study.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StudyView'
        '404':
          $ref: '#/components/responses/NoStudy'
    delete:
      tags: [studies]
      operationId: deleteStudy
      summary: Cancel or delete a study
      description: |
        A `running` study is cancelled: runs in progress stop, the rest are
        skipped, nothing is written, and the study stays listed as
        `cancelled` (the answer waits up to 10 s for its workers to stop).
        An ended study (`done`, `failed` or `cancelled`) is removed from the
        list and its folder `DATA_DIR/studies/{id}/` is removed from disk.
        The answer is the study's view as of the deletion.
      responses:
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The study was cancelled, or removed.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/StudyView'
        '404':
          $ref: '#/components/responses/NoStudy'

  /api/v1/studies/{id}/files/{name}:
    parameters:
      - $ref: '#/components/parameters/StudyId'
      - $ref: '#/components/parameters/StudyFileName'
    get:
      tags: [studies]
      operationId: getStudyFile
      summary: Download a file of a done study
      description: |
        One of the files listed in the study's `files`, sent whole with
        `Content-Disposition: attachment; filename="{id}-{name}"` and a
        type by extension: `.csv` `text/csv`, `.svg` `image/svg+xml`,
        `.png` `image/png`, `.md` `text/markdown`, `.json`
        `application/json`. Any name the study did not list is 404 (names,
        never paths).
      responses:
        '400':
          $ref: '#/components/responses/BadPath'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '403':
          $ref: '#/components/responses/Forbidden'
        '429':
          $ref: '#/components/responses/TooMany'
        '200':
          description: The file.
          headers:
            Content-Disposition:
              description: '`attachment; filename="{id}-{name}"`, for example `attachment; filename="st1-report.md"`.'
              schema:
                type: string
          content:
            text/csv:
              schema:
                type: string
            image/svg+xml:
              schema:
                type: string
            image/png:
              schema:
                type: string
                contentEncoding: binary
            text/markdown:
              schema:
                type: string
            application/json:
              schema:
                type: object
                additionalProperties: true
        '404':
          description: No such study; a name the study did not list; a study that ended `failed` or `cancelled` (no files).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              examples:
                name:
                  summary: Not one of the study's files
                  value:
                    error:
                      code: not_found
                      message: study st1 has no file "../secret"
                      field: name
                no_study:
                  summary: No such study
                  value:
                    error: { code: not_found, message: no study st9, field: id }
        '409':
          description: The study is still running; its files are written when it is done.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error: { code: not_ready, message: study st1 is still running; its files are written when it is done }

components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: |
        An API token, `telar_<id>_<secret>` (`telar token create`), with
        `telar serve --auth tokens`. Kept hashed; shown once.
  parameters:
    RunId:
      name: id
      in: path
      required: true
      description: A run's id, session (`s3`, `a.s3`) or study (`st2`).
      schema: { type: string }
    RunFileName:
      name: name
      in: path
      required: true
      description: A name from the run's `files`.
      schema: { type: string }
    StudyId:
      name: id
      in: path
      required: true
      description: The study's id, as `POST /api/v1/studies` gave it (`st` and a number).
      schema:
        type: string
      example: st1
    StudyFileName:
      name: name
      in: path
      required: true
      description: One of the names in the study's `files`.
      schema:
        type: string
      example: report.md
    SessionId:
      name: id
      in: path
      required: true
      description: The session's id, as `POST /api/v1/sessions` gave it (`s` and a number).
      schema:
        type: string
      example: s1
    GridI:
      name: i
      in: path
      required: true
      description: Column of the particle, 0 to `nx - 1`.
      schema:
        type: integer
        minimum: 0
        maximum: 4294967295
      example: 7
    GridJ:
      name: j
      in: path
      required: true
      description: Row of the particle, 0 to `ny - 1`.
      schema:
        type: integer
        minimum: 0
        maximum: 4294967295
      example: 0
    FileName:
      name: name
      in: path
      required: true
      description: Which file of the recording.
      schema:
        type: string
        enum: [trajectory.xyz, series.csv, summary.json, session.json, controls.jsonl, hashes.csv]
      example: series.csv

  responses:
    Unauthorized:
      description: 'With `--auth tokens`: no token, a malformed `Authorization` header, or a token that is unknown, revoked or mistyped.'
      headers:
        WWW-Authenticate:
          description: '`Bearer realm="telar"`'
          schema:
            type: string
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: unauthorized, message: 'the token is not valid: unknown, revoked or mistyped' }
    Forbidden:
      description: 'A `Host` this server does not answer to, or a foreign `Origin` on a request that changes state.'
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: forbidden_origin, message: 'requests that change state or open the stream may not come from the origin "http://evil.example"; start the server with --allow-origin to allow it' }
    TooMany:
      description: 'A server limit, a quota of the token (`quota_exceeded`, `field` names it) or the rate limit (`rate_limited`, with `Retry-After`).'
      headers:
        Retry-After:
          description: Seconds to wait (the rate limit only).
          schema:
            type: integer
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          examples:
            quota:
              value:
                error: { code: quota_exceeded, field: max_sessions, message: 'this token has 1 sessions, its quota max_sessions = 1; delete one first' }
            rate:
              value:
                error: { code: rate_limited, message: 'more than 50 requests a second from this token (--rate-limit); try again in 1 s' }
    NoStudy:
      description: No such study (never started, deleted, or dropped to make room).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: not_found, message: no study st9, field: id }
    Acked:
      description: The operation took effect before step `step`.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Ack'
          example: { op: pause, step: 12400, status: paused }
    MalformedJson:
      description: |
        The body is not JSON (`malformed_json`; `field` is the path of the
        value where the syntax breaks, `body` at the top level) or could not
        be read (`bad_body`), or, on a route with path parameters, a path
        segment is not UTF-8 once percent-decoded (`bad_path`, `field` the
        parameter).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          examples:
            top_level:
              summary: Broken at the top level
              value:
                error:
                  code: malformed_json
                  message: "body: the JSON ends too early (at line 1 column 1)"
                  field: body
            nested:
              summary: Broken inside a field
              value:
                error:
                  code: malformed_json
                  message: "spec.grid: is not valid JSON: trailing comma (at line 1 column 28)"
                  field: spec.grid
    BadPath:
      description: 'A path segment is not UTF-8 once percent-decoded (`field` names the parameter), or `{i}` or `{j}` is not an integer of 0 or more (`bad_path`).'
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: bad_path
              message: 'i: must be a grid index (0 or more), got "-1"'
              field: i
    NoSession:
      description: No such session (never created, deleted, or reaped as idle).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: not_found, message: no session s9, field: id }
    SessionEnded:
      description: The session has ended (`finished`, `diverged` or `stopped`) and takes no more control.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: session_ended, message: session s2 has ended (finished) }
    BodyTooLarge:
      description: The body is over the server's limit (`--max-body-bytes`, 1 MiB by default).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: body_too_large, message: "the request body is larger than this server's limit of 1048576 bytes (--max-body-bytes)" }
    UnsupportedMediaType:
      description: 'The body was not sent as `Content-Type: application/json`.'
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: unsupported_media_type
              message: "the body must be JSON, sent with Content-Type: application/json"
    InvalidIndex:
      description: |
        The body has the wrong shape (`invalid_body`), or the particle is
        off the grid (`invalid_value`, `field` `i` or `j`).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          examples:
            off_grid:
              value:
                error:
                  code: invalid_value
                  message: "j: must be below ny = 15, got 20"
                  field: j
            missing:
              value:
                error:
                  code: invalid_body
                  message: "j: is required but missing (at line 1 column 8)"
                  field: j
    Busy:
      description: 'The session has too many control operations waiting (64; `busy`), try again shortly; or the rate limit (`rate_limited`, with `Retry-After`).'
      headers:
        Retry-After:
          description: Seconds to wait (the rate limit only).
          schema:
            type: integer
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: busy, message: "session s1 is busy: too many control operations waiting" }
    Unavailable:
      description: The session's worker did not answer within 10 s (or could not be reached).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error: { code: unavailable, message: session s1 did not answer }

  schemas:
    Error:
      type: object
      description: The one shape of every error answer.
      required: [error]
      additionalProperties: false
      properties:
        replica:
          type: string
          description: '307 `elsewhere` only: the replica that holds the id.'
        location:
          type: string
          description: '307 `elsewhere` only: the same path and query on that replica, as in `Location`.'
        error:
          type: object
          required: [code, message]
          additionalProperties: false
          properties:
            code:
              type: string
              description: Stable, machine-readable; see the table in the introduction.
              enum:
                - malformed_json
                - bad_body
                - bad_path
                - not_websocket
                - bad_request
                - unauthorized
                - forbidden_host
                - forbidden_origin
                - not_found
                - method_not_allowed
                - session_ended
                - not_ready
                - no_checkpoint
                - not_finished
                - unreadable
                - body_too_large
                - unsupported_media_type
                - invalid_body
                - invalid_spec
                - invalid_value
                - too_large
                - cannot_keep_up
                - limit_reached
                - busy
                - quota_exceeded
                - rate_limited
                - bad_peer
                - unavailable
                - store_unavailable
                - elsewhere
                - replica_gone
                - shutting_down
                - internal
            message:
              type: string
              description: For people; says what is wrong, the rule and the value found. May change between versions.
            field:
              type: string
              description: |
                Path of the offending field, when there is one: dotted for
                objects, `[n]` for array elements (`spec.grid.nx`,
                `spec.pins.points[2]`, `velocity[0]`), a path parameter's
                name (`id`, `i`, `j`, `name`; `path` for a path off the
                routes), a query parameter's name, or `body` for the body
                as a whole. For `malformed_json` it is the path of the value
                where the syntax breaks (`body` at the top level).
      example:
        error:
          code: invalid_spec
          message: "spec.integrator.dt: must be at most 1.0954e-2 s for beeman (explicit stability bound ...), got 5e-2"
          field: spec.integrator.dt

    Health:
      type: object
      required: [status]
      properties:
        status:
          type: string
          const: ok

    Ready:
      type: object
      required: [status]
      properties:
        status:
          type: string
          const: ready

    Vec3:
      type: array
      description: A vector `[x, y, z]`.
      items:
        type: number
      minItems: 3
      maxItems: 3
      example: [0.0, -9.8, 0.0]

    Mode:
      type: string
      description: |
        How a session steps. `realtime`: paced to the wall clock times
        `speed`, a frame every `1 / fps` s, until it is deleted. `batch`: as
        fast as possible for `run.duration`, a frame every
        `run.record_interval` of simulated time.
      enum: [realtime, batch]

    Status:
      type: string
      description: |
        A session's lifecycle state. `running` and `paused` are live;
        `finished` (a batch session ran its whole duration, or came to
        rest), `diverged` (a value became non-finite or a spring stretched
        past `run.divergence_stretch`) and `stopped` (deleted, idle, or
        ended by the server shutting down) are final.
      enum: [running, paused, finished, diverged, stopped]

    CreateRequest:
      type: object
      description: The body of `POST /api/v1/sessions`.
      required: [spec]
      additionalProperties: false
      properties:
        spec:
          $ref: '#/components/schemas/ClothSpec'
        mode:
          $ref: '#/components/schemas/Mode'
          default: realtime
        speed:
          type: number
          description: Realtime speed factor, simulated seconds per wall second. Above 0, at most 100. Ignored by batch sessions (but still checked).
          exclusiveMinimum: 0
          maximum: 100
          default: 1
          example: 0.5
        fps:
          type: number
          description: Realtime frames per second, 1 to 240. Ignored by batch sessions (but still checked).
          minimum: 1
          maximum: 240
          default: 60
        record:
          type: boolean
          description: |
            Write `trajectory.xyz`, `series.csv` and `summary.json` under the
            server's data directory (`DATA_DIR/sessions/{id}/`), downloadable
            from `files/{name}`: every frame of a batch session; for a
            realtime one, the first frame at or past each multiple of the
            spec's `record_interval`.
          default: false
        threads:
          type: integer
          description: 'Worker threads that step the cloth, 1 to 16 (the bits do not depend on them). Absent: by size, one below 4096 particles (a second thread costs more than it saves there) and this server''s cores, at most 16, from 4096 up. The session''s view says which.'
          minimum: 1
          maximum: 16
        strict_realtime:
          type: boolean
          description: A realtime session whose realtime estimate says it cannot keep up is refused (422 `cannot_keep_up`) instead of made with a warning.
          default: false

    RealtimeEstimate:
      type: object
      description: |
        A realtime session's estimate, made when it is created, of whether
        it keeps up: the steps a second it needs (`speed / dt`) against the
        steps a second a copy of its cloth, built from the same spec on the
        same threads, took on this server just then: stepped for about
        25 ms (25 ms more when that says it cannot keep up), the best of
        its slices of 3 ms or more. A measure of this machine under its
        load of the moment.
      required: [needed_steps_per_second, measured_steps_per_second, factor, keeps_up, threads, needed_particle_steps_per_second]
      additionalProperties: false
      properties:
        needed_steps_per_second: { type: number, description: 'speed / dt' }
        measured_steps_per_second: { type: number, description: the copy's steps a second of wall time }
        factor: { type: number, description: 'measured / needed: 1 or more keeps up, with that margin; finite (at most the largest double, for a speed that needs almost no steps)' }
        keeps_up: { type: boolean, description: factor is at least 1 }
        threads: { type: integer, minimum: 1, maximum: 16 }
        needed_particle_steps_per_second: { type: number, description: particles times needed_steps_per_second }

    ReplayRequest:
      type: object
      description: 'The body of `POST /api/v1/sessions` that replays a session from its log.'
      required: [replay]
      additionalProperties: false
      properties:
        replay:
          type: string
          description: The id of the session to replay (live or ended, with a log on this server).
        mode:
          type: string
          enum: [realtime, batch]
          description: '`batch` runs a realtime original''s frames as fast as they go; `realtime` paces them. A batch original replays as batch.'
        threads:
          type: integer
          minimum: 1
          maximum: 16
          description: Worker threads; the bits do not depend on them. Default the original's.
    ForkRequest:
      type: object
      description: 'The body of `POST /api/v1/sessions/{id}/fork`.'
      required: [at_step]
      additionalProperties: false
      properties:
        at_step:
          type: integer
          minimum: 0
          description: A step at which the original published a frame (its `hashes.csv` lists them).
        mode: { $ref: '#/components/schemas/Mode' }
        speed: { type: number, exclusiveMinimum: 0, maximum: 100 }
        fps: { type: number, minimum: 1, maximum: 240 }
        threads: { type: integer, minimum: 1, maximum: 16 }
    RestoreRequest:
      type: object
      description: 'The body of `POST /api/v1/sessions/{id}/restore`: `{}`, or settings other than the original''s.'
      additionalProperties: false
      properties:
        mode: { $ref: '#/components/schemas/Mode' }
        speed: { type: number, exclusiveMinimum: 0, maximum: 100 }
        fps: { type: number, minimum: 1, maximum: 240 }
        threads: { type: integer, minimum: 1, maximum: 16 }
    ReplayCheck:
      type: object
      description: A replay's or fork's agreement with its original, frame by frame.
      required: [expected, checked, mismatched, first_mismatch]
      properties:
        expected: { type: integer, description: 'The original''s frames (a fork: 1, its first).' }
        checked: { type: integer }
        mismatched: { type: integer, description: Frames whose step or state hash differ. }
        first_mismatch: { type: [integer, 'null'] }
    ClothSpec:
      type: object
      description: |
        A whole cloth set-up: geometry, material, forces, integrator, run
        length. The same JSON document `telar run` and `telar validate` read.
        Units are SI. Unknown fields are refused. Every number must be finite
        (JSON has no NaN or Infinity; `1e999` is refused), and dimensional
        inputs (mass, stiffness, damping, spacing, times...) are at most
        1e9 in magnitude.
        Give `grid` or `mesh`, not both.
      required: [version, springs]
      additionalProperties: false
      properties:
        version:
          type: integer
          description: Spec format version; must be 1.
          const: 1
        grid:
          $ref: '#/components/schemas/GridSpec'
        mesh:
          $ref: '#/components/schemas/MeshSpec'
        particle_mass:
          type: number
          description: Mass of every particle (every vertex of a mesh), kg. Above 0.
          exclusiveMinimum: 0
          default: 1
        springs:
          $ref: '#/components/schemas/SpringSpec'
        gravity:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Gravitational acceleration, m/s². Each component within ±1e9.
          default: [0, -9.8, 0]
        damping:
          type: number
          description: Linear damping coefficient `c` of the drag force `-c v` on every particle, kg/s. 0 or more.
          minimum: 0
          default: 0
          example: 0.99
        wind:
          $ref: '#/components/schemas/WindSpec'
        pins:
          $ref: '#/components/schemas/PinSpec'
        integrator:
          $ref: '#/components/schemas/IntegratorSpec'
        run:
          $ref: '#/components/schemas/RunSpec'
        seed:
          type: integer
          description: Seed of the random generator (ChaCha8) that drives the gusts. 0 to 2^64 - 1.
          minimum: 0
          default: 0
        obstacles:
          type: array
          description: Solid obstacles the cloth cannot enter, resolved in this order after each step. Default none.
          items:
            $ref: '#/components/schemas/ObstacleSpec'
          default: []
        self_collision:
          $ref: '#/components/schemas/SelfCollisionSpec'
        strain_limit:
          $ref: '#/components/schemas/StrainLimitSpec'
        tearing:
          $ref: '#/components/schemas/TearingSpec'
      example:
        version: 1
        grid: { nx: 15, ny: 15, spacing: 0.1, orientation: vertical }
        particle_mass: 1.0
        springs: { topology: 8, stiffness: 10000, damper: 0 }
        gravity: [0, -9.8, 0]
        damping: 0.99
        pins: { preset: top_corners }
        integrator: { method: beeman, dt: 1.0e-5 }
        run: { duration: 0.5, record_interval: 0.01 }
        seed: 1

    StrainLimitSpec:
      type: object
      description: |
        Provot's (1995) deformation constraint. After each step every spring
        longer than `(1 + tau) L0` is shortened back to that length by moving
        its free ends (pinned or dragged ends stay; two free ends share it
        half and half), in up to `iterations` sweeps; then the separating
        velocity along each spring at its limit is removed. The correction
        never adds mechanical energy; what it takes is the `dissipated_limit`
        observable. Default: off.
      additionalProperties: false
      properties:
        enabled:
          type: boolean
          description: Whether the limit acts (the block's presence turns it on).
          default: true
        structural:
          type: number
          description: Largest strain `tau` of the structural springs. Above 0, at most 10.
          exclusiveMinimum: 0
          maximum: 10
          default: 0.1
        shear:
          type: number
          description: Largest strain of the shear springs. Above 0, at most 10.
          exclusiveMinimum: 0
          maximum: 10
          default: 0.1
        bend:
          type: number
          description: Largest strain of the bend springs. Above 0, at most 10.
          exclusiveMinimum: 0
          maximum: 10
          default: 0.1
        iterations:
          type: integer
          description: Most sweeps over the springs per step, 1 to 1000 (forward and backward in turn; they stop early once no spring is over its limit).
          minimum: 1
          maximum: 1000
          default: 30

    TearingSpec:
      type: object
      description: |
        Tearing: a spring whose strain `l / L0 - 1` passes its family's
        threshold breaks until the session is reset. Broken springs leave the
        forces and the observables; triangles with a broken edge leave the
        render mesh (the stream's `topology` message). Default: off.
      required: [strain]
      additionalProperties: false
      properties:
        strain:
          type: number
          description: Breaking strain of every family unless overridden. Above 0, at most 100.
          exclusiveMinimum: 0
          maximum: 100
          example: 0.5
        structural:
          type: number
          description: Breaking strain of the structural springs instead of `strain`.
          exclusiveMinimum: 0
          maximum: 100
        shear:
          type: number
          description: Breaking strain of the shear springs instead of `strain`.
          exclusiveMinimum: 0
          maximum: 100
        bend:
          type: number
          description: Breaking strain of the bend springs instead of `strain`.
          exclusiveMinimum: 0
          maximum: 100

    GridSpec:
      type: object
      description: The rectangular particle grid.
      required: [nx, ny]
      additionalProperties: false
      properties:
        nx:
          type: integer
          description: Particles along i (columns), 1 to 2048. `nx * ny` must be at least 2 and at most 1 048 576, and at most the server's per-session limit (65 536 by default).
          minimum: 1
          maximum: 2048
          example: 15
        ny:
          type: integer
          description: Particles along j (rows), 1 to 2048.
          minimum: 1
          maximum: 2048
          example: 15
        spacing:
          type: number
          description: Rest distance between neighbouring particles, m. Above 0.
          exclusiveMinimum: 0
          default: 0.1
        orientation:
          $ref: '#/components/schemas/Orientation'

    Orientation:
      type: string
      description: |
        How the flat cloth lies at t = 0, with `s` the spacing.
        `horizontal`: particle `(i, j)` at `(i s, 0, j s)`, in the x-z plane.
        `vertical`: at `(i s, -j s, 0)`, in the x-y plane, row `j = 0` on top,
        hanging down.
      enum: [horizontal, vertical]
      default: horizontal

    SpringSpec:
      type: object
      description: |
        Spring topology and material. Structural springs join `(i ± 1, j)`
        and `(i, j ± 1)`, shear springs `(i ± 1, j ± 1)`, bend springs
        `(i ± 2, j)` and `(i, j ± 2)`.
      required: [stiffness]
      additionalProperties: false
      properties:
        topology:
          type: integer
          description: Neighbours per particle. 4 structural only; 8 structural and shear; 12 structural, shear and bend.
          enum: [4, 8, 12]
          default: 8
        stiffness:
          type: number
          description: Stiffness K of every spring family unless overridden, N/m. Above 0.
          exclusiveMinimum: 0
          example: 10000
        structural:
          type: number
          description: K of the structural springs, N/m, instead of `stiffness`. Above 0.
          exclusiveMinimum: 0
        shear:
          type: number
          description: K of the shear springs, N/m, instead of `stiffness`. Above 0.
          exclusiveMinimum: 0
        bend:
          type: number
          description: K of the bend springs, N/m, instead of `stiffness`. Above 0.
          exclusiveMinimum: 0
        damper:
          type: number
          description: Damper coefficient `kd` acting along each spring on the relative velocity of its ends, kg/s. 0 or more.
          minimum: 0
          default: 0

    WindSpec:
      type: object
      description: |
        The fluid. `viscous` (the report's): on each particle
        `F = k_f [n · (u - v)] n`, with `k_f` the viscosity, `u` the fluid
        velocity, `v` the particle's velocity and `n` the cloth's unit normal
        there. `aerodynamic`: on each triangle of area `A` and normal `n`,
        with the relative wind `w = u - v_mean`, drag
        `(rho/2) C_d A |n · w| w` and lift
        `(rho/2) C_l A (n · w) / |w| (|w|² n - (n · w) w)`, a third to each
        corner. Default: no wind.
      additionalProperties: false
      properties:
        model:
          type: string
          enum: [viscous, aerodynamic]
          default: viscous
          description: Which wind model acts. With `aerodynamic`, `viscosity` must be 0.
        air_density:
          type: number
          description: '`aerodynamic` only: air density `rho`, kg/m³. Above 0, at most 1000.'
          exclusiveMinimum: 0
          maximum: 1000
          default: 1.2
        drag_coefficient:
          type: number
          description: '`aerodynamic` only: drag coefficient `C_d`, 0 to 1000.'
          minimum: 0
          maximum: 1000
          default: 1
        lift_coefficient:
          type: number
          description: '`aerodynamic` only: lift coefficient `C_l`, 0 to 1000.'
          minimum: 0
          maximum: 1000
          default: 1
        viscosity:
          type: number
          description: Viscosity `k_f`, kg/s. 0 or more; 0 means no wind force.
          minimum: 0
          default: 0
        velocity:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Fluid velocity `u` at t = 0, m/s. With gusts, each component must lie within `±gusts.max`.
          default: [0, 0, 0]
        gusts:
          $ref: '#/components/schemas/GustSpec'

    ObstacleSpec:
      type: object
      description: |
        One solid obstacle. `shape` says which geometric fields it takes:
        plane `point`, `normal`; sphere `center`, `radius`; box `min`, `max`;
        capsule `a`, `b`, `radius`. A missing one, or one of another shape,
        is refused with its field path (e.g. `obstacles[1].radius`).
        After each step a free particle closer to the surface than
        `thickness` is moved to `thickness` outside along the normal; an
        inward velocity (relative to the obstacle) loses its normal part
        `dv_n`, and its tangential speed shrinks by `friction * dv_n`, or
        stops if smaller (Coulomb).
      required: [shape]
      additionalProperties: false
      properties:
        shape:
          type: string
          enum: [plane, sphere, box, capsule]
        point:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Plane only, required. A point of its surface at t = 0, m.
        normal:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Plane only, required. Outward normal (not zero; made unit).
        center:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Sphere only, required. Centre at t = 0, m.
        radius:
          type: number
          description: Sphere and capsule, required. Radius, m. Above 0.
          exclusiveMinimum: 0
        min:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Box only, required. Lowest corner at t = 0, m.
        max:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Box only, required. Highest corner at t = 0, m; above `min` on every axis.
        a:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Capsule only, required. One end of its axis at t = 0, m.
        b:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Capsule only, required. The other end of its axis at t = 0, m.
        thickness:
          type: number
          description: Contact distance outside the surface, m. 0 or more.
          minimum: 0
          default: 0.01
        friction:
          type: number
          description: Coulomb friction coefficient. 0 or more.
          minimum: 0
          default: 0.3
        velocity:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Constant velocity of the whole obstacle, m/s.
          default: [0, 0, 0]
      example: { shape: sphere, center: [0.75, -0.45, 0.75], radius: 0.25, thickness: 0.01, friction: 0.4 }

    SelfCollisionSpec:
      type: object
      description: |
        Self-collision, off unless given: particles that no spring joins
        repel once closer than `thickness` h, with the pair potential
        `k (h - r)² / 2` (its energy is the observable `repulsion`), found
        with a spatial hash rebuilt every step. A pair still closer than
        0.6 h after the repulsion is pushed apart to 0.6 h.
      required: [thickness, stiffness]
      additionalProperties: false
      properties:
        thickness:
          type: number
          description: Repulsion range h, m. Above 0, at most `grid.spacing`.
          exclusiveMinimum: 0
        stiffness:
          type: number
          description: Repulsion stiffness k, N/m. Above 0, at most `particle_mass / (2 dt²)`.
          exclusiveMinimum: 0

    GustSpec:
      type: object
      description: |
        Gusts: a seeded random walk of the fluid velocity. Every
        `every_steps` steps each component of `u` moves by `+step` or
        `-step` (chosen at random), clamped to `±max`. Default: a steady
        wind.
      required: [every_steps, step, max]
      additionalProperties: false
      properties:
        every_steps:
          type: integer
          description: The walk moves every this many time steps. At least 1.
          minimum: 1
          example: 1000
        step:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Size of one move per component, m/s. Each 0 or more.
          example: [0.2, 0.05, 0.3]
        max:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Symmetric bound per component, `|u_c| <= max_c`, m/s. Each 0 or more.
          example: [4.0, 1.0, 3.0]

    MeshSpec:
      type: object
      description: |
        A triangle mesh as the cloth (docs/meshes.md). One source: `obj`,
        `gltf`, `vertices` with `triangles`, or `builtin`. Structural
        springs on its edges, bending springs across its interior edges
        (unless `bending` is `none`, or `springs` gives them pair by pair).
        A bad mesh is refused naming the problem and where: a triangle
        index out of range, a degenerate or repeated triangle, an edge of
        more than two triangles, triangles wound against each other, a
        vertex in no triangle, a non-finite coordinate, an OBJ line that
        does not read. At most 1 048 576 vertices, 2 097 152 triangles,
        and 32 MiB of OBJ text or base64.
      additionalProperties: false
      properties:
        obj:
          type: string
          description: Wavefront OBJ text (`v`, `f`; `g`/`o` name vertex groups; polygons are fanned).
        gltf:
          type: string
          description: A binary glTF 2.0 file (.glb), base64; every triangle primitive, each mesh's name a group.
        vertices:
          type: array
          description: Vertex positions, m.
          items:
            $ref: '#/components/schemas/Vec3'
        triangles:
          type: array
          description: Vertex indices (0-based) of each triangle, counter-clockwise seen from the side the normal points to.
          items:
            type: array
            items: { type: integer, minimum: 0 }
            minItems: 3
            maxItems: 3
        groups:
          type: object
          description: Named vertex groups of explicit vertices, for `pins.groups`.
          additionalProperties:
            type: array
            items: { type: integer, minimum: 0 }
        builtin:
          type: string
          description: |
            A shape telar makes, in the x-z plane facing +y: `rectangle`
            (`size`, corner at the origin; groups top, corners), `disc`
            (`radius`; rim, center), `annulus` (`radius`, `inner_radius`;
            inner, outer), `rectangle_with_hole` (`size`, `inner_radius`;
            top, hole), `tube` (`radius`, `length` along -y; top, bottom),
            `panels` (a garment's front and back, `size` = hem width and
            height, in the x-y plane; front, back, front_top, back_top).
          enum: [rectangle, disc, annulus, rectangle_with_hole, tube, panels]
        size:
          type: array
          description: Width and depth (or height) of a builtin shape, m.
          items: { type: number, exclusiveMinimum: 0 }
          minItems: 2
          maxItems: 2
        radius:
          type: number
          description: Radius of a builtin disc, annulus or tube, m.
          exclusiveMinimum: 0
        inner_radius:
          type: number
          description: Inner radius of a builtin annulus, or of the hole, m.
          exclusiveMinimum: 0
        length:
          type: number
          description: Length of a builtin tube, m.
          exclusiveMinimum: 0
        spacing:
          type: number
          description: Edge length a builtin shape aims at, m. Default 0.05.
          exclusiveMinimum: 0
        transform:
          type: object
          description: Scale, then rotate (degrees about x, then y, then z), then translate.
          additionalProperties: false
          properties:
            translate: { $ref: '#/components/schemas/Vec3' }
            rotate: { $ref: '#/components/schemas/Vec3' }
            scale: { type: number, exclusiveMinimum: 0, default: 1 }
        areal_density:
          type: number
          description: Mass per area, kg/m², lumped to the vertices (a third of each triangle's area to each of its corners), instead of `particle_mass` for every vertex.
          exclusiveMinimum: 0
        bending:
          type: string
          description: '`springs`: a bend-family spring across each interior edge, between the two opposite vertices; `none`: edges only.'
          enum: [springs, none]
          default: springs
        springs:
          type: object
          description: Springs pair by pair, by family, instead of those the triangles make; rest lengths from the vertices.
          additionalProperties: false
          properties:
            structural: { $ref: '#/components/schemas/VertexPairs' }
            shear: { $ref: '#/components/schemas/VertexPairs' }
            bend: { $ref: '#/components/schemas/VertexPairs' }
      example:
        builtin: disc
        radius: 0.5
        spacing: 0.05
        transform: { translate: [0, 0.32, 0] }

    VertexPairs:
      type: array
      items:
        type: array
        items: { type: integer, minimum: 0 }
        minItems: 2
        maxItems: 2

    PinSpec:
      type: object
      description: 'Particles held fixed at t = 0, the union of what is given: on a grid a preset and explicit points; on a mesh vertices, groups, a box and a sphere. Default none.'
      additionalProperties: false
      properties:
        vertices:
          type: array
          description: Meshes only; vertex indices.
          items: { type: integer, minimum: 0 }
        groups:
          type: array
          description: Meshes only; every vertex of these named groups.
          items: { type: string }
        inside_box:
          type: object
          description: Meshes only; every vertex inside this box at t = 0 (it must hold one).
          required: [min, max]
          additionalProperties: false
          properties:
            min: { $ref: '#/components/schemas/Vec3' }
            max: { $ref: '#/components/schemas/Vec3' }
        inside_sphere:
          type: object
          description: Meshes only; every vertex inside this sphere at t = 0 (it must hold one).
          required: [center, radius]
          additionalProperties: false
          properties:
            center: { $ref: '#/components/schemas/Vec3' }
            radius: { type: number, exclusiveMinimum: 0 }
        preset:
          $ref: '#/components/schemas/PinPreset'
        points:
          type: array
          description: Explicit grid points `[i, j]`, each on the grid (`0 <= i < nx`, `0 <= j < ny`).
          items:
            type: array
            items:
              type: integer
              minimum: 0
            minItems: 2
            maxItems: 2
          default: []
          example: [[7, 0]]

    PinPreset:
      type: string
      description: |
        A named set of particles. "Top" is row `j = 0`, the upper edge of a
        vertical cloth.
        `none`; `top_edge`: the whole row `j = 0`; `top_corners`: `(0, 0)`
        and `(nx - 1, 0)`; `left_edge`: the whole column `i = 0` (a flag on
        its pole); `left_corners`: `(0, 0)` and `(0, ny - 1)`; `corners`: all
        four corners; `center`: the particle `(nx / 2, ny / 2)` (integer
        division), nearest the centre.
      enum: [none, top_edge, top_corners, left_edge, left_corners, corners, center]
      default: none

    IntegratorSpec:
      type: object
      description: Time integration. Default Beeman at dt = 1e-5 s.
      additionalProperties: false
      properties:
        method:
          $ref: '#/components/schemas/Method'
        dt:
          type: number
          description: |
            Time step, s. Above 0, and for the explicit methods at most their
            stability bound for this cloth: `limit / omega_max` with
            `omega_max = sqrt(2 k_max / m)` (`k_max` the largest stiffness sum
            at a particle) and `limit` √3 for Beeman, 2 for symplectic Euler
            and velocity Verlet, 2√2 for RK4; and `2 m / (c + k_f + 2 Σ kd)`
            with damping, wind and dampers. `implicit_euler` and `bdf2` are
            stable at any step and take up to 0.1 s. The error message gives the
            bound.
          exclusiveMinimum: 0
          default: 1.0e-5
        cg_tolerance:
          type: number
          description: |
            `implicit_euler` and `bdf2` only: the conjugate gradient solve of a step
            stops once `|r|_P <= cg_tolerance |b|_P` (residual and right-hand
            side in the Jacobi preconditioner's norm). Above 0, below 1.
          exclusiveMinimum: 0
          exclusiveMaximum: 1
          default: 1.0e-6
        cg_max_iterations:
          type: integer
          description: "`implicit_euler` and `bdf2` only: most conjugate gradient iterations per step (the step then takes the solution so far)."
          minimum: 1
          maximum: 100000
          default: 1000

    Method:
      type: string
      description: |
        The integrator. `beeman`: Beeman's predictor-corrector as the course
        report gives it (third order). `symplectic_euler`, `velocity_verlet`,
        `rk4`: the classic schemes. `implicit_euler`: linearised backward
        Euler after Baraff & Witkin (1998), one conjugate gradient solve per
        step, first order and stable at large steps (see `cg_tolerance`).
        `bdf2`: linearised BDF2 after Choi & Ko (2002), the same solve with
        the coefficient 2/3 dt and the state one step back, second order and
        stable at large steps, with far less numerical damping.
      enum: [beeman, symplectic_euler, velocity_verlet, rk4, implicit_euler, bdf2]
      default: beeman

    RunSpec:
      type: object
      description: How long to run, how often to record, and when to stop early.
      additionalProperties: false
      properties:
        duration:
          type: number
          description: |
            Simulated time a batch session runs, s. Above 0, and at most 1e10
            steps of `dt`. Realtime sessions run until deleted and ignore it.
          exclusiveMinimum: 0
          default: 1
        record_interval:
          type: number
          description: |
            Simulated time between recorded frames of a batch session, s
            (rounded to a whole number of steps). At least `dt`, and at most
            100 000 frames over `duration`. Realtime sessions publish frames
            at `fps` instead.
          exclusiveMinimum: 0
          default: 0.01
        stop_at_rest:
          type: boolean
          description: |
            End the run as soon as the cloth is at rest (see `rest`). In the
            server this applies to batch sessions; realtime ones run on.
          default: false
        rest:
          $ref: '#/components/schemas/RestSpec'
        divergence_stretch:
          type: number
          description: A spring longer than this many times its rest length means the run has diverged. Above 1.
          exclusiveMinimum: 1
          default: 1000

    RestSpec:
      type: object
      description: |
        What "at rest" means: over a window of recorded frames the kinetic
        energy per particle stays below `kinetic_per_particle` and the
        gravitational energy changes by less than `gravity_change` of its
        magnitude.
      additionalProperties: false
      properties:
        kinetic_per_particle:
          type: number
          description: Kinetic energy per particle, J. Above 0.
          exclusiveMinimum: 0
          default: 1.0e-5
        gravity_change:
          type: number
          description: Largest relative change of the gravitational energy over the window. Above 0.
          exclusiveMinimum: 0
          default: 1.0e-4
        window:
          type: number
          description: Window length, s (rounded to a whole number of recorded frames, at least one). Above 0.
          exclusiveMinimum: 0
          default: 0.2

    WindBody:
      type: object
      description: The body of `PUT .../wind`. Every field is optional; what is left out stays as it is.
      additionalProperties: false
      properties:
        velocity:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: New fluid velocity `u`, m/s; each component finite and within ±1e9, as the spec's `wind.velocity`.
          example: [3.0, 0.0, 0.5]
        viscosity:
          type: number
          description: New viscosity `k_f`, kg/s; 0 to 1e9, as the spec's `wind.viscosity`, and, for an explicit integrator, small enough that the session's step stays stable (`dt < 2 m / (c + k_f + 2 kd_max)`, `docs/model.md` section 4; past it 422 naming `viscosity`). 0 turns the wind force off.
          minimum: 0
          maximum: 1000000000
          example: 0.5
        gusts:
          type: boolean
          description: Turn the random-walk gusts on or off. Only has an effect when the spec defines `wind.gusts`.
      example: { velocity: [3.0, 0.0, 0.5], viscosity: 0.5, gusts: true }

    PinBody:
      type: object
      description: The body of `POST .../pins`.
      required: [i, j]
      additionalProperties: false
      properties:
        i:
          type: integer
          description: Column, 0 to `nx - 1`.
          minimum: 0
          maximum: 4294967295
        j:
          type: integer
          description: Row, 0 to `ny - 1`.
          minimum: 0
          maximum: 4294967295
      example: { i: 7, j: 0 }

    DragBody:
      type: object
      description: The body of `POST .../drag`.
      required: [i, j, target]
      additionalProperties: false
      properties:
        i:
          type: integer
          description: Column, 0 to `nx - 1`.
          minimum: 0
          maximum: 4294967295
        j:
          type: integer
          description: Row, 0 to `ny - 1`.
          minimum: 0
          maximum: 4294967295
        target:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Where to pull the particle, m; each component finite and within ±1e6.
      example: { i: 7, j: 14, target: [0.7, -1.0, 0.5] }

    Ack:
      type: object
      description: The answer to a control operation, once it has taken effect.
      required: [op, step, status]
      properties:
        op:
          type: string
          description: The operation.
          enum: [pause, resume, reset, wind, pin, unpin, drag, release]
        step:
          type: integer
          description: The step before which it took effect (0 after a reset).
          minimum: 0
        status:
          $ref: '#/components/schemas/Status'
      example: { op: wind, step: 48200, status: running }

    ReplicaView:
      type: object
      description: One replica of the service.
      required: [name, url, sessions, studies, ready]
      properties:
        name:
          type: [string, 'null']
          description: The replica's name, the prefix of its ids (`--replica`); null for a server alone.
        url:
          type: [string, 'null']
          description: The replica's own base URL (`--advertise-url`), or null.
        sessions:
          type: integer
          minimum: 0
          description: Sessions it holds.
        studies:
          type: integer
          minimum: 0
          description: Studies it holds.
        ready:
          type: boolean
          description: False once it has begun to shut down.

    SessionView:
      type: object
      description: 'A session as the API shows it: its settings, and its live state at the moment of the request.'
      required: [id, mode, speed, fps, threads, nx, ny, particles, clients, recording, stream, replica, url, stream_url, warnings, status, step, time, realtime_factor, steps_per_second, latest, reason, pinned]
      properties:
        id:
          type: string
          description: The session's id.
          example: s1
        realtime_estimate:
          $ref: '#/components/schemas/RealtimeEstimate'
        warnings:
          type: array
          description: What the client should know; a realtime session that its estimate says cannot keep up says so here (with the figures and what to change).
          items: { type: string }
        replay_of:
          type: string
          description: The session this one replays.
        fork_of:
          type: object
          description: The session this one was forked from, the step, and the step of the original's checkpoint (or start) it caught up from.
          properties:
            id: { type: string }
            at_step: { type: integer }
            from_step: { type: integer }
        restore_of:
          type: object
          description: The session whose checkpoint this one was restored from, and the checkpoint's step.
          properties:
            id: { type: string }
            step: { type: integer }
        replay:
          oneOf:
            - $ref: '#/components/schemas/ReplayCheck'
            - type: 'null'
        mode:
          $ref: '#/components/schemas/Mode'
        speed:
          type: number
          description: Realtime speed factor, as created.
        fps:
          type: number
          description: Realtime frames per second, as created.
        threads:
          type: integer
          description: The worker threads it steps on, as asked or, when the request named none, chosen by its size.
          minimum: 1
          maximum: 16
        nx:
          type: integer
          description: Particles along i.
        ny:
          type: integer
          description: Particles along j.
        particles:
          type: integer
          description: '`nx * ny`.'
        clients:
          type: integer
          description: WebSocket clients connected now.
        recording:
          type: boolean
          description: Whether the session records its files.
        stream:
          type: string
          description: Path of the session's WebSocket stream.
          example: /api/v1/sessions/s1/stream
        replica:
          type: [string, 'null']
          description: The replica that holds the session (`--replica`); null for a server alone.
        url:
          type: [string, 'null']
          description: The session's absolute URL on its replica, when the replica advertises its address (`--advertise-url`); else null.
        stream_url:
          type: [string, 'null']
          description: The stream's absolute URL (`ws://` or `wss://`) on its replica, when the replica advertises its address; else null.
        status:
          $ref: '#/components/schemas/Status'
        step:
          type: integer
          description: Step of the latest published frame.
          minimum: 0
        time:
          type: number
          description: Simulated time of the latest published frame, s.
        realtime_factor:
          type: number
          description: Simulated seconds per wall second over the last second or so (0 until measured, and while paused it keeps its last value).
        steps_per_second:
          type: number
          description: Time steps per wall second over the last second or so.
        latest:
          description: Observables of the latest published frame (null before the first).
          oneOf:
            - $ref: '#/components/schemas/Observables'
            - type: 'null'
        reason:
          type: [string, 'null']
          description: Why the session ended (`stopped`, the divergence, ...); null while live or when there is nothing to say.
        pinned:
          type: array
          description: Flat indices `j * nx + i` of the particles held fixed now, ascending.
          items:
            type: integer
            minimum: 0
      example:
        id: s1
        mode: realtime
        speed: 0.5
        fps: 30
        nx: 15
        ny: 15
        particles: 225
        clients: 1
        recording: false
        stream: /api/v1/sessions/s1/stream
        replica: null
        url: null
        stream_url: null
        status: running
        step: 48200
        time: 0.482
        realtime_factor: 0.5
        steps_per_second: 50000
        latest:
          step: 48200
          time: 0.482
          kinetic: 1.92
          elastic: 3.41
          gravitational: -14.7
          mechanical: -9.37
          dissipated_drag: 9.37
          dissipated_damper: 0
          wind_work: 0
          dissipated_limit: 0
          dissipated_tearing: 0
          energy_balance: 0.0
          mean_separation: 0.1003
          max_strain: 0.0121
          strain_p95: 0.0094
          broken_springs: 0
          cg_iterations: 0
          force_internal: [0.0, 2150.2, 0.0]
          force_external: [0.0, -2181.1, 0.3]
          force_net: [0.0, -30.9, 0.3]
          pin_reaction: [0.0, 24.1, 0.0]
          wind_velocity: [0.0, 0.0, 0.0]
        reason: null
        pinned: [0, 14]

    SessionList:
      type: object
      description: The answer of `GET /api/v1/sessions`.
      required: [sessions]
      properties:
        sessions:
          type: array
          description: Every session, oldest first.
          items:
            $ref: '#/components/schemas/SessionView'

    Deleted:
      type: object
      description: The answer of `DELETE /api/v1/sessions/{id}`.
      required: [id, status, step]
      properties:
        id:
          type: string
          description: The deleted session's id.
        status:
          description: The final status, or `stopping` (a 202) while its worker stops.
          oneOf:
            - $ref: '#/components/schemas/Status'
            - type: string
              enum: [stopping]
        step:
          type: integer
          description: The last step it reached.
          minimum: 0

    Frame:
      type: object
      description: The answer of `GET .../frame`. Positions and strain energy are single precision, as in the binary frame.
      required: [step, time, positions, strain_energy, observables, state_hash]
      properties:
        state_hash:
          type: string
          description: 64-bit FNV-1a (a whole f64 at a time) of every position and velocity, bit for bit, in 16 hex digits; a replay's frame has its original's.
          example: 9f1c0a4b5e6d7c8a
        step:
          type: integer
          description: The frame's step.
          minimum: 0
        time:
          type: number
          description: Simulated time, s.
        positions:
          type: array
          description: '`[x, y, z]` of every particle, m, in flat index order (`j * nx + i`).'
          items:
            $ref: '#/components/schemas/Vec3'
        strain_energy:
          type: array
          description: Each particle's share of the elastic energy (half of each of its springs'), J, in flat index order; the shares add up to `observables.elastic`.
          items:
            type: number
        observables:
          $ref: '#/components/schemas/Observables'
      example:
        step: 0
        time: 0
        positions: [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]]
        strain_energy: [0.0, 0.0]
        observables:
          step: 0
          time: 0
          kinetic: 0
          elastic: 0
          gravitational: 0
          mechanical: 0
          dissipated_drag: 0
          dissipated_damper: 0
          wind_work: 0
          dissipated_limit: 0
          dissipated_tearing: 0
          energy_balance: 0
          mean_separation: 0.1
          max_strain: 0
          strain_p95: 0
          broken_springs: 0
          cg_iterations: 0
          force_internal: [0.0, 0.0, 0.0]
          force_external: [0.0, -9.8, 0.0]
          force_net: [0.0, -9.8, 0.0]
          pin_reaction: [0.0, 9.8, 0.0]
          wind_velocity: [0.0, 0.0, 0.0]

    Observables:
      type: object
      description: |
        The scalar observables of one frame. Energies in J, forces in N.
        "Free" particles are those not pinned. These are also the columns of
        `series.csv`, with vectors split into `_x`, `_y`, `_z`.
      required:
        - step
        - time
        - kinetic
        - elastic
        - gravitational
        - mechanical
        - dissipated_drag
        - dissipated_damper
        - wind_work
        - dissipated_limit
        - dissipated_tearing
        - energy_balance
        - mean_separation
        - max_strain
        - strain_p95
        - broken_springs
        - cg_iterations
        - force_internal
        - force_external
        - force_net
        - pin_reaction
        - wind_velocity
        - repulsion
        - dissipated_contact
        - contacts
        - self_pairs
      properties:
        step:
          type: integer
          description: Time step index.
          minimum: 0
        time:
          type: number
          description: Simulated time, s.
        kinetic:
          type: number
          description: Kinetic energy `Σ m v² / 2` of the free particles, J.
        elastic:
          type: number
          description: Elastic energy `Σ_springs K (l - L0)² / 2`, J.
        gravitational:
          type: number
          description: Gravitational energy `-Σ m g · (x - x0)` of the free particles, J; zero at the start.
        mechanical:
          type: number
          description: kinetic + elastic + gravitational + repulsion, J.
        dissipated_drag:
          type: number
          description: Energy taken by linear damping so far, `∫ c v² dt`, J.
        dissipated_damper:
          type: number
          description: Energy taken by the spring dampers so far, J.
        wind_work:
          type: number
          description: Work done on the cloth by the wind so far, `∫ F_wind · v dt`, J.
        dissipated_limit:
          type: number
          description: Mechanical energy taken by the strain limit's corrections so far, J (0 without `strain_limit`).
        dissipated_tearing:
          type: number
          description: Elastic energy the springs held when they broke, so far, J (0 without `tearing`).
        energy_balance:
          type: number
          description: mechanical + dissipated (drag, dampers, strain limit, tearing) - wind work, J; stays zero (to the integrator's error) while the books balance. Drag handles and live pin changes move it.
        mean_separation:
          type: number
          description: Mean current length of the structural springs, m.
        max_strain:
          type: number
          description: Largest `l / L0 - 1` over the intact springs (dimensionless).
        strain_p95:
          type: number
          description: 95th percentile (nearest rank) of `l / L0 - 1` over the intact springs.
        broken_springs:
          type: integer
          description: Springs broken so far (`tearing`); 0 without it.
          minimum: 0
        cg_iterations:
          type: integer
          description: Conjugate gradient iterations of the last step (`implicit_euler`, `bdf2`; 0 for the explicit methods).
          minimum: 0
        force_internal:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Sum of the spring forces on the free particles, N.
        force_external:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Sum of gravity, drag, wind and drag handles on the free particles, N.
        force_net:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: internal + external, `Σ m a` over the free particles, N.
        pin_reaction:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Total force the pins exert on the cloth, N.
        wind_velocity:
          allOf:
            - $ref: '#/components/schemas/Vec3'
          description: Fluid velocity now, m/s (moves with the gusts).
        repulsion:
          type: number
          description: Self-collision repulsion energy `Σ k (h - r)² / 2` over the pairs in range, J; part of mechanical. 0 without self-collision.
        dissipated_contact:
          type: number
          description: Kinetic energy taken by contact so far (obstacles and the self-collision safety net), J; part of the energy balance.
        contacts:
          type: integer
          description: Particles that touched an obstacle at the last step.
          minimum: 0
        self_pairs:
          type: integer
          description: Particle pairs closer than the self-collision thickness at the last step.
          minimum: 0

    EquilibriumRequest:
      type: object
      required: [spec]
      additionalProperties: false
      properties:
        spec:
          $ref: '#/components/schemas/ClothSpec'
        tolerance:
          type: number
          description: Largest net force left on a free particle, N. Default 1e-9 of one particle's weight (1e-9 N without gravity).
          exclusiveMinimum: 0
        max_iterations:
          type: integer
          description: Most Newton iterations.
          minimum: 1
          maximum: 100000
          default: 500

    EquilibriumReport:
      type: object
      description: What `equilibrium.json` holds, and the shape.
      required: [spec, converged, cancelled, iterations, cg_iterations, residual, tolerance, energy, mean_separation, max_strain, particles, pinned, wall_time, xyz]
      properties:
        spec:
          $ref: '#/components/schemas/ClothSpec'
        converged:
          type: boolean
          description: The largest net force on a free particle is within `tolerance`.
        cancelled:
          type: boolean
          description: Stopped from outside before it ended (see `stopped`); the shape is the one reached so far.
        stopped:
          type: string
          enum: [time_limit]
          description: Present when the server stopped the solve; `time_limit` after `--equilibrium-timeout` seconds.
        iterations:
          type: integer
          description: Newton iterations.
        cg_iterations:
          type: integer
          description: Conjugate gradient iterations over all Newton iterations.
        residual:
          type: number
          description: Largest net force on a free particle, N.
        tolerance:
          type: number
          description: The tolerance the solve was held to, N.
        energy:
          type: object
          description: Energies of the shape, J.
          required: [elastic, elastic_structural, elastic_shear, elastic_bend, gravitational, total]
          properties:
            elastic: { type: number, description: "All springs: `Σ K (l - L0)² / 2`." }
            elastic_structural: { type: number }
            elastic_shear: { type: number }
            elastic_bend: { type: number }
            gravitational: { type: number, description: "`-Σ m g · (x - x0)` over the free particles, zero in the initial shape." }
            total: { type: number, description: elastic + gravitational, the energy minimised. }
        mean_separation:
          type: number
          description: Mean length of the structural springs, m.
        max_strain:
          type: number
          description: Largest `l / L0 - 1` over all springs.
        particles:
          type: integer
        pinned:
          type: integer
        wall_time:
          type: number
          description: Seconds the solve took.
        xyz:
          type: string
          description: The shape as one extended XYZ frame (as `equilibrium.xyz`; velocities zero).

    CreateStudyRequest:
      type: object
      description: 'The body of `POST /api/v1/studies`: exactly one of `builtin` and `spec`.'
      additionalProperties: false
      properties:
        builtin:
          type: string
          description: One of the built-in studies (the report's four).
          enum: [separation-vs-k, damping-vs-kinetic-energy, forces-over-time, rest-time-vs-support]
        quick:
          type: boolean
          description: With `builtin` only, the shortened version (fewer and shorter runs).
          default: false
        spec:
          $ref: '#/components/schemas/StudySpec'
        placement:
          type: string
          enum: [local, cluster]
          default: local
          description: |
            Where the runs are run: on this server's study threads, or as
            a Kubernetes Indexed Job on the cluster this server was
            started for (`telar serve --cluster-image ...`; docs/deploy.md).
            `cluster` on a server without one: 422, field `placement`.
        slices:
          type: integer
          minimum: 1
          maximum: 256
          description: |
            With `placement: cluster` only: the Job's slices, one pod each
            (default the server's `--cluster-slices`, cut to the runs); at
            most one a run to be run, else 422 with field `slices`.
      oneOf:
        - required: [builtin]
        - required: [spec]

    StudySpec:
      type: object
      description: |
        A sweep: a base cloth, the parameters to vary (their cartesian
        product), how many repetitions per point and how they differ, and
        what to record. The document `telar study FILE` reads.
      required: [version, name, base]
      additionalProperties: false
      properties:
        version:
          type: integer
          const: 1
        name:
          type: string
          description: Short name (1 to 64 letters, digits, `-` or `_`).
          pattern: '^[A-Za-z0-9_-]{1,64}$'
        title:
          type: string
          description: One line on what the study asks.
          default: ''
        base:
          $ref: '#/components/schemas/ClothSpec'
        vary:
          type: array
          description: Parameters to vary; empty for one point.
          items:
            $ref: '#/components/schemas/StudyVary'
          default: []
        repetitions:
          type: integer
          description: Runs per point, each with its own seed (1 to 10 000 runs in all, and at most `--max-study-runs` over REST).
          minimum: 1
          default: 1
        jitter:
          type: number
          description: Amplitude of a uniform random offset of every free particle's initial position, m (at most a quarter of `grid.spacing`).
          minimum: 0
          default: 0
        random_pins:
          description: Pin a random choice of particles on one edge instead of `base.pins`, drawn per repetition.
          type: object
          additionalProperties: false
          properties:
            edge:
              type: string
              enum: [top, left]
              default: top
            count:
              type: integer
              minimum: 1
              default: 1
        series:
          type: array
          description: Observables recorded as series over time (names of the `series.csv` columns of a run).
          items:
            type: string
          default: [kinetic, elastic, gravitational, mean_separation]
        seed:
          type: integer
          description: Seed of the study; runs derive theirs from it.
          minimum: 0
          default: 0

    StudyVary:
      type: object
      description: One swept parameter; give `values` or `range`.
      required: [parameter]
      additionalProperties: false
      properties:
        parameter:
          type: string
          description: Dotted path into the cloth spec (`springs.stiffness`, `damping`, `integrator.dt`, `grid.nx`) or `random_pins.count`.
          example: springs.stiffness
        symbol:
          type: string
          description: Short symbol for legends and column names (default the path).
        unit:
          type: string
          description: Unit for legends.
        values:
          type: array
          items:
            type: [number, string]
        range:
          type: object
          required: [from, to, count]
          additionalProperties: false
          properties:
            from:
              type: number
            to:
              type: number
            count:
              type: integer
              minimum: 1
              maximum: 1000
            log:
              type: boolean
              default: false
            integer:
              type: boolean
              default: false

    StudyStatus:
      type: string
      description: '`running`, then `done` (files written), `failed` (see `error`) or `cancelled` (by `DELETE` or shutdown; nothing written).'
      enum: [running, done, failed, cancelled]

    Finding:
      type: object
      description: One of the report's claims, what this study measured, and the verdict.
      required: [claim, measured, holds]
      properties:
        claim:
          type: string
        measured:
          type: string
          description: What was measured, with numbers (Markdown).
        holds:
          type: boolean

    StudyView:
      type: object
      description: A study as the API shows it.
      required: [id, name, title, status, progress, created, threads, placement]
      properties:
        id:
          type: string
          example: st1
        name:
          type: string
          description: The study's name (its spec's `name`).
          example: forces-over-time
        title:
          type: string
        status:
          $ref: '#/components/schemas/StudyStatus'
        progress:
          type: object
          required: [fraction, runs_done, runs_total]
          properties:
            fraction:
              type: number
              description: Steps done over all steps, 0 to 1.
              minimum: 0
              maximum: 1
            runs_done:
              type: integer
            runs_total:
              type: integer
        created:
          type: string
          format: date-time
          description: When it started, UTC.
        threads:
          type: integer
          description: Worker threads it runs on (on this server).
        placement:
          type: string
          enum: [local, cluster]
          description: Where its runs are run.
        cluster:
          type: object
          description: Its Kubernetes Job, when placed on the cluster.
          required: [job, namespace, slices]
          additionalProperties: false
          properties:
            job: { type: string, description: The Job's name, example: telar-study-st1 }
            namespace: { type: string }
            slices: { type: integer, minimum: 1, description: The Job's completions, one pod each }
        runs:
          type: integer
          description: Once done, runs completed.
        diverged:
          type: integer
          description: Once done, runs that diverged.
        wall_time:
          type: number
          description: Once done, wall time of the study, s.
        findings:
          type: array
          description: Once done, the built-in's checked findings (empty for a spec's sweep).
          items:
            $ref: '#/components/schemas/Finding'
        files:
          type: object
          description: Once done, each file's name and its download path.
          additionalProperties:
            type: string
          example:
            report.md: /api/v1/studies/st1/files/report.md
            runs.csv: /api/v1/studies/st1/files/runs.csv
        error:
          type: string
          description: Once failed, why.
      example:
        id: st1
        name: forces-over-time
        title: Total force on the cloth per axis while it falls and swings
        status: done
        progress: { fraction: 1.0, runs_done: 1, runs_total: 1 }
        created: '2025-01-31T12:00:00Z'
        threads: 16
        runs: 1
        diverged: 0
        wall_time: 0.9
        findings:
          - claim: The net force oscillates and dies out as the cloth comes to rest.
            measured: ...
            holds: true
        files:
          report.md: /api/v1/studies/st1/files/report.md
          series_force_net_y.csv: /api/v1/studies/st1/files/series_force_net_y.csv

    RunList:
      type: object
      description: The answer of `GET /api/v1/runs`.
      required: [runs, next_cursor]
      properties:
        runs:
          type: array
          items:
            $ref: '#/components/schemas/Run'
        next_cursor:
          type: [string, 'null']
          description: The `cursor` of the next page; null on the last.
    Run:
      type: object
      description: |
        A session or study as the catalogue keeps it. `spec` only in `GET
        /api/v1/runs/{id}`.
      required: [id, kind, name, status, created, replica, files]
      properties:
        id: { type: string }
        kind: { type: string, enum: [session, study] }
        mode: { type: string, enum: [realtime, batch], description: A session's mode. }
        name: { type: string, description: A study's name; empty for a session. }
        status:
          type: string
          description: |
            `running` until it ends (`paused` for a session paused now, as its
            replica sees it); then a session's `finished`, `diverged`
            or `stopped`, a study's `done`, `failed` or `cancelled`, or
            `interrupted` when its server stopped (a crash) before it ended
            (a study is then resumed by the next start of its replica, under
            its own id: `running` again, its finished runs kept).
        created: { type: string, description: RFC 3339, UTC. }
        ended: { type: string, description: RFC 3339, UTC. }
        replica: { type: string, description: The replica that ran it; empty for a lone server. }
        observables:
          type: object
          additionalProperties: true
          description: A session's last observables; a study's runs, diverged, wall_time and findings.
        error: { type: string }
        files:
          type: object
          additionalProperties: { type: string }
          description: Each file's name and the URL that downloads it.
        spec:
          type: object
          additionalProperties: true
          description: The cloth spec of a session, the study spec of a study.
    StudyList:
      type: object
      description: The answer of `GET /api/v1/studies`.
      required: [studies]
      properties:
        studies:
          type: array
          items:
            $ref: '#/components/schemas/StudyView'
