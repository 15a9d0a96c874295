"""`pavedem calibrate pb`: virtual calibration tests (tension, compression, stiffness ratio) to calibration lines."""

from __future__ import annotations

from pathlib import Path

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
_NUMBERS = {"tension_emod": "tension_emod_gpa", "fixed_pb_emod": "fixed_pb_emod_gpa", "fixed_emod": "fixed_emod_gpa",
            "kratio": "kratio", "friction": "friction", "strain": "final_strain", "steps": "n_steps", "seed": "seed",
            "law_pass_interval": "law_pass_interval", "travel_times": "travel_times"}


def _maker(args):
    """The workflow with the options given (lists parsed; InputError on a malformed one)."""
    from pavedem.workflows.calibration_pb import PbCalibration

    kw = {field: getattr(args, opt) for opt, field in _NUMBERS.items() if getattr(args, opt) is not None}
    lists = {"pb_emod_gpa": _floats(args.pb_emod, "--pb-emod"), "emod_gpa": _floats(args.emod, "--emod"),
             "kratios": _floats(args.ratios, "--ratios"), "fit_window": _floats(args.fit_window, "--fit-window"),
             "cells": _ints(args.cells, "--cells")}
    kw.update({k: v for k, v in lists.items() if v is not None})
    if "fit_window" in kw and len(kw["fit_window"]) != 2:
        raise InputError("--fit-window", args.fit_window, "two fractions a,b of the final strain")
    if args.radius_mm is not None:
        kw["radius_m"] = args.radius_mm / 1000
    return PbCalibration(specimen=args.specimen, preset=args.preset, overrides=tuple(args.set),
                         progress=not args.no_progress, **kw)


def _pb(args) -> int:
    from pavedem.analysis.atomic import json_dumps
    from pavedem.engines import require_yade
    from pavedem.report.calibration import format_summary
    from pavedem.runs import new_run

    maker = _maker(args).validate()  # exit 2 before anything is written
    require_yade()  # exit 3 (missing or too old) before anything is written
    if args.out:
        out = Path(args.out)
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


def register(sub) -> None:
    p = sub.add_parser("calibrate", help="virtual calibration tests of contact parameters")
    psub = p.add_subparsers(dest="calibrate", metavar="TEST", required=True)
    b = psub.add_parser("pb", help="parallel bond: tension, compression and kn/ks sweeps to lines (Yi et al. 2021)")
    b.add_argument("--specimen", default="tiny",
                   help="'tiny' (FCC lattice prism, default) or a case name / CASE.toml whose specimen is built")
    b.add_argument("--preset", help="preset of the case (with --specimen CASE)")
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a case value, e.g. specimen.mould.height_m=0.04 (with --specimen CASE)")
    b.add_argument("--pb-emod", help="bond moduli of the tension sweep, GPa (default 1,5,10,20)")
    b.add_argument("--emod", help="linear moduli of the compression sweep, GPa (default 1,5,10,20)")
    b.add_argument("--ratios", help="kn/ks of the Poisson sweep (default 1,1.5,2,2.5)")
    b.add_argument("--tension-emod", type=float,
                   help="linear emod in the tension sweep, GPa (default 1e-4, i.e. 1e5 Pa)")
    b.add_argument("--fixed-pb-emod", type=float,
                   help="pb_emod of the compression and Poisson sweeps, GPa (default 2.5)")
    b.add_argument("--fixed-emod", type=float,
                   help="emod of the Poisson sweep, GPa (default 10)")
    b.add_argument("--kratio", type=float,
                   help="kn/ks (linear and bond) of the tension and compression sweeps (default 2.5)")
    b.add_argument("--friction", type=float, help="friction of the linear part (default 0.5)")
    b.add_argument("--strain", type=float, help="final strain (default 1e-4)")
    b.add_argument("--steps", type=int, help="least loading steps per test (default 2000)")
    b.add_argument("--travel-times", type=float,
                   help="least loading time in axial wave travel times over the height (default 20)")
    b.add_argument("--law-pass-interval", type=int, help="steps between contact-law passes (default 10)")
    b.add_argument("--fit-window", help="strain window of the modulus fit, fractions of the final strain (default 0.3,1)")
    b.add_argument("--cells", help="FCC cells nx,ny,nz of the tiny specimen (default 4,4,8: 544 balls)")
    b.add_argument("--radius-mm", type=float,
                   help="ball radius of the tiny specimen, mm (default 2.5)")
    b.add_argument("--seed", type=int, help="seed (default 1)")
    b.add_argument("--out", metavar="DIR", help="run directory (default runs/calibrate-pb/<timestamp-hash>)")
    b.add_argument("--root", default="runs", help="parent of the default run directories")
    b.add_argument("--json", action="store_true", help="print the summary as JSON")
    b.add_argument("--no-progress", action="store_true", help="no progress bars")
    b.set_defaults(func=_pb)
