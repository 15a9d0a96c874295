"""Workflow `dfos-4pb`: four-point bending with and without an embedded DFOS, into correction coefficients."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import numpy as np
from pydantic import Field

from pavedem.config.case import ADDED_FIELDS
from pavedem.config.validation import SummaryModel, repeated_tags
from pavedem.errors import InputError
from pavedem.workflows.bending import bending_params, bending_step, bending_test, roller_friction, step_beam_modulus_pa
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import STEP_TIME_LIMIT_S, side_by_side, step_done

__all__ = [
    "DfosFourPointBending",
    "DfosSummary",
    "condition_cases",
    "sensor_job_params",
    "pair_result",
    "reference_params",
]


def condition_cases(case):
    """The two conditions' cases: I without sensor (and without channel), II with both.

    Both use the same seed, so the aggregate skeleton is drawn the same way; Condition I
    fills the channel with mortar as the rest of the beam.
    """
    spec_i = case.specimen.model_copy(update={"channel": None})
    case_i = case.model_copy(update={"specimen": spec_i, "sensor": None})
    return case_i, case


def sensor_job_params(case) -> dict:
    """The engine-side parameters of the sensor of Condition II (grid, material, coupling)."""
    s = case.sensor
    mould = case.specimen.mould
    length = s.length_m or mould.length_m
    params = {
        "section": s.section,
        "diameter_m": s.diameter_m,
        "width_m": s.width_m,
        "height_m": s.height_m,
        "length_m": length,
        "x0_m": (mould.length_m - length) / 2,
        "y_m": mould.width_m / 2,
        "z_m": s.core_height_m,
        "modulus_pa": s.modulus_pa,
        "poisson": s.poisson,
        "density_kg_m3": s.density_kg_m3,
        "zones_across": s.grid.zones_across,
        "axial_spacing_m": s.grid.axial_spacing_m,
        "exchange_every": s.exchange_every_steps,
        "mass_scaling": s.mass_scaling,
    }
    # sent only where they differ from how jobs ran before the fields existed (Gershgorin's step, the
    # sensor at its own mass: config.case.ADDED_FIELDS), so a run made before 2026-12-24 and resumed
    # finds its steps' parameters unchanged and keeps its finished steps and checkpoints
    for key in ("stable_step", "mass_factor"):
        if getattr(s, key) != ADDED_FIELDS["sensor", key]:
            params[key] = getattr(s, key)
    return params


def reference_params(case, test, specimen_npz) -> dict:
    """Parameters of Condition I: the beam without sensor, its reference strain at the core line.

    The reference strain is sampled in the layer of half height ``max(half height of the
    case's sensor, mean ball radius)`` around the sensor's core height (in the orthogonal
    sweep, the base case's sensor for every run, so that only the sensor changes).
    """
    case_i, _ = condition_cases(case)
    params = bending_params(case_i, test, specimen_npz)
    params["core"] = {"z_m": case.sensor.core_height_m, "radius_m": case.sensor.half_height_m}
    return params


def pair_result(seed, span, cond_i, cond_ii) -> dict:
    """Coefficient of one seed and span from the two conditions' stage tables, with their checks.

    Also the pure-bending zone both jobs used and each beam's effective modulus
    (:func:`~pavedem.workflows.bending.beam_modulus_pa`), read from the recorded jobs.
    """
    from pavedem.analysis.correction import correction_coefficient  # (scipy.stats: 2 s to import)

    ref = np.asarray(cond_i["stages"]["zone_strain_reference"], float)
    dfos = np.asarray(cond_ii["stages"]["zone_strain_dfos"], float)
    n = min(len(ref), len(dfos))
    qs_i = bool(np.all(cond_i["stages"]["quasi_static"][:n]))
    qs_ii = bool(np.all(cond_ii["stages"]["quasi_static"][:n]))
    coeff = correction_coefficient(ref[:n], dfos[:n])
    zones = {cond_i["params"]["zone_half_length_m"], cond_ii["params"]["zone_half_length_m"]}
    if len(zones) != 1:
        raise InputError("test.zone_half_length_m", sorted(zones), "the same pure bending zone in both conditions")
    return {
        "seed": seed,
        "loading_span_m": span,
        "coefficient": coeff,
        "quasi_static_I": qs_i,
        "quasi_static_II": qs_ii,
        "zone_half_length_m": zones.pop(),
        "beam_modulus_pa_condition_I": step_beam_modulus_pa(cond_i),
        "beam_modulus_pa_condition_II": step_beam_modulus_pa(cond_ii),
        "condition_I": cond_i,
        "condition_II": cond_ii,
    }


class DfosSummary(SummaryModel):
    """``summary.json`` of a dfos-4pb run (further fields are allowed and kept)."""

    seeds: int = Field(ge=1, description="repeats with new specimens")
    correction_coefficient: dict = Field(
        description="at the 100 mm span (else the first): through_origin, "
        "with_intercept, r2 (dimensionless) and per_seed"
    )
    by_loading_span: dict = Field(description="per loading span ('100mm'): zone_half_length_m, per_seed, combined")
    beam_modulus_pa_condition_I: float = Field(description="effective beam modulus without sensor, Pa")
    sensor_modulus_pa: float = Field(description="the sensor's Young's modulus, Pa")
    roller_friction: dict = Field(description="friction coefficients of the ball-roller contacts as run")
    particles_condition_I: int = Field(description="balls of the beam without sensor")
    particles_condition_II: int = Field(description="balls of the beam with the sensor's channel")
    ms_per_step_condition_I: float = Field(description="engine wall time per step, ms")
    ms_per_step_condition_II: float = Field(description="engine wall time per step, ms")


@dataclass
class DfosFourPointBending:
    """The dfos-4pb study on one case: both conditions per seed (and roller spacing), then the fits.

    Parameters
    ----------
    case : pavedem.config.case.Case
        The validated case (built-in ``dfos-4pb`` or a user's variant).
    seeds : int
        Repeats with new specimens (the paper used five).
    loading_spans_m : tuple of float
        Loading-roller spacings to run (the study's 100 mm; 50 and 150 mm as extra runs).
    progress : bool
        Progress bars while YADE runs.
    workers : int
        Engine steps run side by side: the two specimens of each seed, then Condition I and II of
        every seed and span (each its own single-threaded YADE process, so only the wall time changes).
    """

    case: object
    seeds: int = 1
    loading_spans_m: tuple = (0.1,)
    progress: bool = True
    workers: int = 1
    name: str = "dfos-4pb"
    timeout_s: float = STEP_TIME_LIMIT_S
    _timings: dict = field(default_factory=dict, repr=False)

    # -- the study's command line and run directory (pavedem.workflows.registry) ----------
    @staticmethod
    def add_arguments(p) -> None:
        from pavedem.cli.study_options import add_seeds, add_workers

        add_seeds(p)
        add_workers(
            p,
            "engine steps run side by side: specimens, then Condition I and II of each seed and span (default 2, "
            "or 1 on a one-core machine; the results are the same bit for bit)",
        )
        p.add_argument(
            "--roller-spacing",
            default=None,
            metavar="MM[,MM...]",
            help="loading-roller spacings in mm (default the case's, 100; the study also ran 50 and 150); "
            "the pure-bending zone follows each spacing unless the case sets test.zone_half_length_m",
        )

    @classmethod
    def from_args(cls, case, args):
        from pavedem.cli.study_options import comma_list, seeds, timeout_s, workers

        spans_mm = comma_list(
            args.roller_spacing,
            "--roller-spacing",
            float,
            "loading-roller spacings in mm, e.g. 50,100,150",
            positive=True,
        )
        spans = tuple(v / 1000 for v in spans_mm) if spans_mm else (float(case.test.get("loading_span_m", 0.1)),)
        return cls(
            case=case,
            seeds=seeds(args),
            loading_spans_m=spans,
            progress=not args.no_progress,
            timeout_s=timeout_s(args),
            # Condition I and II at once: the main job in 7.1 min on this 2-core machine (2026-12-22)
            workers=workers(args, min(2, os.cpu_count() or 1)),
        )

    def inputs(self) -> dict:
        return {"seeds": self.seeds, "loading_spans_m": list(self.loading_spans_m)}

    def execution(self) -> dict:
        return {"timeout_s": self.timeout_s, "workers": self.workers}

    @classmethod
    def from_inputs(cls, case, inputs: dict, progress: bool = True, execution: dict | None = None):
        return cls(
            case=case,
            seeds=inputs["seeds"],
            loading_spans_m=tuple(inputs["loading_spans_m"]),
            progress=progress,
            timeout_s=(execution or {}).get("timeout_s") or STEP_TIME_LIMIT_S,
            workers=(execution or {}).get("workers") or 1,
        )

    @staticmethod
    def print_summary(summary: dict) -> None:
        cc = summary["correction_coefficient"]
        print(
            f"correction coefficient (through origin) {cc['through_origin']}, with intercept "
            f"{cc['with_intercept']}, R2 {cc['r2']}; wall time {summary['wall_time_s']} s"
        )

    def validate(self):
        """Check everything before work starts (exit 2 on bad input, nothing written)."""
        from pavedem.cli.study_options import check_seeds

        check_seeds(self.case.seed, self.seeds)
        if not isinstance(self.workers, int) or isinstance(self.workers, bool) or self.workers < 1:
            raise InputError("--workers", self.workers, "an integer >= 1")
        if self.case.sensor is None or not self.case.sensor.enabled:
            raise InputError("sensor", None, "a [sensor] section (Condition II needs the sensor)")
        if self.case.specimen.channel is None:
            raise InputError("specimen.channel", None, "a reserved sensor channel for Condition II")
        if self.case.contacts is None:
            raise InputError("contacts", None, "a [contacts] section with the phase pairs' models")
        repeated = repeated_tags(self.loading_spans_m, lambda s: round(s * 1000))
        if repeated:
            raise InputError(
                "--roller-spacing",
                [round(s * 1000, 3) for s in self.loading_spans_m],
                "distinct spans to the mm (each runs once)",
            )
        tests = []
        for span in self.loading_spans_m:
            case = self.case.model_copy(update={"test": dict(self.case.test, loading_span_m=float(span))})
            tests.append((float(span), bending_test(case)))
        return tests

    def make(self, run) -> dict:
        """Run both conditions for every seed and span in ``run`` (a RunDir); return the summary."""
        tests = self.validate()
        case_i, case_ii = condition_cases(self.case)
        t0 = time.time()
        with run.running(self.name):
            results = self._run_steps(run, tests, case_i, case_ii)
            summary = self._summarise(results, time.time() - t0)
            from pavedem.report.dfos import write_outputs

            write_outputs(run, self, results, summary)
        return summary

    def _run_steps(self, run, tests, case_i, case_ii) -> list:
        """The specimens, then both conditions of every seed and span, ``workers`` steps at a time.

        Returns one :func:`pair_result` per (seed, span), seeds then spans in order. A step that
        finished before (a resumed run) is skipped by ``yade_step``.
        """
        bars = self.progress  # side by side, each worker's bars on a row of their own
        seeds = [self.case.seed + k for k in range(self.seeds)]

        def specimen(task):
            seed, cond = task
            case, where = (case_i, f"seed-{seed}") if cond == "I" else (case_ii, f"seed-{seed}/with-sensor")
            return specimen_step(run.path / where, specimen_inputs(case, seed), progress=bars, timeout_s=self.timeout_s)

        spec_tasks = [(seed, cond) for seed in seeds for cond in ("I", "II")]
        specimens = dict(zip(spec_tasks, side_by_side(specimen, spec_tasks, self.workers)))

        def condition(task):
            seed, span, test, cond = task
            name = f"seed-{seed}/span-{round(span * 1000)}mm/condition-{cond}"
            bodies = specimens[(seed, cond)] / "bodies.npz"
            if cond == "I":
                params = reference_params(self.case, test, bodies)
            else:
                params = bending_params(case_ii, test, bodies, sensor=sensor_job_params(case_ii))
            out = bending_step(run.path, name, params, seed, bars, self.timeout_s)
            if self.progress and self.workers > 1:
                step_done(name, out["wall_s"])
            return out

        tasks = [(seed, span, test, cond) for seed in seeds for span, test in tests for cond in ("I", "II")]
        outs = side_by_side(condition, tasks, self.workers)
        return [pair_result(t[0], t[1], outs[i], outs[i + 1]) for i, t in enumerate(tasks) if t[3] == "I"]

    def _summarise(self, results, wall_s) -> dict:
        from pavedem.analysis.correction import combine_seeds

        by_span = {}
        for span in sorted({r["loading_span_m"] for r in results}):
            rows = [r for r in results if r["loading_span_m"] == span]
            usable = [r["coefficient"] for r in rows if r["quasi_static_I"] and r["quasi_static_II"]]
            by_span[f"{round(span * 1000)}mm"] = {
                "loading_span_m": span,
                "zone_half_length_m": rows[0]["zone_half_length_m"],
                "per_seed": [
                    {
                        "seed": r["seed"],
                        **r["coefficient"],
                        "quasi_static": r["quasi_static_I"] and r["quasi_static_II"],
                        "beam_modulus_pa_condition_I": r["beam_modulus_pa_condition_I"],
                        "beam_modulus_pa_condition_II": r["beam_modulus_pa_condition_II"],
                    }
                    for r in rows
                ],
                "combined": combine_seeds(usable) if usable else None,
                "n_rejected_quasi_static": len(rows) - len(usable),
            }
        main = by_span.get("100mm") or next(iter(by_span.values()))
        first = results[0]
        return {
            "case": self.case.name,
            "preset": self.case.preset,
            "seeds": self.seeds,
            "correction_coefficient": {
                "through_origin": main["combined"]["through_origin"] if main["combined"] else None,
                "with_intercept": main["combined"]["with_intercept"] if main["combined"] else None,
                "r2": main["combined"]["r2"] if main["combined"] else None,
                "per_seed": main["per_seed"],
            },
            "by_loading_span": by_span,
            "beam_modulus_pa_condition_I": float(np.mean([r["beam_modulus_pa_condition_I"] for r in main["per_seed"]])),
            "sensor_modulus_pa": self.case.sensor.modulus_pa,
            "roller_friction": roller_friction(first["condition_I"]["params"]),
            "particles_condition_I": first["condition_I"]["summary"]["n_spheres"],
            "particles_condition_II": first["condition_II"]["summary"]["n_spheres"],
            "steps_condition_I": int(first["condition_I"]["stages"]["iter"][-1]),
            "steps_condition_II": int(first["condition_II"]["stages"]["iter"][-1]),
            "wall_time_s": round(wall_s, 1),
            "engine_wall_s_condition_I": round(first["condition_I"]["wall_s"], 1),
            "engine_wall_s_condition_II": round(first["condition_II"]["wall_s"], 1),
            "ms_per_step_condition_I": round(
                1e3 * first["condition_I"]["wall_s"] / first["condition_I"]["stages"]["iter"][-1], 3
            ),
            "ms_per_step_condition_II": round(
                1e3 * first["condition_II"]["wall_s"] / first["condition_II"]["stages"]["iter"][-1], 3
            ),
            # how the first seed's sensor sub-stepped (stable_step, substeps_per_exchange, mass_factor, ...)
            "sensor_fdm_condition_II": first["condition_II"]["summary"].get("sensor_fdm"),
        }
