"""`pavedem compare SCENE|all`: run a scene in YADE and in LIGGGHTS and compare them."""

from __future__ import annotations

from pavedem.cli.options import add_threads_argument
from pavedem.cli.paths import check_output_path
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register"]


def _run(args) -> int:
    from pavedem.verification import Check, format_table
    from pavedem.workflows.compare import run_comparisons

    check_output_path(args.out, "--out", "dir")
    doc = run_comparisons(
        args.scene,
        args.out,
        size=args.size,
        seed=args.seed,
        liggghts_procs=args.procs,
        progress=not (args.json or args.no_progress),
        timeout_s=args.timeout,
        bodies=args.bodies,
    )
    if args.json:
        print(json_dumps(doc, indent=2))
    else:
        for r in doc["scenes"]:
            y, lg = r["timings"]["yade"], r["timings"]["liggghts"]
            print(
                f"\n{r['scene']}: {r['n_particles']} particles, {r['n_steps']} steps; stepping "
                f"YADE {y['stepping_time_s']:.3g} s, LIGGGHTS {lg['stepping_time_s']:.3g} s "
                f"({1e6 * y['per_particle_step_s']:.3g} vs {1e6 * lg['per_particle_step_s']:.3g} µs per particle-step)"
            )
            print(format_table([Check(**c) for c in r["checks"]]))
        print(f"\nreport: {doc['report']}")
    return 0 if doc["passed"] else 1


def register(sub) -> None:
    from pavedem.workflows.compare_scenes import SCENES, SIZES

    p = sub.add_parser(
        "compare",
        help="cross-check YADE against LIGGGHTS on scenes both can model",
        description="Run each scene in YADE and in LIGGGHTS with the same linear contacts, "
        "compare the metrics within stated tolerances, write a Markdown report "
        f"with overlay plots. Scenes: {', '.join(SCENES)}. Scenes that need bonds "
        "or Burgers contacts are refused: LIGGGHTS lacks that physics.",
    )
    p.add_argument(
        "scene", nargs="+", metavar="SCENE|all", help=f"one or more of {', '.join(SCENES)} (each once), or all"
    )
    p.add_argument("--out", default="runs/compare", help="output directory (default runs/compare)")
    p.add_argument(
        "--size",
        default="small",
        choices=SIZES,
        help="test: seconds per scene; small (default, 2,000 particles): about 2.5 min for all; "
        "large (8,000 particles): about 10-20 min for all",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seed of the settling radii and jitter, a non-negative integer (default 0)"
    )
    p.add_argument(
        "--procs",
        type=int,
        default=None,
        help="run LIGGGHTS with mpirun -np N, N from 1 to 4 per CPU of this machine (default: no mpirun)",
    )
    p.add_argument(
        "--timeout", type=float, default=1800.0, help="time limit of each engine run, s (positive; default 1800)"
    )
    p.add_argument(
        "--bodies",
        default=None,
        metavar="BODIES_NPZ",
        help="compress only (refused with other scenes): the bodies.npz of a `pavedem specimen` run, "
        "compressed in its mould",
    )
    p.add_argument("--json", action="store_true", help="print the JSON document instead of tables")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_threads_argument(p)
    p.set_defaults(func=_run)
