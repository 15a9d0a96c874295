"""`pavedem bench jobs`, from a replay to the benchmark's numbers: per-step medians, ratios, breakdown, text."""

from __future__ import annotations

import statistics

__all__ = ["summarise_replay", "report_text", "TARGET_RATIO"]

TARGET_RATIO = 1.3  # issue 16: every job within 1.3 x its stock scene per step


# -- from a replay to the benchmark's numbers ---------------------------------------------------------
_PYTHON_PARTS = {
    "nan_guard": "NaN guard (run_steps, every chunk)",
    "on_chunk": "chunk recorders (run_steps on_chunk)",
    "stop_when": "quasi-static / equilibrium checks (run_steps stop_when)",
    "progress_records": "progress records",
}
_REST = "step loop, stage set-up and stage-end records (rest)"


def _engine_part(engine: str, label: str) -> str:
    if engine == "PyRunner":
        if label.startswith("pavedem_laws"):
            return f"law passes (PyRunner {label})"
        if label == "sensor_exchange":
            return "sensor exchange (PyRunner sensor_exchange)"
        if label == "dynmod":
            return "platen drive + recorder (PyRunner dynmod)"
        return f"PyRunner {label or '(no label)'}"
    return engine if not label else f"{engine} ({label})"


def _median(values) -> float:
    return float(statistics.median(values)) if values else float("nan")


def _steady_ratio(blocks) -> float | None:
    """Median job / stock ratio over the blocks whose driven bodies moved alike in both scenes.

    None when a block has no record (an older replay); NaN when no block is steady."""
    if any(b.get("kinematics_differ") is None for b in blocks):
        return None
    return _median(
        [
            b["job_wall_s"] / b["stock_wall_s"]
            for b in blocks
            if b["steps"] > 0 and b["stock_wall_s"] > 0 and not b["kinematics_differ"]
        ]
    )


def _per_interaction_ratio(blocks) -> float | None:
    """Median over the blocks of job / stock time per step per real interaction (None: not recorded).

    An unsynced stock scene drifts (without the law passes its bonds break sooner) and a step costs
    about in proportion to the contacts, so this is the ratio against a stock scene of the job's own
    contact count; each block's contacts are the mean of its start and end. It scales the whole
    step by the contacts, although the integrator's share goes with the bodies (a tenth or so)."""
    rows = []
    for b in blocks:
        if "n_interactions_start" not in b or b["steps"] <= 0 or b["stock_wall_s"] <= 0:
            continue
        n_job = (b["n_interactions_start"] + b["n_interactions_end_job"]) / 2
        n_stock = (b["n_interactions_start_stock"] + b["n_interactions_end_stock"]) / 2
        if n_job > 0 and n_stock > 0:
            rows.append((b["job_wall_s"] / n_job) / (b["stock_wall_s"] / n_stock))
    return _median(rows) if rows else None


def summarise_replay(name: str, replay: dict) -> dict:
    """ms per step of the job and of its stock scene, their ratio and the job's breakdown by engine.

    ``replay`` is the ``replay.json`` of a `stock_replay` run. Per step figures are medians over
    the blocks (``ratio_vs_stock``: the median of the per-block ratios, each job block beside
    the stock block that followed it); the breakdown is over all blocks together: each
    engine's YADE ``execTime``, the job's timed Python between steps, and the rest of the
    job's wall time, as shares of that wall time (they add up to 1) and ms per step.
    """
    blocks = replay["blocks"]
    if not blocks:
        raise ValueError(f"{name}: the replay measured no block")
    steps = sum(b["steps"] for b in blocks)
    job_wall = sum(b["job_wall_s"] for b in blocks)
    stock_wall = sum(b["stock_wall_s"] for b in blocks)

    def per(key):
        return [1e3 * b[key] / b["steps"] for b in blocks if b["steps"] > 0]

    job_ms, stock_ms = per("job_wall_s"), per("stock_wall_s")
    stock_engines = {(e["engine"], e["label"]): e for e in replay["engines_stock"]}
    rows, accounted = [], 0.0
    for e in replay["engines_job"]:
        s = stock_engines.get((e["engine"], e["label"]))
        rows.append(
            {
                "part": _engine_part(e["engine"], e["label"]),
                "kind": "engine",
                "engine": e["engine"],
                "label": e["label"],
                "exec_count": e["exec_count"],
                "seconds": e["exec_time_s"],
                "stock_ms_per_step": 1e3 * s["exec_time_s"] / steps if s else None,
            }
        )
        accounted += e["exec_time_s"]
    for key, seconds in replay["python_s"].items():
        rows.append(
            {
                "part": _PYTHON_PARTS.get(key, key),
                "kind": "python",
                "engine": None,
                "label": key,
                "exec_count": replay["python_calls"].get(key),
                "seconds": seconds,
                "stock_ms_per_step": None,
            }
        )
        accounted += seconds
    stock_rest = stock_wall - sum(e["exec_time_s"] for e in replay["engines_stock"])
    rows.append(
        {
            "part": _REST,
            "kind": "rest",
            "engine": None,
            "label": "rest",
            "exec_count": None,
            "seconds": job_wall - accounted,
            "stock_ms_per_step": 1e3 * stock_rest / steps,
        }
    )
    for r in rows:
        r["share"] = r["seconds"] / job_wall if job_wall > 0 else float("nan")
        r["ms_per_step"] = 1e3 * r.pop("seconds") / steps
    rows.sort(key=lambda r: -r["share"])
    # what the job adds to YADE's own engines, from within the job's own blocks (steadier on a loaded
    # machine than job / stock, whose blocks see different loads): 1 / (1 - share of the parts stock lacks)
    extra = sum(r["share"] for r in rows if r["stock_ms_per_step"] is None)
    snap, job, stock = replay["snapshot"], replay["job_at_load"], replay["stock_at_load"]
    counted = [b for b in blocks if "n_interactions_start" in b]

    def mean_interactions(start_key, end_key):
        if not counted:
            return None
        return sum(b["steps"] * (b[start_key] + b[end_key]) / 2 for b in counted) / sum(b["steps"] for b in counted)

    n_mean_job = mean_interactions("n_interactions_start", "n_interactions_end_job")
    n_mean_stock = mean_interactions("n_interactions_start_stock", "n_interactions_end_stock")
    return {
        "name": name,
        "job": replay["job"],
        "n_bodies": snap["n_bodies"],
        "n_interactions": snap["n_interactions"],
        "n_bodies_job_resumed": job["n_bodies"],
        "n_interactions_job_resumed": job["n_interactions"],
        "n_bodies_stock": stock["n_bodies"],
        "n_interactions_stock": stock["n_interactions"],
        "n_interactions_end_job": replay["end_job"]["n_interactions"],
        "n_interactions_end_stock": replay["end_stock"]["n_interactions"],
        # real interactions over the blocks (steps-weighted mean of each block's start and end)
        "n_interactions_mean_job": n_mean_job,
        "n_interactions_mean_stock": n_mean_stock,
        "block_interactions_at_start": [[b["n_interactions_start"], b["n_interactions_start_stock"]] for b in counted],
        "stock_synced_each_block": bool(replay.get("stock_synced_each_block", False)),
        "stock_syncs": int(replay.get("stock_syncs", 0)),
        # the null measurement (PAVEDEM_BENCH_JOBS_NULL=1): the job's Python engines off from its resume on
        "null": bool(replay.get("null", False)),
        "nulled_engines": replay.get("nulled_engines", []),
        "python_calls_in_warmup": replay.get("python_calls_in_warmup"),
        # blocks in which the job's driven bodies moved otherwise than the stock scene's (None: a replay
        # from before the record), and the ratio over the other blocks (None unless every block has it)
        "blocks_kinematics_differ": [b.get("kinematics_differ") for b in blocks],
        "ratio_vs_stock_steady": _steady_ratio(blocks),
        "dt_s": snap["dt_s"],
        "dt_s_job_resumed": job["dt_s"],
        "dt_s_stock": stock["dt_s"],
        "law_functors_job": job.get("law_functors"),
        "law_functors_stock": stock.get("law_functors"),
        "n_python_engines_job": job.get("n_python_engines"),
        "n_python_engines_stock": stock.get("n_python_engines"),
        "snapshot_iter": snap["iter"],
        "snapshot_file": snap["file"],
        "warmup_steps": replay["warmup_steps"],
        "checkpoint_write_s": snap.get("checkpoint_write_s"),
        "snapshot_reused": bool(snap.get("reused")),
        "loading_steps_before_snapshot": snap.get("loading_steps_before"),
        "steps": steps,
        "blocks": len(blocks),
        "stop_reason": replay["stop_reason"],
        "ms_per_step_job": _median(job_ms),
        "ms_per_step_stock": _median(stock_ms),
        "cpu_ms_per_step_job": _median(per("job_cpu_s")),
        "cpu_ms_per_step_stock": _median(per("stock_cpu_s")),
        "ratio_vs_stock": _median([j / s for j, s in zip(job_ms, stock_ms) if s > 0]),
        "ratio_vs_stock_cpu": _median([j / s for j, s in zip(per("job_cpu_s"), per("stock_cpu_s")) if s > 0]),
        "ratio_per_interaction": _per_interaction_ratio(blocks),
        "python_share": extra,
        "ratio_from_breakdown": 1.0 / (1.0 - extra) if extra < 1 else float("inf"),
        "block_ms_per_step_job": job_ms,
        "block_ms_per_step_stock": stock_ms,
        "wall_s_job": job_wall,
        "wall_s_stock": stock_wall,
        "breakdown": rows,
        "dropped_engines": replay["dropped_engines"],
        "laws": replay.get("laws"),
        # the runtime's own timers over the same steps (inside the PyRunners: their execTime less the call)
        "own_ms_per_step": {k: 1e3 * v / steps for k, v in replay.get("own_timers_s", {}).items()},
    }


def _pct(x: float) -> str:
    return f"{100 * x:5.1f} %"


def _checkpoint_line(j: dict) -> str:
    """The cost of one checkpoint write, beside the interval at which workflow steps write them."""
    import inspect

    from pavedem.workflows.steps import yade_step
    from pavedem.yade_scripts.runtime.context import checkpoint_interval_after

    if j.get("checkpoint_write_s") is None:
        return "  checkpoint write: not measured"
    configured = inspect.signature(yade_step).parameters["checkpoint_interval_s"].default
    interval = checkpoint_interval_after(configured, j["checkpoint_write_s"])  # what a run stretches it to
    return (
        f"  checkpoint write (not in the blocks): {j['checkpoint_write_s']:.2f} s, "
        f"{100 * j['checkpoint_write_s'] / interval:.2f} % of a run at one every {interval:g} s"
    )


def _interactions_line(j: dict) -> str:
    """How alike the two scenes stayed: their mean real interactions over the blocks."""
    if j.get("n_interactions_mean_job") is None:
        return "  interactions over the blocks: not recorded"
    how = (
        "each stock block started from the job's scene at the start of its block"
        if j["stock_synced_each_block"]
        else "the stock scene ran on from the snapshot"
    )
    per = j.get("ratio_per_interaction")
    return (
        f"  real interactions over the blocks (mean): job {j['n_interactions_mean_job']:,.0f}, stock "
        f"{j['n_interactions_mean_stock']:,.0f} ({how})" + (f"; ratio per contact {per:.3f}" if per is not None else "")
    )


def report_text(result: dict) -> str:
    """The benchmark's result as the text ``pavedem bench jobs`` prints."""
    jobs = result["jobs"]
    head = (
        f"{'job':<24} {'bodies':>7} {'contacts':>9} {'steps':>7} {'job ms/step':>12} {'stock ms/step':>14} "
        f"{'ratio':>6} {'(CPU)':>6}  top costs (share of the job's time)"
    )
    lines = [
        f"pavedem bench jobs{' --quick' if result['quick'] else ''}: each study's engine job as pavedem runs it "
        "(resumed from its own checkpoint at the start of its loading) beside the same saved scene (bodies, "
        f"contacts, time step) stepped by stock YADE without Python engines; {result['threads']} YADE thread(s)",
        "(ms per step: wall, median of the interleaved job / stock blocks; ratio: median of the per-block "
        "ratios, each job block against the stock block after it, by wall and by CPU time; on a loaded machine "
        "the CPU ratio is the steadier one)",
        *(
            [
                "NULL MEASUREMENT: the job's Python engines were off from its resume on; both scenes step the same "
                "physics but in blocks where the job's driven bodies moved otherwise (below), so each ratio is what "
                "the comparison itself costs (1 when the two scenes step alike)"
            ]
            if any(j.get("null") for j in jobs)
            else []
        ),
        head,
        "-" * len(head),
    ]
    for j in jobs:
        top = ", ".join(f"{r['part'].split(' (')[0]} {100 * r['share']:.0f} %" for r in j["breakdown"][:3])
        lines.append(
            f"{j['name']:<24} {j['n_bodies']:>7,d} {j['n_interactions']:>9,d} {j['steps']:>7,d} "
            f"{j['ms_per_step_job']:>12.3f} {j['ms_per_step_stock']:>14.3f} {j['ratio_vs_stock']:>6.2f} "
            f"{j['ratio_vs_stock_cpu']:>6.2f}  {top}"
        )
    worst = max(jobs, key=lambda j: j["ratio_vs_stock"])
    if result.get("null"):
        for j in jobs:
            differ = j["blocks_kinematics_differ"]
            steady = j["ratio_vs_stock_steady"]
            lines.append(
                f"{j['name']}: null ratio {j['ratio_vs_stock']:.3f} over all blocks; "
                + (
                    f"{steady:.3f} over the {differ.count(False)} blocks whose driven bodies moved alike in both scenes"
                    if steady is not None
                    else "driven bodies not recorded (an older replay)"
                )
                + f"; Python engine calls between the resume and the timing: {j['python_calls_in_warmup']}"
            )
    else:
        lines.append(
            f"target: every ratio <= {TARGET_RATIO} (issue 16): "
            f"{'met' if result['meets_target'] else 'MISSED'} (largest {worst['ratio_vs_stock']:.2f}, {worst['name']}; "
            f"by CPU time {'met' if result['meets_target_cpu'] else 'missed'}, largest {result['ratio_max_cpu']:.2f})"
        )
    for j in jobs:
        lines += [
            "",
            f"{j['name']} ({j['job']}, {j['preset']} preset{', tiny' if result['quick'] else ''}): "
            f"{j['n_bodies']:,d} bodies, {j['n_interactions']:,d} interactions at the snapshot (step "
            f"{j['snapshot_iter']:,d}, {j['loading_steps_before_snapshot'] or 0:,d} steps into the loading; resumed job {j['n_bodies_job_resumed']:,d} / "
            f"{j['n_interactions_job_resumed']:,d}, stock replay {j['n_bodies_stock']:,d} / "
            f"{j['n_interactions_stock']:,d}{'; snapshot of an earlier run' if j['snapshot_reused'] else ''}), dt {j['dt_s']:.3g} s, {j['warmup_steps']:,d} warm-up steps, "
            f"{j['steps']:,d} timed steps in {j['blocks']} blocks ({j['stop_reason']})",
            f"  job {j['ms_per_step_job']:.3f} ms/step (CPU {j['cpu_ms_per_step_job']:.3f}), stock "
            f"{j['ms_per_step_stock']:.3f} ms/step (CPU {j['cpu_ms_per_step_stock']:.3f}), ratio "
            f"{j['ratio_vs_stock']:.3f} (CPU {j['ratio_vs_stock_cpu']:.3f}; from the breakdown "
            f"{j['ratio_from_breakdown']:.3f}: {100 * j['python_share']:.1f} % of the job outside YADE's engines); per block job "
            + " ".join(f"{x:.2f}" for x in j["block_ms_per_step_job"])
            + ", stock "
            + " ".join(f"{x:.2f}" for x in j["block_ms_per_step_stock"])
            + " ms/step"
            + (
                f"; law pass interval k = {j['laws']['k_end']} at the end, {j['laws']['passes']} passes"
                if j.get("laws")
                else ""
            ),
            _interactions_line(j),
            _checkpoint_line(j),
            *(
                f"  {k.replace('_', ' ')} by the runtime's own timer: {v:.3f} ms/step"
                for k, v in j["own_ms_per_step"].items()
            ),
            f"  {'part':<58} {'share':>7} {'ms/step':>9} {'stock ms/step':>14}",
        ]
        for r in j["breakdown"]:
            stock = "" if r["stock_ms_per_step"] is None else f"{r['stock_ms_per_step']:.3f}"
            lines.append(f"  {r['part']:<58} {_pct(r['share']):>7} {r['ms_per_step']:>9.3f} {stock:>14}")
    lines += ["", f"run directory (snapshots, engine logs): {result['run_dir']}"]
    return "\n".join(lines)
