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

import os
import re
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from pavedem.yade_scripts.bench_jobs_summary import TARGET_RATIO, report_text, summarise_replay

__all__ = ["run_bench", "bench_jobs", "summarise_replay", "BenchJob", "TARGET_RATIO", "QUICK_OVERRIDES"]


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


def _cai_jobs(root: Path, quick: bool, preset: str, timeout_s: float, sizes: dict, rates_1_s=None) -> list:
    """One job per lab rate (``rates_1_s``, else the case's three; one in --quick); loading from the `load` stage."""
    from pavedem.workflows.cai2013 import CaiCsr, csr_params
    from pavedem.workflows.specimen import specimen_inputs, specimen_step

    case, overrides = _case("cai2013-csr", preset, quick)
    maker = CaiCsr(case=case, rates_1_s=CAI_RATES_QUICK if quick else rates_1_s)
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


STUDIES = ("dfos-4pb", "cai2013-csr", "yi2021-dynmod")  # the studies the benchmark times, in its order


def _check_only(only, field: str) -> None:
    """``only`` (study names to keep, or None) must name studies the benchmark times."""
    from pavedem.errors import InputError

    unknown = sorted(set(only or ()) - set(STUDIES))
    if unknown:
        raise InputError(field, ",".join(unknown), f"study names among {', '.join(STUDIES)}")


def bench_jobs(
    root,
    quick: bool = False,
    cai_preset: str = "paper",
    only=None,
    timeout_s: float = 6 * 3600.0,
    cai_rates_1_s=None,
):
    """The benchmark's jobs, their specimens built (``specimen_step``) under ``root/specimens``.

    ``quick``: tiny scenes, 3 blocks of a chunk each. Otherwise the quick presets of dfos-4pb
    and yi2021-dynmod (5 blocks of at least 600 steps) and cai2013-csr at ``cai_preset``
    (default the paper specimen) at the case's three rates (3 blocks of a recording chunk each,
    about 5,000 steps at the paper preset; ``cai_rates_1_s``: some of the lab rates only). ``only``:
    study names to keep (None: all).
    """
    root = Path(root)
    small = {"blocks": 3, "block_steps": 1} if quick else {"blocks": 5, "block_steps": 600}
    cai = {"blocks": 3, "block_steps": 1}
    makers = {
        "dfos-4pb": lambda: _dfos_jobs(root, quick, timeout_s, small),
        "cai2013-csr": lambda: _cai_jobs(root, quick, "quick" if quick else cai_preset, timeout_s, cai, cai_rates_1_s),
        "yi2021-dynmod": lambda: _yi_jobs(root, quick, timeout_s, small),
    }
    _check_only(only, "only")
    jobs = []
    for study in STUDIES:  # the one list of the benchmark's studies (makers has one entry each)
        if only is None or study in only:
            jobs += makers[study]()
    return jobs


def _flag(name: str, text: str | None) -> bool:
    """An on/off environment setting: unset, ``0`` or ``1``."""
    if text is None or text.strip() in ("", "0"):
        return False
    if text.strip() == "1":
        return True
    from pavedem.errors import InputError

    raise InputError(name, text, "0 or 1")


def _rates_override(text: str | None, quick: bool = False):
    """``PAVEDEM_BENCH_JOBS_CAI_RATES``: a comma list of distinct lab strain rates (1/s) for cai2013-csr;
    None if unset or blank. Refused with ``quick`` (the tiny specimen is timed at 0.005 1/s only)."""
    if text is None or not text.strip():
        return None
    from pavedem.cli.study_options import comma_list
    from pavedem.config.validation import repeated_tags
    from pavedem.errors import InputError

    name, expected = (
        "PAVEDEM_BENCH_JOBS_CAI_RATES",
        "a comma list of distinct positive strain rates in 1/s, e.g. 0.00005",
    )
    rates_1_s = comma_list(text, name, float, expected, positive=True)
    if repeated_tags(rates_1_s, lambda r: f"{r:g}"):
        raise InputError(name, text, expected)
    if quick:
        raise InputError(name, text, "unset with --quick (the tiny specimen is timed at 0.005 1/s only)")
    return rates_1_s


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
    is the null measurement: the job's Python engines are switched off from its resume on, so
    both scenes step the same physics but where the job's stages set the velocities of its
    driven bodies otherwise than the stock scene's (each block records it;
    ``ratio_vs_stock_steady`` leaves those blocks out): the ratio is then what the comparison
    itself costs.
    ``PAVEDEM_BENCH_JOBS_CAI_RATES`` (a comma list, e.g. ``0.00005``) times cai2013-csr at those
    lab rates only (refused with ``quick``). ``run_dir`` (default
    ``PAVEDEM_BENCH_JOBS_RUN_DIR``): a directory of an earlier run re-times the same snapshots
    (the jobs are not re-run up to their loading when their parameters are unchanged).
    """
    from pavedem.config.loader import PRESETS
    from pavedem.errors import InputError
    from pavedem.yade_scripts import run_yade_job
    from pavedem.yade_scripts.reader import read_json
    from pavedem.yade_scripts.runner import yade_threads

    # every setting is checked before anything is made (the temporary directory included)
    preset_field = "cai_preset" if cai_preset else "PAVEDEM_BENCH_JOBS_CAI_PRESET"
    cai_preset = cai_preset or os.environ.get("PAVEDEM_BENCH_JOBS_CAI_PRESET") or "paper"
    if cai_preset not in PRESETS:
        raise InputError(preset_field, cai_preset, f"one of {', '.join(PRESETS)}")
    only_field = "only"
    if only is None and os.environ.get("PAVEDEM_BENCH_JOBS_ONLY"):
        only = [s.strip() for s in os.environ["PAVEDEM_BENCH_JOBS_ONLY"].split(",") if s.strip()]
        only_field = "PAVEDEM_BENCH_JOBS_ONLY"
    _check_only(only, only_field)
    if skip_steps is None:
        text = os.environ.get("PAVEDEM_BENCH_JOBS_SKIP_STEPS") or "0"
        if not text.strip().isdigit():
            raise InputError("PAVEDEM_BENCH_JOBS_SKIP_STEPS", text, "a whole number of loading steps >= 0")
        skip_steps = int(text)
    elif int(skip_steps) < 0:
        raise InputError("skip_steps", skip_steps, "a whole number of loading steps >= 0")
    blocks = _blocks_override(os.environ.get("PAVEDEM_BENCH_JOBS_BLOCKS"))
    sync = _flag("PAVEDEM_BENCH_JOBS_SYNC", os.environ.get("PAVEDEM_BENCH_JOBS_SYNC"))
    null = _flag("PAVEDEM_BENCH_JOBS_NULL", os.environ.get("PAVEDEM_BENCH_JOBS_NULL"))
    cai_rates_1_s = _rates_override(os.environ.get("PAVEDEM_BENCH_JOBS_CAI_RATES"), quick)
    run_dir = run_dir or os.environ.get("PAVEDEM_BENCH_JOBS_RUN_DIR") or None
    root = Path(run_dir) if run_dir is not None else Path(tempfile.mkdtemp(prefix="pavedem-bench-jobs-"))
    timeout_s = 1800.0 if quick else 6 * 3600.0
    jobs = bench_jobs(
        root, quick=quick, cai_preset=cai_preset, only=only, timeout_s=timeout_s, cai_rates_1_s=cai_rates_1_s
    )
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
        # a null run's ratios are the comparison's, not the jobs': no target verdict
        "meets_target": None if null else all(r["ratio_vs_stock"] <= TARGET_RATIO for r in rows),
        "ratio_max_cpu": max(r["ratio_vs_stock_cpu"] for r in rows),
        "meets_target_cpu": None if null else all(r["ratio_vs_stock_cpu"] <= TARGET_RATIO for r in rows),
        "null": null,  # the null measurement: the ratios are the comparison's own, not a job's
        "cai_rates_1_s": list(cai_rates_1_s) if cai_rates_1_s else None,
        "run_dir": str(root),
    }
    result["text"] = report_text(result)
    return result
