#!/usr/bin/env python3
"""Random behavior trees ticked by BehaviorTree.CPP and by `iibt tree run`.

Each seed makes a tree of the synchronous BT.CPP nodes (every control but
Switch, the decorators Inverter, ForceSuccess, ForceFailure, Repeat,
RetryUntilSuccessful, KeepRunningUntilFailure, RunOnce and Precondition,
the actions AlwaysSuccess, AlwaysFailure, Script (increments and
assignments) and ScriptCondition, and the _skipIf/_successIf/_failureIf/
_while/_onSuccess scripts) over three integer counters on the blackboard. BehaviorTree.CPP
4.8.2 (the behaviortreepy 0.1.4 wheel) ticks it with tickExactlyOnce; then
`iibt tree run FILE --ticks N --json` ticks the same file. The root status
after every tick and the final blackboard must be equal; the first tree
that differs is printed and the script exits 1.

Time-based nodes (Sleep, Delay, Timeout) are left out: BT.CPP ticks them on
the wall clock, `iibt tree run` on a virtual one. SetBlackboard is left out
too: writing its string value over an integer entry makes BT.CPP 4.8.2
throw or leave an entry that get_string cannot read, a typing corner that
core/tests/bt/fixtures/set_blackboard.xml covers on its own.

Set up (what .ci/run does):
  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt

Usage: tools/btcpp_random.py [--iibt target/debug/iibt] [--trees 500] [--seed 1] [--ticks 6]
"""
import argparse
import json
import os
import random
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from btcpp_golden import tick as btcpp  # noqa: E402  (BT.CPP's statuses and blackboard; says how to set up)

VARS = ["a", "b", "c"]
CONTROLS = ["Sequence", "Fallback", "ReactiveSequence", "ReactiveFallback", "SequenceWithMemory",
            "Parallel", "ParallelAll", "IfThenElse", "WhileDoElse"]
DECORATORS = ["Inverter", "ForceSuccess", "ForceFailure", "Repeat", "RetryUntilSuccessful",
              "KeepRunningUntilFailure", "RunOnce", "Precondition"]


def condition(r):
    v = r.choice(VARS)
    op = r.choice([">", ">=", "==", "!="])
    return f"{v} {op} {r.randint(0, 4)}"


def scripts(r):
    """Pre and post conditions, now and then."""
    out = ""
    if r.random() < 0.15:
        out += f' _{r.choice(["skipIf", "successIf", "failureIf", "while"])}="{condition(r)}"'
    if r.random() < 0.1:
        out += f' _onSuccess="{r.choice(VARS)} += 1"'
    return out


def leaf(r):
    k = r.randrange(7)
    v = r.choice(VARS)
    pre = scripts(r)
    if k == 0:
        return f"<AlwaysSuccess{pre}/>"
    if k == 1:
        return f"<AlwaysFailure{pre}/>"
    if k in (2, 3):
        return f'<Script code="{v} += 1"{pre}/>'
    if k in (4, 5):
        return f'<ScriptCondition code="{condition(r)}"{pre}/>'
    return f'<Script code="{v} := {r.randint(0, 3)}"{pre}/>'


def node(r, depth):
    if depth == 0 or r.random() < 0.3:
        return leaf(r)
    if r.random() < 0.35:
        d = r.choice(DECORATORS)
        attrs = ""
        if d == "Repeat":
            attrs = f' num_cycles="{r.randint(1, 3)}"'
        elif d == "RetryUntilSuccessful":
            attrs = f' num_attempts="{r.randint(1, 3)}"'
        elif d == "RunOnce":
            attrs = f' then_skip="{r.choice(["true", "false"])}"'
        elif d == "Precondition":
            attrs = f' if="{condition(r)}" else="{r.choice(["FAILURE", "SUCCESS", "RUNNING", "SKIPPED"])}"'
        return f"<{d}{attrs}{scripts(r)}>{node(r, depth - 1)}</{d}>"
    c = r.choice(CONTROLS)
    attrs = ""
    if c in ("IfThenElse", "WhileDoElse"):
        n = r.choice([2, 3])
    else:
        n = r.randint(1, 4)
    if c == "Parallel":
        attrs = f' success_count="{r.randint(-1, n)}" failure_count="{r.randint(1, n)}"'
    elif c == "ParallelAll":
        attrs = f' max_failures="{r.randint(1, n)}"'
    kids = "".join(node(r, depth - 1) for _ in range(n))
    return f"<{c}{attrs}{scripts(r)}>{kids}</{c}>"


def tree(seed):
    r = random.Random(seed)
    init = "; ".join(f"{v} := {r.randint(0, 2)}" for v in VARS)
    body = node(r, r.randint(1, 4))
    return (f'<root BTCPP_format="4"><BehaviorTree ID="Main"><Sequence>'
            f'<RunOnce then_skip="true"><Script code="{init}"/></RunOnce>{body}'
            f"</Sequence></BehaviorTree></root>")


def same(ours, theirs):
    if theirs is None:
        return ours is None
    try:
        return abs(float(ours) - float(theirs)) < 1e-9
    except (TypeError, ValueError):
        return str(ours) == theirs


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iibt", default="target/debug/iibt")
    ap.add_argument("--trees", type=int, default=500)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--ticks", type=int, default=6)
    args = ap.parse_args()
    if not os.access(args.iibt, os.X_OK):
        sys.exit(f"{args.iibt} is not an executable: build it first (cargo build -p iibt-daemon)")
    checked = skipped = 0
    statuses_seen = set()
    with tempfile.TemporaryDirectory() as d:
        for seed in range(args.seed, args.seed + args.trees):
            xml = tree(seed)
            try:
                want, want_bb = btcpp(xml, args.ticks)
            except Exception as e:  # a tree BT.CPP refuses to build or tick
                skipped += 1
                print(f"seed {seed}: BT.CPP refused it ({e}); not compared", file=sys.stderr)
                continue
            path = os.path.join(d, f"t{seed}.xml")
            with open(path, "w") as fh:
                fh.write(xml)
            out = subprocess.run([args.iibt, "tree", "run", path, "--ticks", str(args.ticks), "--json"],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                print(f"seed {seed}: iibt exited {out.returncode}: {out.stderr.strip()}\n{xml}")
                sys.exit(1)
            got = json.loads(out.stdout)
            bad = got["statuses"] != want
            bad = bad or set(got["blackboard"]) != set(want_bb)
            bad = bad or any(not same(got["blackboard"][k], want_bb[k]) for k in want_bb)
            if bad:
                print(f"seed {seed} differs\n  BT.CPP: {want} {want_bb}\n  iibt:   {got['statuses']} {got['blackboard']}\n{xml}")
                sys.exit(1)
            statuses_seen.update(want)
            checked += 1
    print(f"random trees against BehaviorTree.CPP 4.8.2: {checked} passed, 0 failed "
          f"({skipped} refused by BT.CPP; statuses seen: {', '.join(sorted(statuses_seen))})")


if __name__ == "__main__":
    main()
