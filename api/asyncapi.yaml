asyncapi: 3.0.0

info:
  title: telar session stream
  version: 0.1.0
  description: |
    The WebSocket stream of a telar session (protocol version 1): the
    machine-readable contract of [`stream.md`](stream.md), which explains it
    in prose. The REST API that creates and controls sessions is
    [`openapi.yaml`](openapi.yaml).

    This document describes **the server** (`telar serve`): its `send`
    operations are what a client receives, its `receive` operations what a
    client may send.

    - Text messages are UTF-8 JSON objects whose `type` names the message.
      A client should ignore a `type` it does not know, and fields it does
      not know; every message listed here has all its fields in its schema.
    - Binary messages are frames (the `frame` message, layout in its
      `x-layout`), sent only by the server.
    - Units are SI: m, s, kg, N, J. Grid point `(i, j)` is column `i` and row
      `j`; its **flat index** is `j * nx + i` (a triangle mesh is one row:
      vertex `k` is `(k, 0)`).

    Order on connecting: `hello`, then the session's latest frame (binary
    frame and `observables`, as subscribed), then each new frame, event and
    reply as it happens. When the session ends the client gets its last
    frame, a `status` with the final status and the close (1000). Close
    codes and reasons are in the channel's `x-close-codes`, the HTTP
    answers that refuse an upgrade in its `x-upgrade-errors`.
  license:
    name: MIT OR Apache-2.0

defaultContentType: application/json

servers:
  local:
    host: 127.0.0.1:8080
    protocol: ws
    description: |
      `telar serve` on its default address (`--addr`), without auth
      (`--auth none`, loopback only).
  secured:
    host: '{host}'
    protocol: wss
    description: |
      `telar serve --auth tokens` behind a TLS proxy. The upgrade carries
      either `Authorization: Bearer <token>` (programs) or a single-use
      `?ticket=` from `POST /api/v1/sessions/{id}/ticket` (browsers, which
      cannot set headers on an upgrade).
    variables:
      host:
        default: telar.example.org
        description: The proxy's host name and port.
    security:
      - $ref: '#/components/securitySchemes/bearer'
      - $ref: '#/components/securitySchemes/ticket'

channels:
  stream:
    address: /api/v1/sessions/{id}/stream
    title: Session stream
    summary: The live frames, events and controls of one session.
    description: |
      `GET /api/v1/sessions/{id}/stream` with a WebSocket upgrade (the path
      is also the `stream` field of the session's JSON). The query string is
      read for `ticket` only, and only by a server run with `--auth tokens`
      when the upgrade has no `Authorization` header; any other query
      parameter is ignored (frames and fields are chosen with a `subscribe`
      message, not in the URL).

      A session takes at most `--max-clients` clients at once (16 by
      default). A client message may be at most `--max-ws-message-bytes`
      (64 KiB by default). The server pings every client every
      `--ws-ping-interval` s (20) with an 8-byte payload and expects the pong,
      and each message to be taken by the client's socket, within
      `--ws-send-timeout` s (10).

      Every close the server starts has a code and a reason of at most 123
      bytes (`x-close-codes`). A client may close at any time, with any code:
      the server answers with the same code and reason (1002 `Protocol
      violation` for a code that may not be sent).
    parameters:
      id:
        description: |
          The session's id as `POST /api/v1/sessions` gave it: `s` and a
          number (`s1`), or on a named replica `NAME.s` and a number
          (`web-0.s3`).
        examples:
          - s1
          - web-0.s3
    messages:
      hello:
        $ref: '#/components/messages/hello'
      frame:
        $ref: '#/components/messages/frame'
      observables:
        $ref: '#/components/messages/observables'
      status:
        $ref: '#/components/messages/status'
      applied:
        $ref: '#/components/messages/applied'
      pinned:
        $ref: '#/components/messages/pinned'
      topology:
        $ref: '#/components/messages/topology'
      subscribed:
        $ref: '#/components/messages/subscribed'
      ack:
        $ref: '#/components/messages/ack'
      error:
        $ref: '#/components/messages/error'
      subscribe:
        $ref: '#/components/messages/subscribe'
      control:
        $ref: '#/components/messages/control'
    bindings:
      ws:
        method: GET
        query:
          type: object
          description: Query parameters of the upgrade; all but `ticket` are ignored.
          properties:
            ticket:
              type: string
              description: |
                With `--auth tokens` and no `Authorization` header: a ticket
                from `POST /api/v1/sessions/{id}/ticket` (48 hex digits). It
                opens this session's stream once, within 30 s of being
                issued, for the token that asked for it; used, expired or for
                another session it is 401.
              pattern: '^[0-9a-f]{48}$'
        headers:
          type: object
          description: Request headers of the upgrade that the server reads besides the WebSocket ones.
          properties:
            Authorization:
              type: string
              description: '`Bearer <token>`, with `--auth tokens` (programs).'
              pattern: '^[Bb][Ee][Aa][Rr][Ee][Rr] .+$'
            Origin:
              type: string
              description: |
                A browser's origin. None (a program) is always let in; a
                browser's is let in when it is the server's own origin
                (`http://` or `https://` followed by exactly the `Host`
                header) or one of `--allow-origin` (or that list holds `*`).
                Any other origin, `null` included, gets 403.
        bindingVersion: 0.1.0
    x-close-codes:
      - code: 1000
        reason: session ended
        reason_pattern: '^session ended$'
        when: The session ended (finished, diverged, deleted, stopped as idle); its last frame and a `status` with the final status come first.
      - code: 1001
        reason: server shutting down
        reason_pattern: '^server shutting down$'
        when: The server is shutting down (SIGINT or SIGTERM).
      - code: 1002
        reason: 'protocol error: ...'
        reason_pattern: '^protocol error: .+$'
        when: The client broke the WebSocket framing rules (RFC 6455), for example an unmasked frame or a reserved bit set.
      - code: 1002
        reason: Protocol violation
        reason_pattern: '^Protocol violation$'
        when: The client's close frame has a code that may not be sent.
      - code: 1007
        reason: text message is not valid UTF-8
        reason_pattern: '^text message is not valid UTF-8$'
        when: A text message (whole or fragmented) that is not UTF-8.
      - code: 1008
        reason: the client took no message for N s
        reason_pattern: '^the client took no message for [0-9.]+ s$'
        when: The client's socket took no message within `--ws-send-timeout`.
      - code: 1008
        reason: no pong within N s of a ping
        reason_pattern: '^no pong within [0-9.]+ s of a ping$'
        when: The client did not answer the server's ping within `--ws-send-timeout`.
      - code: 1009
        reason: message of N bytes is over the limit of L
        reason_pattern: '^message of [0-9]+ bytes( or more)? is over the limit of [0-9]+$'
        when: A client message over `--max-ws-message-bytes`, whole or in fragments (past four times the limit the server stops reading it, and says "or more").
    x-upgrade-errors:
      description: |
        HTTP answers that refuse the upgrade, before any WebSocket exists,
        with a body of the `UpgradeError` schema. They are checked in the
        order listed: the first that applies is the answer.
      schema:
        $ref: '#/components/schemas/UpgradeError'
      errors:
        - status: 503
          code: limit_reached
          when: The server has `--max-connections` connections open (the connection is closed after this answer).
        - status: 403
          code: forbidden_host
          when: The `Host` is not a name this server answers to (`--allow-host`).
        - status: 403
          code: forbidden_origin
          when: The browser's `Origin` may not open the stream.
        - status: 400
          code: bad_path
          when: The path segment `{id}` is not UTF-8 once percent-decoded.
        - status: 307
          code: elsewhere
          when: The id names another replica; `Location` (and the body's `location`) is the same path and query there.
        - status: 404
          code: replica_gone
          when: The id names a replica that no longer answers.
        - status: 429
          code: rate_limited
          when: More than `--rate-limit` requests a second from this address or token (with `Retry-After`).
        - status: 401
          code: unauthorized
          when: With `--auth tokens`, no token and no ticket, or a bad one.
        - status: 503
          code: store_unavailable
          when: With `--auth tokens`, the run store that holds the tokens cannot be read.
        - status: 404
          code: not_found
          when: There is no session `{id}`, or it is another token's (`field` is `id`).
        - status: 400
          code: not_websocket
          when: The request is not a WebSocket upgrade.
        - status: 429
          code: limit_reached
          when: The session already has `--max-clients` clients.

operations:
  sendHello:
    action: send
    title: Greet
    summary: The first message of every connection.
    channel:
      $ref: '#/channels/stream'
    messages:
      - $ref: '#/channels/stream/messages/hello'
  sendFrame:
    action: send
    title: Publish a frame
    summary: |
      For each frame the session publishes (and that the subscription lets
      through), the binary frame (if the subscription has `positions` or
      `strain_energy`) and then its `observables` (if it has `observables`).
    channel:
      $ref: '#/channels/stream'
    messages:
      - $ref: '#/channels/stream/messages/frame'
      - $ref: '#/channels/stream/messages/observables'
  sendEvent:
    action: send
    title: Tell of a change
    summary: |
      Changes of the session, whoever caused them, in order (from a queue of
      256 per client; a client that falls further behind gets an `error`
      with code `lagged`).
    channel:
      $ref: '#/channels/stream'
    messages:
      - $ref: '#/channels/stream/messages/status'
      - $ref: '#/channels/stream/messages/applied'
      - $ref: '#/channels/stream/messages/pinned'
      - $ref: '#/channels/stream/messages/topology'
      - $ref: '#/channels/stream/messages/error'
  receiveSubscribe:
    action: receive
    title: Subscribe
    summary: Choose which frames and which parts of them this client receives.
    channel:
      $ref: '#/channels/stream'
    messages:
      - $ref: '#/channels/stream/messages/subscribe'
    reply:
      channel:
        $ref: '#/channels/stream'
      messages:
        - $ref: '#/channels/stream/messages/subscribed'
        - $ref: '#/channels/stream/messages/error'
  receiveControl:
    action: receive
    title: Control
    summary: A live control operation, the same as the REST control routes.
    description: |
      Applied between two steps. Once it has taken effect the client gets
      its `ack`, and every client of the session gets an `applied` message
      (and `pinned` or `status` where the operation changed those); the
      order between the `ack` and the `applied` is not fixed. A failed
      operation gets an `error` carrying the message's `id`, and no one
      hears an `applied`.
    channel:
      $ref: '#/channels/stream'
    messages:
      - $ref: '#/channels/stream/messages/control'
    reply:
      channel:
        $ref: '#/channels/stream'
      messages:
        - $ref: '#/channels/stream/messages/ack'
        - $ref: '#/channels/stream/messages/error'

components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: '`Authorization: Bearer <token>` on the upgrade, as on every REST route (`--auth tokens`).'
    ticket:
      type: httpApiKey
      name: ticket
      in: query
      description: A single-use ticket from `POST /api/v1/sessions/{id}/ticket`, for browsers (`--auth tokens`).

  messages:
    hello:
      name: hello
      title: Hello
      summary: What the session is, sent once on connecting.
      payload:
        $ref: '#/components/schemas/Hello'
      examples:
        - name: hanging
          payload:
            type: hello
            protocol: 1
            session: s1
            mode: realtime
            grid: { nx: 2, ny: 2 }
            particles: 4
            extent: 0.1
            triangles: [0, 2, 3, 0, 3, 1]
            pinned: [2, 3]
            broken_springs: 0
            status: running
            step: 0
            spec: { version: 1, grid: { nx: 2, ny: 2, spacing: 0.1, orientation: vertical }, springs: { topology: 8, stiffness: 10000 } }
            frame: { magic: TLRF, version: 1, header_bytes: 28 }

    frame:
      name: frame
      title: Binary frame
      summary: The particles' positions and strain energy at one published frame.
      contentType: application/octet-stream
      description: |
        One binary WebSocket message per published frame, while the
        subscription has `positions` or `strain_energy` (with neither, none
        is sent); its `observables` message follows it. All numbers are
        **little-endian**. With `n` the particle count (`hello.particles`):

        | offset | size (bytes) | type | field |
        |---|---|---|---|
        | 0 | 4 | 4 ASCII bytes | magic `"TLRF"` (`54 4C 52 46`) |
        | 4 | 2 | u16 | frame format version: 1 |
        | 6 | 2 | u16 | `fields`: bit 0 (1) positions, bit 1 (2) strain energy; bits 2 to 15 reserved, 0 |
        | 8 | 8 | u64 | step |
        | 16 | 8 | f64 | simulated time, s |
        | 24 | 4 | u32 | particle count `n` (always the session's, whichever fields are present) |
        | 28 | 12 n | f32 × 3n | positions, m: `x, y, z` of particle 0, then particle 1, ..., in flat index order; only if bit 0 is set |
        | 28 + 12 n·b0 | 4 n | f32 × n | strain energy per particle, J, in flat index order; only if bit 1 is set |

        `b0` is 1 when bit 0 is set, else 0; the message is exactly
        `28 + 12 n·b0 + 4 n·b1` bytes long, and both arrays start at
        offsets that are multiples of 4. The step and time are those of the
        `observables` message that follows. A particle's strain energy is
        half of each of its springs' elastic energy, so the shares add up to
        the frame's `elastic` observable. A client must check the magic and
        the version and refuse a frame it does not know.

        `x-layout` gives the same layout for programs: `header` (each field's
        name, offset, size and type), then `blocks`, each present when its
        `bit` of `fields` is set, laid one after the other from
        `header_bytes` in the order listed, each `bytes_per_particle * n`
        bytes of `type`.
      payload:
        type: string
        format: binary
        description: The frame's bytes, laid out as `x-layout` says.
      x-layout:
        endianness: little
        header_bytes: 28
        header:
          - { name: magic, offset: 0, size: 4, type: bytes, value: TLRF, description: 'The ASCII bytes "TLRF".' }
          - { name: version, offset: 4, size: 2, type: u16, value: 1, description: Frame format version. }
          - { name: fields, offset: 6, size: 2, type: u16, description: Which blocks follow (bits in `blocks`); the other bits are reserved and 0. }
          - { name: step, offset: 8, size: 8, type: u64, description: The frame's step. }
          - { name: time, offset: 16, size: 8, type: f64, unit: s, description: Simulated time. }
          - { name: n, offset: 24, size: 4, type: u32, description: Particle count, the session's whichever blocks are present. }
        reserved_bits_mask: 65532
        blocks:
          - name: positions
            bit: 0
            mask: 1
            type: f32
            components: 3
            bytes_per_particle: 12
            unit: m
            subscription_field: positions
            description: '`x, y, z` of each particle in flat index order.'
          - name: strain_energy
            bit: 1
            mask: 2
            type: f32
            components: 1
            bytes_per_particle: 4
            unit: J
            subscription_field: strain_energy
            description: Each particle's share of the elastic energy, in flat index order.
        length: header_bytes + sum of bytes_per_particle * n over the blocks present

    observables:
      name: observables
      title: Observables
      summary: The scalar observables of one published frame, right after its binary frame (if any).
      payload:
        $ref: '#/components/schemas/Observables'

    status:
      name: status
      title: Status
      summary: The session's status changed; also the last message before a 1000 close.
      description: |
        Sent when the session is paused, resumed, or ends (finished,
        diverged, stopped); `reason` only when there is one. The final
        status comes exactly once, as the last message before the 1000
        close, to a client connected when the session ends and to one that
        connects after it ended.
      payload:
        $ref: '#/components/schemas/StatusMessage'
      examples:
        - name: paused
          payload: { type: status, status: paused, step: 4800 }
        - name: diverged
          payload:
            type: status
            status: diverged
            step: 91200
            reason: 'diverged at step 91200 (t = 0.912 s), particle (3, 7): a spring stretched to 1.0012e3 times its rest length (limit run.divergence_stretch = 1000)'

    applied:
      name: applied
      title: Applied
      summary: A control operation took effect, whoever sent it (this client, another, or a REST request).
      payload:
        $ref: '#/components/schemas/Applied'
      examples:
        - payload: { type: applied, op: wind, step: 48200 }

    pinned:
      name: pinned
      title: Pinned
      summary: The set of pinned particles changed (pin, unpin, reset).
      payload:
        $ref: '#/components/schemas/Pinned'
      examples:
        - payload: { type: pinned, pinned: [0, 7, 14], step: 48200 }

    topology:
      name: topology
      title: Topology
      summary: The cloth tore, or a reset mended it; the render mesh now.
      payload:
        $ref: '#/components/schemas/Topology'
      examples:
        - payload: { type: topology, triangles: [0, 2, 3], broken_springs: 12, step: 48200 }

    subscribed:
      name: subscribed
      title: Subscribed
      summary: The answer to a `subscribe`, the whole subscription now in force.
      payload:
        $ref: '#/components/schemas/Subscribed'
      examples:
        - payload: { type: subscribed, every: 2, max_fps: 30.0, fields: [positions, observables] }

    ack:
      name: ack
      title: Ack
      summary: The answer to a `control` once its operation has taken effect.
      payload:
        $ref: '#/components/schemas/Ack'
      examples:
        - payload: { type: ack, id: 7, op: pin, step: 48200, status: running }

    error:
      name: error
      title: Error
      summary: A client message that could not be taken, an operation that failed, or events skipped (`lagged`).
      description: |
        An error leaves the connection open and the subscription as it was.
        A message that is not well-formed JSON, or not of a known shape, is
        answered without `id`, since the server could not read one.
      payload:
        $ref: '#/components/schemas/Error'
      examples:
        - payload: { type: error, id: 7, code: invalid_value, field: i, message: 'i: must be below nx = 15, got 15' }
        - payload: { type: error, code: lagged, message: skipped 12 events }

    subscribe:
      name: subscribe
      title: Subscribe
      summary: Which frames, and which parts of them, this client receives.
      payload:
        $ref: '#/components/schemas/Subscribe'
      examples:
        - payload: { type: subscribe, every: 2, max_fps: 30, fields: [positions, observables] }

    control:
      name: control
      title: Control
      summary: A live control operation.
      payload:
        $ref: '#/components/schemas/Control'
      examples:
        - name: pause
          payload: { type: control, id: 1, control: { op: pause } }
        - name: wind
          payload: { type: control, id: 4, control: { op: wind, velocity: [3, 0, 0.5], viscosity: 0.5, gusts: true } }
        - name: drag
          payload: { type: control, id: 6, control: { op: drag, i: 7, j: 14, target: [0.7, -1.0, 0.5] } }

  schemas:
    Vec3:
      type: array
      description: A vector `[x, y, z]`.
      items:
        type: number
      minItems: 3
      maxItems: 3

    Step:
      type: integer
      description: A step index (`u64`).
      minimum: 0

    SessionStatus:
      type: string
      description: |
        `running`, `paused`, `finished` (a batch session that ran its whole
        duration or came to rest), `diverged`, or `stopped` (deleted, idle,
        or ended by the server shutting down).
      enum: [running, paused, finished, diverged, stopped]

    Op:
      type: string
      description: A control operation's name.
      enum: [pause, resume, reset, wind, pin, unpin, drag, release]

    FieldName:
      type: string
      description: A part of a frame a client may subscribe to.
      enum: [positions, strain_energy, observables]

    ParticleIndices:
      type: array
      description: Flat particle indices `j * nx + i`.
      items:
        type: integer
        minimum: 0

    Triangles:
      type: array
      description: |
        The render mesh: flat particle indices, three per triangle, so its
        length is a multiple of 3. On a grid, two triangles per grid cell,
        counter-clockwise seen from +y (a horizontal cloth) or +z (a vertical
        one), `6 (nx - 1) (ny - 1)` long for a whole cloth; on a mesh, its
        triangles in the spec's order and winding. Triangles that lost an
        edge to tearing are left out.
      items:
        type: integer
        minimum: 0

    GridIndex:
      type: integer
      description: A grid index (`u32`); it must be below `nx` (for `i`) or `ny` (for `j`), else `invalid_value`.
      minimum: 0
      maximum: 4294967295

    Hello:
      type: object
      description: The first message of every connection.
      required: [type, protocol, session, mode, grid, particles, extent, triangles, pinned, broken_springs, status, step, spec, frame]
      additionalProperties: false
      properties:
        type:
          type: string
          const: hello
        protocol:
          type: integer
          description: Version of this protocol, 1. A client should refuse a protocol it does not know.
          const: 1
        session:
          type: string
          description: The session's id.
        mode:
          type: string
          description: '`realtime` (paced to the wall clock) or `batch` (as fast as it goes).'
          enum: [realtime, batch]
        grid:
          type: object
          description: |
            Particles along i (columns) and j (rows). A triangle mesh (the
            spec's `mesh`) is one row: `nx` its vertex count, `ny` 1.
          required: [nx, ny]
          additionalProperties: false
          properties:
            nx:
              type: integer
              minimum: 1
            ny:
              type: integer
              minimum: 1
        particles:
          type: integer
          description: '`nx * ny`, the `n` of every binary frame.'
          minimum: 1
        extent:
          type: number
          description: The cloth's largest side at rest, m (a grid's `spacing (max(nx, ny) - 1)`, a mesh's largest side of its bounding box); a scale for drawing.
          minimum: 0
        triangles:
          allOf:
            - $ref: '#/components/schemas/Triangles'
          description: The render mesh as it is now (shorter once the cloth has torn).
        pinned:
          allOf:
            - $ref: '#/components/schemas/ParticleIndices'
          uniqueItems: true
          description: Flat indices of the particles held fixed now, ascending.
        broken_springs:
          type: integer
          description: Springs broken so far (`tearing` in the spec); 0 for a whole cloth.
          minimum: 0
        status:
          $ref: '#/components/schemas/SessionStatus'
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The step of the latest frame.
        spec:
          description: |
            The session's cloth spec with every default filled in: the
            `ClothSpec` schema of `openapi.yaml`. Its `obstacles` (absent when
            there are none) are what a client draws: each is where its
            `velocity` times a frame's `time` has moved it from its spec
            position.
          allOf:
            - $ref: 'openapi.yaml#/components/schemas/ClothSpec'
        frame:
          type: object
          description: The binary frame format.
          required: [magic, version, header_bytes]
          additionalProperties: false
          properties:
            magic:
              type: string
              const: TLRF
            version:
              type: integer
              const: 1
            header_bytes:
              type: integer
              const: 28

    Observables:
      type: object
      description: |
        The scalar observables of one frame. Energies in J, forces in N.
        "Free" particles are those not pinned. Every number is finite.
      required:
        - type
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
        - state_hash
      additionalProperties: false
      properties:
        type:
          type: string
          const: observables
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The frame's step (the same as its binary frame's).
        time:
          type: number
          description: The frame's simulated time, s (the same as its binary frame's).
          minimum: 0
        kinetic:
          type: number
          description: Kinetic energy `Σ m v² / 2` over the free particles, J.
          minimum: 0
        elastic:
          type: number
          description: Elastic energy `Σ K (l - L0)² / 2` over the intact springs, J.
          minimum: 0
        gravitational:
          type: number
          description: Gravitational energy `-Σ m g · (x - x0)` over the free particles, J; zero at the start.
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
          description: Energy taken by the strain limit's corrections so far, J (0 without `strain_limit`).
        dissipated_tearing:
          type: number
          description: Elastic energy the springs held when they broke, so far, J (0 without `tearing`).
        energy_balance:
          type: number
          description: mechanical + dissipated (drag, damper, limit, tearing, contact) - wind work, J; stays zero, to the integrator's error, while the books balance (drag handles and live pin changes move it).
        mean_separation:
          type: number
          description: Mean current length of the structural springs, m.
          minimum: 0
        max_strain:
          type: number
          description: Largest `l / L0 - 1` over the intact springs (dimensionless; 0 with none).
        strain_p95:
          type: number
          description: 95th percentile (nearest rank) of `l / L0 - 1` over the intact springs (dimensionless).
        broken_springs:
          type: integer
          description: Springs broken so far (`tearing`).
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
          description: The fluid velocity now, m/s (it moves with the gusts).
        repulsion:
          type: number
          description: Self-collision repulsion energy `Σ k (h - r)² / 2` over the pairs in range, J; part of mechanical (0 without `self_collision`).
          minimum: 0
        dissipated_contact:
          type: number
          description: Kinetic energy taken by contact so far (obstacles and the self-collision safety net), J.
        contacts:
          type: integer
          description: Particles that touched an obstacle at the last step.
          minimum: 0
        self_pairs:
          type: integer
          description: Particle pairs closer than the self-collision thickness at the last step.
          minimum: 0
        state_hash:
          type: string
          description: |
            A 64-bit FNV-1a hash (a whole f64 at a time) of every position and
            velocity of that step, bit for bit, in 16 lower-case hex digits: a
            replay publishes the same frames with the same hashes, whatever
            its thread count.
          pattern: '^[0-9a-f]{16}$'

    StatusMessage:
      type: object
      required: [type, status, step]
      additionalProperties: false
      properties:
        type:
          type: string
          const: status
        status:
          $ref: '#/components/schemas/SessionStatus'
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The step at which the status changed.
        reason:
          type: string
          description: Why the session ended (for example the divergence, `stopped`, `replayed`); absent when there is nothing to say.

    Applied:
      type: object
      required: [type, op, step]
      additionalProperties: false
      properties:
        type:
          type: string
          const: applied
        op:
          $ref: '#/components/schemas/Op'
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The operation took effect before this step.

    Pinned:
      type: object
      required: [type, pinned, step]
      additionalProperties: false
      properties:
        type:
          type: string
          const: pinned
        pinned:
          allOf:
            - $ref: '#/components/schemas/ParticleIndices'
          uniqueItems: true
          description: The whole new list of pinned particles, ascending.
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The step at which the pins changed.

    Topology:
      type: object
      required: [type, triangles, broken_springs, step]
      additionalProperties: false
      properties:
        type:
          type: string
          const: topology
        triangles:
          allOf:
            - $ref: '#/components/schemas/Triangles'
          description: The render mesh now, in the order of `hello`'s list with the triangles that lost an edge left out; a client replaces its index buffer with it.
        broken_springs:
          type: integer
          description: Springs broken so far.
          minimum: 0
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The step of the change.

    Subscribed:
      type: object
      required: [type, every, max_fps, fields]
      additionalProperties: false
      properties:
        type:
          type: string
          const: subscribed
        every:
          type: integer
          description: Only every n-th published frame (those whose sequence number is a multiple of it).
          minimum: 1
        max_fps:
          type: [number, 'null']
          description: At most this many frames a second, as sent; `null` for no limit.
          exclusiveMinimum: 0
        fields:
          type: array
          description: The fields sent, in this order of the three; `[]` for no frames at all.
          items:
            $ref: '#/components/schemas/FieldName'
          uniqueItems: true
          maxItems: 3

    Ack:
      type: object
      required: [type, op, step, status]
      additionalProperties: false
      properties:
        type:
          type: string
          const: ack
        id:
          description: The `id` of the `control` message, returned as it was sent; absent if it had none (or `null`).
        op:
          $ref: '#/components/schemas/Op'
        step:
          allOf:
            - $ref: '#/components/schemas/Step'
          description: The step before which the operation took effect (0 after a reset).
        status:
          allOf:
            - $ref: '#/components/schemas/SessionStatus'
          description: The session's status after the operation.

    Error:
      type: object
      required: [type, code, message]
      additionalProperties: false
      properties:
        type:
          type: string
          const: error
        code:
          type: string
          description: |
            Stable, for programs:
            `malformed_json` (the text is not JSON);
            `invalid_body` (JSON of the wrong shape: not an object, unknown
            `type`, unknown or missing field, wrong type, `null` where a value
            is expected);
            `invalid_value` (a value out of range: `every` 0, `max_fps` not
            above 0, a grid index off the grid, a wind or drag value out of
            range);
            `session_ended` (a `control` sent after the session ended);
            `busy` (the session has 64 control operations waiting);
            `unavailable` (the session did not answer within 10 s);
            `binary_not_accepted` (the client sent a binary message);
            `lagged` (the client fell more than 256 events behind and
            skipped some; `message` says how many).
          enum: [malformed_json, invalid_body, invalid_value, session_ended, busy, unavailable, binary_not_accepted, lagged]
        message:
          type: string
          description: For people.
        field:
          type: string
          description: The offending field, when the server can name it (`every`, `j`, `velocity[0]`, `control.op`, `type`; `body` for the message as a whole).
        id:
          description: The `control` message's `id`, when the error answers a well-formed `control` message that had one.

    Subscribe:
      type: object
      description: |
        Every field but `type` is optional; one left out keeps its current
        setting. Until the first `subscribe` a client gets every frame with
        every field. `null` is refused (`invalid_body`).
      required: [type]
      additionalProperties: false
      properties:
        type:
          type: string
          const: subscribe
        every:
          type: integer
          description: Only every n-th frame the session publishes (default 1); 0 is `invalid_value`.
          minimum: 1
          maximum: 4294967295
        max_fps:
          type: number
          description: At most this many frames a second (default none); frames over the rate are skipped, not delayed. 0 or less is `invalid_value`.
          exclusiveMinimum: 0
        fields:
          type: array
          description: Exactly these are sent (default all three); `[]` stops frames altogether (events and replies still come).
          items:
            $ref: '#/components/schemas/FieldName'

    Control:
      type: object
      required: [type, control]
      additionalProperties: false
      properties:
        type:
          type: string
          const: control
        id:
          description: |
            Optional, any JSON value (a number, a string, an object); returned
            in the `ack` or `error` that answers this message. `null` counts as
            no `id`. Like every client message, it may not hold a `null`
            inside it, nor an array that holds an object (`invalid_body`).
          not:
            type: array
            contains:
              type: object
        control:
          $ref: '#/components/schemas/ControlOp'

    ControlOp:
      description: The operation, named by `op`, with its fields; unknown fields are refused.
      discriminator: op
      oneOf:
        - $ref: '#/components/schemas/PauseOp'
        - $ref: '#/components/schemas/ResumeOp'
        - $ref: '#/components/schemas/ResetOp'
        - $ref: '#/components/schemas/WindOp'
        - $ref: '#/components/schemas/PinOp'
        - $ref: '#/components/schemas/UnpinOp'
        - $ref: '#/components/schemas/DragOp'
        - $ref: '#/components/schemas/ReleaseOp'

    PauseOp:
      type: object
      description: Stop stepping; status `paused`. Pausing a paused session does nothing.
      required: [op]
      additionalProperties: false
      properties:
        op:
          type: string
          const: pause

    ResumeOp:
      type: object
      description: Step again; status `running`. Resuming a running session does nothing.
      required: [op]
      additionalProperties: false
      properties:
        op:
          type: string
          const: resume

    ResetOp:
      type: object
      description: |
        Start afresh from the spec: step 0, initial positions, the spec's pins
        and wind, no drags. A paused session stays paused. A new frame and a
        `pinned` message follow at once.
      required: [op]
      additionalProperties: false
      properties:
        op:
          type: string
          const: reset

    WindOp:
      type: object
      description: Change what is given of the wind and keep the rest.
      required: [op]
      additionalProperties: false
      properties:
        op:
          type: string
          const: wind
        velocity:
          description: The fluid velocity, m/s; each component finite and within ±1e9.
          allOf:
            - $ref: '#/components/schemas/Vec3'
          items:
            minimum: -1000000000
            maximum: 1000000000
        viscosity:
          type: number
          description: The viscosity, kg/s, 0 to 1e9, and small enough that an explicit step stays stable; 0 turns the wind force off. A session whose wind is aerodynamic (`wind.model`) refuses a viscosity above 0.
          minimum: 0
          maximum: 1000000000
        gusts:
          type: boolean
          description: Turn the random walk of the spec's `wind.gusts` on or off (nothing, if the spec has none).

    PinOp:
      type: object
      description: Hold particle `(i, j)` fixed where it is now (its velocity becomes zero).
      required: [op, i, j]
      additionalProperties: false
      properties:
        op:
          type: string
          const: pin
        i:
          $ref: '#/components/schemas/GridIndex'
        j:
          $ref: '#/components/schemas/GridIndex'

    UnpinOp:
      type: object
      description: Free particle `(i, j)`.
      required: [op, i, j]
      additionalProperties: false
      properties:
        op:
          type: string
          const: unpin
        i:
          $ref: '#/components/schemas/GridIndex'
        j:
          $ref: '#/components/schemas/GridIndex'

    DragOp:
      type: object
      description: |
        Pull particle `(i, j)` toward `target` with a critically damped spring
        (as stiff as the structural springs, at most `m (0.5 / dt)²` N/m)
        until released; dragging it again moves the target; a pinned
        particle does not move until unpinned.
      required: [op, i, j, target]
      additionalProperties: false
      properties:
        op:
          type: string
          const: drag
        i:
          $ref: '#/components/schemas/GridIndex'
        j:
          $ref: '#/components/schemas/GridIndex'
        target:
          description: Where to pull it, m; each component finite and within ±1e6.
          allOf:
            - $ref: '#/components/schemas/Vec3'
          items:
            minimum: -1000000
            maximum: 1000000

    ReleaseOp:
      type: object
      description: Let go of a dragged particle (nothing, if it is not dragged).
      required: [op, i, j]
      additionalProperties: false
      properties:
        op:
          type: string
          const: release
        i:
          $ref: '#/components/schemas/GridIndex'
        j:
          $ref: '#/components/schemas/GridIndex'

    UpgradeError:
      type: object
      description: The body of an HTTP answer that refuses the upgrade (the REST API's error shape).
      required: [error]
      additionalProperties: false
      properties:
        error:
          type: object
          required: [code, message]
          additionalProperties: false
          properties:
            code:
              type: string
              enum: [unauthorized, forbidden_host, forbidden_origin, not_found, not_websocket, limit_reached, bad_path, rate_limited, elsewhere, replica_gone, store_unavailable]
            message:
              type: string
              description: For people.
            field:
              type: string
              description: The offending part of the request (`id` for a session that is not there).
        replica:
          type: string
          description: '307 `elsewhere` only: the replica that holds the id.'
        location:
          type: string
          description: '307 `elsewhere` only: the same path and query on that replica, as in `Location`.'
