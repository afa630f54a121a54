"""Cost of the closed-loop requirement experiments (sizing.bench.duty) in verification (not a timed test).

Verifies batches of UT-SEA-like candidates (parameters perturbed +-20 %) with
``sizing.bench.verify`` as the knee study does: once with the study's usual
experiments, once adding the closed-loop requirements of ``studies/ut_sea_knee.toml``
(the knee gait trajectory, 15 Hz at 17.5 N·m, a 15 rad/s impact, the 1 Hz impedance),
and times each new experiment on its own. Prints designs per second and seconds per
design. Best of ``--repeat`` runs; say the machine's load beside the figures (``uptime``).

Run:  .venv/bin/python benchmarks/bench_requirements.py [--batches 50,500] [--repeat 2]
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path

import numpy as np

import sizing.bench as bench
from sizing.bench import duty, experiments as ex
from sizing.design import Requirements
from sizing.study import load_study, verify as ver

from bench_simulation import perturbed_batch  # the same UT-SEA-like batch, at a study's timing

ROOT = Path(__file__).resolve().parents[1]


def best_of(fn, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batches", default="50,500")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    study = load_study(ROOT / "studies" / "ut_sea_knee.toml")
    req_cl = ver.bench_requirements(study)
    req_plain = Requirements(peak_torque=req_cl.peak_torque, peak_speed=req_cl.peak_speed, range=req_cl.range)
    added = ver.closed_loop_experiments(study)
    print(f"load average {os.getloadavg()[0]:.2f}; closed-loop experiments: {', '.join(added)}")
    for n in (int(b) for b in args.batches.split(",")):
        p = perturbed_batch(n)
        bench.verify(p.take(np.arange(min(n, 4))), req_cl, experiments=ver.EXPERIMENTS + added)  # compile, warm up
        t0 = best_of(lambda: bench.verify(p, req_plain, experiments=ver.EXPERIMENTS), args.repeat)
        t1 = best_of(lambda: bench.verify(p, req_cl, experiments=ver.EXPERIMENTS + added), args.repeat)
        _, c_full, _ = ex.controllers(p)
        traj = duty.Trajectory.from_samples(*req_cl.trajectory)
        each = {
            "trajectory": lambda: duty.trajectory(p, c_full, traj, tracking_tol=req_cl.max_tracking_error),
            "large-signal": lambda: duty.large_signal(p, c_full, req_cl.bandwidth_amplitude,
                                                      required_hz=req_cl.force_bandwidth),
            "impact": lambda: duty.impact(p, c_full, req_cl.impact_speed, span=req_cl.range),
            "impedance": lambda: duty.output_impedance(p, c_full),
        }
        print(f"batch {n}: verify {n / t0:.1f} designs/s ({t0 / n * 1e3:.1f} ms/design) without, "
              f"{n / t1:.1f} designs/s ({t1 / n * 1e3:.1f} ms/design) with the closed-loop requirements "
              f"(+{(t1 / t0 - 1) * 100:.0f} %)")
        for name, fn in each.items():
            t = best_of(fn, args.repeat)
            print(f"  {name:13s} {t / n * 1e3:7.2f} ms/design")
    print(f"load average {os.getloadavg()[0]:.2f}; tracking bound {math.degrees(req_cl.max_tracking_error):g} deg")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
