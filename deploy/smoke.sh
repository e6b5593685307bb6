#!/usr/bin/env bash
# Builds the image iibt:local (FROM scratch, nothing pulled), runs
# deploy/compose.yaml (the factory: the world and three robots, each its
# own container, over mutual TLS with access control, certificates from
# `iibt certs`) and, mid-run, cuts robot r2 off the network for 2.5 s
# (`docker network disconnect`, then connect again). Exits 0 when the run
# succeeded with no rejected action, non-zero otherwise. Every container
# and the network are removed afterwards.
#
# IIBT_PLAIN=1: the same over plain TCP (deploy/compose.plain.yaml, for a
# network you trust); the world's log must say that it is plain.
#
# The binary: by default the statically linked one, built here
# (IIBT_PROFILE=release for an image to deploy; quick by default, the
# engine optimized and the zenoh stack not, minutes faster cold). With
# IIBT_BINARY=path, that binary and the shared libraries `ldd` names for
# it (.ci/run gives the one its tests built, so as not to build the zenoh
# stack twice).
set -euo pipefail
cd "$(dirname "$0")/.."

ctx=$(mktemp -d)
root="$ctx/rootfs"
mkdir -p "$root/etc"
if [ -n "${IIBT_BINARY:-}" ]; then
    bin=$IIBT_BINARY
    echo "== the binary $bin and its shared libraries"
    # every absolute path ldd prints (the libraries and the loader)
    for lib in $(ldd "$bin" | grep -o '/[^ ]*'); do
        mkdir -p "$root$(dirname "$lib")"
        cp -L "$lib" "$root$lib"
    done
else
    target=x86_64-unknown-linux-gnu
    profile=${IIBT_PROFILE:-quick}
    bin="target/$target/$profile/iibt"
    echo "== static build ($bin)"
    # the explicit --target keeps crt-static off the proc-macro crates
    RUSTFLAGS='-C target-feature=+crt-static' cargo build --profile "$profile" --locked --quiet --target "$target" -p iibt-daemon --bin iibt
fi

echo "== image iibt:local"
project="iibt-smoke-$$"
if command -v docker-compose >/dev/null 2>&1; then
    compose=(docker-compose)
else
    compose=(docker compose)
fi
plain=${IIBT_PLAIN:-0}
if [ "$plain" = 1 ]; then
    files=(-f deploy/compose.plain.yaml)
else
    # mutual TLS and access control: a CA and a certificate per daemon,
    # read by the containers' user; the CA's key stays out of their reach
    files=(-f deploy/compose.yaml)
    export IIBT_CERTS="$ctx-certs"
    "$bin" certs --out "$IIBT_CERTS" --path-in-config /certs \
        --host 172.30.0.10 --host 172.30.0.11 --host 172.30.0.12 --host 172.30.0.13 >/dev/null
    mv "$IIBT_CERTS/ca.key" "$ctx/ca.key"
    chown -R 1000:1000 "$IIBT_CERTS"
fi
dc() { "${compose[@]}" -p "$project" "${files[@]}" "$@"; }
cleanup() {
    dc down --volumes --remove-orphans >/dev/null 2>&1 || true
    rm -rf "$ctx" "$ctx-certs"
}
trap cleanup EXIT
cp "$bin" "$root/iibt"
echo 'iibt:x:1000:1000:iibt:/:/iibt' >"$root/etc/passwd"
echo 'iibt:x:1000:' >"$root/etc/group"
docker build --quiet --tag iibt:local --file deploy/Dockerfile "$ctx" >/dev/null

echo "== the factory in containers (${compose[*]} ${files[*]}), 200 ms steps"
export IIBT_PERIOD_MS=200
dc up --detach
world=$(dc ps -q world)
r2=$(dc ps -q r2)
net="${project}_swarm"
if [ "$plain" != 1 ]; then
    # ctl with its read-only certificate, in a container on the network
    # (the configuration names the files at /certs)
    ctl() {
        timeout 20 docker run --rm --network "$net" -v "$IIBT_CERTS:/certs:ro" iibt:local \
            ctl --zenoh /certs/ctl.json5 --connect tls/172.30.0.10:7447 "$@"
    }
else
    ctl() { timeout 10 "$bin" ctl --connect tcp/172.30.0.10:7447 "$@"; }
fi
tick() { ctl status --json 2>/dev/null | sed -n 's/.*"tick":\([0-9]*\).*/\1/p' | head -1; }
# r2 goes off the network at step 5 or later, for 2.5 s
for _ in $(seq 300); do
    t=$(tick || true)
    [ -n "$t" ] && [ "$t" -ge 5 ] && break
    sleep 0.1
done
echo "== r2 cut off the network at step ${t:-?} for 2.5 s"
docker network disconnect "$net" "$r2"
sleep 2.5
echo "== r2 back on the network at step $(tick || echo ?)"
docker network connect --ip 172.30.0.12 "$net" "$r2"

set +e
rc=$(timeout 300 docker wait "$world")
[ -n "$rc" ] || rc=124
set -e
if [ "$rc" -eq 0 ]; then
    echo "smoke: the factory ran to success in containers, with r2 cut off for 2.5 s on the way"
else
    echo "smoke: FAILED (world exit $rc)" >&2
fi
dc logs --no-color world | tail -8 >&2 || true
if [ "$plain" = 1 ] && ! dc logs --no-color world 2>&1 | grep -q "plain mode: listening on tcp/0.0.0.0:7447 without TLS"; then
    echo "smoke: FAILED: the plain world did not say in its log that it is plain" >&2
    rc=1
fi
exit "$rc"
