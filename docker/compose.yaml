# docker compose -f docker/compose.yaml up --build
services:
  gcs:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8000:8000"   # dashboard and REST API
      - "127.0.0.1:8080:8080"   # 3D view (viser)
    environment:
      # the pilot token; unset, the station generates one and prints the login URL in its log
      GCS_TOKEN: ${GCS_TOKEN:-}
    volumes:
      - recordings:/root/.local/share
    restart: unless-stopped
    stop_grace_period: 5s

volumes:
  recordings:
