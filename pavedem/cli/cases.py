"""`pavedem cases`, `pavedem init NAME`, `pavedem validate CASE`: the case files."""

from __future__ import annotations

from pathlib import Path

from pavedem.cli.paths import check_output_path
from pavedem.config import PRESETS, builtin_cases, case_description, load_case, to_toml
from pavedem.errors import InputError
from pavedem.yade_scripts.runtime.files import atomic_write_text, json_dumps

__all__ = ["register"]


def _cases(args) -> int:
    names = builtin_cases()
    if args.json:
        print(
            json_dumps(
                [{"name": n, "description": case_description(n), "presets": list(PRESETS)} for n in names], indent=2
            )
        )
        return 0
    for n in names:
        print(f"{n:<16} {case_description(n)}")
    print(f"\npresets: {', '.join(PRESETS)} (default quick); write one out with `pavedem init NAME`")
    return 0


def _init(args) -> int:
    if args.name not in builtin_cases():
        raise InputError("NAME", args.name, f"one of the built-in cases: {', '.join(builtin_cases())}")
    case = load_case(args.name, preset=args.preset)
    out = Path(args.out or f"{args.name}.toml")
    check_output_path(args.out, "--out", "file")
    if out.exists() and not args.force:
        raise InputError("--out", str(out), "a file that does not exist yet (or pass --force)")
    header = (
        f"pavedem case file: built-in case {args.name}, preset {case.preset}.\n"
        "SI units throughout. Edit, then: pavedem validate FILE; pavedem run FILE"
    )
    atomic_write_text(out, to_toml(case.model_dump(mode="json", exclude_none=True), header))
    print(f"wrote {out}")
    return 0


def _validate(args) -> int:
    from pavedem.workflows.registry import check_test_section

    case = load_case(args.case, preset=args.preset, overrides=args.set)
    check_test_section(case)  # the [test] section against the rest of the case too
    if args.json:
        print(json_dumps(case.model_dump(mode="json", exclude_none=True)))
    else:
        print(f"{args.case}: valid (case {case.name}, preset {case.preset or '-'}, seed {case.seed})")
    return 0


def add_case_arguments(p) -> None:
    """The arguments every command that takes a case shares: CASE, --preset, --set."""
    p.add_argument("case", metavar="CASE", help="a built-in case name or a TOML case file")
    p.add_argument("--preset", choices=PRESETS, default=None, help="resolution preset (default quick)")
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one value, e.g. --set seed=3 (repeatable)",
    )


def register(sub) -> None:
    p = sub.add_parser("cases", help="list the built-in cases")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cases)

    p = sub.add_parser("init", help="write a built-in case out as an editable TOML file")
    p.add_argument("name", metavar="NAME")
    p.add_argument("--preset", choices=PRESETS, default=None)
    p.add_argument("--out", default=None, help="file to write (default NAME.toml)")
    p.add_argument("--force", action="store_true", help="overwrite an existing file")
    p.set_defaults(func=_init)

    p = sub.add_parser("validate", help="validate a case file and write nothing")
    add_case_arguments(p)
    p.add_argument("--json", action="store_true", help="print the validated case as JSON")
    p.set_defaults(func=_validate)
