"""Workflow `specimen`: build a case's virtual specimen in YADE; bodies, VTK file and summary."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from pavedem.config.meshes import resolve_templates
from pavedem.errors import OutputUnreadableError
from pavedem.workflows.steps import yade_step

__all__ = ["specimen_inputs", "specimen_step", "make_specimen", "make_from_run", "run_case", "write_vtk", "STEP"]

STEP = "specimen"  # sub-directory of a run that holds the YADE step


def specimen_inputs(case, seed: int | None = None) -> dict:
    """The inputs document of a specimen run: case name, preset, seed, section and templates.

    Templates (built-in names or STL/OBJ paths) are read here, on the driver side, with
    meshio, and passed to the engine as normalised vertex/face lists.
    """
    spec = case.specimen.model_dump()
    templates = resolve_templates(case.specimen.aggregates.templates) if spec["method"] == "ball_array" else []
    return {
        "case": case.name,
        "preset": case.preset,
        "seed": int(case.seed if seed is None else seed),
        "specimen": spec,
        "templates": templates,
    }


def specimen_step(run_dir, inputs: dict, progress: bool = True, timeout_s: float = 3600.0) -> Path:
    """Run (or resume, or skip when done) the YADE specimen job in ``run_dir/specimen``.

    Returns the step directory, which holds ``bodies.csv``, ``bodies.npz``,
    ``summary.json`` and, for the ball-array methods, ``aggregates.csv``.
    """
    params = {"specimen": inputs["specimen"], "templates": inputs["templates"]}
    result = yade_step(run_dir, STEP, "specimen", params, seed=inputs["seed"], timeout_s=timeout_s, progress=progress)
    step_dir = Path(result.run_dir)
    for name in ("bodies.npz", "summary.json"):
        if not (step_dir / name).is_file():
            raise OutputUnreadableError(f"the specimen job finished without {name} in {step_dir}")
    return step_dir


def write_vtk(bodies_npz, path) -> Path:
    """A VTK unstructured grid (``.vtu``) of the balls for ParaView: one vertex per ball.

    Point data: ``radius_m``, ``phase``, ``aggregate_id``, ``size_class`` (in ParaView,
    a Glyph filter with sphere glyphs scaled by ``radius_m`` shows the specimen).
    """
    import meshio

    from pavedem.yade_scripts.runtime.files import atomic_write_bytes
    from pavedem.yade_scripts.runtime.specimen.bodies import load_bodies

    table, _ = load_bodies(bodies_npz)
    points = np.column_stack([table["x_m"], table["y_m"], table["z_m"]])
    cells = [("vertex", np.arange(len(points)).reshape(-1, 1))]
    data = {k: np.asarray(table[k]) for k in ("radius_m", "phase", "aggregate_id", "size_class")}
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.vtu")
    meshio.write(tmp, meshio.Mesh(points, cells, point_data=data), file_format="vtu")
    atomic_write_bytes(path, tmp.read_bytes())
    tmp.unlink()
    return path


def make_specimen(run, inputs: dict, progress: bool = True) -> dict:
    """Build the specimen of ``inputs`` in the run directory ``run`` (a :class:`~pavedem.runs.RunDir`).

    Steps: YADE job (resumable), VTK file, summary (the engine's summary plus the wall
    time of the whole command). Files at the top of the run directory: ``bodies.csv``,
    ``bodies.npz``, ``specimen.vtu``, ``summary.json`` (and ``aggregates.csv``).
    """
    t0 = time.time()
    with run.running("specimen"):
        step_dir = specimen_step(run.path, inputs, progress=progress)
        for name in ("bodies.csv", "bodies.npz", "aggregates.csv"):
            if (step_dir / name).is_file():
                _copy(step_dir / name, run.path / name)
        write_vtk(run.path / "bodies.npz", run.path / "specimen.vtu")
        summary = json.loads((step_dir / "summary.json").read_text())
        summary.update(
            case=inputs["case"],
            preset=inputs["preset"],
            seed=inputs["seed"],
            engine_wall_time_s=summary.pop("wall_time_s"),
            wall_time_s=time.time() - t0,
        )
        run.write_json("summary.json", summary)
        run.update(particle_count=summary["particle_count"], wall_time_s=round(summary["wall_time_s"], 3))
    return summary


def _copy(src: Path, dst: Path) -> None:
    from pavedem.yade_scripts.runtime.files import atomic_write_bytes

    atomic_write_bytes(dst, src.read_bytes())


def make_from_run(run, progress: bool = True) -> dict:
    """(Re)make a specimen run from its ``inputs.json`` (``pavedem resume``)."""
    inputs = run.require_inputs(("specimen", "templates", "seed"))
    return make_specimen(run, inputs, progress=progress)


def run_case(doc: dict, run_dir) -> dict:
    """A batch ``run_one``: build the specimen of a built-in case or case file in ``run_dir``.

    ``doc``: ``case`` (built-in name or TOML path), ``preset`` (optional), ``seed``
    (optional, the case's otherwise) and ``set`` (optional list of ``KEY=VALUE`` overrides).
    Returns the engine's specimen summary (particle counts, fractions, wall time).
    """
    from pavedem.config import load_case

    case = load_case(doc["case"], preset=doc.get("preset"), overrides=list(doc.get("set", [])))
    step_dir = specimen_step(run_dir, specimen_inputs(case, doc.get("seed")), progress=False)
    return json.loads((step_dir / "summary.json").read_text())
