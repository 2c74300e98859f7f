# Give the segmenter the host's NVIDIA GPU: docker compose -f docker-compose.yml -f docker-compose.gpu.yml up
services:
  segmenter:
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
