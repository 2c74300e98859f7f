# `docker compose up`: the Zenoh router and one container per service, each from its own image that
# installs only that process's dependency group (Dockerfile, GROUP; the simulated default adds "sim").
# The bus is TLS with mutual authentication and the router's access control, as under `hairbot up`:
# on the first start the one-shot `certs` container makes the robot's authority and one certificate
# per role in the `certs` volume (`hairbot certs`); each container joins as its own role. Services are
# clients of the router (no multicast in containers). Other apps join at tls/127.0.0.1:7447 with the
# volume's app.pem (`docker compose cp certs:/certs ./certs`; docs/deployment.md).
# The web page is on http://127.0.0.1:8080 (published on loopback only).
x-service: &service
  restart: unless-stopped
  depends_on: [zenoh]
  environment:
    HAIRBOT__BUS__CONNECT: '["tls/zenoh:7447"]'
    HAIRBOT__BUS__CERTS_DIR: /certs
    HAIRBOT__BUS__CONNECT_TIMEOUT_S: "60"
  volumes:
    - ./config:/app/config:ro
    - certs:/certs:ro

services:
  certs:
    build: {context: ., args: {GROUP: ""}}  # the base alone: zenoh and cryptography
    image: hairbot-certs:latest
    command: ["certs", "/certs", "--hosts", "zenoh", "--keep"]  # an authority already in the volume stays
    restart: "no"
    volumes:
      - certs:/certs

  zenoh:
    image: hairbot-certs:latest  # the router needs only zenoh; its rules come from common/topics.py
    command: ["run", "router"]
    restart: unless-stopped
    depends_on:
      certs: {condition: service_completed_successfully}
    environment:
      HAIRBOT__ROUTER__LISTEN: '["tls/0.0.0.0:7447"]'
      HAIRBOT__BUS__CERTS_DIR: /certs
    volumes:
      - certs:/certs:ro
    ports:
      - "127.0.0.1:7447:7447"

  camera_kinect:
    <<: *service
    build: {context: ., args: {GROUP: "camera,sim"}}
    image: hairbot-camera-kinect:latest
    command: ["run", "camera_kinect"]
    cpu_shares: 110  # as [priority] nice 10: containers are weighed by cgroup, not by their processes' nice
    devices:
      - /dev/bus/usb:/dev/bus/usb  # a real Kinect v1 ([camera_kinect] source = "kinect")

  segmenter:
    <<: *service
    build: {context: ., args: {GROUP: "segmenter"}}
    image: hairbot-segmenter:latest
    command: ["run", "segmenter"]  # on an NVIDIA host add -f docker-compose.gpu.yml
    cpu_shares: 110
    volumes:
      - ./config:/app/config:ro
      - certs:/certs:ro
      - profiles:/root/.local/share/hairbot/profiles  # each person's taught weights (Teach mode) outlive the container

  planner:
    <<: *service
    build: {context: ., args: {GROUP: "planner"}}
    image: hairbot-planner:latest
    command: ["run", "planner"]

  trajectory:
    <<: *service
    build: {context: ., args: {GROUP: "trajectory"}}
    image: hairbot-trajectory:latest
    command: ["run", "trajectory"]

  arm_jaco:
    <<: *service
    build: {context: ., args: {GROUP: "arm,sim"}}  # a real JACO: GROUP "arm"
    image: hairbot-arm-jaco:latest
    command: ["run", "arm_jaco"]
    devices:
      - /dev/bus/usb:/dev/bus/usb  # the JACO's USB link ([arm_jaco] backend = "jaco")

  ui_bridge:
    <<: *service
    build: {context: ., args: {GROUP: "ui"}}
    image: hairbot-ui-bridge:latest
    command: ["run", "ui_bridge"]
    ports:
      - "127.0.0.1:8080:8080"

volumes:
  certs: {}  # the robot's certificate authority and role certificates
  profiles: {}
