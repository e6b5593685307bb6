# PLAIN TCP, NO AUTHENTICATION: the paper's factory as containers for a
# network you trust (a private bridge on one host, a lab). Anyone who
# reaches the world's port can join the swarm, command the world, forge any
# robot's messages and end the run; the world says so in its log at start.
# The deployment to use elsewhere is deploy/compose.yaml (mutual TLS with
# access control, docs/SECURITY.md).
#
# The world as a Zenoh router, each robot a peer linked to it by its fixed
# address (a statically linked binary resolves no service names). The
# world exits when the run ends, with 0 when it succeeded; the robots stay
# (`--stay`) so that the world's exit code is the one
# `--exit-code-from world` reports. Build the image first (IIBT_PLAIN=1
# deploy/smoke.sh does both):
#
#   docker-compose -f deploy/compose.plain.yaml up --exit-code-from world
#
# `iibt ctl --connect tcp/172.30.0.10:7447 status` from the host reads the
# swarm while it runs.
services:
  world:
    image: iibt:local
    command: ["world", "--mode", "router", "--listen", "tcp/0.0.0.0:7447", "--period-ms", "${IIBT_PERIOD_MS:-100}", "--exit"]
    networks:
      swarm:
        ipv4_address: 172.30.0.10
  r1:
    image: iibt:local
    command: ["robot", "--id", "r1", "--connect", "tcp/172.30.0.10:7447", "--stay"]
    depends_on: [world]
    networks:
      swarm:
        ipv4_address: 172.30.0.11
  r2:
    image: iibt:local
    command: ["robot", "--id", "r2", "--connect", "tcp/172.30.0.10:7447", "--stay"]
    depends_on: [world]
    networks:
      swarm:
        ipv4_address: 172.30.0.12
  r3:
    image: iibt:local
    command: ["robot", "--id", "r3", "--connect", "tcp/172.30.0.10:7447", "--stay"]
    depends_on: [world]
    networks:
      swarm:
        ipv4_address: 172.30.0.13
networks:
  swarm:
    driver: bridge
    ipam:
      config:
        - subnet: 172.30.0.0/24
