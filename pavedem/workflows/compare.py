"""Cross-engine comparison driver: each scene run in YADE and LIGGGHTS, metrics, timings and a Markdown report."""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pavedem.errors import InputError
from pavedem.verification import Check
from pavedem.workflows.compare_metrics import METRICS, TOLERANCES, EngineTables, Figure
from pavedem.workflows.compare_scenes import (
    SCENES,
    SIZES,
    compress_spec,
    read_specimen_bodies,
    scene_spec,
    settle_container,
    settle_spec,
    specimen_container,
)
from pavedem.yade_scripts.runtime.files import write_json

__all__ = [
    "Comparison",
    "run_comparisons",
    "write_report",
    "REPORT_NAME",
    "read_yade_tables",
    "read_liggghts_tables",
    "run_checks",
    "run_bench",
    "perturbed_spec",
    "max_procs",
]

REPORT_NAME = "compare-report.md"
YADE_JOB = "compare_scene"


def read_yade_tables(run_dir) -> EngineTables:
    """The YADE job's ``thermo.csv`` and ``particles.csv`` as DataFrames (shared column names)."""
    from pavedem.yade_scripts.reader import read_csv

    thermo = pd.DataFrame(read_csv(run_dir, "thermo.csv"))
    frames = pd.DataFrame(read_csv(run_dir, "particles.csv"))
    contacts = pd.DataFrame(read_csv(run_dir, "contacts.csv")) if (Path(run_dir) / "contacts.csv").exists() else None
    for table in (thermo, frames, contacts):
        for col in ("step", "id", "id1", "id2"):
            if table is not None and col in table:
                table[col] = table[col].astype(int)
    return EngineTables("yade", thermo, frames, contacts)


def read_liggghts_tables(run_dir, n_particles: int) -> EngineTables:
    """The last thermo block of ``log.liggghts`` and every frame of the dump."""
    from pavedem.liggghts_inputs.reader import read_contacts, read_dump, read_thermo
    from pavedem.liggghts_inputs.writer import CONTACTS_NAME

    contacts = read_contacts(run_dir) if (Path(run_dir) / CONTACTS_NAME).exists() else None
    return EngineTables("liggghts", read_thermo(run_dir)[-1], read_dump(run_dir, expect_atoms=n_particles), contacts)


@dataclass(frozen=True)
class Comparison:
    """One scene run by both engines.

    Parameters
    ----------
    scene : str
        One of :data:`~pavedem.workflows.compare_scenes.SCENES`.
    size : str
        ``test`` (seconds, for the test suite), ``small`` (default, up to a minute) or ``large``.
    seed : int
        Seed of the random parts (settling radii and jitter; the compression packing).
    timeout_s : float
        Time limit of each engine run.
    liggghts_procs : int or None
        Run LIGGGHTS as ``mpirun -np N liggghts`` when N > 1.
    bodies : str or None
        ``compress`` only: a ``bodies.npz`` of ``pavedem specimen`` to compress in its mould
        instead of a packing settled here.
    """

    scene: str
    size: str = "small"
    seed: int = 0
    timeout_s: float = 1800.0
    liggghts_procs: int | None = None
    progress: bool = False
    bodies: str | None = None
    name: str = "compare"

    def __post_init__(self):
        """Every parameter checked before any run (errors name the options of `pavedem compare`)."""
        if self.scene not in SCENES:
            scene_spec(self.scene, self.size)  # refuses bond/Burgers scenes with the reason, else unknown name
        if self.size not in SIZES:
            raise InputError("size", self.size, f"one of {', '.join(SIZES)}")
        from pavedem.cli.study_options import check_seed

        check_seed(self.seed, "--seed")
        t = self.timeout_s
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not (math.isfinite(t) and t > 0):
            raise InputError("--timeout", t, "a positive, finite time limit per engine run in seconds")
        procs = self.liggghts_procs
        if procs is not None and (
            isinstance(procs, bool) or not isinstance(procs, (int, np.integer)) or not 1 <= procs <= max_procs()
        ):
            raise InputError("--procs", procs, f"an MPI rank count from 1 to {max_procs()} (4 per CPU of this machine)")
        if self.bodies is not None:
            if self.scene != "compress":
                raise InputError(
                    "--bodies",
                    self.bodies,
                    f"no bodies file with the {self.scene} scene: only compress uses one "
                    "(run `pavedem compare compress --bodies FILE`, the other scenes without it)",
                )
            read_specimen_bodies(self.bodies)

    # -- steps ------------------------------------------------------------------
    def spec(self, out_dir: Path) -> dict:
        """Prepare: the scene's specification (the compression packing is settled in YADE first)."""
        if self.scene != "compress":
            return scene_spec(self.scene, self.size, self.seed)
        if self.bodies:
            packing, container = specimen_container(self.bodies)
            return compress_spec(packing, container, strain=0.01, platen_speed_m_s=0.1)
        settle = settle_spec(self.size, self.seed)
        self._run_yade(out_dir / "settle", settle)
        last = read_yade_tables(out_dir / "settle" / "yade").last()
        packing = {"radius_m": last["radius_m"].to_numpy(), "pos_m": last[["x_m", "y_m", "z_m"]].to_numpy()}
        return compress_spec(packing, settle_container(settle))

    def _run_yade(self, scene_dir: Path, spec: dict, name: str = "yade") -> dict:
        from pavedem.workflows.steps import yade_step

        result = yade_step(
            scene_dir,
            name,
            YADE_JOB,
            {"spec": spec},
            seed=self.seed,
            timeout_s=self.timeout_s,
            progress=self.progress,
            checkpoint_interval_s=None,
        )
        done = result.of_kind("done")[-1]
        return {
            "wall_time_s": result.wall_time_s or None,
            "job_time_s": done["wall_s_job"],
            "stepping_time_s": done["stage_wall_s"]["run"],
        }

    def _run_liggghts(self, scene_dir: Path, spec: dict) -> dict:
        from pavedem.liggghts_inputs.runner import LiggghtsProfile, run_deck
        from pavedem.liggghts_inputs.writer import write_deck

        files = write_deck(scene_dir / "liggghts", spec)
        n = len(spec["particles"]["pos_m"])
        result = run_deck(
            files.run_dir,
            timeout_s=self.timeout_s,
            profile=LiggghtsProfile(mpi_procs=self.liggghts_procs),
            expect_steps=spec["n_steps"],
            expect_atoms=n,
        )
        return {"wall_time_s": result.wall_time_s, "stepping_time_s": result.loop_time_s, "procs": result.procs}

    def make(self, out_dir) -> dict:
        """Prepare, write, run both engines, read, check; returns the JSON-ready summary of the scene."""
        out_dir = Path(out_dir).resolve()
        scene_dir = out_dir / self.scene
        spec = self.spec(out_dir)
        times = {"yade": self._run_yade(scene_dir, spec), "liggghts": self._run_liggghts(scene_dir, spec)}
        n, steps = len(spec["particles"]["pos_m"]), int(spec["n_steps"])
        for t in times.values():
            t["per_particle_step_s"] = t["stepping_time_s"] / (n * steps)
        tables = {
            "yade": read_yade_tables(scene_dir / "yade"),
            "liggghts": read_liggghts_tables(scene_dir / "liggghts", n),
        }
        if self.scene == "compress":  # sensitivity floor of per-particle displacements: YADE nudged by g dt^2
            g = float(np.linalg.norm(spec["gravity_m_s2"]))
            scale = g * spec["dt_s"] ** 2 if g > 0 else 1e-12
            self._run_yade(scene_dir, perturbed_spec(spec, self.seed, scale), name="yade-perturbed")
            extra_tables = {"perturbed": read_yade_tables(scene_dir / "yade-perturbed")}
        else:
            extra_tables = {}
        checks, figures, extra = METRICS[self.scene](spec, tables, **extra_tables)
        pngs = [_plot(scene_dir, fig) for fig in figures]
        summary = {
            "scene": self.scene,
            "size": self.size,
            "seed": self.seed,
            "n_particles": n,
            "n_steps": steps,
            "dt_s": spec["dt_s"],
            "passed": all(c.passed for c in checks),
            "checks": [dataclasses.asdict(c) for c in checks],
            "timings": times,
            "figures": [str(p.relative_to(out_dir)) for p in pngs],
            "extra": extra,
        }
        write_json(scene_dir / "summary.json", summary)
        return summary


def max_procs() -> int:
    """The largest ``--procs``: 4 MPI ranks per CPU (``mpirun --oversubscribe`` allows more, to no gain)."""
    return 4 * (os.cpu_count() or 1)


def perturbed_spec(spec: dict, seed: int = 0, scale_m: float = 1.0e-12) -> dict:
    """``spec`` with every particle position moved by a seeded normal draw of ``scale_m`` (sensitivity probe)."""
    rng = np.random.default_rng(seed + 7919)
    pos = np.asarray(spec["particles"]["pos_m"], float)
    return dict(
        spec, particles=dict(spec["particles"], pos_m=(pos + rng.normal(scale=scale_m, size=pos.shape)).tolist())
    )


def _plot(scene_dir: Path, fig: Figure) -> Path:
    """Draw an overlay figure to ``<scene_dir>/<name>.png`` (Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    f, ax = plt.subplots(figsize=(6.0, 4.0), dpi=100)
    for label, x, y, style in fig.series:
        ax.plot(x, y, style, label=label, markersize=3 if style == "." else 5)
    if fig.name == "compress_uz":
        lo, hi = ax.get_xlim()
        ax.plot([lo, hi], [lo, hi], "k:", lw=1, label="equal")
    ax.set_title(fig.title)
    ax.set_xlabel(fig.xlabel)
    ax.set_ylabel(fig.ylabel)
    ax.grid(alpha=0.3)
    ax.legend()
    f.tight_layout()
    path = scene_dir / f"{fig.name}.png"
    f.savefig(path)
    plt.close(f)
    return path


def run_comparisons(
    scenes,
    out_dir,
    size: str = "small",
    seed: int = 0,
    liggghts_procs: int | None = None,
    progress: bool = False,
    timeout_s: float = 1800.0,
    bodies: str | None = None,
) -> dict:
    """Run ``scenes`` (names, or ``["all"]``) into ``out_dir``; write the report; return the document."""
    names = list(SCENES) if list(scenes) == ["all"] else list(scenes)
    repeated = sorted({s for s in names if names.count(s) > 1})
    if repeated:
        raise InputError("SCENE", repeated[0], f"each scene once (given {names.count(repeated[0])} times)")
    makers = [
        Comparison(
            s,
            size=size,
            seed=seed,
            liggghts_procs=liggghts_procs,
            progress=progress,
            timeout_s=timeout_s,
            bodies=bodies,
        )
        for s in names
    ]  # validates every name before any run
    from pavedem.cli.paths import check_output_path

    for name in names:  # each scene writes into OUT/SCENE: a file there is refused before any run
        check_output_path(Path(out_dir) / name, "--out", "dir")
    from pavedem.engines import find_liggghts, require_yade

    require_yade(), find_liggghts()  # both engines present before any run starts
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    results = [m.make(out_dir) for m in makers]
    doc = {
        "size": size,
        "seed": seed,
        "passed": all(r["passed"] for r in results),
        "scenes": results,
        "wall_time_s": time.time() - t0,
        "tolerances": TOLERANCES,
    }
    doc["report"] = str(write_report(out_dir, doc))
    write_json(out_dir / "compare.json", doc)
    return doc


def _fmt(x) -> str:
    return f"{x:.5g}" if isinstance(x, (int, float)) and x is not None else str(x)


SCENE_TEXT = {
    "impact": "Two equal spheres meet head-on; references: the closed-form linear spring-dashpot with the "
    "force clamped at zero (contact duration t*, restitution exp(-b t*)) and the other engine.",
    "slide-roll": "A sphere put on a wall sliding without spin; references: t = 2 v0 / (7 mu g) and the "
    "rolling speed 5/7 v0.",
    "settle": "Spheres dropped from a seeded grid into a box; the engines build two different random packings "
    "from the same start, so the packing statistics are compared (plus the exact check that the "
    "walls carry the weight).",
    "compress": "Oedometric compression: the packing (settled here by YADE, or a `pavedem specimen` bodies file) "
    "confined in its box or mould, loaded by a top platen at constant speed; both engines start "
    "from the same positions at rest. A third run, YADE from positions nudged by g dt^2 (what one "
    "step of the two integrators differs by), measures how far any small difference grows.",
}
LAW_TEXT = (
    "Why this YADE law: LIGGGHTS `hooke/stiffness` is a linear spring plus a dashpot in both directions, "
    "with the tangential spring capped by Coulomb friction and its dashpot active only while sticking. "
    "YADE's `ViscElMat` + `Ip2_ViscElMat_ViscElMat_ViscElPhys` + `Law2_ScGeom_ViscElPhys_Basic` "
    "integrates exactly that model (constants kn, ks, cn, cs in N/m and kg/s, normal force clamped at "
    "zero), so LIGGGHTS runs with `absolute_damping on` (dashpots in kg/s, not scaled by the effective "
    "mass) and `limitForce on` (no attraction). `Law2_ScGeom_FrictPhys_CundallStrack` has no contact "
    "dashpot (restitution 1 unless YADE's global non-viscous damping is used, which LIGGGHTS lacks); "
    "`Ip2_FrictMat_FrictMat_MindlinPhys` is Hertzian."
)


def _md_cell(text: str) -> str:
    """Text safe inside a Markdown table cell (pipes escaped)."""
    return text.replace("|", r"\|")


def write_report(out_dir, doc: dict) -> Path:
    """The Markdown report: per scene a metric table (pass/fail) and its overlay plots; a speed table."""
    out_dir = Path(out_dir)
    lines = [
        "# Cross-engine comparison: YADE vs LIGGGHTS",
        "",
        f"Size `{doc['size']}`, seed {doc['seed']}. Both engines use the same linear spring-dashpot "
        "contact with Coulomb friction (LIGGGHTS `hooke/stiffness` + `tangential history`, "
        "`absolute_damping on`, `limitForce on`; YADE `ViscElMat` + `Law2_ScGeom_ViscElPhys_Basic`).",
        "",
        LAW_TEXT,
        "",
        f"Overall: **{'all metrics pass' if doc['passed'] else 'some metrics fail'}**.",
        "",
    ]
    for r in doc["scenes"]:
        lines += [
            f"## {r['scene']}",
            "",
            SCENE_TEXT[r["scene"]],
            "",
            f"{r['n_particles']} particles, {r['n_steps']} steps of {r['dt_s']:.4g} s. Reference = the "
            "analytic value or YADE; rel. difference = |obtained - reference| / |reference| (or the "
            "stated ratio when the reference is 0).",
            "",
            "| quantity | reference | obtained | rel. difference | tolerance | pass | note |",
            "|---|---|---|---|---|---|---|",
        ]
        for c in r["checks"]:
            c = Check(**c)
            unit = f" [{c.unit}]" if c.unit else ""
            lines.append(
                f"| {c.quantity}{unit} | {_fmt(c.expected)} | {_fmt(c.obtained)} | {c.rel_error:.3g} | "
                f"{c.tolerance:g} | {'yes' if c.passed else '**NO**'} | {_md_cell(c.note)} |"
            )
        lines.append("")
        lines += [f"![{Path(f).stem}]({f})" for f in r["figures"]]
        lines.append("")
    lines += [
        "## Speed",
        "",
        "Stepping time (the engine's own loop, without start-up; YADE's includes the recorder "
        "that writes the same outputs as LIGGGHTS's thermo and dump) per particle-step. YADE runs on one "
        "thread; LIGGGHTS on the MPI ranks shown.",
        "",
        "| scene | particles | steps | YADE stepping (s) | LIGGGHTS stepping (s) | LIGGGHTS ranks "
        "| YADE per particle-step (µs) | LIGGGHTS per particle-step (µs) | ratio |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in doc["scenes"]:
        y, lg = r["timings"]["yade"], r["timings"]["liggghts"]
        lines.append(
            f"| {r['scene']} | {r['n_particles']} | {r['n_steps']} | {y['stepping_time_s']:.3g} | "
            f"{lg['stepping_time_s']:.3g} | {lg['procs']} | {1e6 * y['per_particle_step_s']:.3g} | "
            f"{1e6 * lg['per_particle_step_s']:.3g} | "
            f"{y['per_particle_step_s'] / max(lg['per_particle_step_s'], 1e-30):.2g} |"
        )
    lines.append("")
    path = out_dir / REPORT_NAME
    path.write_text("\n".join(lines))
    return path


def run_checks(quick: bool = True) -> list:
    """Verification rows of all four scenes (``test`` size when ``quick``, else ``small``), for ``pavedem verify``."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="pavedem-compare-") as tmp:
        doc = run_comparisons(["all"], tmp, size="test" if quick else "small")
    return [Check(**c) for r in doc["scenes"] for c in r["checks"]]


def run_bench(quick: bool = True) -> dict:
    """Speed of both engines per particle-step on the settle and compress scenes, for ``pavedem bench``."""
    import tempfile

    size = "test" if quick else "small"
    with tempfile.TemporaryDirectory(prefix="pavedem-compare-bench-") as tmp:
        doc = run_comparisons(["settle", "compress"], tmp, size=size)
    rows = [
        {
            "scene": r["scene"],
            "particles": r["n_particles"],
            "steps": r["n_steps"],
            **{
                f"{eng}_us_per_particle_step": 1e6 * r["timings"][eng]["per_particle_step_s"]
                for eng in ("yade", "liggghts")
            },
        }
        for r in doc["scenes"]
    ]
    text = [f"{'scene':<10} {'particles':>9} {'steps':>7} {'YADE us/p-step':>15} {'LIGGGHTS us/p-step':>19}"]
    text += [
        f"{r['scene']:<10} {r['particles']:>9} {r['steps']:>7} {r['yade_us_per_particle_step']:>15.3g} "
        f"{r['liggghts_us_per_particle_step']:>19.3g}"
        for r in rows
    ]
    return {"size": size, "rows": rows, "text": "\n".join(text)}
