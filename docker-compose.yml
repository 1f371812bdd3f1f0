# Worksite Planner as containers: the API, the job dispatcher, a Dask scheduler with two Dask workers,
# and PostgreSQL 16. The API only queues jobs (WORKSITE_RUN_JOBS=false); the `worker` service claims
# them and submits them to the Dask cluster (WORKSITE_JOB_ENGINE=dask); each Dask worker writes its
# jobs' progress and results to the database itself, under the job's lease (docs/jobs.md).
# Everything shares the database and the data folder (uploaded files, which plan jobs read).
# The first admin key is printed once in the api container's log: `docker compose logs api`.
# More machines: start `dask worker tcp://<this host>:8786 --nthreads 1` on each, with this folder's
# package installed and the same WORKSITE_DATABASE_URL reachable and data folder mounted (docs/jobs.md).
x-planner: &planner
  image: python:3.11-slim
  working_dir: /app
  volumes:
    - ./:/app:ro
    - planner-data:/data
  environment: &planner-env
    WORKSITE_DATABASE_URL: postgresql://worksite:worksite@db:5432/worksite
    WORKSITE_DATA_DIR: /data
    # One solve per Dask worker thread: BLAS/OpenMP threads inside it would only contend for the cores.
    OMP_NUM_THREADS: "1"
  depends_on:
    db:
      condition: service_healthy

services:
  db:
    image: postgres:16
    environment:
      POSTGRES_USER: worksite
      POSTGRES_PASSWORD: worksite
      POSTGRES_DB: worksite
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U worksite -d worksite"]
      interval: 5s
      timeout: 3s
      retries: 20

  scheduler:
    <<: *planner
    command: ["bash", "-c", "pip install --quiet '/app[dask]' && dask scheduler --port 8786 --dashboard-address :8787"]
    ports:
      - "8786:8786"
      - "8787:8787"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8787/health')"]
      interval: 10s
      timeout: 5s
      retries: 30
      start_period: 120s

  dask-worker-1: &dask-worker
    <<: *planner
    command: ["bash", "-c", "pip install --quiet '/app[dask]' && dask worker tcp://scheduler:8786 --nthreads 1 --nworkers 1 --dashboard-address :8789"]
    depends_on:
      db:
        condition: service_healthy
      scheduler:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8789/health')"]
      interval: 10s
      timeout: 5s
      retries: 30
      start_period: 120s

  dask-worker-2: *dask-worker

  api:
    <<: *planner
    command: ["bash", "-c", "pip install --quiet '/app[dask]' && worksite serve --host 0.0.0.0 --port 8000"]
    environment:
      <<: *planner-env
      WORKSITE_RUN_JOBS: "false"
    ports:
      - "8000:8000"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/v1/health')"]
      interval: 10s
      timeout: 5s
      retries: 30
      start_period: 120s

  worker:
    <<: *planner
    command: ["bash", "-c", "pip install --quiet '/app[dask]' && worksite worker"]
    environment:
      <<: *planner-env
      WORKSITE_JOB_ENGINE: dask
      WORKSITE_DASK_SCHEDULER: tcp://scheduler:8786
    depends_on:
      db:
        condition: service_healthy
      scheduler:
        condition: service_healthy

volumes:
  pgdata:
  planner-data:
