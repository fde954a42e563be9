# docker compose -f docker/compose.yaml up --build
services:
  gcs:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    ports:
      - "127.0.0.1:8000:8000"   # dashboard, REST API and the 3D view (/view3d/)
    environment:
      # the pilot token; unset, the station generates one and prints the login URL in its log
      GCS_TOKEN: ${GCS_TOKEN:-}
    volumes:
      - recordings:/root/.local/share
    # the control process asks for SCHED_FIFO and locked memory; without these it runs
    # normally and the status says "realtime": false
    cap_add: [SYS_NICE, IPC_LOCK]
    restart: unless-stopped
    stop_grace_period: 5s

volumes:
  recordings:
