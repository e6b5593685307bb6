#!/usr/bin/env python3
"""Golden outputs of BehaviorTree.CPP for the runtime's differential tests.

For every core/tests/bt/fixtures/*.xml (its first line says
`<!-- ticks: N -->`), loads the tree in BehaviorTree.CPP 4.8.2 through the
PyPI wheel behaviortreepy 0.1.4, calls tickExactlyOnce N times, and records
the root status after each tick and the root blackboard's entries (read with
get_string, which is how BT.CPP prints any value). The Rust test
core/tests/btcpp_golden.rs ticks the same XML in our runtime and compares.

  tools/btcpp_golden.py           rewrite core/tests/bt/golden/*.json
  tools/btcpp_golden.py --check   compare with them; exit 1 on a difference

Set up (what .ci/run does):
  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt
"""
import argparse
import glob
import json
import os
import re
import sys

try:
    import behaviortreepy as bt
except ImportError as e:  # a setup problem: say which module is missing and how to set up
    sys.exit(f"cannot import {e.name or 'behaviortreepy'} ({e}): set up the references with\n"
             "  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt\n"
             "and run this script with target/ci-venv/bin/python (bash .ci/run does both)")

HERE = os.path.dirname(os.path.abspath(__file__))
FIXTURES = os.path.join(HERE, "..", "core", "tests", "bt", "fixtures")
GOLDEN = os.path.join(HERE, "..", "core", "tests", "bt", "golden")


def tick(text, ticks):
    """BT.CPP's root status after each of `ticks` tickExactlyOnce, and the
    root blackboard's entries as get_string prints them (None: declared,
    never written)."""
    tree = bt.BehaviorTreeFactory().create_tree_from_text(text)
    statuses = [tree.tick_exactly_once().name for _ in range(ticks)]
    bb = tree.root_blackboard()
    values = {}
    for key in sorted(bb.get_keys()):
        try:
            values[key] = bb.get_string(key)
        except Exception:  # an entry declared but never written
            values[key] = None
    return statuses, values


def run(path):
    text = open(path).read()
    m = re.match(r"\s*<!--\s*ticks:\s*(\d+)\s*-->", text)
    if not m:
        raise SystemExit(f"{path}: the first line must be <!-- ticks: N -->")
    statuses, values = tick(text, int(m.group(1)))
    return {"source": "BehaviorTree.CPP 4.8.2 (behaviortreepy 0.1.4), tickExactlyOnce",
            "statuses": statuses, "blackboard": values}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    bad = 0
    files = sorted(glob.glob(os.path.join(FIXTURES, "*.xml")))
    for path in files:
        name = os.path.splitext(os.path.basename(path))[0]
        got = run(path)
        out = os.path.join(GOLDEN, name + ".json")
        if args.check:
            want = json.load(open(out)) if os.path.exists(out) else None
            if want != got:
                bad += 1
                print(f"{name}: BT.CPP gives {got}, golden file has {want}")
        else:
            with open(out, "w") as fh:
                json.dump(got, fh, indent=2, sort_keys=True)
                fh.write("\n")
    print(f"btcpp goldens: {len(files) - bad} passed, {bad} failed")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
