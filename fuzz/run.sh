#!/usr/bin/env bash
# Builds the fuzz targets with libFuzzer's coverage instrumentation and runs
# them, without cargo-fuzz (the same flags as `cargo fuzz build
# --sanitizer none`, on the stable toolchain):
#   bash fuzz/run.sh SECONDS [TARGET...]     each target for SECONDS
#   bash fuzz/run.sh runs=N TARGET           N inputs
# Targets: wire scenario model tree (default: all). The corpus starts from
# the project's own files (scenarios, models, trees) and grows in
# fuzz/corpus/; a crash is written to fuzz/artifacts/ and fails the run.
set -euo pipefail
cd "$(dirname "$0")"
budget=${1:-30}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(wire scenario model tree)
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Cdebug-assertions -Coverflow-checks"
# an explicit target, so that the flags reach the targets only (not build
# scripts and proc macros)
triple=$(rustc -vV | sed -n "s/^host: //p")
cargo build --release --locked --quiet --bins --target "$triple"
seed() {
    local dir=corpus/$1
    shift
    mkdir -p "$dir"
    for f in "$@"; do cp -n "$f" "$dir/" 2>/dev/null || true; done
}
seed scenario ../scenarios/*.toml ../scenarios/examples/*.toml ../examples/docking/*.toml
seed model ../scenarios/models/*.json ../examples/docking/*.json
seed tree ../scenarios/trees/*.xml ../examples/docking/*.xml
seed wire
mkdir -p artifacts
for t in "${targets[@]}"; do
    case $budget in
        runs=*) limit=(-runs="${budget#runs=}") ;;
        *) limit=(-max_total_time="$budget") ;;
    esac
    echo "== fuzz $t (${limit[*]})"
    ./target/"$triple"/release/"$t" "${limit[@]}" -artifact_prefix=artifacts/"$t"- -print_final_stats=1 corpus/"$t" 2>&1 |
        grep -E "^(#[0-9]+ +DONE|stat::number_of_executed_units|stat::average_exec_per_sec|==[0-9]+== ERROR|SUMMARY|Done [0-9]+ runs)" || true
    test -z "$(ls artifacts/"$t"-* 2>/dev/null)" || { echo "fuzz $t: a crash, see fuzz/artifacts"; exit 1; }
done
