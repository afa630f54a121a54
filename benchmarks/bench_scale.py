"""Benchmark of the chunked executor (sizing.study.chunks): candidates per second for
1 worker, 2 workers and a Dask LocalCluster (2 workers on loopback), and peak memory.
Not a test: run by hand.

    .venv/bin/python benchmarks/bench_scale.py                  # the three runs, a table
    .venv/bin/python benchmarks/bench_scale.py --chunk-size 4096
    .venv/bin/python benchmarks/bench_scale.py --modes 1,2       # without Dask
    .venv/bin/python benchmarks/bench_scale.py --repeat 3        # best of 3 per mode (busy machine)

The work per chunk is the pipeline's real per-chunk function
(:func:`sizing.study.pipeline.chunk_table`, through :func:`sizing_chunk`): enumerate
only the chunk's combinations, screen (vectorised), optimise the survivors
(``min_mass``, batched geometric program in cvxpy) and record their rows, as
``sizing run`` does; closed-loop verification is switched off in the study
(``study.verify = false``) so that the benchmark runs in minutes. The study
(:data:`STUDY`): every maxon motor of the catalog x 2 bus voltages x the Elmo drive
x a sized inductor x every ball screw with lead >= 2 mm x a sized spring x RFSEA,
about 118 000 combinations.

Each mode runs in its own subprocess so that peak memory is per run:

* ``parent MB``: ``ru_maxrss`` of the process that plans, writes the parts and
  assembles (for ``workers=1`` it also computes);
* ``cpu s``: user + system CPU time of the parent and the workers (workers count up
  to their last chunk); ``cores`` = ``cpu s / run s``, the cores the run actually got:
  about 2 on an idle 2-core machine, less when other processes compete (then the
  speed-up says more about the machine's load than about the executor);
* ``worker MB``: the largest ``ru_maxrss`` any worker process reported after one of its
  chunks (workers write it to a side file; ``-`` for ``workers=1``).

Before and after the runs it measures the free cores (:func:`free_cores`): the
throughput of two plain processes computing the same chunk at once over that of one,
without the executor. On a shared machine that figure, not the executor, caps the
speed-up.

``ru_maxrss`` is the OS's resident-set peak (KiB on Linux), so it counts numpy,
pyarrow and cvxpy memory alike, interpreter and imports included (about 250 MB).
The ``sha256`` column is the hash of ``candidates.parquet``: the same for every mode.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

#: The benchmark study (keys as in a study file; about 118 000 combinations).
STUDY = {
    "study": {"name": "bench_scale", "objectives": ["min_mass"], "verify": False},
    "requirements": {"peak_joint_torque_Nm": 70.0, "max_joint_speed_rad_s": 15.0,
                     "continuous_joint_torque_Nm": 5.0, "range_centre": "best"},
    "limits": {"max_ripple_A": 5.0},
    "design": {"motor_filter": "vendor=maxon", "bus_voltages": [48, 80], "drives": ["Elmo Ocarina 15/100"],
               "inductors": ["sized"], "belt_ratio": [1.5, 5.0], "ballscrew_filter": "lead_mm>=2",
               "springs": ["sized"], "spring_stiffness": [100e3, 600e3], "arrangements": ["RFSEA"],
               "linkage_b": [0.015, 0.04], "linkage_c": [0.08, 0.2]},
}

RSS_ENV = "SIZING_BENCH_RSS_DIR"
_CACHE: dict = {}


def _study(raw):
    """The loaded study, once per process."""
    from sizing.study.spec import load_study, study_hash

    key = study_hash(raw)
    if key not in _CACHE:
        _CACHE.clear()
        _CACHE[key] = load_study(raw)
    return _CACHE[key]


def sizing_chunk(chunk):
    """The pipeline's real per-chunk function (:func:`sizing.study.pipeline.chunk_table`:
    enumerate, screen, optimise, verify -- skipped here, ``study.verify = false``) on
    combinations ``chunk.start .. chunk.stop - 1``; ``chunk.context``: the study's data (dict).
    Also writes this process's peak RSS and CPU time to a side file."""
    from sizing.study.pipeline import chunk_table

    out = chunk_table(_study(chunk.context), chunk.start, chunk.stop)
    rss_dir = os.environ.get(RSS_ENV)
    if rss_dir:
        ru = resource.getrusage(resource.RUSAGE_SELF)
        Path(rss_dir, f"rss-{os.getpid()}").write_text(f"{ru.ru_maxrss} {ru.ru_utime + ru.ru_stime}")
    return out


def one(mode, chunk_size, out, n):
    """Run one mode on ``n`` combinations in this process; print a JSON line."""
    import bench_scale  # by module name, so that workers unpickle bench_scale.sizing_chunk

    from sizing.study import chunks
    from sizing.study.spec import study_hash

    rss_dir = tempfile.mkdtemp(prefix="rss-")
    os.environ[RSS_ENV] = rss_dir
    plan = chunks.plan_chunks(n, chunk_size)
    run_id = {"study_hash": study_hash(STUDY), "catalog_hash": "bench"}
    cluster = None
    kw = {}
    t0 = time.perf_counter()
    if mode == "dask":
        from distributed import LocalCluster

        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
        kw["scheduler"] = cluster.scheduler_address
    else:
        kw["workers"] = int(mode)
    t1 = time.perf_counter()
    st = chunks.run_chunks(bench_scale.sizing_chunk, plan, out, context=STUDY, run_id=run_id, resume=False, **kw)
    path = chunks.assemble(out)
    t2 = time.perf_counter()
    if cluster is not None:
        cluster.close()
    workers = [p.read_text().split() for p in Path(rss_dir).glob("rss-*") if int(p.name[4:]) != os.getpid()]
    worker_cpu = sum(float(w[1]) for w in workers)
    workers = [int(w[0]) for w in workers]
    df = pd.read_parquet(path, columns=["stage"])
    print(json.dumps({
        "mode": mode, "n": n, "chunk_size": plan.chunk_size, "n_chunks": plan.n_chunks,
        "startup_s": t1 - t0, "run_s": t2 - t1, "complete": st.complete,
        "parent_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "parent_cpu_s": sum(resource.getrusage(resource.RUSAGE_SELF)[:2]),
        "worker_cpu_s": worker_cpu,
        "worker_mb": max(workers) / 1024 if workers else None,
        "screened": int((df["stage"] != "screen").sum()), "optimised": int((df["stage"] != "screen").sum()
                                                                          - (df["stage"] == "optimise").sum()),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest()[:16]}))


def _probe(_=None):
    """The heaviest chunk of the benchmark (chunk 0, 206 survivors), computed once [s]."""
    from sizing.study import chunks

    from sizing.study.enumerate import count_combinations

    plan = chunks.plan_chunks(count_combinations(_study(STUDY)), 2048)
    t = time.perf_counter()
    sizing_chunk(plan.chunk(0, STUDY))
    return time.perf_counter() - t


def free_cores():
    """How many cores this machine gives this work right now: the throughput of two
    processes computing the same chunk at once over that of one (2.0 = two idle cores),
    measured without the executor (a plain multiprocessing pool)."""
    import multiprocessing

    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(1) as pool:
        pool.map(_probe, [0])  # imports, enumeration, warm-up
        one = pool.map(_probe, [0])[0]
    with ctx.Pool(2) as pool:
        pool.map(_probe, [0, 0])
        t = time.perf_counter()
        pool.map(_probe, [0, 0])
        two = time.perf_counter() - t
    return 2 * one / two


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--modes", default="1,2,dask", help="comma-separated: 1, 2 (workers), dask")
    ap.add_argument("--chunk-size", type=int, default=2048)
    ap.add_argument("--repeat", type=int, default=1, help="runs per mode; the fastest is shown")
    ap.add_argument("--one", help=argparse.SUPPRESS)
    ap.add_argument("--out", help=argparse.SUPPRESS)
    ap.add_argument("--n", type=int, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.one:
        one(a.one, a.chunk_size, a.out, a.n)
        return 0
    load0 = os.getloadavg()[0]
    cores0 = free_cores()
    from sizing.study.enumerate import count_combinations

    n = count_combinations(_study(STUDY))  # here, not in the measured runs
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for mode in a.modes.split(","):
            runs = []
            for k in range(a.repeat):
                r = subprocess.run([sys.executable, __file__, "--one", mode, "--chunk-size", str(a.chunk_size),
                                    "--out", str(Path(tmp) / f"out-{mode}-{k}"), "--n", str(n)],
                                   capture_output=True, text=True)
                if r.returncode != 0:
                    print(r.stderr, file=sys.stderr)
                    return 1
                runs.append(json.loads(r.stdout.strip().splitlines()[-1]))
            rows.append(min(runs, key=lambda x: x["run_s"]))
    base = rows[0]["run_s"]
    print(f"study: {rows[0]['n']} combinations, chunks of {rows[0]['chunk_size']} ({rows[0]['n_chunks']} chunks), "
          f"{rows[0]['screened']} pass screening, {rows[0]['optimised']} optimised; cpus: {os.cpu_count()}")
    print(f"load average before: {load0:.1f}, after: {os.getloadavg()[0]:.1f}; free cores for this work "
          f"(two plain processes at once vs one) before: {cores0:.2f}, after: {free_cores():.2f} (2.00 = both "
          "cores free; no speed-up above that figure is possible)")
    print(f"{'mode':<16}{'run s':>8}{'cand/s':>9}{'speed-up':>10}{'start s':>9}{'cpu s':>8}{'cores':>7}"
          f"{'parent MB':>11}{'worker MB':>11}  sha256")
    for r in rows:
        label = {"1": "1 worker", "2": "2 workers", "dask": "dask 2 workers"}.get(r["mode"], r["mode"])
        wm = f"{r['worker_mb']:.0f}" if r["worker_mb"] else "-"
        cpu = r["parent_cpu_s"] + r["worker_cpu_s"]
        print(f"{label:<16}{r['run_s']:>8.1f}{r['n'] / r['run_s']:>9.0f}{base / r['run_s']:>10.2f}"
              f"{r['startup_s']:>9.1f}{cpu:>8.1f}{cpu / r['run_s']:>7.2f}{r['parent_mb']:>11.0f}{wm:>11}"
              f"  {r['sha256']}")
    same = len({r["sha256"] for r in rows}) == 1
    print("candidates.parquet identical across modes:", same)
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
