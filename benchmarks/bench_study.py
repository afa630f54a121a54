"""Benchmark of the sizing study pipeline (not a test: run by hand).

    .venv/bin/python benchmarks/bench_study.py              # scaling 1k/10k/100k + the full UT-SEA study
    .venv/bin/python benchmarks/bench_study.py --skip-full  # scaling only
    .venv/bin/python benchmarks/bench_study.py --verify-scaling  # scaling with closed-loop verification too

Reports wall time per stage and peak memory (this process, and its whole process tree
including the verification workers, sampled every 0.2 s)
for studies of about 1 000, 10 000 and 100 000 combinations derived from
``studies/ut_sea_knee.toml`` (more or fewer motors and bus voltages), and for the
UT-SEA study itself with every survivor verified in closed loop (the target: under
5 minutes and 4 GB on the 2-core development machine).
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sizing.study import run_study  # noqa: E402
from sizing.study.spec import load_study  # noqa: E402

KNEE = ROOT / "studies" / "ut_sea_knee.toml"


def peak_rss_mb():
    """Peak resident memory of this process [MB] and the peak of its whole process tree [MB]."""
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return own, TREE.peak_mb


def _tree_rss_mb(root):
    """Resident memory of ``root`` and all its descendants now [MB] (Linux /proc)."""
    parent, rss = {}, {}
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            parent[int(d.name)] = int(fields[1])
            rss[int(d.name)] = int(fields[21]) * resource.getpagesize() / 2**20
        except (OSError, IndexError, ValueError):
            continue
    tree, frontier = {root}, [root]
    while frontier:
        p = frontier.pop()
        kids = [c for c, pp in parent.items() if pp == p and c not in tree]
        tree.update(kids)
        frontier.extend(kids)
    return sum(rss.get(p, 0.0) for p in tree)


class _TreeSampler:
    """Samples the process tree's resident memory every 0.2 s in a thread; keeps the peak."""

    def __init__(self):
        import os
        import threading
        self.peak_mb = 0.0
        self._pid = os.getpid()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self):
        while True:
            try:
                self.peak_mb = max(self.peak_mb, _tree_rss_mb(self._pid))
            except Exception:  # noqa: BLE001 - a sampling glitch must not stop the benchmark
                pass
            time.sleep(0.2)


TREE = None


def variant(target):
    """The knee study's data with about ``target`` combinations (motor subset, bus voltages)."""
    raw = tomllib.loads(KNEE.read_text())
    study = load_study(KNEE)
    keys = list(study.design.motors["key"])
    keys.remove("MM_305015")
    keys = ["MM_305015"] + keys
    d = study.design
    per_motor_voltage = (len(d.drives) * len(d.inductors) * len(d.ballscrews) * len(d.springs)
                         * len(d.arrangements))
    voltages = [48, 80] if target <= 60000 else [24, 36, 48, 60, 80, 100]
    n_motors = max(1, min(len(keys), round(target / (per_motor_voltage * len(voltages)))))
    raw["design"]["motors"] = keys[:n_motors]
    raw["design"]["bus_voltages"] = voltages
    raw["study"]["name"] = f"bench_{target}"
    return raw


def run(raw_or_path, verify, label):
    overrides = [] if verify else ["study.verify=false"]
    t0 = time.perf_counter()
    df, s = run_study(raw_or_path, overrides=overrides, progress=False)
    wall = time.perf_counter() - t0
    own, kids = peak_rss_mb()
    t = s["timing_s"]
    c = s["counts"]
    print(f"{label:>14} | {c['combinations']:>7} comb | screened {c['screened']:>5} | optimised "
          f"{c['optimised']:>5} | verified {c['verified']:>5} | feasible {c['feasible']:>4} | "
          f"enum {t['enumerate']:6.2f} s  screen {t['screen']:6.2f} s  optimise {t['optimise']:6.2f} s  "
          f"verify {t.get('verify', 0.0):7.2f} s  record {t.get('record', 0.0):5.2f} s  "
          f"total {wall:7.2f} s | peak RSS {own:6.0f} MB (process tree {kids:5.0f} MB)", flush=True)
    return dict(label=label, wall_s=wall, timing_s=t, counts=c, peak_rss_mb=own, tree_peak_rss_mb=kids,
                best=s["best"])


def gp_solvers(n_one=20):
    """Time the batch log-space GP against one cvxpy DGP solve (gp=True) per combination."""
    import numpy as np

    from sizing.study import optimise as opt
    from sizing.study.enumerate import enumerate_combinations
    from sizing.study.screen import screen
    study = load_study(KNEE)
    combos = enumerate_combinations(study)
    sub = combos.take(screen(combos, study).passed)
    fits = opt.linkage_fits(study, opt.beta_segments(study)[1])
    gp = opt.build_gp(sub, study, "min_mass", fits=fits)
    t0 = time.perf_counter()
    x, slack, _ = opt.solve_batch(gp)
    t_batch = time.perf_counter() - t0
    t0 = time.perf_counter()
    agree = 0
    for i in range(min(n_one, sub.n)):  # the per-combination alternative, for the measurement only
        x1, _, status = opt.solve_one_dgp(gp, i)
        if status == "optimal" and slack[i] <= opt.SLACK_TOL:
            agree += int(np.allclose(np.log(x1), np.log(x[i]), atol=1e-3))
        elif status != "optimal" and slack[i] > opt.SLACK_TOL:
            agree += 1
    t_one = (time.perf_counter() - t0) / min(n_one, sub.n)
    chunks = {}
    for chunk in (100, 250, 1000, sub.n):  # cost of the batch against the chunk size
        t0 = time.perf_counter()
        opt.solve_batch(gp, chunk=chunk)
        chunks[chunk] = time.perf_counter() - t0
    print("GP batch time by chunk size: " + ", ".join(f"{k}: {v:.2f} s" for k, v in chunks.items()))
    print(f"GP, {sub.n} combinations, one beta segment: batch {t_batch:.2f} s "
          f"({1e3 * t_batch / sub.n:.2f} ms each) vs one DGP per combination {1e3 * t_one:.1f} ms each "
          f"(agree on {agree}/{min(n_one, sub.n)})", flush=True)
    return dict(n=sub.n, batch_s=t_batch, one_dgp_s=t_one, agree=agree, chunks_s=chunks)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-full", action="store_true", help="skip the full UT-SEA study with verification")
    ap.add_argument("--verify-scaling", action="store_true", help="verify in closed loop in the scaling runs")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    global TREE
    TREE = _TreeSampler()
    rows = [gp_solvers()]
    print("scaling (closed-loop verification "
          f"{'on' if args.verify_scaling else 'off'}):")
    for target in (1000, 10000, 100000):
        rows.append(run(variant(target), args.verify_scaling, f"~{target}"))
    if not args.skip_full:
        print("the UT-SEA study, every survivor verified in closed loop:")
        rows.append(run(KNEE, True, "ut_sea_knee"))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2, default=str))


if __name__ == "__main__":
    main()
