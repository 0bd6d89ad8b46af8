openapi: 3.0.3
info:
  title: pbd gateway
  version: 0.1.0
  description: |
    The one network API of pbd, served by pbd-gateway (default
    http://127.0.0.1:8080, keys gateway.* in docs/configuration.md).
    Every error is a JSON body of schema Error: 404 for a path that does not
    exist, 405 for a method a path does not take, 413 for a request body
    larger than gateway.body_limit_bytes, 500 for an internal error.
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
components:
  schemas:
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
