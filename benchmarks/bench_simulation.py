"""Throughput of the virtual test bench (not a timed test).

A *candidate-step* is one candidate advanced by one 1 ms control period,
including the RK4 plant sub-steps, the controller update and the on-the-fly
metrics. Reported for batches of 1, 100, 1000 and 10000 UT-SEA-like
candidates (parameters perturbed +-20 %, gains by the rule for each), for the
locked-output force response (full controller) and the free-arm swing
(position controller), and for the same experiments done per candidate with
``scipy.integrate.solve_ivp`` (RK45, rtol 1e-6, one call per control period:
what an engineer would write), measured on a few candidates and extrapolated.
The batch stepper runs on each plant backend asked for (``numba``: the compiled
kernels of sizing.bench.kernels, the default; ``numpy``: the NumPy plant), best
of ``--repeat`` runs.

Run:  .venv/bin/python benchmarks/bench_simulation.py [--steps 300] [--batches 1,100,1000,10000]
      [--backends numba,numpy] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import resource
import time
import tracemalloc
from dataclasses import replace
from pathlib import Path

import numpy as np

from sizing.bench import experiments as ex
from sizing.bench import kernels
from sizing.bench.control import design_controller
from sizing.bench.reference import SolveIvpIntegrator
from sizing.bench.simulate import simulate
from sizing.design import load_design, plant_parameters

ROOT = Path(__file__).resolve().parents[1]


def perturbed_batch(n, seed=0, delay=float("nan")):
    """n UT-SEA-like candidates: spring, sprung mass, rotor inertia, damping, arm inertia +-20 %.

    ``delay``: the computation delay [s]; default nan = one period, the timing every study
    candidate has (a shorter delay, as the UT-SEA design file's 0.6 ms, integrates each period
    in two parts and costs about twice the plant's arithmetic: ``--delay``).
    """
    base = plant_parameters(load_design(ROOT / "studies" / "ut_sea.toml"))
    p = base.take(np.zeros(n, dtype=int))
    p = replace(p, delay=np.full(n, delay))
    rng = np.random.default_rng(seed)

    def f():
        return rng.uniform(0.8, 1.2, n)
    ks = p.k_s * f()
    return replace(p, k_s=ks, k=2 * ks, F_spring_max=p.F_spring_max * ks / p.k_s, m_x=p.m_x * f(),
                   m_s=p.m_s * f(), b_k=p.b_k * f(), J_arm=p.J_arm * f())


def run(p, c, kind, steps, integrator=None, substeps=4):
    if kind == "force-response":
        ref, _, _ = ex.chirp_reference(p, duration=steps * 1e-3)
        return simulate(p, c, ref, steps, locked=True, controller="full", substeps=substeps, integrator=integrator,
                        dft_freqs=ex.FRF_FREQS, dft_signals=("F_d", "F_k", "F_o_est"))
    theta_a = p.theta_c - 0.5 * ex.SWING_ANGLE
    ref = ex.swing_reference(theta_a, ex.SWING_ANGLE, np.full(p.n, steps * 1e-3), 1e-3)
    return simulate(p, c, ref, steps, locked=False, controller="position", theta0=theta_a, substeps=substeps,
                    integrator=integrator)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--batches", default="1,100,1000,10000")
    ap.add_argument("--ivp-candidates", type=int, default=3)
    ap.add_argument("--backends", default="numba,numpy")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--delay", type=float, default=float("nan"),
                    help="computation delay [s] of the candidates (default one period, as a study's)")
    ap.add_argument("--memory-steps", default="300,3000",
                    help="run lengths at which to trace the peak memory of one run at the largest batch")
    args = ap.parse_args(argv)
    batches = [int(b) for b in args.batches.split(",")]
    backends = args.backends.split(",")
    if kernels.numba is not None:
        print(f"numba {kernels.numba.__version__}, {kernels.numba.get_num_threads()} threads; "
              f"{os.cpu_count()} CPUs; load average {os.getloadavg()[0]:.2f} at the start")
    rows = []
    for kind in ("force-response", "swing"):
        # per-candidate solve_ivp loop, measured on a few candidates
        p = perturbed_batch(args.ivp_candidates, seed=1, delay=args.delay)
        c = design_controller(p)
        run(p.take([0]), c.take([0]), kind, 2, integrator=SolveIvpIntegrator("RK45", rtol=1e-6))  # warm-up
        t0 = time.perf_counter()
        for j in range(p.n):
            run(p.take([j]), c.take([j]), kind, args.steps, integrator=SolveIvpIntegrator("RK45", rtol=1e-6))
        ivp_rate = p.n * args.steps / (time.perf_counter() - t0)
        rows.append((kind, "solve_ivp loop", p.n, ivp_rate, 1.0))
        for backend in backends:
            os.environ[kernels.BACKEND_ENV] = backend
            for n in batches:
                p = perturbed_batch(n, delay=args.delay)
                c = design_controller(p)
                run(p, c, kind, 5)  # warm-up (and numba compilation or cache load)
                best = np.inf
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    r = run(p, c, kind, args.steps)
                    best = min(best, time.perf_counter() - t0)
                    assert r.ok.mean() > 0.9
                rate = n * args.steps / best
                rows.append((kind, f"batch RK4x4 {backend}", n, rate, rate / ivp_rate))
        os.environ.pop(kernels.BACKEND_ENV, None)
    print(f"{'experiment':<16} {'method':<18} {'batch':>7} {'cand-steps/s':>14} {'vs solve_ivp':>13}")
    for kind, method, n, rate, speed in rows:
        print(f"{kind:<16} {method:<18} {n:>7d} {rate:>14.3g} {speed:>12.0f}x")
    n = max(batches)
    p = perturbed_batch(n, delay=args.delay)
    c = design_controller(p)
    for kind in ("force-response", "swing"):
        for steps in (int(v) for v in args.memory_steps.split(",")):
            tracemalloc.start()
            run(p, c, kind, steps)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            print(f"memory: {kind} batch {n}, {steps} steps: traced peak {peak / 2**20:.0f} MiB "
                  f"({peak / n / steps:.1f} B per candidate-step)")
    print(f"load average {os.getloadavg()[0]:.2f} at the end; peak resident memory of this process "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB (no traces kept)")
    return rows


if __name__ == "__main__":
    main()
