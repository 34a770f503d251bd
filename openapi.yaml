openapi: 3.1.0
info:
  title: gaswarm
  version: 0.1.0
  summary: Full-coverage flight paths for UAV swarms on cell-grid maps, planned by a genetic algorithm.
  description: |
    Submit a mission (a map, a number of UAVs, optional starts and GA parameters) as a job,
    follow its progress, and read the plan: one path of cells per UAV.
    Jobs are stored (SQLite) before they are accepted and survive restarts.
    Every error is an RFC 9457 problem (`application/problem+json`) whose `detail` names the
    field or cell at fault; input faults also carry `field` and a JSON `pointer` into the request.
  license:
    name: MIT
security:
  - {}
  - bearerAuth: []
servers:
  - url: http://127.0.0.1:8080
tags:
  - name: jobs
  - name: exports
    description: |
      A finished job's plan in the formats ground stations and dashboards load. Each export of a finished job is rendered once, on its first `GET`, and then served from a file with its `Content-Length` (a `HEAD` never renders; it answers with the length once the export was rendered); requests for one export that arrive together wait for one render.
  - name: maps
  - name: fields
  - name: operations
  - name: web
paths:
  /v1/jobs:
    post:
      tags: [jobs]
      operationId: createJob
      summary: Submit a mission
      description: |
        Validates the mission synchronously (400/415/422 on bad input, never 202), stores the
        job, queues it, and answers 202 with its `Location`.
        A full queue answers 503 with `Retry-After`; so does a store that cannot take the job
        (`urn:gaswarm:problem:store-unavailable`: the database cannot be reached or written), and
        then nothing was stored. A client past its submission rate or its share of the queue
        gets 429, and a store at its size cap or a nearly full disk 507, both with `Retry-After`.
        Work limits (`--max-map-side`, `--max-free-cells`, `--max-uavs`, `--max-population`,
        `--max-generations`, `--max-evaluations`, `--max-revisit-restarts`,
        `--max-revisit-budget`, `--max-job-memory` against the job's estimated peak memory,
        `--max-time-limit` against `time_limit_s`) are refused with 422 naming the field and
        the flag.

        With an `Idempotency-Key`, a retry with the same key and the same body answers 200 with
        the job made by the first request (its current state, `Idempotent-Replayed: true`) and
        queues nothing; the same key with another body answers 422
        (`urn:gaswarm:problem:idempotency-conflict`, `field: Idempotency-Key`).
        Keys are scoped by bearer token and expire with their job (`--retention`).
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: 'A Structured-Field string (`"8e03978e-40d5-43e8-bc93-6894a57f9324"`) or a bare token; 1 to 255 visible ASCII characters.'
          schema: { type: string, minLength: 1, maxLength: 257, examples: ['"8e03978e-40d5-43e8-bc93-6894a57f9324"'] }
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: '#/components/schemas/CreateJobRequest' }
            examples:
              builtin:
                summary: Built-in map 6 with 4 UAVs
                value: { map: { name: map6 }, uavs: 4, ga: { population: 200, generations: 100, seed: 7 }, label: field 12 north }
              geo:
                summary: Map 6 placed on Earth, 10 m cells, for the geographic exports
                value: { map: { name: map6 }, uavs: 4, geo: { origin: { lat: 47.3977, lon: 8.5456 }, cell_size_m: 10, rotation_deg: 0, altitude_m: 30, speed_m_s: 5 } }
              inline:
                summary: An inline map, with the first UAV's start
                value: { map: { rows: ["..#..", ".....", "....."] }, uavs: 2, starts: [[0, 0]], planner: paper }
              field:
                summary: A field on the Earth with a pond, 10 m cells, two UAVs launched from one pad
                value: { field: { boundary: { type: Polygon, coordinates: [[[8.540, 47.390], [8.544, 47.390], [8.544, 47.392], [8.540, 47.392], [8.540, 47.390]], [[8.541, 47.3905], [8.5415, 47.3905], [8.5415, 47.391], [8.541, 47.391], [8.541, 47.3905]]] }, cell_size_m: 10, rotation_deg: auto, margin_m: 2 }, launch: [{ lat: 47.3915, lon: 8.543 }], uavs: 2 }
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '202':
          description: Accepted; the job is stored and queued.
          headers:
            Location:
              description: The job's URL.
              schema: { type: string, examples: [/v1/jobs/01a2722a-f5a8-72e1-a620-669d3c31beb9] }
            x-request-id: { $ref: '#/components/headers/RequestId' }
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Job' }
              example: {"id":"01a27238-cbbc-736a-a089-4aea72f26743","status":"queued","created_at":"2026-12-14T01:44:14.524Z","started_at":null,"finished_at":null,"attempts":0,"cancel_requested":false,"label":"yard","progress":null,"request":{"map":{"rows":["...",".#.","..."]},"uavs":2,"planner":"paper","ga":{"population":20,"generations":10,"seed":7},"label":"yard"},"result":null,"error":null}
        '200':
          description: A retry with a known `Idempotency-Key` and the same body; the earlier job, nothing new queued.
          headers:
            Location:
              description: The job's URL.
              schema: { type: string }
            Idempotent-Replayed:
              description: Always `true`.
              schema: { type: string, enum: ['true'] }
            x-request-id: { $ref: '#/components/headers/RequestId' }
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Job' }
        '400': { $ref: '#/components/responses/BadRequest' }
        '413': { $ref: '#/components/responses/TooLarge' }
        '415': { $ref: '#/components/responses/UnsupportedMediaType' }
        '422': { $ref: '#/components/responses/InvalidMission' }
        '429': { $ref: '#/components/responses/QuotaExceeded' }
        '503': { $ref: '#/components/responses/Unavailable' }
        '507': { $ref: '#/components/responses/StorageFull' }
    get:
      tags: [jobs]
      operationId: listJobs
      summary: List jobs, newest first
      parameters:
        - name: status
          in: query
          required: false
          schema: { $ref: '#/components/schemas/JobStatus' }
        - name: limit
          in: query
          required: false
          description: Page size.
          schema: { type: integer, minimum: 1, maximum: 100, default: 20 }
        - name: cursor
          in: query
          required: false
          description: The `next_cursor` of the previous page (opaque).
          schema: { type: string, pattern: '^j[0-9a-f]{32}$' }
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: A page of jobs.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/JobList' }
              example: {"items":[{"id":"01a27238-cbbc-736a-a089-4aea72f26743","status":"succeeded","created_at":"2026-12-14T01:44:14.524Z","started_at":"2026-12-14T01:44:14.527Z","finished_at":"2026-12-14T01:44:14.547Z","attempts":1,"cancel_requested":false,"label":"yard","progress":{"generation":10,"generations":10,"best_fitness":5,"evaluations":390}}],"next_cursor":null}
        '400': { $ref: '#/components/responses/BadRequest' }
  /v1/jobs/{id}:
    get:
      tags: [jobs]
      operationId: getJob
      summary: A job, with its progress and, once finished, its plan
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The job.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Job' }
              example: {"id":"01a27238-cbbc-736a-a089-4aea72f26743","status":"succeeded","created_at":"2026-12-14T01:44:14.524Z","started_at":"2026-12-14T01:44:14.527Z","finished_at":"2026-12-14T01:44:14.547Z","attempts":1,"cancel_requested":false,"label":"yard","progress":{"generation":10,"generations":10,"best_fitness":5,"evaluations":390},"request":{"map":{"rows":["...",".#.","..."]},"uavs":2,"planner":"paper","ga":{"population":20,"generations":10,"seed":7},"label":"yard"},"result":{"planner":"paper","uavs":2,"covered":true,"epochs":5,"lower_bound":3,"bounds":{"count":3,"distance":3,"parity":3},"optimal":false,"coverage":1.0,"gap_percent":66.67,"unvisited":[],"paths":[{"uav":0,"start":[0,0],"cells":[[0,0],[1,0],[2,0],[2,0],[2,0],[2,0]]},{"uav":1,"start":[2,0],"cells":[[2,0],[2,1],[2,2],[1,2],[0,2],[0,1]]}],"stats":{"generations":10,"best_generation":0,"evaluations":390,"elapsed_ms":15,"time_to_best_ms":15,"seed":7,"stop_reason":"generations"}},"error":null}
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
  /v1/jobs/{id}/cancel:
    post:
      tags: [jobs]
      operationId: cancelJob
      summary: Cancel a queued or running job (idempotent)
      description: |
        A queued job becomes `cancelled` at once (200).
        A running job is told to stop (202, `cancel_requested: true`), which every planner
        heeds within about one simulation's or one route's work; it then becomes `cancelled`
        with its best plan so far as `result`.
        Cancelling a cancelled job answers 200 again; a succeeded or failed job answers 409.
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The job is cancelled.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Job' }
        '202':
          description: The running job stops within about one simulation's or one route's work.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Job' }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '409':
          description: The job already succeeded or failed.
          content:
            application/problem+json:
              schema: { $ref: '#/components/schemas/Problem' }
  /v1/jobs/{id}/events:
    get:
      tags: [jobs]
      operationId: jobEvents
      summary: Server-Sent Events of a job's progress and end
      description: |
        `event: progress` (`id:` the generation, `data:` a Progress) each time a generation
        completes (a slow client gets the latest), then one `event: done` (`data:` the Job)
        when the job is finished, and the stream closes.
        A finished job gives `done` at once. Comment lines keep the connection alive.
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The event stream.
          content:
            text/event-stream:
              schema: { type: string }
              example: |
                event: progress
                id: 1
                data: {"generation":1,"generations":20,"best_fitness":41,"evaluations":102}

                event: done
                data: {"id":"01a2722a-f5a8-72e1-a620-669d3c31beb9","status":"succeeded", ...}
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '429': { $ref: '#/components/responses/TooManyStreams' }
  /v1/jobs/{id}/plan.geojson:
    get:
      tags: [exports]
      operationId: exportGeojson
      summary: The plan as GeoJSON (RFC 7946)
      description: |
        A FeatureCollection in WGS 84 (lon, lat): one LineString per UAV (properties uav, epochs, cells), the covered area and the obstacles as polygons.
        Needs the mission's `geo`.
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '200':
          description: The GeoJSON FeatureCollection.
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            application/geo+json:
              schema: { type: object, required: [type, features], properties: { type: { const: FeatureCollection }, features: { type: array } } }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/jobs/{id}/uavs/{uav}/mission.plan:
    get:
      tags: [exports]
      operationId: exportQgcPlan
      summary: One UAV's mission as a QGroundControl .plan file
      description: |
        A flyable mission for the mission's `flight.firmware` (`firmwareType` 3 ArduPilot or 12 PX4, `vehicleType` 2): NAV_TAKEOFF to the UAV's altitude (`altitude_m + uav x altitude_step_m`) at its start cell, DO_CHANGE_SPEED to its own ground speed (`speed_m_s / period`), with a camera DO_MOUNT_CONTROL (gimbal down), with `start_time` on ArduPilot NAV_DELAY until that UTC time, then NAV_WAYPOINT items (frame 3, relative to home) at the route's start, turns, waits and end with hold times where the plan makes the UAV wait (whole seconds on ArduPilot, rounded up so the UAV is never early), DO_SET_CAM_TRIGG_DIST on after the first and off after the last, and the end action (NAV_LAND at the last cell, NAV_RETURN_TO_LAUNCH or NAV_LOITER_UNLIM).
        `geoFence` holds the free area around the UAV's start as an inclusion polygon and the obstacles inside it as exclusion polygons; `plannedHomePosition` is the UAV's start.
        Mission Planner reads it too: ArduPilot files carry no null and whole-number `cruiseSpeed`/`hoverSpeed`.
        The member `gaswarm` names the job, label, UAV, vehicle, altitude, speed, end action, start and the timing notes; with a named vehicle the file is `gaswarm-<id>-uav-<uav>-<name>.plan`.
        Needs the mission's `geo` (or `field`).
      parameters:
        - $ref: '#/components/parameters/JobId'
        - $ref: '#/components/parameters/Uav'
      responses:
        '200':
          description: The QGroundControl plan (JSON).
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            application/json:
              schema: { type: object, required: [fileType, version, groundStation, mission], properties: { fileType: { const: Plan } } }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/jobs/{id}/uavs/{uav}/mission.waypoints:
    get:
      tags: [exports]
      operationId: exportWaypoints
      summary: One UAV's mission as a QGC WPL 110 waypoint file
      description: |
        The text format of Mission Planner and ArduPilot tools: the header `QGC WPL 110`, then one line of 12 tab-separated fields per item (row 0 is home), the same items as the .plan.
        Needs the mission's `geo`.
      parameters:
        - $ref: '#/components/parameters/JobId'
        - $ref: '#/components/parameters/Uav'
      responses:
        '200':
          description: The waypoint file.
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            text/plain:
              schema: { type: string }
              example: "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t47.39765502\t8.54566610\t0.000000\t1\n"
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/jobs/{id}/plan.svg:
    get:
      tags: [exports]
      operationId: exportSvg
      summary: A picture of the plan
      description: |
        The map, its obstacles and each UAV's path in its own colour, with start markers, epoch ticks (one label per cell, listing every epoch a UAV enters it) and a legend; with a georeference, a north arrow and a scale bar.
        A map of more cells (height x width) than the server's `--max-svg-detail-cells` (default 40,000, 200 x 200) is drawn simplified, so that the picture's size follows the plan's runs and turns rather than its cells: the cells as runs along each row, no per-cell titles, epoch ticks, epoch numbers or wait rings, about 50 row and column numbers a side, small cells; the routes, starts, ends and legend stay, and a note (`class="simplified-note"`) says what was left out. The plan JSON and the GeoJSON have every epoch.
        Needs no `geo`.
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '200':
          description: The SVG document (served inline).
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            image/svg+xml:
              schema: { type: string }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/jobs/{id}/plan.kml:
    get:
      tags: [exports]
      operationId: exportKml
      summary: The plan as KML for Google Earth
      description: |
        Per UAV a Placemark with a `gx:Track`: the route's positions at the UAV's altitude (`relativeToGround`), each with the plan's time (`when`: UTC from `flight.start_time`, else counted from 1970-01-01T00:00:00Z and said so in the description), so Google Earth's time slider replays the swarm.
        Needs the mission's `geo` (or `field`).
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '200':
          description: The KML document.
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            application/vnd.google-earth.kml+xml:
              schema: { type: string }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/jobs/{id}/missions.zip:
    get:
      tags: [exports]
      operationId: exportMissionsZip
      summary: Every UAV's mission files in one ZIP
      description: |
        One download for the operator: every UAV's `.plan` and `.waypoints` (named `uav-N.plan`, or `uav-N-NAME.plan` with a named vehicle), `plan.geojson`, `plan.kml` and `manifest.json`: per UAV its vehicle and system id, altitude, ground speed, flight time (take-off, route with holds, landing), route time, hold deviation, expected drift, margin and drift warning, and the firmware, end action, start time and warnings of the whole plan.
        Needs the mission's `geo` (or `field`).
      parameters:
        - $ref: '#/components/parameters/JobId'
      responses:
        '200':
          description: The ZIP archive (deflate).
          headers:
            Content-Disposition: { $ref: '#/components/headers/Attachment' }
          content:
            application/zip:
              schema: { type: string, contentMediaType: application/zip }
        '400': { $ref: '#/components/responses/BadRequest' }
        '404': { $ref: '#/components/responses/NotFound' }
        '401': { $ref: '#/components/responses/Unauthorized' }
        '409': { $ref: '#/components/responses/ExportConflict' }
  /v1/fields/preview:
    post:
      tags: [fields]
      operationId: previewField
      summary: Lay the grid over a field without planning
      description: |
        Rasterises a field (see `Field` for the rule) and answers the grid rows, the georeference, the start cells, the rotation (given or chosen by `auto`), the cell counts and the cells dropped because no launch point reaches them.
        The service's limits (`--max-map-side`, `--max-free-cells`) apply, and a grid over them is refused with 422 naming the cell count and a cell size that would fit.
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: '#/components/schemas/FieldPreviewRequest' }
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The field on its grid.
          headers:
            x-request-id: { $ref: '#/components/headers/RequestId' }
          content:
            application/json:
              schema: { $ref: '#/components/schemas/FieldPreview' }
        '400': { $ref: '#/components/responses/BadRequest' }
        '413': { $ref: '#/components/responses/TooLarge' }
        '415': { $ref: '#/components/responses/UnsupportedMediaType' }
        '422': { $ref: '#/components/responses/InvalidMission' }
  /v1/maps:
    get:
      tags: [maps]
      operationId: listMaps
      summary: The built-in maps
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The built-in maps.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/MapList' }
  /v1/maps/{name}:
    get:
      tags: [maps]
      operationId: getMap
      summary: A built-in map with its rows
      parameters:
        - name: name
          in: path
          required: true
          schema: { type: string, examples: [map6] }
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The map.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Map' }
        '404': { $ref: '#/components/responses/NotFound' }
  /healthz:
    get:
      tags: [operations]
      operationId: healthz
      summary: 'Liveness: the process answers'
      security: []
      responses:
        '200':
          description: Alive.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Health' }
  /readyz:
    get:
      tags: [operations]
      operationId: readyz
      summary: 'Readiness: the store answers and takes writes, the pool is up, not shutting down'
      security: []
      responses:
        '200':
          description: Ready.
          content:
            application/json:
              schema: { $ref: '#/components/schemas/Ready' }
        '503': { $ref: '#/components/responses/Unavailable' }
  /metrics:
    get:
      tags: [operations]
      operationId: metrics
      summary: Prometheus metrics
      description: |
        `gaswarm_jobs{status}`, `gaswarm_queue_depth`, `gaswarm_queue_capacity`, `gaswarm_workers`, `gaswarm_parallel_jobs`,
        `gaswarm_workers_busy`, `gaswarm_evaluations_total`, `gaswarm_evaluations_per_second`,
        `gaswarm_jobs_finished_total{status}`, `gaswarm_http_requests_total{method,route,status}`,
        `gaswarm_http_request_duration_seconds{method,route}` (histogram).
      responses:
        '401': { $ref: '#/components/responses/Unauthorized' }
        '200':
          description: The Prometheus text format.
          content:
            text/plain:
              schema: { type: string }
  /:
    get:
      tags: [web]
      operationId: webPage
      summary: The built-in mission page
      description: |
        A small page for the dashboard operator, compiled into the binary (works offline): pick or paste a map, set UAVs and planner, submit, watch progress live, see the plan drawn, cancel, download the exports.
        It uses only this API, and asks for a bearer token when a call answers 401.
      responses:
        '200':
          description: The page.
          content:
            text/html:
              schema: { type: string }
  /app.js:
    get:
      tags: [web]
      operationId: webScript
      summary: The mission page's script
      responses:
        '200':
          description: The script.
          content:
            text/javascript:
              schema: { type: string }
  /style.css:
    get:
      tags: [web]
      operationId: webStyle
      summary: The mission page's style sheet
      responses:
        '200':
          description: The style sheet.
          content:
            text/css:
              schema: { type: string }
webhooks:
  jobEnded:
    post:
      summary: A job submitted with a callback_url ended
      description: |
        Sent to the mission's `callback_url` once the job ends, by whichever replica is up, at least once.
        Headers, per the Standard Webhooks convention: `webhook-id` (the job's id, the same on every attempt), `webhook-timestamp` (Unix seconds of the attempt) and `webhook-signature`, `v1,` and the base64 HMAC-SHA256 of `{webhook-id}.{webhook-timestamp}.{body}` under the secret (the bytes after `whsec_`, base64-decoded, or the secret's text as given).
        Any 2xx answer delivers it; anything else (redirects are not followed), a timeout (`--webhook-timeout`) or a refused address is tried again after 1 s, 2 s, 4 s, ... (at most 10 min, with jitter) up to `--webhook-max-attempts`.
        At most 64 KiB of the answer are read.
      requestBody:
        required: true
        content:
          application/json:
            schema: { $ref: '#/components/schemas/WebhookEvent' }
      responses:
        '2XX': { description: Delivered. }
components:
  headers:
    RequestId:
      description: The request id (the client's `x-request-id`, or one made by the server); it is in every log line of the request.
      schema: { type: string }
    Attachment:
      description: 'The file name to save the export under, e.g. `attachment; filename="gaswarm-<job id>-uav-0.plan"` (`inline` for the SVG).'
      schema: { type: string }
  parameters:
    Uav:
      name: uav
      in: path
      required: true
      description: A UAV of the plan, counted from 0 as in the plan JSON.
      schema: { type: integer, minimum: 0, examples: [0] }
    JobId:
      name: id
      in: path
      required: true
      description: A job id (UUID v7).
      schema: { type: string, format: uuid, examples: [01a2722a-f5a8-72e1-a620-669d3c31beb9] }
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: Only when the server has tokens (`--api-token`, `--api-token-file`, `GASWARM_API_TOKENS`); every `/v1` route then needs one, and `/metrics` unless `--metrics-public`. Each token is a client, and a client lists, reads, exports, follows and cancels its own jobs only (another client's job answers 404); a token marked `admin` in the token file sees every client's.
  responses:
    Unauthorized:
      description: "Tokens are configured and the request has no valid `Authorization: Bearer` token."
      headers:
        WWW-Authenticate:
          schema: { type: string, examples: ['Bearer realm="gaswarm"'] }
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:unauthorized', title: Unauthorized, status: 401, detail: 'this route needs an Authorization: Bearer <token> header' }
    StorageFull:
      description: 'The job store is at `--max-store-bytes`, or its disk has less than `--min-free-disk` free; nothing was stored. Retry after `Retry-After` seconds (retention frees room).'
      headers:
        Retry-After:
          schema: { type: integer, minimum: 0 }
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:storage-full', title: Insufficient storage, status: 507, detail: 'the job store holds 4096 MiB, its cap is 4096 MiB (--max-store-bytes); new jobs are refused until retention deletes finished ones' }
    QuotaExceeded:
      description: 'This client has sent `--max-submissions-per-minute` missions in the last minute, or has its share of the queue (`--max-queued-per-client` jobs waiting) or of the event streams (`--max-event-streams-per-client`); nothing was stored. Retry after `Retry-After` seconds.'
      headers:
        Retry-After:
          schema: { type: integer, minimum: 0 }
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:quota-exceeded', title: Client quota exceeded, status: 429, detail: 'this client has 32 jobs waiting, the most one client may queue (--max-queued-per-client); wait for some to start' }
    TooManyStreams:
      description: '`--max-event-streams` streams are open, or this client holds `--max-event-streams-per-client` (then the type is `quota-exceeded`); retry after `Retry-After` seconds.'
      headers:
        Retry-After:
          schema: { type: integer, minimum: 0 }
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:too-many-streams', title: Too many event streams, status: 429, detail: '256 event streams are open, the most this server keeps (--max-event-streams)' }
    BadRequest:
      description: Malformed JSON, a bad path parameter or a bad query parameter.
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:invalid-request', title: Invalid request, status: 400, detail: 'limit: "0" is not a whole number from 1 to 100', field: limit }
    TooLarge:
      description: The body is larger than `--max-body-bytes`.
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
    UnsupportedMediaType:
      description: The body is not sent as `application/json`.
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
    InvalidMission:
      description: JSON of the wrong shape, or a mission that cannot be planned (the problem names the field, row and column).
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:invalid-mission', title: Invalid mission, status: 422, detail: "map.rows[0], column 3: unknown character 'x' (use '.' for free and '#' for obstacle)", field: 'map.rows[0]', pointer: /map/rows/0 }
    NotFound:
      description: No such job or map.
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:not-found', title: Not found, status: 404, detail: 'no job 01a2722a-f5a8-72e1-a620-669d3c31beb9' }
    ExportConflict:
      description: |
        The job has no plan yet (`urn:gaswarm:problem:no-plan`: queued, running or failed), or the export is geographic and the mission has no `geo` (`urn:gaswarm:problem:geo-missing`, with `field` geo).
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:geo-missing', title: Georeference needed, status: 409, detail: 'geo is needed for this export: the mission has no "geo" (origin, cell_size_m, ...) to place the grid on Earth', field: geo, pointer: /geo }
    Unavailable:
      description: The queue is full, the store is unavailable, or the server is shutting down; retry after `Retry-After` seconds.
      headers:
        Retry-After:
          schema: { type: integer, minimum: 0 }
      content:
        application/problem+json:
          schema: { $ref: '#/components/schemas/Problem' }
          example: { type: 'urn:gaswarm:problem:queue-full', title: Queue full, status: 503, detail: 'the job queue is full (64 jobs wait)' }
  schemas:
    Cell:
      description: A cell as [row, col], row 0 being the map's first row.
      type: array
      items: { type: integer, minimum: 0 }
      minItems: 2
      maxItems: 2
      examples: [[0, 0]]
    CreateJobRequest:
      description: |
        A mission: `map` (with optional `geo`), or `field` with `launch` points.
        An accepted mission with a field is stored with what the field became: `map.rows`, `geo` (with `projection_centre`), `starts` (every UAV's cell) and `derived`; sent back like that it is accepted again only if they still agree with the field.
      type: object
      additionalProperties: false
      required: [uavs]
      anyOf:
        - required: [map]
        - required: [field]
      properties:
        map: { $ref: '#/components/schemas/MapSpec' }
        field: { $ref: '#/components/schemas/Field' }
        launch:
          description: 'Launch points of the first UAVs (with a field), one per UAV or fewer; each snaps to the nearest free cell and the other UAVs start on the free cells nearest the last one. A point outside the field, or in a no-go zone, answers 422 naming it (`launch[1]`) and how far it is.'
          type: array
          items: { $ref: '#/components/schemas/LatLon' }
        derived: { $ref: '#/components/schemas/FieldReport' }
        uavs: { type: integer, minimum: 1, maximum: 256, description: Number of UAVs. }
        starts:
          description: Starts of the first UAVs, in UAV order; the others take the default starts (corners, then edge midpoints, ...).
          type: array
          items: { $ref: '#/components/schemas/Cell' }
        planner:
          description: 'revisit (the default) covers any connected map, flying over cells again where needed; paper is the paper''s GA (no UAV re-enters a cell it visited); greedy is the instant constructive baseline.'
          type: string
          enum: [revisit, paper, greedy]
          default: revisit
        ga: { $ref: '#/components/schemas/GaParams' }
        revisit: { $ref: '#/components/schemas/RevisitParams' }
        return_to_start: { type: boolean, default: false, description: 'Every UAV flies back to its start; the makespan includes the flight back (revisit and greedy planners).' }
        speeds:
          description: 'Speed of each of the first UAVs, 1/p for a whole p from 1 to 16 (it moves every p-th epoch); the others fly at 1 (revisit and greedy planners).'
          type: array
          items: { type: number, exclusiveMinimum: 0, maximum: 1 }
          examples: [[1, 0.5]]
        separation_epochs:
          description: 'The separation k in epochs: no UAV enters a cell that another UAV was in within the last k epochs, so that timing drift in real flight up to k epochs cannot bring two UAVs on one altitude within a cell of each other. 0 (the default) is the paper''s rule: never two UAVs in one cell, no swaps. Revisit and greedy planners; the paper planner answers 422 naming this field.'
          type: integer
          minimum: 0
          maximum: 16
          default: 0
        sortie_epochs:
          description: 'Battery limits: the most epochs one sortie may last, take-off to landing, for every UAV (a number) or per UAV (a list, one per UAV). Each UAV flies as many sorties from its start as it needs, each starting and ending on its start, and the makespan is the last landing. A UAV that cannot reach some cell of its region and come back within one sortie answers 422 naming this field and the cell. Revisit and greedy planners; the paper planner answers 422 naming this field.'
          oneOf:
            - { type: integer, minimum: 2, maximum: 1000000 }
            - { type: array, minItems: 1, items: { type: integer, minimum: 2, maximum: 1000000 } }
          examples: [120, [120, 90]]
        swap_epochs:
          description: 'Battery limits: the fewest epochs a UAV stays on its start between two sorties to change its battery (default 0). Needs `sortie_epochs` or `endurance_s`.'
          type: integer
          minimum: 0
          maximum: 1000000
        endurance_s:
          description: '`sortie_epochs` in seconds, for a georeferenced mission (`geo` or `field`): an epoch is the time to fly one cell at the mission''s speed; rounded down to whole epochs. Without a georeference, or given with a `sortie_epochs` that differs, 422 naming this field.'
          type: number
          exclusiveMinimum: 0
          maximum: 604800
          examples: [1200]
        swap_s:
          description: '`swap_epochs` in seconds, for a georeferenced mission; rounded up to whole epochs. Without a georeference, or given with a `swap_epochs` that differs, 422 naming this field.'
          type: number
          minimum: 0
          maximum: 604800
          examples: [120]
        time_limit_s:
          description: 'The search ends after this many seconds with the best plan found: the job succeeds with stop reason `time_limit`. At most the server''s `--max-time-limit` (1 h by default), else 422 naming `time_limit_s`. The job''s wall-time limit (`--job-timeout`) still applies. A run a shutdown interrupted gets the whole limit again when it restarts.'
          type: number
          exclusiveMinimum: 0
          maximum: 31536000
          examples: [30]
        target_gap_pct:
          description: 'The search ends as soon as the plan covers the map within this many percent of the lower bound (stop reason `target_gap`; `lower_bound` when it reaches the bound itself). 0, the default, stops only at the bound.'
          type: number
          minimum: 0
          maximum: 1000
          examples: [5]
        label: { type: string, maxLength: 200, description: 'Free text echoed back, and written into the mission files.' }
        callback_url:
          description: |
            Where the job is POSTed when it ends (succeeded, failed, cancelled or timed out): the `jobEnded` webhook, signed per the Standard Webhooks convention with the server's `--webhook-secret`, retried with backoff until a 2xx answer (the outcome is the job's `webhook`).
            The host must be one the server allows (`--webhook-allow-host`); `http` is taken only for a host the operator names exactly, and a host allowed by a pattern must not resolve to a loopback, private, link-local, CGNAT, multicast or otherwise non-public address.
            Refused with 422 naming `callback_url` when the server has no `--webhook-secret`, allows no such host, or the URL has credentials, another scheme or more than 2048 bytes.
          type: string
          format: uri
          maxLength: 2048
          examples: ['https://hooks.example.com/gaswarm']
        geo: { $ref: '#/components/schemas/Geo' }
        flight: { $ref: '#/components/schemas/Flight' }
    Flight:
      description: |
        How the plan is flown, for a mission with `map` + `geo` or with a `field` alike; every member is optional.
        `altitude_m` and `speed_m_s` may also be given in their older places, `geo` or `field`; a setting given in two places with two values answers 422 at `flight.altitude_m` (or `flight.speed_m_s`).
        A bad value answers 422 naming the member, e.g. `flight.vehicles[0].sysid` with pointer `/flight/vehicles/0/sysid`.
      type: object
      additionalProperties: false
      properties:
        altitude_m: { type: number, exclusiveMinimum: 0, maximum: 500, default: 30, description: UAV 0's altitude above home in metres. }
        altitude_step_m: { type: number, minimum: 0, description: 'UAV i flies at altitude_m + i x altitude_step_m, so each UAV has its own layer; 0 flies every UAV at altitude_m. Default 3 (0 for one UAV; for a swarm that 3 m would lift above 500 m, the largest step that fits). The top layer must stay at most 500 m up.' }
        speed_m_s: { type: number, exclusiveMinimum: 0, maximum: 50, default: 5, description: 'Ground speed of a UAV of speed 1 in metres per second; a UAV of speed 1/p flies at speed_m_s / p. An epoch lasts cell_size_m / speed_m_s seconds.' }
        end_action: { type: string, enum: [land, rtl, loiter], default: land, description: 'After the last cell: land there (at the start with return_to_start; the plan keeps that cell to the UAV, so the descent crosses nobody and stays in the geofence), return to launch (a straight line at the autopilot''s return altitude, which may cross no-go zones and other UAVs), or hover until the operator acts.' }
        firmware: { type: string, enum: [ardupilot, px4], default: ardupilot, description: 'ardupilot: firmwareType 3, whole-second holds (rounded up, never early; the deviation is reported), NAV_DELAY to a UTC time, yaw 0 (unused by ArduCopter); px4: firmwareType 12, fractional holds, yaw NaN (null in .plan), no clock-time delay (timing relative to each take-off).' }
        start_time: { type: string, format: date-time, description: 'Common start, UTC in RFC 3339 ending in Z (e.g. 2026-12-15T07:30:00Z): ArduPilot missions wait for that time of day after take-off (NAV_DELAY), so the epochs line up.' }
        camera:
          type: object
          additionalProperties: false
          properties:
            trigger_distance_m: { type: number, exclusiveMinimum: 0, maximum: 1000, description: 'DO_SET_CAM_TRIGG_DIST on at the first cell and off after the last, with the gimbal pointing down (DO_MOUNT_CONTROL).' }
        vehicles:
          description: The vehicles that fly the UAVs; their names go into the files' names.
          type: array
          items:
            type: object
            additionalProperties: false
            required: [uav, sysid]
            properties:
              uav: { type: integer, minimum: 0, description: 'The UAV of the plan, from 0; each at most once.' }
              sysid: { type: integer, minimum: 1, maximum: 255, description: 'MAVLink system id; each at most once.' }
              name: { type: string, pattern: '^[A-Za-z0-9_-]{1,32}$' }
    Geo:
      description: |
        Where the grid lies on Earth and how it is flown; the geographic exports (GeoJSON, QGroundControl plan, WPL) need it.
        The origin is the outer north-west corner of cell [0, 0]; rows run south and columns east, then the grid turns clockwise by `rotation_deg` about the origin.
        A bad value answers 422 naming the field, e.g. `geo.origin.lat` with pointer `/geo/origin/lat`.
      type: object
      additionalProperties: false
      required: [origin, cell_size_m]
      properties:
        origin:
          type: object
          additionalProperties: false
          required: [lat, lon]
          properties:
            lat: { type: number, minimum: -85, maximum: 85, description: 'WGS 84 latitude in degrees (within 5 degrees of a pole the tangent-plane conversion breaks down).' }
            lon: { type: number, minimum: -180, maximum: 180, description: WGS 84 longitude in degrees. }
        cell_size_m: { type: number, minimum: 0.1, maximum: 1000, description: The side of a cell in metres. }
        rotation_deg: { type: number, default: 0, description: 'Azimuth of the grid''s up (decreasing rows), clockwise from true north, in degrees.' }
        altitude_m: { type: number, exclusiveMinimum: 0, maximum: 500, default: 30, description: 'Flight altitude above home in metres (the older place of flight.altitude_m).' }
        speed_m_s: { type: number, exclusiveMinimum: 0, maximum: 50, default: 5, description: 'Ground speed in metres per second; an epoch lasts cell_size_m / speed_m_s seconds (the older place of flight.speed_m_s).' }
        projection_centre:
          description: 'With it, the grid''s metres are the plane of an azimuthal equidistant projection about this point on the WGS 84 ellipsoid (geodesics, under 1 mm per km within 20 km of it) instead of the tangent plane at the origin; a grid derived from a field has one. Without it, a grid whose far corner the tangent plane would put more than a tenth of a cell off is refused (422, geo); with it, every corner must lie within 100 km of this point. No corner may lie past 85 degrees of latitude.'
          $ref: '#/components/schemas/LatLon'
    LatLon:
      type: object
      additionalProperties: false
      required: [lat, lon]
      properties:
        lat: { type: number, minimum: -90, maximum: 90, description: WGS 84 latitude in degrees. }
        lon: { type: number, minimum: -180, maximum: 180, description: WGS 84 longitude in degrees. }
    Field:
      description: |
        A survey area on the Earth, planned on a grid laid over it.
        Rasterising rule: a cell is free when its centre lies inside the field, outside every no-go zone (holes of the boundary are no-go zones too) and at least `margin_m` from every edge of the field and of the no-go zones.
        With `rule: cell_clear`, a cell that any no-go edge crosses is blocked too, so no part of a free cell lies in a no-go zone.
        Edges are straight in longitude and latitude (RFC 7946). Free cells that no launch point reaches are dropped and reported (`derived.dropped`).
        The grid's metres come from an azimuthal equidistant projection about the field's centre on the WGS 84 ellipsoid (distances within 2.3 cm over a 28 km square).
        Faults answer 422 naming the part: `field.boundary` (unclosed or self-intersecting rings, positions out of range or in the wrong order, with the polygon, ring and position), `field.no_go[i]`, `field.kml` (not KML, no Polygon), `field.cell_size_m` (a field smaller than one cell, or a grid over the limits, with the cell count and a cell size that would fit), `field` (no free cell left, more than 10000 positions, wider than 100 km).
      type: object
      additionalProperties: false
      required: [cell_size_m]
      properties:
        boundary:
          description: 'A GeoJSON Polygon or MultiPolygon: a bare geometry, a Feature, or a FeatureCollection of them; positions are [longitude, latitude]; interior rings are no-go zones. Give this or `kml`.'
          type: object
        kml: { type: string, description: 'The field as a KML document (Polygon or MultiGeometry, in Placemarks, Folders or a Document; innerBoundaryIs rings are no-go zones), in place of `boundary`.' }
        no_go:
          description: More GeoJSON polygons (each a geometry, Feature or FeatureCollection) to keep out of.
          type: array
          items: { type: object }
        margin_m: { type: number, minimum: 0, maximum: 1000, default: 0, description: Keep-out distance from every edge of the field and of the no-go zones, in metres. }
        cell_size_m: { type: number, minimum: 0.1, maximum: 1000, description: 'The side of a cell (the sensor footprint), in metres.' }
        rotation_deg:
          description: 'The azimuth of the grid''s up, clockwise from north, in degrees; or auto, the angle of the field''s minimum-area bounding rectangle (the chosen angle is reported in derived.rotation_deg). Default 0.'
          oneOf:
            - { type: number }
            - { type: string, enum: [auto] }
        rule: { type: string, enum: [centre, cell_clear], default: centre, description: 'centre: a free cell''s centre is inside the field and outside the no-go zones; cell_clear: also no part of a free cell lies in a no-go zone.' }
        altitude_m: { type: number, exclusiveMinimum: 0, maximum: 500, default: 30, description: 'Flight altitude above home in metres (the older place of flight.altitude_m).' }
        speed_m_s: { type: number, exclusiveMinimum: 0, maximum: 50, default: 5, description: 'Ground speed in metres per second (the older place of flight.speed_m_s).' }
    FieldReport:
      description: What a field became on its grid (written by the server; not to be sent).
      readOnly: true
      type: object
      additionalProperties: false
      required: [rotation_deg, height, width, free_cells, dropped]
      properties:
        rotation_deg: { type: number, minimum: 0, exclusiveMaximum: 360, description: 'The grid''s rotation, given or chosen.' }
        height: { type: integer, minimum: 1 }
        width: { type: integer, minimum: 1 }
        free_cells: { type: integer, minimum: 0 }
        dropped:
          description: Free cells that no launch point reaches, dropped from the grid; the count, and the first 20 cells with their centres.
          type: object
          additionalProperties: false
          required: [count, cells, positions]
          properties:
            count: { type: integer, minimum: 0 }
            cells: { type: array, items: { $ref: '#/components/schemas/Cell' } }
            positions: { type: array, items: { $ref: '#/components/schemas/LatLon' } }
    FieldPreviewRequest:
      type: object
      additionalProperties: false
      required: [field]
      properties:
        field: { $ref: '#/components/schemas/Field' }
        launch: { type: array, items: { $ref: '#/components/schemas/LatLon' }, description: 'Launch points; without them the grid is laid over the whole field, with no starts and nothing dropped.' }
        uavs: { type: integer, minimum: 1, maximum: 256, description: 'UAVs that need a start (default: one per launch point).' }
    FieldPreview:
      type: object
      additionalProperties: false
      required: [rows, geo, starts, rotation_deg, height, width, free_cells, dropped]
      properties:
        rows: { type: array, items: { type: string, pattern: '^[.#]*$' } }
        geo: { $ref: '#/components/schemas/Geo' }
        starts: { type: array, items: { $ref: '#/components/schemas/Cell' } }
        rotation_deg: { type: number }
        height: { type: integer, minimum: 1 }
        width: { type: integer, minimum: 1 }
        free_cells: { type: integer, minimum: 0 }
        dropped: { $ref: '#/components/schemas/FieldReport/properties/dropped' }
    MapSpec:
      description: Exactly one of `rows` (inline; `.` free, `#` obstacle) and `name` (a built-in map).
      type: object
      additionalProperties: false
      oneOf:
        - required: [rows]
        - required: [name]
      properties:
        rows:
          type: array
          items: { type: string, pattern: '^[.#]*$' }
          examples: [["..#..", "....."]]
        name: { type: string, examples: [map6] }
    GaParams:
      description: GA parameters; each missing one takes its default.
      type: object
      additionalProperties: false
      properties:
        population: { type: integer, minimum: 2, maximum: 100000, default: 1000, description: 'population x uavs x free cells may be at most 268435456 (the genomes of one generation, in bytes).' }
        generations: { type: integer, minimum: 0, maximum: 1000000, default: 500 }
        crossover_rate: { type: number, minimum: 0, maximum: 1, default: 0.9 }
        mutation_rate: { type: number, minimum: 0, maximum: 1, default: 0.02 }
        tournament_size: { type: integer, minimum: 1, default: 3, description: At most the population. }
        elites: { type: integer, minimum: 0, default: 2, description: Below the population. }
        seed: { type: integer, minimum: 0, default: 1, description: Seed of every random choice; the same request and seed give the same plan. }
        max_epochs: { type: integer, minimum: 1, maximum: 10000000, description: 'Simulation epoch limit (default: 2 x the count bound).' }
        local_search: { type: boolean, default: true }
        repair: { type: boolean, default: true, description: Lamarckian repair of genes that would trap a UAV on its own trail. }
        stagnation: { type: integer, minimum: 0, default: 50, description: 'Generations without a better best before a restart (0: never).' }
    RevisitParams:
      description: Parameters of the revisit planner; each missing one takes its default.
      type: object
      additionalProperties: false
      properties:
        restarts: { type: integer, minimum: 1, maximum: 1024, default: 24, description: "Starting partitions of the territory search (a server takes at most --max-revisit-restarts, default 256). On maps of up to 128 free cells without speeds, return or sorties, a plan still above the lower bound after them gets up to three times as many." }
        budget: { type: integer, minimum: 0, maximum: 10000000, default: 4000, description: "Route evaluations per restart's local search, for up to 8 UAVs; with k > 8 UAVs the searches over paths and (on fields of up to 4,096 free cells) over closed tours may spend (k / 8)^2 times as many, building routes of at most 1000 x budget cells in all (a server takes at most --max-revisit-budget, default 100000)." }
        population: { type: integer, minimum: 2, maximum: 100000, default: 300, description: Population of the decoder GA run on maps of up to 400 free cells. }
        generations: { type: integer, minimum: 0, maximum: 1000000, default: 200, description: Generations of that decoder GA. }
    JobStatus:
      type: string
      enum: [queued, running, succeeded, failed, cancelled]
    Progress:
      type: object
      additionalProperties: false
      required: [generation, generations, best_fitness, evaluations]
      properties:
        generation: { type: integer, minimum: 0, description: Generations completed; 0 is the initial population. }
        generations: { type: integer, minimum: 0, description: The generation limit. }
        best_fitness: { type: integer, minimum: 0 }
        evaluations: { type: integer, minimum: 0, description: Simulations run so far. }
    Timestamp:
      type: string
      format: date-time
      examples: ['2026-12-14T01:29:07.752Z']
    Job:
      type: object
      additionalProperties: false
      required: [id, status, created_at, started_at, finished_at, attempts, cancel_requested, progress, request, result, error]
      properties:
        id: { type: string, format: uuid }
        status: { $ref: '#/components/schemas/JobStatus' }
        created_at: { $ref: '#/components/schemas/Timestamp' }
        started_at: { oneOf: [{ $ref: '#/components/schemas/Timestamp' }, { type: 'null' }] }
        finished_at: { oneOf: [{ $ref: '#/components/schemas/Timestamp' }, { type: 'null' }] }
        attempts: { type: integer, minimum: 0, description: Times a worker started the job. }
        cancel_requested: { type: boolean }
        label: { type: string }
        progress: { oneOf: [{ $ref: '#/components/schemas/Progress' }, { type: 'null' }] }
        request: { $ref: '#/components/schemas/CreateJobRequest' }
        result:
          description: The plan; for a cancelled job the best plan so far (null if it never ran).
          oneOf: [{ $ref: '#/components/schemas/Plan' }, { type: 'null' }]
        error:
          description: Why a failed job failed.
          oneOf: [{ $ref: '#/components/schemas/Problem' }, { type: 'null' }]
        webhook: { $ref: '#/components/schemas/Webhook' }
    Webhook:
      description: |
        The delivery of the job's webhook (a job submitted with a `callback_url`): `waiting` while the job has not ended; `pending` once it ended, while attempts go on (`next_attempt_at`); `delivered` once the receiver answered 2xx; `failed` once `--webhook-max-attempts` attempts failed or the delivery grew older than `--webhook-max-age`.
        Delivered at least once: a receiver tells repeats apart by the `webhook-id` header (the job's id).
      type: object
      additionalProperties: false
      required: [url, status, attempts]
      properties:
        url: { type: string }
        status: { type: string, enum: [waiting, pending, delivered, failed] }
        attempts: { type: integer, minimum: 0, description: Attempts made so far. }
        last_status_code: { type: integer, minimum: 100, maximum: 599, description: The HTTP status of the last answer. }
        last_error: { type: string, description: 'Why the last attempt failed, when no answer came (a refused address, a timeout, a TLS failure) or it was a redirect (not followed).' }
        next_attempt_at: { $ref: '#/components/schemas/Timestamp' }
        delivered_at: { $ref: '#/components/schemas/Timestamp' }
    WebhookEvent:
      description: The body of the `jobEnded` webhook, a Standard Webhooks event envelope; the same bytes on every attempt.
      type: object
      additionalProperties: false
      required: [type, timestamp, data]
      properties:
        type: { type: string, enum: [job.succeeded, job.failed, job.cancelled] }
        timestamp: { $ref: '#/components/schemas/Timestamp' }
        data:
          description: The job, as `GET /v1/jobs/{id}` gives it, without its `webhook`.
          $ref: '#/components/schemas/Job'
    JobSummary:
      type: object
      additionalProperties: false
      required: [id, status, created_at, started_at, finished_at, attempts, cancel_requested, progress]
      properties:
        id: { type: string, format: uuid }
        status: { $ref: '#/components/schemas/JobStatus' }
        created_at: { $ref: '#/components/schemas/Timestamp' }
        started_at: { oneOf: [{ $ref: '#/components/schemas/Timestamp' }, { type: 'null' }] }
        finished_at: { oneOf: [{ $ref: '#/components/schemas/Timestamp' }, { type: 'null' }] }
        attempts: { type: integer, minimum: 0 }
        cancel_requested: { type: boolean }
        label: { type: string }
        progress: { oneOf: [{ $ref: '#/components/schemas/Progress' }, { type: 'null' }] }
    JobList:
      type: object
      additionalProperties: false
      required: [items, next_cursor]
      properties:
        items:
          type: array
          items: { $ref: '#/components/schemas/JobSummary' }
        next_cursor:
          description: Pass as `cursor` for the next page; null on the last page.
          oneOf: [{ type: string }, { type: 'null' }]
    Plan:
      description: The plan JSON, the same as `gaswarm plan` prints.
      type: object
      additionalProperties: false
      required: [planner, uavs, covered, epochs, lower_bound, bounds, optimal, coverage, gap_percent, unvisited, paths, stats]
      properties:
        planner: { type: string }
        uavs: { type: integer, minimum: 1 }
        covered: { type: boolean, description: Every free cell is visited. }
        epochs: { type: integer, minimum: 0, description: The makespan; every path has epochs + 1 cells. }
        lower_bound: { type: integer, minimum: 0 }
        bounds:
          type: object
          additionalProperties: false
          required: [count, distance, parity]
          properties:
            count: { type: integer, minimum: 0 }
            distance: { type: integer, minimum: 0 }
            parity: { type: integer, minimum: 0 }
            reach:
              type: integer
              minimum: 0
              description: >-
                The smallest makespan at which the free cells can be shared out among the
                UAVs, each taking only cells it reaches in time and no more than it can
                visit. Absent from plans stored before this bound existed.
            release:
              type: integer
              minimum: 0
              description: >-
                The first epoch by which every free cell can have been visited when no cell
                is visited before the nearest UAV can get there and each UAV adds at most
                one new cell per move: at least the count and distance bounds, and above
                them where UAVs start crowded together. Absent from plans stored before
                this bound existed.
            timed:
              type: integer
              minimum: 0
              description: >-
                The smallest makespan at which every free cell can be given its own move of
                a UAV that reaches it by then (with return to start, that can also fly back
                in time) and lands on its colour of the checkerboard: at least the other
                bounds, and above them where UAVs must first fly over other UAVs' cells.
                Computed on missions of up to 2^18 (free cell, UAV) pairs, the largest of
                the others above. Absent from plans stored before this bound existed.
            sortie:
              type: integer
              minimum: 0
              description: >-
                With battery limits, the first epoch by which the UAVs can have visited
                every cell when a sortie of L epochs visits at most L - 2r + 1 new cells r
                or more moves from its start, the cells nearer than r at most once in all,
                and sorties last at most the endurance with the swap between them; on
                missions of up to 2^18 (free cell, UAV) pairs, each cell also goes to a UAV
                whose start is at most half the endurance away from it in moves, under
                those limits for each UAV (a maximum flow), so cells that few UAVs reach
                count; 0 without battery limits.
        optimal: { type: boolean }
        coverage: { type: number, minimum: 0, maximum: 1 }
        gap_percent: { oneOf: [{ type: number }, { type: 'null' }] }
        unvisited:
          type: array
          items: { $ref: '#/components/schemas/Cell' }
        paths:
          type: array
          items: { $ref: '#/components/schemas/UavPath' }
        return_to_start: { type: boolean, description: Every UAV ends back at its start. }
        periods:
          description: Each UAV's period; it moves only in epochs divisible by it (speed 1/period).
          type: array
          items: { type: integer, minimum: 1 }
        separation_epochs:
          description: The plan's separation k in epochs; no UAV is in a cell another UAV was in within the last k epochs.
          type: integer
          minimum: 0
        sortie_epochs:
          description: With battery limits, the most epochs one sortie may last, one for every UAV or one per UAV; absent without.
          type: array
          items: { type: integer, minimum: 2 }
        swap_epochs:
          description: With battery limits, the fewest epochs on the ground between two sorties; absent without.
          type: integer
          minimum: 0
        stats:
          type: object
          additionalProperties: false
          required: [generations, best_generation, evaluations, elapsed_ms, time_to_best_ms, seed, stop_reason]
          properties:
            generations: { type: integer, minimum: 0 }
            best_generation: { type: integer, minimum: 0 }
            evaluations: { type: integer, minimum: 0 }
            elapsed_ms: { type: integer, minimum: 0 }
            time_to_best_ms:
              description: Milliseconds from the start of the run to the first report of its best plan, measured by the worker.
              type: integer
              minimum: 0
            seed: { type: integer, minimum: 0 }
            stop_reason:
              description: 'lower_bound: the plan is optimal; target_gap: it came within `target_gap_pct` of the lower bound; generations: the search ran its course; time_limit: `time_limit_s` ran out (the best plan found by then); cancelled: the run was cancelled or timed out (the best plan so far).'
              type: string
              enum: [lower_bound, target_gap, generations, time_limit, cancelled]
        note: { type: string }
        drift:
          description: 'For a georeferenced mission: each UAV''s expected drift from the plan in real flight (stops at waypoints, hold rounding, the spread of the starts) and the time margin its altitude layer and the separation give, with a warning where the drift can exceed the margin. The same report as in the exports.'
          type: object
          additionalProperties: false
          required: [separation_epochs, guaranteed_margin_s, epoch_s, start_spread_s, uavs, warnings]
          properties:
            separation_epochs: { type: integer, minimum: 0 }
            guaranteed_margin_s: { type: number, minimum: 0, description: The margin the separation guarantees to UAVs on one altitude layer. }
            epoch_s: { type: number, exclusiveMinimum: 0 }
            start_spread_s: { type: number, minimum: 0, description: The spread of the starts assumed (a common clock start or by hand). }
            uavs:
              type: array
              items:
                type: object
                additionalProperties: false
                required: [uav, altitude_m, expected_drift_s, margin_s, closest_uav, warning]
                properties:
                  uav: { type: integer, minimum: 0 }
                  altitude_m: { type: number }
                  expected_drift_s: { type: number, minimum: 0, description: How late the UAV can be at the end of its route. }
                  margin_s: { oneOf: [{ type: number }, { type: 'null' }], description: 'Time before it can come within a cell of another UAV on its layer; null when no other UAV on its layer flies over any of its cells.' }
                  closest_uav: { oneOf: [{ type: integer, minimum: 0 }, { type: 'null' }] }
                  warning: { type: boolean }
            warnings: { type: array, items: { type: string } }
    UavPath:
      type: object
      additionalProperties: false
      required: [uav, start, cells]
      properties:
        uav: { type: integer, minimum: 0 }
        start: { $ref: '#/components/schemas/Cell' }
        cells:
          description: cells[t] is the UAV's cell at epoch t; a wait repeats the cell.
          type: array
          items: { $ref: '#/components/schemas/Cell' }
        sorties:
          description: 'With battery limits, the UAV''s sorties in order as [first_epoch, last_epoch]: it is on its start at both ends, off its start only inside a sortie, and on its start changing its battery between two. Absent without battery limits.'
          type: array
          items:
            type: array
            minItems: 2
            maxItems: 2
            items: { type: integer, minimum: 0 }
    Problem:
      description: An RFC 9457 problem.
      type: object
      required: [type, title, status, detail]
      properties:
        type: { type: string, format: uri, examples: ['urn:gaswarm:problem:invalid-mission'] }
        title: { type: string }
        status: { type: integer, minimum: 400, maximum: 599 }
        detail: { type: string }
        field: { type: string, description: 'The field at fault, e.g. ga.population, starts[1], map.rows[2].' }
        pointer: { type: string, description: 'A JSON Pointer to the field in the request, e.g. /ga/population.' }
    MapSummary:
      type: object
      additionalProperties: false
      required: [name, height, width, free_cells, description]
      properties:
        name: { type: string }
        height: { type: integer, minimum: 1 }
        width: { type: integer, minimum: 1 }
        free_cells: { type: integer, minimum: 1 }
        description: { type: string }
    Map:
      type: object
      additionalProperties: false
      required: [name, height, width, free_cells, description, rows]
      properties:
        name: { type: string }
        height: { type: integer, minimum: 1 }
        width: { type: integer, minimum: 1 }
        free_cells: { type: integer, minimum: 1 }
        description: { type: string }
        rows:
          type: array
          items: { type: string, pattern: '^[.#]+$' }
    MapList:
      type: object
      additionalProperties: false
      required: [items]
      properties:
        items:
          type: array
          items: { $ref: '#/components/schemas/MapSummary' }
    Health:
      type: object
      additionalProperties: false
      required: [status]
      properties:
        status: { type: string, const: ok }
    Ready:
      type: object
      additionalProperties: false
      required: [status, workers, parallel_jobs, queue_depth, queue_capacity]
      properties:
        status: { type: string, const: ready }
        workers: { type: integer, minimum: 1, description: GA worker threads. }
        parallel_jobs: { type: integer, minimum: 1, description: Jobs planned at once. }
        queue_depth: { type: integer, minimum: 0 }
        queue_capacity: { type: integer, minimum: 0 }
