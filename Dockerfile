# One image per role: `--build-arg GROUP=arm` installs only what the arm driver's process needs (no
# torch, no OpenCV); GROUP empty, the base alone (the router, `hairbot certs`). docker-compose.yml
# builds one image per service this way (pyproject.toml's groups).
FROM python:3.11-slim-bookworm
ARG GROUP=all
RUN apt-get update && apt-get install -y --no-install-recommends libglib2.0-0 libusb-1.0-0 \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /app
# CPU torch first where the group needs it, so the resolver never pulls a CUDA build; GPU hosts can use
# a CUDA base image and `pip install torch==2.13.0 --index-url <the PyTorch CUDA index>` here instead.
RUN case ",$GROUP," in *,segmenter,*|*,all,*) \
      pip install --no-cache-dir torch==2.13.0 --index-url https://download.pytorch.org/whl/cpu ;; esac
COPY pyproject.toml README.md ./
COPY common ./common
COPY services ./services
COPY sim_world ./sim_world
COPY tools ./tools
COPY training ./training
COPY config ./config
RUN pip install --no-cache-dir ".${GROUP:+[$GROUP]}" && rerun analytics disable
ENV PYTHONUNBUFFERED=1 \
    HAIRBOT__BUS__CONNECT='["tls/zenoh:7447"]' \
    HAIRBOT__BUS__CERTS_DIR=/certs \
    HAIRBOT__BUS__SHM_POOL_MB=0
ENTRYPOINT ["hairbot"]
