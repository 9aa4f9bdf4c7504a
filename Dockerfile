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

ENV ATCONSOLE_HOST=0.0.0.0 ATCONSOLE_PORT=8000 ATCONSOLE_DATA_DIR=/data
VOLUME /data
EXPOSE 8000
# The console on its embedded default: simulated arm and hand, the shipped microwave.
CMD ["atconsole", "serve"]
