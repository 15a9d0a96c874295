"""The studies' common command-line options and the parsers of their comma lists (exit 2 on bad input).

Used by each study's ``add_arguments``/``from_args`` (:mod:`pavedem.workflows.registry`).
"""

from __future__ import annotations

import math
import numbers
import re

from pavedem.errors import InputError

__all__ = [
    "add_run_arguments",
    "add_seeds",
    "add_workers",
    "add_cluster_arguments",
    "comma_list",
    "timeout_s",
    "seeds",
    "workers",
    "check_scheduler",
    "check_seeds",
    "check_seed",
]

# a Dask scheduler address: tcp://HOST:PORT (or tls, ws, wss, inproc)
_SCHEDULER_ADDRESS = re.compile(r"(tcp|tls|ws|wss|inproc)://[^\s/]+(:\d+)?/?")


def check_scheduler(address: str | None) -> None:
    """Refuse a ``--scheduler`` that is not a Dask address, before any work (None: not given)."""
    if address is not None and not _SCHEDULER_ADDRESS.fullmatch(address):
        raise InputError("--scheduler", address, "a Dask scheduler address such as tcp://HOST:8786")


def comma_list(text: str | None, field: str, convert, expected: str, positive: bool = False):
    """``"a,b,c"`` -> a tuple of ``convert`` values, None when not given.

    An empty text is refused (``--rates ''`` is a mistake, not "the default"), and so are
    non-finite numbers (``inf`` passed ``> 0``).
    """
    if text is None:
        return None
    try:
        values = tuple(convert(v.strip()) for v in text.split(","))
    except ValueError:
        raise InputError(field, text, expected) from None
    if any(isinstance(v, float) and not math.isfinite(v) for v in values):
        raise InputError(field, text, f"finite values: {expected}")
    if positive and any(not v > 0 for v in values):
        raise InputError(field, text, f"positive values: {expected}")
    return values


def check_seed(value, option: str) -> int:
    """One seed (``--seed``, ``--sampler-seed``): an integer (NumPy's too, not a bool) from 0 to 2**32 - 1,
    as the engines', NumPy's, optuna's and SALib's generators take it."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 0 <= value < 2**32:
        raise InputError(option, value, "an integer from 0 to 2**32 - 1")
    return int(value)


def check_seeds(first_seed: int, n_seeds) -> None:
    """``--seeds N`` from the case's seed: N >= 1 and every seed ``first + k`` below 2**32 (the engines'
    and NumPy's generators), checked before work (a worker refused seed 2**32 after the reference runs)."""
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise InputError("--seeds", n_seeds, "an integer >= 1")
    if first_seed + n_seeds - 1 >= 2**32:
        raise InputError("--seeds", n_seeds, f"seeds from the case's seed {first_seed} that stay below 2**32")


def timeout_s(args) -> float:
    """``--timeout-h`` in seconds: the time limit of each engine step (one YADE job)."""
    if not (args.timeout_h > 0 and math.isfinite(args.timeout_h)):
        raise InputError("--timeout-h", args.timeout_h, "a positive, finite time limit per engine step in hours")
    return args.timeout_h * 3600.0


def seeds(args) -> int:
    if args.seeds < 1:
        raise InputError("--seeds", args.seeds, "an integer >= 1")
    return args.seeds


def workers(args, default: int) -> int:
    """``--workers``, or the study's own default when not given."""
    if args.workers is None:
        return default
    if args.workers < 1:
        raise InputError("--workers", args.workers, "an integer >= 1")
    return args.workers


def add_seeds(p) -> None:
    p.add_argument("--seeds", type=int, default=1, help="repeats with new specimens (default 1)")


def add_workers(p, what: str) -> None:
    p.add_argument("--workers", type=int, default=None, help=what)


def add_cluster_arguments(p) -> None:
    p.add_argument(
        "--local-cluster", type=int, default=None, metavar="N", help="run the sweep on a Dask LocalCluster of N workers"
    )
    p.add_argument(
        "--scheduler", default=None, metavar="tcp://HOST:PORT", help="run the sweep on an existing Dask cluster"
    )


def add_run_arguments(p) -> None:
    """What every study's command takes: where the run goes, how long a step may take, output."""
    from pavedem.workflows.steps import STEP_TIME_LIMIT_S

    p.add_argument(
        "--timeout-h",
        type=float,
        default=STEP_TIME_LIMIT_S / 3600,
        help="time limit of each engine step in hours (default 6; the paper presets take up to ~1 h a step)",
    )
    p.add_argument("--root", default="runs", help="parent of the run directories (default runs/)")
    p.add_argument("--out-id", default=None, help="run directory name under ROOT/CASE (default timestamp-hash)")
    p.add_argument(
        "--resume-ok",
        action="store_true",
        help="reuse an existing run directory of the same study and case (finished steps skipped)",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    from pavedem.cli.options import add_threads_argument

    add_threads_argument(p)
