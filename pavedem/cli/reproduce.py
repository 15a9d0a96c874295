"""`pavedem reproduce STUDY` and `pavedem run CASE.toml`: the studies' workflows from the command line."""

from __future__ import annotations

import sys
from pathlib import Path

from pavedem.cli.cases import add_case_arguments
from pavedem.config import PRESETS, load_case
from pavedem.engines import require_yade
from pavedem.errors import InputError
from pavedem.runs import new_run
from pavedem.workflows.steps import STEP_TIME_LIMIT_S
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register", "STUDIES"]

# study name -> (built-in case, run kind)
STUDIES = {
    "dfos-4pb": ("dfos-4pb", "dfos-4pb"),
    "dfos-orthogonal": ("dfos-4pb", "dfos-orthogonal"),
    "cai2013-csr": ("cai2013-csr", "cai2013-csr"),
    "yi2021-dynmod": ("yi2021-dynmod", "yi2021-dynmod"),
}


def _spans_m(text: str | None, case) -> tuple:
    if not text:
        return (float(case.test.get("loading_span_m", 0.1)),)
    try:
        spans = tuple(float(v) / 1000 for v in text.split(","))
    except ValueError:
        raise InputError("--roller-spacing", text, "loading-roller spacings in mm, e.g. 50,100,150") from None
    if any(s <= 0 for s in spans):
        raise InputError("--roller-spacing", text, "positive spacings in mm")
    return spans


def _rates(text: str | None):
    if not text:
        return None
    try:
        rates = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError("--rates", text, "strain rates in 1/s, e.g. 0.005,0.0005,0.00005") from None
    if any(not r > 0 for r in rates):
        raise InputError("--rates", text, "positive strain rates in 1/s")
    return rates


def _timeout_s(args) -> float:
    """``--timeout-h`` in seconds: the time limit of each engine step (one YADE job)."""
    if not args.timeout_h > 0:
        raise InputError("--timeout-h", args.timeout_h, "a positive time limit per engine step in hours")
    return args.timeout_h * 3600.0


def _workers(args, default: int) -> int:
    """``--workers``, or the study's own default when not given."""
    return default if args.workers is None else args.workers


def _make_run(maker, kind: str, case, args, inputs: dict):
    """Open the run directory, make the study in it, print the summary as JSON if asked."""
    require_yade()  # exit 3 (missing or too old) before anything is written
    run = new_run(kind, case.name, inputs, case.seed, root=args.root, run_id=args.out_id, exist_ok=args.resume_ok)
    run.update(execution={"timeout_s": maker.timeout_s, "workers": getattr(maker, "workers", None)})
    # under --json stdout carries the JSON document alone; messages go to stderr
    print(f"run directory: {run.path}", file=sys.stderr if args.json else sys.stdout)
    summary = maker.make(run)
    if args.json:
        print(json_dumps(dict(summary, run_dir=str(run.path))))
    return summary, run


def _make_cai(kind: str, case, args) -> int:
    from pavedem.workflows import get_maker

    maker = get_maker(kind)(case=case, seeds=args.seeds, rates_1_s=_rates(args.rates), strength=args.strength,
                            final_strain=args.final_strain, progress=not args.no_progress,
                            timeout_s=_timeout_s(args), workers=_workers(args, 1))
    test = maker.validate()  # exit 2 before anything is written
    inputs = {"kind": kind, "case": case.model_dump(mode="json"), "seeds": args.seeds,
              "rates_1_s": list(test.rates_1_s), "strength": args.strength, "final_strain": test.final_strain}
    summary, run = _make_run(maker, kind, case, args, inputs)
    if not args.json:
        for strength, s in summary["by_strength"].items():
            peaks = ", ".join(f"{p['rate_1_s']:g} 1/s: {p['peak_stress_pa'] / 1e6:.2f} MPa" for p in s["per_rate"])
            print(f"{strength}: peak stress {peaks}; fitted exponent {s['fit']['exponent']}")
        print(f"{summary['particles']} particles; wall time {summary['wall_time_s']} s (YADE jobs "
              f"{summary['engine_wall_time_s']} s)")
        print(f"report: {run.path / 'report.md'}")
    return 0


def _list(text: str | None, field: str, convert, expected: str):
    if not text:
        return None
    try:
        return tuple(convert(v.strip()) for v in text.split(","))
    except ValueError:
        raise InputError(field, text, expected) from None


def _make_yi(kind: str, case, args) -> int:
    from pavedem.workflows import get_maker

    freqs = _list(args.frequencies, "--frequencies", float, "frequencies in Hz, e.g. 25,10,5,1")
    maker = get_maker(kind)(case=case, ageing=_list(args.ageing, "--ageing", str, "e.g. none,2d,5d,8d"),
                            frequencies_hz=freqs, progress=not args.no_progress, timeout_s=_timeout_s(args))
    test = maker.validate()  # exit 2 before anything is written
    if args.burgers:  # the values go into inputs.json: a resumed run does not read the file again
        from pavedem.workflows.yi2021 import read_burgers_file

        maker.burgers_macro = read_burgers_file(args.burgers, test.ageing)
        maker.burgers_label = Path(args.burgers).name
        maker.validate()
    inputs = {"kind": kind, "case": case.model_dump(mode="json"), "ageing": list(test.ageing),
              "frequencies_hz": list(test.frequencies_hz), "burgers_macro": maker.burgers_macro,
              "burgers_label": maker.burgers_label}
    summary, run = _make_run(maker, kind, case, args, inputs)
    if not args.json:
        for p in summary["points"]:
            lab = f", lab {p['lab_dynamic_modulus_pa'] / 1e6:.0f} MPa ({p['error_vs_lab_pct']:+.1f} %)" \
                if p["lab_dynamic_modulus_pa"] else ""
            print(f"{p['ageing']} {p['frequency_hz']:g} Hz: |E*| {p['dynamic_modulus_pa'] / 1e6:.0f} MPa, "
                  f"phase {p['phase_angle_deg']:.2f} deg{lab}")
        print(f"{summary['n_spheres']} spheres; wall time {summary['wall_time_s']} s")
        print(f"report: {run.path / 'report.md'}")
    return 0


def _make_orthogonal(kind: str, case, args) -> int:
    from pavedem.workflows import get_maker

    runs = _list(args.runs, "--runs", str, "design run names, e.g. run01,run16")
    maker = get_maker(kind)(case=case, seeds=args.seeds, runs=runs, workers=_workers(args, 2),
                            scheduler=args.scheduler, local_cluster=args.local_cluster, progress=not args.no_progress,
                            timeout_s=_timeout_s(args))
    _, design = maker.validate()  # exit 2 before anything is written
    inputs = {"kind": kind, "case": case.model_dump(mode="json"), "seeds": args.seeds,
              "runs": list(runs) if runs else None, "workers": _workers(args, 2), "scheduler": args.scheduler,
              "local_cluster": args.local_cluster}
    summary, run = _make_run(maker, kind, case, args, inputs)
    if not args.json:
        for row in summary["coefficients"]:
            print(f"{row['run']}: {row['modulus_pa'] / 1e6:g} MPa, {row['width_m'] * 1e3:g} x {row['height_m'] * 1e3:g} mm: "
                  f"k = {row['coefficient']:.4f} (paper {row['paper_coefficient']:.4f})")
        if summary["ranking"]:
            print(f"ranking by range: {' > '.join(summary['ranking'])} (paper: {' > '.join(summary['paper_ranking'])})")
        else:
            print(f"no ANOVA: {summary['analysis_note']}")
        print(f"{summary['finished']} of {summary['batch_runs']} runs finished, {summary['failed']} failed; "
              f"wall time {summary['wall_time_s']} s")
        print(f"report: {run.path / 'report.md'}")
    return 0 if not summary["failed"] else 1


def _make(kind: str, case, args) -> int:
    from pavedem.workflows import get_maker

    if args.burgers and kind != "yi2021-dynmod":
        raise InputError("--burgers", args.burgers, "a Burgers file for yi2021-dynmod only")
    if args.workers is not None and kind not in ("dfos-orthogonal", "cai2013-csr"):
        raise InputError("--workers", args.workers, "worker processes for dfos-orthogonal or cai2013-csr only")

    if kind == "dfos-orthogonal":
        return _make_orthogonal(kind, case, args)
    if kind == "cai2013-csr":
        return _make_cai(kind, case, args)
    if kind == "yi2021-dynmod":
        return _make_yi(kind, case, args)
    maker = get_maker(kind)(case=case, seeds=args.seeds, loading_spans_m=_spans_m(args.roller_spacing, case),
                            progress=not args.no_progress, timeout_s=_timeout_s(args))
    maker.validate()  # exit 2 before anything is written
    inputs = {"kind": kind, "case": case.model_dump(mode="json"), "seeds": args.seeds,
              "loading_spans_m": list(maker.loading_spans_m)}
    summary, run = _make_run(maker, kind, case, args, inputs)
    if not args.json:
        cc = summary["correction_coefficient"]
        print(f"correction coefficient (through origin) {cc['through_origin']}, with intercept "
              f"{cc['with_intercept']}, R2 {cc['r2']}; wall time {summary['wall_time_s']} s")
        print(f"report: {run.path / 'report.md'}")
    return 0


def _reproduce(args) -> int:
    case_name, kind = STUDIES[args.study]
    case = load_case(case_name, preset=args.preset, overrides=args.set)
    if args.seeds < 1:
        raise InputError("--seeds", args.seeds, "an integer >= 1")
    return _make(kind, case, args)


def _run(args) -> int:
    case = load_case(args.case, preset=args.preset, overrides=args.set)
    kind = {"four_point_bending": "dfos-4pb", "uniaxial_csr": "cai2013-csr",
            "dynamic_modulus": "yi2021-dynmod"}.get(case.test.get("kind", ""))
    if kind is None:
        raise InputError("test.kind", case.test.get("kind"),
                         "a workflow: four_point_bending, uniaxial_csr, dynamic_modulus")
    if args.seeds < 1:
        raise InputError("--seeds", args.seeds, "an integer >= 1")
    return _make(kind, case, args)


def _common(p) -> None:
    p.add_argument("--seeds", type=int, default=1, help="repeats with new specimens (default 1)")
    p.add_argument("--roller-spacing", default=None, metavar="MM[,MM...]",
                   help="loading-roller spacings in mm (default the case's, 100; the study also ran 50 and 150); "
                        "the pure-bending zone follows each spacing unless the case sets test.zone_half_length_m")
    p.add_argument("--rates", default=None, metavar="R[,R...]",
                   help="cai2013-csr: lab strain rates in 1/s (default the case's 0.005,0.0005,0.00005)")
    p.add_argument("--strength", choices=("normal", "weibull", "both"), default=None,
                   help="cai2013-csr: bond strength distribution (default the case's, normal)")
    p.add_argument("--final-strain", type=float, default=None,
                   help="cai2013-csr: axial strain at the end of the test (default the case's 0.05)")
    p.add_argument("--ageing", default=None, metavar="A[,A...]",
                   help="yi2021-dynmod: ageing states among none,2d,5d,8d (default the case's, none)")
    p.add_argument("--frequencies", default=None, metavar="HZ[,HZ...]",
                   help="yi2021-dynmod: loading frequencies in Hz (default the case's 25,10,5,1)")
    p.add_argument("--burgers", default=None, metavar="FILE",
                   help="yi2021-dynmod: the mastic's Burgers set from a CSV (ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s; "
                        "e.g. from `pavedem mesoparams fit-burgers`), through Eqs. 1-8 (default the paper's Table 3)")
    p.add_argument("--runs", default=None, metavar="RUN[,RUN...]",
                   help="dfos-orthogonal: a subset of the L16 runs, e.g. run01,run16 (the ANOVA needs all 16)")
    p.add_argument("--workers", type=int, default=None,
                   help="dfos-orthogonal: local worker processes (default 2); cai2013-csr: rate tests run side by side "
                        "(default 1)")
    p.add_argument("--local-cluster", type=int, default=None, metavar="N",
                   help="dfos-orthogonal: run the sweep on a Dask LocalCluster of N workers")
    p.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                   help="dfos-orthogonal: run the sweep on an existing Dask cluster")
    p.add_argument("--timeout-h", type=float, default=STEP_TIME_LIMIT_S / 3600,
                   help="time limit of each engine step in hours (default 6; the paper presets take up to ~1 h a step)")
    p.add_argument("--root", default="runs", help="parent of the run directories (default runs/)")
    p.add_argument("--out-id", default=None, help="run directory name under ROOT/CASE (default timestamp-hash)")
    p.add_argument("--resume-ok", action="store_true", help="reuse an existing run directory (finished steps skipped)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="reproduce a reference study with its built-in case")
    p.add_argument("study", choices=sorted(STUDIES))
    p.add_argument("--preset", choices=PRESETS, default=None, help="resolution preset (default quick)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one case value")
    _common(p)
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("run", help="run a case file (a user's edited variant of a study)")
    add_case_arguments(p)
    _common(p)
    p.set_defaults(func=_run)
