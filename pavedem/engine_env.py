"""The environment a YADE process starts with (standard library only; both sides import it).

YADE runs Debian's /usr/bin/python3 with Debian's numpy and scipy, so the caller's Python settings
must not reach it: PYTHONPATH / PYTHONHOME would put another interpreter's packages first, and
VIRTUAL_ENV (set by ``source .venv/bin/activate``) makes YADE's IPython add the virtual
environment's site-packages, whose scipy then fails to import against Debian's numpy in every job.
"""

from __future__ import annotations

import os

__all__ = ["yade_env", "CALLER_PYTHON_VARS"]

CALLER_PYTHON_VARS = ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")


def yade_env(**extra: str) -> dict:
    """The environment for a YADE process: the caller's, without its Python settings, plus ``extra``."""
    env = {k: v for k, v in os.environ.items() if k not in CALLER_PYTHON_VARS}
    env.update(extra)
    return env
