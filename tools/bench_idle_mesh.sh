#!/usr/bin/env bash
# The CPU floor of N robot daemons in a full mesh with no world: nothing
# ticks, only Zenoh's links keep alive (lease 1 s, 4 keep-alives a lease).
# Usage: tools/bench_idle_mesh.sh [N] [SCENARIO] (default 20 and
# scenarios/bench/swarm-20.toml; N at most the scenario's robots); needs a
# release build.
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-20}
bin=target/release/iibt
scenario=${2:-scenarios/bench/swarm-20.toml}
base=$((20000 + RANDOM % 20000))
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true' EXIT
for i in $(seq 1 "$n"); do
  id=$(printf 'r%02d' "$i")
  args=(robot --scenario "$scenario" --id "$id" --swarm "idle$$" --listen "tcp/127.0.0.1:$((base + i))")
  for j in $(seq 1 $((i - 1))); do args+=(--connect "tcp/127.0.0.1:$((base + j))"); done
  "$bin" "${args[@]}" 2>/dev/null &
  pids+=($!)
done
python3 - "${pids[@]}" <<'PY'
import os, sys, time
pids = sys.argv[1:]
hz = os.sysconf("SC_CLK_TCK")
def cpu():
    t = 0
    for p in pids:
        f = open(f"/proc/{p}/stat").read().rsplit(")", 1)[1].split()
        t += int(f[11]) + int(f[12])
    return t / hz
time.sleep(10)  # each daemon compiles its model first
a = cpu(); time.sleep(5); b = cpu()
threads = sum(len(os.listdir(f"/proc/{p}/task")) for p in pids)
print(f"{len(pids)} idle robot daemons in a full mesh: {(b - a) / 5:.3f} cores, {threads} threads")
PY
