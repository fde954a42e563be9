"""REST API v1 and the telemetry websocket (FastAPI)."""
