"""The cai2013-csr study's `[test]` section (:class:`CsrTest`) and the parameters of its YADE job
``uniaxial_csr`` per lab rate: time scaling, the bond strengths' rate law, the contacts as the job gets them."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator

from pavedem.config.validation import CaseInputError, StrictModel, repeated_tags, validate_model
from pavedem.errors import InputError
from pavedem.yade_scripts.runtime.jobs.uniaxial_csr import DEFAULTS as CSR_DEFAULTS
from pavedem.yade_scripts.runtime.laws.engine import DEFAULT_VISC_EPS

__all__ = ["CsrTest", "csr_test", "time_factor", "csr_params", "strength_rate_law", "contact_readings", "STRENGTHS"]

STRENGTHS = ("normal", "weibull")

# the engine job's defaults are the only copy (its module is numpy-only, importable here)
_J = CSR_DEFAULTS
_Q = CSR_DEFAULTS["quasi_static_tolerances"]


class CsrTest(StrictModel):
    """The `[test]` section of a uniaxial constant-strain-rate case (Cai et al. 2013 defaults).

    Time scaling (McDowell et al. 2009): the DEM models a lab rate ``r`` at the platen
    strain rate ``r F`` with the Burgers viscosities divided by ``F``. ``time_scaling =
    "speed"``: ``F = speed_factor`` for every rate (each rate has its own platen speed);
    ``"viscosity"`` (the paper's choice for the two lower rates): every rate runs at the
    platen rate ``reference_rate x speed_factor`` and ``F = reference_rate x speed_factor / r``.
    Bond strengths scale with the lab rate, ``(r / rate0)^n``.
    """

    kind: Literal["uniaxial_csr"] = "uniaxial_csr"
    rates_1_s: list[float] = Field([0.005, 0.0005, 0.00005], min_length=1)
    final_strain: float = Field(_J["final_strain"], gt=0, le=0.5, description="axial strain at the end of the test")
    time_scaling: Literal["speed", "viscosity"] = "viscosity"
    speed_factor: float = Field(100.0, gt=0, description="platen speed factor at the reference rate")
    reference_rate_1_s: float | None = Field(None, gt=0, description="viscosity scaling: default the highest rate")
    strength: Literal["normal", "weibull"] = "normal"
    weibull_shape: float = Field(1.1, gt=0)
    weibull_scale_n: float = Field(60.0, gt=0)
    n_records: int = Field(_J["n_records"], ge=5, le=10000)
    density_scaling: float = Field(_J["density_scaling"], gt=0)
    damping: float = Field(_J["damping"], ge=0, lt=1)
    timestep_safety: float = Field(_J["timestep_safety"], gt=0, le=1)
    visc_eps: float = Field(DEFAULT_VISC_EPS, gt=0, le=0.2, description="viscous step / fastest Burgers time constant")
    release_stress_pa: float = Field(_J["release_stress_pa"], ge=0)
    bond_at_packing_forces: bool = Field(
        True,
        description="bonded contacts start at the force the packing left "
        "on them (below 1 % of the strength), not at Km times their overlap",
    )
    equilibrate_max_steps: int = Field(_J["equilibrate_max_steps"], ge=0)
    equilibrate_unbalanced: float = Field(_J["equilibrate_unbalanced"], gt=0)
    mid_band_fraction: float = Field(_J["mid_band_fraction"], gt=0, le=1)
    reaction_tolerance: float = Field(_Q["reaction_imbalance"], gt=0)
    unbalanced_tolerance: float = Field(_Q["unbalanced_force"], gt=0)
    kinetic_energy_tolerance: float = Field(_Q["kinetic_energy_ratio"], gt=0)
    lab_peak_pa: float = Field(3.19e6, gt=0, description="lab peak stress sigma0 at lab_rate0")
    lab_rate0_1_s: float = Field(0.0005, gt=0)
    lab_exponent: float = Field(0.325, ge=0)

    @field_validator("rates_1_s")
    @classmethod
    def _positive(cls, rates):
        bad = [r for r in rates if not (r > 0 and math.isfinite(r))]
        if bad:
            raise ValueError(f"positive strain rates (1/s); got {bad}")
        if repeated_tags(rates, lambda r: f"{r:g}"):
            raise ValueError(f"distinct strain rates to 6 digits (each runs once per strength and seed); got {rates}")
        return rates


def csr_test(case, rates=None, final_strain=None) -> CsrTest:
    """The validated `[test]` section of ``case`` with the command line's rates / final strain."""
    data = dict(case.test)
    if rates is not None:
        data["rates_1_s"] = list(rates)
    if final_strain is not None:
        data["final_strain"] = final_strain
    try:
        test = validate_model(CsrTest, data, f"{case.name} [test]")
    except CaseInputError as exc:  # name the fields as in the case file
        raise CaseInputError([(f"test.{f}", v, e) for f, v, e in exc.problems], case.name) from None
    if case.specimen.mould.shape != "cylinder":
        raise InputError("specimen.mould.shape", case.specimen.mould.shape, "'cylinder' for the uniaxial test")
    if case.contacts is None or "aggregate-aggregate" not in case.contacts.pairs:
        raise InputError("contacts.pairs", None, "an aggregate-aggregate Burgers model")
    return test


def time_factor(test: CsrTest, rate_1_s: float) -> float:
    """The time-scaling factor ``F`` of lab rate ``rate_1_s``: DEM platen rate ``r F``, viscosities / ``F``."""
    if test.time_scaling == "speed":
        return test.speed_factor
    ref = test.reference_rate_1_s or max(test.rates_1_s)
    return test.speed_factor * ref / rate_1_s


def strength_rate_law(case, test: CsrTest) -> dict:
    """The power law the bond strengths follow, ``(r / rate0)^exponent``: the case's
    ``contacts.strength_rate`` if it sets one, else the lab's (``test.lab_rate0_1_s``, ``test.lab_exponent``)."""
    job = case.contacts.to_job()
    sr = job.get("strength_rate") or {"rate0_1_s": test.lab_rate0_1_s, "exponent": test.lab_exponent}
    return {"rate0_1_s": float(sr["rate0_1_s"]), "exponent": float(sr["exponent"])}


def contact_readings(case) -> dict:
    """What the report states of the case's contacts: the platen model, and whether bending and
    twisting outlive the contact bond (``moments_without_bond``; Cai et al.: they go with it)."""
    pairs = case.contacts.to_job()["pairs"]
    burgers = [e["model"] for e in pairs["aggregate-aggregate"] if e["model"]["kind"] == "burgers"]
    platen = [e["model"] for e in pairs.get("aggregate-wall", [])]
    return {
        "platen": platen[0] if len(platen) == 1 else None,
        "moments": any(b["moments"] for b in burgers),
        "moments_without_bond": any(b["moments"] and b["moments_without_bond"] for b in burgers),
    }


def _contacts(case, test: CsrTest, rate_1_s: float, strength: str) -> dict:
    job = case.contacts.to_job()
    job["time_scale"] = case.contacts.time_scale * time_factor(test, rate_1_s)
    sr = dict(job.get("strength_rate") or {"rate0_1_s": test.lab_rate0_1_s, "exponent": test.lab_exponent})
    sr["rate_1_s"] = rate_1_s
    job["strength_rate"] = sr
    if strength == "weibull":
        for entry in job["pairs"]["aggregate-aggregate"]:
            if entry["model"]["kind"] == "burgers":
                entry["model"]["normal_strength_n"] = {
                    "kind": "weibull",
                    "value": 0.0,
                    "mean": 0.0,
                    "sd": 0.0,
                    "shape": test.weibull_shape,
                    "scale": test.weibull_scale_n,
                }
    return job


def csr_params(case, test: CsrTest, rate_1_s: float, strength: str, specimen_npz) -> dict:
    """Parameters of the YADE job ``uniaxial_csr`` for one lab rate and strength distribution."""
    f = time_factor(test, rate_1_s)
    return {
        "specimen_file": str(Path(specimen_npz).resolve()),
        "contacts": _contacts(case, test, rate_1_s, strength),
        "dem_strain_rate_1_s": rate_1_s * f,
        "final_strain": test.final_strain,
        "n_records": test.n_records,
        "density_scaling": test.density_scaling,
        "damping": test.damping,
        "timestep_safety": test.timestep_safety,
        "equilibrate_max_steps": test.equilibrate_max_steps,
        "equilibrate_unbalanced": test.equilibrate_unbalanced,
        "release_stress_pa": test.release_stress_pa,
        "mid_band_fraction": test.mid_band_fraction,
        "law_options": {"visc_eps": test.visc_eps},
        "packing_modulus_pa": (
            float(case.specimen.packing.modulus_pa)
            if test.bond_at_packing_forces and case.specimen.method == "packing"
            else None
        ),
        "quasi_static_tolerances": {
            "reaction_imbalance": test.reaction_tolerance,
            "unbalanced_force": test.unbalanced_tolerance,
            "kinetic_energy_ratio": test.kinetic_energy_tolerance,
        },
    }
