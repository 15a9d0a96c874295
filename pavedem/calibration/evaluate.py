"""One calibration evaluation (a batch ``run_one``): the study's DEM at one parameter set, read at the target's points."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np

from pavedem.calibration.space import apply_params
from pavedem.calibration.targets import Target, TargetPoint
from pavedem.errors import InputError
from pavedem.workflows.steps import STEP_TIME_LIMIT_S

__all__ = ["evaluate", "RUN_ONE", "study_run", "target_from_json", "build_shared_specimens"]

RUN_ONE = "pavedem.calibration.evaluate:evaluate"


def target_from_json(doc: dict) -> Target:
    points = tuple(
        TargetPoint(p["quantity"], float(p["value"]), float(p["weight"]), dict(p["where"])) for p in doc["points"]
    )
    return Target(doc["study"], doc["form"], points, doc.get("source", ""))


def study_run(maker, kind: str, case, run_dir: Path):
    """A normal study run directory at ``run_dir`` (``inputs.json``, manifest; ``pavedem resume`` reads it)."""
    from pavedem.runs import new_run

    inputs = {"kind": kind, "case": case.model_dump(mode="json")}
    if callable(getattr(maker, "inputs", None)):  # the study registry's makers say what they need
        inputs.update(maker.inputs())
    else:  # makers before the registry: the fields their make_from_run reads back
        inputs.update(
            {
                k: (list(v) if isinstance(v, tuple) else v)
                for k, v in vars(maker).items()
                if k not in ("case", "progress", "name", "timeout_s", "workers") and not k.startswith("_")
            }
        )
    run = new_run(kind, "", inputs, case.seed, root=run_dir.parent, run_id=run_dir.name, exist_ok=True)
    run.update(execution={"timeout_s": maker.timeout_s, "workers": getattr(maker, "workers", 1)})
    return run


def _interp(x, y, at: float) -> float:
    """Linear interpolation of a recorded curve; NaN outside what was recorded."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    order = np.argsort(x)
    x, y = x[order], y[order]
    if not len(x) or at < x[0] or at > x[-1]:
        return float("nan")
    return float(np.interp(at, x, y))


def _cai_maker(case, target: Target, timeout_s: float, workers: int = 1):
    """The cai2013-csr maker at the target's rates (to its largest strain for a curve), validated.

    ``workers``: rates run side by side (an evaluation given the cores of idle batch workers).
    """
    from pavedem.workflows.cai2013 import CaiCsr

    maker = CaiCsr(
        case=case,
        seeds=1,
        rates_1_s=tuple(target.values_for("rate_1_s")),
        progress=False,
        timeout_s=timeout_s,
        workers=workers,
    )
    test = maker.validate()
    if target.form == "curve":
        maker.final_strain = max(test.final_strain, max(p.where["axial_strain"] for p in target.points))
    return maker, maker.validate()


def _yi_maker(case, target: Target, timeout_s: float):
    """The yi2021-dynmod maker at the target's ageing states and frequencies, validated."""
    from pavedem.workflows.yi2021 import Yi2021DynamicModulus

    maker = Yi2021DynamicModulus(
        case=case,
        ageing=tuple(target.values_for("ageing")),
        frequencies_hz=tuple(target.values_for("frequency_hz")),
        progress=False,
        timeout_s=timeout_s,
    )
    return maker, maker.validate()


def check_target(study: str, case, target: Target) -> None:
    """Refuse (exit 2, before any run) a target the study cannot be run at with ``case``: rates,
    strains, ageing states or frequencies its test refuses, travels beyond the dfos loading."""
    if study in ("cai2013-csr", "yi2021-dynmod"):
        try:
            (_cai_maker if study == "cai2013-csr" else _yi_maker)(case, target, 1.0)
        except InputError as exc:  # say that the target's points asked for it
            raise InputError(
                f"{target.source}: {exc.field.lstrip('-')}",
                exc.value,
                f"{exc.expected} (the target's points run as {study})",
            ) from None
    elif study == "dfos-4pb":
        from pavedem.workflows.bending import bending_test

        test = bending_test(case)
        travel_m = test.n_stages * test.stage_travel_m
        beyond = [p.where["roller_travel_m"] for p in target.points if p.where["roller_travel_m"] > travel_m]
        if beyond:
            raise InputError(
                f"{target.source}: roller_travel_m", beyond, f"travels within the test's loading ({travel_m:g} m)"
            )


def _cai(case, target: Target, run_dir: Path, timeout_s: float, workers: int = 1) -> list:
    from pavedem.yade_scripts.reader import read_csv

    maker, test = _cai_maker(case, target, timeout_s, workers)
    rates = tuple(target.values_for("rate_1_s"))
    strength = maker.strengths(test)[0]
    summary = maker.make(study_run(maker, "cai2013-csr", case, run_dir))
    peaks = {p["rate_1_s"]: p["peak_stress_pa"] for p in summary["by_strength"][strength]["per_rate"]}
    if target.form == "peaks":
        return [peaks[p.where["rate_1_s"]] for p in target.points]
    curves = {r: read_csv(run_dir, f"curves_{strength}_seed-{case.seed}_rate-{r:g}.csv") for r in rates}
    return [
        _interp(
            curves[p.where["rate_1_s"]]["axial_strain"],
            curves[p.where["rate_1_s"]]["axial_stress_pa"],
            p.where["axial_strain"],
        )
        for p in target.points
    ]


def _yi(case, target: Target, run_dir: Path, timeout_s: float, workers: int = 1) -> list:
    maker, _ = _yi_maker(case, target, timeout_s)
    summary = maker.make(study_run(maker, "yi2021-dynmod", case, run_dir))
    got = {(p["ageing"], float(p["frequency_hz"])): p for p in summary["points"]}
    return [got[(p.where["ageing"], p.where["frequency_hz"])][p.quantity] for p in target.points]


def _dfos(case, target: Target, run_dir: Path, timeout_s: float, workers: int = 1) -> list:
    """Condition I (no sensor) only: its load against roller travel is what a lab beam gives."""
    from pavedem.runs import new_run
    from pavedem.workflows.bending import bending_step, bending_test
    from pavedem.workflows.dfos_4pb import condition_cases, reference_params
    from pavedem.workflows.specimen import specimen_inputs, specimen_step

    test = bending_test(case)
    case_i, _ = condition_cases(case)
    run = new_run(
        "dfos-4pb-condition-I",
        "",
        {"kind": "dfos-4pb-condition-I", "case": case.model_dump(mode="json")},
        case.seed,
        root=run_dir.parent,
        run_id=run_dir.name,
        exist_ok=True,
    )
    with run.running("condition-I"):
        spec = specimen_step(run.path, specimen_inputs(case_i, case.seed), progress=False, timeout_s=timeout_s)
        out = bending_step(
            run.path, "condition-I", reference_params(case, test, spec / "bodies.npz"), case.seed, False, timeout_s
        )
        st = out["stages"]
        travel = np.concatenate([[0.0], st["roller_travel_m"]])
        load = np.concatenate([[0.0], st["load_n"]])
        values = [_interp(travel, load, p.where["roller_travel_m"]) for p in target.points]
        run.write_json("summary.json", {"roller_travel_m": travel.tolist(), "load_n": load.tolist()})
    return values


# (case, target, run_dir, timeout_s, workers) -> the simulated target values; ``workers`` serves only
# cai2013-csr (its rates side by side): yi2021's frequencies and dfos's Condition I run one at a time
STUDIES = {"cai2013-csr": _cai, "yi2021-dynmod": _yi, "dfos-4pb": _dfos}
# where each study's run keeps its specimen step (relative to the seed's run directory)
SPECIMEN_STEP = {"cai2013-csr": "seed-{seed}/specimen", "yi2021-dynmod": "specimen", "dfos-4pb": "specimen"}


def _specimen_case(study: str, case):
    """The case whose specimen the study builds (dfos-4pb: Condition I, the beam without sensor)."""
    if study == "dfos-4pb":
        from pavedem.workflows.dfos_4pb import condition_cases

        return condition_cases(case)[0]
    return case


def build_shared_specimens(study: str, case, seeds: list, root: Path, timeout_s: float = STEP_TIME_LIMIT_S) -> dict:
    """Build each seed's specimen once (``root/seed-<s>/specimen``) for every evaluation to copy.

    Only valid when no calibrated parameter is a specimen value; a copied step whose job
    differs from what the study asks is rebuilt by the study itself (``yade_step`` compares
    the job file), so a copy can never put a wrong specimen under a run.
    """
    from pavedem.workflows.specimen import specimen_inputs, specimen_step

    spec_case = _specimen_case(study, case)
    return {
        str(s): str(
            specimen_step(Path(root) / f"seed-{s}", specimen_inputs(spec_case, s), progress=False, timeout_s=timeout_s)
        )
        for s in seeds
    }


def _copy_specimen(study: str, shared: str | None, seed_dir: Path, seed: int) -> None:
    import shutil

    dest = seed_dir / SPECIMEN_STEP[study].format(seed=seed)
    if shared and not dest.exists():  # through a temporary name: a copy cut by a kill is made again
        part = dest.with_name(dest.name + ".part")
        shutil.rmtree(part, ignore_errors=True)
        shutil.copytree(shared, part)
        part.rename(dest)


def evaluate(doc: dict, run_dir) -> dict:
    """Run the study at one parameter set in ``run_dir`` (one sub-run per seed); the simulated target values.

    ``doc``: ``study``, ``case`` (the base case dict), ``paths`` (calibrated case paths),
    ``values`` (``{"p0": value, ...}`` in the order of ``paths``), ``target`` (its JSON form),
    ``seeds`` (repeats with new specimens; the values are their mean), ``timeout_s`` and
    optionally ``specimens`` (seed -> a finished specimen step to copy instead of building it) and
    ``workers`` (engine steps of one seed side by side, where the study has several: cai2013-csr's
    rates; not part of the run's input hash, it changes only the wall time).
    Each seed's run is a normal run directory ``run_dir/seed-<s>``.
    """
    from pavedem.config.case import Case
    from pavedem.config.validation import validate_model

    t0 = time.time()
    run_dir = Path(run_dir)
    values = {path: doc["values"][f"p{i}"] for i, path in enumerate(doc["paths"])}
    case = validate_model(Case, apply_params(doc["case"], values), str(run_dir / "case.json"))
    target = target_from_json(doc["target"])
    run = STUDIES[doc["study"]]
    per_seed = []
    for k in range(int(doc.get("seeds", 1))):
        seed = case.seed + k
        _copy_specimen(doc["study"], (doc.get("specimens") or {}).get(str(seed)), run_dir / f"seed-{seed}", seed)
        sim = run(
            case.model_copy(update={"seed": seed}),
            target,
            run_dir / f"seed-{seed}",
            float(doc.get("timeout_s", STEP_TIME_LIMIT_S)),
            int(doc.get("workers", 1)),
        )
        per_seed.append([float(v) if v is not None and math.isfinite(v) else None for v in sim])
    mean = []
    for i in range(len(target.points)):
        got = [s[i] for s in per_seed if s[i] is not None]
        mean.append(float(np.mean(got)) if got else None)
    return {"simulated": mean, "per_seed": per_seed, "values": values, "wall_s": round(time.time() - t0, 2)}
