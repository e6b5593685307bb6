# The paper's factory (built into the binary) as a swarm of containers on
# a private network of its own, over mutual TLS with access control: the
# world as a Zenoh router, each robot a peer linked to the world and to
# the robots before it (a full mesh: over TLS, robots linked to the
# world's router only heard nothing from each other; not understood yet),
# each daemon with its own certificate and the access rules by common
# name (docs/SECURITY.md). The world exits when the run ends, with 0 when
# it succeeded; the robots stay (`--stay`) so that the world's exit code
# is the one `--exit-code-from world` reports. Build the image first and
# make the certificates for the containers' paths (deploy/smoke.sh does
# all of it):
#
#   iibt certs --out certs --path-in-config /certs \
#       --host 172.30.0.10 --host 172.30.0.11 --host 172.30.0.12 --host 172.30.0.13
#   chown -R 1000:1000 certs    # the containers' user reads its key
#   mv certs/ca.key somewhere/safe    # it signs members: keep it off the hosts
#   IIBT_CERTS=$PWD/certs docker-compose -f deploy/compose.yaml up --exit-code-from world
#
# `iibt ctl --zenoh certs/ctl.json5 --connect tls/172.30.0.10:7447 status`
# from a container on the network reads the swarm while it runs (the
# configuration names the files at /certs). Plain TCP, for a network you
# trust: deploy/compose.plain.yaml.
services:
  world:
    image: iibt:local
    command: ["world", "--mode", "router", "--listen", "tls/0.0.0.0:7447", "--zenoh", "/certs/world.json5",
              "--period-ms", "${IIBT_PERIOD_MS:-100}", "--exit"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS to the folder of iibt certs}:/certs:ro"]
    networks:
      swarm:
        ipv4_address: 172.30.0.10
  r1:
    image: iibt:local
    command: ["robot", "--id", "r1", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--zenoh", "/certs/r1.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
    depends_on: [world]
    networks:
      swarm:
        ipv4_address: 172.30.0.11
  r2:
    image: iibt:local
    command: ["robot", "--id", "r2", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--connect", "tls/172.30.0.11:7447", "--zenoh", "/certs/r2.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
    depends_on: [world]
    networks:
      swarm:
        ipv4_address: 172.30.0.12
  r3:
    image: iibt:local
    command: ["robot", "--id", "r3", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--connect", "tls/172.30.0.11:7447", "--connect", "tls/172.30.0.12:7447", "--zenoh", "/certs/r3.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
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
