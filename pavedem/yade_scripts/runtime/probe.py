"""What the benchmark measures in a running scene: its Python engines, their timers, counts, driven bodies.

Engine side (standard library only; yade imported inside functions). Used by the job
`stock_replay` (jobs/stock_replay.py), which times a study's job beside stock YADE.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

from pavedem.yade_scripts.runtime import loop, state

__all__ = [
    "PYTHON_PARTS",
    "PythonTimers",
    "is_python_engine",
    "timed_loop",
    "engine_times",
    "own_timers",
    "scene_counts",
    "python_calls",
    "driven_ids",
    "kinematics",
]

# the job's Python between steps, timed around run_steps' calls (the rest is the step loop,
# stage set-up and what a stage does after its stepping)
PYTHON_PARTS = ("nan_guard", "on_chunk", "stop_when", "progress_records")


def is_python_engine(engine) -> bool:
    """True for an engine that runs Python (a PyRunner, or anything with a ``command``)."""
    return type(engine).__name__ in ("PyRunner", "PyEngine") or hasattr(engine, "command")


class PythonTimers:
    """Seconds spent in the job's chunk callbacks, its NaN guard and its progress records."""

    def __init__(self):
        self.seconds = dict.fromkeys(PYTHON_PARTS, 0.0)
        self.calls = dict.fromkeys(PYTHON_PARTS, 0)

    def reset(self) -> None:
        self.seconds = dict.fromkeys(PYTHON_PARTS, 0.0)
        self.calls = dict.fromkeys(PYTHON_PARTS, 0)

    def wrap(self, part: str, func):
        """``func`` timed under ``part`` (None stays None)."""
        if func is None:
            return None

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return func(*args, **kwargs)
            finally:
                self.seconds[part] += time.perf_counter() - t0
                self.calls[part] += 1

        return timed


@contextmanager
def timed_loop(module, timers: PythonTimers):
    """Time the job's ``run_steps`` callbacks, ``check_finite`` and progress records from outside.

    The job module's own ``run_steps`` name and the loop module's ``check_finite`` and
    ``emit`` names are replaced by timed wrappers for the duration; the files are untouched.
    """
    original_run_steps = getattr(module, "run_steps", None)
    original_check, original_emit = loop.check_finite, loop.emit

    def run_steps(*args, **kwargs):  # the jobs pass their callbacks by keyword
        for part in ("on_chunk", "stop_when"):
            kwargs[part] = timers.wrap(part, kwargs.get(part))
        return original_run_steps(*args, **kwargs)

    if original_run_steps is not None:
        module.run_steps = run_steps
    loop.check_finite = timers.wrap("nan_guard", original_check)
    loop.emit = timers.wrap("progress_records", original_emit)
    try:
        yield
    finally:
        if original_run_steps is not None:
            module.run_steps = original_run_steps
        loop.check_finite, loop.emit = original_check, original_emit


def engine_times(engines) -> list:
    return [
        {
            "engine": type(e).__name__,
            "label": str(getattr(e, "label", "") or ""),
            "exec_time_s": float(e.execTime) * 1e-9,
            "exec_count": int(e.execCount),
        }
        for e in engines
    ]


def own_timers() -> dict:
    """Wall seconds the runtime's own engines have counted so far: law passes, sensor exchanges."""
    out = {}
    ext = state.registered().get("laws")
    if ext is not None:
        out["law_passes"] = float(ext.pass_wall_s)
    sensor = state.registered().get("sensor")
    exchange = getattr(sensor, "exchange", None)
    if exchange is not None:
        out["sensor_exchange"] = float(exchange.seconds_in_exchange)
    return out


def scene_counts() -> dict:
    """Bodies, interactions, step, time and time step of the current scene; its contact laws and Python engines."""
    from yade import O

    loops = [e for e in O.engines if type(e).__name__ == "InteractionLoop"]
    return {
        "n_bodies": int(len(O.bodies)),
        "n_interactions": int(O.interactions.countReal()),
        "n_interactions_all": int(len(O.interactions)),
        "iter": int(O.iter),
        "time_s": float(O.time),
        "dt_s": float(O.dt),
        "law_functors": sorted(type(f).__name__ for e in loops for f in e.lawDispatcher.functors),
        "n_python_engines": sum(1 for e in O.engines if is_python_engine(e) and not e.dead),  # live ones
    }


def python_calls() -> int:
    """Calls of the current scene's Python engines so far (YADE's execCount: counted while timing is on)."""
    from yade import O

    return sum(int(e.execCount) for e in O.engines if is_python_engine(e))


def driven_ids() -> list:
    """Ids of the current scene's non-dynamic bodies (rollers, platens, a driven sensor surface)."""
    from yade import O

    return [b.id for b in O.bodies if b is not None and not b.dynamic]


def kinematics(ids) -> list:
    """Velocities and angular velocities of the bodies ``ids`` of the current scene (what a job drives)."""
    from yade import O

    return [(tuple(O.bodies[i].state.vel), tuple(O.bodies[i].state.angVel)) for i in ids]
