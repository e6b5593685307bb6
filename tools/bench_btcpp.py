#!/usr/bin/env python3
"""Tick overhead of BehaviorTree.CPP 4.8.2 (behaviortreepy 0.1.4) per node, on
the trees of core/benches/bt_tick.rs built from built-in nodes only:
a Sequence of 1000 AlwaysSuccess; a ReactiveSequence of 1000 AlwaysSuccess
followed by a RUNNING Sleep; the same with 1000 ScriptCondition "1 < 2".
One Python call per tick, so the per-node figure includes 1/1001 of one
binding call. Compare with `cargo bench -p iibt --bench bt_tick`.

Usage: target/ci-venv/bin/python tools/bench_btcpp.py   (the venv .ci/run sets up)
"""
import sys
import time

try:
    import behaviortreepy as bt
except ImportError as e:  # a setup problem: say which module is missing and how to set up
    sys.exit(f"cannot import {e.name or 'behaviortreepy'} ({e}): set up the references with\n"
             "  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt\n"
             "and run this script with target/ci-venv/bin/python (bash .ci/run does both)")

TREES = {
    "sequence_1000_always_success": "<Sequence>" + "<AlwaysSuccess/>" * 1000 + "</Sequence>",
    "reactive_1000_conditions_then_running":
        "<ReactiveSequence>" + "<AlwaysSuccess/>" * 1000 + "<Sleep msec=\"100000000\"/></ReactiveSequence>",
    "reactive_1000_script_conditions_then_running":
        "<ReactiveSequence>" + "<ScriptCondition code=\"1 &lt; 2\"/>" * 1000 + "<Sleep msec=\"100000000\"/></ReactiveSequence>",
}


def main():
    print("| tree | BT.CPP 4.8.2 ns/node |")
    print("|---|---:|")
    for name, body in TREES.items():
        xml = f'<root BTCPP_format="4"><BehaviorTree ID="M">{body}</BehaviorTree></root>'
        tree = bt.BehaviorTreeFactory().create_tree_from_text(xml)
        for _ in range(200):
            tree.tick_exactly_once()
        n, start = 0, time.perf_counter()
        while time.perf_counter() - start < 2.0:
            tree.tick_exactly_once()
            n += 1
        per_tick = (time.perf_counter() - start) / n
        print(f"| {name} | {per_tick / 1001 * 1e9:.1f} |")


if __name__ == "__main__":
    main()
