"""Toy chunk functions for tests/test_chunks.py and benchmarks/bench_scale.py, and a small
CLI-like script (``python tests/chunk_toy.py OUT ...``) that the kill tests run in a subprocess.

Not collected by pytest (the name does not start with ``test_``). The functions are
top-level so that process-pool and Dask workers can unpickle them by reference.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np
import pandas as pd


def seeded(chunk):
    """Pseudo-random rows seeded per chunk (so they depend on the chunk plan).

    Columns of several types, a reason column that is sometimes null, one row per
    candidate. ``chunk.context``: {"seed": int, "delay": seconds to sleep per chunk}.
    """
    ctx = chunk.context or {}
    rng = np.random.default_rng([int(ctx.get("seed", 0)), chunk.index])
    i = np.arange(chunk.start, chunk.stop)
    x = rng.normal(size=i.size)
    k = rng.integers(0, 5, size=i.size)
    reason = np.where(x > 1.5, "simulation diverged", np.where(x < -1.5, "optimisation failed", None))
    if ctx.get("delay"):
        time.sleep(float(ctx["delay"]))
    return pd.DataFrame({
        "candidate": i.astype(np.int64),
        "x": x,
        "y": np.sin(0.01 * i) * x + k,
        "k": k.astype(np.int64),
        "ok": x <= 1.5,
        "label": [f"c{j:06d}" for j in i],
        "reason": pd.Series(reason, dtype=object),
    })


def pure(chunk):
    """Rows that depend only on their own candidate index (so not on the chunk plan)."""
    i = np.arange(chunk.start, chunk.stop)
    rng = np.random.default_rng(12345)  # same stream for every chunk: depends on i only below
    offset = rng.normal()
    return pd.DataFrame({"candidate": i.astype(np.int64), "v": np.cos(0.001 * i) + offset,
                         "name": [f"n{j % 7}" for j in i]})


def heavy(chunk):
    """A CPU-bound toy for the benchmark: a lock-step fixed-step simulation of one
    mass-spring-damper per candidate (2000 RK4 steps), then summary columns.

    ``chunk.context``: {"steps": int}.
    """
    ctx = chunk.context or {}
    steps = int(ctx.get("steps", 2000))
    i = np.arange(chunk.start, chunk.stop)
    k = 1e3 * (1.0 + (i % 97) / 10.0)
    b = 5.0 + (i % 13)
    m = 0.5 + (i % 7) / 10.0
    x = np.zeros(i.size)
    v = np.zeros(i.size)
    dt = 1e-4
    peak = np.zeros(i.size)

    def f(x, v):
        return v, (1.0 - k * x - b * v) / m

    for _ in range(steps):
        k1x, k1v = f(x, v)
        k2x, k2v = f(x + 0.5 * dt * k1x, v + 0.5 * dt * k1v)
        k3x, k3v = f(x + 0.5 * dt * k2x, v + 0.5 * dt * k2v)
        k4x, k4v = f(x + dt * k3x, v + dt * k3v)
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        peak = np.maximum(peak, x)
    finite = np.isfinite(x)
    return pd.DataFrame({"candidate": i.astype(np.int64), "x_end": x, "overshoot": peak * k - 1.0,
                         "reason": pd.Series(np.where(finite, None, "diverged"), dtype=object)})


LIGHT_REASONS = ["screen: ripple;torque_speed", "screen: torque_speed", "screen: missing_data;peak_torque", None,
                 "optimise: gp:current[0,bot]+screw_dn", "optimise: exact:torque_speed",
                 "verify: bench: large-signal: bandwidth; 14.3 Hz < 15 Hz at 17.5 N·m", "verify: not run", ""]


def light_rows(chunk):
    """Rows with the columns a study's ranking and summary read (sizing.study.table.LIGHT_COLUMNS):
    two objectives, every stage, some null reasons; every third chunk is screen rows only, and
    two unregistered screen names (``zeta`` in chunk 0, ``alpha`` in chunk 1) appear once each
    (a tie in the counts, which keep the order of first appearance)."""
    rng = np.random.default_rng([3, chunk.index])
    i = np.arange(chunk.start, chunk.stop)
    n = i.size
    pick = rng.integers(0, 4 if chunk.index % 3 == 1 else len(LIGHT_REASONS), n)
    reason = [LIGHT_REASONS[k] for k in pick]
    if chunk.index in (0, 1) and n:
        reason[0] = "screen: zeta" if chunk.index == 0 else "screen: alpha"
    stage = ["screen" if r is None else {"screen": "screen", "optimise": "optimise", "verify": "verify"}.get(
        r.partition(":")[0], "feasible") for r in reason]
    past = np.array([s != "screen" for s in stage])
    mass = rng.uniform(0.5, 3.0, n)
    return pd.DataFrame({
        "combination": (i // 2).astype(np.int64),
        "objective": np.where(i % 2 == 0, "min_mass", "max_continuous_torque"),
        "stage": stage, "reason": pd.Series(reason, dtype=object),
        "verified": pd.Series([bool(s in ("verify", "feasible")) if p else None for s, p in zip(stage, past)],
                              dtype=object),
        "gp_gap": np.where(past, rng.uniform(0, 0.01, n), np.nan),
        "mass_kg": np.where(past, mass, np.nan),
        "continuous_joint_torque_Nm": np.where(past, rng.uniform(5, 20, n), np.nan),
        "power_to_weight_W_per_kg": np.where(past, rng.uniform(50, 300, n), np.nan),
        "belt_ratio": np.where(past, rng.uniform(1, 6, n), np.nan),
        "linkage_b_m": np.where(past, rng.uniform(0.015, 0.04, n), np.nan),
        "linkage_c_m": np.where(past, rng.uniform(0.08, 0.16, n), np.nan),
        "spring_stiffness_N_per_m": np.where(past, rng.uniform(1e5, 6e5, n), np.nan),
    })


def main(argv=None):
    """``python tests/chunk_toy.py OUT --n N --chunk C --workers W --delay S [--assemble]``."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import chunk_toy  # by module name, so that workers unpickle chunk_toy.seeded

    from sizing.study import chunks, outdir

    p = argparse.ArgumentParser()
    p.add_argument("out")
    p.add_argument("--n", type=int, default=1000)
    p.add_argument("--chunk", type=int, default=50)
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--delay", type=float, default=0.0)
    p.add_argument("--seed", type=int, default=7)
    a = p.parse_args(argv)
    identity = outdir.run_identity("toy", "none", seed=a.seed, n=a.n)
    outdir.prepare_out_dir(a.out, identity)
    plan = chunks.plan_chunks(a.n, a.chunk)
    try:
        st = chunks.run_chunks(chunk_toy.seeded, plan, a.out, context={"seed": a.seed, "delay": a.delay},
                               workers=a.workers, run_id=identity,
                               progress=lambda d, t: print(f"progress {d}/{t}", flush=True))
    except KeyboardInterrupt:
        print("interrupted", flush=True)
        return 130
    chunks.assemble(a.out)
    print(f"done computed={st.computed} reused={st.reused}", flush=True)
    return 0


def wait_for_parts(out, at_least, proc, timeout):
    """Wait until the run in ``out`` has recorded ``at_least`` finished parts (tests' helper).

    Fails if ``proc`` ends first or no progress is made within ``timeout`` [s].
    """
    from sizing.study import chunks
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        man = chunks.read_manifest(out)
        if man and len(man["parts"]) >= at_least:
            return
        if proc.poll() is not None:
            raise AssertionError(f"ended early: {proc.communicate()}")
        time.sleep(0.05)
    proc.kill()
    raise AssertionError("no progress")


if __name__ == "__main__":
    sys.exit(main())
