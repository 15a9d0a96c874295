"""`pavedem specimen CASE` (build and save a virtual specimen) and `pavedem gradation CASE` (its classes)."""

from __future__ import annotations

from pathlib import Path

from pavedem.cli.options import add_threads_argument, apply_case_threads
from pavedem.cli.paths import check_output_path
from pavedem.cli.study_options import check_seed
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register", "gradation_table", "summary_text"]


def _case(args):
    from pavedem.config import load_case

    return load_case(args.case, preset=args.preset, overrides=args.set)


def gradation_table(case) -> dict:
    """Per class: sieve bounds (mm), radius (mm), volume fractions and count by Cai's Eq. 1."""
    from pavedem.specimen.plan import plan_classes

    plan = plan_classes(case.specimen.model_dump())
    rows = [
        {
            "upper_mm": 1e3 * c["upper_m"],
            "lower_mm": 1e3 * c["lower_m"],
            "radius_mm": 1e3 * c["radius_m"],
            "volume_fraction_of_aggregate": c["fraction_of_aggregate"],
            "volume_fraction_of_specimen": c["volume_fraction_of_specimen"],
            "count": c["count"],
        }
        for c in plan["classes"]
    ]
    return {
        "case": case.name,
        "preset": case.preset,
        "specimen_volume_m3": plan["specimen_volume_m3"],
        "mix_volume_fractions": plan["mix"],
        "phase_fractions": plan["phases"],
        "fines_fraction_of_aggregate": plan["fines_fraction_of_aggregate"],
        "total_count": plan["total_count"],
        "classes": rows,
    }


def _gradation(args) -> int:
    table = gradation_table(_case(args))
    if args.json:
        print(json_dumps(table, indent=2))
        return 0
    ph = table["phase_fractions"]
    print(
        f"{table['case']} (preset {table['preset']}): specimen volume {table['specimen_volume_m3']:.6g} m^3; "
        f"particles {100 * ph['particles']:.2f} %, matrix {100 * ph['matrix']:.2f} %, "
        f"air {100 * ph['air_voids']:.2f} % by volume"
    )
    print(f"{'sieve bounds (mm)':>20} {'radius (mm)':>12} {'% of aggregate':>15} {'% of specimen':>14} {'count':>8}")
    for r in table["classes"]:
        bounds = f"{r['lower_mm']:g} - {r['upper_mm']:g}"
        print(
            f"{bounds:>20} {r['radius_mm']:>12.4g} {100 * r['volume_fraction_of_aggregate']:>15.3f} "
            f"{100 * r['volume_fraction_of_specimen']:>14.3f} {r['count']:>8d}"
        )
    print(f"{'total':>20} {'':>12} {'':>15} {100 * ph['particles']:>14.3f} {table['total_count']:>8d}")
    return 0


def summary_text(s: dict) -> str:
    """A few lines that say what was built."""
    g = s["gradation"]
    lines = [
        f"{s['case']} (preset {s['preset']}, seed {s['seed']}): {s['particle_count']} particles, "
        f"{s['aggregate_count']} aggregates ({s['method']}, {s['aggregate_mode']}) in {s['wall_time_s']:.1f} s",
        f"  porosity {s['porosity']:.4f}, mean coordination {s['mean_coordination']:.3f}, "
        f"particle volume fraction {s['particle_volume_fraction_achieved']:.4f} "
        f"(target {s['particle_volume_fraction_target']:.4f})",
        f"  gradation: max deviation {g['max_deviation_percent']:.2f} % passing "
        f"(tolerance {g['tolerance_percent']:g} %): {'ok' if g['passed'] else 'OFF'}",
    ]
    st = s.get("stats", {})
    if "air_void_fraction_achieved" in st:
        lines.append(
            f"  air voids {100 * st['air_void_fraction_achieved']:.2f} % "
            f"(target {100 * st['air_void_fraction_target']:.2f} %)"
        )
    lines.append(f"  {'class (mm)':>14} {'count Eq.1':>10} {'built':>7} {'volume achieved/target':>23}")
    for c in s["classes"]:
        ratio = c["achieved_volume_m3"] / c["target_volume_m3"] if c["target_volume_m3"] else float("nan")
        lines.append(
            f"  {c['lower_mm']:>6g} - {c['upper_mm']:<5g} {c['count_eq1']:>10d} {c['count_built']:>7d} {ratio:>23.3f}"
        )
    return "\n".join(lines)


def _specimen(args) -> int:
    from pavedem.engines import require_yade
    from pavedem.runs import new_run
    from pavedem.workflows.specimen import make_specimen, specimen_inputs

    case = _case(args)
    apply_case_threads(args, case)
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    check_output_path(args.out, "--out", "dir")
    check_output_path(args.root, "--root", "dir")
    inputs = specimen_inputs(case, seed=args.seed)
    require_yade()  # exit 3 (missing or too old) before anything is written
    if args.out:
        out = Path(args.out).resolve()  # "--out ." names its directory, not ""
        run = new_run("specimen", "", inputs, inputs["seed"], root=out.parent, run_id=out.name)
        run.update(case=case.name)
    else:
        run = new_run("specimen", case.name, inputs, inputs["seed"], root=args.root)
    summary = make_specimen(run, inputs, progress=not args.no_progress)
    if args.json:
        print(json_dumps(summary, indent=2))
    else:
        print(summary_text(summary))
        print(f"  run directory: {run.path}")
    return 0


def _common(p) -> None:
    p.add_argument("case", metavar="CASE", help="built-in case name or a case TOML file")
    p.add_argument("--preset", choices=["quick", "medium", "paper"], help="resolution preset (default quick)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a case value, e.g. specimen.matrix.ball_radius_m=0.002",
    )
    p.add_argument("--json", action="store_true", help="print JSON")


def register(sub) -> None:
    p = sub.add_parser("specimen", help="build a case's virtual specimen in YADE and save it")
    _common(p)
    p.add_argument("--out", metavar="DIR", help="run directory (default runs/<case>/<timestamp-hash>)")
    p.add_argument("--root", default="runs", help="parent of the default run directories")
    p.add_argument("--seed", type=int, help="seed (default the case's)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_threads_argument(p)
    p.set_defaults(func=_specimen)
    g = sub.add_parser("gradation", help="print a case's particle classes: sieves, radius, fractions, Eq. 1 counts")
    _common(g)
    g.set_defaults(func=_gradation)
