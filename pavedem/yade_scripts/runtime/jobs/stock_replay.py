"""Job `stock_replay`: a study's engine job timed per step beside its own scene stepped by stock YADE."""

# Engine side: standard library and numpy only; yade imported inside functions.

from __future__ import annotations

import hashlib
import importlib
import json
import re
import time
from pathlib import Path
from typing import NamedTuple

from pavedem.yade_scripts.runtime import checkpoint, files, state
from pavedem.yade_scripts.runtime.context import Context
from pavedem.yade_scripts.runtime.probe import (
    PythonTimers,
    driven_ids,
    engine_times,
    is_python_engine,
    kinematics,
    own_timers,
    python_calls,
    scene_counts,
    timed_loop,
)

__all__ = [
    "run",
    "Replay",
    "BenchContext",
    "snapshot_key",
    "SNAPSHOT_FILE",
]

SNAPSHOT_FILE = "snapshot.json"  # beside the job's checkpoint: what made it (a hash) and its counts
_JOB_NAME = re.compile(r"[a-z_][a-z0-9_]*")


class _Finished(Exception):
    """The measurement is complete, or the job reached a stop stage (its loading is over)."""


class _Block(NamedTuple):
    """Where the job's open block started: its step, clocks and real interactions (job, stock)."""

    iter0: int
    wall0_s: float
    cpu0_s: float
    n_real: int
    n_real_stock: int


class Replay:
    """The measurement: the job resumed from its checkpoint beside the stock scene, in turns.

    Both scenes come from the same saved scene (a scene loaded by YADE steps measurably slower
    than the one it was saved from, so the job is timed resumed, as ``pavedem resume`` runs it,
    and not in the scene it was built in). At the job's first chunk boundary after the resume
    the stock scene steps the same number of steps, untimed (warm-up); from then on, every time
    the job has stepped at least ``block_steps`` more steps (at a chunk boundary), the stock
    scene steps the same number; ``blocks`` such pairs end the measurement.

    With ``sync_file``, every block of the stock scene starts from the job's scene as it was
    when the job's block started (saved there, loaded into the stock slot, Python engines
    dropped; the save and load fall outside both timings; the stock scene's warm-up is then
    skipped, since the first block replaces it). Without it the stock scene runs on from the
    snapshot and its physics, without the law passes, can drift from the job's (fewer
    interactions as bonds break sooner); synced, each stock block is a scene freshly loaded into
    a process that has run a while. Each block records the real interactions of both scenes, so
    the drift is in the results either way (measurements: docs/verification.md, Speed).
    """

    def __init__(self, blocks: int, block_steps: int, sync_file: Path | None = None, null: bool = False):
        self.blocks, self.block_steps = int(blocks), int(block_steps)
        self.sync_file = Path(sync_file) if sync_file is not None else None
        # the null measurement: the job's Python engines switched off from its resume on, so that both
        # scenes step the same physics (but where the job's stages set its driven bodies' velocities
        # otherwise than the stock scene's: each block's kinematics_differ) and the ratio is what the
        # comparison itself costs (ideally 1)
        self.null = bool(null)
        self.nulled: list = []
        self._python_calls_at_resume = None
        self.python_calls_in_warmup = None  # Python engine calls between the resume and the timing
        # (position, engine, label) -> [seconds, count] of the stock scenes a sync replaced
        self._stock_times: dict = {}
        self.syncs = 0
        self.timers = PythonTimers()
        self.snapshot = None
        self.job_at_load = None
        self.stock_at_load = None
        self.dropped: list = []
        self.rows: list = []
        self.warmup_steps = 0
        self.stop_reason = None
        self._scenes = None
        self._block = None
        self._kinematics0 = None
        self._driven = []  # ids of the non-dynamic bodies, set when the stock scene is loaded
        self._passes0 = 0
        self._own0 = {}

    # -- set-up -------------------------------------------------------------------------------
    def load_stock(self, scene_file) -> None:
        """Load ``scene_file`` into a second YADE scene and drop its Python engines (the stock replay).

        Loaded as a checkpoint scene is (YADE may compile nothing but its own label statements):
        the file may be the snapshot of an earlier run in the same directory.
        """
        from yade import O

        job_scene = O.thisScene
        self.job_at_load = scene_counts()
        self._driven = driven_ids()
        stock_scene = O.addScene()
        O.switchToScene(stock_scene)
        self.dropped = self._load_without_python(Path(scene_file))
        self.stock_at_load = scene_counts()
        O.switchToScene(job_scene)
        self._scenes = (job_scene, stock_scene)

    @staticmethod
    def _load_without_python(scene_file: Path) -> list:
        """Load ``scene_file`` into the current scene, drop its Python engines; the dropped ones."""
        from yade import O

        engines = checkpoint._load_scene(scene_file, "stock replay")
        O.engines = [e for e in engines if not is_python_engine(e)]
        for e in O.engines:
            e.execTime, e.execCount = 0, 0
        return [
            {"engine": type(e).__name__, "label": str(getattr(e, "label", "") or "")}
            for e in engines
            if is_python_engine(e)
        ]

    def _sync_stock(self) -> None:
        """The stock scene replaced by the job's scene as it is now (its engine times kept)."""
        from yade import O

        job_scene, stock_scene = self._scenes
        O.save(str(self.sync_file))
        O.switchToScene(stock_scene)
        try:
            for k, e in enumerate(engine_times(O.engines)):
                acc = self._stock_times.setdefault((k, e["engine"], e["label"]), [0.0, 0])
                acc[0] += e["exec_time_s"]
                acc[1] += e["exec_count"]
            self._load_without_python(self.sync_file)
        finally:
            O.switchToScene(job_scene)
        self.syncs += 1

    def _stock_engine_times(self) -> list:
        """The stock engines' times summed over every stock scene of the measurement.

        Called in the stock scene. Engines are matched by position, type and label (every
        reload has the same engine list); one a reload lost would still be listed.
        """
        from yade import O

        rows = engine_times(O.engines)
        stored = dict(self._stock_times)
        for k, row in enumerate(rows):
            seconds, count = stored.pop((k, row["engine"], row["label"]), (0.0, 0))
            row["exec_time_s"] += seconds
            row["exec_count"] += count
        rows += [
            {"engine": e, "label": lab, "exec_time_s": t, "exec_count": c} for (_, e, lab), (t, c) in stored.items()
        ]
        return rows

    def mark_resume(self) -> None:
        """Called in the job's scene right after its restore: count its Python engines' calls from here.

        YADE counts engine calls only with timing on, so it goes on now (the replay resets the
        counts and times itself when its timing starts); the warm-up's calls are then
        ``python_calls_in_warmup``."""
        from yade import O

        O.timingEnabled = True
        self._python_calls_at_resume = python_calls()

    def null_python(self) -> None:
        """The null measurement: switch off the job's Python engines (called in the job's scene).

        Called right after the job's scene is restored, so that the warm-up steps too are the
        stock physics, again when the timing starts and at every block start (an engine the job
        added or revived since is switched off before it is timed)."""
        from yade import O

        if not self.null:
            return
        for e in O.engines:
            if is_python_engine(e) and not e.dead:
                e.dead = True
                self.nulled.append({"engine": type(e).__name__, "label": str(getattr(e, "label", "") or "")})

    # -- called by the job's context at its chunk and stage ends -------------------------------
    def boundary(self) -> None:
        """Warm-up at the first call; then close a job block when it is long enough and step the stock one."""
        from yade import O

        now, cpu = time.perf_counter(), time.process_time()
        if self._block is None:
            self.warmup_steps = int(O.iter) - self.job_at_load["iter"]
            if self._python_calls_at_resume is not None:  # marked at the resume; 0 in a null run
                self.python_calls_in_warmup = python_calls() - self._python_calls_at_resume
            if self.sync_file is None:  # synced, the first block replaces the stock scene anyway
                self._step_stock(self.warmup_steps)
            O.timingEnabled = True
            for scene in self._scenes:
                O.switchToScene(scene)
                for e in O.engines:
                    e.execTime, e.execCount = 0, 0
            O.switchToScene(self._scenes[0])
            self.timers.reset()
            ext = state.registered().get("laws")
            self._passes0 = ext.n_passes if ext is not None else 0
            self._own0 = own_timers()
            self._start_block()
            return
        if int(O.iter) - self._block.iter0 < self.block_steps:
            return
        self._close_block(now, cpu)
        if len(self.rows) >= self.blocks:
            self.stop_reason = f"{self.blocks} blocks measured"
            raise _Finished(self.stop_reason)
        self._start_block()

    def stop_stage(self, name: str) -> None:
        """The job reached ``name`` (its loading is over): close the open block and stop."""
        from yade import O

        if self._block is not None and int(O.iter) > self._block.iter0:
            self._close_block(time.perf_counter(), time.process_time())
        self.stop_reason = f"the job reached its stage {name!r}"
        raise _Finished(self.stop_reason)

    # -- the two scenes -----------------------------------------------------------------------
    def _start_block(self) -> None:
        from yade import O

        self.null_python()
        if self.sync_file is not None:
            self._sync_stock()
        job_scene, stock_scene = self._scenes
        O.switchToScene(stock_scene)
        n_stock = int(O.interactions.countReal())
        O.switchToScene(job_scene)
        n = int(O.interactions.countReal())
        self._kinematics0 = kinematics(self._driven)
        self._block = _Block(int(O.iter), time.perf_counter(), time.process_time(), n, n_stock)

    def _step_stock(self, steps: int) -> tuple:
        """Step the stock scene ``steps`` steps; its wall and CPU seconds and real interactions after."""
        from yade import O

        job_scene, stock_scene = self._scenes
        O.switchToScene(stock_scene)
        try:
            step = O.step
            t1, c1 = time.perf_counter(), time.process_time()
            for _ in range(steps):
                step()
            wall_s, cpu_s = time.perf_counter() - t1, time.process_time() - c1
            return wall_s, cpu_s, int(O.interactions.countReal())
        finally:
            O.switchToScene(job_scene)

    def _close_block(self, now_s: float, cpu_s: float) -> None:
        from yade import O

        b = self._block
        steps = int(O.iter) - b.iter0
        n_job = int(O.interactions.countReal())
        job_end = kinematics(self._driven)
        stock_wall_s, stock_cpu_s, n_stock = self._step_stock(steps)
        job_scene, stock_scene = self._scenes
        O.switchToScene(stock_scene)
        stock_now = kinematics(self._driven)  # unsynced: the snapshot's all along; synced: the block start's
        O.switchToScene(job_scene)
        self.rows.append(
            {
                "steps": steps,
                "job_wall_s": now_s - b.wall0_s,
                "job_cpu_s": cpu_s - b.cpu0_s,
                "stock_wall_s": stock_wall_s,
                "stock_cpu_s": stock_cpu_s,
                # real interactions when the block started (both scenes alike when synced) and ended
                "n_interactions_start": b.n_real,
                "n_interactions_start_stock": b.n_real_stock,
                "n_interactions_end_job": n_job,
                "n_interactions_end_stock": n_stock,
                # the job's stages set the velocities of its driven bodies (rollers, platens) between
                # chunks, and the stock scene (no Python) keeps the ones it was given: where the job's
                # differed from the stock's at the block's start or end, the two stepped other physics
                "kinematics_differ": job_end != stock_now or self._kinematics0 != stock_now,
            }
        )

    # -- results ------------------------------------------------------------------------------
    def result(self, job: str) -> dict:
        from yade import O

        job_scene, stock_scene = self._scenes
        out = {
            "job": job,
            "snapshot": self.snapshot,
            "job_at_load": self.job_at_load,
            "stock_at_load": self.stock_at_load,
            "warmup_steps": self.warmup_steps,
            "dropped_engines": self.dropped,
            "null": self.null,
            "nulled_engines": self.nulled,
            "python_calls_in_warmup": self.python_calls_in_warmup,
            "blocks": self.rows,
            "stop_reason": self.stop_reason,
            "python_s": dict(self.timers.seconds),
            "python_calls": dict(self.timers.calls),
            "engines_job": engine_times(O.engines),
            "end_job": scene_counts(),
        }
        O.switchToScene(stock_scene)
        out.update(engines_stock=self._stock_engine_times(), end_stock=scene_counts())
        O.switchToScene(job_scene)
        out["stock_synced_each_block"] = self.sync_file is not None
        out["stock_syncs"] = self.syncs
        if self.sync_file is not None:
            self.sync_file.unlink(missing_ok=True)  # the last block's scene: of no further use
        ext = state.registered().get("laws")
        now = own_timers()
        out["own_timers_s"] = {k: now[k] - self._own0.get(k, 0.0) for k in now}
        if ext is not None:
            out["laws"] = {
                "k_end": int(ext.k),
                "passes": int(ext.n_passes - self._passes0),
                "contacts": {k: len(g) for k, g in ext.groups.items()},
            }
        return out


class _Checkpointed(Exception):
    """The job wrote its checkpoint at the start of its loading."""


class BenchContext(Context):
    """The job's context: a checkpoint at the loading's first chunk boundary, then the replay's turns.

    ``replay=None`` (the first run): at the first chunk boundary (``maybe_checkpoint``, which
    ``run_steps`` calls after every chunk and ``stage`` after every stage) inside a loading
    stage the job writes its own checkpoint (the scene and its registered state) and stops.
    With a replay (the resumed run): every boundary is the replay's; a stop stage ends it.
    """

    def __init__(
        self, params, run_dir, seed, loading_stages, stop_stages, replay: Replay | None = None, skip_steps: int = 0
    ):
        super().__init__(params, run_dir, seed=seed, checkpoint_interval_s=None)
        self.replay = replay
        self.loading_stages, self.stop_stages = set(loading_stages), set(stop_stages)
        self.skip_steps = int(skip_steps)
        self.armed = False
        self.loading_iter0 = None
        self.snapshot = None

    def stage(self, name: str, func, *args, **kwargs):
        if name in self.stop_stages:
            if self.replay is None:
                raise RuntimeError(
                    f"the job reached its stage {name!r} before a chunk boundary in a loading stage "
                    f"({', '.join(sorted(self.loading_stages))}) after {self.skip_steps} loading "
                    "steps: nothing to time"
                )
            self.replay.stop_stage(name)
        if name in self.loading_stages and not self.armed:
            from yade import O

            self.armed, self.loading_iter0 = True, int(O.iter)
        return super().stage(name, func, *args, **kwargs)

    def maybe_checkpoint(self, force: bool = False) -> bool:
        if not self.armed:
            return False
        if self.replay is not None:
            self.replay.boundary()
            return False
        from yade import O

        if int(O.iter) - self.loading_iter0 < self.skip_steps:
            return False
        self.snapshot = dict(scene_counts(), loading_steps_before=int(O.iter) - self.loading_iter0)
        t0 = time.perf_counter()
        Context.maybe_checkpoint(self, force=True)
        self.snapshot["checkpoint_write_s"] = time.perf_counter() - t0
        raise _Checkpointed()


def snapshot_key(p: dict) -> str:
    """Hash of what makes the snapshot: the job, its parameters, the seed, the loading stages, the skip."""
    what = {k: p.get(k) for k in ("job", "job_params", "seed", "loading_stages", "skip_steps")}
    return hashlib.sha256(json.dumps(what, sort_keys=True, default=str).encode()).hexdigest()


def _reusable_snapshot(job_dir, key: str):
    """The snapshot record of an earlier run of the same job in ``job_dir`` (its checkpoint kept), or None."""
    path = job_dir / SNAPSHOT_FILE
    if not path.exists() or checkpoint.latest_checkpoint(job_dir) is None:
        return None
    record = json.loads(path.read_text())
    return record["snapshot"] if record.get("key") == key else None


def _make_snapshot(module, p, job_dir, seed, stages, key: str) -> dict:
    """Run the job as pavedem runs it up to the first chunk boundary of its loading: its checkpoint."""
    state.clear()
    checkpoint.remove_checkpoints(job_dir)
    first = BenchContext(p["job_params"], job_dir, seed, *stages, skip_steps=p.get("skip_steps", 0))
    try:
        module.run(first)
    except _Checkpointed:
        pass
    files.write_json(job_dir / SNAPSHOT_FILE, {"key": key, "snapshot": first.snapshot})
    return first.snapshot


def run(ctx):
    """Run ``params["job"]`` to the start of its loading, resume it beside its stock scene; ``replay.json``.

    Parameters (``ctx.params``): ``job`` (a job module name), ``job_params``, ``seed``,
    ``loading_stages`` (stage names whose first chunk boundary is the snapshot), ``skip_steps``
    (optional: the snapshot at the first chunk boundary at least this many steps into the
    loading), ``stop_stages`` (stage names at which the job is stopped: its loading is over),
    ``blocks``, ``block_steps``, ``sync_stock`` (default false: the stock scene runs on from the
    snapshot; true: every stock block starts from the job's scene at the start of the job's block),
    ``null`` (default false; true: the job's Python engines are switched off from its resume on,
    so both scenes step the same physics but where the job's stages set its driven bodies'
    velocities otherwise than the stock scene's, which each block records: the ratio is then what
    the comparison itself costs).
    The job's own checkpoint (``job/checkpoint-00001``) is kept: its scene is the snapshot. A
    later run in the same directory with the same job, parameters, seed and skip times the
    same snapshot again without re-running the job up to it (``snapshot_reused``): the way to
    compare two versions of the runtime's Python engines on one scene.
    """
    p = ctx.params
    name = str(p["job"])
    if not _JOB_NAME.fullmatch(name) or name == "stock_replay":
        raise ValueError(f"job = {name!r}: expected the name of another job module of pavedem's runtime")
    module = importlib.import_module("pavedem.yade_scripts.runtime.jobs." + name)
    job_dir = ctx.run_dir / "job"
    job_dir.mkdir(exist_ok=True)
    seed = p.get("seed", ctx.seed)
    stages = (p["loading_stages"], p["stop_stages"])
    key = snapshot_key(p)
    # 1. as pavedem runs it, up to the first chunk boundary of its loading: a checkpoint (or the earlier one)
    snapshot = _reusable_snapshot(job_dir, key)
    reused = snapshot is not None
    if not reused:
        snapshot = _make_snapshot(module, p, job_dir, seed, stages, key)
    # 2. resumed from that checkpoint (pavedem's resume path) beside the same scene without Python engines
    state.clear()
    folder = checkpoint.latest_checkpoint(job_dir)
    sync_file = job_dir / "stock-sync.yade" if p.get("sync_stock", False) else None
    replay = Replay(p["blocks"], p["block_steps"], sync_file=sync_file, null=p.get("null", False))
    replay.snapshot = dict(snapshot, file=str(folder.relative_to(ctx.run_dir) / checkpoint.SCENE_FILE), reused=reused)
    second = BenchContext(p["job_params"], job_dir, seed, *stages, replay=replay)
    second.restore(checkpoint.read_checkpoint(folder))
    replay.mark_resume()
    replay.null_python()
    replay.load_stock(folder / checkpoint.SCENE_FILE)
    with timed_loop(module, replay.timers):
        try:
            module.run(second)
            replay.stop_reason = "the job finished"
        except _Finished:
            pass
    if not replay.rows:
        raise RuntimeError(f"job {name!r}: its loading ended before a first block was measured ({replay.stop_reason})")
    ctx.write_json("replay.json", replay.result(name))
