"""Workflow `calibrate-fit`: contact parameters fitted to a lab target, each evaluation a study run in a batch."""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from pavedem.calibration.evaluate import RUN_ONE
from pavedem.calibration.space import apply_params, get_path, to_unit
from pavedem.calibration.targets import OBJECTIVES, Target
from pavedem.errors import InputError

__all__ = ["CalibrationFit", "CALIBRATED_STUDIES"]

# case [test] kind -> study whose DEM a calibration runs
CALIBRATED_STUDIES = {
    "uniaxial_csr": "cai2013-csr",
    "dynamic_modulus": "yi2021-dynmod",
    "four_point_bending": "dfos-4pb",
}


@dataclass
class CalibrationFit:
    """Fit ``params`` of ``case`` so that its study's DEM reproduces ``target``.

    Parameters
    ----------
    case : pavedem.config.case.Case
    study : str
        ``cai2013-csr``, ``yi2021-dynmod`` or ``dfos-4pb`` (from the case's ``[test] kind``).
    target : Target
    params : tuple of Parameter
    objective : str
        ``relative`` (weighted RMS of (sim - lab) / lab) or ``log`` (of ln(sim / lab)).
    budget : int
        Most evaluations (DEM runs of the study, each ``seeds`` specimens) in the study's journal.
    screen : bool
        Morris elementary effects instead of a fit: ranks the parameters (SALib).
    explore : int or None
        TPE trials before the least-squares polish (default max(k + 2, budget / 4)).
    stop_within : float or None
        Stop at the first evaluation within this fraction of the lab at every target point
        (a stopping rule like the budget: not part of the calibration's inputs).
    fd_step : float or None
        The polish's forward-difference step as a fraction of each parameter's range (default
        the study's, ``pavedem.calibration.search.STUDY_FD_STEP``, else 0.03). A setting of the
        search like the budget: not part of the inputs, so a rerun with another step continues
        from the stored trials (every one a valid evaluation).
    """

    case: object
    study: str
    target: Target
    params: tuple
    objective: str = "relative"
    budget: int = 24
    seeds: int = 1
    workers: int = 2
    scheduler: str | None = None
    local_cluster: int | None = None
    screen: bool = False
    explore: int | None = None
    stop_within: float | None = None
    fd_step: float | None = None
    sampler_seed: int = 0
    progress: bool = True
    name: str = "calibrate-fit"

    def base_case(self) -> dict:
        """The case the evaluations start from (yi2021: its own ``[contacts]``, not the paper tables,
        when a contact value is calibrated; otherwise the fitted values would be overwritten)."""
        doc = self.case.model_dump(mode="json")
        if self.study == "yi2021-dynmod" and any(p.path.startswith("contacts.") for p in self.params):
            doc["test"] = dict(doc["test"], contacts_from="case")
        return doc

    def validate(self):
        """Check everything before work starts (exit 2 on bad input, nothing written)."""
        from pavedem.cli.study_options import check_scheduler, check_seed
        from pavedem.config.case import Case
        from pavedem.config.validation import validate_model
        from pavedem.workflows.registry import get_study

        if not isinstance(self.budget, int) or self.budget < 1:
            raise InputError("--budget", self.budget, "an integer >= 1 (evaluations)")
        from pavedem.cli.study_options import check_seeds

        check_seeds(self.case.seed, self.seeds)
        if self.workers < 1:
            raise InputError("--workers", self.workers, "an integer >= 1")
        if self.local_cluster is not None and self.local_cluster < 1:
            raise InputError("--local-cluster", self.local_cluster, "an integer >= 1 (Dask workers)")
        if self.scheduler and self.local_cluster:
            raise InputError("--scheduler", self.scheduler, "either --scheduler or --local-cluster")
        check_scheduler(self.scheduler)
        check_seed(self.sampler_seed, "--sampler-seed")
        if self.objective not in OBJECTIVES:
            raise InputError("--objective", self.objective, f"one of {', '.join(OBJECTIVES)}")
        if self.explore is not None and self.explore < 1:
            raise InputError("--explore", self.explore, "an integer >= 1")
        if self.stop_within is not None and not (0 < self.stop_within < 1):
            raise InputError(
                "--stop-within", round(100 * self.stop_within, 9), "a tolerance in percent, above 0 and below 100"
            )
        if self.fd_step is not None and (
            not isinstance(self.fd_step, (int, float)) or isinstance(self.fd_step, bool) or not 0 < self.fd_step <= 0.5
        ):
            raise InputError("--fd-step", self.fd_step, "a fraction of each parameter's range, above 0 and at most 0.5")
        if self.fd_step is not None and self.screen:
            raise InputError("--fd-step", self.fd_step, "no --fd-step with --screen (no polish)")
        if self.stop_within is not None and self.screen:
            raise InputError(
                "--stop-within", round(100 * self.stop_within, 9), "no --stop-within with --screen (no fit)"
            )
        if self.target.study != self.study:
            raise InputError("--target", self.target.source, f"a target of {self.study}")
        base = self.base_case()
        from pavedem.calibration.evaluate import check_target

        # the study can be run at every target point
        check_target(self.study, validate_model(Case, base, self.case.name), self.target)
        for corner in ("lo", "hi"):  # the case, its [test] section too, must stay valid over the whole box
            values = {p.path: getattr(p, corner) for p in self.params}
            name = f"{self.case.name} with every parameter at its {corner.upper()}"
            corner_case = validate_model(Case, apply_params(base, values), name)
            get_study(self.study).check_case(corner_case.model_copy(update={"name": name}))
        return base

    def polish_fd_step(self) -> float:
        """The forward-difference step of the polish: ``fd_step``, else the study's, else ``FD_STEP``."""
        from pavedem.calibration.search import FD_STEP, STUDY_FD_STEP

        return self.fd_step if self.fd_step is not None else STUDY_FD_STEP.get(self.study, FD_STEP)

    def n_explore(self) -> int:
        return self.explore or max(len(self.params) + 2, self.budget // 4)

    def inputs(self) -> dict:
        """What names the calibration (its directory's hash): not the budget, workers or cluster."""
        return {
            "kind": self.name,
            "study": self.study,
            "case": self.base_case(),
            "target": self.target.to_json(),
            "params": [{"path": p.path, "lo": p.lo, "hi": p.hi, "log": p.log} for p in self.params],
            "objective": self.objective,
            "seeds": self.seeds,
            "screen": self.screen,
            "sampler_seed": self.sampler_seed,
            "explore": self.n_explore(),
        }

    def shared_specimens(self, root: Path) -> dict | None:
        """Each seed's specimen built once for all evaluations, unless a specimen value is calibrated."""
        from pavedem.calibration.evaluate import build_shared_specimens
        from pavedem.config.case import Case
        from pavedem.config.validation import validate_model

        if any(p.path.startswith("specimen.") or p.path == "seed" for p in self.params):
            return None
        case = validate_model(Case, self.base_case(), self.case.name)
        return build_shared_specimens(self.study, case, [case.seed + k for k in range(self.seeds)], root)

    def run_points(self, named: list, out_dir: Path, specimens: dict | None = None) -> list:
        """Run ``[(name, values), ...]`` as one batch (each a run of :func:`pavedem.calibration.evaluate.evaluate`)."""
        from pavedem.analysis.designs import run_list
        from pavedem.batch.execute import run_batch
        from pavedem.batch.plan import expand_runs

        k = len(self.params)
        base = {
            "study": self.study,
            "case": self.base_case(),
            "paths": [p.path for p in self.params],
            "values": {f"p{i}": None for i in range(k)},
            "target": self.target.to_json(),
            "seeds": self.seeds,
        }
        if specimens:
            base["specimens"] = specimens
        design = run_list(
            [{f"values.p{i}": float(v[p.path]) for i, p in enumerate(self.params)} for _, v in named],
            [n for n, _ in named],
            name="calibration",
        )
        runs = expand_runs(base, design, RUN_ONE)
        if not (self.scheduler or self.local_cluster) and len(runs) < self.workers:
            # a batch smaller than the local workers (the start, a polish step) shares the idle cores
            # among its runs for their own engine steps; not in the input hash (only the wall time changes)
            n, extra = divmod(self.workers, len(runs))
            runs = [
                dataclasses.replace(spec, case={**spec.case, "workers": n + (i < extra)}) for i, spec in enumerate(runs)
            ]
        report = run_batch(
            runs,
            RUN_ONE,
            out_dir,
            workers=self.workers,
            scheduler=self.scheduler,
            local_cluster=self.local_cluster,
            progress=False,
            name="calibration",
        )
        by = {r["name"]: r for r in report.records}
        return [by[n] for n, _ in named]

    def start_point(self):
        """The case's own values in unit coordinates, when every one is inside its bounds."""
        values = {p.path: get_path(self.base_case(), p.path) for p in self.params}
        if all(p.lo <= values[p.path] <= p.hi and (not p.log or values[p.path] > 0) for p in self.params):
            return to_unit(self.params, values)
        return None

    def make(self, run) -> dict:
        """Screen or fit in ``run`` (a RunDir): evaluations in ``evaluations/``, trials in ``trials.journal``."""
        from pavedem.calibration.search import Search, local_sensitivity, open_study, polish_start
        from pavedem.report.calibrate_fit import write_fit_outputs, write_screen_outputs

        self.validate()
        t0 = time.time()
        log_path = run.path / "calibration.log"

        def log(line: str) -> None:
            with open(log_path, "a") as fh:
                fh.write(line + "\n")
            if self.progress:
                print(line, flush=True)

        with run.running(self.name):
            specimens = self.shared_specimens(run.path / "specimens")

            def run_points(named):
                return self.run_points(named, run.path / "evaluations", specimens)

            if self.screen:
                result = self._screen(run_points, log)
                summary = write_screen_outputs(run, self, result, time.time() - t0)
                return summary
            study = open_study(run.path / "trials.journal", self.sampler_seed)
            search = Search(
                study,
                self.params,
                self.target,
                self.objective,
                run_points,
                self.budget,
                log,
                stop_within=self.stop_within,
                fd_step=self.polish_fd_step(),
            )
            before = search.n_trials()
            earlier = search.polish_steps()
            if set(earlier) - {search.fd_step}:  # a rerun with another step: the polish takes a new path
                log(
                    f"note: stored polish trials ran with finite-difference step(s) "
                    f"{', '.join('not recorded' if x is None else f'{x:g}' for x in earlier)}; "
                    f"this run polishes with {search.fd_step:g} (the stored trials stay, and count in the budget)"
                )
            log(
                f"calibration of {', '.join(p.path for p in self.params)} against {self.target.source}: "
                f"{before} stored trial(s), budget {self.budget}"
            )
            if search.reached is None:  # stored trials that already meet --stop-within: nothing to resume
                search.resume_unfinished()
            search.explore(self.n_explore(), self.workers, self.start_point())
            polish = {"stopped": "budget", "message": "evaluation budget spent in the exploration", "jacobian": None}
            start = polish_start(search)
            if search.reached is not None:
                polish = search.target_reached()
            elif start is None:  # no evaluation finished: nothing to polish from (the CLI says so)
                polish = {"stopped": "no-start", "message": "no evaluation finished", "jacobian": None}
            elif search.n_trials() < self.budget:
                polish = search.polish(start)
            log(f"polish: {polish['stopped']} ({polish['message']})")
            result = {
                "search": search,
                "polish": polish,
                "stored_before": before,
                "sensitivity": local_sensitivity(polish.get("jacobian")),
            }
            summary = write_fit_outputs(run, self, result, time.time() - t0)
        return summary

    def _screen(self, run_points, log) -> dict:
        """Morris elementary effects (SALib): r trajectories of k + 1 runs, r = max(2, budget // (k + 1))."""
        import numpy as np
        from SALib.analyze import morris as morris_analyze
        from SALib.sample import morris as morris_sample

        from pavedem.calibration.space import from_unit
        from pavedem.calibration.targets import objective_parts

        k = len(self.params)
        problem = {"num_vars": k, "names": [p.path for p in self.params], "bounds": [[0.0, 1.0]] * k}
        r = max(2, self.budget // (k + 1))
        x = morris_sample.sample(problem, N=r, num_levels=4, seed=self.sampler_seed)
        named = [(f"screen-{i:03d}", from_unit(self.params, row)) for i, row in enumerate(x)]
        log(f"screening: Morris, {r} trajectories x {k + 1} runs = {len(named)} runs")
        records = run_points(named)
        rows, y = [], []
        for (name, values), rec in zip(named, records):
            ok = rec["status"] in ("finished", "skipped")
            parts = objective_parts(
                self.target, rec["summary"]["simulated"] if ok else [None] * len(self.target.points), self.objective
            )
            y.append(parts["objective"])
            rows.append({"run": name, **values, "objective": parts["objective"], "status": rec["status"]})
            log(f"{name}: objective {parts['objective']:.4g} ({rec['status']})")
        si = morris_analyze.analyze(problem, x, np.asarray(y, float), num_levels=4, seed=self.sampler_seed)
        ranking = sorted(
            (
                {
                    "parameter": p.path,
                    "mu_star": float(si["mu_star"][i]),
                    "sigma": float(si["sigma"][i]),
                    "mu_star_conf": float(si["mu_star_conf"][i]),
                }
                for i, p in enumerate(self.params)
            ),
            key=lambda d: -d["mu_star"] if math.isfinite(d["mu_star"]) else math.inf,
        )
        return {
            "runs": rows,
            "ranking": ranking,
            "trajectories": r,
            "new_runs": sum(rec["status"] == "finished" for rec in records),
        }


def read_fit_inputs(path) -> dict:
    """The inputs of a calibration directory (``inputs.json``)."""
    return json.loads((Path(path) / "inputs.json").read_text())
