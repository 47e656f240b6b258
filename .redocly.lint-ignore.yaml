# Places where a rule of redocly.yaml does not apply, each with the reason.
docs/openapi.json:
  # GET /ws is the WebSocket upgrade: its success is 101 Switching Protocols, never a 2xx.
  operation-2xx-response:
    - '#/paths/~1ws/get/responses'
