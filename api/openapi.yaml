openapi: 3.1.0
jsonSchemaDialect: https://json-schema.org/draft/2020-12/schema
info:
  title: lumberjack
  version: 0.1.0
  summary: Anytime air-traffic conflict resolution for en-route controllers.
  description: |
    Submits a conflict (a set of aircraft, each with a position, speed and exit
    point) and streams better and better manoeuvre advisories as server-sent
    events until the conflict's deadline (`deadline_s`, default 20 s).

    Positions are either `{"x_nm", "y_nm"}` (local plane in nautical miles,
    x east, y north) or `{"lat_deg", "lon_deg"}` (WGS84); a request uses one
    kind only. Outputs (trajectory points) always carry `x_nm`/`y_nm`, and also
    `lat_deg`/`lon_deg` when the request used lat/lon.

    Headings, tracks and wind directions are in degrees: 0 = north, 90 = east,
    clockwise. With lat/lon positions they are true: `track_deg` at its
    aircraft, the headings and tracks of the outputs at their point, a wind at
    the centre of the request's positions (one wind for the whole conflict).
    With x/y positions they are the plane's, and nothing is converted. Times
    `t_s` are seconds since the request's `state_time` (T+0: the instant its
    picture was taken; the request's arrival when left out); every order also
    carries `at`, its UTC instant (RFC 3339). Speeds are knots; `speed_kt` is always the true airspeed
    (TAS), `ground_speed_kt` the speed over the ground. Altitudes are pressure
    altitudes in feet, vertical rates ft/min (positive up).

    ## The motion rule

    A trajectory is a list of points; a client replays it exactly as the
    service checks it (`service::verify` re-checks every advisory by this rule
    before it is sent). Between a point `P0` (time `t0`) and the next one `P1`
    (time `t1`), for `t0 <= t <= t1`, `dt = t - t0`:

    - the heading of `P0` is held: `h = (sin heading_deg, cos heading_deg)`
      (east, north), with `plane_heading_deg` for `heading_deg` when the
      request was in lat/lon (its `heading_deg` is then true at the point,
      which the plane's north is not away from the centre);
    - the true airspeed changes linearly in time from `P0.speed_kt` (`v0`) to
      `P1.speed_kt`: `a = (P1.speed_kt - v0) / (t1 - t0)` kt/s;
    - the wind is added: `w = -(sin from_deg, cos from_deg) * speed_kt`, the
      motion of the air mass (kt, east, north), of the request's wind layer
      holding the segment's mid-point altitude `(P0.alt_ft + P1.alt_ft) / 2`
      (points are placed at every layer base a climb or descent crosses, so a
      segment lies in one layer; a layer applies from its `base_ft` up to the
      next base, the lowest also below its base, a single wind everywhere);
    - the ground position, NM in the local plane (x east, y north), is
      `p(t) = P0 + h * (v0 * dt + a * dt^2 / 2) / 3600 + w * dt / 3600`;
    - the altitude is linear from `P0.alt_ft` to `P1.alt_ft` (at
      `P0.vertical_rate_fpm`), except during a level change as flown: from a
      `climb`/`descend` order at `t` (altitude `z` there, to `level_ft` `L` at
      `vertical_rate_fpm` `r`) until `t + |L - z| / r + r / 300 +
      execution_delay_s` (seconds, `r` in ft/min; `r / 300`: reaching the rate
      and levelling off at 300 ft/min per second; the delay is the advisory's
      `assumptions`'), the aircraft may be at any altitude between `z` and `L`
      (it may start late, or climb faster than planned), and separation counts
      every one of them (points carry this as `vertical_band`). A second level
      order while the first's band is held widens it to cover both, until the
      later of the first's end and `t2 + width / r2 + r2 / 300 +
      execution_delay_s`. This is how a controller
      separates a level change: the aircraft holds every level it crosses until
      it is level. The pilot is expected to climb or descend at least at `r`.

    After the last point the aircraft goes on straight: same heading, speed and
    wind (the layer of its altitude), level. Separation is checked in 3-D, in
    continuous time, until the later of two aircraft's exits: a pair is in
    conflict only while it is closer than `separation_nm` horizontally and
    than `vertical_separation_ft` vertically at the same instant. In still air
    a segment is a straight line at constant acceleration; with a crosswind and
    a speed change it is a parabola's arc. `ground_speed_kt` and `track_deg` of
    a point are `|h * speed_kt + w|` and its direction, from that point on.

    Errors are `application/problem+json` (RFC 9457), see `Problem`.
  license:
    name: Apache-2.0
    identifier: Apache-2.0
tags:
  - name: conflicts
  - name: examples
  - name: operations
  - name: display
paths:
  /v1/conflicts:
    post:
      tags: [conflicts]
      operationId: createConflict
      summary: Submit a conflict to resolve.
      security:
        - {}
        - bearer: []
      description: |
        With `Accept: text/event-stream` the response is `200` and its body is
        the event stream itself (same events as `GET /v1/conflicts/{id}/events`,
        see there). Otherwise the conflict is resolved in the background and the
        response is `201 Created` with a `Location` header.
      parameters:
        - name: Accept
          in: header
          required: false
          description: "`text/event-stream` to receive the event stream directly (200); anything else gives 201."
          schema:
            type: string
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: "#/components/schemas/ConflictRequest"
            example:
              separation_nm: 5.0
              vertical_separation_ft: 1000
              deadline_s: 20
              aircraft:
                - callsign: AFR123
                  type: A320
                  position: {x_nm: -40.0, y_nm: 0.0}
                  altitude_ft: 35000
                  speed_kt: 450
                  exit: {x_nm: 40.0, y_nm: 0.0}
                  exit_speed_kt: 450
                  exit_by_s: 900
                  performance: null
                - callsign: BAW456
                  type: B738
                  position: {x_nm: 0.0, y_nm: -40.0}
                  altitude_ft: 35000
                  speed_kt: 440
                  exit: {x_nm: 0.0, y_nm: 40.0}
              forbidden_zones:
                - name: R1
                  polygon:
                    - {x_nm: 0, y_nm: 5}
                    - {x_nm: 5, y_nm: 5}
                    - {x_nm: 5, y_nm: 10}
      responses:
        "200":
          description: |
            Sent when the request has `Accept: text/event-stream`: the event
            stream of this conflict (events `advisory`, `progress`, `done`,
            `error`; see `GET /v1/conflicts/{id}/events`). The stream ends after
            the `done` event.
          headers:
            Location:
              description: The conflict's resource, `/v1/conflicts/{id}`.
              required: true
              schema:
                type: string
          content:
            text/event-stream:
              schema:
                $ref: "#/components/schemas/ServerSentEvent"
        "201":
          description: Accepted; resolution runs in the background.
          headers:
            Location:
              description: "`/v1/conflicts/{id}`"
              required: true
              schema:
                type: string
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Created"
        "400":
          description: Malformed JSON (or a body that cannot be read).
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "401":
          description: A bearer token is configured and the request's is missing or wrong.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "403":
          description: The token is known but may not do this (a `read` token creating or cancelling; a `write` token cancelling or superseding a solve another token created). `detail` says which.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "408":
          description: The request body did not arrive in time.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "413":
          description: Request body too large (`--body-limit-bytes`, default 1 MiB).
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "415":
          description: Content-Type is not `application/json`.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "422":
          description: |
            Well-formed JSON but an invalid conflict: a wrong type, a missing or
            unknown field, a value that cannot be flown, more aircraft than
            `--max-aircraft`, or a `deadline_s` above `--deadline-max-s` (refused,
            never clamped). `errors` lists the offending field as a JSON Pointer
            into the request body, e.g.
            `{"pointer": "/aircraft/0/speed_kt", "reason": "must be > 0"}`.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "503":
          description: The service is saturated (every solve slot taken, or not enough of `--memory-limit` left for another solve) or draining; retry after `Retry-After` seconds.
          description: |
            The service is saturated or draining, or (with several replicas) the
            shared event store cannot be reached; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              description: Seconds to wait before retrying (when saturated, until the first running solve reaches its deadline and gives back its slot and memory).
              required: true
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
  /v1/conflicts/{id}:
    parameters:
      - name: id
        in: path
        required: true
        schema:
          type: string
    get:
      tags: [conflicts]
      operationId: getConflict
      summary: Current state of a conflict and its best advisory so far.
      security:
        - {}
        - bearer: []
      parameters:
        - $ref: "#/components/parameters/AccessToken"
      responses:
        "401":
          description: Tokens are configured and the request carries none of them (header or `access_token`).
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "200":
          description: The conflict's state.
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/ConflictState"
        "404":
          description: Unknown conflict.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "503":
          description: The shared event store (several replicas) cannot be reached; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              required: true
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
    delete:
      tags: [conflicts]
      operationId: cancelConflict
      summary: Cancel a conflict's resolution.
      security:
        - {}
        - bearer: []
      description: |
        Stops the search; the event stream then ends with a `done` event whose
        reason is `cancelled` (unless it had already finished). The best
        advisory found so far stays available via `GET /v1/conflicts/{id}`.
      responses:
        "204":
          description: Cancelled (or already finished).
        "401":
          description: A bearer token is configured and the request's is missing or wrong.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "403":
          description: The token is known but may not do this (a `read` token creating or cancelling; a `write` token cancelling or superseding a solve another token created). `detail` says which.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "404":
          description: Unknown conflict.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "503":
          description: The shared event store (several replicas) cannot be reached; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              required: true
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
  /v1/conflicts/{id}/events:
    parameters:
      - name: id
        in: path
        required: true
        schema:
          type: string
    get:
      tags: [conflicts]
      operationId: conflictEvents
      summary: Server-sent event stream of a conflict's advisories and progress.
      description: |
        A `text/event-stream` (server-sent events). Each event has an
        `event:` line with its name and one `data:` line holding JSON:

        | event      | `data` schema   | `id:`        | meaning |
        |------------|-----------------|--------------|---------|
        | `advisory` | `Advisory`      | its `seq`    | a new best advisory (strictly better than the previous one) |
        | `progress` | `ProgressEvent` | none         | a discretisation of the search started, got its lower bound (`bounded`), finished or was abandoned |
        | `done`     | `DoneEvent`     | none         | the search is over (`reason`); the stream ends after it |
        | `error`    | `ErrorEvent`    | none         | an internal error of the search (the stream may then end with `done`), or a replica that cannot get the rest of the stream from the event store (10 s past the deadline; `done` with reason `error` follows) |
        | `warning`  | `WarningEvent`  | none         | an advisory the independent check refused, not sent: what it was and why, without its trajectories (from this replica's search, or read from the event store) |
        | `alternative` | `AlternativeEvent` | none  | a better plan of one label of the controller's choice (`alternatives` of the request); a stream without `Last-Event-ID` gets the latest of each label after the latest advisory (a reconnect with it gets the advisories after it, as before) |

        Example:

        ```
        event: progress
        data: {"phase":"started","discretisation":{"segments":4,"max_orders":2,"granularity":2},"elapsed_ms":3,"trajectories":[120,120],"nodes":0,"compat_checks":0,"improved":false,"reason":null}

        event: advisory
        id: 1
        data: {"seq":1,"elapsed_ms":12,"solver":"greedy", ...}

        event: done
        data: {"reason":"deadline","elapsed_ms":20001,"advisories":7}
        ```

        The stream first repeats the latest advisory (if any), then continues
        live. With a `Last-Event-ID` header (the `seq` of the last advisory the
        client saw) every advisory with a greater `seq` is replayed in order
        (none if there is no newer one), then the stream continues live. On a
        conflict that is already done, the stream sends those advisories and the
        `done` event, then ends. A client that falls behind receives only the
        newest of the advisories it missed (each is better than the previous
        one); progress and error events are never skipped. Comment lines
        (`:`) are sent every 15 s as keep-alive. Responses carry
        `Cache-Control: no-cache` and `X-Accel-Buffering: no`.

        Closing a `POST` stream before its `done` cancels the solve; closing a
        `GET .../events` stream does not.

        With several replicas on a shared event store (`--event-store`), any
        replica serves any conflict, and an event is sent once the store holds
        it: a client whose replica went away reconnects to any other with
        `Last-Event-ID` and gets every advisory after it, numbered on from the
        same sequence by whichever replica took the solve over.
      security:
        - {}
        - bearer: []
      parameters:
        - name: Last-Event-ID
          in: header
          required: false
          description: "`seq` of the last advisory received (standard SSE reconnection header)."
          schema:
            type: integer
            minimum: 0
        - $ref: "#/components/parameters/AccessToken"
      responses:
        "401":
          description: Tokens are configured and the request carries none of them (header or `access_token`).
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "200":
          description: The event stream.
          content:
            text/event-stream:
              schema:
                $ref: "#/components/schemas/ServerSentEvent"
        "400":
          description: "`Last-Event-ID` is not a non-negative integer."
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "404":
          description: Unknown conflict.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "503":
          description: The shared event store (several replicas) cannot be reached; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              required: true
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
  /v1/probe:
    post:
      tags: [conflicts]
      operationId: probeOrders
      summary: What if? A controller's trial orders flown against a conflict.
      security:
        - {}
        - bearer: []
      description: |
        Stateless: the conflict comes with the orders. The answer says whether the
        picture is separated over the horizon with the trial orders flown and every
        other aircraft on its direct flight, with every loss (pair, times, 3-D),
        the fuel, and with `complete: true` the best completion: the least-fuel plan
        of the others with the trial orders held. Answered within about 100 ms of
        arrival (the completion searches for at most 80 ms); it holds no solve slot,
        but a full service refuses it (503) as it refuses a solve.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: "#/components/schemas/ProbeRequest"
      responses:
        "200":
          description: The probe's answer, checked.
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/ProbeResult"
        "400":
          description: Not JSON.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "401":
          description: Tokens are configured and the request carries none of them.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "415":
          description: Not `application/json`.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "422":
          description: A conflict or a trial that cannot be probed; `errors` names the field.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "500":
          description: The probe's answer failed the independent re-check (logged); nothing unchecked is sent.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
        "503":
          description: Saturated or draining; retry after `Retry-After` seconds.
          headers:
            Retry-After:
              description: Seconds to wait before retrying.
              required: true
              schema:
                type: integer
                minimum: 1
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
  /v1/examples:
    get:
      tags: [examples]
      operationId: listExamples
      summary: Built-in example conflicts.
      responses:
        "200":
          description: The examples.
          content:
            application/json:
              schema:
                type: array
                items:
                  $ref: "#/components/schemas/ExampleSummary"
              example:
                - {name: crossing, title: Two aircraft crossing at right angles, aircraft: 2}
  /v1/examples/{name}:
    parameters:
      - name: name
        in: path
        required: true
        schema:
          type: string
    get:
      tags: [examples]
      operationId: getExample
      summary: One example, as a conflict request ready to POST.
      responses:
        "200":
          description: The example's conflict request.
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/ConflictRequest"
        "404":
          description: Unknown example.
          content:
            application/problem+json:
              schema:
                $ref: "#/components/schemas/Problem"
  /healthz:
    get:
      tags: [operations]
      operationId: healthz
      summary: Liveness probe.
      responses:
        "200":
          description: Alive; body `ok`.
          content:
            text/plain:
              schema:
                type: string
                const: ok
  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: Readiness probe.
      responses:
        "200":
          description: Ready to accept conflicts; body `ready`.
          content:
            text/plain:
              schema:
                type: string
        "503":
          description: Not ready; body `draining`, or `event store unreachable` (several replicas, store down).
          content:
            text/plain:
              schema:
                type: string
  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics.
      responses:
        "200":
          description: |
            OpenMetrics text exposition format. Families (prefix `lumberjack_`):
            `http_requests_total{route,method,status}`, `solves_total{reason}`,
            `first_advisory_seconds`, `advisories_per_solve`, `fuel_saved_kg`,
            `busy_workers`, `solves_running`, `admissions_refused_total{cause}`,
            `deadline_overrun_seconds`, `verify_failures_total`,
            `advisories_suppressed_total`, `solve_panics_total`,
            `cancellations_total{cause}`, `memory_limit_bytes`, `memory_account_bytes`,
            `memory_charged_bytes`, `memory_charged_peak_bytes`, `memory_refusals_total`;
            and, unprefixed as every Prometheus client names it,
            `process_resident_memory_bytes` (VmRSS of /proc/self/status).
            `admissions_refused_total{cause}` has the causes `saturated`, `draining` and
            `memory`.
          content:
            application/openmetrics-text:
              schema:
                type: string
  /:
    get:
      tags: [display]
      operationId: display
      summary: The controller display (HTML page).
      responses:
        "200":
          description: The page.
          content:
            text/html:
              schema:
                type: string
  /assets/app.js:
    get:
      tags: [display]
      operationId: displayScript
      summary: The display's script.
      responses:
        "200":
          description: JavaScript.
          content:
            text/javascript:
              schema:
                type: string
  /assets/style.css:
    get:
      tags: [display]
      operationId: displayStyle
      summary: The display's style sheet.
      responses:
        "200":
          description: CSS.
          content:
            text/css:
              schema:
                type: string
components:
  parameters:
    AccessToken:
      name: access_token
      in: query
      required: false
      description: The bearer token, for a client that cannot set the `Authorization` header (a browser's EventSource). Prefer the header; a query string may be logged by proxies.
      schema:
        type: string
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: |
        Required when the service is started with tokens (`--auth-tokens`,
        `NAME:SCOPE:TOKEN` entries, or `--auth-token`, an `admin` one): a `read`
        token may GET a conflict and its events; a `write` token may also POST,
        and DELETE or supersede the solves it created; an `admin` token may do
        everything. Without tokens everything is open, which `serve` allows on a
        loopback address only unless `--insecure-no-auth` is given. The
        examples, the display, `/healthz`, `/readyz` and `/metrics` need no token.
  schemas:
    # ---------------------------------------------------------------- request
    ConflictRequest:
      type: object
      description: A conflict to resolve. Everything but `aircraft` is optional; unknown fields are refused (422).
      required: [aircraft]
      additionalProperties: false
      properties:
        separation_nm:
          type: number
          default: 5
          description: Required horizontal separation, NM.
        vertical_separation_ft:
          type: number
          default: 1000
          description: Required vertical separation, ft. Aircraft vertically separated by at least this never conflict.
        state_time:
          type: string
          format: date-time
          description: |
            When the picture (positions, speeds, levels) was taken, RFC 3339 (any
            offset; UTC is written back, e.g. `2026-12-15T11:46:48.123Z`). Every
            `t_s` counts from it. Left out: the request's arrival. More than
            `--max-state-age-s` (default 30) before the arrival, more than 1 s
            after it, or unreadable: 422 on `/state_time`.
        reaction_s:
          type: [number, "null"]
          minimum: 0
          maximum: 120
          default: 10
          description: |
            The controller's reaction time, s: no order of any advisory of the
            stream is timed earlier than that advisory's `emitted_at` plus this.
            The service holds every order until `earliest_order_s` =
            ceil(age of `state_time` at arrival + `deadline_s` + `reaction_s` + 1)
            after the state time (the freeze horizon: advisories are streamed until
            the deadline, the last at most a second later), so improvements never
            move an order into the past; an advisory that would break the promise
            (a machine so loaded that it streams late) is not sent. `null`: the
            paper's idealised world, orders from T+0 (with `"execution_delay_s": 0`
            and `"bank_deg": null` for the whole of it).
        execution_delay_s:
          type: [number, "null"]
          minimum: 0
          maximum: 120
          default: 10
          description: |
            Each order may be executed up to this late (pilot response), s. The
            plan keeps, around each aircraft, the room such a delay can take
            (`buffer_nm` of its trajectory points). `0` or `null`: on time.
        bank_deg:
          type: [number, "null"]
          minimum: 0
          maximum: 45
          default: 25
          description: |
            Turns are flown as arcs at this bank angle (orders from their time,
            route points as fly-bys); the plan keeps the room the arcs take
            (`buffer_nm`). At least 5 when given; `0` or `null`: point turns.
        deadline_s:
          type: number
          default: 20
          description: |
            Time budget of the search, seconds, from the request's arrival: the
            stream ends with `done` at the latest 100 ms after it. Must be in
            (0, `--deadline-max-s`] (default maximum 20); a larger value is a 422,
            not clamped.
        aircraft:
          type: array
          minItems: 1
          description: At most `--max-aircraft` (default 200).
          items:
            $ref: "#/components/schemas/Aircraft"
        forbidden_zones:
          type: array
          items:
            $ref: "#/components/schemas/ForbiddenZone"
        solver:
          type: string
          enum: [exact, sbf-classic]
          default: exact
          description: |
            The search each discretisation of the anytime ladder runs after its
            greedy: `exact` (the fastest exact search, the default) or `sbf-classic`
            (the paper's smart brute force, Algorithm 1: the "anytime iterative SBF"
            of its Section 5, slower from about 4 aircraft). The advisories it finds
            carry the same word in their `solver`. Any other value (the old `sbf`
            among them) is a 422 pointing at `/solver`.
        min_improvement_kg:
          type: number
          minimum: 0
          default: 1
          description: |
            Stability: a new advisory replaces the last one streamed only when it
            is the first separated one after best efforts or is proven optimal
            (both streamed at once), or saves at least the threshold: the larger
            of this and `min_improvement_pct` of the last streamed advisory's
            extra fuel (and then no sooner than `min_interval_s` after it).
            Smaller improvements are held, and the best found is always streamed
            just before `done`; a candidate within the threshold of the plan shown
            never replaces it while the solve runs. Negative: 422 on
            `/min_improvement_kg`.
        min_improvement_pct:
          type: number
          minimum: 0
          maximum: 100
          default: 5
          description: |
            Stability: the relative part of the threshold (see
            `min_improvement_kg`), in percent of the last streamed advisory's
            extra fuel. The default keeps the 20-aircraft Roundabout's 20 s stream
            to a handful of advisories (about 1,000 kg of extra fuel: bursts of
            improvements of a few kg each are not streamed one by one). Out of
            0..=100: 422 on `/min_improvement_pct`.
        min_interval_s:
          type: number
          minimum: 0
          maximum: 60
          default: 1
          description: |
            Stability: the shortest time between two streamed advisories. An
            improvement worth streaming found sooner is held, and the best held is
            streamed when the interval is over; a proven optimum and the first
            separated advisory are not held. 0: no interval. Out of 0..=60: 422
            on `/min_interval_s`.
        supersedes:
          type: string
          description: |
            Re-planning: the id of a conflict this request replaces (known to this
            replica; unknown: 422 on `/supersedes`). That solve, if still running,
            ends with `done` reason `superseded` naming the new id (its `GET` shows
            `superseded_by` either way), and the new solve starts from
            its last advisory streamed, re-timed to this request (orders already
            due dropped as given), offered first as `carried_over` when still
            legal and separated.
            With a shared event store (`--event-store`) the conflict may run on
            any replica: the store keeps the plan of its last advisory and tells
            the replica running it to end it.
        vertical_orders:
          type: boolean
          default: true
          description: |
            Vertical resolution: `climb`/`descend` orders to the levels of `levels`
            are offered beside turns and speed changes, each one manoeuvre (and a
            later one back to the aircraft's requested level, its
            `cleared_level_ft` or its level). A level change holds every level it
            crosses until its planned level-off plus `execution_delay_s` (the
            motion rule, `vertical_band`). `false`: horizontal orders only (the
            paper's method); `levels` is then refused (422 on `/levels`).
        levels:
          type: object
          additionalProperties: false
          description: |
            The levels vertical orders may go to: whole thousands of feet within
            [`min_ft`, `max_ft`] and at most the type's ceiling; with `semicircular`,
            only the levels of the semicircular rule for the aircraft's direction
            (its course to its exit: 000-179 odd thousands up to FL410, then FL450,
            FL490; 180-359 even thousands up to FL400, then FL430, FL470, FL510), so
            2,000 ft steps in RVSM. At most two levels up and two down are offered.
            Errors point at `/levels/min_ft` or `/levels/max_ft`.
          properties:
            min_ft:
              type: number
              default: 29000
              minimum: -2000
              maximum: 60000
            max_ft:
              type: number
              default: 41000
              minimum: -2000
              maximum: 60000
            semicircular:
              type: boolean
              default: true
        order_weights:
          type: object
          additionalProperties: false
          description: |
            What each order of a kind costs on top of its fuel, kg of fuel (a
            controller's or an ANSP's preference, e.g. avoiding level changes near a
            sector boundary). Each left out is 0: the cost is fuel alone, so optima
            compare with ToulBar2 on the exported `.wcsp`. Each in [0, 10000]; a value
            outside is a 422 pointing at `/order_weights/<kind>`. `extra_fuel_kg` of
            advisories stays fuel.
          properties:
            turn: {type: number, minimum: 0, maximum: 10000}
            speed: {type: number, minimum: 0, maximum: 10000}
            turn_and_speed: {type: number, minimum: 0, maximum: 10000}
            climb: {type: number, minimum: 0, maximum: 10000}
            descend: {type: number, minimum: 0, maximum: 10000}
        alternatives:
          type: boolean
          default: true
          description: |
            The controller's choice (issue 24): beside the least-fuel plan, the best
            plan of each label streams as `alternative` events, each checked by the
            same independent verify as an advisory: `fewest-clearances` (fewest
            aircraft manoeuvred, then fewest orders, then fuel), `horizontal-only`,
            `vertical-only`, `speed-only` (the least fuel with manoeuvres of that one
            kind, the direct order back to the route counting as the resumption),
            and `preferred-movers` when the request names movers. Each label is
            searched over the discretisations the least-fuel search finished, with
            their own trajectories, for at most 200 ms per discretisation; a
            conflict the service splits into clusters (a sector) streams none.
            `false`: the least-fuel stream alone.
        prefer_moving:
          type: array
          description: |
            Callsigns the `preferred-movers` alternative may move (empty: any). A
            callsign not in `aircraft`, listed twice, locked (`manoeuvrable: false`)
            or also in `avoid_moving` is a 422 pointing at `/prefer_moving/<i>`.
          items:
            type: string
        avoid_moving:
          type: array
          description: |
            Callsigns the `preferred-movers` alternative keeps on their direct
            flights. A callsign not in `aircraft` or listed twice is a 422
            pointing at `/avoid_moving/<i>`.
          items:
            type: string
        wind:
          description: |
            The wind over the conflict; absent: still air. One object is a uniform
            wind; a list gives layers, each applying from its `base_ft` up to the
            next layer's base (the lowest layer also below its base). At most 20
            layers, distinct bases; `base_ft` may be left out only in a list of one.
            Kinematics run in the air mass: orders change the heading and the
            airspeed, ground track and speed follow from the wind (see the motion
            rule above).
          oneOf:
            - $ref: "#/components/schemas/WindLayer"
            - type: array
              minItems: 1
              maxItems: 20
              items:
                $ref: "#/components/schemas/WindLayer"
    WindLayer:
      type: object
      description: A wind, meteorologically (where it blows from).
      required: [from_deg, speed_kt]
      additionalProperties: false
      properties:
        base_ft:
          type: number
          minimum: -2000
          maximum: 60000
          description: Lowest altitude the layer applies at, ft (required when there are several layers).
        from_deg:
          type: number
          minimum: 0
          maximum: 360
          description: Direction the wind blows from, degrees true.
        speed_kt:
          type: number
          minimum: 0
          maximum: 250
    Aircraft:
      type: object
      description: |
        An aircraft as surveillance reports it. `speed_kt` (true airspeed) or
        `ground_speed_kt`, or both, must be given; the service derives what it
        lacks through the wind triangle. The current state is always admissible:
        only the physically impossible is refused.
      required: [callsign, type, position, altitude_ft, exit]
      anyOf:
        - required: [speed_kt]
        - required: [ground_speed_kt]
      additionalProperties: false
      properties:
        callsign:
          type: string
          pattern: "^\\s*[A-Za-z0-9]{1,10}\\s*$"
          maxLength: 64
          description: |
            1 to 10 letters or digits, unique within the request. Blanks around it are
            trimmed once, on arrival: every advisory, loss and error names the trimmed one.
            (The raw string, blanks included, is at most 64 characters.)
        type:
          type: string
          pattern: "^[A-Z0-9]{2,4}$"
          description: |
            ICAO Doc 8643 aircraft type designator: 2 to 4 capital letters or digits (A320,
            B738; ZZZZ for a type without one); anything else is a 422 at `type`. Any designator is accepted: one in the
            performance table flies as its own row (`type`), a common variant as its family's
            row (`family`: B39M as B739, E75L as E170), anything else (ZZZZ included) as the
            row of its wake category (`fallback`: light C550, medium A320, heavy A333, super
            A388; medium when the category is not known). Each advisory reports the model
            used in `performance_model`.
        position:
          $ref: "#/components/schemas/Position"
        altitude_ft:
          type: number
          minimum: -2000
          maximum: 60000
          description: |
            Current pressure altitude, ft. From -2,000 ft (the lowest airfield on a
            high-pressure day) to 60,000 ft (above every airliner's ceiling).
        speed_kt:
          type: number
          exclusiveMinimum: 0
          maximum: 700
          description: |
            Current true airspeed, kt. Always admissible when physically possible (> 0 and at
            most 700 kt, faster than any subsonic aircraft): a speed outside the type's
            envelope widens the envelope used for the orders, so the aircraft may keep its
            speed or be slowed from it, but is never ordered faster than
            max(this speed, the type's maximum). May be left out when
            `ground_speed_kt` is given; when both are given and disagree with the
            wind by more than 5 kt, `speed_kt` wins and the response carries a
            warning at `ground_speed_kt`.
        ground_speed_kt:
          type: number
          exclusiveMinimum: 0
          maximum: 950
          description: Current ground speed, kt.
        track_deg:
          type: number
          minimum: 0
          maximum: 360
          description: |
            Current ground track, degrees true; default: towards the next route
            point (or the exit). Within 3 degrees of the course to the next point
            the aircraft is taken to fly its route; beyond, it is on a heading (the
            one that holds this track in the wind at its level), which it keeps
            until an order changes it. Its nominal (do-nothing) trajectory holds
            that heading to the end of the resolution period, then rejoins its
            route; a locked aircraft on a heading holds it throughout.
        route:
          type: array
          maxItems: 20
          description: |
            The points still ahead of the aircraft before its exit, in order. Its
            navigation turns at each without orders; a first point less than 0.5 NM
            away is being passed and is dropped (with a warning). The final order of
            a trajectory is `direct` to the point where the aircraft rejoins its
            route.
          items:
            $ref: "#/components/schemas/NamedPosition"
        exit:
          $ref: "#/components/schemas/NamedPosition"
        vertical_rate_fpm:
          type: number
          minimum: -8000
          maximum: 8000
          description: |
            Current vertical rate, ft/min (positive climbing). Below 300 ft/min in
            size it counts as level (ADS-B noise). A climb or descent needs a
            `cleared_level_ft` it points to (else 422): the aircraft goes on at its
            rate to that level, then levels off.
        cleared_level_ft:
          type: number
          minimum: -2000
          maximum: 60000
          description: |
            The level the aircraft is cleared to (from the selected altitude of a
            surveillance track). Without a rate, a cleared level other than the
            current one is reached at 1,500 ft/min climbing, 2,000 ft/min descending.
        manoeuvrable:
          type: boolean
          default: true
          description: |
            False for locked traffic (under another sector's control, in emergency,
            military, background): it keeps its nominal trajectory and gets no
            orders; every other aircraft stays separated from it.
        exit_speed_kt:
          type: number
          exclusiveMinimum: 0
          maximum: 700
          description: |
            Speed at the exit point, kt; defaults to `speed_kt`. The same limits as
            `speed_kt`, and it widens the envelope the same way.
        exit_by_s:
          type: number
          description: Optional latest time to reach the exit, seconds.
        performance:
          description: |
            Performance override, used instead of the model of `type` (reported as source
            `request`): its envelope and accelerations. Its `cruise_fuel_kg_per_s` is used by
            the paper's fuel model only (`--profile paper`); by default fuel comes from the
            fuel table of the row `type` resolves to.
          anyOf:
            - $ref: "#/components/schemas/Performance"
            - type: "null"
        mass_kg:
          type: number
          description: |
            The aircraft's mass, kg: the fuel table is read at it. It must lie within the
            table's empty (OEW) to maximum take-off mass (MTOW) of the row `type` resolves
            to (OpenAP 2.6.2's, e.g. A320 42,600 to 78,000 kg); outside, the request is
            refused with 422 naming `/aircraft/{i}/mass_kg`. Absent: the table's reference
            mass, halfway from OEW to MTOW. Ignored by the paper's fuel model.
    NamedPosition:
      description: A route point or an exit, with an optional fix name (1 to 12 letters or digits, blanks around them trimmed; upper-cased).
      oneOf:
        - type: object
          required: [x_nm, y_nm]
          additionalProperties: false
          properties:
            name:
              $ref: "#/components/schemas/FixName"
            x_nm:
              type: number
            y_nm:
              type: number
        - type: object
          required: [lat_deg, lon_deg]
          additionalProperties: false
          properties:
            name:
              $ref: "#/components/schemas/FixName"
            lat_deg:
              type: number
            lon_deg:
              type: number
    FixName:
      type: string
      pattern: "^\\s*[A-Za-z0-9]{1,12}\\s*$"
      maxLength: 64
      description: A fix name, 1 to 12 letters or digits (blanks around them trimmed; at most 64 characters with them).
    Position:
      description: A position, in the local plane or WGS84 (one kind per request).
      oneOf:
        - $ref: "#/components/schemas/PlanePosition"
        - $ref: "#/components/schemas/GeoPosition"
    PlanePosition:
      type: object
      description: Local plane, NM; x east, y north.
      required: [x_nm, y_nm]
      additionalProperties: false
      properties:
        x_nm:
          type: number
        y_nm:
          type: number
    GeoPosition:
      type: object
      description: WGS84, degrees.
      required: [lat_deg, lon_deg]
      additionalProperties: false
      properties:
        lat_deg:
          type: number
        lon_deg:
          type: number
    Performance:
      type: object
      required: [min_speed_kt, max_speed_kt, cruise_speed_kt, accel_kt_per_s, decel_kt_per_s, cruise_fuel_kg_per_s]
      additionalProperties: false
      properties:
        min_speed_kt:
          type: number
        max_speed_kt:
          type: number
        cruise_speed_kt:
          type: number
        accel_kt_per_s:
          type: number
        decel_kt_per_s:
          type: number
        cruise_fuel_kg_per_s:
          type: number
    ForbiddenZone:
      type: object
      description: A polygon aircraft must not enter.
      required: [polygon]
      additionalProperties: false
      properties:
        name:
          type: [string, "null"]
          minLength: 1
          maxLength: 32
          pattern: "\\S"
          description: At most 32 characters, not all blank (`LF-R 45 A`); left out or null, `zone N`.
        polygon:
          type: array
          minItems: 3
          items:
            $ref: "#/components/schemas/Position"
        floor_ft:
          type: number
          minimum: -2000
          maximum: 60000
          description: Lowest altitude of the zone, ft; left out, from the ground. Below `ceiling_ft`.
        ceiling_ft:
          type: number
          minimum: -2000
          maximum: 60000
          description: Highest altitude of the zone, ft; left out, no top. A trajectory may fly over or under it.
    # --------------------------------------------------------------- responses
    Warning:
      type: object
      description: Something accepted that deserves a word, at a field of the request.
      additionalProperties: false
      required: [pointer, message]
      properties:
        pointer:
          type: string
          description: JSON Pointer (RFC 6901) into the request body, e.g. `/aircraft/3/ground_speed_kt`.
        message:
          type: string
    Created:
      type: object
      additionalProperties: false
      required: [id, state, links, warnings]
      properties:
        warnings:
          type: array
          description: What validation accepted with a word (a ground speed that disagrees with the wind triangle, a route point being passed).
          items:
            $ref: "#/components/schemas/Warning"
        id:
          type: string
        state:
          type: string
          enum: [running, done]
        links:
          type: object
          additionalProperties: false
          required: [self, events]
          properties:
            self:
              type: string
              description: "`/v1/conflicts/{id}`"
            events:
              type: string
              description: "`/v1/conflicts/{id}/events`"
    ConflictState:
      type: object
      additionalProperties: false
      required: [id, state, elapsed_ms, deadline_s, advisories, best, done, warnings, refused_advisories, bound]
      properties:
        warnings:
          type: array
          description: The request's warnings, as in the 201 response.
          items:
            $ref: "#/components/schemas/Warning"
        refused_advisories:
          type: integer
          minimum: 0
          description: Advisories the independent check refused so far, each a `warning` event of the stream (a `Last-Event-ID` replay sends advisories only, not these).
        id:
          type: string
        state:
          type: string
          enum: [running, done]
        elapsed_ms:
          type: integer
          minimum: 0
        deadline_s:
          type: number
        advisories:
          type: integer
          minimum: 0
          description: Number of advisories found so far.
        best:
          description: Best advisory so far, null if none yet.
          anyOf:
            - $ref: "#/components/schemas/Advisory"
            - type: "null"
        done:
          description: The `done` event once the search is over, null while running.
          anyOf:
            - $ref: "#/components/schemas/DoneEvent"
            - type: "null"
        bound:
          description: The latest lower bound a `progress` event carried, its gap against `best`; null until one is known.
          anyOf:
            - $ref: "#/components/schemas/RungBound"
            - type: "null"
        superseded_by:
          type: string
          description: The id of the conflict that superseded this one, once one has (absent otherwise).
    Discretisation:
      type: object
      description: The discretisation of the manoeuvre space being searched.
      additionalProperties: false
      required: [segments, max_orders, granularity]
      properties:
        segments:
          type: integer
          minimum: 1
        max_orders:
          type: integer
          minimum: 0
        granularity:
          type: integer
          minimum: 1
    Advisory:
      type: object
      description: Data of the `advisory` SSE event (whose `id:` is `seq`), and `best` of ConflictState.
      additionalProperties: false
      required: [seq, elapsed_ms, emitted_at, solver, discretisation, proven_optimal, cost_g, total_fuel_kg, extra_fuel_kg, min_separation_nm, min_separation_flown_nm, separated, losses, aircraft, assumptions]
      properties:
        seq:
          type: integer
          minimum: 0
          description: |
            1, 2, 3, ... within a conflict; each advisory is better than the previous
            one (or the same one, now `proven_optimal`). 0 for the plan of an
            `alternative` event and for a probe's answer, which are not advisories of
            the stream.
        elapsed_ms:
          type: integer
          minimum: 0
          description: Time since the request's arrival when the advisory was found.
        emitted_at:
          type: string
          format: date-time
          description: |
            When the service sent it, UTC, to the millisecond (truncated). No order
            of it is earlier than this plus `assumptions.reaction_s`.
        assumptions:
          $ref: "#/components/schemas/Assumptions"
        solver:
          type: string
          enum: [greedy, exact, sbf-classic, toulbar2, direct, lns, best_effort, carried_over, probe]
          description: |
            What found it: `probe` (the trial orders of `POST /v1/probe`, flown as
            given, the other aircraft on their direct flights), `carried_over` (the plan of the solve this request
            `supersedes`, re-timed, offered first when still legal and separated),
            `greedy`, `exact` (the exact search of `discretisation`),
            `sbf-classic` (the paper's SBF on `discretisation`, when the request asked
            for `solver: sbf-classic`), `toulbar2` (only offline, `lumberjack solve
            --solver toulbar2`),
            `direct` (the direct flights are already separated), `lns` (the
            large-neighbourhood search that improves an answer of a discretisation the
            exact search cannot close, from 10 aircraft), `best_effort` (no separated set
            exists in `discretisation`: the advisory keeps the largest separation it can
            for the pairs in `losses`, restores it as early as it can, and is flagged
            `separated: false`).
        discretisation:
          $ref: "#/components/schemas/Discretisation"
        proven_optimal:
          type: boolean
          description: Optimal within `discretisation` (not over every possible manoeuvre).
        cost_g:
          type: integer
          description: The search's cost, total fuel in integer grams; never rises among the separated advisories of a stream (best efforts and partial sector advisories come before them, see `sector`).
        total_fuel_kg:
          type: number
        extra_fuel_kg:
          type: number
          description: Total fuel minus the fuel of every aircraft flying direct to its exit; never rises among the separated advisories of a stream (a partial sector advisory counts only its resolved clusters' orders, see `sector`).
        min_separation_nm:
          type: [number, "null"]
          description: Smallest horizontal distance between two aircraft while they are vertically closer than `vertical_separation_ft` (3-D); null when no pair ever is.
        min_separation_flown_nm:
          type: [number, "null"]
          description: |
            The separation guaranteed for any execution within the request's
            assumptions (`execution_delay_s`, `bank_deg`): the smallest planned
            distance less both aircraft's `buffer_nm`, while vertically too close;
            null when no pair ever is. Equal to `min_separation_nm` when the request
            gives neither assumption.
        separated:
          type: boolean
          description: |
            False for a best-effort advisory: the conflict is already under way (a
            pair is closer than the minima at T+0, or will be before any order can
            take effect, or locked traffic leaves no separated solution), and this is
            the advisory that keeps the smallest separation as large as possible,
            restoring it as early as possible. Never a separated solution: `losses`
            says which pairs lose separation, when. False exactly when `losses` is
            not empty; every pair not listed keeps the minima throughout.
        losses:
          type: array
          items:
            $ref: "#/components/schemas/Loss"
        aircraft:
          type: array
          items:
            $ref: "#/components/schemas/AircraftAdvisory"
        sector:
          $ref: "#/components/schemas/SectorState"
        alternatives:
          type: array
          description: |
            The latest `alternative` sent of each label before this advisory
            (absent when none), against this advisory; its plan is in the
            `alternative` event of that `alternative_seq`.
          items:
            $ref: "#/components/schemas/AlternativeSummary"
    AlternativeSummary:
      type: object
      additionalProperties: false
      required: [label, alternative_seq, aircraft_moved, orders, cost_g, extra_fuel_kg]
      properties:
        label:
          $ref: "#/components/schemas/AlternativeLabel"
        alternative_seq:
          type: integer
          minimum: 1
        aircraft_moved:
          type: integer
          minimum: 0
        orders:
          type: integer
          minimum: 0
        cost_g:
          type: integer
        extra_fuel_kg:
          type: number
          description: Its fuel less the advisory's that carries it, kg.
    AlternativeLabel:
      type: string
      enum: [fewest-clearances, horizontal-only, vertical-only, speed-only, preferred-movers]
      description: |
        What an alternative optimises: `fewest-clearances` (fewest aircraft
        manoeuvred, then fewest orders, then fuel), `horizontal-only` (turns only),
        `vertical-only` (level changes only), `speed-only` (speed changes only), each
        the least fuel with its one kind of manoeuvre (and the direct orders back to
        the route); `preferred-movers` (the least fuel moving only the request's
        `prefer_moving`, never its `avoid_moving`).
    AlternativeEvent:
      type: object
      description: |
        Data of the `alternative` SSE event (issue 24): a plan of one label, strictly
        better by its label's measure than the last `alternative` of the same label
        (fewest aircraft, then orders, then `cost_g` for `fewest-clearances`;
        `cost_g` for the others), checked by the independent verify as an advisory
        is, and never with an order due within `reaction_s` of its sending. When the
        least-fuel plan itself is of a label and better by its measure, it is sent
        as that label's alternative, so that no label shows worse than the plan
        beside it.
      additionalProperties: false
      required: [label, alternative_seq, against_seq, extra_fuel_kg, aircraft_moved, orders, advisory]
      properties:
        label:
          $ref: "#/components/schemas/AlternativeLabel"
        alternative_seq:
          type: integer
          minimum: 1
          description: 1, 2, 3, ... over every label of the conflict.
        against_seq:
          type: [integer, "null"]
          description: The `seq` of the advisory shown when it was sent (null before the first).
        extra_fuel_kg:
          type: [number, "null"]
          description: |
            Its fuel less that advisory's, kg; negative only while a cheaper
            least-fuel plan is held back by `min_improvement_*` (null before the
            first advisory).
        aircraft_moved:
          type: integer
          minimum: 0
          description: Aircraft given at least one order.
        orders:
          type: integer
          minimum: 0
          description: Orders over every aircraft, the direct orders back to the route included.
        advisory:
          $ref: "#/components/schemas/Advisory"
    ProbeRequest:
      type: object
      description: |
        `POST /v1/probe` body: a conflict as `POST /v1/conflicts` takes it (checked
        the same way: its errors point under `/conflict`) and the orders a
        controller wants to try.
      additionalProperties: false
      required: [conflict, orders]
      properties:
        conflict:
          $ref: "#/components/schemas/ConflictRequest"
        orders:
          type: array
          items:
            $ref: "#/components/schemas/Trial"
        complete:
          type: boolean
          default: false
          description: Also search the least-fuel plan of the other aircraft with these orders held.
    Trial:
      type: object
      additionalProperties: false
      required: [callsign, orders]
      description: |
        The orders tried for one aircraft, in time order, the last a `direct` back to
        the route. 422 on `/orders/<k>/callsign` for a callsign not in the conflict, a
        locked aircraft or a second trial of one aircraft; on
        `/orders/<k>/orders/<j>/t_s` for an order in the past (before T+0) or before
        the freeze horizon (`assumptions.earliest_order_s`); on the order's field for
        one missing or out of range; on `/orders/<k>/orders` for no orders at all (an
        aircraft left out flies its direct flight) or a plan that cannot be flown
        legally (envelope, forbidden zone, due time).
      properties:
        callsign:
          type: string
        orders:
          type: array
          items:
            $ref: "#/components/schemas/TrialOrder"
    TrialOrder:
      type: object
      additionalProperties: false
      required: [t_s, kind]
      description: One order, as an advisory's `Order` gives it, by its effect.
      properties:
        t_s:
          type: number
          description: Seconds since T+0.
        kind:
          type: string
          enum: [turn, speed, turn_and_speed, direct, climb, descend]
        turn_direction:
          type: string
          enum: [left, right]
          description: For a turn.
        turn_deg:
          type: number
          description: For a turn, degrees, positive (at most 90).
        speed_kt:
          type: number
          description: |
            True airspeed for a speed change; for a `direct`, the speed to resume
            (absent: the aircraft's exit speed).
        waypoint:
          type: string
          description: "The route point of a `direct`, by name (absent: the exit)."
        level_ft:
          type: number
          description: |
            For a climb or a descent: one of the aircraft's levels (or its requested
            one), above it for a `climb`, below it for a `descend` (otherwise a 422:
            the trial cannot be flown as given).
    ProbeResult:
      type: object
      description: |
        The answer of `POST /v1/probe`: the trial orders flown as given, every other
        aircraft on its direct flight, over the horizon (until the later exit of
        each pair, in 3-D). `flown` is that picture as an advisory, checked by the
        independent verify before the answer leaves (its losses real, every other
        pair separated); an answer the check does not confirm is a 500.
      additionalProperties: false
      required: [separated, losses, total_fuel_kg, extra_fuel_kg, min_separation_nm, flown]
      properties:
        separated:
          type: boolean
        losses:
          type: array
          description: Every loss of separation, pair and times (to the millisecond).
          items:
            $ref: "#/components/schemas/Loss"
        total_fuel_kg:
          type: number
        extra_fuel_kg:
          type: number
          description: Over every aircraft's direct flight.
        min_separation_nm:
          type: [number, "null"]
        flown:
          $ref: "#/components/schemas/Advisory"
        completion:
          $ref: "#/components/schemas/Completion"
    Completion:
      type: object
      description: |
        The least-fuel plan of the other aircraft with the trial orders held, searched
        on the first discretisations of the ladder within the probe's 80 ms.
      additionalProperties: false
      required: [found, stopped]
      properties:
        found:
          type: boolean
        stopped:
          description: "Why the search stopped before finding one (null: it searched them all, or found one)."
          oneOf:
            - type: "null"
            - type: string
              enum: [deadline, cancelled, steps, memory]
        advisory:
          $ref: "#/components/schemas/Advisory"
        extra_fuel_kg:
          type: number
          description: Its fuel less the trial picture's, kg.
    SectorState:
      type: object
      description: |
        Present when the request was solved cluster by cluster (a sector: more than 24
        aircraft, or more than one cluster of conflicts), absent when it was solved as one
        instance. The clusters are taken in order of urgency (the earliest predicted loss
        of separation first) and advisories stream from the first resolved cluster on.
        **Partial or complete.** `complete: false` is a *partial* advisory: some cluster
        has no plan yet (`pending`). Only the `resolved` clusters' aircraft carry orders;
        every other aircraft flies its nominal trajectory, the pending clusters' conflicts
        are listed in `losses`, and the advisory is never `separated`: act on the resolved
        clusters' orders only. `complete: true`: every cluster has a plan (its orders are in
        the advisory, a `best_effort` cluster's flagged by `separated: false` and its
        `losses`). `extra_fuel_kg` and `cost_g` never rise among complete separated
        advisories; partial ones come first, each resolving one more cluster or costing
        less, and any separated advisory replaces them. The best advisory is still the last
        one before `done`.
      additionalProperties: false
      required: [complete, resolved, clusters]
      properties:
        complete:
          type: boolean
          description: Every cluster has a plan (resolved, or a best effort).
        resolved:
          type: integer
          minimum: 0
          description: How many clusters have a separated plan.
        clusters:
          type: array
          description: In order of urgency.
          items:
            allOf:
              - $ref: "#/components/schemas/Cluster"
            type: object
            required: [callsigns]
            properties:
              callsigns:
                type: array
                description: Its aircraft in conflict.
                items:
                  type: string
    Cluster:
      type: object
      description: A cluster of a sector solved cluster by cluster, in an advisory's `sector` and in `progress` events.
      required: [id, aircraft, moving, locked, state, first_loss_s]
      properties:
        id:
          type: integer
          minimum: 0
          description: Its place in the order of urgency (0 is the most urgent).
        aircraft:
          type: integer
          minimum: 1
          description: Its aircraft in conflict.
        moving:
          type: integer
          minimum: 0
          description: How many of them may manoeuvre.
        locked:
          type: integer
          minimum: 0
          description: Aircraft its instance holds on their nominal trajectories (locked members, and traffic in reach in no conflict).
        state:
          type: string
          enum: [pending, best_effort, resolved]
          description: |
            `pending`: no plan yet, its aircraft fly their nominal trajectories;
            `best_effort`: no separated plan exists within its search space (flagged; in a
            partial advisory its aircraft fly their nominal trajectories); `resolved`: a
            separated plan, whose orders are in the advisory.
        first_loss_s:
          type: number
          description: When its first loss of separation begins on the nominal trajectories, seconds after T+0 (its urgency).
    Assumptions:
      type: object
      description: What an advisory was planned for, as the request gave it (or its defaults).
      additionalProperties: false
      required: [reaction_s, execution_delay_s, bank_deg, earliest_order_s, state_time]
      properties:
        reaction_s:
          type: [number, "null"]
          description: Null in the idealised world (orders from T+0).
        execution_delay_s:
          type: number
        bank_deg:
          type: [number, "null"]
          description: Null for point turns.
        earliest_order_s:
          type: number
          minimum: 0
          description: The freeze horizon, s from `state_time`; no order of the stream is earlier.
        state_time:
          type: string
          format: date-time
          description: T+0 of every `t_s`, UTC.
    Loss:
      type: object
      description: A loss of separation of a best-effort advisory.
      additionalProperties: false
      required: [pair, from_s, to_s, min_separation_nm]
      properties:
        pair:
          type: array
          minItems: 2
          maxItems: 2
          items:
            type: string
          description: The two callsigns, in request order.
        from_s:
          type: number
          minimum: 0
          description: When the pair comes within both minima, seconds since T+0.
        to_s:
          type: number
          description: When it is separated again.
        min_separation_nm:
          type: number
          minimum: 0
          description: The smallest horizontal distance during the loss.
    AircraftAdvisory:
      type: object
      additionalProperties: false
      required: [callsign, performance_model, fuel_kg, extra_fuel_kg, exit_t_s, orders, trajectory]
      properties:
        callsign:
          type: string
        performance_model:
          $ref: "#/components/schemas/PerformanceModel"
        fuel_kg:
          type: number
        extra_fuel_kg:
          type: number
        exit_t_s:
          type: number
          description: Time at the exit, seconds since T+0; the last trajectory point is there.
        orders:
          type: array
          items:
            $ref: "#/components/schemas/Order"
        trajectory:
          type: array
          minItems: 1
          description: |
            Breakpoints from T+0 to the exit, flown by the motion rule (see the
            top of this document). After its last point an aircraft flies on
            straight at its last heading and speed, in the wind, level
            (separation is checked until the later of two aircraft's exits). A
            locked aircraft's trajectory is its nominal one, without orders.
          items:
            $ref: "#/components/schemas/TrajectoryPoint"
    PerformanceModel:
      type: object
      description: The performance model the aircraft's trajectory was flown and costed with.
      additionalProperties: false
      required: [source, model, fuel_model, fuel_source, mass_kg, mass_source]
      properties:
        source:
          type: string
          enum: [type, family, fallback, request]
          description: |
            `type`: the designator's own table row; `family`: the row of its family;
            `fallback`: the row of its engine class (jet, turboprop, piston; ICAO Doc 8643)
            and wake category (a medium jet when unknown); `request`: the request's
            `performance`.
        model:
          type: string
          description: The table row's designator (e.g. A320), or the requested type for `request`.
        fuel_model:
          type: string
          enum: [tables, paper]
          description: |
            `tables` (the default): the fuel table of the row (`model`, or the row the
            requested type resolves to), generated from OpenAP 2.6.2 by
            `scripts/fuel-tables.py` (turboprops: published estimates), interpolated at the
            mass, true airspeed, level and vertical rate; `paper`: the paper's parabola
            around one cruise speed (`lumberjack serve --profile paper`).
        fuel_source:
          type: string
          description: |
            Where the fuel figures come from, e.g. `openap 2.6.2 FuelFlow('A320').enroute`,
            an estimate's published figures, or the paper's model.
        mass_kg:
          type: [number, "null"]
          description: The mass the table was read at, kg; null with the paper's model.
        mass_source:
          type: [string, "null"]
          enum: [request, reference, null]
          description: |
            `request`: the request's `mass_kg`; `reference`: halfway from OEW to MTOW; null
            with the paper's model.
    Order:
      type: object
      description: One ATC instruction. Fields not relevant to `kind` are null but present.
      additionalProperties: false
      required: [t_s, at, kind, turn_direction, turn_deg, heading_deg, speed_kt, speed_change_pct, waypoint, level_ft, vertical_rate_fpm, text]
      properties:
        t_s:
          type: number
          description: When to issue it, seconds since T+0 (the request's `state_time`).
        at:
          type: string
          format: date-time
          description: When to issue it, UTC (`state_time` + `t_s`, to the millisecond, truncated).
        kind:
          type: string
          enum: [turn, speed, turn_and_speed, direct, climb, descend]
          description: |
            `direct`: proceed direct to the route point `waypoint` (the next one or
            a later one; the exit last), then fly the route on: the final order of
            every trajectory with manoeuvres. `climb`/`descend`: to `level_ft` at
            `vertical_rate_fpm`, heading and speed unchanged (the navigation keeps
            flying the route).
        turn_direction:
          type: [string, "null"]
          enum: [left, right, null]
        turn_deg:
          type: [number, "null"]
          description: Turn amount, degrees.
        heading_deg:
          type: [number, "null"]
          description: |
            Resulting heading, degrees (0 = north, clockwise): true at the aircraft
            when the request was in lat/lon, the plane's with x/y positions.
        speed_kt:
          type: [number, "null"]
          description: Resulting speed, kt.
        speed_change_pct:
          type: [number, "null"]
          description: Speed change, percent (negative = slow down).
        waypoint:
          type: [string, "null"]
          description: |
            The point of a `direct` order: its fix name, `EXIT` for an unnamed
            exit, `WP<k>` for the k-th unnamed route point.
        level_ft:
          type: [number, "null"]
          description: The level a `climb`/`descend` order clears the aircraft to, ft.
        vertical_rate_fpm:
          type: [number, "null"]
          description: |
            The rate of a `climb`/`descend` order, ft/min, positive (the type's, from
            OpenAP: at the level it starts from for a climb).
        text:
          type: string
          description: The order in ATC phrasing, e.g. "AFR123 TURN LEFT 20 DEGREES", "AFR123 PROCEED DIRECT TOP", "AFR123 DESCEND TO FL340, AT 1200 FEET PER MINUTE OR GREATER" (a level change's `vertical_rate_fpm` rounded up to 100 ft/min, the least its vertical band assumes).
    TrajectoryPoint:
      type: object
      description: |
        A point of a trajectory; the motion from it to the next is the motion
        rule's (see the top of this document). `lat_deg`/`lon_deg` are present
        only when the request used lat/lon.
      additionalProperties: false
      required: [t_s, x_nm, y_nm, speed_kt, heading_deg, alt_ft, vertical_rate_fpm, ground_speed_kt, track_deg, buffer_nm, vertical_band]
      properties:
        t_s:
          type: number
        x_nm:
          type: number
        y_nm:
          type: number
        speed_kt:
          type: number
          description: True airspeed.
        heading_deg:
          type: number
          description: |
            Heading flown from this point on (in the air mass): true at the point
            when the request was in lat/lon (see `plane_heading_deg`), the plane's
            with x/y positions.
        plane_heading_deg:
          type: number
          description: |
            Only when the request was in lat/lon: the same heading in the plane of
            `x_nm`/`y_nm`, the one the motion rule holds (the plane's north is true
            north only at the centre of the request's positions).
        alt_ft:
          type: number
        vertical_rate_fpm:
          type: number
          description: From this point on, ft/min; the next point's altitude is this point's plus it.
        ground_speed_kt:
          type: number
          description: Over the ground from this point on (the speed in still air).
        track_deg:
          type: number
          description: Ground track from this point on (the heading in still air).
        buffer_nm:
          type: number
          minimum: 0
          description: |
            Room kept around the aircraft from this point on for the way the plan
            will be flown: late orders (`execution_delay_s`) and turns flown as arcs
            (`bank_deg`), NM. Separation keeps both aircraft's buffers on top of the
            minimum; 0 when the request gives neither.
        vertical_band:
          type: [object, "null"]
          additionalProperties: false
          required: [min_ft, max_ft]
          description: |
            While a level change may be under way as flown (the motion rule): every
            altitude the aircraft may be at from this point on, whatever `alt_ft`
            says; separation counts all of them. `null`: at the planned altitude.
          properties:
            min_ft: {type: number}
            max_ft: {type: number}
        lat_deg:
          type: number
        lon_deg:
          type: number
    ProgressEvent:
      type: object
      description: Data of the `progress` SSE event.
      additionalProperties: false
      required: [phase, discretisation, elapsed_ms, trajectories, nodes, compat_checks, improved, reason, bound]
      properties:
        phase:
          type: string
          enum: [started, bounded, finished, abandoned]
          description: |
            `bounded`: the discretisation's lower bound is known (`bound`) and its search
            goes on; `finished`: searched through (`bound` then holds its optimum).
        discretisation:
          $ref: "#/components/schemas/Discretisation"
        elapsed_ms:
          type: integer
          minimum: 0
          description: Time since the request's arrival.
        trajectories:
          type: array
          description: Number of candidate trajectories, per aircraft (request order).
          items:
            type: integer
            minimum: 0
        nodes:
          type: integer
          minimum: 0
        compat_checks:
          type: integer
          minimum: 0
        improved:
          type: boolean
          description: Whether this discretisation produced a better advisory.
        reason:
          type: [string, "null"]
          enum: [deadline, cancelled, memory, steps, null]
          description: |
            Why the discretisation was abandoned; null unless `phase` is `abandoned`.
            `deadline`: the deadline came first; `cancelled`: the solve was cancelled
            (DELETE, the client went away, shutdown); `memory`: its trajectory sets,
            compatibility rows or search heap would have exceeded the memory budget (its
            own, or what the other solves left of the process's `--memory-limit`). `steps`: its step
            budget ran out; only the offline `lumberjack solve` and `bench` set a step
            budget, so the service never sends it.
        bound:
          description: On `bounded` and `finished`, how good the best answer is against this discretisation; null otherwise.
          anyOf:
            - $ref: "#/components/schemas/RungBound"
            - type: "null"
        cluster:
          description: In a sector solved cluster by cluster, the cluster the discretisation belongs to (with its state); absent otherwise.
          allOf:
            - $ref: "#/components/schemas/Cluster"
    RungBound:
      type: object
      description: |
        A lower bound of one discretisation's optimum, against the best answer so far. The
        bound is the exact search's at its root (each aircraft's cheapest trajectory that
        could still beat the best, plus, over disjoint pairs of aircraft that can conflict,
        what their cheapest compatible pair costs beyond that), or the discretisation's
        optimum once searched through; it is capped at the best, so the gap is never
        negative.
      additionalProperties: false
      required: [discretisation, lower_bound_g, floor_g, best_cost_g, gap_g, gap]
      properties:
        discretisation:
          $ref: "#/components/schemas/Discretisation"
        lower_bound_g:
          type: integer
          description: No answer within `discretisation` costs less (grams, as `cost_g`); at most `best_cost_g`.
        floor_g:
          type: integer
          description: Every aircraft's cheapest trajectory in `discretisation`, summed (grams).
        best_cost_g:
          type: [integer, "null"]
          description: The `cost_g` of the best answer the gap is measured against; null before any answer.
        gap_g:
          type: [integer, "null"]
          minimum: 0
          description: "`best_cost_g - lower_bound_g`: the most the best answer could still fall within `discretisation`."
        gap:
          type: [number, "null"]
          minimum: 0
          maximum: 1
          description: "`gap_g` as a fraction of `best_cost_g - floor_g` (the best's cost above the floor); 0 is proven optimal within `discretisation`."
    DoneEvent:
      type: object
      description: Data of the `done` SSE event; also `done` of ConflictState.
      additionalProperties: false
      required: [reason, elapsed_ms, advisories]
      properties:
        reason:
          type: string
          enum: [deadline, exhausted, cancelled, no_solution, shutdown, error, superseded, steps]
          description: |
            `superseded`: a request with `supersedes` naming this conflict replaced
            it (`superseded_by` names it); `deadline`: the deadline was reached; `exhausted`: every discretisation
            was searched (or the conflict needed no orders); `cancelled`: DELETE, or
            the client of a POST stream went away; `no_solution`: no discretisation
            has a solution (a conflict already under way gets a best-effort advisory,
            `separated: false`, instead); `shutdown`: the service was stopping and cut the search
            short; `error`: the search failed (an `error` event came first; the best
            advisory so far stands); `steps`: the step budget ran out (only offline,
            `lumberjack solve` and `bench`: the service sets none).
        elapsed_ms:
          type: integer
          minimum: 0
        advisories:
          type: integer
          minimum: 0
        superseded_by:
          type: string
          description: The id of the conflict that superseded this one (reason `superseded` only).
    ErrorEvent:
      type: object
      description: Data of the `error` SSE event.
      additionalProperties: false
      required: [message]
      properties:
        message:
          type: string
    WarningEvent:
      type: object
      description: |
        Data of the `warning` SSE event: an advisory the independent check
        refused (it is not sent, and never becomes `best`). Every advisory is
        checked against the request where it leaves: on the replica whose search
        found it, and again on a replica that reads it from the event store (a
        mirror, or a takeover before it resumes the solve).
      additionalProperties: false
      required: [source, seq, solver, cost_g, extra_fuel_kg, separated, check, message, elapsed_ms]
      properties:
        source:
          type: string
          enum: [search, store]
          description: "`search`: found by this replica's search; `store`: read from the event store."
        seq:
          type: [integer, "null"]
          minimum: 1
          description: The `seq` it was stored with (`source` `store`); null for one of the search's own.
        solver:
          description: What found it (an advisory's `solver`); null when the stored copy does not read as an advisory.
          oneOf:
            - type: "null"
            - type: string
              enum: [greedy, exact, sbf-classic, toulbar2, direct, lns, best_effort, carried_over, probe]
        cost_g:
          type: integer
        extra_fuel_kg:
          type: number
        separated:
          type: boolean
        check:
          type: string
          enum: [aircraft, malformed, separation, orders, level, losses, start, exit, envelope, zone, turn, assumptions, unchecked]
          description: |
            The promise it broke: `aircraft` not the request's aircraft in its
            order; `malformed` a trajectory that does not follow the motion rule
            (or JSON that cannot be read); `separation` closer than the minima,
            or too close to them to prove; `orders` an order before the freeze
            horizon or for a locked aircraft; `level` a level order the request
            does not allow; `losses` a best effort's losses not as flown; `start`
            not the requested start state; `exit` not at its exit by its due
            time; `envelope` a speed outside the envelope; `zone` into a
            forbidden zone; `turn` an order turning more than 90 degrees;
            `assumptions` planned for another delay, reaction time or freeze
            horizon; `unchecked` the check could not be run (too costly, or the
            stored request cannot be read by this replica's version).
        message:
          type: string
          description: Why, in words (callsigns, times, distances).
        elapsed_ms:
          type: integer
          minimum: 0
    ServerSentEvent:
      type: object
      description: |
        One event of a `text/event-stream` response, as its SSE fields (the
        schema of each event, not of the stream: OpenAPI 3.1 has no
        `itemSchema`). `data` is one line of JSON whose schema depends on
        `event`. `id` is set on advisories (their `seq`); an SSE client keeps
        the last one for the events after it. Keep-alive comments carry no
        event.
      required: [event, data]
      properties:
        event:
          type: string
          enum: [advisory, progress, done, error, warning, alternative]
        data:
          type: string
          contentMediaType: application/json
        id:
          type: string
          pattern: "^[0-9]+$"
        retry:
          type: integer
          minimum: 0
      oneOf:
        - properties:
            event: {const: advisory}
            data:
              contentSchema: {$ref: "#/components/schemas/Advisory"}
          required: [id]
        - properties:
            event: {const: progress}
            data:
              contentSchema: {$ref: "#/components/schemas/ProgressEvent"}
        - properties:
            event: {const: done}
            data:
              contentSchema: {$ref: "#/components/schemas/DoneEvent"}
        - properties:
            event: {const: error}
            data:
              contentSchema: {$ref: "#/components/schemas/ErrorEvent"}
        - properties:
            event: {const: warning}
            data:
              contentSchema: {$ref: "#/components/schemas/WarningEvent"}
        - properties:
            event: {const: alternative}
            data:
              contentSchema: {$ref: "#/components/schemas/AlternativeEvent"}
    Problem:
      type: object
      description: RFC 9457 problem details.
      additionalProperties: false
      required: [type, title, status, detail, errors]
      properties:
        type:
          type: string
          description: "`about:blank` or a URI identifying the problem type."
        title:
          type: string
        status:
          type: integer
          minimum: 400
          maximum: 599
        detail:
          type: string
        errors:
          type: array
          description: Offending fields (may be empty).
          items:
            type: object
            additionalProperties: false
            required: [pointer, reason]
            properties:
              pointer:
                type: string
                description: JSON Pointer (RFC 6901) into the request body, e.g. `/aircraft/2/speed_kt`.
              reason:
                type: string
    ExampleSummary:
      type: object
      additionalProperties: false
      required: [name, title, aircraft]
      properties:
        name:
          type: string
        title:
          type: string
        aircraft:
          type: integer
          minimum: 1
          description: Number of aircraft in the example.
