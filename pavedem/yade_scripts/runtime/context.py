"""The context a job runs in: parameters, run directory, seeded generator, stages, checkpoints."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pavedem.yade_scripts.runtime import checkpoint, files
from pavedem.yade_scripts.runtime.progress import emit

__all__ = ["Context", "checkpoint_interval_after"]

# A checkpoint may take at most this share of a run's time, and its interval grows to at most this many
# times the configured one (see checkpoint_interval_after).
CHECKPOINT_SHARE_MAX = 0.05
CHECKPOINT_STRETCH_MAX = 4.0


def checkpoint_interval_after(
    configured_s: float,
    write_s: float,
    share_max: float = CHECKPOINT_SHARE_MAX,
    stretch_max: float = CHECKPOINT_STRETCH_MAX,
) -> float:
    """Wall-clock interval (s) before the next checkpoint, given the last one took ``write_s`` (s of CPU).

    ``min(max(configured_s, write_s / share_max), stretch_max * configured_s)``: the configured
    interval, stretched so that writing checkpoints costs at most ``share_max`` of the run, but
    never beyond ``stretch_max`` times the configured one (a run cut off loses at most that). The
    write is timed in CPU seconds of the process: on a loaded machine its wall time grows with the
    load (a 34 s write took 507 s of wall time beside a sweep at higher priority, 2026-12-24). Measured
    2026-12-24 on the 139,044-ball dfos-4pb beam: one checkpoint (scene.yade.gz 137 MB, arrays.npz
    110 MB) took about 34 s, 11 % of a 300 s interval; with the 5 % share the interval becomes
    680 s. Small scenes (a write under 15 s at the default 300 s) keep the configured interval.
    """
    stretched = max(float(configured_s), max(float(write_s), 0.0) / share_max)  # never raises inside a run
    return min(stretched, stretch_max * float(configured_s))


class Context:
    """What a job gets: ``params``, ``run_dir``, ``seed``, ``rng``, ``store`` and stages.

    A job is a list of stages, ``ctx.stage(name, func, *args)``. A finished stage is
    skipped on resume and its return value (kept in ``ctx.store``) is returned again.
    Checkpoints are taken at stage ends and inside :func:`loop.run_steps` once
    ``checkpoint_interval_s`` of wall time has passed since the last one.

    Rule for resumable stages: a stage that calls ``run_steps`` does nothing else that
    changes the scene before its first ``run_steps`` call (put set-up in its own stage),
    because on resume the stage function is called again on the restored scene and the
    stepping continues where it stopped.
    """

    def __init__(self, params: dict, run_dir, seed: int = 0, checkpoint_interval_s: float | None = None):
        self.params = params
        self.run_dir = Path(run_dir)
        self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)
        self.store: dict = {}
        self.done_stages: list = []
        self.stage_wall_s: dict = {}
        self.stage_cpu_s: dict = {}
        self.stage_steps: dict = {}
        self.loop_progress: dict = {}
        self.current_stage = None
        self.loop_counter = 0
        self.resumed = False
        self.checkpoint_interval_s = checkpoint_interval_s
        self._interval_now_s = checkpoint_interval_s  # stretched by checkpoint_interval_after
        self._last_checkpoint_wall = time.time()
        self._serial = 0

    # -- results -------------------------------------------------------------
    def write_json(self, name: str, obj) -> Path:
        """Atomic JSON file ``name`` in the run directory."""
        path = files.write_json(self.run_dir / name, obj)
        emit("result", name=name)
        return path

    def write_csv(self, name: str, header, rows) -> Path:
        """Atomic CSV file ``name`` in the run directory."""
        path = files.write_csv(self.run_dir / name, header, rows)
        emit("result", name=name)
        return path

    @staticmethod
    def expose(name: str, obj) -> None:
        """Make ``obj`` visible as ``name`` in ``__main__``, where PyRunner commands run."""
        import __main__

        setattr(__main__, name, obj)

    # -- stages --------------------------------------------------------------
    def stage(self, name: str, func, *args, **kwargs):
        """Run ``func`` as the resumable stage ``name`` (skipped if already finished)."""
        if name in self.done_stages:
            return self.store.get("stage_result:" + name)
        self.current_stage = name
        self.loop_counter = 0
        emit("stage", name=name)
        from yade import O

        t0, c0, i0 = time.time(), time.process_time(), int(O.iter)
        result = func(*args, **kwargs)
        self.stage_wall_s[name] = self.stage_wall_s.get(name, 0.0) + time.time() - t0
        self.stage_cpu_s[name] = self.stage_cpu_s.get(name, 0.0) + time.process_time() - c0
        self.stage_steps[name] = self.stage_steps.get(name, 0) + int(O.iter) - i0
        self.done_stages.append(name)
        self.store["stage_result:" + name] = result
        self.current_stage = None
        self.maybe_checkpoint()
        return result

    # -- checkpoints ---------------------------------------------------------
    def runtime_state(self) -> dict:
        return {
            "store": self.store,
            "done_stages": list(self.done_stages),
            "stage_wall_s": dict(self.stage_wall_s),
            "stage_cpu_s": dict(self.stage_cpu_s),
            "stage_steps": dict(self.stage_steps),
            "loop_progress": dict(self.loop_progress),
            "rng_state": self.rng.bit_generator.state,
            "serial": self._serial,
        }

    def restore(self, saved: dict) -> None:
        self.store = saved["store"]
        self.done_stages = list(saved["done_stages"])
        self.stage_wall_s = dict(saved["stage_wall_s"])
        self.stage_cpu_s = dict(saved.get("stage_cpu_s", {}))
        self.stage_steps = dict(saved.get("stage_steps", {}))
        self.loop_progress = dict(saved["loop_progress"])
        self.rng.bit_generator.state = saved["rng_state"]
        self._serial = saved["serial"]
        self.resumed = True

    def maybe_checkpoint(self, force: bool = False) -> bool:
        """Write a checkpoint if the wall-clock interval has passed (or ``force``).

        The interval is the configured one, stretched after each write so that checkpoints
        cost at most 5 % of the run, to at most 4x (:func:`checkpoint_interval_after`); the
        ``checkpoint`` progress record gives the write's wall and CPU time and the next interval.
        """
        if self.checkpoint_interval_s is None and not force:
            return False
        now = time.time()
        if not force and now - self._last_checkpoint_wall < self._interval_now_s:
            return False
        self._serial += 1
        t0, c0 = time.monotonic(), time.process_time()  # immune to wall-clock steps; CPU: to the load
        checkpoint.write_checkpoint(self.run_dir, self._serial, self.runtime_state())
        write_s, write_cpu_s = time.monotonic() - t0, time.process_time() - c0
        self._last_checkpoint_wall = time.time()
        if self.checkpoint_interval_s is not None:
            self._interval_now_s = checkpoint_interval_after(self.checkpoint_interval_s, write_cpu_s)
        emit(
            "checkpoint",
            serial=self._serial,
            write_s=write_s,
            write_cpu_s=write_cpu_s,
            next_interval_s=self._interval_now_s,
        )
        return True
