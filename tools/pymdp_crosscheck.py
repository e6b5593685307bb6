#!/usr/bin/env python3
"""Cross-check `iibt infer` against pymdp 0.0.7.1 on generated models.

For each seed: a random model (1-3 factors of 2-6 states, 1-3 actions each,
policies of 1-4 steps, random E and gamma, every modality on its own set of
factors: pymdp 0.0.7 scores information gain jointly over modalities, which
equals our per-modality sum only when no two modalities share a factor).
It writes the model file, runs `iibt infer --json` on it, and compares:

- the posterior over policies with pymdp's control.update_posterior_policies
  (within 1e-6);
- G with minus pymdp's G (pymdp returns the negative EFE), up to one offset
  per model: pymdp's spm_MDP_G takes ln(p + e^-16), not ln(max(p, 1e-16)),
  which adds about 1.1e-7 per outcome and step to every policy alike (it
  cancels in the posterior). G - min(G) must agree within 1e-6, and the
  offset is printed;
- with --update-beliefs, the posterior over states with pymdp's
  inference.update_posterior_states (within 1e-6).

Set up (what .ci/run does):
  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt

Usage: tools/pymdp_crosscheck.py [--iibt target/debug/iibt] [--models 60] [--seed 1]
Exit 0 when every model agrees, 1 otherwise.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    from pymdp import control, inference, utils
except ImportError as e:  # a setup problem: say which module is missing and how to set up
    sys.exit(f"cannot import {e.name or 'pymdp'} ({e}): set up the references with\n"
             "  python3 -m venv target/ci-venv && target/ci-venv/bin/pip install --no-deps -r tools/requirements.txt\n"
             "and run this script with target/ci-venv/bin/python (bash .ci/run does both)")

TOL = 1e-6


def dist(rng, n, sparse=False):
    p = rng.random(n) + 0.05
    if sparse and n > 2:
        p[rng.random(n) < 0.3] = 0.0
        if p.sum() == 0:
            p[0] = 1.0
    return p / p.sum()


def columns(rng, rows, cols):
    return np.stack([dist(rng, rows) for _ in range(cols)], axis=1)


def tensor(arr):
    return {"shape": list(arr.shape), "data": [float(x) for x in arr.ravel()]}


def make_model(rng):
    nf = int(rng.integers(1, 4))
    ns = [int(rng.integers(2, 7)) for _ in range(nf)]
    na = [int(rng.integers(1, 4)) for _ in range(nf)]
    # B[f][next, current, action]
    B = [np.stack([columns(rng, ns[f], ns[f]) for _ in range(na[f])], axis=2) for f in range(nf)]
    # partition the factors into modality groups (disjoint factor sets)
    order = list(rng.permutation(nf))
    groups = []
    while order:
        k = int(rng.integers(1, min(2, len(order)) + 1))
        groups.append(sorted(int(f) for f in order[:k]))
        order = order[k:]
    mods = []
    for g in groups:  # one modality per group: no two modalities share a factor
        no = int(rng.integers(2, 6))
        a = columns(rng, no, int(np.prod([ns[f] for f in g]))).reshape([no] + [ns[f] for f in g])
        mods.append((g, a, rng.normal(0, 1.5, no), int(rng.integers(0, no))))
    beliefs = [dist(rng, ns[f], sparse=True) for f in range(nf)]
    n_steps = int(rng.integers(1, 5))
    n_pol = int(rng.integers(2, 9))
    policies = [rng.integers(0, na, size=(n_steps, nf)) for _ in range(n_pol)]
    E = dist(rng, n_pol)
    gamma = float(rng.uniform(0.2, 4.0))
    return ns, na, B, mods, beliefs, policies, E, gamma


def model_json(ns, na, B, mods, beliefs, policies, E, gamma):
    factors = []
    for f in range(len(ns)):
        factors.append({
            "name": f"f{f}",
            "states": [f"s{s}" for s in range(ns[f])],
            "belief": [float(x) for x in beliefs[f]],
            "B": {f"a{u}": tensor(B[f][:, :, u]) for u in range(na[f])},
        })
    modalities = []
    for m, (g, a, c, o) in enumerate(mods):
        modalities.append({"name": f"m{m}", "factors": [f"f{f}" for f in g], "A": tensor(a),
                           "C": [float(x) for x in c], "observation": o})
    pols = [{"name": f"pi{k}", "steps": [[f"a{int(u)}" for u in step] for step in p]} for k, p in enumerate(policies)]
    return {"factors": factors, "modalities": modalities, "policies": pols,
            "E": [float(x) for x in E], "gamma": gamma, "efe": "standard"}


def full_a(ns, g, a):
    """Expand A over the modality's factors to pymdp's A over all factors."""
    nf = len(ns)
    shape = [a.shape[0]] + [ns[f] if f in g else 1 for f in range(nf)]
    return np.broadcast_to(a.reshape(shape), [a.shape[0]] + ns).copy()


def pymdp_reference(ns, na, B, mods, beliefs, policies, E, gamma):
    A = utils.obj_array(len(mods))
    C = utils.obj_array(len(mods))
    for m, (g, a, c, _) in enumerate(mods):
        A[m] = full_a(ns, g, a)
        C[m] = np.array(c)
    Bo = utils.obj_array(len(ns))
    for f in range(len(ns)):
        Bo[f] = B[f]
    qs = utils.obj_array(len(ns))
    for f in range(len(ns)):
        qs[f] = np.array(beliefs[f])
    q_pi, neg_g = control.update_posterior_policies(qs, A, Bo, C, policies, E=np.array(E), gamma=gamma)
    obs = tuple(int(o) for (_, _, _, o) in mods)
    prior = utils.obj_array(len(ns))
    for f in range(len(ns)):
        prior[f] = np.array(beliefs[f])
    post = inference.update_posterior_states(A, obs, prior=prior)
    return np.ravel(q_pi), -np.ravel(neg_g), [np.ravel(post[f]) for f in range(len(ns))]


def run_iibt(binary, path, *extra):
    out = subprocess.run([binary, "infer", "--model", path, "--json", *extra], capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"iibt failed on {path}: {out.stderr.strip()}")
    return json.loads(out.stdout)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--iibt", default=os.environ.get("IIBT", "target/debug/iibt"))
    ap.add_argument("--models", type=int, default=60)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    worst_q = worst_g = worst_s = worst_offset = 0.0
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.models):
            rng = np.random.default_rng(args.seed * 1000 + k)
            parts = make_model(rng)
            path = os.path.join(tmp, f"model{k}.json")
            with open(path, "w") as fh:
                json.dump(model_json(*parts), fh)
            q_ref, g_ref, s_ref = pymdp_reference(*parts)
            ours = run_iibt(args.iibt, path)
            ours_states = run_iibt(args.iibt, path, "--update-beliefs")
            dq = float(np.max(np.abs(np.array(ours["posterior"]) - q_ref)))
            g_ours = np.array(ours["G"])
            dg = float(np.max(np.abs((g_ours - g_ours.min()) - (g_ref - g_ref.min()))))
            worst_offset = max(worst_offset, float(np.max(np.abs(g_ours - g_ref))))
            ds = max(float(np.max(np.abs(np.array(ours_states["beliefs"][f"f{f}"]) - s_ref[f]))) for f in range(len(parts[0])))
            worst_q, worst_g, worst_s = max(worst_q, dq), max(worst_g, dg), max(worst_s, ds)
            shape = f"factors {parts[0]}, modalities {[g for g, *_ in parts[3]]}, {len(parts[5])} policies x {parts[5][0].shape[0]} steps"
            if dq > TOL or dg > TOL or ds > TOL:
                failures += 1
                print(f"model {k} ({shape}): |dQ| {dq:.2e} |dG| {dg:.2e} |ds| {ds:.2e}  DISAGREE")
    print(f"pymdp cross-check: {args.models} models, max |dQ(pi)| {worst_q:.2e}, max |d(G - min G)| {worst_g:.2e}, "
          f"max |d beliefs| {worst_s:.2e} (tolerance {TOL:g}); max |dG| {worst_offset:.2e} (pymdp's e^-16 offset)")
    print(f"{args.models - failures} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
