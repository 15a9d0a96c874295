"""`pavedem calibrate pb` (virtual calibration tests to lines) and `calibrate fit` (contact parameters fitted to a lab target)."""

from __future__ import annotations

import math
import sys
from pathlib import Path

from pavedem.cli.options import add_threads_argument, local_workers
from pavedem.cli.paths import check_output_path
from pavedem.errors import InputError

__all__ = ["register"]


def _floats(text: str | None, field: str):
    if text is None:
        return None
    try:
        return tuple(float(v) for v in text.split(",") if v.strip())
    except ValueError:
        raise InputError(field, text, "comma-separated numbers, e.g. 1,5,10,20") from None


def _ints(text: str | None, field: str):
    if text is None:
        return None
    try:
        return tuple(int(v) for v in text.split(","))
    except ValueError:
        raise InputError(field, text, "three integers nx,ny,nz, e.g. 4,4,8") from None


# option -> PbCalibration field, for the options given as plain numbers (None: the workflow's default)
_NUMBERS = {
    "tension_emod": "tension_emod_gpa",
    "fixed_pb_emod": "fixed_pb_emod_gpa",
    "fixed_emod": "fixed_emod_gpa",
    "kratio": "kratio",
    "friction": "friction",
    "strain": "final_strain",
    "steps": "n_steps",
    "seed": "seed",
    "law_pass_interval": "law_pass_interval",
    "travel_times": "travel_times",
}


def _maker(args):
    """The workflow with the options given (lists parsed; InputError on a malformed one)."""
    from pavedem.workflows.calibration_pb import PbCalibration

    kw = {field: getattr(args, opt) for opt, field in _NUMBERS.items() if getattr(args, opt) is not None}
    lists = {
        "pb_emod_gpa": _floats(args.pb_emod, "--pb-emod"),
        "emod_gpa": _floats(args.emod, "--emod"),
        "kratios": _floats(args.ratios, "--ratios"),
        "fit_window": _floats(args.fit_window, "--fit-window"),
        "cells": _ints(args.cells, "--cells"),
    }
    kw.update({k: v for k, v in lists.items() if v is not None})
    if "fit_window" in kw and len(kw["fit_window"]) != 2:
        raise InputError("--fit-window", args.fit_window, "two fractions a,b of the final strain")
    if args.radius_mm is not None:
        if not (math.isfinite(args.radius_mm) and args.radius_mm > 0):  # named as typed, in mm
            raise InputError("--radius-mm", args.radius_mm, "a ball radius > 0 in mm")
        kw["radius_m"] = args.radius_mm / 1000
    if args.specimen != "tiny":  # options of the tiny specimen only: silently unused before
        given = [
            flag for flag, value in (("--cells", args.cells), ("--radius-mm", args.radius_mm)) if value is not None
        ]
        if given:
            raise InputError(given[0], getattr(args, given[0][2:].replace("-", "_")), "--specimen tiny (the FCC prism)")
    return PbCalibration(
        specimen=args.specimen, preset=args.preset, overrides=tuple(args.set), progress=not args.no_progress, **kw
    )


def _pb(args) -> int:
    from pavedem.analysis.atomic import json_dumps
    from pavedem.engines import require_yade
    from pavedem.report.calibration import format_summary
    from pavedem.runs import new_run

    maker = _maker(args).validate()  # exit 2 before anything is written
    check_output_path(args.out, "--out", "dir")
    check_output_path(args.root, "--root", "dir")
    if maker.case is not None:  # --specimen CASE: its [run] threads unless --threads was given
        from pavedem.cli.options import apply_case_threads

        apply_case_threads(args, maker.case)
    require_yade()  # exit 3 (missing or too old) before anything is written
    if args.out:
        out = Path(args.out).resolve()  # "--out ." names its directory, not ""
        if out.exists() and (not out.is_dir() or any(out.iterdir())):
            raise InputError("--out", str(out), "a directory that does not exist yet (or is empty)")
        run = new_run(maker.name, "", maker.inputs(), maker.seed, root=out.parent, run_id=out.name, exist_ok=True)
    else:
        run = new_run(maker.name, maker.name, maker.inputs(), maker.seed, root=args.root)
    if not args.json:
        print(f"run directory: {run.path}")
    summary = maker.make(run)
    print(json_dumps(dict(summary, run_dir=str(run.path))) if args.json else format_summary(summary, run.path))
    return 0


def _fit(args) -> int:
    from pavedem.analysis.atomic import json_dumps
    from pavedem.calibration.space import parse_params
    from pavedem.calibration.targets import read_target
    from pavedem.config import load_case
    from pavedem.engines import require_yade
    from pavedem.runs import new_run
    from pavedem.runs.rundir import input_hash
    from pavedem.workflows.calibrate_fit import CALIBRATED_STUDIES, CalibrationFit

    case = load_case(args.case, preset=args.preset, overrides=args.set)
    from pavedem.cli.options import apply_case_threads

    apply_case_threads(args, case)  # the case file's [run] threads unless --threads was given
    kind = (case.test or {}).get("kind")
    if kind not in CALIBRATED_STUDIES:
        raise InputError("test.kind", kind, f"a study the calibration runs: {', '.join(CALIBRATED_STUDIES)}")
    study = CALIBRATED_STUDIES[kind]
    fit = CalibrationFit(
        case=case,
        study=study,
        target=read_target(args.target, study),
        params=parse_params(args.params, case.model_dump(mode="json")),
        objective=args.objective,
        budget=args.budget,
        seeds=args.seeds,
        workers=local_workers(args, 2),  # refused beside --scheduler / --local-cluster
        scheduler=args.scheduler,
        local_cluster=args.local_cluster,
        screen=args.screen,
        explore=args.explore,
        stop_within=None if args.stop_within is None else args.stop_within / 100,
        fd_step=args.fd_step,
        sampler_seed=args.sampler_seed,
        progress=not (args.json or args.no_progress),
    )
    fit.validate()  # exit 2 before anything is written
    check_output_path(args.out, "--out", "dir")
    check_output_path(args.root, "--root", "dir")
    inputs = fit.inputs()
    digest = input_hash(inputs)
    out = (
        Path(args.out).resolve()
        if args.out
        else Path(args.root) / "calibrate-fit" / f"{case.name}-{study}-{digest[:10]}"
    )
    if (out / "manifest.json").is_file():
        from pavedem.runs import RunDir

        old = RunDir(out).manifest().get("input_hash")  # exit 2 when unreadable
        if old != digest:
            raise InputError(
                "--out",
                str(out),
                "a new directory, or a calibration of the same case, target, "
                f"parameters, objective and seeds (this one has other inputs: hash {str(old)[:10]})",
            )
    elif out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputError("--out", str(out), "a directory that does not exist yet, is empty, or holds this calibration")
    require_yade()  # exit 3 before anything is written (after the inputs, which need no engine)
    run = new_run(fit.name, "", inputs, case.seed, root=out.parent, run_id=out.name, exist_ok=True)
    print(f"calibration directory: {run.path}", file=sys.stderr if args.json else sys.stdout)
    summary = fit.make(run)
    if args.json:
        print(json_dumps(dict(summary, run_dir=str(run.path))))
    elif summary.get("best"):
        b = summary["best"]
        print(
            f"best of {summary['evaluations']} evaluations ({summary['new_evaluations']} new): "
            + ", ".join(f"{k} = {v:.6g}" for k, v in b["values"].items())
            + f"; objective {100 * b['objective']:.2f} %, largest error {100 * b['max_abs_error']:.2f} %"
        )
        print(f"stopped: {summary['polish']['stopped']} ({summary['polish']['message']})")
        print(f"report: {run.path / 'report.md'}; case file: {run.path / 'best_case.toml'}")
    elif args.screen:
        print("ranking (Morris mu*): " + " > ".join(r["parameter"] for r in summary["ranking"]))
        print(f"report: {run.path / 'report.md'}")
    else:
        print(f"no evaluation finished; see {run.path / 'calibration.log'}")
        return 1
    return 0


def _d(name: str) -> str:
    """The default of ``PbCalibration.name`` as the help text shows it (one copy: the dataclass)."""
    from dataclasses import fields

    from pavedem.workflows.calibration_pb import PbCalibration

    value = {f.name: f.default for f in fields(PbCalibration)}[name]
    return ",".join(f"{v:g}" for v in value) if isinstance(value, tuple) else f"{value:g}"


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="virtual calibration tests of contact parameters")
    psub = p.add_subparsers(dest="calibrate", metavar="TEST", required=True)
    b = psub.add_parser("pb", help="parallel bond: tension, compression and kn/ks sweeps to lines (Yi et al. 2021)")
    b.add_argument(
        "--specimen",
        default="tiny",
        help="'tiny' (FCC lattice prism, default) or a case name / CASE.toml whose specimen is built",
    )
    b.add_argument("--preset", help="preset of the case (with --specimen CASE)")
    b.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a case value, e.g. specimen.mould.height_m=0.04 (with --specimen CASE)",
    )
    b.add_argument("--pb-emod", help=f"bond moduli of the tension sweep, GPa (default {_d('pb_emod_gpa')})")
    b.add_argument("--emod", help=f"linear moduli of the compression sweep, GPa (default {_d('emod_gpa')})")
    b.add_argument("--ratios", help=f"kn/ks of the Poisson sweep (default {_d('kratios')})")
    b.add_argument(
        "--tension-emod", type=float, help=f"linear emod in the tension sweep, GPa (default {_d('tension_emod_gpa')})"
    )
    b.add_argument(
        "--fixed-pb-emod",
        type=float,
        help=f"pb_emod of the compression and Poisson sweeps, GPa (default {_d('fixed_pb_emod_gpa')})",
    )
    b.add_argument("--fixed-emod", type=float, help=f"emod of the Poisson sweep, GPa (default {_d('fixed_emod_gpa')})")
    b.add_argument(
        "--kratio",
        type=float,
        help=f"kn/ks (linear and bond) of the tension and compression sweeps (default {_d('kratio')})",
    )
    b.add_argument("--friction", type=float, help=f"friction of the linear part (default {_d('friction')})")
    b.add_argument("--strain", type=float, help=f"final strain (default {_d('final_strain')})")
    b.add_argument("--steps", type=int, help=f"least loading steps per test (default {_d('n_steps')})")
    b.add_argument(
        "--travel-times",
        type=float,
        help=f"least loading time in axial wave travel times over the height (default {_d('travel_times')})",
    )
    b.add_argument(
        "--law-pass-interval", type=int, help=f"steps between contact-law passes (default {_d('law_pass_interval')})"
    )
    b.add_argument(
        "--fit-window",
        help=f"strain window of the modulus fit, fractions of the final strain (default {_d('fit_window')})",
    )
    b.add_argument("--cells", help=f"FCC cells nx,ny,nz of the tiny specimen (default {_d('cells')})")
    b.add_argument(
        "--radius-mm",
        type=float,
        help=f"ball radius of the tiny specimen, mm (default {1e3 * float(_d('radius_m')):g})",
    )
    b.add_argument("--seed", type=int, help=f"seed (default {_d('seed')})")
    b.add_argument("--out", metavar="DIR", help="run directory (default runs/calibrate-pb/<timestamp-hash>)")
    b.add_argument("--root", default="runs", help="parent of the default run directories")
    b.add_argument("--json", action="store_true", help="print the summary as JSON")
    b.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_threads_argument(b)
    b.set_defaults(func=_pb)

    f = psub.add_parser(
        "fit", help="fit case parameters so that the study's DEM reproduces a lab target (optuna + SciPy)"
    )
    f.add_argument("case", metavar="CASE", help="built-in case or CASE.toml (its [test] kind names the study)")
    f.add_argument("--preset", help="resolution preset (default quick)")
    f.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one case value")
    f.add_argument(
        "--target",
        required=True,
        metavar="FILE.csv",
        help="lab target: cai2013-csr rate_1_s,peak_stress_pa (or rate_1_s,axial_strain,axial_stress_pa); "
        "yi2021-dynmod frequency_hz,dynamic_modulus_pa[,phase_angle_deg][,ageing]; dfos-4pb "
        "roller_travel_m,load_n; optional weight column (docs/calibration.md)",
    )
    f.add_argument(
        "--params",
        required=True,
        metavar="PATH=LO:HI[:log],...",
        help="case paths and bounds, e.g. contacts.pairs.mortar-mortar.burgers.km_n_m=1e9:5e10:log "
        "(array entries by kind or index)",
    )
    f.add_argument(
        "--objective",
        choices=("relative", "log"),
        default="relative",
        help="error per point: (sim - lab) / lab (default) or ln(sim / lab); the objective is their weighted RMS",
    )
    f.add_argument("--budget", type=int, default=24, help="most evaluations, stored ones included (default 24)")
    f.add_argument(
        "--explore",
        type=int,
        default=None,
        help="TPE trials before the least-squares polish (default max(parameters + 2, budget / 4))",
    )
    f.add_argument(
        "--stop-within",
        type=float,
        metavar="PCT",
        help="stop at the first evaluation within PCT %% of the lab at every target point (the case's own "
        "values are evaluated first when inside the box); default: spend the budget",
    )
    f.add_argument(
        "--fd-step",
        type=float,
        metavar="X",
        help="the polish's finite-difference step, a fraction of each parameter's range (default 0.1 for "
        "cai2013-csr, whose peaks move by about 3 %% with a hair's change of an input, 0.03 otherwise)",
    )
    f.add_argument("--seeds", type=int, default=1, help="specimens per evaluation, results averaged (default 1)")
    f.add_argument(
        "--screen",
        action="store_true",
        help="rank the parameters by Morris elementary effects (SALib) instead of fitting",
    )
    f.add_argument("--workers", type=int, default=None, help="evaluations side by side in local processes (default 2)")
    f.add_argument("--local-cluster", type=int, default=None, metavar="N", help="a Dask LocalCluster of N workers")
    f.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="an existing Dask scheduler")
    f.add_argument(
        "--sampler-seed", type=int, default=0, help="seed of the TPE sampler and the Morris design (default 0)"
    )
    f.add_argument(
        "--out",
        metavar="DIR",
        help="calibration directory (default ROOT/calibrate-fit/CASE-STUDY-HASH; "
        "rerunning the same command continues in it)",
    )
    f.add_argument("--root", default="runs", help="parent of the default calibration directories")
    f.add_argument("--json", action="store_true", help="print the summary as JSON")
    f.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_threads_argument(f)
    f.set_defaults(func=_fit)
