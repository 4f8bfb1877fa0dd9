# One image for every evogait service (Ray head, Ray workers, coordinator, migration):
# evogait installed from this repository, the service entry points from deploy/bin on PATH.
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1

WORKDIR /opt/evogait
COPY pyproject.toml README.md ./
COPY platform ./platform
COPY workers ./workers
COPY migrations ./migrations
RUN pip install .
COPY deploy ./deploy
ENV PATH=/opt/evogait/deploy/bin:$PATH

# A non-root user; /data holds nothing by default (the lineage lives in PostgreSQL).
RUN useradd --create-home evogait && mkdir /data && chown evogait /data
USER evogait
WORKDIR /data
