"""The sizing pipeline in one call: enumerate -> screen -> optimise -> verify -> rank and record.

:func:`run_study` is what ``sizing run STUDY.toml --out DIR`` calls; it returns
the candidate table (pandas) and the summary (a JSON-ready dict) and, with an
output folder, writes ``candidates.parquet`` (and ``candidates.csv`` for small
studies), ``summary.json``, ``pareto.png`` and ``funnel.png``.

Counts in the summary (``counts``):

- ``combinations``: discrete combinations enumerated;
- ``screened_out`` / ``screened``: rejected / passed by the analytic screen;
- ``optimised``: candidates (a passing combination x an objective) whose GP
  optimum the exact models confirm;
- ``verified``: candidates simulated on the closed-loop bench (``designs_verified``:
  distinct designs among them);
- ``feasible``: candidates the bench and the study's checks accept.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from sizing import __version__
from sizing.errors import InputError
from sizing.study import actuator as act
from sizing.study import figures, outdir, rank as rank_mod
from sizing.study import optimise as opt
from sizing.study import verify as ver
from sizing.study.enumerate import AXES, enumerate_combinations, take_fields
from sizing.study.screen import CHECKS, screen
from sizing.study.spec import OBJECTIVES, key_error, load_study

#: Largest table also written as CSV [rows].
CSV_MAX_ROWS = 5000
#: Most candidates per bench job (the bench simulates a job's candidates in lock-step; big
#: batches are cheaper per candidate).
VERIFY_CHUNK = 2000
#: Fewest designs for which the verification is spread over several processes.
PARALLEL_MIN = 64

#: Exact-check margin / GP constraint prefix -> study key (for messages).
REASON_KEYS = {
    "current": "requirements.peak_joint_torque_Nm", "voltage": "requirements.max_joint_speed_rad_s",
    "speed": "requirements.max_joint_speed_rad_s", "continuous": "requirements.continuous_joint_torque_Nm",
    "screw_dn": "requirements.max_joint_speed_rad_s", "screw_static": "limits.screw_static_safety",
    "screw_buckling": "limits.screw_buckling_safety", "spring_force": "limits.spring_force_safety",
    "c_max": "design.linkage_c", "c_min": "design.linkage_c", "housing_wall_force": "design.linkage_b",
    **{k.replace("margin_", "exact:"): v for k, v in act.MARGIN_KEYS.items()},
}


class _Progress:
    """One tqdm bar per stage (quiet unless enabled)."""

    def __init__(self, enabled):
        self.enabled = enabled

    def bar(self, desc, total):
        if not self.enabled:
            return _NoBar()
        from tqdm import tqdm
        return tqdm(total=total, desc=f"{desc:<9}", unit="cand", leave=True, file=sys.stderr,
                    dynamic_ncols=True)


class _NoBar:
    def update(self, n=1):
        pass

    def close(self):
        pass


def _progress_enabled(progress):
    if progress is None:
        return bool(getattr(sys.stderr, "isatty", lambda: False)())
    return bool(progress)


def check_out_dir(out_dir, identity, force=False):
    """Refuse, before any work, an output folder :func:`sizing.study.outdir.prepare_out_dir` would refuse.

    Nothing is written here: the folder is claimed only when the results are ready,
    so bad input (or an infeasible spec) never leaves anything in it.
    """
    d = Path(out_dir)
    if d.exists() and not d.is_dir():
        raise InputError("output path is not a directory; choose another --out", file=str(d))
    if force or not d.exists() or all(p.name.startswith(".") for p in d.iterdir()):
        return
    marker = outdir.read_marker(d)
    if marker is None:
        raise InputError(f"not a sizing output directory (files but no readable marker {outdir.MARKER}); "
                         "choose another --out or pass --force", file=str(d))
    if outdir.canonical(marker["identity"]) != outdir.canonical(identity):
        raise InputError(f"directory holds another study's results ({_identity_text(marker['identity'])}); "
                         f"this run is {_identity_text(identity)}; choose another --out or pass --force",
                         file=str(d))


def _identity_text(identity):
    return ", ".join(f"{k} {identity[k]}" for k in sorted(identity))


def _study_value(study, key):
    section, _, name = key.partition(".")
    v = study.raw.get(section, {}).get(name)
    return v


def run_study(study, out_dir=None, overrides=(), progress=None, *, force=False, catalog_path=None,
              workers=None):
    """Run a sizing study end to end.

    Parameters
    ----------
    study : str, Path, dict or Study
        A study file (``studies/*.toml``), its data as a dict, or a loaded study.
    out_dir : str or Path, optional
        Folder for the results; None = write nothing.
    overrides : iterable of str
        ``section.key=VALUE`` (TOML value), e.g. ``design.bus_voltages=[48]``.
    progress : bool or None
        Progress bars per stage; None = only when stderr is a terminal.
    force : bool
        Overwrite a folder holding another study's results.
    catalog_path : str or Path, optional
        Catalog folder (default: the repository's ``catalogs/``).
    workers : int, optional
        Processes for the closed-loop verification (default: one per CPU, at most 4;
        1 for fewer than :data:`PARALLEL_MIN` designs).

    Returns
    -------
    (pandas.DataFrame, dict)
        The candidate table and the summary.

    Raises
    ------
    InputError
        Bad study file or overrides; an output folder of another study; an
        infeasible spec (no candidate left after screening or optimisation:
        the message names the check that rejects the most).
    """
    t_start = time.perf_counter()
    timing = {}
    t = time.perf_counter()
    study = load_study(study, overrides, catalog_path)
    identity = outdir.run_identity(study.hash, outdir.catalog_hash(catalog_path))
    if out_dir is not None:
        check_out_dir(out_dir, identity, force)
    timing["load"] = time.perf_counter() - t
    prog = _Progress(_progress_enabled(progress))

    # 1. enumerate
    t = time.perf_counter()
    combos = enumerate_combinations(study)
    bar = prog.bar("enumerate", combos.n)
    bar.update(combos.n)
    bar.close()
    timing["enumerate"] = time.perf_counter() - t

    # 2. screen
    t = time.perf_counter()
    bar = prog.bar("screen", combos.n)
    sr = screen(combos, study)
    bar.update(combos.n)
    bar.close()
    timing["screen"] = time.perf_counter() - t
    surv_idx = np.flatnonzero(sr.passed)
    if len(surv_idx) == 0:
        name = max(sr.counts(), key=lambda k: sr.counts()[k])
        key = CHECKS[name]
        extra = ""
        if _study_value(study, key) is None and key == "requirements.torque_speed_points":
            key = "requirements.peak_joint_torque_Nm"
            extra = (f" (peak torque and max speed {study.requirements.max_speed:g} rad/s "
                     "need incompatible reductions)")
        raise key_error(study, f"infeasible spec: no combination passes screening; check '{name}' rejects "
                        f"{sr.counts()[name]} of {combos.n}, the most{extra}", key, _study_value(study, key))
    surv = combos.take(surv_idx)
    dt = take_fields(sr.drivetrain, surv_idx)

    # 3. optimise (max_power_to_weight has min_mass's optimum: its objective is mass / a constant)
    t = time.perf_counter()
    results = {}
    bar = prog.bar("optimise", len(surv_idx) * len(study.objectives))
    for obj in study.objectives:
        if obj == "max_power_to_weight" and "min_mass" in results:
            results[obj] = results["min_mass"]
        else:
            results[obj] = opt.optimise(surv, study, obj, dt)
        bar.update(len(surv_idx))
    bar.close()
    timing["optimise"] = time.perf_counter() - t
    any_ok = np.any([r.ok for r in results.values()], axis=0)
    if not any_ok.any():
        reasons = pd.Series(results[study.objectives[0]].reason).map(_constraint_set)
        top = reasons.value_counts().index[0]
        first = top.split(" + ")[0]
        key = REASON_KEYS.get(first, "requirements.peak_joint_torque_Nm")
        what = f"constraint '{top}'" if " + " not in top else f"constraints '{top}' (binding together)"
        raise key_error(study, f"infeasible spec: no screened combination has a feasible design; {what} "
                        f"stop {int((reasons == top).sum())} of {len(surv_idx)}, the most",
                        key, _study_value(study, key))

    # 4. verify the distinct designs that passed the optimiser
    t = time.perf_counter()
    verified, ver_info = _verify_all(study, surv, results, prog, workers)
    timing["verify"] = time.perf_counter() - t

    # 5. rank and record
    t = time.perf_counter()
    df, summary = _record(study, combos, sr, surv_idx, results, verified, timing, t_start, ver_info)
    summary["catalog_hash"] = identity["catalog_hash"]
    summary["complete"] = True
    summary["status"] = "complete"
    if out_dir is not None:
        outdir.prepare_out_dir(out_dir, identity, force=force, resume=True)
        with outdir.locked(out_dir):
            _write(out_dir, df, summary)
    timing["record"] = time.perf_counter() - t
    summary["timing_s"]["record"] = timing["record"]
    summary["timing_s"]["total"] = time.perf_counter() - t_start
    if out_dir is not None:
        outdir.atomic_write_json(Path(out_dir) / "summary.json", _jsonable(summary))
    return df, summary


def _workers(workers, n):
    """Worker processes for the bench: ``workers``, else one per CPU (at most 4), 1 for small batches."""
    if workers is not None:
        return max(1, int(workers))
    if n < PARALLEL_MIN:
        return 1
    return max(1, min(os.cpu_count() or 1, 4))


def _verify_job(job):
    combos, study, N_p, b, c, ev = job
    return ver.verify(combos, study, N_p, b, c, ev, experiments=study.experiments)


def _run_jobs(jobs, n_workers, bar):
    """Results of the bench jobs in order; in ``n_workers`` processes when more than one.

    The processes start from a fork server (``spawn`` where there is none), never by a
    plain ``fork`` of this possibly multi-threaded process (solver and BLAS threads).
    """
    if n_workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            res = _verify_job(job)
            bar.update(job[0].n)
            yield res
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx) as pool:
        futures = [pool.submit(_verify_job, job) for job in jobs]
        for job, fut in zip(jobs, futures):
            res = fut.result()
            bar.update(job[0].n)
            yield res


def _constraint_set(reason):
    """``"gp:current[0,bot]+screw_dn"`` -> ``"current + screw_dn"`` (names, no indices, no repeats)."""
    import re
    names = [re.sub(r"\[.*?\]", "", part) for part in str(reason).replace("gp:", "").split("+") if part]
    return " + ".join(dict.fromkeys(names)) or "unknown"


def _verify_all(study, surv, results, prog, workers=None):
    """Verify every distinct (combination, design) that passed the optimiser; returns per-objective results."""
    rows = []
    for obj, r in results.items():
        for i in np.flatnonzero(r.ok):
            key = (int(i),) + tuple(np.round(np.log(r.x[i]), 5))
            rows.append((obj, int(i), key))
    keys = list(dict.fromkeys(k for _, _, k in rows))
    where = {k: j for j, k in enumerate(keys)}
    info = dict(available=True, why="", experiments=list(study.experiments), designs=len(keys))
    out = {obj: {} for obj in results}
    if not study.verify:
        info.update(available=False, why="study.verify = false")
        for obj, i, k in rows:
            out[obj][i] = dict(ok=False, reason="verify: skipped (study.verify = false)", metrics={})
        return out, info
    if not keys:
        return out, info
    # one design per key: take the first objective that produced it
    first = {}
    for obj, i, k in rows:
        first.setdefault(k, (obj, i))
    idx = np.array([first[k][1] for k in keys])
    x = np.stack([results[first[k][0]].x[first[k][1]] for k in keys])
    ev_all = {}
    for name in results[first[keys[0]][0]].exact:
        ev_all[name] = np.array([results[first[k][0]].exact[name][first[k][1]] for k in keys])
    combos = surv.take(idx)
    N_p, b, c = x[:, 0], x[:, 1], x[:, 1] / x[:, 2]
    bar = prog.bar("verify", len(keys))
    ok = np.zeros(len(keys), dtype=bool)
    reason = np.full(len(keys), "", dtype=object)
    metrics = {}
    n_workers = _workers(workers, len(keys))
    n_chunks = max(n_workers, -(-len(keys) // VERIFY_CHUNK))
    slices = [s for s in np.array_split(np.arange(len(keys)), n_chunks) if len(s)]
    jobs = [(combos.take(sub), study, N_p[sub], b[sub], c[sub], {k: v[sub] for k, v in ev_all.items()})
            for sub in slices]
    info["workers"] = n_workers
    for sub, res in zip(slices, _run_jobs(jobs, n_workers, bar)):
        if not res["available"]:
            info.update(available=False, why=res["why"])
        ok[sub], reason[sub] = res["ok"], res["reason"]
        for k, v in res["metrics"].items():
            if k not in metrics:
                metrics[k] = np.full(len(keys), np.nan) if v.dtype.kind in "fc" \
                    else np.full(len(keys), None, dtype=object)
            metrics[k][sub] = v
    bar.close()
    for obj, i, k in rows:
        j = where[k]
        out[obj][i] = dict(ok=bool(ok[j]), reason=str(reason[j]), metrics={m: v[j] for m, v in metrics.items()},
                           design=j)
    return out, info


# --------------------------------------------------------------------------- table and summary
#: Bench metrics copied into the candidate table (bench name -> column).
BENCH_COLUMNS = {
    "force_bandwidth_Hz": "force_bandwidth_Hz", "pid_resonance_hz": "pid_resonance_Hz",
    "pid_peak_db": "pid_peak_dB", "full_peak_db": "full_peak_dB", "error_reduction_db": "error_reduction_dB",
    "m_hat": "sysid_m_k_kg", "b_hat": "sysid_b_eff_Ns_per_m", "swing_duration": "swing_duration_s",
    "swing_peak_joint_speed": "swing_peak_joint_speed_rad_s", "swing_binding": "swing_binding",
    "lift_raise_duration": "lift_raise_duration_s", "lift_peak_output_power": "lift_peak_output_power_W",
    "lift_binding": "lift_binding", "spec_ok": "spec_ok", "spec_torque_min": "spec_torque_min_Nm",
    "spec_speed_max": "spec_speed_max_rad_s", "spec_binding": "spec_binding",
    "peak_output_power_W": "bench_peak_output_power_W",
}

#: Exact metrics copied into the table (evaluate name -> column).
EXACT_COLUMNS = {
    "mass": "mass_kg", "peak_joint_torque": "peak_joint_torque_Nm", "max_joint_speed": "max_joint_speed_rad_s",
    "continuous_joint_torque": "continuous_joint_torque_Nm", "peak_output_power": "analytic_peak_output_power_W",
    "reduction_at_90deg": "reduction_at_90deg", "n_top": "ratio_max", "n_bot": "ratio_min",
    "F_peak": "peak_force_N", "stroke": "stroke_m", "screw_length": "screw_length_m",
    "spring_k_eff": "spring_stiffness_N_per_m", "spring_mass": "spring_mass_kg", "m_reflected": "reflected_mass_kg",
    "ripple_pp": "ripple_pp_A", "I_cont": "continuous_current_A", "eta": "efficiency_forward",
    "inductor_mass": "inductor_mass_kg", "theta_lo": "theta_min_rad", "theta_hi": "theta_max_rad",
}


def _record(study, combos, sr, surv_idx, results, verified, timing, t_start, ver_info):
    n = combos.n
    objectives = list(study.objectives)
    base = pd.DataFrame({
        "motor": combos.label("motor"), "bus_voltage_V": combos.V_bus, "drive": combos.label("drive"),
        "pwm_frequency_Hz": np.asarray(combos.drive.f_pwm, dtype=float), "inductor": combos.label("inductor"),
        "inductance_H": np.asarray(combos.inductor.L, dtype=float), "screw": combos.label("screw"),
        "screw_lead_m": np.asarray(combos.screw.lead, dtype=float),
        "screw_diameter_m": np.asarray(combos.screw.d_nominal, dtype=float), "spring": combos.label("spring"),
        "arrangement": combos.label("arrangement"), "thermal_basis": combos.thermal_basis,
    })
    base["combination"] = np.arange(n)
    base["screen_reason"] = sr.reason
    frames = []
    for j, obj in enumerate(objectives):
        if j == 0:
            df = base.copy()
        elif len(surv_idx):
            df = base.iloc[surv_idx].copy()
        else:
            continue
        df["objective"] = obj
        df["stage"] = np.where(sr.passed[df["combination"].to_numpy()], "optimise", "screen")
        df["reason"] = df["screen_reason"].map(lambda s: f"screen: {s}" if s else "")
        if obj in results:
            r = results[obj]
            pos = np.full(n, -1)
            pos[surv_idx] = np.arange(len(surv_idx))
            rows = pos[df["combination"].to_numpy()]
            has = rows >= 0
            ri = rows[has]

            def put(col, values, dtype=float):
                arr = np.full(len(df), np.nan) if dtype is float else np.full(len(df), None, dtype=object)
                arr[has] = np.asarray(values)[ri]
                df[col] = arr

            put("belt_ratio", r.N_p)
            put("linkage_b_m", r.b)
            put("linkage_c_m", r.c)
            for name, column in EXACT_COLUMNS.items():
                put(column, r.exact[name])
            for name in r.exact:
                if name.startswith("margin_") or name.startswith("mass_"):
                    put(name if name.startswith("margin_") else f"{name}_kg", r.exact[name])
            put("gp_objective", r.gp_objective)
            put("gp_gap", r.gap)
            opt_ok = np.zeros(len(df), dtype=bool)
            opt_ok[has] = r.ok[ri]
            reason = df["reason"].to_numpy(dtype=object).copy()
            reason[has & ~opt_ok] = np.array([f"optimise: {x}" for x in r.reason[ri][~r.ok[ri]]], dtype=object)
            stage = df["stage"].to_numpy(dtype=object).copy()
            stage[opt_ok] = "verify"
            vres = verified.get(obj, {})
            bench = {col: np.full(len(df), np.nan, dtype=object) for col in BENCH_COLUMNS.values()}
            for k_row in np.flatnonzero(opt_ok):
                v = vres.get(int(rows[k_row]))
                if v is None:
                    continue
                if v["ok"]:
                    stage[k_row] = "feasible"
                else:
                    reason[k_row] = f"verify: {v['reason']}" if not v["reason"].startswith("verify") \
                        else v["reason"]
                for name, col in BENCH_COLUMNS.items():
                    if name in v["metrics"]:
                        bench[col][k_row] = v["metrics"][name]
            if not vres and opt_ok.any():
                reason[opt_ok] = "verify: not run"
            df["stage"] = stage
            df["reason"] = reason
            for col, vals in bench.items():
                df[col] = _tidy(vals)
            ran = np.array([vres.get(int(rows[k]), None) is not None and vres[int(rows[k])]["metrics"] != {}
                            for k in range(len(df))]) if len(vres) else np.zeros(len(df), dtype=bool)
            df["verified"] = ran
        frames.append(df)
    table = pd.concat(frames, ignore_index=True) if frames else base
    for col in (["belt_ratio", "linkage_b_m", "linkage_c_m", "gp_objective", "gp_gap", "verified"]
                + list(EXACT_COLUMNS.values()) + list(BENCH_COLUMNS.values())):
        if col not in table:
            table[col] = np.nan if col != "verified" else False
    # power-to-weight from the simulated experiments where the bench ran, else the analytic envelope
    P_bench = pd.to_numeric(table["bench_peak_output_power_W"], errors="coerce")
    P = np.where(np.isfinite(P_bench), P_bench, table["analytic_peak_output_power_W"])
    table["peak_output_power_W"] = P
    table["power_basis"] = np.where(np.isfinite(P_bench), "bench", "analytic")
    table["power_to_weight_W_per_kg"] = table["peak_output_power_W"] / table["mass_kg"]
    table["candidate"] = np.arange(len(table))
    table = table.drop(columns=["screen_reason"])
    table = rank_mod.rank(table, objectives)
    summary = _summary(study, combos, sr, surv_idx, results, table, timing, t_start, ver_info)
    return table, summary


def _tidy(values):
    """Object column -> float where every value is numeric, else str."""
    s = pd.Series(values, dtype=object)
    num = pd.to_numeric(s, errors="coerce")
    if num.notna().sum() == s.notna().sum():
        return num.to_numpy(dtype=float)
    return s.map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v)).to_numpy(dtype=object)


def _summary(study, combos, sr, surv_idx, results, table, timing, t_start, ver_info):
    primary = study.objectives[0]
    stage = table["stage"]
    counts = {
        "combinations": int(combos.n),
        "screened_out": int((~sr.passed).sum()),
        "screened": int(sr.passed.sum()),
        "candidates": int(len(table)),
        "optimised": int(stage.isin(["verify", "feasible"]).sum()),
        "verified": int(table["verified"].astype(bool).sum()),
        "designs_verified": int(ver_info.get("designs", 0)) if ver_info and ver_info.get("available") else 0,
        "feasible": int((stage == "feasible").sum()),
    }
    opt_reasons = table.loc[stage == "optimise", "reason"].str.replace(r"^optimise: ", "", regex=True)
    opt_reasons = opt_reasons.str.split("+").str[0].str.replace(r"\[.*", "", regex=True).value_counts()
    ver_reasons = table.loc[(stage == "verify") & table["verified"].astype(bool), "reason"].value_counts()
    gaps = pd.to_numeric(table.loc[stage.isin(["verify", "feasible"]), "gp_gap"], errors="coerce").dropna()
    fits = None
    if results:
        fits = [dict(beta=list(seg), **{k: dict(a=v[0], p=v[1], max_rel_error=v[2])
                                        for k, v in opt.linkage_fits(study, seg).items() if k != "beta"})
                for seg in opt.beta_segments(study)]
    best = rank_mod.best_row(table, primary)
    summary = {
        "tool": "sizing", "tool_version": __version__,
        "study": study.name, "study_file": study.file, "study_hash": study.hash,
        "overrides": list(study.overrides),
        "study_raw": study.raw,
        "objectives": list(study.objectives),
        "counts": counts,
        "screen_rejections": sr.counts(),
        "optimise_rejections": {str(k): int(v) for k, v in opt_reasons.items()},
        "verify_rejections": {str(k): int(v) for k, v in ver_reasons.head(20).items()},
        "timing_s": {k: float(v) for k, v in timing.items()},
        "gp": {
            "form": "log-space convex form of the GP, batched in cvxpy (Clarabel); elastic slack",
            "segments": opt.BETA_SEGMENTS,
            "linkage_fits": fits,
            "gap_definition": "GP objective / exact objective at the GP optimum - 1",
            "gap_median": _f(gaps.median()) if len(gaps) else None,
            "gap_p95": _f(gaps.quantile(0.95)) if len(gaps) else None,
            "gap_max": _f(gaps.max()) if len(gaps) else None,
            "gap_min": _f(gaps.min()) if len(gaps) else None,
        },
        "verification": ver_info or {"available": None, "why": "not reached"},
        "best": rank_mod.row_summary(best),
        "best_by_objective": {o: rank_mod.row_summary(rank_mod.best_row(table, o)) for o in study.objectives},
        "pareto_objectives": rank_mod.pareto_objectives(study.objectives),
        "pareto": rank_mod.pareto_summary(table),
    }
    if best is None:
        summary["best_unverified"] = rank_mod.row_summary(rank_mod.best_unverified_row(table, primary))
        summary["note"] = ("no candidate passed the closed-loop verification; best_unverified is the best "
                           "design the analytic stages accept")
    summary["timing_s"]["total"] = float(time.perf_counter() - t_start)
    return summary


def _f(v):
    return None if v is None or not np.isfinite(v) else float(v)


def _write(out_dir, df, summary):
    """Write the table, the summary and the figures, each atomically."""
    import io
    out = Path(out_dir)
    buf = io.BytesIO()
    df.to_parquet(buf, index=False)
    outdir.atomic_write_bytes(out / "candidates.parquet", buf.getvalue())
    if len(df) <= CSV_MAX_ROWS:
        outdir.atomic_write_bytes(out / "candidates.csv", df.to_csv(index=False).encode("utf-8"))
    elif (out / "candidates.csv").exists():
        (out / "candidates.csv").unlink()
    outdir.atomic_write_json(out / "summary.json", _jsonable(summary))
    for name, draw in (("pareto.png", lambda p: figures.pareto_figure(
            df, p, title=f"{summary['study']}: mass vs continuous torque")),
                       ("funnel.png", lambda p: figures.funnel_figure(
                           summary["counts"], p, title=f"{summary['study']}: candidates per stage"))):
        tmp = out / f"{name}.{os.getpid()}{outdir.TMP_SUFFIX}.png"
        try:
            draw(tmp)
            os.replace(tmp, out / name)
        finally:
            if tmp.exists():
                tmp.unlink()


def _jsonable(obj):
    """``obj`` with numpy scalars and arrays turned into JSON types (NaN and inf -> None)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [_jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    if obj is None or isinstance(obj, str):
        return obj
    return str(obj)


def _json_default(v):
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return None if not np.isfinite(v) else float(v)
    if isinstance(v, np.ndarray):
        return v.tolist()
    return str(v)


__all__ = ["run_study", "check_out_dir", "OBJECTIVES", "AXES"]
