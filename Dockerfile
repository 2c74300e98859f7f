# One image for every hairbot service; docker-compose.yml picks the service with `hairbot run NAME`.
FROM python:3.11-slim-bookworm
RUN apt-get update && apt-get install -y --no-install-recommends libgl1 libglib2.0-0 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
# CPU torch first, so the dependency resolver never pulls a CUDA build; GPU hosts can use a CUDA base
# image and `pip install torch==2.13.0 --index-url <the PyTorch CUDA index>` here instead.
RUN pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu
COPY pyproject.toml README.md ./
COPY common ./common
COPY services ./services
COPY config ./config
RUN pip install --no-cache-dir . && rerun analytics disable
ENV PYTHONUNBUFFERED=1 \
    HAIRBOT__BUS__CONNECT='["tcp/zenoh:7447"]' \
    HAIRBOT__BUS__SHM_POOL_MB=0
ENTRYPOINT ["hairbot"]
