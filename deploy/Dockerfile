# pushlab image: every service (`pushlab serve sim|controller|classifier|recorder|router`), the
# demo and the dataset tools. Build from the repository root:
#   docker build -f deploy/Dockerfile -t pushlab:0.1 .
FROM python:3.11-slim AS build
WORKDIR /src
COPY pyproject.toml README.md ./
COPY shared ./shared
COPY services ./services
RUN pip install --no-cache-dir build && python -m build --wheel --outdir /wheels .

FROM python:3.11-slim
ENV PYTHONUNBUFFERED=1 \
    PIP_NO_CACHE_DIR=1 \
    MUJOCO_GL=disable
COPY --from=build /wheels /wheels
RUN pip install /wheels/*.whl && rm -rf /wheels \
    && useradd --create-home --uid 10001 pushlab \
    && mkdir -p /data/models /data/recordings /data/datasets \
    && chown -R pushlab /data
USER pushlab
RUN rerun analytics disable >/dev/null 2>&1 || true
WORKDIR /data
VOLUME ["/data/models", "/data/recordings", "/data/datasets"]
# 8000: classifier REST (the Zenoh ports belong to the router container)
EXPOSE 8000
ENTRYPOINT ["pushlab"]
CMD ["--help"]
