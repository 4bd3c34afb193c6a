"""A/B of synthesize_multifinger (3 fingers, mu = 0.5) between two graspopt checkouts: time and best margin.

Each side runs in child processes (alternating, two rounds), seeds 0..3 on three bundled meshes after a
warm-up call (first-use indexes built); prints medians of the times and the mean best margin.

    python benchmarks/bench_multifinger_ab.py ../graspopt-old .
"""
import json, os, subprocess, sys, numpy as np
code = r'''
import sys, time, json, warnings, numpy as np
warnings.simplefilter("ignore")
sys.path.insert(0, ".")
import graspopt as go
out = {}
for name in ("ycb_003_cracker_box", "tm_fuze", "pb_toys_cylinder"):
    obj = go.ObjectMesh.load(f"problems/meshes/{name}.obj")
    go.synthesize_multifinger(obj, 3, mu=0.5, seed=0)
    ts = []; ms = []
    for seed in range(int(sys.argv[1])):
        t = time.perf_counter(); r = go.synthesize_multifinger(obj, 3, mu=0.5, seed=seed); ts.append(time.perf_counter() - t)
        ms.append(float(r.grasps[0].scores.get("margin", float("nan"))) if r.grasps else float("nan"))
    out[name] = (ts, ms)
print(json.dumps(out))
'''
roots = {"A": os.path.abspath(sys.argv[1]), "B": os.path.abspath(sys.argv[2])}
res = {k: {} for k in roots}
for rep in range(2):
    for name, root in roots.items():
        r = subprocess.run([sys.executable, "-c", code, "4"], cwd=root, capture_output=True, text=True, env=dict(os.environ, PYTHONPATH=root))
        if r.returncode: print(r.stderr[-2000:]); sys.exit(1)
        d = json.loads(r.stdout.strip().splitlines()[-1])
        for m, (ts, ms) in d.items():
            res[name].setdefault(m, ([], []))
            res[name][m][0].extend(ts); res[name][m][1].extend(ms)
for m in res["A"]:
    a, b = np.median(res["A"][m][0]), np.median(res["B"][m][0])
    print(f"{m}: A {a:.3f} s, B {b:.3f} s, B/A {b/a:.2f}; mean best score A {np.nanmean(res['A'][m][1]):.4f} B {np.nanmean(res['B'][m][1]):.4f}")
