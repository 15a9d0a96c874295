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
        print(f"pavedem: {exc}", file=sys.stderr)
        return exc.exit_code
    except SystemExit as exc:  # `pavedem run CASE ...`: the case's study parses its options late
        return int(exc.code or 0)
    except KeyboardInterrupt as exc:  # the running engine's process group is killed on the way out
        print("pavedem: terminated" if isinstance(exc, Terminated) else "pavedem: interrupted", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    return int(code or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
