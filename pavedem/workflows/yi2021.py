"""Workflow `yi2021-dynmod`: meso-parameters per ageing state, checked on the dynamic modulus test."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator

from pavedem.config.validation import StrictModel, SummaryModel, repeated_tags, validate_model
from pavedem.errors import InputError, OutputUnreadableError
from pavedem.workflows.specimen import specimen_inputs, specimen_step
from pavedem.workflows.steps import STEP_TIME_LIMIT_S, yade_step
from pavedem.workflows.yi2021_contacts import (
    TANGENTIAL_POISSON,
    TARGET_POISSON,
    ageing_contacts,
    burgers_check,
    burgers_set,
    case_burgers_set,
    passes_per_cycle,
    read_burgers_file,
)
from pavedem.yade_scripts.reader import read_csv, read_json
from pavedem.yade_scripts.runtime.jobs.dynamic_modulus import DEFAULTS as DYNMOD_DEFAULTS

__all__ = [
    "DynamicModulusTest",
    "dynmod_test",
    "read_burgers_file",
    "burgers_set",
    "case_burgers_set",
    "ageing_contacts",
    "burgers_check",
    "dynmod_params",
    "dynmod_step",
    "read_dynmod",
    "Yi2021DynamicModulus",
]


# largest |bottom / top platen force amplitude - 1| of a quasi-static cycle (inertia negligible)
QUASI_STATIC_TOLERANCE = 0.05

# the engine job's defaults are the only copy (its module is numpy-only, importable here)
_J = DYNMOD_DEFAULTS
_L = DYNMOD_DEFAULTS["loading"]


class DynamicModulusTest(StrictModel):
    """The `[test]` section of the dynamic modulus case (Yi et al. 2021; AASHTO TP62 style).

    Bottom platen fixed; the top platen travels a half-cosine seating ramp to
    ``seating_strain`` over ``seating_cycles`` periods and then a haversine of peak-to-peak
    ``peak_strain`` at each frequency. Time scaling: every frequency is run at
    ``simulated_frequency_hz`` in scaled time, with the Burgers viscosities divided by
    ``S = simulated_frequency_hz / f``. Every term of the job obeys that scaling except
    inertia (a run at 2 S with masses / 4 is the same computation bit for bit:
    tests/test_dynamic_modulus_engine.py), so the scaled test is the lab test plus the
    inertia of a specimen shaken at ``f_sim``: ``1 - E_app / E = (35/96) theta^2``,
    ``theta = 2 pi f_sim H / c`` (elastic rod, see ``rod_inertia`` of the job), reported per
    run. ``damping`` is YADE's local damping (non-physical; it grows the inertial term and,
    at 0.7, made the scaled modulus depend on ``f_sim`` like a viscous drag). With
    ``contacts_from = "paper-tables"`` the ``ageing`` states use the paper's tables (Table 3
    Burgers, Table 4 moduli through the calibration lines, Table 6 strengths); with ``"case"``
    every state runs the case's ``[contacts]`` as written (the state then only names the lab
    row compared with). A user's Burgers set (``--burgers``) replaces the mastic Burgers in both.
    """

    kind: str = "dynamic_modulus"
    frequencies_hz: list[float] = Field(default_factory=lambda: [25.0, 10.0, 5.0, 1.0])
    ageing: list[str] = Field(default_factory=lambda: ["none"])
    simulated_frequency_hz: float = Field(_L["simulated_frequency_hz"], gt=0)
    n_cycles: int = Field(_L["n_cycles"], ge=2, le=100)
    fit_cycles: float = Field(_L["fit_cycles"], gt=0)
    seating_strain: float = Field(_L["seating_strain"], ge=0)
    seating_cycles: float = Field(_L["seating_cycles"], gt=0, le=10)
    peak_strain: float = Field(_L["peak_strain"], gt=0, lt=0.01)
    samples_per_cycle: int = Field(_L["samples_per_cycle"], ge=8)
    target_poisson: float = Field(TARGET_POISSON, gt=0, lt=0.5, description="mastic Poisson ratio for the kratio line")
    damping: float = Field(_J["damping"], ge=0, lt=1)
    timestep_safety: float = Field(_J["timestep_safety"], gt=0, le=1)
    density_scaling: float = Field(_J["density_scaling"], gt=0)
    gauge_fraction: float = Field(_J["gauge_fraction"], gt=0, lt=1)
    law_pass_interval: int | None = Field(_J["law_pass_interval"], ge=1)
    law_passes_per_cycle: float | None = Field(
        _L["law_passes_per_cycle"], ge=4, description="contact-law passes per simulated cycle (at least)"
    )
    # 2026-12-24: a lab-fitted mastic relaxes in 12.5 ms: at 1 Hz and 20 passes a cycle its |E*| came 29 % low
    viscous_step_max: float | None = Field(
        0.15,
        gt=0,
        le=1,
        description="longest pass interval over the Burgers contacts' fastest relaxation time: more passes "
        "per cycle where law_passes_per_cycle is too few (about 1 % on a Burgers element's |E*|); None: off",
    )
    contacts_from: Literal["paper-tables", "case"] = Field(
        "paper-tables",
        description="paper-tables: parallel bonds and Burgers per ageing state from the paper's "
        "Tables 3, 4 and 6; case: the case file's [contacts] as written (your own parameters)",
    )
    burgers_share: float | None = Field(
        None,
        ge=0,
        le=1,
        description="Burgers fraction of the mastic-mastic contacts (default the case's ratios, 2 : 8)",
    )
    tangential_poisson: float = Field(
        TANGENTIAL_POISSON, gt=-1, lt=0.5, description="nu of Eqs. 5-8 for a user's Burgers set"
    )

    @field_validator("frequencies_hz")
    @classmethod
    def _positive(cls, v):
        if not v or any(not (f > 0) for f in v):
            raise ValueError("positive frequencies (Hz)")
        if repeated_tags(v, lambda f: f"{f:g}"):
            raise ValueError(f"distinct frequencies to 6 digits (each runs once per ageing state); got {v}")
        return v

    @field_validator("ageing")
    @classmethod
    def _states(cls, v):
        from pavedem.analysis.mesoparams import AGEING_STATES

        bad = [a for a in v if a not in AGEING_STATES]
        if not v or bad:
            raise ValueError("states among " + ", ".join(AGEING_STATES))
        if repeated_tags(v, str):
            raise ValueError(f"distinct ageing states (each given once); got {v}")
        return v


def dynmod_test(case, overrides: dict | None = None) -> DynamicModulusTest:
    """The validated `[test]` section of ``case`` (with ``overrides``), checked against the specimen."""
    test = validate_model(DynamicModulusTest, dict(case.test, **(overrides or {})), f"{case.name} [test]")
    if test.kind != "dynamic_modulus":
        raise InputError("test.kind", test.kind, "'dynamic_modulus'")
    if case.specimen.mould.shape != "cylinder":
        raise InputError("specimen.mould.shape", case.specimen.mould.shape, "'cylinder' for the dynamic modulus test")
    if case.contacts is None:
        raise InputError("contacts", None, "a [contacts] section with the phase pairs' models")
    if test.fit_cycles > test.n_cycles:
        raise InputError("test.fit_cycles", test.fit_cycles, f"at most n_cycles = {test.n_cycles}")
    kinds = {m.kind for m in case.contacts.pairs.get("mortar-mortar", [])}
    if test.burgers_share is not None and not {"burgers", "pbond"} <= kinds:
        raise InputError(
            "test.burgers_share", test.burgers_share, "a case whose mortar-mortar pair has a burgers and a pbond entry"
        )
    return test


def dynmod_params(case, test: DynamicModulusTest, specimen_npz, contacts: dict, frequency_hz: float) -> dict:
    """Parameters of the YADE job ``dynamic_modulus`` for one frequency."""
    mould = case.specimen.mould
    passes = passes_per_cycle(test, contacts, frequency_hz)
    # raised for fast Burgers contacts: the bonds' split keeps law_passes_per_cycle (key absent otherwise,
    # so that a run's steps keep the parameters they ran with)
    bonds = {"bond_passes_per_cycle": test.law_passes_per_cycle} if passes != test.law_passes_per_cycle else {}
    return {
        "specimen_file": str(Path(specimen_npz).resolve()),
        "contacts": contacts,
        "cylinder": {"radius_m": mould.radius_m, "height_m": mould.height_m},
        "loading": {
            "frequency_hz": float(frequency_hz),
            "simulated_frequency_hz": test.simulated_frequency_hz,
            "n_cycles": test.n_cycles,
            "fit_cycles": test.fit_cycles,
            "seating_strain": test.seating_strain,
            "seating_cycles": test.seating_cycles,
            "peak_strain": test.peak_strain,
            "samples_per_cycle": test.samples_per_cycle,
            "law_passes_per_cycle": passes,
            **bonds,
        },
        "damping": test.damping,
        "timestep_safety": test.timestep_safety,
        "density_scaling": test.density_scaling,
        "gauge_fraction": test.gauge_fraction,
        "law_pass_interval": test.law_pass_interval,
    }


def dynmod_step(run_dir, name: str, params: dict, seed: int, progress: bool = True, timeout_s: float = 7200.0):
    """Run (resume, or skip when done) one frequency in ``run_dir/name``; its results."""
    result = yade_step(run_dir, name, "dynamic_modulus", params, seed=seed, timeout_s=timeout_s, progress=progress)
    return read_dynmod(result.run_dir)


def read_dynmod(step_dir) -> dict:
    """Summary and cycle record of one dynamic modulus step."""
    step_dir = Path(step_dir)
    for name in ("summary.json", "cycles.csv"):
        if not (step_dir / name).is_file():
            raise OutputUnreadableError(f"the dynamic modulus step finished without {name} in {step_dir}")
    return {"summary": read_json(step_dir, "summary.json"), "cycles": read_csv(step_dir, "cycles.csv"), "dir": step_dir}


class DynamicModulusSummary(SummaryModel):
    """``summary.json`` of a yi2021-dynmod run (further fields are allowed and kept)."""

    points: list = Field(
        description="per ageing state and frequency: frequency_hz, dynamic_modulus_pa, "
        "phase_angle_deg, lab_dynamic_modulus_pa, error_vs_lab_pct"
    )
    simulated_frequency_hz: float = Field(description="frequency every test runs at in scaled time, Hz")
    n_spheres: int = Field(description="balls of the specimen")
    n_contacts: int = Field(description="contacts of the specimen at the start of loading")
    dt_s: float = Field(description="time step, s")


@dataclass
class Yi2021DynamicModulus:
    """The yi2021-dynmod study: one specimen, every ageing state and frequency, against Table 7."""

    case: object
    ageing: tuple | None = None
    frequencies_hz: tuple | None = None
    burgers_macro: dict | None = None
    burgers_label: str | None = None
    progress: bool = True
    name: str = "yi2021-dynmod"
    timeout_s: float = STEP_TIME_LIMIT_S
    # a run made before test.viscous_step_max (2026-12-24) resumes with its passes: law_passes_per_cycle alone
    former_passes: bool = False

    # -- the study's command line and run directory (pavedem.workflows.registry) ----------
    @staticmethod
    def add_arguments(p) -> None:
        p.add_argument(
            "--ageing",
            default=None,
            metavar="A[,A...]",
            help="ageing states among none,2d,5d,8d (default the case's, none)",
        )
        p.add_argument(
            "--frequencies",
            default=None,
            metavar="HZ[,HZ...]",
            help="loading frequencies in Hz (default the case's 25,10,5,1)",
        )
        p.add_argument(
            "--burgers",
            default=None,
            metavar="FILE",
            help="the mastic's Burgers set from a CSV (ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s; e.g. "
            "from `pavedem mesoparams fit-burgers`), through Eqs. 1-8 (default the paper's Table 3)",
        )

    @classmethod
    def from_args(cls, case, args):
        from pavedem.cli.study_options import comma_list, timeout_s

        maker = cls(
            case=case,
            ageing=comma_list(args.ageing, "--ageing", str, "e.g. none,2d,5d,8d"),
            frequencies_hz=comma_list(args.frequencies, "--frequencies", float, "frequencies in Hz, e.g. 25,10,5,1"),
            progress=not args.no_progress,
            timeout_s=timeout_s(args),
        )
        if args.burgers:  # the values go into inputs.json: a resumed run does not read the file again
            maker.burgers_macro = read_burgers_file(args.burgers, maker.validate().ageing)
            maker.burgers_label = Path(args.burgers).name
        return maker

    def inputs(self) -> dict:
        test = self.validate()
        return {
            "ageing": list(test.ageing),
            "frequencies_hz": list(test.frequencies_hz),
            "burgers_macro": self.burgers_macro,
            "burgers_label": self.burgers_label,
            "viscous_step_max": test.viscous_step_max,
        }

    def execution(self) -> dict:
        return {"timeout_s": self.timeout_s}

    @classmethod
    def from_inputs(cls, case, inputs: dict, progress: bool = True, execution: dict | None = None):
        return cls(
            case=case,
            ageing=tuple(inputs["ageing"]),
            frequencies_hz=tuple(inputs["frequencies_hz"]),
            burgers_macro=inputs.get("burgers_macro"),
            burgers_label=inputs.get("burgers_label"),
            progress=progress,
            timeout_s=(execution or {}).get("timeout_s") or STEP_TIME_LIMIT_S,
            former_passes="viscous_step_max" not in inputs,
        )

    @staticmethod
    def print_summary(summary: dict) -> None:
        for p in summary["points"]:
            lab = (
                f", lab {p['lab_dynamic_modulus_pa'] / 1e6:.0f} MPa ({p['error_vs_lab_pct']:+.1f} %)"
                if p["lab_dynamic_modulus_pa"]
                else ""
            )
            print(
                f"{p['ageing']} {p['frequency_hz']:g} Hz: |E*| {p['dynamic_modulus_pa'] / 1e6:.0f} MPa, "
                f"phase {p['phase_angle_deg']:.2f} deg{lab}"
            )
        print(f"{summary['n_spheres']} spheres; wall time {summary['wall_time_s']} s")

    def validate(self) -> DynamicModulusTest:
        """Check everything before work starts (exit 2 on bad input, nothing written)."""
        over = {}
        if self.ageing is not None:
            over["ageing"] = list(self.ageing)
        if self.frequencies_hz is not None:
            freqs = [float(f) for f in self.frequencies_hz]
            if not freqs or any(not (f > 0 and math.isfinite(f)) for f in freqs):
                raise InputError("--frequencies", freqs, "positive loading frequencies in Hz, e.g. 25,10,5,1")
            if repeated_tags(freqs, lambda f: f"{f:g}"):
                raise InputError("--frequencies", freqs, "distinct frequencies to 6 digits (each given once)")
            over["frequencies_hz"] = freqs
        if self.former_passes:
            over["viscous_step_max"] = None
        test = dynmod_test(self.case, over)
        self.burgers_sets(test)  # a bad Burgers set stops here
        return test

    def burgers_sets(self, test) -> dict:
        """The mastic's Burgers set per ageing state: ``burgers_macro`` by Eqs. 1-8, the case's own, or Table 3.

        States without a set (a case without Burgers contacts, run as written) are left out.
        """
        from pavedem.analysis.mesoparams import BurgersMacro

        out = {}
        for a in test.ageing:
            if self.burgers_macro:
                if a not in self.burgers_macro:
                    raise InputError("--burgers", self.burgers_label, f"a Burgers set for the ageing state {a!r}")
                out[a] = burgers_set(
                    a, BurgersMacro(*self.burgers_macro[a]), test.tangential_poisson, self.burgers_label or "set"
                )
            elif test.contacts_from == "case":
                found = case_burgers_set(self.case.contacts.to_job())
                if found:
                    out[a] = found
            else:
                out[a] = burgers_set(a)
        return out

    def make(self, run) -> dict:
        """Specimen, then one YADE step per ageing state and frequency; summary, tables, figures, report."""
        test = self.validate()
        t0 = time.time()
        results = []
        with run.running(self.name):
            spec = specimen_step(
                run.path, specimen_inputs(self.case, self.case.seed), progress=self.progress, timeout_s=self.timeout_s
            )
            sets, used = self.burgers_sets(test), {}
            as_written = test.contacts_from == "case" and not self.burgers_macro
            for ageing in test.ageing:
                contacts = used[ageing] = ageing_contacts(
                    self.case.contacts.to_job(),
                    ageing,
                    test.target_poisson,
                    None if as_written else sets[ageing],
                    test.burgers_share,
                    paper_tables=test.contacts_from == "paper-tables",
                )
                for f in test.frequencies_hz:
                    params = dynmod_params(self.case, test, spec / "bodies.npz", contacts, f)
                    res = dynmod_step(
                        run.path, f"{ageing}/{f:g}hz", params, self.case.seed, self.progress, self.timeout_s
                    )
                    results.append({"ageing": ageing, "frequency_hz": float(f), **res})
            summary = self._summarise(test, results, time.time() - t0)
            summary["burgers"] = burgers_check(test, sets, used)
            from pavedem.report.yi2021 import write_outputs

            write_outputs(run, self, results, summary)
        return summary

    def _summarise(self, test, results, wall_s) -> dict:
        from pavedem.analysis.mesoparams import builtin_dynamic_modulus

        lab = builtin_dynamic_modulus()
        points = []
        for r in results:
            s = r["summary"]
            row = lab[(lab["ageing"] == r["ageing"]) & (lab["frequency_hz"] == r["frequency_hz"])]
            lab_pa = float(row["dynamic_modulus_pa"].iloc[0]) if len(row) else None
            points.append(
                {
                    "ageing": r["ageing"],
                    "frequency_hz": r["frequency_hz"],
                    "dynamic_modulus_pa": s["dynamic_modulus_pa"],
                    "phase_angle_deg": s["phase_angle_deg"],
                    "lab_dynamic_modulus_pa": lab_pa,
                    "error_vs_lab_pct": 100 * (s["dynamic_modulus_pa"] / lab_pa - 1) if lab_pa else None,
                    "platen_dynamic_modulus_pa": s["platen"]["modulus_pa"],
                    "time_scale": s["time_scale"],
                    "steps_per_cycle": s["steps_per_cycle"],
                    "bottom_over_top_force_amplitude": s["bottom_over_top_force_amplitude"],
                    "platen_contact_kept": s["min_top_force_n"] > 0,
                    "quasi_static": bool(
                        s["bottom_over_top_force_amplitude"] is not None
                        and abs(s["bottom_over_top_force_amplitude"] - 1) <= QUASI_STATIC_TOLERANCE
                    ),
                    "fit_residual_ratio_stress": s["gauge"]["stress_fit"]["residual_ratio"],
                    "fit_residual_ratio_strain": s["gauge"]["strain_fit"]["residual_ratio"],
                    "theta": s["rod_inertia"]["theta"],
                    "inertia_estimate": s["rod_inertia"]["modulus_error"],
                    "transit_steps": s["rod_inertia"]["transit_steps"],
                    "law_pass_steps": s["laws"]["k"] if s["laws"] else None,
                    "law_passes_per_cycle": read_json(r["dir"], "job.json")["params"]["loading"].get(
                        "law_passes_per_cycle"
                    ),
                    # the longest viscous step over the fastest (scaled) Burgers time constant; None: not
                    # recorded (before 2026-12-24) or no Burgers contact
                    "viscous_step_over_tau_max": (s["laws"] or {}).get("viscous_step_over_tau_max"),
                    "n_steps": s["n_steps"],
                    "cpu_s": s["cpu_s"],
                }
            )
        rising = {}
        for a in test.ageing:
            pts = sorted((p for p in points if p["ageing"] == a), key=lambda p: p["frequency_hz"])
            rising[a] = all(q["dynamic_modulus_pa"] > p["dynamic_modulus_pa"] for p, q in zip(pts, pts[1:]))
        first = results[0]["summary"]
        return {
            "case": self.case.name,
            "preset": self.case.preset,
            "seed": self.case.seed,
            "simulated_frequency_hz": test.simulated_frequency_hz,
            "points": points,
            "modulus_rises_with_frequency": rising,
            "n_spheres": first["n_spheres"],
            "n_contacts": first["n_contacts"],
            "dt_s": first["dt_s"],
            "damping": test.damping,
            "n_cycles": test.n_cycles,
            "fit_cycles": test.fit_cycles,
            "seating_cycles": test.seating_cycles,
            "law_passes_per_cycle": test.law_passes_per_cycle,
            "viscous_step_max": test.viscous_step_max,
            "wall_time_s": round(wall_s, 1),
            "yade_cpu_s": round(sum(p["cpu_s"] for p in points), 1),
        }
