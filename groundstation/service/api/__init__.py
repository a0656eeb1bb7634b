"""The REST and WebSocket API the browser, scripts and `bench loop` use (schema at /openapi.json)."""
