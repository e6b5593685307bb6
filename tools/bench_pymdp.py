#!/usr/bin/env python3
"""Decision time of `iibt infer` against pymdp 0.0.7.1 on the same model files.

Times pymdp's control.update_posterior_policies (the policy posterior, the
part of a decision that depends on the policies; pymdp has no F there, which
is policy independent) and `iibt infer --repeat N --json` (seconds per
decision, parsing excluded) on:
  (a) scenarios/models/manipulation-stage1.json
  (b) the 7x7 navigation model written by `cargo run --release -p iibt
      --example bench_models -- DIR`
and prints a markdown table with the ratio. Both run on one core, in one run.

Usage: tools/bench_pymdp.py [--iibt target/release/iibt] [--dir target/bench-models]
"""
import argparse
import json
import os
import platform
import subprocess
import sys
import time

try:
    import numpy as np
    import pymdp
    from pymdp import control, utils
except ImportError as e:  # a setup problem: say which module is missing and how to set up
    sys.exit(f"cannot import {e.name or 'pymdp'} ({e}): set up the references with\n"
             "  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt\n"
             "and run this script with target/ci-venv/bin/python (bash .ci/run does both)")


def load(path):
    with open(path) as fh:
        m = json.load(fh)
    ns = [len(f["states"]) for f in m["factors"]]
    names = [f["name"] for f in m["factors"]]
    actions = [list(f["B"].keys()) for f in m["factors"]]
    B = utils.obj_array(len(ns))
    for k, f in enumerate(m["factors"]):
        B[k] = np.stack([np.array(t["data"]).reshape(t["shape"]) for t in f["B"].values()], axis=2)
    A = utils.obj_array(len(m["modalities"]))
    C = utils.obj_array(len(m["modalities"]))
    for k, mod in enumerate(m["modalities"]):
        a = np.array(mod["A"]["data"]).reshape(mod["A"]["shape"])
        fs = [names.index(f) for f in mod["factors"]]
        # pymdp 0.0.7 wants A over every factor: broadcast over the others,
        # with the modality's factors in model order
        a = np.moveaxis(a, list(range(1, len(fs) + 1)), [1 + sorted(fs).index(f) for f in fs])
        shape = [a.shape[0]] + [ns[f] if f in fs else 1 for f in range(len(ns))]
        A[k] = np.broadcast_to(a.reshape(shape), [a.shape[0]] + ns).copy()
        C[k] = np.array(mod.get("C", [0.0] * a.shape[0]), dtype=float)
    qs = utils.obj_array(len(ns))
    for k, f in enumerate(m["factors"]):
        qs[k] = np.array(f.get("belief", f.get("D", [1.0 / ns[k]] * ns[k])), dtype=float)
    policies = [np.array([[actions[f].index(a) for f, a in enumerate(step)] for step in p["steps"]]) for p in m["policies"]]
    E = np.array(m["E"], dtype=float) / sum(m["E"]) if "E" in m else None
    return qs, A, B, C, policies, E, float(m.get("gamma", 1.0))


def time_pymdp(path, min_seconds=3.0):
    qs, A, B, C, policies, E, gamma = load(path)
    n, start = 0, time.perf_counter()
    while True:
        control.update_posterior_policies(qs, A, B, C, policies, E=E, gamma=gamma)
        n += 1
        elapsed = time.perf_counter() - start
        if elapsed >= min_seconds and n >= 3:
            return elapsed / n, n


def time_iibt(binary, path, seconds_hint):
    repeat = max(100, int(2.0 / max(seconds_hint, 1e-7)))
    out = subprocess.run([binary, "infer", "--model", path, "--json", "--repeat", str(repeat)], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)["seconds_per_decision"], repeat


def fmt(s):
    return f"{s * 1e6:,.1f} µs" if s < 1e-3 else f"{s * 1e3:,.2f} ms"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iibt", default="target/release/iibt")
    ap.add_argument("--dir", default="target/bench-models")
    args = ap.parse_args()
    nav = os.path.join(args.dir, "navigation-7x7.json")
    if not os.path.exists(nav):
        sys.exit(f"{nav} is missing: cargo run --release -p iibt --example bench_models -- {args.dir}")
    cases = [("(a) manipulation, 2 x 4 states, 16 policies x 1 step", "scenarios/models/manipulation-stage1.json"),
             ("(b) navigation 7x7, 2 x 49 states, 16 policies x 9 steps", nav)]
    print(f"pymdp {getattr(pymdp, '__version__', '0.0.7.1')}, numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}")
    print()
    print("| model | pymdp | iibt | ratio |")
    print("|---|---:|---:|---:|")
    for label, path in cases:
        p, pn = time_pymdp(path)
        ours, on = time_iibt(args.iibt, path, p / 1e4)
        print(f"| {label} | {fmt(p)} ({pn} runs) | {fmt(ours)} ({on} runs) | {p / ours:,.0f}x |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
