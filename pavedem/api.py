"""The Python API: the studies as functions, for notebooks and scripts (the command line calls these).

    >>> import pavedem
    >>> summary = pavedem.reproduce("dfos-4pb", preset="quick", seeds=2, roller_spacing="50,100")
    >>> run = pavedem.load_run(summary["run_dir"]); run.manifest()["status"]
    'finished'
    >>> pavedem.resume(summary["run_dir"])          # a finished run: nothing runs again

Options are the study's command-line options with underscores (``roller_spacing``, ``rates``,
``frequencies``, ``timeout_h``, ``root``, ``out_id``, ``resume_ok``...); a misspelt one is an
:class:`~pavedem.errors.InputError`. Summaries are the plain JSON documents the runs write,
with ``run_dir`` added.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["reproduce", "run", "resume", "load_run", "study_options", "make"]


def study_options(study, **options) -> argparse.Namespace:
    """The parsed options of ``study`` with its defaults, ``options`` applied (unknown names refused)."""
    from pavedem.cli.study_options import add_run_arguments
    from pavedem.errors import InputError

    p = argparse.ArgumentParser(prog=f"pavedem.reproduce({study.name!r})", add_help=False)
    study.maker_class().add_arguments(p)
    add_run_arguments(p)
    args = p.parse_args([])
    unknown = sorted(set(options) - set(vars(args)))
    if unknown:
        raise InputError(unknown[0], options[unknown[0]], f"an option of {study.name}: {', '.join(sorted(vars(args)))}")
    actions = {a.dest: a for a in p._actions}
    for key, value in options.items():
        setattr(args, key, _coerce(actions[key], key, value))
    return args


def _coerce(action, key: str, value):
    """``value`` as the command line would have given it: lists of a comma option joined
    (``rates=[0.005, 0.0005]``), numbers through the option's type; None stays None."""
    from pavedem.errors import InputError

    if value is None or isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
        return value if value is None else bool(value)
    if isinstance(value, (list, tuple)):
        if action.type is not None:
            raise InputError(key, value, f"one value ({action.type.__name__})")
        value = ",".join(str(v) for v in value)
    if action.type is not None:
        try:
            return action.type(value)
        except (TypeError, ValueError):
            raise InputError(key, value, f"a value of type {action.type.__name__}") from None
    if action.choices is not None and value not in action.choices:
        raise InputError(key, value, f"one of {', '.join(map(str, action.choices))}")
    return value if isinstance(value, str) else str(value)


def make(study, case, args):
    """Validate, open the run directory, make the study in it: ``(summary, run)``.

    Nothing is written before the inputs are valid (exit 2) and YADE is found (exit 3).
    """
    from pavedem.cli.options import apply_case_threads, threads_in_force
    from pavedem.cli.paths import check_output_path
    from pavedem.engines import require_yade
    from pavedem.runs import new_run, run_path

    with threads_in_force(args):  # --threads / threads=N (exit 2 on a bad value), else the case's [run]
        check_output_path(args.root, "--root", "dir")
        apply_case_threads(args, case)
        maker = study.maker_class().from_args(case, args)
        maker.validate()
        inputs = {"kind": study.name, "case": case.model_dump(mode="json"), **maker.inputs()}
        run_path(study.name, case.name, inputs, root=args.root, run_id=args.out_id, exist_ok=args.resume_ok)
        require_yade()
        out = new_run(
            study.name, case.name, inputs, case.seed, root=args.root, run_id=args.out_id, exist_ok=args.resume_ok
        )
        out.update(execution=maker.execution())
        # under --json stdout carries the JSON document alone; messages go to stderr
        print(f"run directory: {out.path}", file=sys.stderr if args.json else sys.stdout)
        return maker.make(out), out


def run(case, preset: str | None = None, overrides=(), progress: bool = True, **options) -> dict:
    """Run a case (a :class:`~pavedem.config.case.Case`, a built-in name or a TOML file) with the study its
    ``[test] kind`` names; returns the summary with ``run_dir``."""
    from pavedem.config import load_case
    from pavedem.workflows.registry import study_for_test

    if isinstance(case, str) or hasattr(case, "__fspath__"):
        case = load_case(case, preset=preset, overrides=list(overrides))
    study = study_for_test(case.test.get("kind"))
    return _summary(*make(study, case, study_options(study, no_progress=not progress, **options)))


def reproduce(name: str, preset: str | None = None, overrides=(), progress: bool = True, **options) -> dict:
    """``pavedem reproduce NAME``: the study with its own case; returns the summary with ``run_dir``."""
    from pavedem.config import load_case
    from pavedem.workflows.registry import get_study

    study = get_study(name)
    case = load_case(study.case, preset=preset, overrides=list(overrides))
    return _summary(*make(study, case, study_options(study, no_progress=not progress, **options)))


def load_run(path):
    """The run directory at ``path`` (manifest, inputs, summary): a :class:`~pavedem.runs.RunDir`."""
    from pavedem.runs import open_run

    return open_run(path)


def resume(path, progress: bool = True, force: bool = False, threads: int | None = None) -> dict:
    """Continue an interrupted run (finished steps are skipped); a finished run is only remade with
    ``force``. YADE runs with ``threads``, else the run's own thread count from its manifest (a new
    ``threads`` is recorded there). Returns the summary with ``run_dir`` (and ``already_finished``
    when nothing was made). A manifest or inputs file that cannot be read is refused (exit 2).
    """
    import json
    from types import SimpleNamespace

    from pavedem.cli.options import threads_in_force
    from pavedem.errors import InputError
    from pavedem.runs.rundir import input_hash
    from pavedem.workflows import get_workflow

    out = load_run(path)
    manifest = out.manifest()  # exit 2 when unreadable
    if not isinstance(manifest.get("kind"), str):
        raise InputError(f"{out.manifest_path}: kind", manifest.get("kind"), "the study or workflow that made the run")
    if manifest.get("status") == "finished" and not force:
        summary = out.path / "summary.json"
        try:
            done = json.loads(summary.read_text()) if summary.exists() else {}
        except (OSError, ValueError) as exc:
            raise InputError(str(summary), "unreadable", f"the run's summary as JSON ({exc}); or --force") from None
        if not isinstance(done, dict):
            raise InputError(str(summary), type(done).__name__, "a JSON object (the run's summary); or --force")
        return dict(done, run_dir=str(out.path), already_finished=True)
    make = get_workflow(manifest["kind"])  # exit 2 naming the kinds when unknown
    inputs = out.inputs()  # exit 2 when missing or unreadable, before anything runs
    stored = manifest.get("input_hash")
    if isinstance(stored, str) and input_hash(inputs) != stored:
        # an edited (or emptied) inputs.json would make another run under this one's name, or fail
        # half-way on a missing key after the manifest was rewritten: refuse before touching anything
        raise InputError(
            str(out.path / "inputs.json"),
            "edited",
            f"the inputs the run was made with (the manifest's input_hash {stored[:12]}...); "
            "start a new run for new inputs",
        )
    args = SimpleNamespace(threads=threads)
    with threads_in_force(args):
        if threads is None and manifest.get("yade_threads") is not None:  # the run's own thread count
            from pavedem.yade_scripts.runner import set_yade_threads

            set_yade_threads(manifest["yade_threads"], f"{out.manifest_path}: yade_threads")
        elif threads is not None:
            out.update(yade_threads=args.threads)
        return _summary(make(out, progress=progress), out)


def _summary(summary: dict, out) -> dict:
    return dict(summary, run_dir=str(out.path))
