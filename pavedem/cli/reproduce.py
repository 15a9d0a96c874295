"""`pavedem reproduce STUDY` and `pavedem run CASE.toml`: the registered studies from the command line.

Every study of :mod:`pavedem.workflows.registry` gets its own subparser under ``reproduce`` with
its own options, so a flag meant for another study is an error (exit 2); ``run`` reads the case
first and then parses the options of the study its ``[test] kind`` names.
"""

from __future__ import annotations

import argparse

from pavedem.cli.study_options import add_run_arguments
from pavedem.config import PRESETS, load_case
from pavedem.workflows.registry import get_study, studies, study_for_test
from pavedem.yade_scripts.runtime.files import json_dumps

__all__ = ["register", "make_study"]


def make_study(study, case, args) -> int:
    """Make the study through the API, print the summary; the exit code (1 if runs of a batch failed)."""
    from pavedem.api import make

    summary, run = make(study, case, args)
    if args.json:
        print(json_dumps(dict(summary, run_dir=str(run.path))))
    else:
        study.maker_class().print_summary(summary)
        print(f"report: {run.path / 'report.md'}")
    return 1 if summary.get("failed") else 0


def _reproduce(args) -> int:
    study = get_study(args.study)
    case = load_case(study.case, preset=args.preset, overrides=args.set)
    return make_study(study, case, args)


def _case_arguments(p) -> None:
    p.add_argument("--preset", choices=PRESETS, default=None, help="resolution preset (default quick)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one case value")


def _study_parser(study, prog: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description=study.help)
    _case_arguments(p)
    study.maker_class().add_arguments(p)
    add_run_arguments(p)
    return p


def _run(args) -> int:
    # the case says which study runs; its options are parsed after (a foreign flag: exit 2)
    pre = argparse.ArgumentParser(add_help=False)
    _case_arguments(pre)
    pre.add_argument("--json", action="store_true")
    known, _ = pre.parse_known_args(args.options)
    args.json = known.json  # a failure from here on prints its JSON error document (pavedem.cli._fail)
    case = load_case(args.case, preset=known.preset, overrides=known.set)
    study = study_for_test(case.test.get("kind"))
    opts = _study_parser(study, f"pavedem run CASE ({study.name})").parse_args(args.options)
    return make_study(study, case, opts)


def register(sub) -> None:
    p = sub.add_parser("reproduce", help="reproduce a reference study with its built-in case")
    each = p.add_subparsers(dest="study", metavar="STUDY", required=True)
    for name, study in sorted(studies().items()):
        q = each.add_parser(name, help=study.help, description=study.help)
        _case_arguments(q)
        study.maker_class().add_arguments(q)
        add_run_arguments(q)
        q.set_defaults(func=_reproduce)

    p = sub.add_parser(
        "run",
        help="run a case file (a user's edited variant of a study)",
        description="Run a case file; its [test] kind names the study, whose options follow "
        "(as for `pavedem reproduce STUDY`: see its --help).",
    )
    p.add_argument("case", metavar="CASE", help="a built-in case name or a TOML case file")
    p.add_argument(
        "options", nargs=argparse.REMAINDER, metavar="OPTIONS", help="--preset, --set KEY=VALUE and the study's options"
    )
    p.set_defaults(func=_run)
