"""Four-point bending as a workflow step: the `[test]` section, job parameters, the YADE step, results."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from pavedem.config.validation import StrictModel, validate_model
from pavedem.errors import InputError, OutputUnreadableError
from pavedem.workflows.steps import yade_step
from pavedem.yade_scripts.reader import read_csv, read_json, read_records
from pavedem.yade_scripts.runtime.bending.quasistatic import DEFAULT_TOLERANCES as _Q
from pavedem.yade_scripts.runtime.jobs.four_point_bending import DEFAULTS as FPB_DEFAULTS
from pavedem.yade_scripts.writer import JOB_NAME

__all__ = [
    "BendingTest",
    "bending_test",
    "bending_params",
    "bending_step",
    "read_bending",
    "read_stage_rows",
    "roller_friction",
    "beam_modulus_pa",
    "step_beam_modulus_pa",
]


# the engine job's defaults are the only copy (its module is numpy-only, importable here)
_J = FPB_DEFAULTS
_R, _L = FPB_DEFAULTS["rollers"], FPB_DEFAULTS["loading"]


class BendingTest(StrictModel):
    """The `[test]` section of a four-point bending case (dfos-4pb case file defaults).

    Supports 300 mm apart, loading rollers 100 mm apart (50 and 150 mm in the study's
    extra runs), rollers 20 mm in diameter and 110 mm long, displacement control in
    stages of 0.3 mm of roller travel. ``speed_m_s`` is the DEM's roller speed: the
    lab's 50 mm/min is far too slow to step, so the DEM loads faster and proves each
    stage quasi-static (reaction balance, unbalanced force, kinetic energy ratio) after a
    hold; the checks are in every stage's record.
    """

    kind: str = "four_point_bending"
    support_span_m: float = Field(_R["support_span_m"], gt=0)
    loading_span_m: float = Field(_R["loading_span_m"], gt=0)
    roller_diameter_m: float = Field(_R["diameter_m"], gt=0)
    roller_length_m: float = Field(_R["length_m"], gt=0)
    roller_segments: int = Field(_R["segments"], ge=8, le=720)
    stage_travel_m: float = Field(_L["stage_travel_m"], gt=0)
    n_stages: int = Field(
        _L["n_stages"], ge=3, le=200, description="load stages (3 or more: the fits with an intercept need 3 points)"
    )
    speed_m_s: float = Field(_L["speed_m_s"], gt=0, le=1.0)
    hold_max_steps: int = Field(_L["hold_max_steps"], ge=0)
    chunk_steps: int = Field(_L["chunk_steps"], ge=1)
    damping: float = Field(
        _J["damping"], ge=0, lt=1, description="local damping (0.3 settles a held stage fastest here)"
    )
    gravity: bool = _J["gravity"]
    settle_max_steps: int = Field(
        _J["settle_max_steps"], ge=0, description="steps of the settle under gravity before the first stage (at most)"
    )
    timestep_safety: float = Field(_J["timestep_safety"], gt=0, le=1)
    density_scaling: float = Field(_J["density_scaling"], gt=0)
    zone_half_length_m: float | None = Field(
        _J["zone_half_length_m"],
        gt=0,
        description="pure bending zone: mid-span +- this (default half the loading "
        "span: the zone between the loading rollers)",
    )
    profile_window_m: float = Field(_J["profile_window_m"], gt=0, description="gauge length of the DEM strain profile")
    reaction_tolerance: float = Field(_Q["reaction_imbalance"], gt=0)
    unbalanced_tolerance: float = Field(_Q["unbalanced_force"], gt=0)
    kinetic_energy_tolerance: float = Field(_Q["kinetic_energy_ratio"], gt=0)
    law_pass_interval: int | None = Field(None, ge=1, description="fixed pass interval k (default adaptive)")
    readopt: Literal["walls", "all", "none"] = Field(
        _J["readopt"],
        description="contacts YADE re-made between law passes get the case's law back: walls (the rollers), all, none",
    )

    @model_validator(mode="after")
    def _spans(self):
        if self.loading_span_m >= self.support_span_m:
            raise ValueError(
                f"loading_span_m = {self.loading_span_m}: expected less than support_span_m = {self.support_span_m}"
            )
        if self.loading_span_m <= self.roller_diameter_m:  # the two loading rollers would overlap
            raise ValueError(
                f"loading_span_m = {self.loading_span_m}: expected more than roller_diameter_m = "
                f"{self.roller_diameter_m} (loading rollers apart)"
            )
        return self

    @property
    def zone_half_m(self) -> float:
        """Half length of the pure-bending zone used (m): the case's value, else half the loading span."""
        return self.loading_span_m / 2 if self.zone_half_length_m is None else self.zone_half_length_m

    @property
    def zone_source(self) -> str:
        """Where the zone came from: ``"case"`` (given) or ``"loading span"`` (the default)."""
        return "loading span" if self.zone_half_length_m is None else "case"


def bending_test(case) -> BendingTest:
    """The validated `[test]` section of ``case``, checked against the beam and the sensor."""
    test = validate_model(BendingTest, case.test, f"{case.name} [test]")
    mould = case.specimen.mould
    if mould.shape != "prism":
        raise InputError("specimen.mould.shape", mould.shape, "'prism' (a beam) for four-point bending")
    if test.support_span_m + test.roller_diameter_m > mould.length_m:
        raise InputError(
            "test.support_span_m",
            test.support_span_m,
            f"rollers inside the beam: support span + roller diameter <= length {mould.length_m} m",
        )
    if test.roller_length_m < mould.width_m:
        raise InputError("test.roller_length_m", test.roller_length_m, f"at least the beam width {mould.width_m} m")
    if 2 * test.zone_half_m > test.loading_span_m + 1e-12:
        raise InputError(
            "test.zone_half_length_m",
            test.zone_half_length_m,
            f"a zone within the loading rollers (<= {test.loading_span_m / 2:g} m for the loading span "
            f"{test.loading_span_m:g} m); leave it unset and the zone follows the loading span",
        )
    return test


def bending_params(case, test: BendingTest, specimen_npz, sensor: dict | None = None) -> dict:
    """Parameters of the YADE job ``four_point_bending`` for one condition."""
    mould = case.specimen.mould
    core_z = case.sensor.core_height_m if case.sensor else _J["core"]["z_m"]
    core_r = case.sensor.half_height_m if case.sensor else _J["core"]["radius_m"]
    return {
        "specimen_file": str(Path(specimen_npz).resolve()),
        "contacts": case.contacts.to_job() if case.contacts else None,
        "beam": {"length_m": mould.length_m, "width_m": mould.width_m, "height_m": mould.height_m},
        "rollers": {
            "support_span_m": test.support_span_m,
            "loading_span_m": test.loading_span_m,
            "diameter_m": test.roller_diameter_m,
            "length_m": test.roller_length_m,
            "segments": test.roller_segments,
        },
        "loading": {
            "stage_travel_m": test.stage_travel_m,
            "n_stages": test.n_stages,
            "speed_m_s": test.speed_m_s,
            "hold_max_steps": test.hold_max_steps,
            "chunk_steps": test.chunk_steps,
        },
        "quasi_static_tolerances": {
            "reaction_imbalance": test.reaction_tolerance,
            "unbalanced_force": test.unbalanced_tolerance,
            "kinetic_energy_ratio": test.kinetic_energy_tolerance,
        },
        "damping": test.damping,
        "gravity": test.gravity,
        "settle_max_steps": test.settle_max_steps,
        "timestep_safety": test.timestep_safety,
        "density_scaling": test.density_scaling,
        "core": {"z_m": core_z, "radius_m": core_r},
        "zone_half_length_m": test.zone_half_m,
        "profile_window_m": test.profile_window_m,
        "law_pass_interval": test.law_pass_interval,
        "readopt": test.readopt,
        "sensor": sensor,
    }


def bending_step(run_dir, name: str, params: dict, seed: int, progress: bool = True, timeout_s: float = 7200.0):
    """Run (resume, or skip when done) one four-point bending condition in ``run_dir/name``."""
    result = yade_step(run_dir, name, "four_point_bending", params, seed=seed, timeout_s=timeout_s, progress=progress)
    return read_bending(result.run_dir)


def read_bending(step_dir) -> dict:
    """The results of a four-point bending step: summary, stage table, strain profiles and the job's parameters."""
    step_dir = Path(step_dir)
    for name in ("summary.json", "stages.csv", "strain_profiles.csv"):
        if not (step_dir / name).is_file():
            raise OutputUnreadableError(f"the bending step finished without {name} in {step_dir}")
    out = {
        "summary": read_json(step_dir, "summary.json"),
        "stages": read_csv(step_dir, "stages.csv"),
        "profiles": read_csv(step_dir, "strain_profiles.csv"),
        "dir": step_dir,
        "params": read_json(step_dir, JOB_NAME)["params"],
    }
    done = [r for r in read_records(step_dir) if r.get("kind") == "done"]
    out["wall_s"] = float(done[-1]["wall_s_job"]) if done else float("nan")
    if (step_dir / "dfos_profiles.csv").is_file():
        out["dfos_profiles"] = read_csv(step_dir, "dfos_profiles.csv")
    return out


def read_stage_rows(step_dir) -> dict:
    """The load stages a bending step has finished so far, from its ``stage_row`` progress records.

    The job writes ``stages.csv`` only when it ends; each stage's row also goes to
    ``progress.jsonl`` as the stage finishes, so a run cut off (or still running) can be read
    up to its last finished stage. A resumed process may record a stage again (its checkpoint
    came before the stage's end): the last row of each stage is kept.

    Returns
    -------
    dict
        Column name -> array, one entry per finished stage in stage order (empty if none):
        the columns of ``stages.csv``.
    """
    rows = {}
    for r in read_records(step_dir, live=True):
        if r.get("kind") == "stage_row":
            rows[int(r["stage"])] = {k: v for k, v in r.items() if k not in ("kind", "wall_s")}
    if not rows:
        return {}
    ordered = [rows[k] for k in sorted(rows)]
    # the records write NaN as null (strict JSON): back to NaN, as the table has it
    return {name: np.array([np.nan if row.get(name) is None else row[name] for row in ordered]) for name in ordered[-1]}


# ball phases that can touch a roller (the sensor lies inside the beam and never does)
_ROLLER_PAIRS = ("aggregate-wall", "mortar-wall")


def roller_friction(params: dict) -> dict:
    """Friction coefficient of the ball-roller contacts of a bending job, from its recorded parameters.

    With a contact-law table (``params["contacts"]``) the law extension gives every contact of
    a pair with a law that law's friction (``aggregate-wall``, ``mortar-wall``; a pair of
    several models gets each model's, listed); a pair without a law keeps YADE's stock
    CohFrictPhys, whose friction is ``tan(min(beam angle, roller angle))`` of the job's
    materials (``params["material"]`` over the job's defaults). Without a table every pair
    is stock.

    Returns
    -------
    dict
        Pair name -> ``{"friction": [coefficient, ...], "source": "contact law" | "stock material"}``.
    """
    from pavedem.yade_scripts.runtime.jobs.four_point_bending import DEFAULTS

    material = {**DEFAULTS["material"], **(params.get("material") or {})}
    stock = math.tan(math.radians(min(material["friction_deg"], material["roller_friction_deg"])))
    laws = (params.get("contacts") or {}).get("pairs") or {}
    out = {}
    for pair in _ROLLER_PAIRS:
        models = laws.get(pair)
        if models:
            out[pair] = {"friction": [float(m["model"].get("friction", 0.0)) for m in models], "source": "contact law"}
        else:
            out[pair] = {"friction": [stock], "source": "stock material"}
    return out


def beam_modulus_pa(
    load_n, deflection_m, width_m: float, height_m: float, support_span_m: float, loading_span_m: float
) -> float:
    """Effective Young's modulus of a beam in four-point bending from load and mid-span deflection (Pa).

    Total load P in two points at distance a = (L - l) / 2 from the supports (support
    span L, loading span l), simply supported elastic beam (Timoshenko & Gere, *Mechanics
    of Materials*, two symmetric point loads)::

        delta_mid = P a (3 L^2 - 4 a^2) / (48 E I),   I = b h^3 / 12

    so ``E = (P / delta) a (3 L^2 - 4 a^2) / (48 I)`` with P / delta the least-squares slope
    of load against deflection through the origin over the load stages. Shear deflection is
    neglected (span / depth = 3 in the study), so this is the apparent modulus, a lower
    bound of the flexural one.

    Parameters
    ----------
    load_n, deflection_m : array_like
        Total roller load (N) and mid-span deflection (m) per load stage.
    width_m, height_m : float
        Beam section b and h (m).
    support_span_m, loading_span_m : float
        L and l (m).
    """
    p = np.asarray(load_n, float)
    d = np.asarray(deflection_m, float)
    a = (support_span_m - loading_span_m) / 2
    inertia = width_m * height_m**3 / 12
    stiffness = float(np.dot(p, d) / np.dot(d, d))
    return stiffness * a * (3 * support_span_m**2 - 4 * a**2) / (48 * inertia)


def step_beam_modulus_pa(result: dict) -> float:
    """:func:`beam_modulus_pa` of one bending step (:func:`read_bending`), from its stages and recorded job."""
    beam, rollers = result["params"]["beam"], result["params"]["rollers"]
    return beam_modulus_pa(
        result["stages"]["load_n"],
        result["stages"]["midspan_deflection_m"],
        beam["width_m"],
        beam["height_m"],
        rollers["support_span_m"],
        rollers["loading_span_m"],
    )
