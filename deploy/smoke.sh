#!/usr/bin/env bash
# Builds the statically linked iibt binary and the image iibt:local (FROM
# scratch, nothing pulled), runs deploy/compose.yaml (the factory: the
# world and three robots, each its own container) to the end, and exits 0
# when the run succeeded, non-zero otherwise. Every container and the
# network are removed afterwards.
set -euo pipefail
cd "$(dirname "$0")/.."

target=x86_64-unknown-linux-gnu
# IIBT_PROFILE=release for an image to deploy; the check builds the quick
# profile (the engine optimized, the zenoh stack not), minutes faster cold
profile=${IIBT_PROFILE:-quick}
echo "== static build (target/$target/$profile/iibt)"
# the explicit --target keeps crt-static off the proc-macro crates
RUSTFLAGS='-C target-feature=+crt-static' cargo build --profile "$profile" --locked --quiet --target "$target" -p iibt-daemon --bin iibt

echo "== image iibt:local"
ctx=$(mktemp -d)
project="iibt-smoke-$$"
if command -v docker-compose >/dev/null 2>&1; then
    compose=(docker-compose)
else
    compose=(docker compose)
fi
cleanup() {
    "${compose[@]}" -p "$project" -f deploy/compose.yaml down --volumes --remove-orphans >/dev/null 2>&1 || true
    rm -rf "$ctx"
}
trap cleanup EXIT
cp "target/$target/$profile/iibt" "$ctx/iibt"
echo 'iibt:x:1000:1000:iibt:/:/iibt' >"$ctx/passwd"
echo 'iibt:x:1000:' >"$ctx/group"
docker build --quiet --tag iibt:local --file deploy/Dockerfile "$ctx" >/dev/null

echo "== the factory in containers (${compose[*]})"
set +e
timeout 300 "${compose[@]}" -p "$project" -f deploy/compose.yaml up --exit-code-from world --abort-on-container-exit
rc=$?
set -e
if [ "$rc" -eq 0 ]; then
    echo "smoke: the factory ran to success in containers"
else
    echo "smoke: FAILED (exit $rc)" >&2
    "${compose[@]}" -p "$project" -f deploy/compose.yaml logs --no-color world | tail -20 >&2 || true
fi
exit "$rc"
