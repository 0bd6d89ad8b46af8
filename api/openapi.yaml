openapi: 3.0.3
info:
  title: pbd gateway
  version: 1.0.0
  description: |
    The one network API of pbd, served by pbd-gateway (default
    http://127.0.0.1:8080, keys gateway.* in docs/configuration.md; a guide
    with examples in docs/gateway.md).

    Authentication: `Authorization: Bearer <token>` with a token from the
    gateway's token file (gateway.token_file, one `<token> <scope>[,<scope>]`
    a line). Scope `read` for every GET under /v1 but /v1/health, `submit`
    for POST /v1/demonstrations and POST /v1/tasks. No or an unknown token:
    401 with `WWW-Authenticate: Bearer`; a token without the scope: 403.
    /v1/health and /metrics are public (liveness probes, Prometheus).
    gateway.auth: off serves everything without tokens.

    Every error is a JSON body of schema Error whose `field` names the
    request part at fault (a query parameter, a JSON path of the body such
    as `model.actions[2].hand.value`, a bundle file such as
    `manifest.json:format_version`, or `Authorization`): 400 bad input, 401,
    403, 404 for a path or an id that does not exist, 405 for a method a
    path does not take, 411 for a chunked body anywhere but POST
    /v1/demonstrations, 413 for a body over gateway.body_limit_bytes (an
    upload: gateway.upload_limit_bytes), 415 for a wrong Content-Type, 422
    for a task pbd-motion refused, 500 internal, 502 another service failed,
    503 another service (or the model store) is not available, 504 it did
    not answer in time.
servers:
  - url: http://127.0.0.1:8080
paths:
  /v1/health:
    get:
      summary: State and heartbeat age of every pbd service
      description: |
        Built from the heartbeats the services publish on the DDS topic
        rt/pbd/health. A service whose last heartbeat is older than
        gateway.down_after_s (default 2 s), or that stopped, is reported
        down (`up: false`, `state: down`). Always 200 while the gateway runs;
        `status` summarises.
      operationId: getHealth
      responses:
        "200":
          description: Health of every service
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/HealthReport"
        "405":
          description: Method other than GET
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "413":
          description: Request body over gateway.body_limit_bytes
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /metrics:
    get:
      summary: Prometheus metrics (text format 0.0.4)
      description: |
        Public, like /v1/health. Series: pbd_gateway_http_requests_total
        {route, method, status} (route is the pattern, e.g.
        /v1/models/{id}); pbd_gateway_http_request_duration_seconds {route}
        (histogram, from the end of the request headers to the end of the
        response, event streams included); pbd_gateway_upload_bytes_total;
        pbd_gateway_jobs {state}; pbd_service_up {service} (1 while the
        service's heartbeat is current).
      operationId: getMetrics
      responses:
        "200":
          description: The metrics
          content:
            text/plain:
              schema:
                type: string
  /v1/demonstrations:
    post:
      summary: Upload a demonstration bundle; starts a learning job
      description: |
        The body is the bundle as a tar (docs/bundle.md; plain, gzip or xz),
        `Content-Type: application/x-tar`. It is streamed to
        `<jobs.dir>/<job id>/upload.tar` (never held in memory), unpacked to
        `<jobs.dir>/<job id>/bundle/` and validated (manifest version,
        calibration, every stream and frame). A bad bundle is a 400 naming
        the file and field at fault, and nothing of it stays on disk. A
        valid one is handed to pbd-learning (DDS service
        pbd/learning/start_job); 202 with the job, whose progress
        GET /v1/jobs/{id} and its event stream follow.
      operationId: postDemonstration
      security:
        - bearer: [submit]
      parameters:
        - name: rate
          in: query
          required: false
          description: playback rate (1 real time, 0 as fast as possible; default gateway.job_rate)
          schema:
            type: number
            minimum: 0
      requestBody:
        required: true
        content:
          application/x-tar:
            schema:
              type: string
              format: binary
      responses:
        "202":
          description: Job accepted; Location names it
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Job"
        "400":
          description: Bad bundle (code bad_bundle; field names the file and field), empty body, or bad rate
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "413":
          description: Body over gateway.upload_limit_bytes
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "415":
          description: Content-Type is not application/x-tar
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "502":
          description: pbd-learning failed to start the job
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "503":
          description: pbd-learning is not running (nothing is kept)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "504":
          description: "pbd-learning did not answer within gateway.start_job_timeout_s (the job is kept: it may still start)"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/jobs/{id}:
    get:
      summary: A job's latest status
      description: From pbd-learning's JobStatus messages on rt/pbd/jobs (the latest of each job).
      operationId: getJob
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
      responses:
        "200":
          description: The job
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Job"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such job
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/jobs/{id}/events:
    get:
      summary: Server-sent event stream of a job's progress
      description: |
        `text/event-stream`: one event `job` per change of the job (its
        `data` is the Job as JSON on one line, `id` the job's revision),
        the current status first; a comment line every 15 s while nothing
        changes; the stream ends after the job is succeeded or failed.
      operationId: getJobEvents
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
      responses:
        "200":
          description: The event stream; each event's data is a Job
          content:
            text/event-stream:
              schema:
                type: string
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such job
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/jobs/{id}/report:
    get:
      summary: Redirect (301) to /v1/jobs/{id}/report/, so that the report's relative links resolve
      operationId: getJobReportRedirect
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
      responses:
        "301":
          description: Location is /v1/jobs/{id}/report/
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/jobs/{id}/report/{path}:
    get:
      summary: The job's HTML report (empty path) and the files beside it
      description: |
        Serves `<jobs.dir>/<id>/report.html` for an empty path, else
        `<jobs.dir>/<id>/<path>` (pictures of each attention point under
        ap-<index>/, ...). Only names of [A-Za-z0-9_.-] not starting with a
        dot, at most 8 levels, resolved (symlinks followed) inside the job's
        directory: anything else is a 404.
      operationId: getJobReport
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
        - name: path
          in: path
          required: true
          schema:
            type: string
      responses:
        "200":
          description: The file (text/html, image/png, ...)
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such job, no report yet (field id), or no such file (field path)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/models:
    get:
      summary: Stored task models, filtered
      description: |
        The latest version of each model (all versions with
        all_versions=true) ordered by creation time, id, version. The
        action filters (action, object, hand) must hold for one and the
        same hand action. An unknown parameter is a 400 naming it.
      operationId: listModels
      security:
        - bearer: [read]
      parameters:
        - name: action
          in: query
          schema:
            type: string
            enum: [power_grasp, precision_grasp, release, pour, hand_over]
        - name: object
          in: query
          description: label of the object an action manipulates
          schema:
            type: string
        - name: hand
          in: query
          description: left and right also match actions with both hands
          schema:
            type: string
            enum: [left, right, both]
        - name: created_after
          in: query
          description: ISO 8601 time, e.g. 2026-12-12T20:00:00Z
          schema:
            type: string
        - name: demonstration
          in: query
          description: the model's demonstration id or one it was merged from
          schema:
            type: string
        - name: all_versions
          in: query
          schema:
            type: boolean
        - name: limit
          in: query
          description: 1 to 1000, default 100
          schema:
            type: integer
        - name: offset
          in: query
          schema:
            type: integer
      responses:
        "200":
          description: The models
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/ModelList"
        "400":
          description: Bad filter (field names the parameter)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "503":
          description: The model store is not available
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/models/{id}:
    get:
      summary: A task model, latest version or ?version=N
      operationId: getModel
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
        - name: version
          in: query
          schema:
            type: integer
      responses:
        "200":
          description: The task model
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/TaskModel"
        "400":
          description: Bad version
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such model or version (field id or version)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "503":
          description: The model store is not available
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/models/{id}/versions:
    get:
      summary: Every stored version of a model
      operationId: getModelVersions
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
      responses:
        "200":
          description: The versions, oldest first
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/ModelVersions"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such model
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "503":
          description: The model store is not available
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/tasks:
    post:
      summary: Plan a task model in a scene
      description: |
        Body TaskRequest: a stored model (model_id, optional version) or a
        task model sent from another machine (model), and a scene
        ("current": the one pbd-perception sees, or a scene description).
        The gateway checks what it can (the model id against the store, the
        inline model against its schema and codec, the scene description),
        then calls pbd-motion (DDS service pbd/motion/plan_task) with a new
        plan id and waits up to gateway.plan_timeout_s (default 120 s) for
        the plan: the request thread is held that long (clients should
        allow for it). While it waits, GET /v1/plans/{id} shows the plan
        as `planning`.
      operationId: postTask
      security:
        - bearer: [submit]
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: "#/components/schemas/TaskRequest"
      responses:
        "201":
          description: The plan; Location names it
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/PlanResource"
        "400":
          description: "Bad request: unknown field, no or both of model_id and model (field model_id), unknown model (code unknown_model), model failing its schema (code bad_model, field model.<path>), bad scene (code bad_scene, field scene.<path>)"
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "411":
          description: The body came chunked; send a Content-Length
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "413":
          description: Body over gateway.body_limit_bytes
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "415":
          description: Content-Type is not application/json
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "422":
          description: pbd-motion refused the task (code bad_task; its field, e.g. scene when the scene lacks the model's objects)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "502":
          description: pbd-motion failed
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "503":
          description: pbd-motion is not running
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "504":
          description: No plan within gateway.plan_timeout_s
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/plans/{id}:
    get:
      summary: A plan
      description: From pbd-motion's PlanState messages on rt/pbd/motion/plans and the replies the gateway got.
      operationId: getPlan
      security:
        - bearer: [read]
      parameters:
        - $ref: "#/components/parameters/Id"
      responses:
        "200":
          description: The plan
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/PlanResource"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: No such plan
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
  /v1/scene:
    get:
      summary: The current scene as pbd-perception sees it
      description: "From SceneState on rt/pbd/perception/scene (transient-local: a restarted gateway gets the latest)."
      operationId: getScene
      security:
        - bearer: [read]
      responses:
        "200":
          description: The scene
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/SceneResource"
        "401":
          description: No bearer token, or one the gateway does not know (WWW-Authenticate says which)
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "403":
          description: The token lacks the scope
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
        "404":
          description: pbd-perception has published no scene
          content:
            application/json:
              schema:
                $ref: "#/components/schemas/Error"
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: a token of gateway.token_file; scopes read and submit
  parameters:
    Id:
      name: id
      in: path
      required: true
      schema:
        type: string
  schemas:
    Job:
      type: object
      additionalProperties: false
      required: [id, state, progress, stage, message, model, detail, updated_at, learning_alive, links]
      properties:
        id:
          type: string
          description: job id, e.g. job-20261212T214512-3fa9c2d1
        state:
          type: string
          enum: [queued, playing, analysing, storing, succeeded, failed]
          description: queued until pbd-learning reports; succeeded and failed are final
        progress:
          type: number
          minimum: 0
          description: 0..1
        stage:
          type: string
          description: what is being done, for people
        message:
          type: string
          description: on failed, why
        model:
          type: object
          nullable: true
          additionalProperties: false
          required: [id, version]
          description: the stored model, on succeeded
          properties:
            id:
              type: string
            version:
              type: integer
              minimum: 1
        detail:
          type: object
          description: counts (gestures, attention points, objects), the learned task in words; the bundle summary while queued
        updated_at:
          type: string
          description: ISO 8601 UTC time of the status
        learning_alive:
          type: boolean
          description: >-
            false while the job is not final and the pbd-learning that ran it is gone (killed, its
            DDS lease ran out, or it stopped); a restarted pbd-learning resumes the job from its job
            record and this turns true with its next status. True otherwise.
        links:
          $ref: "#/components/schemas/JobLinks"
    JobLinks:
      type: object
      additionalProperties: false
      required: [self, events, report]
      properties:
        self:
          type: string
        events:
          type: string
        report:
          type: string
    ModelSummary:
      type: object
      additionalProperties: false
      required: [id, version, name, demonstration_id, created_at, actions, links]
      properties:
        id:
          type: string
        version:
          type: integer
          minimum: 1
        name:
          type: string
        demonstration_id:
          type: string
        created_at:
          type: string
          description: ISO 8601 UTC time the version was stored
        actions:
          type: integer
          minimum: 0
          description: number of hand actions
        links:
          type: object
          additionalProperties: false
          required: [self]
          properties:
            self:
              type: string
    ModelList:
      type: object
      additionalProperties: false
      required: [models, limit, offset]
      properties:
        models:
          type: array
          items:
            $ref: "#/components/schemas/ModelSummary"
        limit:
          type: integer
        offset:
          type: integer
    ModelVersions:
      type: object
      additionalProperties: false
      required: [id, versions]
      properties:
        id:
          type: string
        versions:
          type: array
          items:
            $ref: "#/components/schemas/ModelSummary"
    TaskModel:
      type: object
      description: a task model, schema api/schemas/task_model.schema.json (codec api/model_json.hpp)
    SceneDescription:
      type: object
      description: a scene, schema api/schemas/scene.schema.json (codec api/scene.hpp)
    Plan:
      type: object
      description: pbd-motion's plan, schema api/schemas/plan.schema.json (the arm, the fallbacks taken, the trajectories)
    TaskRequest:
      type: object
      additionalProperties: false
      required: [scene]
      description: exactly one of model_id and model
      properties:
        model_id:
          type: string
        version:
          type: integer
          minimum: 1
          description: with model_id; default the latest
        model:
          $ref: "#/components/schemas/TaskModel"
        scene:
          description: '"current" or a SceneDescription'
    PlanResource:
      type: object
      additionalProperties: false
      required: [id, state, plan, error, updated_at, links]
      properties:
        id:
          type: string
          description: plan id, e.g. plan-20261212T214512-3fa9c2d1
        state:
          type: string
          enum: [planning, planned, failed]
        plan:
          type: object
          nullable: true
          description: the Plan (api/schemas/plan.schema.json) once planned
        error:
          type: object
          nullable: true
          additionalProperties: false
          required: [code, message, field]
          description: why planning failed
          properties:
            code:
              type: string
            message:
              type: string
            field:
              type: string
              nullable: true
        request:
          type: object
          description: the request pbd-motion got (absent for plans this gateway did not ask for)
        updated_at:
          type: string
        links:
          type: object
          additionalProperties: false
          required: [self]
          properties:
            self:
              type: string
    SceneResource:
      type: object
      additionalProperties: false
      required: [scene, revision, received_at]
      properties:
        scene:
          $ref: "#/components/schemas/SceneDescription"
        revision:
          type: integer
          minimum: 0
        received_at:
          type: string
          description: ISO 8601 UTC time the gateway received it
    HealthReport:
      type: object
      additionalProperties: false
      required: [status, services]
      properties:
        status:
          type: string
          enum: [ok, degraded, down]
          description: ok when every service is up and ready; down when any is down; degraded otherwise
        services:
          type: array
          items:
            $ref: "#/components/schemas/ServiceStatus"
    ServiceStatus:
      type: object
      additionalProperties: false
      required: [name, up, state, reported_state, heartbeat_age_s]
      properties:
        name:
          type: string
          enum: [devices, gateway, learning, motion, perception]
        up:
          type: boolean
          description: a heartbeat arrived within gateway.down_after_s and the service has not stopped
        state:
          type: string
          enum: [starting, ready, degraded, stopping, down]
          description: the reported state while up, else "down"
        reported_state:
          type: string
          nullable: true
          enum: [starting, ready, degraded, stopping]
          description: state in the last heartbeat; null if none was ever seen
        heartbeat_age_s:
          type: number
          nullable: true
          minimum: 0
          description: seconds since the last heartbeat arrived; null if none was ever seen
        version:
          type: string
        uptime_s:
          type: number
          minimum: 0
          description: seconds since the service process started, at its last heartbeat
        last_error:
          type: string
        pid:
          type: integer
        host:
          type: string
    Error:
      type: object
      additionalProperties: false
      required: [error]
      properties:
        error:
          type: object
          additionalProperties: false
          required: [code, message, field]
          properties:
            code:
              type: string
              description: machine-readable, e.g. not_found, method_not_allowed, payload_too_large
            message:
              type: string
              description: one line for a human
            field:
              type: string
              nullable: true
              description: the request field at fault, if any
