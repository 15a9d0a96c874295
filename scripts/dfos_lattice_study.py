"""The dfos-4pb arrangement and resolution study (issue 13, finding 5): runs and report.

Each configuration is the built-in quick case (aggregates >= 9.5 mm) with the mortar lattice and
ball radius changed, so that only the discretisation moves; several seeds each. Runs go through
``pavedem.api.reproduce`` into ``ROOT/dfos-4pb/lattice-LABEL`` and are resumable (a rerun of
the same command continues; a run cut off mid-way also continues with ``pavedem resume``).

    python scripts/dfos_lattice_study.py run cubic-4mm fcc-4mm --seeds 3 --workers 2
    python scripts/dfos_lattice_study.py run cubic-1.5mm --seeds 1 --workers 2 --timeout-h 24
    python scripts/dfos_lattice_study.py report --out docs/results/dfos-4pb-lattice
    python scripts/dfos_lattice_study.py composition runs/dfos-4pb/lattice-cubic-2.5mm ...

The report collects the finished runs: per seed the coefficient, the beams' effective moduli and
loads at the last stage; per configuration mean and spread; a figure of both against ball size.
Seeds already in the output's ``seeds.csv`` and not under ``ROOT`` are kept (runs do not outlive
their machine; the committed table does).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

CONFIGS = {
    "cubic-4mm": ("cubic", 0.004),
    "fcc-4mm": ("fcc", 0.004),
    "cubic-2.5mm": ("cubic", 0.0025),
    "fcc-2.5mm": ("fcc", 0.0025),
    "cubic-1.5mm": ("cubic", 0.0015),
    "fcc-1.5mm": ("fcc", 0.0015),
}
QUICK = ("cubic", 0.004)  # the quick preset's own lattice and radius: no --set for them
SPAN = "100mm"


def overrides(label: str) -> list[str]:
    """The case changes of one configuration against the quick preset."""
    lattice, radius_m = CONFIGS[label]
    out = []
    if lattice != QUICK[0]:
        out.append(f"specimen.matrix.lattice={lattice}")
    if radius_m != QUICK[1]:
        out.append(f"specimen.matrix.ball_radius_m={radius_m}")
    return out


def run(labels, seeds: int, root: Path, threads: int, workers: int = 1, timeout_h: float | None = None) -> None:
    import pavedem

    for label in labels:
        summary = pavedem.reproduce(
            "dfos-4pb",
            preset="quick",
            overrides=overrides(label),
            seeds=seeds,
            root=str(root),
            out_id=f"lattice-{label}",
            resume_ok=True,
            progress=False,
            threads=threads,
            workers=workers,
            **({"timeout_h": timeout_h} if timeout_h is not None else {}),  # else the study's own limit
        )
        print(label, summary["run_dir"], summary["correction_coefficient"]["through_origin"], flush=True)


def _finished_seeds(run_dir: Path):
    """(seed, Condition I, Condition II) of every seed whose two bending steps finished.

    Read from the step directories, so that a run cut off after some seeds (to be continued
    with ``pavedem resume``) is reported for the seeds it has.
    """
    from pavedem.workflows.bending import read_bending

    for seed_dir in sorted(run_dir.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
        steps = [seed_dir / f"span-{SPAN}" / f"condition-{c}" for c in ("I", "II")]
        if all(_ended(d) for d in steps):
            yield int(seed_dir.name.split("-")[1]), read_bending(steps[0]), read_bending(steps[1])


def collect(root: Path) -> list[dict]:
    """One row per finished seed of every configuration run under ``root``."""
    from pavedem.workflows.dfos_4pb import pair_result
    from pavedem.yade_scripts.reader import job_wall_s, read_records

    rows = []
    for label, (lattice, radius_m) in CONFIGS.items():
        run_dir = root / "dfos-4pb" / f"lattice-{label}"
        for seed, cond_i, cond_ii in _finished_seeds(run_dir):
            r = pair_result(seed, 0.1, cond_i, cond_ii)
            c = r["coefficient"]
            load_i, load_ii = (float(cond["stages"]["load_n"][-1]) for cond in (cond_i, cond_ii))
            rows.append(
                {
                    "config": label,
                    "lattice": lattice,
                    "ball_radius_mm": radius_m * 1e3,
                    "seed": seed,
                    "particles_condition_I": int(cond_i["summary"]["n_spheres"]),
                    "particles_condition_II": int(cond_ii["summary"]["n_spheres"]),
                    "coefficient": c["through_origin"],
                    "coefficient_ci_low": c["through_origin_ci"][0],
                    "coefficient_ci_high": c["through_origin_ci"][1],
                    "beam_modulus_mpa_condition_I": r["beam_modulus_pa_condition_I"] / 1e6,
                    "beam_modulus_mpa_condition_II": r["beam_modulus_pa_condition_II"] / 1e6,
                    "roller_travel_mm": float(cond_i["stages"]["roller_travel_m"][-1]) * 1e3,
                    "load_n_condition_I": load_i,
                    "load_n_condition_II": load_ii,
                    "load_ratio_II_over_I": load_ii / load_i,
                    "quasi_static": r["quasi_static_I"] and r["quasi_static_II"],
                    "steps_condition_I": int(cond_i["stages"]["iter"][-1]),
                    # summed over the processes of a resumed step (the done record is the last one's)
                    "engine_wall_s_condition_I": round(job_wall_s(read_records(cond_i["dir"])), 1),
                    "sensor_modulus_mpa": float(cond_ii["params"]["sensor"]["modulus_pa"]) / 1e6,
                    # the sensor's sub-stepping (a key left out means the former behaviour: ADDED_FIELDS)
                    **_sensor_substepping(cond_ii["params"]["sensor"]),
                }
            )
    return rows


def _ended(step_dir: Path) -> bool:
    """A bending step that wrote its results (the job writes stages.csv, then summary.json)."""
    return (step_dir / "stages.csv").is_file() and (step_dir / "summary.json").is_file()


def collect_condition_i_only(root: Path) -> list[dict]:
    """Seeds whose Condition II has not finished: Condition I's beam modulus alone.

    A Condition I still running or cut off is read up to its last finished load stage from the
    stage rows of its progress log (``read_stage_rows``); ``stages_finished`` says how far it got
    and ``condition_I_finished`` whether it ended (a running one has no particle count yet).
    """
    from pavedem.workflows.bending import read_bending, read_stage_rows, step_beam_modulus_pa
    from pavedem.yade_scripts.reader import read_json
    from pavedem.yade_scripts.writer import JOB_NAME

    rows = []
    for label, (lattice, radius_m) in CONFIGS.items():
        for seed_dir in sorted((root / "dfos-4pb" / f"lattice-{label}").glob("seed-*")):
            i, ii = (seed_dir / f"span-{SPAN}" / f"condition-{c}" for c in ("I", "II"))
            if _ended(ii):
                continue
            finished = _ended(i)
            if finished:
                cond = read_bending(i)
            else:
                stages = read_stage_rows(i)
                if not stages:
                    continue
                cond = {"stages": stages, "params": read_json(i, JOB_NAME)["params"], "summary": {}}
            st = cond["stages"]
            rows.append(
                {
                    "config": label,
                    "lattice": lattice,
                    "ball_radius_mm": radius_m * 1e3,
                    "seed": int(seed_dir.name.split("-")[1]),
                    "condition_I_finished": finished,
                    "stages_finished": int(st["stage"][-1]),
                    "particles_condition_I": cond["summary"].get("n_spheres"),
                    "beam_modulus_mpa_condition_I": step_beam_modulus_pa(cond) / 1e6,
                    "roller_travel_mm": float(st["roller_travel_m"][-1]) * 1e3,
                    "load_n_condition_I": float(st["load_n"][-1]),
                    "quasi_static_I": bool(np.all(st["quasi_static"])),
                    "steps_condition_I": int(st["iter"][-1]),
                }
            )
    return rows


def per_config(rows: list[dict]) -> list[dict]:
    """Mean, standard deviation (ddof 1), min and max over the quasi-static seeds per configuration.

    Seeds that failed a quasi-static check are left out, as the study's own summary does, and counted.
    """
    out = []
    for label in CONFIGS:
        every = [r for r in rows if r["config"] == label]
        sel = [r for r in every if r["quasi_static"]]
        if not sel:
            continue
        entry = {"config": label, "lattice": sel[0]["lattice"], "ball_radius_mm": sel[0]["ball_radius_mm"]}
        entry["n_seeds"] = len(sel)
        entry["n_rejected_quasi_static"] = len(every) - len(sel)
        for key in ("coefficient", "beam_modulus_mpa_condition_I", "load_ratio_II_over_I"):
            v = np.array([r[key] for r in sel], float)
            entry[f"{key}_mean"] = float(v.mean())
            entry[f"{key}_sd"] = float(v.std(ddof=1)) if len(v) > 1 else 0.0
            entry[f"{key}_min"] = float(v.min())
            entry[f"{key}_max"] = float(v.max())
        entry["particles_condition_I"] = int(np.mean([r["particles_condition_I"] for r in sel]))
        entry["ms_per_step_condition_I"] = float(
            np.mean([1e3 * r["engine_wall_s_condition_I"] / r["steps_condition_I"] for r in sel])
        )
        entry["sensor_over_beam_modulus"] = sel[0]["sensor_modulus_mpa"] / entry["beam_modulus_mpa_condition_I_mean"]
        out.append(entry)
    return out


def figure(rows: list[dict], path: Path, partial: list[dict] = ()) -> None:
    """Beam modulus, coefficient and Condition II / I load against ball radius, bands over seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r["quasi_static"]]
    travel_mm = rows[0]["roller_travel_mm"]
    panels = (
        ("beam_modulus_mpa_condition_I", "effective beam modulus, Condition I (MPa)"),
        ("coefficient", "correction coefficient k (through origin)"),
        ("load_ratio_II_over_I", f"load at {travel_mm:g} mm of travel, Condition II / I"),
    )
    shift = {"cubic": -0.05, "fcc": 0.05}  # mm: side by side where both lattices share a radius
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    for ax, (key, label) in zip(axes, panels):
        for lattice, colour in (("cubic", "tab:blue"), ("fcc", "tab:orange")):
            sel = [r for r in rows if r["lattice"] == lattice]
            if not sel:
                continue
            radii = sorted({r["ball_radius_mm"] for r in sel})
            vals = [np.array([r[key] for r in sel if r["ball_radius_mm"] == rad]) for rad in radii]
            dx = shift[lattice]
            ax.scatter([r["ball_radius_mm"] + dx for r in sel], [r[key] for r in sel], color=colour, s=14, alpha=0.6)
            mean = np.array([v.mean() for v in vals])
            xs = np.array(radii) + dx
            ax.plot(xs, mean, "o-", color=colour, label=f"{lattice} (mean over seeds; band: min-max)")
            if len(radii) > 1:
                ax.fill_between(xs, [v.min() for v in vals], [v.max() for v in vals], color=colour, alpha=0.15)
        if key == "beam_modulus_mpa_condition_I" and partial:
            for lattice, colour in (("cubic", "tab:blue"), ("fcc", "tab:orange")):
                # finished ones only: a Condition I cut off after its first stages has a secant modulus over
                # smaller deflections, before most bonds break (the table lists it)
                sel = [
                    r for r in partial if r["lattice"] == lattice and r["quasi_static_I"] and r["condition_I_finished"]
                ]
                if sel:
                    ax.scatter(
                        [r["ball_radius_mm"] + shift[lattice] for r in sel],
                        [r[key] for r in sel],
                        facecolors="none",
                        edgecolors=colour,
                        s=40,
                        label=f"{lattice}, Condition I only (II not finished)",
                    )
        if key == "coefficient":
            ax.axhline(1.7699, color="k", ls="--", lw=1, label="paper, Table 9 mean at 3000 MPa")
        if key == "load_ratio_II_over_I":
            ax.axhline(1.0, color="grey", lw=0.8)
        radii_mm = sorted({1e3 * r for _, r in CONFIGS.values()})
        ax.set_xlim(radii_mm[0] - 0.4, radii_mm[-1] + 0.4)  # every configured radius, run or not yet
        ax.set_xticks(radii_mm)
        ax.set_xlabel("mortar ball radius (mm)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("dfos-4pb quick mixture (aggregates >= 9.5 mm), 100 mm loading span: lattice and ball size")
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def table_md(configs: list[dict], rows: list[dict]) -> str:
    """Markdown tables: per configuration (mean +- sd over the quasi-static seeds) and per seed."""
    lines = [
        "| lattice | ball radius | balls (I) | seeds | beam modulus I (MPa) | sensor / beam | k (through origin) "
        "| load II / I | ms per step (I) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in configs:
        rejected = f" (+{c['n_rejected_quasi_static']} rejected)" if c["n_rejected_quasi_static"] else ""
        lines.append(
            f"| {c['lattice']} | {c['ball_radius_mm']:g} mm | {c['particles_condition_I']:,} | {c['n_seeds']}{rejected} "
            f"| {c['beam_modulus_mpa_condition_I_mean']:.1f} +- {c['beam_modulus_mpa_condition_I_sd']:.1f} "
            f"| {c['sensor_over_beam_modulus']:.0f} "
            f"| {c['coefficient_mean']:.3f} +- {c['coefficient_sd']:.3f} ({c['coefficient_min']:.3f}-{c['coefficient_max']:.3f}) "
            f"| {c['load_ratio_II_over_I_mean']:.3f} +- {c['load_ratio_II_over_I_sd']:.3f} "
            f"| {c['ms_per_step_condition_I']:.1f} |"
        )
    lines += [
        "",
        "| config | seed | k (95 % interval) | beam modulus I / II (MPa) | load I / II at the last stage (N) "
        "| quasi-static | sensor sub-step, mass factor |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['config']} | {r['seed']} | {r['coefficient']:.3f} ({r['coefficient_ci_low']:.3f}-"
            f"{r['coefficient_ci_high']:.3f}) | {r['beam_modulus_mpa_condition_I']:.1f} / "
            f"{r['beam_modulus_mpa_condition_II']:.1f} | {r['load_n_condition_I']:,.0f} / {r['load_n_condition_II']:,.0f} "
            f"| {'yes' if r['quasi_static'] else 'no'} | {r['sensor_stable_step']}, x{r['sensor_mass_factor']:g} |"
        )
    return "\n".join(lines) + "\n"


def _write_csv(path: Path, rows: list[dict]) -> None:
    fields = list(dict.fromkeys(key for row in rows for key in row))  # every row's columns, first seen first
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(rows)


def _sensor_substepping(sensor_params: dict) -> dict:
    """The seed table's sensor columns from a Condition II job's sensor parameters (absent: as before)."""
    from pavedem.config.case import ADDED_FIELDS

    return {
        "sensor_stable_step": sensor_params.get("stable_step", ADDED_FIELDS["sensor", "stable_step"]),
        "sensor_mass_factor": float(sensor_params.get("mass_factor", ADDED_FIELDS["sensor", "mass_factor"])),
    }


_CSV_INTS = ("seed", "particles_condition_I", "particles_condition_II", "steps_condition_I")


def _typed(raw: dict, texts, ints, bools=()) -> dict:
    """A row read back from one of the report's CSV files: text, int, bool (True/False) or float
    columns; an empty cell (a column this row's report did not have) is left out."""
    row = {}
    for key, value in raw.items():
        if value in ("", None):
            continue
        if key in texts:
            row[key] = value
        elif key in bools:
            row[key] = value == "True"
        elif key in ints:
            row[key] = int(value)
        else:
            row[key] = float(value)
    return row


def kept_rows(path: Path, fresh: list[dict]) -> list[dict]:
    """Rows of an earlier report's ``seeds.csv`` whose (config, seed) is not among ``fresh``.

    A run directory does not outlive its machine, so the report keeps the seeds it reported
    before: a configuration run on another machine (or session) stays in the tables and figure.
    """
    if not path.is_file():
        return []
    have = {(r["config"], int(r["seed"])) for r in fresh}
    kept = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            if raw["config"] not in CONFIGS or (raw["config"], int(raw["seed"])) in have:
                continue
            # rows reported before 2026-12-24 carry no sensor sub-stepping: they ran with the former one
            row = _sensor_substepping({})
            row.update(_typed(raw, ("config", "lattice", "sensor_stable_step"), _CSV_INTS, ("quasi_static",)))
            kept.append(row)
    return kept


def report(root: Path, out: Path) -> int:
    rows = collect(root)
    rows += kept_rows(out / "seeds.csv", rows)
    order = list(CONFIGS)
    rows.sort(key=lambda r: (order.index(r["config"]), r["seed"]))
    if not rows:
        print(f"no finished lattice runs under {root / 'dfos-4pb'}", file=sys.stderr)
        return 1
    out.mkdir(parents=True, exist_ok=True)
    _write_csv(out / "seeds.csv", rows)
    configs = per_config(rows)
    _write_csv(out / "configs.csv", configs)
    partial = collect_condition_i_only(root)
    figure(rows, out / "lattice_resolution.png", partial)
    text = table_md(configs, rows)
    if partial:
        _write_csv(out / "condition_I_only.csv", partial)
        text += (
            "\nCondition II not finished (Condition I alone; a Condition I cut off is read to its last"
            " finished stage):\n\n| config | seed | balls | stages | travel (mm) | beam modulus I (MPa) | load I (N) |\n"
        )
        text += "|---|---|---|---|---|---|---|\n" + "".join(
            f"| {r['config']} | {r['seed']} | "
            + (f"{r['particles_condition_I']:,}" if r["particles_condition_I"] else "n/a")
            + f" | {r['stages_finished']}{'' if r['condition_I_finished'] else ' (not finished)'}"
            f" | {r['roller_travel_mm']:.2f} | {r['beam_modulus_mpa_condition_I']:.1f} | {r['load_n_condition_I']:,.0f} |\n"
            for r in partial
        )
    (out / "table.md").write_text(text)
    for c in configs:
        print(
            f"{c['config']:>12}: {c['n_seeds']} seeds, {c['particles_condition_I']} balls, "
            f"E_beam {c['beam_modulus_mpa_condition_I_mean']:.1f} +- {c['beam_modulus_mpa_condition_I_sd']:.1f} MPa, "
            f"k {c['coefficient_mean']:.3f} +- {c['coefficient_sd']:.3f}, "
            f"II/I load {c['load_ratio_II_over_I_mean']:.3f}"
        )
    return 0


# the contact kinds of a dfos-4pb specimen (phase codes of the body table: 1 aggregate, 2 mortar) and the
# four_point_bending job's bond detection: pairs within 1.05 x (r1 + r2) at the start are bonded
_AGGREGATE, _MORTAR = 1, 2
BOND_DETECTION_FACTOR = 1.05


def composition(bodies_npz: Path) -> dict:
    """What a specimen's contacts are: balls per aggregate and the shares of each contact kind.

    mortar-mortar and aggregate-mortar are parallel bonds of Table 7 (the interface's tensile strength
    0.9 % of the mortar's); "interior" joins two balls of one aggregate (2 GPa, unbreakable in practice);
    "two aggregates" touch without a bond (linear contact). Counted like the job: every pair closer than
    1.05 (r1 + r2) at the start.
    """
    from scipy.spatial import cKDTree

    z = np.load(bodies_npz)
    pos, radius, phase, agg = z["pos_m"], z["radius_m"], z["phase"], z["aggregate_id"]
    pairs = cKDTree(pos).query_pairs(2 * BOND_DETECTION_FACTOR * float(radius.max()), output_type="ndarray")
    i, j = pairs.T
    close = np.linalg.norm(pos[i] - pos[j], axis=1) <= BOND_DETECTION_FACTOR * (radius[i] + radius[j])
    i, j = i[close], j[close]
    both_agg = (phase[i] == _AGGREGATE) & (phase[j] == _AGGREGATE)
    kinds = {
        "mortar_mortar": (phase[i] == _MORTAR) & (phase[j] == _MORTAR),
        "aggregate_mortar": ((phase[i] == _AGGREGATE) & (phase[j] == _MORTAR))
        | ((phase[i] == _MORTAR) & (phase[j] == _AGGREGATE)),
        "interior": both_agg & (agg[i] == agg[j]),
        "two_aggregates": both_agg & (agg[i] != agg[j]),
    }
    n_agg = len(np.unique(agg[phase == _AGGREGATE]))
    out = {
        "balls": len(radius),
        "aggregates": n_agg,
        "balls_per_aggregate": float((phase == _AGGREGATE).sum() / max(n_agg, 1)),
        "aggregate_ball_fraction": float((phase == _AGGREGATE).mean()),
        "contacts": int(close.sum()),
    }
    out.update({f"share_{k}": float(m.mean()) for k, m in kinds.items()})
    return out


def composition_rows(run_dirs) -> list[dict]:
    """Per run directory and seed: the specimen's composition and its Condition I beam's loads and breakage."""
    from pavedem.workflows.bending import read_bending, read_stage_rows

    rows = []
    for run_dir in map(Path, run_dirs):
        for seed_dir in sorted(run_dir.glob("seed-*"), key=lambda p: int(p.name.split("-")[1])):
            bodies = seed_dir / "specimen" / "bodies.npz"
            cond_dir = seed_dir / f"span-{SPAN}" / "condition-I"
            if not bodies.is_file():
                continue
            row = {"run": run_dir.name, "seed": int(seed_dir.name.split("-")[1]), **composition(bodies)}
            if _ended(cond_dir):
                cond = read_bending(cond_dir)
                stages = cond["stages"]
                row["bonds_broken_pct"] = float(cond["summary"]["laws"]["breakage"]["total_pct"])
            else:  # cut off or still running: its finished stages (the breakage count comes at the end)
                stages = read_stage_rows(cond_dir)
            if len(stages.get("load_n", ())):
                loads, travel = stages["load_n"], stages["roller_travel_m"]
                row["load_n_stage_1"] = float(loads[0])
                row["stage_1_travel_mm"] = float(travel[0]) * 1e3
                row["load_n_last_stage"] = float(loads[-1])
                row["last_travel_mm"] = float(travel[-1]) * 1e3
            rows.append(row)
    return rows


def _with_earlier_composition(path: Path, fresh: list[dict]) -> list[dict]:
    """The rows of an earlier ``composition.csv`` with each (run, seed) in ``fresh`` replaced by its new
    row, then the new ones: run directories do not outlive their machine, the committed table does."""
    if not path.is_file():
        return fresh
    new = {(r["run"], r["seed"]): r for r in fresh}
    rows = []
    with open(path, newline="") as f:
        for raw in csv.DictReader(f):
            key = (raw["run"], int(raw["seed"]))
            if key in new:
                rows.append(new.pop(key))
                continue
            rows.append(_typed(raw, ("run",), _COMPOSITION_INTS))  # empty: not measured (cut off before stage 1)
    return rows + list(new.values())


_COMPOSITION_INTS = ("seed", "balls", "aggregates", "contacts")


def composition_report(run_dirs, out: Path | None) -> int:
    rows = composition_rows(run_dirs)
    if out is not None:
        rows = _with_earlier_composition(out / "composition.csv", rows)
    if not rows:
        print("no specimens (seed-*/specimen/bodies.npz) under the given run directories", file=sys.stderr)
        return 1
    head = (
        "| run | seed | balls | aggregates | balls / aggregate | mortar-mortar | aggregate-mortar | interior "
        "| two aggregates | load at stage 1 (N) | load at the last stage (N) | bonds broken |"
    )
    lines = [head, "|" + "---|" * 12]
    for r in rows:
        load_1 = f"{r['load_n_stage_1']:,.0f} ({r['stage_1_travel_mm']:g} mm)" if "load_n_stage_1" in r else "-"
        load_n = f"{r['load_n_last_stage']:,.0f} ({r['last_travel_mm']:g} mm)" if "load_n_last_stage" in r else "-"
        broken = f"{r['bonds_broken_pct']:.1f} %" if "bonds_broken_pct" in r else "-"
        lines.append(
            f"| {r['run']} | {r['seed']} | {r['balls']:,} | {r['aggregates']} | {r['balls_per_aggregate']:.1f} "
            f"| {r['share_mortar_mortar']:.1%} | {r['share_aggregate_mortar']:.1%} | {r['share_interior']:.1%} "
            f"| {r['share_two_aggregates']:.1%} | {load_1} | {load_n} | {broken} |"
        )
    text = "\n".join(lines) + "\n"
    print(text, end="")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        _write_csv(out / "composition.csv", rows)
        (out / "composition.md").write_text(text)
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run (or continue) configurations")
    r.add_argument("labels", nargs="+", choices=sorted(CONFIGS))
    r.add_argument("--seeds", type=int, default=3)
    r.add_argument("--root", type=Path, default=Path("runs"))
    r.add_argument("--threads", type=int, default=1)
    r.add_argument("--workers", type=int, default=1, help="engine steps side by side (dfos-4pb --workers)")
    r.add_argument(
        "--timeout-h",
        type=float,
        default=None,
        help="time limit of each engine step in hours (default: the study's, 6 h; the 1.5 mm beam: 0.2-0.4 s a step here)",
    )
    q = sub.add_parser("report", help="collect the finished configurations")
    q.add_argument("--root", type=Path, default=Path("runs"))
    q.add_argument("--out", type=Path, default=Path("docs/results/dfos-4pb-lattice"))
    c = sub.add_parser("composition", help="contact kinds of the runs' specimens, their stage-1 and last loads")
    c.add_argument("run_dirs", nargs="+", type=Path, help="dfos-4pb run directories (ROOT/dfos-4pb/NAME)")
    c.add_argument("--out", type=Path, default=None, help="also write composition.csv and composition.md here")
    args = p.parse_args(argv)
    if args.command == "composition":
        return composition_report(args.run_dirs, args.out)
    if args.command == "run":
        run(args.labels, args.seeds, args.root, args.threads, args.workers, args.timeout_h)
        return 0
    return report(args.root, args.out)


if __name__ == "__main__":
    sys.exit(main())
