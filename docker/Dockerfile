# The station on the simulated L2ROV. Build from the repository root:
#   docker build -f docker/Dockerfile -t l2rov-gcs .
FROM python:3.11-slim

RUN apt-get update \
    && apt-get install -y --no-install-recommends nodejs npm \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /app
COPY pyproject.toml README.md ./
COPY gcs ./gcs
COPY sim ./sim
COPY web/package.json web/package-lock.json ./web/
RUN pip install --no-cache-dir . \
    && cd web && npm ci --no-audit --no-fund --omit=dev
COPY web ./web

# Compile the simulator's kernels once, into the image, so the station starts fast.
RUN python -c "from sim.dynamics import warm_up; warm_up()"

ENV GCS_WEB_DIR=/app/web
EXPOSE 8000
# Inside the container the station must listen on all interfaces for the published port; the
# 3D view is served on it (/view3d/), viser itself listens on the container's loopback only.
CMD ["gcs", "run", "--host", "0.0.0.0", "--port", "8000"]
