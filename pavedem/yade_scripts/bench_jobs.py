"""`pavedem bench jobs`: each study's engine job per step beside its own scene stepped by stock YADE."""

# Driver side. What is measured (issue 16, item 1): every study's real engine job is run by the
# engine job `stock_replay`, which runs it as pavedem does up to its loading, saves the scene at
# the first chunk boundary of the loading (loads already moving) and loads it into a second YADE
# scene without any Python engine (law passes, sensor exchange, platen drive); then job blocks and
# stock blocks of the same number of steps alternate, so that other load on the machine falls on
# both alike (with PAVEDEM_BENCH_JOBS_SYNC=1 each stock block starts from the job's scene at the
# start of the job's block). ms per step: the median over the blocks; ratio: the median of the
# per-block ratios.

from __future__ import annotations

import math
import os
import re
import statistics
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["run_bench", "bench_jobs", "summarise_replay", "BenchJob", "TARGET_RATIO", "QUICK_OVERRIDES"]

TARGET_RATIO = 1.3  # issue 16: every job within 1.3 x its stock scene per step

# --quick: tiny scenes, seconds per job (the test runs these)
QUICK_OVERRIDES = {
    # a 200 x 50 x 50 mm beam of 5 mm balls (tests/conftest.py's TINY_BEAM is this list)
    "dfos-4pb": [
        "specimen.mould.length_m=0.2",
        "specimen.mould.width_m=0.05",
        "specimen.mould.height_m=0.05",
        "specimen.matrix.ball_radius_m=0.005",
        "specimen.gradation.min_size_m=0.0132",
        "sensor.core_height_m=0.015",
        "sensor.grid.axial_spacing_m=0.005",
        "test.support_span_m=0.15",
        "test.loading_span_m=0.05",
        "test.roller_length_m=0.06",
        "test.n_stages=3",
        "test.stage_travel_m=0.0001",
        "test.zone_half_length_m=0.025",
        "test.hold_max_steps=3000",
        # a 480-ball beam has loose balls that keep YADE's unbalanced-force ratio near 0.5 whatever the
        # hold; the reaction balance (5 %) still has to hold
        "test.unbalanced_tolerance=1.0",
        "test.kinetic_energy_tolerance=0.05",
    ],
    # a cylinder of radius 8 mm, height 16 mm, spheres of 2-4 mm (as tests/test_cai2013.py's)
    "cai2013-csr": [
        "specimen.mould.radius_m=0.008",
        "specimen.mould.height_m=0.016",
        "specimen.mould.facet_segments=24",
        "specimen.gradation.sieve_sizes_m=[0.004, 0.0028, 0.002]",
        "specimen.gradation.passing_percent=[100.0, 50.0, 0.0]",
        "specimen.gradation.min_size_m=0.002",
        "specimen.packing.initial_radius_scale=0.6",
        "specimen.packing.growth_passes=20",
        "specimen.packing.steps_per_pass=40",
        "specimen.packing.relax_max_steps=1500",
        "specimen.packing.stress_target_pa=20000.0",
        "specimen.packing.floater_max_rounds=20",
        "specimen.packing.reduction_refinements=2",
        "test.final_strain=0.003",
        "test.n_records=30",
        "test.density_scaling=100.0",
        "test.speed_factor=200.0",
        "test.equilibrate_max_steps=3000",
    ],
    # a cylinder of radius 20 mm, height 40 mm, 2.5 mm balls (as tests/test_dynamic_modulus_workflow.py's)
    "yi2021-dynmod": [
        "specimen.mould.radius_m=0.02",
        "specimen.mould.height_m=0.04",
        "specimen.matrix.ball_radius_m=0.0025",
        "test.n_cycles=2",
        "test.fit_cycles=1.5",
        "test.simulated_frequency_hz=2000",
    ],
}
YI_FREQUENCY_HZ = 10.0
CAI_RATES_QUICK = (0.005,)


@dataclass
class BenchJob:
    """One engine job of the benchmark: what `stock_replay` runs and where its loading starts and ends."""

    name: str
    study: str
    preset: str
    job: str
    params: dict
    seed: int
    loading_stages: tuple
    stop_stages: tuple = ("report",)
    blocks: int = 5
    block_steps: int = 600
    skip_steps: int = 0
    sync_stock: bool = False
    null: bool = False
    overrides: list = field(default_factory=list)

    def replay_params(self) -> dict:
        return {
            "job": self.job,
            "job_params": self.params,
            "seed": self.seed,
            "loading_stages": list(self.loading_stages),
            "stop_stages": list(self.stop_stages),
            "blocks": self.blocks,
            "block_steps": self.block_steps,
            "skip_steps": self.skip_steps,
            "sync_stock": self.sync_stock,
            "null": self.null,
        }


def _case(name: str, preset: str, quick: bool):
    from pavedem.config import load_case

    overrides = QUICK_OVERRIDES[name] if quick else []
    return load_case(name, preset=preset, overrides=overrides), overrides


def _dfos_jobs(root: Path, quick: bool, timeout_s: float, sizes: dict) -> list:
    """Condition I (no sensor) and II (with the coupled sensor), quick preset; loading from stage 1."""
    from pavedem.workflows.bending import bending_params
    from pavedem.workflows.dfos_4pb import DfosFourPointBending, condition_cases, reference_params, sensor_job_params
    from pavedem.workflows.specimen import specimen_inputs, specimen_step

    case, overrides = _case("dfos-4pb", "quick", quick)
    _, test = DfosFourPointBending(case=case).validate()[0]
    case_i, case_ii = condition_cases(case)
    seed = case.seed
    spec_i = specimen_step(
        root / "specimens" / "dfos-4pb-I", specimen_inputs(case_i, seed), progress=False, timeout_s=timeout_s
    )
    spec_ii = specimen_step(
        root / "specimens" / "dfos-4pb-II", specimen_inputs(case_ii, seed), progress=False, timeout_s=timeout_s
    )
    p_i = reference_params(case, test, spec_i / "bodies.npz")
    p_ii = bending_params(case_ii, test, spec_ii / "bodies.npz", sensor=sensor_job_params(case_ii))
    return [
        BenchJob(
            f"dfos-4pb {c}",
            "dfos-4pb",
            case.preset,
            "four_point_bending",
            p,
            seed,
            ("stage-1",),
            overrides=overrides,
            **sizes,
        )
        for c, p in (("I", p_i), ("II", p_ii))
    ]


def _cai_jobs(root: Path, quick: bool, preset: str, timeout_s: float, sizes: dict, rates=None) -> list:
    """One job per lab rate (``rates``, else the case's three; one in --quick); loading from the `load` stage."""
    from pavedem.workflows.cai2013 import CaiCsr, csr_params
    from pavedem.workflows.specimen import specimen_inputs, specimen_step

    case, overrides = _case("cai2013-csr", preset, quick)
    maker = CaiCsr(case=case, rates_1_s=CAI_RATES_QUICK if quick else rates)
    test = maker.validate()
    strength = maker.strengths(test)[0]
    spec = specimen_step(
        root / "specimens" / f"cai2013-csr-{case.preset}",
        specimen_inputs(case, case.seed),
        progress=False,
        timeout_s=timeout_s,
    )
    return [
        BenchJob(
            f"cai2013-csr {rate:g} 1/s",
            "cai2013-csr",
            case.preset,
            "uniaxial_csr",
            csr_params(case, test, rate, strength, spec / "bodies.npz"),
            case.seed,
            ("load",),
            overrides=overrides,
            **sizes,
        )
        for rate in test.rates_1_s
    ]


def _yi_jobs(root: Path, quick: bool, timeout_s: float, sizes: dict) -> list:
    """The unaged state at one frequency, quick preset; loading from the `load` stage."""
    from pavedem.workflows.specimen import specimen_inputs, specimen_step
    from pavedem.workflows.yi2021 import Yi2021DynamicModulus, ageing_contacts, dynmod_params

    case, overrides = _case("yi2021-dynmod", "quick", quick)
    maker = Yi2021DynamicModulus(case=case, ageing=("none",), frequencies_hz=(YI_FREQUENCY_HZ,))
    test = maker.validate()
    sets = maker.burgers_sets(test)
    # as Yi2021DynamicModulus.make builds one state's contacts
    as_written = test.contacts_from == "case" and not maker.burgers_macro
    contacts = ageing_contacts(
        case.contacts.to_job(),
        "none",
        test.target_poisson,
        None if as_written else sets["none"],
        test.burgers_share,
        paper_tables=test.contacts_from == "paper-tables",
    )
    spec = specimen_step(
        root / "specimens" / "yi2021-dynmod", specimen_inputs(case, case.seed), progress=False, timeout_s=timeout_s
    )
    params = dynmod_params(case, test, spec / "bodies.npz", contacts, YI_FREQUENCY_HZ)
    return [
        BenchJob(
            f"yi2021-dynmod {YI_FREQUENCY_HZ:g} Hz",
            "yi2021-dynmod",
            case.preset,
            "dynamic_modulus",
            params,
            case.seed,
            ("load",),
            overrides=overrides,
            **sizes,
        )
    ]


def bench_jobs(
    root, quick: bool = False, cai_preset: str = "paper", only=None, timeout_s: float = 6 * 3600.0, cai_rates=None
):
    """The benchmark's jobs, their specimens built (``specimen_step``) under ``root/specimens``.

    ``quick``: tiny scenes, 3 blocks of a chunk each. Otherwise the quick presets of dfos-4pb
    and yi2021-dynmod (5 blocks of at least 600 steps) and cai2013-csr at ``cai_preset``
    (default the paper specimen) at the case's three rates (3 blocks of a recording chunk each,
    about 5,000 steps at the paper preset; ``cai_rates``: some of the lab rates only). ``only``:
    study names to keep (None: all).
    """
    root = Path(root)
    small = {"blocks": 3, "block_steps": 1} if quick else {"blocks": 5, "block_steps": 600}
    cai = {"blocks": 3, "block_steps": 1}
    makers = {
        "dfos-4pb": lambda: _dfos_jobs(root, quick, timeout_s, small),
        "cai2013-csr": lambda: _cai_jobs(root, quick, "quick" if quick else cai_preset, timeout_s, cai, cai_rates),
        "yi2021-dynmod": lambda: _yi_jobs(root, quick, timeout_s, small),
    }
    unknown = sorted(set(only or ()) - set(makers))
    if unknown:
        from pavedem.errors import InputError

        raise InputError("bench jobs: only", unknown, f"study names among {', '.join(makers)}")
    jobs = []
    for study, make in makers.items():
        if only is None or study in only:
            jobs += make()
    return jobs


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
        "n_interactions_mean_job": mean_interactions("n_interactions_start", "n_interactions_end_job"),
        "n_interactions_mean_stock": mean_interactions("n_interactions_start_stock", "n_interactions_end_stock"),
        "block_interactions_at_start": [[b["n_interactions_start"], b["n_interactions_start_stock"]] for b in counted],
        "stock_synced_each_block": bool(replay.get("stock_synced_each_block", False)),
        "stock_syncs": int(replay.get("stock_syncs", 0)),
        # the null measurement (PAVEDEM_BENCH_JOBS_NULL=1): the job's Python engines were off while timed
        "null": bool(replay.get("null", False)),
        "nulled_engines": replay.get("nulled_engines", []),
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

    if j.get("checkpoint_write_s") is None:
        return "  checkpoint write: not measured"
    interval = inspect.signature(yade_step).parameters["checkpoint_interval_s"].default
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
    return (
        f"  real interactions over the blocks (mean): job {j['n_interactions_mean_job']:,.0f}, stock "
        f"{j['n_interactions_mean_stock']:,.0f} ({how})"
    )


def _text(result: dict) -> str:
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
                "NULL MEASUREMENT: the job's Python engines were switched off while timed; both scenes step the same "
                "physics, so each ratio is the comparison's own bias (1 when the two scenes step alike)"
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


def _flag(name: str, text: str | None) -> bool:
    """An on/off environment setting: unset, ``0`` or ``1``."""
    if text is None or text.strip() in ("", "0"):
        return False
    if text.strip() == "1":
        return True
    from pavedem.errors import InputError

    raise InputError(name, text, "0 or 1")


def _rates_override(text: str | None):
    """``PAVEDEM_BENCH_JOBS_CAI_RATES``: a comma list of lab strain rates (1/s) for cai2013-csr; None if unset."""
    if text is None or not text.strip():
        return None
    try:
        rates = tuple(float(x) for x in text.split(","))
    except ValueError:
        rates = ()
    if not rates or not all(math.isfinite(r) and r > 0 for r in rates):
        from pavedem.errors import InputError

        raise InputError(
            "PAVEDEM_BENCH_JOBS_CAI_RATES", text, "a comma list of positive strain rates in 1/s, e.g. 0.00005"
        )
    return rates


def _blocks_override(text: str | None):
    """``PAVEDEM_BENCH_JOBS_BLOCKS``: ``N`` (blocks) or ``NxSTEPS`` (blocks of at least STEPS steps); None if unset."""
    if not text:
        return None
    m = re.fullmatch(r"\s*([1-9][0-9]*)\s*(?:x\s*([1-9][0-9]*))?\s*", text)
    if m is None:
        from pavedem.errors import InputError

        raise InputError("PAVEDEM_BENCH_JOBS_BLOCKS", text, "N or NxSTEPS with positive integers, e.g. 3x200")
    return int(m.group(1)), (int(m.group(2)) if m.group(2) else None)


def run_bench(
    quick: bool = False, run_dir=None, cai_preset: str | None = None, only=None, skip_steps: int | None = None
) -> dict:
    """Every job's ms per step against its stock scene, the ratios against the 1.3 target, breakdowns.

    ``cai_preset`` (default ``PAVEDEM_BENCH_JOBS_CAI_PRESET`` or ``paper``; ignored with
    ``quick``) picks the cai2013-csr specimen; ``only`` (default ``PAVEDEM_BENCH_JOBS_ONLY``, a
    comma list) keeps some studies (dfos-4pb, cai2013-csr, yi2021-dynmod); ``skip_steps``
    (default ``PAVEDEM_BENCH_JOBS_SKIP_STEPS`` or 0) runs that many loading steps before the
    snapshot, to time a later part of the loading (the cai2013 paper runs pass more often as
    bonds near failure: 498,200 loading steps per rate, the peaks at 58-100 % of them).
    ``PAVEDEM_BENCH_JOBS_BLOCKS`` (``N`` or ``NxSTEPS``) changes the number and length of the
    timed blocks. ``PAVEDEM_BENCH_JOBS_SYNC=1`` starts every stock block from the job's scene at
    the start of the job's block (default: the stock scene runs on from the snapshot; see
    ``stock_replay.Replay`` for what each way costs the comparison). ``PAVEDEM_BENCH_JOBS_NULL=1``
    is the null measurement: the job's Python engines are switched off when the timing starts,
    so both scenes step the same physics and each ratio is the comparison's own bias.
    ``PAVEDEM_BENCH_JOBS_CAI_RATES`` (a comma list, e.g. ``0.00005``) times cai2013-csr at those
    lab rates only (not with ``quick``). ``run_dir`` (default
    ``PAVEDEM_BENCH_JOBS_RUN_DIR``): a directory of an earlier run re-times the same snapshots
    (the jobs are not re-run up to their loading when their parameters are unchanged).
    """
    from pavedem.yade_scripts import run_yade_job
    from pavedem.yade_scripts.reader import read_json
    from pavedem.yade_scripts.runner import yade_threads

    cai_preset = cai_preset or os.environ.get("PAVEDEM_BENCH_JOBS_CAI_PRESET") or "paper"
    if only is None and os.environ.get("PAVEDEM_BENCH_JOBS_ONLY"):
        only = [s.strip() for s in os.environ["PAVEDEM_BENCH_JOBS_ONLY"].split(",") if s.strip()]
    if skip_steps is None:
        skip_steps = int(os.environ.get("PAVEDEM_BENCH_JOBS_SKIP_STEPS") or 0)
    run_dir = run_dir or os.environ.get("PAVEDEM_BENCH_JOBS_RUN_DIR") or None
    root = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix="pavedem-bench-jobs-"))
    timeout_s = 1800.0 if quick else 6 * 3600.0
    # the settings are checked before any specimen is built
    blocks = _blocks_override(os.environ.get("PAVEDEM_BENCH_JOBS_BLOCKS"))
    sync = _flag("PAVEDEM_BENCH_JOBS_SYNC", os.environ.get("PAVEDEM_BENCH_JOBS_SYNC"))
    null = _flag("PAVEDEM_BENCH_JOBS_NULL", os.environ.get("PAVEDEM_BENCH_JOBS_NULL"))
    cai_rates = _rates_override(os.environ.get("PAVEDEM_BENCH_JOBS_CAI_RATES"))
    jobs = bench_jobs(root, quick=quick, cai_preset=cai_preset, only=only, timeout_s=timeout_s, cai_rates=cai_rates)
    rows = []
    for job in jobs:
        job.skip_steps, job.sync_stock, job.null = int(skip_steps), sync, null
        if blocks is not None:
            job.blocks, job.block_steps = blocks[0], blocks[1] or job.block_steps
        step_dir = root / re.sub(r"[^A-Za-z0-9.]+", "-", job.name).strip("-")
        run_yade_job("stock_replay", job.replay_params(), step_dir, seed=job.seed, timeout_s=timeout_s)
        row = summarise_replay(job.name, read_json(step_dir, "replay.json"))
        row.update(study=job.study, preset=job.preset, overrides=job.overrides, run_dir=str(step_dir))
        rows.append(row)
    result = {
        "quick": quick,
        "cai_preset": "quick" if quick else cai_preset,
        "jobs": rows,
        "threads": yade_threads(),
        "target_ratio_max": TARGET_RATIO,
        "ratio_max": max(r["ratio_vs_stock"] for r in rows),
        "meets_target": all(r["ratio_vs_stock"] <= TARGET_RATIO for r in rows),
        "ratio_max_cpu": max(r["ratio_vs_stock_cpu"] for r in rows),
        "meets_target_cpu": all(r["ratio_vs_stock_cpu"] <= TARGET_RATIO for r in rows),
        "run_dir": str(root),
    }
    result["text"] = _text(result)
    return result
