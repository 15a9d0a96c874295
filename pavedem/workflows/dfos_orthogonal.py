"""Workflow `dfos-orthogonal`: the DFOS study's L16(4^3) sensor sweep as a batch, into ANOVA and ranges."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import Field

from pavedem.analysis.designs import builtin_design
from pavedem.config.validation import SummaryModel
from pavedem.errors import InputError
from pavedem.workflows.bending import (
    bending_params,
    bending_step,
    bending_test,
    read_bending,
    roller_friction,
    step_beam_modulus_pa,
)
from pavedem.workflows.dfos_4pb import condition_cases, pair_result, reference_params, sensor_job_params
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import STEP_TIME_LIMIT_S

__all__ = ["DfosOrthogonal", "OrthogonalSummary", "sensor_variant", "run_sensor_variant", "DESIGN", "FACTOR_KEYS"]

DESIGN = "dfos-table9"  # the study's L16(4^3) runs, factors modulus_pa, width_m, height_m
# design factor -> key in a batch run's document ({"case": <case>, "reference_root": ...})
FACTOR_KEYS = {
    "modulus_pa": "case.sensor.modulus_pa",
    "width_m": "case.sensor.width_m",
    "height_m": "case.sensor.height_m",
}
RUN_ONE = "pavedem.workflows.dfos_orthogonal:run_sensor_variant"


def sensor_variant(case, modulus_pa: float, width_m: float, height_m: float):
    """The case with a rectangular sensor of this modulus and section (channel follows it).

    Re-validated as a whole, so a section that does not fit the beam is refused here with
    the case file's own message (exit 2).
    """
    from pavedem.config.case import Case
    from pavedem.config.validation import validate_model

    doc = case.model_dump(mode="json")
    doc["sensor"].update(
        section="rectangular", modulus_pa=float(modulus_pa), width_m=float(width_m), height_m=float(height_m)
    )
    return validate_model(Case, doc, f"{case.name} sensor {modulus_pa:g} Pa, {width_m * 1e3:g} x {height_m * 1e3:g} mm")


def _reference_dir(root, seed: int) -> Path:
    return Path(root) / f"seed-{seed}" / "condition-I"


def run_sensor_variant(doc: dict, run_dir) -> dict:
    """One run of the sweep (a batch ``run_one``): Condition II with this sensor, then the coefficient.

    ``doc``: ``case`` (the full case with the run's sensor), ``reference_root`` (where the
    Condition I run of each seed lives) and ``timeout_s``. The specimen is built with the
    run's channel and the case seed (the same aggregate draw as Condition I).
    """
    from pavedem.config.case import Case
    from pavedem.config.validation import validate_model

    run_dir = Path(run_dir)
    case = validate_model(Case, doc["case"], str(run_dir / "case.json"))
    test = bending_test(case)
    timeout_s = float(doc.get("timeout_s", STEP_TIME_LIMIT_S))
    cond_i = read_bending(_reference_dir(doc["reference_root"], case.seed))
    spec = specimen_step(run_dir, specimen_inputs(case, case.seed), progress=False, timeout_s=timeout_s)
    params = bending_params(case, test, spec / "bodies.npz", sensor=sensor_job_params(case))
    cond_ii = bending_step(run_dir, "condition-II", params, case.seed, progress=False, timeout_s=timeout_s)
    r = pair_result(case.seed, test.loading_span_m, cond_i, cond_ii)
    c = r["coefficient"]
    st = cond_ii["stages"]
    return {
        "coefficient": c["through_origin"],
        "coefficient_ci_low": c["through_origin_ci"][0],
        "coefficient_ci_high": c["through_origin_ci"][1],
        "coefficient_with_intercept": c["with_intercept"],
        "r2": c["r2"],
        "n_stages": c["n_stages"],
        "quasi_static": bool(r["quasi_static_I"] and r["quasi_static_II"]),
        "final_load_n": float(st["load_n"][-1]),
        "final_dfos_strain": float(st["zone_strain_dfos"][-1]),
        "final_reference_strain": float(cond_i["stages"]["zone_strain_reference"][-1]),
        "n_spheres": int(cond_ii["summary"]["n_spheres"]),
        "steps": int(st["iter"][-1]),
        "engine_wall_s": round(float(cond_ii["wall_s"]), 1),
    }


class OrthogonalSummary(SummaryModel):
    """``summary.json`` of a dfos-orthogonal run (further fields are allowed and kept)."""

    seeds: int = Field(ge=1, description="repeats per design run")
    design: str = Field(description="the orthogonal array")
    batch_runs: int = Field(description="runs in the batch (design runs x seeds)")
    finished: int = Field(description="batch runs finished (or skipped as finished before)")
    failed: int = Field(description="batch runs that failed")
    coefficients: list = Field(
        description="per design run: factors (modulus_pa, width_m, height_m), coefficient, "
        "paper_coefficient (dimensionless)"
    )
    ranking: list = Field(description="factors by range of the mean coefficient, largest first")
    paper_ranking: list = Field(description="the same for the paper's Table 9")
    beam_modulus_pa_condition_I: dict = Field(description="effective beam modulus per seed, Pa")
    zone_half_length_m: float = Field(description="half length of the pure-bending zone, m")


@dataclass
class DfosOrthogonal:
    """The sensor sweep: Condition I once per seed, then the L16 runs of Condition II as a batch.

    Parameters
    ----------
    case : pavedem.config.case.Case
        The dfos-4pb case (its mixture, beam and test; the sensor's modulus and section are
        the design's factors, its core height, material density and grid stay).
    seeds : int
        Repeats with new specimens; each L16 run is repeated per seed and the ANOVA uses
        the mean coefficient per run.
    runs : tuple of str, optional
        A subset of the design's runs (``run01`` .. ``run16``); the ANOVA needs all 16.
    workers, scheduler, local_cluster
        Where the batch runs (local processes by default; see ``pavedem batch``).
    """

    case: object
    seeds: int = 1
    runs: tuple | None = None
    workers: int = 2
    scheduler: str | None = None
    local_cluster: int | None = None
    cluster: object = None  # a pavedem.batch.cluster.ClusterSpec: the sweep on SLURM or PBS jobs
    progress: bool = True
    name: str = "dfos-orthogonal"
    timeout_s: float = STEP_TIME_LIMIT_S

    def design(self):
        """The study's run list, or the requested subset of it."""
        design = builtin_design(DESIGN)
        if not self.runs:
            return design
        unknown = [r for r in self.runs if r not in design.run_names]
        if unknown or len(set(self.runs)) != len(self.runs):
            raise InputError(
                "--runs", ",".join(self.runs), f"distinct names among {design.run_names[0]} .. {design.run_names[-1]}"
            )
        keep = [i for i, n in enumerate(design.run_names) if n in self.runs]
        return type(design)(
            design.name, design.factors, tuple(design.runs[i] for i in keep), tuple(design.run_names[i] for i in keep)
        )

    # -- the study's command line and run directory (pavedem.workflows.registry) ----------
    @staticmethod
    def add_arguments(p) -> None:
        from pavedem.cli.options import add_job_queue_arguments
        from pavedem.cli.study_options import add_cluster_arguments, add_seeds, add_workers

        add_seeds(p)
        p.add_argument(
            "--runs",
            default=None,
            metavar="RUN[,RUN...]",
            help="a subset of the L16 runs, e.g. run01,run16 (the ANOVA needs all 16)",
        )
        add_workers(p, "local worker processes (default 2)")
        add_cluster_arguments(p)
        add_job_queue_arguments(p, "the sweep")

    @classmethod
    def from_args(cls, case, args):
        from pavedem.cli.options import cluster_from_args, local_workers
        from pavedem.cli.study_options import comma_list, seeds, timeout_s, workers

        local_workers(args, 2)  # refused beside a cluster
        return cls(
            case=case,
            seeds=seeds(args),
            runs=comma_list(args.runs, "--runs", str, "design run names, e.g. run01,run16"),
            workers=workers(args, 2),
            scheduler=args.scheduler,
            local_cluster=args.local_cluster,
            cluster=cluster_from_args(args),
            progress=not args.no_progress,
            timeout_s=timeout_s(args),
        )

    def inputs(self) -> dict:
        """Results-relevant inputs only: where the batch runs is in the manifest (``execution``)."""
        return {"seeds": self.seeds, "runs": list(self.runs) if self.runs else None}

    def execution(self) -> dict:
        return {
            "timeout_s": self.timeout_s,
            "workers": self.workers,
            "scheduler": self.scheduler,
            "local_cluster": self.local_cluster,
            "cluster": {"kind": self.cluster.kind, "options": self.cluster.options} if self.cluster else None,
        }

    @classmethod
    def from_inputs(cls, case, inputs: dict, progress: bool = True, execution: dict | None = None):
        from pavedem.batch.cluster import cluster_spec

        ex = execution or {}
        # runs made before execution options moved to the manifest kept them in inputs.json
        return cls(
            case=case,
            seeds=inputs["seeds"],
            runs=tuple(inputs["runs"] or ()) or None,
            workers=ex.get("workers") or inputs.get("workers") or 2,
            scheduler=ex.get("scheduler", inputs.get("scheduler")),
            local_cluster=ex.get("local_cluster", inputs.get("local_cluster")),
            progress=progress,
            cluster=cluster_spec(**ex["cluster"]) if ex.get("cluster") else None,
            timeout_s=ex.get("timeout_s") or STEP_TIME_LIMIT_S,
        )

    @staticmethod
    def print_summary(summary: dict) -> None:
        for row in summary["coefficients"]:
            print(
                f"{row['run']}: {row['modulus_pa'] / 1e6:g} MPa, {row['width_m'] * 1e3:g} x "
                f"{row['height_m'] * 1e3:g} mm: k = {row['coefficient']:.4f} (paper {row['paper_coefficient']:.4f})"
            )
        if summary["ranking"]:
            print(f"ranking by range: {' > '.join(summary['ranking'])} (paper: {' > '.join(summary['paper_ranking'])})")
        else:
            print(f"no ANOVA: {summary['analysis_note']}")
        print(
            f"{summary['finished']} of {summary['batch_runs']} runs finished, {summary['failed']} failed; "
            f"wall time {summary['wall_time_s']} s"
        )

    def validate(self):
        """Check everything before work starts (exit 2 on bad input, nothing written)."""
        from pavedem.cli.study_options import check_seeds

        check_seeds(self.case.seed, self.seeds)
        if self.workers < 1:
            raise InputError("--workers", self.workers, "an integer >= 1")
        if self.local_cluster is not None and self.local_cluster < 1:
            raise InputError("--local-cluster", self.local_cluster, "an integer >= 1 (Dask workers)")
        from pavedem.cli.study_options import check_scheduler

        check_scheduler(self.scheduler)
        if self.cluster is not None:  # the job size against the threads, before any reference run
            from pavedem.batch.cluster import check_cores
            from pavedem.yade_scripts.runner import yade_threads

            check_cores(self.cluster, yade_threads())
        if sum(bool(x) for x in (self.scheduler, self.local_cluster, self.cluster)) > 1:
            raise InputError(
                "--scheduler" if self.scheduler else "--local-cluster",
                self.scheduler or self.local_cluster,
                "one of --scheduler, --local-cluster and --cluster",
            )
        if self.case.sensor is None or self.case.specimen.channel is None or self.case.contacts is None:
            raise InputError("sensor", None, "the dfos-4pb case's [sensor], specimen channel and [contacts]")
        test = bending_test(self.case)
        design = self.design()
        for values in design.runs:
            bending_test(sensor_variant(self.case, **values))
        return test, design

    def batch_runs(self, design, reference_root) -> list:
        """The batch's runs: one per design run and seed, named ``run01-s1`` and so on."""
        from pavedem.batch.plan import expand_runs
        from pavedem.config.case import without_former_defaults

        base_case = self.case.model_dump(mode="json")
        base_case["sensor"]["section"] = "rectangular"
        base = {"case": base_case, "reference_root": str(Path(reference_root).resolve()), "timeout_s": self.timeout_s}
        seeds = [self.case.seed + k for k in range(self.seeds)]
        # a batch made before a case field was added keeps its finished runs on resume (config.case)
        return expand_runs(
            base,
            design,
            RUN_ONE,
            seeds,
            seed_key="case.seed",
            keys=FACTOR_KEYS,
            hash_view=lambda doc: {**doc, "case": without_former_defaults(doc["case"])},
        )

    def make(self, run) -> dict:
        """Run the references, the batch, the analysis and the report in ``run`` (a RunDir)."""
        from pavedem.batch.execute import run_batch
        from pavedem.report.dfos_orthogonal import write_outputs

        test, design = self.validate()
        case_i, _ = condition_cases(self.case)
        t0 = time.time()
        with run.running(self.name):
            references = {}
            for k in range(self.seeds):
                seed = self.case.seed + k
                spec = specimen_step(
                    run.path / f"seed-{seed}",
                    specimen_inputs(case_i, seed),
                    progress=self.progress,
                    timeout_s=self.timeout_s,
                )
                references[seed] = bending_step(
                    run.path,
                    f"seed-{seed}/condition-I",
                    reference_params(self.case, test, spec / "bodies.npz"),
                    seed,
                    self.progress,
                    self.timeout_s,
                )
            t_ref = time.time() - t0
            runs = self.batch_runs(design, run.path)
            report = run_batch(
                runs,
                RUN_ONE,
                run.path / "batch",
                workers=self.workers,
                scheduler=self.scheduler,
                local_cluster=self.local_cluster,
                progress=self.progress,
                name=self.name,
                cluster=self.cluster,
            )
            table = results_table(report, runs)
            summary = {
                "case": self.case.name,
                "preset": self.case.preset,
                "seeds": self.seeds,
                "design": design.name,
                "runs": len(design.runs),
                "batch_runs": len(runs),
                "finished": report.count("finished") + report.count("skipped"),
                "failed": len(report.failed),
                "failures": [{"run": r["name"], "error": r["error"], "log_tail": r["log_tail"]} for r in report.failed],
                "beam_modulus_pa_condition_I": {str(s): step_beam_modulus_pa(r) for s, r in references.items()},
                "zone_half_length_m": test.zone_half_m,
                "roller_friction": roller_friction(next(iter(references.values()))["params"]),
                "reference_wall_s": round(t_ref, 1),
                "batch_wall_s": report.wall_s,
                "workers": None if (self.scheduler or self.local_cluster or self.cluster) else self.workers,
                "scheduler": self.scheduler
                or (f"LocalCluster({self.local_cluster})" if self.local_cluster else None)
                or (self.cluster.describe() if self.cluster else None),
            }
            summary.update(write_outputs(run, table, summary))
            summary["wall_time_s"] = round(time.time() - t0, 1)
            run.write_json("summary.json", summary)
        return summary


def results_table(report, runs):
    """The batch's results table (:func:`pavedem.batch.collect.results_frame`) with the design's
    run name (``run01`` for ``run01-s1``) and factor names (``modulus_pa`` for ``case.sensor.modulus_pa``)."""
    from pavedem.batch.collect import results_frame

    frame = results_frame(report, runs).rename(columns={key: name for name, key in FACTOR_KEYS.items()})
    frame["run"] = frame["run"].str.rsplit("-s", n=1).str[0]
    for key in ("coefficient", "quasi_static"):  # absent when no run finished
        if key not in frame:
            frame[key] = np.nan
    return frame
