"""Workflow `calibrate pb`: virtual direct tension, compression and stiffness-ratio tests to calibration lines."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pavedem.errors import InputError, OutputUnreadableError
from pavedem.workflows.steps import yade_step
from pavedem.yade_scripts.reader import read_csv, read_json
from pavedem.yade_scripts.runtime.jobs.calibration_pb import DEFAULTS as PB_DEFAULTS

__all__ = [
    "PbCalibration",
    "SWEEPS",
    "modulus_from_records",
    "fit_lines",
    "point_params",
    "make_from_run",
    "QUASI_STATIC_IMBALANCE",
    "QUASI_STATIC_KINETIC",
]

# sweep -> (test, swept parameter, fitted quantity); the names match `mesoparams invert --lines`
SWEEPS = {
    "tension": ("tension", "pb_emod_gpa", "tensile_modulus_gpa"),
    "compression": ("compression", "emod_gpa", "compressive_modulus_gpa"),
    "poisson": ("compression", "kratio", "poisson"),
}
# the engine job's defaults are the only copy (its module is numpy-only, importable here)
_J = PB_DEFAULTS
_LATTICE = PB_DEFAULTS["specimen"]
# quasi-static: over the fit window the two end layers' forces differ by at most this fraction of their
# mean, and at the last record the kinetic energy is at most this fraction of the work done (the job's
# per-record tolerances)
QUASI_STATIC_IMBALANCE = _J["quasi_static_tolerances"]["reaction_imbalance"]
QUASI_STATIC_KINETIC = _J["quasi_static_tolerances"]["kinetic_energy_ratio"]
HUGE_STRENGTH_PA = 1.0e12  # bonds do not break in the calibration (small-strain elastic tests)


def _positive_list(field_name: str, values, n_min: int = 3) -> tuple:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise InputError(field_name, values, "a comma-separated list of numbers") from None
    if any(not (math.isfinite(v) and v > 0) for v in out):
        raise InputError(field_name, values, "positive finite numbers")
    if len(set(out)) < n_min:
        raise InputError(field_name, values, f"at least {n_min} distinct values (a line and its R^2)")
    return tuple(sorted(out))


def _positive(field_name: str, value, upper: float | None = None) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field_name, value, "a positive number") from None
    if not (math.isfinite(v) and v > 0) or (upper is not None and v > upper):
        raise InputError(field_name, value, "a positive finite number" + (f" at most {upper:g}" if upper else ""))
    return v


@dataclass
class PbCalibration:
    """The three virtual calibration tests of Yi et al. (2021, Section 3.3) on one small specimen.

    - direct tension, parallel bonds only (linear ``emod`` = ``tension_emod_gpa``, small),
      ``pb_emod`` swept -> tensile modulus vs ``pb_emod``;
    - uniaxial compression, ``pb_emod`` = ``fixed_pb_emod_gpa``, ``emod`` swept -> compressive
      modulus vs ``emod``;
    - uniaxial compression, ``emod`` = ``fixed_emod_gpa``, ``kratio`` (= bond kn/ks) swept ->
      Poisson ratio vs ``kratio``.

    ``specimen`` "tiny": an FCC lattice prism of ``cells`` conventional cells of touching
    balls of ``radius_m``, all mastic; otherwise a case (built-in name or TOML path, with
    ``preset`` and ``overrides`` ``KEY=VALUE`` as in ``pavedem validate``) whose specimen is
    built by the specimen job and whose mastic pairs (mortar-*) all get one parallel bond
    with the swept values (aggregate-aggregate keeps the case's model; balls of one
    aggregate stay rigidly bonded; no platens: the end layers are driven). Each test
    loads the end layers to ``final_strain`` in ``n_steps``; the modulus is the least-squares
    slope of stress vs axial strain (affine fit of the middle balls) over the window
    ``fit_window`` (fractions of ``final_strain``), the Poisson ratio minus the slope of
    lateral vs axial strain over the same window. Bonds are unbreakable (strength 1e12 Pa).
    """

    specimen: str = "tiny"
    preset: str | None = None
    overrides: tuple = ()
    pb_emod_gpa: tuple = (1.0, 5.0, 10.0, 20.0)
    emod_gpa: tuple = (1.0, 5.0, 10.0, 20.0)
    kratios: tuple = (1.0, 1.5, 2.0, 2.5)
    tension_emod_gpa: float = 1e-4
    fixed_pb_emod_gpa: float = 2.5
    fixed_emod_gpa: float = 10.0
    kratio: float = 2.5
    friction: float = 0.5
    final_strain: float = _J["final_strain"]
    n_steps: int = _J["n_steps"]
    law_pass_interval: int = _J["law_pass_interval"]
    travel_times: float = _J["travel_times"]
    fit_window: tuple = (0.3, 1.0)
    cells: tuple = tuple(_LATTICE["cells"])
    radius_m: float = _LATTICE["radius_m"]
    seed: int = 1
    progress: bool = True
    timeout_s: float = 1800.0
    name: str = "calibrate-pb"
    case: object = field(default=None, repr=False)

    # -- validation --------------------------------------------------------------------------
    def validate(self) -> PbCalibration:
        """Check every input (InputError, exit 2, before anything is written); loads the case."""
        self.pb_emod_gpa = _positive_list("--pb-emod", self.pb_emod_gpa)
        self.emod_gpa = _positive_list("--emod", self.emod_gpa)
        self.kratios = _positive_list("--ratios", self.kratios)
        for name in ("tension_emod_gpa", "fixed_pb_emod_gpa", "fixed_emod_gpa", "kratio"):
            setattr(self, name, _positive("--" + name.replace("_gpa", "").replace("_", "-"), getattr(self, name)))
        self.final_strain = _positive("--strain", self.final_strain, upper=0.01)
        self.travel_times = _positive("--travel-times", self.travel_times)
        self.radius_m = _positive("--radius-mm", self.radius_m)
        from pavedem.cli.study_options import check_seed

        check_seed(self.seed, "--seed")
        if not (math.isfinite(float(self.friction)) and float(self.friction) >= 0):
            raise InputError("--friction", self.friction, "a friction coefficient >= 0")
        if int(self.n_steps) != self.n_steps or self.n_steps < 200:
            raise InputError("--steps", self.n_steps, "an integer of at least 200 loading steps")
        if int(self.law_pass_interval) != self.law_pass_interval or not 1 <= self.law_pass_interval <= self.n_steps:
            raise InputError(
                "--law-pass-interval", self.law_pass_interval, f"an integer from 1 to --steps ({self.n_steps})"
            )
        cells = tuple(self.cells)
        if len(cells) != 3 or any(int(c) != c or c < 2 for c in cells):
            raise InputError("--cells", self.cells, "three integers >= 2 (nx, ny, nz FCC cells)")
        self.cells = tuple(int(c) for c in cells)
        lo, hi = self.fit_window
        if not (0 <= lo < hi <= 1):
            raise InputError("--fit-window", self.fit_window, "two fractions 0 <= a < b <= 1 of the final strain")
        if self.specimen != "tiny":
            from pavedem.config import load_case

            self.case = load_case(self.specimen, preset=self.preset, overrides=list(self.overrides))
            if self.case.contacts is None:
                raise InputError("--specimen", self.specimen, "a case with a [contacts] section")
        elif self.preset is not None or self.overrides:
            raise InputError(
                "--preset" if self.preset is not None else "--set",
                self.preset or list(self.overrides),
                "nothing with --specimen tiny (a preset or override changes a case)",
            )
        return self

    def inputs(self) -> dict:
        """The inputs document of the run (validated values)."""
        d = {k: v for k, v in asdict(self).items() if k not in ("case", "progress", "timeout_s")}
        if self.case is not None:
            d["case"] = self.case.model_dump(mode="json")
        return d

    # -- the runs ----------------------------------------------------------------------------
    def points(self) -> list:
        """Every test point: (sweep, swept value, emod GPa, pb_emod GPa, kratio)."""
        out = [("tension", x, self.tension_emod_gpa, x, self.kratio) for x in self.pb_emod_gpa]
        out += [("compression", x, x, self.fixed_pb_emod_gpa, self.kratio) for x in self.emod_gpa]
        out += [("poisson", x, self.fixed_emod_gpa, self.fixed_pb_emod_gpa, x) for x in self.kratios]
        return out

    def make(self, run) -> dict:
        """Specimen (case only), one YADE step per point, the fits; writes tables, figure and lines file."""
        from pavedem.report.calibration import write_outputs

        t0 = time.time()
        rows = []
        with run.running(self.name):
            specimen = self._specimen(run)
            for sweep, (test, parameter, _) in SWEEPS.items():
                pts = [pt for pt in self.points() if pt[0] == sweep]
                points = [
                    {"name": f"{parameter}={x:g}", "test": test, "contacts": self._contacts(emod, pb, kr)}
                    for _, x, emod, pb, kr in pts
                ]
                params = point_params(
                    specimen, points, self.final_strain, self.n_steps, self.law_pass_interval, self.travel_times
                )
                res = yade_step(
                    run.path,
                    sweep,
                    "calibration_pb",
                    params,
                    seed=self.seed,
                    timeout_s=self.timeout_s,
                    progress=self.progress,
                )
                for (_, x, emod, pb, kr), point in zip(pts, points):
                    rows.append(
                        dict(
                            sweep=sweep,
                            x=x,
                            emod_gpa=emod,
                            pb_emod_gpa=pb,
                            kratio=kr,
                            **_read_point(Path(res.run_dir) / point["name"], self.fit_window),
                            sweep_wall_time_s=round(res.wall_time_s, 2),
                        )
                    )
            summary = self._summarise(rows, specimen, time.time() - t0)
            write_outputs(run, summary)
            run.update(wall_time_s=summary["wall_time_s"])
        return summary

    def _specimen(self, run) -> dict:
        if self.case is None:
            return {"kind": "lattice", "radius_m": self.radius_m, "cells": list(self.cells)}
        from pavedem.workflows.specimen import specimen_inputs, specimen_step

        step = specimen_step(
            run.path, specimen_inputs(self.case, self.case.seed), progress=self.progress, timeout_s=self.timeout_s
        )
        return {"kind": "file", "specimen_file": str((step / "bodies.npz").resolve())}

    def _contacts(self, emod_gpa: float, pb_emod_gpa: float, kratio: float) -> dict:
        """Law table of one point: every mastic pair one parallel bond with these values."""
        bond = {
            "kind": "pbond",
            "emod_pa": emod_gpa * 1e9,
            "kratio": kratio,
            "friction": self.friction,
            "bond_emod_pa": pb_emod_gpa * 1e9,
            "bond_kratio": kratio,
            "tensile_pa": HUGE_STRENGTH_PA,
            "cohesion_pa": HUGE_STRENGTH_PA,
        }
        if self.case is None:
            return {"pairs": {"mortar-mortar": [{"model": bond, "ratio": 1.0}]}}
        job = self.case.contacts.to_job()
        pairs = {
            name: ([{"model": bond, "ratio": 1.0}] if "mortar" in name else entries)
            for name, entries in job["pairs"].items()
            if "wall" not in name and "sensor" not in name
        }
        for name in ("aggregate-mortar", "mortar-mortar"):
            pairs.setdefault(name, [{"model": bond, "ratio": 1.0}])
        return {"pairs": pairs}

    def _summarise(self, rows: list, specimen: dict, wall_s: float) -> dict:
        first = rows[0]
        return {
            "specimen": self.specimen if self.case is None else self.case.name,
            "specimen_kind": specimen["kind"],
            "cells": list(self.cells) if self.case is None else None,
            "n_spheres": first["n_spheres"],
            "n_contacts": first["n_contacts"],
            "area_m2": first["area_m2"],
            "final_strain": self.final_strain,
            "n_steps": self.n_steps,
            "fit_window": list(self.fit_window),
            "law_pass_interval": self.law_pass_interval,
            "travel_times": self.travel_times,
            "friction": self.friction,
            "tension_emod_gpa": self.tension_emod_gpa,
            "fixed_pb_emod_gpa": self.fixed_pb_emod_gpa,
            "fixed_emod_gpa": self.fixed_emod_gpa,
            "kratio": self.kratio,
            "points": rows,
            "lines": fit_lines(rows),
            "all_quasi_static": all(r["quasi_static"] for r in rows),
            "quasi_static_check": (
                f"over the fit window the end layers' forces differ by at most "
                f"{QUASI_STATIC_IMBALANCE:.0%} of their mean and at the last record the kinetic "
                f"energy is at most {QUASI_STATIC_KINETIC:.0%} of the work done"
            ),
            "strain_method": first["strain_method"],
            "wall_time_s": round(wall_s, 1),
        }


def point_params(
    specimen: dict,
    points: list,
    final_strain: float,
    n_steps: int,
    law_pass_interval: int = _J["law_pass_interval"],
    travel_times: float = _J["travel_times"],
) -> dict:
    """Parameters of the YADE job ``calibration_pb`` for the test ``points`` of one sweep (one YADE start).

    ``points``: [{"name": sub-directory, "test": "tension" | "compression", "contacts": law
    table}, ...]. The loading lasts ``max(n_steps dt, travel_times H / c)`` (c the long-wave
    speed of the mastic contacts, see the job's ``wave_travel_time_s``), so that soft points
    are as slow relative to their waves as stiff ones. The contact-law pass runs every
    ``law_pass_interval`` steps (fixed): the linear part of a parallel bond slides from the
    start in compression (friction 0.5), and the operator split corrects its slip only at a
    pass; the adaptive interval (up to 500 steps) then left a sawtooth that moved the
    compressive modulus by 10 %, k = 10 is within 0.2 % of k = 1.
    """
    return {
        "specimen": specimen,
        "points": points,
        "final_strain": float(final_strain),
        "n_steps": int(n_steps),
        "law_pass_interval": int(law_pass_interval),
        "travel_times": float(travel_times),
    }


def modulus_from_records(rec: dict, fit_window=(0.3, 1.0)) -> dict:
    """Modulus and Poisson ratio from one test's records over the strain window.

    Records whose end-layer strain lies within ``fit_window`` x the largest end-layer strain
    are used; modulus = least-squares slope of stress on axial strain (with an intercept),
    Poisson ratio = minus the slope of lateral on axial strain.
    """
    grip = np.asarray(rec["grip_strain"], float)
    lo, hi = fit_window
    sel = (grip >= lo * grip.max() - 1e-15) & (grip <= hi * grip.max() + 1e-15)
    if sel.sum() < 3:
        raise OutputUnreadableError(f"fewer than 3 records in the fit window {fit_window} of the strain")
    axial = np.asarray(rec["axial_strain"], float)[sel]
    from pavedem.analysis.calibration import linear_fit  # scipy.stats: 1 s of import, kept off the CLI start

    e = linear_fit(axial, np.asarray(rec["stress_pa"], float)[sel])
    nu = linear_fit(axial, np.asarray(rec["lateral_strain"], float)[sel])
    imbalance = float(np.max(np.asarray(rec["reaction_imbalance"], float)[sel]))
    kinetic = float(np.asarray(rec["kinetic_energy_ratio"], float)[-1])
    return {
        "modulus_gpa": e.slope / 1e9,
        "modulus_r2": e.r2,
        "poisson": -nu.slope,
        "poisson_r2": nu.r2,
        "n_fit": int(sel.sum()),
        "strain_window": [float(axial.min()), float(axial.max())],
        "max_reaction_imbalance": imbalance,
        "final_kinetic_energy_ratio": kinetic,
        "quasi_static": bool(imbalance <= QUASI_STATIC_IMBALANCE and kinetic <= QUASI_STATIC_KINETIC),
    }


def _read_point(step_dir, fit_window) -> dict:
    step_dir = Path(step_dir)
    for name in ("summary.json", "records.csv"):
        if not (step_dir / name).is_file():
            raise OutputUnreadableError(f"the calibration step finished without {name} in {step_dir}")
    s = read_json(step_dir, "summary.json")
    out = modulus_from_records(read_csv(step_dir, "records.csv"), fit_window)
    out.update(
        n_spheres=s["n_spheres"],
        n_contacts=s["n_contacts"],
        area_m2=s["area_m2"],
        n_steps=s["load"]["n_steps"],
        loading_over_travel_time=s["load"]["loading_over_travel_time"],
        dt_s=s["dt_s"],
        strain_method=s["strain_method"],
        dir=str(step_dir),
    )
    return out


def fit_lines(rows: list) -> dict:
    """One least-squares line per sweep: the quantity against the swept parameter, with R^2 and range."""
    from pavedem.analysis.calibration import linear_fit

    lines = {}
    for sweep, (_, parameter, quantity) in SWEEPS.items():
        pts = [r for r in rows if r["sweep"] == sweep]
        if len(pts) < 3:
            continue
        x = np.array([r["x"] for r in pts])
        y = np.array([r["modulus_gpa"] if quantity != "poisson" else r["poisson"] for r in pts])
        f = linear_fit(x, y)
        lines[quantity] = {
            "quantity": quantity,
            "parameter": parameter,
            "slope": f.slope,
            "intercept": f.intercept,
            "r2": f.r2,
            "n": f.n,
            "x_min": float(x.min()),
            "x_max": float(x.max()),
            "slope_ci95": list(f.slope_ci),
        }
    return lines


def make_from_run(run, progress: bool = True) -> dict:
    """Make (or resume) a calibrate-pb run from its ``inputs.json``: finished points are skipped."""

    # every field its inputs() writes: an emptied inputs.json must not run the defaults
    d = run.require_inputs([k for k in PbCalibration().inputs() if k != "case"])
    d.pop("case", None)
    fields_ = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
    maker = PbCalibration(**fields_, progress=progress).validate()
    return maker.make(run)
