# atconsole: the console on its embedded default (simulated devices, the shipped microwave).
FROM python:3.11-slim

ENV PYTHONDONTWRITEBYTECODE=1 PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1
WORKDIR /opt/atconsole

COPY pyproject.toml README.md ./
COPY scripts ./scripts
COPY requirements ./requirements
COPY assets ./assets
COPY sim ./sim
COPY mapping ./mapping
COPY drivers ./drivers
COPY server ./server
COPY operator_ui ./operator_ui

RUN scripts/install --system

# Anyone who can reach port 8000 can use the console unless a token is required: run with
# `docker run -e ATCONSOLE_AUTH_TOKEN=<a long random secret> ...` and open /?token=<secret> once.
# `atconsole serve` prints this at start-up, and refuses to start on 0.0.0.0 without the token
# when a real arm, hand, glove or camera is configured.
ENV ATCONSOLE_HOST=0.0.0.0 ATCONSOLE_PORT=8000 ATCONSOLE_DATA_DIR=/data
VOLUME /data
EXPOSE 8000
# The console on its embedded default: simulated arm and hand, the shipped microwave.
CMD ["atconsole", "serve"]
