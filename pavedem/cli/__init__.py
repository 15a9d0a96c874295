"""The `pavedem` command line: one subcommand group per module of this package."""

from __future__ import annotations

import argparse
import importlib
import sys

from pavedem import __version__
from pavedem.errors import PavedemError

__all__ = ["main", "build_parser"]

# Each module defines ``register(subparsers)``, which adds its subcommands and sets
# ``func`` (a callable taking the parsed arguments and returning an exit code).
COMMAND_MODULES = [
    "pavedem.cli.engines",
    "pavedem.cli.cases",
    "pavedem.cli.specimen",
    "pavedem.cli.runs",
    "pavedem.cli.reproduce",
    "pavedem.cli.verify",
    "pavedem.cli.bench",
    "pavedem.cli.analysis",
    "pavedem.cli.dfos",
    "pavedem.cli.compare",
    "pavedem.cli.batch",
    "pavedem.cli.mesoparams",
    "pavedem.cli.calibrate",
]


def build_parser() -> argparse.ArgumentParser:
    """Build the parser with every subcommand group that imports."""
    parser = argparse.ArgumentParser(
        prog="pavedem",
        description="Discrete element studies of asphalt mixtures (YADE, LIGGGHTS, FDM sensor).",
    )
    parser.add_argument("--version", action="version", version=f"pavedem {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name == name:  # the group is not written yet
                continue
            raise
        module.register(sub)
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, a batch system's cancel): handled like Ctrl-C, so no engine outlives the driver."""


def _on_sigterm(signum, frame):
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the process exit code (143 after SIGTERM, 130 after Ctrl-C)."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return _main(argv)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return _main(argv)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a usage error (exit 2, argparse has printed why), --help, --version
        return int(exc.code or 0)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        from pavedem.cli.options import threads_in_force

        with threads_in_force(args):
            code = args.func(args)
    except PavedemError as exc:
        return _fail(args, str(exc), exc.exit_code, exc)
    except SystemExit as exc:  # `pavedem run CASE ...`: the case's study parses its options late
        return int(exc.code or 0)
    except KeyboardInterrupt as exc:  # the running engine's process group is killed on the way out
        if isinstance(exc, Terminated):
            return _fail(args, "terminated", 143)
        return _fail(args, "interrupted", 130)
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    return int(code or 0)


def _fail(args, message: str, code: int, exc: Exception | None = None) -> int:
    """Say why on stderr; under ``--json`` also put one JSON document on stdout, so that a script
    reading stdout gets ``{"ok": false, "exit_code": ..., "error": ...}`` instead of nothing."""
    print(f"pavedem: {message}", file=sys.stderr)
    if getattr(args, "json", False):
        from pavedem.yade_scripts.runtime.files import json_dumps

        doc = {"ok": False, "exit_code": code, "error": message}
        for name in ("field", "value", "expected", "run_dir", "returncode"):
            if exc is not None and getattr(exc, name, None) is not None:
                value = getattr(exc, name)
                doc[name] = value if isinstance(value, (int, float, str, bool)) else str(value)
        problems = getattr(exc, "problems", None)  # a case file's invalid fields, every one
        if problems:
            doc["problems"] = [{"field": f, "value": str(v), "expected": e} for f, v, e in problems]
        try:
            print(json_dumps(doc), flush=True)
        except BrokenPipeError:
            pass
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
