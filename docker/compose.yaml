# The demo search on the surrogate in containers: one master and two workers (docs/docker.md).
#
#   docker compose -f docker/compose.yaml up --build --abort-on-container-exit --exit-code-from master
#   docker compose -f docker/compose.yaml run --rm master tests --db /runs/demo.db
#   docker compose -f docker/compose.yaml down            # add -v to delete the run database
#
# Running `up` again resumes the run (or says it is finished): the database lives in the named
# volume `runs`.
name: dca-demo

services:
  master:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: master
    image: dca-master
    # Workers reach the master over the project's private network only (no port is published),
    # hence --insecure instead of CURVE keys; see docs/docker.md for keys across machines.
    command: ["run", "--config", "/usr/share/dca/configs/demo.json", "--db", "/runs/demo.db",
              "--bind", "tcp://*:5555", "--insecure"]
    volumes:
      - runs:/runs
    # docker stop sends SIGTERM: the master stops cleanly, every finished game is in the file.
    stop_grace_period: 30s

  worker:
    build:
      context: ..
      dockerfile: docker/Dockerfile
      target: worker
    image: dca-worker
    # Workers may start before the master: they retry until it answers, and leave when the
    # master says the run has ended.
    command: ["--connect", "tcp://master:5555"]
    depends_on:
      - master
    deploy:
      replicas: 2
    stop_grace_period: 30s

volumes:
  runs:
