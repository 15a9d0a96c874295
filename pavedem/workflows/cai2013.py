"""Workflow `cai2013-csr`: uniaxial constant-strain-rate compression per rate, strength draw and seed; peaks and fit."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import Field

from pavedem.analysis.compression import dilation_of, inertia_bound, peak_of, power_law_fit
from pavedem.config.validation import SummaryModel, repeated_tags
from pavedem.errors import InputError, OutputUnreadableError

# the [test] section and the job's parameters live in cai2013_params; this module keeps their public names
from pavedem.workflows.cai2013_params import (
    STRENGTHS,
    CsrTest,
    contact_readings,
    csr_params,
    csr_test,
    strength_rate_law,
    time_factor,
)
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import STEP_TIME_LIMIT_S, side_by_side, step_done, yade_step
from pavedem.yade_scripts.reader import job_wall_s, read_csv, read_json
from pavedem.yade_scripts.runtime.jobs.uniaxial_csr import DEFAULTS as CSR_DEFAULTS

__all__ = [
    "CsrTest",
    "CaiCsr",
    "CsrSummary",
    "csr_test",
    "time_factor",
    "csr_params",
    "read_csr",
    "strength_rate_law",
    "contact_readings",
    "STRENGTHS",
]


def read_csr(step_dir) -> dict:
    """Summary, records (curves) and breaks of a finished ``uniaxial_csr`` step."""
    step_dir = Path(step_dir)
    for name in ("summary.json", "records.csv", "breaks.csv"):
        if not (step_dir / name).is_file():
            raise OutputUnreadableError(f"the uniaxial CSR step finished without {name} in {step_dir}")
    return {
        "summary": read_json(step_dir, "summary.json"),
        "records": read_csv(step_dir, "records.csv"),
        "breaks": read_csv(step_dir, "breaks.csv"),
        "dir": step_dir,
    }


class CsrSummary(SummaryModel):
    """``summary.json`` of a cai2013-csr run (further fields are allowed and kept)."""

    seeds: int = Field(ge=1, description="repeats with new particle positions and strength draws")
    rates_1_s: list[float] = Field(description="lab strain rates, 1/s")
    final_strain: float = Field(description="axial strain at the end of each test (dimensionless)")
    by_strength: dict = Field(
        description="per strength distribution: per_rate (peak_stress_pa, strain at peak) "
        "and fit (exponent, sigma0 in Pa)"
    )
    lab: dict = Field(description="the lab's figures the report compares with (Pa, 1/s)")
    particles: int = Field(description="spheres of the specimen")
    mean_coordination: float = Field(description="contacts per particle of the specimen")
    solid_fraction: float = Field(description="solids volume fraction of the specimen")
    engine_wall_time_s: float = Field(description="YADE wall time summed over every step, s")


@dataclass
class CaiCsr:
    """The cai2013-csr study on one case: per seed a specimen, then every strength and rate; peaks and fit.

    Parameters
    ----------
    case : pavedem.config.case.Case
        The validated case (built-in ``cai2013-csr`` or a variant).
    seeds : int
        Repeats with new particle positions and new strength draws.
    rates_1_s : tuple of float or None
        Lab strain rates (default the case's 0.005, 0.0005, 0.00005 1/s).
    strength : str or None
        ``normal``, ``weibull`` or ``both`` (default the case's ``test.strength``).
    final_strain : float or None
        Axial strain at the end (default the case's 5 %).
    """

    case: object
    seeds: int = 1
    rates_1_s: tuple | None = None
    strength: str | None = None
    final_strain: float | None = None
    progress: bool = True
    name: str = "cai2013-csr"
    timeout_s: float = STEP_TIME_LIMIT_S
    workers: int = 1

    # -- the study's command line and run directory (pavedem.workflows.registry) ----------
    @staticmethod
    def add_arguments(p) -> None:
        from pavedem.cli.study_options import add_seeds, add_workers

        add_seeds(p)
        p.add_argument(
            "--rates",
            default=None,
            metavar="R[,R...]",
            help="lab strain rates in 1/s (default the case's 0.005,0.0005,0.00005)",
        )
        p.add_argument(
            "--strength",
            choices=("normal", "weibull", "both"),
            default=None,
            help="bond strength distribution (default the case's, normal)",
        )
        p.add_argument(
            "--final-strain",
            type=float,
            default=None,
            help="axial strain at the end of the test (default the case's 0.05)",
        )
        add_workers(p, "rate tests run side by side (default 1)")

    @classmethod
    def from_args(cls, case, args):
        from pavedem.cli.study_options import comma_list, seeds, timeout_s, workers

        rates = comma_list(
            args.rates, "--rates", float, "strain rates in 1/s, e.g. 0.005,0.0005,0.00005", positive=True
        )
        return cls(
            case=case,
            seeds=seeds(args),
            rates_1_s=rates,
            strength=args.strength,
            final_strain=args.final_strain,
            progress=not args.no_progress,
            timeout_s=timeout_s(args),
            workers=workers(args, 1),
        )

    def inputs(self) -> dict:
        test = self.validate()
        return {
            "seeds": self.seeds,
            "rates_1_s": list(test.rates_1_s),
            "strength": self.strength,
            "final_strain": test.final_strain,
        }

    def execution(self) -> dict:
        return {"timeout_s": self.timeout_s, "workers": self.workers}

    @classmethod
    def from_inputs(cls, case, inputs: dict, progress: bool = True, execution: dict | None = None):
        ex = execution or {}
        return cls(
            case=case,
            seeds=inputs["seeds"],
            rates_1_s=tuple(inputs["rates_1_s"]),
            strength=inputs["strength"],
            final_strain=inputs.get("final_strain"),
            progress=progress,
            timeout_s=ex.get("timeout_s") or STEP_TIME_LIMIT_S,
            workers=ex.get("workers") or 1,
        )

    @staticmethod
    def print_summary(summary: dict) -> None:
        for strength, s in summary["by_strength"].items():
            peaks = ", ".join(f"{p['rate_1_s']:g} 1/s: {p['peak_stress_pa'] / 1e6:.2f} MPa" for p in s["per_rate"])
            print(f"{strength}: peak stress {peaks}; fitted exponent {s['fit']['exponent']}")
        print(
            f"{summary['particles']} particles; wall time {summary['wall_time_s']} s (YADE jobs "
            f"{summary['engine_wall_time_s']} s)"
        )
        if summary.get("viscous_step_not_met_at_1_s"):
            rates = ", ".join(f"{r:g}" for r in summary["viscous_step_not_met_at_1_s"])
            print(
                f"WARNING: the viscous step limit visc_eps = {summary['visc_eps']:g} was not met at {rates} 1/s (report.md)"
            )

    def validate(self):
        """Check everything before work starts (exit 2 on bad input, nothing written)."""
        from pavedem.cli.study_options import check_seeds

        check_seeds(self.case.seed, self.seeds)
        if not isinstance(self.workers, int) or isinstance(self.workers, bool) or self.workers < 1:
            raise InputError("--workers", self.workers, "an integer >= 1")
        if self.strength is not None and self.strength not in STRENGTHS + ("both",):
            raise InputError("--strength", self.strength, "normal, weibull or both")
        if self.rates_1_s is not None and any(not (r > 0 and math.isfinite(r)) for r in self.rates_1_s):
            raise InputError("--rates", list(self.rates_1_s), "positive strain rates in 1/s")
        if self.rates_1_s is not None and repeated_tags(self.rates_1_s, lambda r: f"{r:g}"):
            raise InputError("--rates", list(self.rates_1_s), "distinct strain rates to 6 digits (each given once)")
        if self.final_strain is not None and not (0 < self.final_strain <= 0.5):
            raise InputError("--final-strain", self.final_strain, "an axial strain in (0, 0.5]")
        return csr_test(self.case, self.rates_1_s, self.final_strain)

    def strengths(self, test) -> tuple:
        chosen = self.strength or test.strength
        return STRENGTHS if chosen == "both" else (chosen,)

    def make(self, run) -> dict:
        """Run every seed, strength and rate in ``run`` (a RunDir); write the outputs; return the summary."""
        test = self.validate()
        t0 = time.time()
        specimens, tasks = [], []
        with run.running(self.name):
            for k in range(self.seeds):
                seed = self.case.seed + k
                spec_dir = specimen_step(
                    run.path / f"seed-{seed}",
                    specimen_inputs(self.case, seed),
                    progress=self.progress,
                    timeout_s=self.timeout_s,
                )
                specimens.append({"seed": seed, **read_json(spec_dir, "summary.json")})
                solid = 1.0 - specimens[-1]["porosity"]
                tasks += [
                    (seed, strength, rate, spec_dir, solid)
                    for strength in self.strengths(test)
                    for rate in test.rates_1_s
                ]
            results = self._run_tests(run, test, tasks)
            summary = summarise(self.case, test, specimens, results, time.time() - t0)
            from pavedem.report.cai2013 import write_outputs

            write_outputs(run, test, specimens, results, summary)
        return summary

    def _run_tests(self, run, test, tasks: list) -> list:
        """One YADE step per (seed, strength, rate), ``workers`` at a time; results in the order of ``tasks``.

        Each step is its own single-threaded YADE process with its own seed, so running them
        side by side changes nothing in the results, only the wall time. Side by side the slowest
        rates start first (a lower rate passes its laws more often: on the quick preset 1,201 s at
        0.00005 against 411 s at 0.005 1/s), so that two workers end together rather than one
        waiting on the last long rate.
        """

        def one(task):
            seed, strength, rate, spec_dir, solid = task
            name = f"seed-{seed}/{strength}/rate-{rate:g}"
            params = csr_params(self.case, test, rate, strength, spec_dir / "bodies.npz")
            res = yade_step(
                run.path, name, "uniaxial_csr", params, seed=seed, timeout_s=self.timeout_s, progress=self.progress
            )
            wall = job_wall_s(res.records)
            if self.progress and self.workers > 1:
                step_done(name, wall)
            return self._one(seed, strength, rate, test, read_csr(res.run_dir), wall or 0.0, solid)

        return side_by_side(one, tasks, self.workers, first=lambda task: task[2])  # lowest rate first

    @staticmethod
    def _one(seed, strength, rate, test, out, wall_s, solid_fraction) -> dict:
        rec, summ = out["records"], out["summary"]
        # (runs before the summary recorded it: the driver never sets the density, the job's default ran)
        density = (
            summ.get("particle_density_kg_m3", CSR_DEFAULTS["density_kg_m3"] * test.density_scaling) * solid_fraction
        )
        eq, start = summ["equilibrate"], summ["start"]
        return {
            "seed": seed,
            "strength": strength,
            "rate_1_s": rate,
            "time_factor": time_factor(test, rate),
            **peak_of(rec["axial_strain"], rec["axial_stress_pa"]),
            **inertia_bound(rec["axial_strain"], rec["axial_stress_pa"], summ["platen_speed_m_s"], density),
            **dilation_of(rec["axial_strain"], rec["volumetric_strain"]),
            "total_break_pct_final": float(rec["total_break_pct"][-1]),
            "fraction_quasi_static": out["summary"]["fraction_quasi_static"],
            "n_steps": out["summary"]["n_steps"],
            "wall_time_s": round(wall_s, 1),
            "breaks_before_loading": int(summ.get("breaks_before_loading", 0)),
            "equilibrium_reached": bool(
                eq["unbalanced_force"] < test.equilibrate_unbalanced
                and eq["platen_stress_pa"] <= max(test.release_stress_pa, 0.0)
            ),
            "equilibrate_unbalanced_force": float(eq["unbalanced_force"]),
            "free_particles_at_start": start.get("free_particles"),
            "mean_coordination_at_start": start.get("mean_coordination"),
            "particles_below_4_contacts_at_start": start.get("particles_below_4_contacts"),
            "solid_fraction_at_start": start.get("solid_fraction"),
            "free_particles_at_build": summ.get("free_particles_at_build"),
            "free_particles_never_bonded_at_start": start.get("free_particles_never_bonded"),
            "packing_forces": summ.get("packing_forces"),
            "bonds": int(summ.get("n_bonds", 0)),
            "particle_contacts_at_build": summ.get("n_particle_contacts"),
            "radial_method_version": int(summ.get("radial_strain_method_version", 1)),
            # the longest viscous step, and one DEM step, over the fastest Burgers time constant (None: not
            # recorded, a run before 2026-12-24)
            "viscous_step_over_tau_max": (summ.get("laws") or {}).get("viscous_step_over_tau_max"),
            "dt_over_tau_max": (summ.get("laws") or {}).get("dt_over_tau_max"),
            "out": out,
        }


def _sample_sd(values) -> float | None:
    """Sample standard deviation (ddof = 1) over seeds; None for a single seed."""
    values = np.asarray(values, float)
    return float(values.std(ddof=1)) if len(values) > 1 else None


def viscous_step_not_met(summary: dict, visc_eps: float) -> list:
    """The rates at which even one DEM step exceeded ``visc_eps`` of the fastest Burgers time constant:
    no pass interval could meet the limit there (the adaptive one keeps the others within 1.5x of it)."""
    return sorted(
        {
            p["rate_1_s"]
            for entry in summary["by_strength"].values()
            for p in entry["per_rate"]
            if (p.get("dt_over_tau_max") or 0.0) > visc_eps
        }
    )


def _max_or_none(values):
    values = [v for v in values if v is not None]
    return max(values) if values else None


def summarise(case, test: CsrTest, specimens: list, results: list, wall_s: float) -> dict:
    """Peaks per rate (mean and spread over seeds), the power-law fit per strength, specimen statistics."""
    by_strength = {}
    for strength in sorted({r["strength"] for r in results}):
        rows = [r for r in results if r["strength"] == strength]
        rates = sorted({r["rate_1_s"] for r in rows}, reverse=True)
        per_rate = []
        for rate in rates:
            peaks = np.array([r["peak_stress_pa"] for r in rows if r["rate_1_s"] == rate])
            strains = np.array([r["strain_at_peak"] for r in rows if r["rate_1_s"] == rate])
            lab = test.lab_peak_pa * (rate / test.lab_rate0_1_s) ** test.lab_exponent
            per_rate.append(
                {
                    "rate_1_s": rate,
                    "time_factor": time_factor(test, rate),
                    "n_seeds": len(peaks),
                    "peak_stress_pa": float(peaks.mean()),
                    "peak_stress_sd_pa": _sample_sd(peaks),
                    "strain_at_peak": float(strains.mean()),
                    "strain_at_peak_sd": _sample_sd(strains),
                    "peaked_all": all(r["peaked"] for r in rows if r["rate_1_s"] == rate),
                    "lab_peak_pa": lab,
                    "ratio_to_lab": float(peaks.mean() / lab),
                    "viscous_step_over_tau_max": _max_or_none(
                        r.get("viscous_step_over_tau_max") for r in rows if r["rate_1_s"] == rate
                    ),
                    "dt_over_tau_max": _max_or_none(r.get("dt_over_tau_max") for r in rows if r["rate_1_s"] == rate),
                }
            )
        fit = power_law_fit(
            [p["rate_1_s"] for p in per_rate], [p["peak_stress_pa"] for p in per_rate], test.lab_rate0_1_s
        )
        per_seed_fits = [
            power_law_fit(
                [r["rate_1_s"] for r in rows if r["seed"] == s],
                [r["peak_stress_pa"] for r in rows if r["seed"] == s],
                test.lab_rate0_1_s,
            )
            for s in sorted({r["seed"] for r in rows})
        ]
        exps = [f["exponent"] for f in per_seed_fits if f["exponent"] is not None]
        by_strength[strength] = {
            "per_rate": per_rate,
            "fit": fit,
            "exponent_per_seed": exps,
            "all_peaked": all(p["peaked_all"] for p in per_rate),
            "peak_rises_with_rate": (
                bool(all(np.diff([p["peak_stress_pa"] for p in per_rate[::-1]]) > 0)) if len(per_rate) > 1 else None
            ),
            # the lab: "the strain at peak falls as the rate rises"
            "strain_at_peak_falls_with_rate": (
                bool(all(np.diff([p["strain_at_peak"] for p in per_rate]) > 0)) if len(per_rate) > 1 else None
            ),
        }
    return {
        "case": case.name,
        "preset": case.preset,
        "seeds": len(specimens),
        "rates_1_s": list(test.rates_1_s),
        "final_strain": test.final_strain,
        "time_scaling": test.time_scaling,
        "by_strength": by_strength,
        "lab": {"sigma0_pa": test.lab_peak_pa, "rate0_1_s": test.lab_rate0_1_s, "exponent": test.lab_exponent},
        "strength_rate": strength_rate_law(case, test),
        **contact_readings(case),
        "floater_pass": [
            dict(
                (s.get("packing") or {}).get("floaters") or {},
                seed=s["seed"],
                particles_below_min_contacts=s.get("stats", {}).get("particles_below_min_contacts"),
                particles_without_particle_contact=s.get("stats", {}).get("particles_without_particle_contact"),
                reequilibrated=bool(case.specimen.packing.floater_reequilibrate),
            )
            for s in specimens
        ],
        # the specimen as the loading starts (after bonding and the equilibration of the paper's step 5), per run
        "at_loading_start": [
            {
                "seed": r["seed"],
                "strength": r["strength"],
                "rate_1_s": r["rate_1_s"],
                "mean_coordination": r["mean_coordination_at_start"],
                "solid_fraction": r.get("solid_fraction_at_start"),
                "particles_without_contact": r["free_particles_at_start"],
                "of_which_never_bonded": r.get("free_particles_never_bonded_at_start"),
                "particles_below_4_contacts": r.get("particles_below_4_contacts_at_start"),
                "breaks_before_loading": r["breaks_before_loading"],
            }
            for r in results
        ],
        "visc_eps": test.visc_eps,
        "viscous_step_not_met_at_1_s": viscous_step_not_met({"by_strength": by_strength}, test.visc_eps),
        "radial_strain_valid": all(r["radial_method_version"] >= 2 for r in results),
        "particles": specimens[0]["particle_count"],
        "mean_coordination": float(np.mean([s["mean_coordination"] for s in specimens])),
        "solid_fraction": float(np.mean([1.0 - s["porosity"] for s in specimens])),
        "paper_mean_coordination": 5.5,
        "paper_solid_fraction": 0.70,
        "all_quasi_static_fraction_min": float(min(r["fraction_quasi_static"] for r in results)),
        "runs": [{k: v for k, v in r.items() if k != "out"} for r in results],
        "engine_wall_time_s": round(
            sum(s.get("wall_time_s", 0.0) for s in specimens) + sum(r["wall_time_s"] for r in results), 1
        ),
        "wall_time_s": round(wall_s, 1),
    }
