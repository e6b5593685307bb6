# deploy/compose.yaml over mutual TLS with access control: give it on top
# of compose.yaml, with IIBT_CERTS the folder `iibt certs` wrote for
# container paths (deploy/smoke.sh does all of it with IIBT_SECURE=1):
#
#   iibt certs --out certs --path-in-config /certs \
#       --host 172.30.0.10 --host 172.30.0.11 --host 172.30.0.12 --host 172.30.0.13
#   chown -R 1000:1000 certs    # the containers' user reads its key
#   IIBT_CERTS=$PWD/certs docker-compose -f deploy/compose.yaml -f deploy/compose.secure.yaml up --exit-code-from world
#
# Every daemon takes its own configuration (its certificate, the CA, the
# access rules by common name: docs/SECURITY.md) and tls/ endpoints; each
# certificate names the addresses, which whoever dials checks. Over TLS the
# robots also link to each other (a full mesh, as `iibt run --secure` and
# daemon/tests/security.rs): robots linked to the world's router only heard
# nothing from each other over TLS (with or without access control), while
# over plain TCP the router relays between them; not understood yet.
services:
  world:
    command: ["world", "--mode", "router", "--listen", "tls/0.0.0.0:7447", "--zenoh", "/certs/world.json5",
              "--period-ms", "${IIBT_PERIOD_MS:-100}", "--exit"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS to the folder of iibt certs}:/certs:ro"]
  r1:
    command: ["robot", "--id", "r1", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--zenoh", "/certs/r1.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
  r2:
    command: ["robot", "--id", "r2", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--connect", "tls/172.30.0.11:7447", "--zenoh", "/certs/r2.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
  r3:
    command: ["robot", "--id", "r3", "--listen", "tls/0.0.0.0:7447", "--connect", "tls/172.30.0.10:7447",
              "--connect", "tls/172.30.0.11:7447", "--connect", "tls/172.30.0.12:7447", "--zenoh", "/certs/r3.json5", "--stay"]
    volumes: ["${IIBT_CERTS:?set IIBT_CERTS}:/certs:ro"]
