"""Outputs of the cai2013-csr workflow: CSV tables, PNG figures, VTK breakage points, summary JSON, Markdown report."""

from __future__ import annotations

import numpy as np

from pavedem.analysis.atomic import atomic_write_json, save_png
from pavedem.report.cai2013_text import report_md
from pavedem.report.figures import pyplot
from pavedem.yade_scripts.runtime.files import atomic_write_bytes, atomic_write_text, write_csv

__all__ = ["write_outputs", "STRAIN_LEVELS", "strain_levels"]

# breakage positions are shown by the axial strain at which the bond broke (the paper's 0.5 % and 1 %)
STRAIN_LEVELS = (0.005, 0.01, 0.02, 0.05)


def strain_levels(final_strain: float) -> tuple:
    """The front view's strain levels: those of STRAIN_LEVELS below the final strain, then the final strain."""
    below = tuple(e for e in STRAIN_LEVELS if e < final_strain * (1 - 1e-9))
    return below + (float(final_strain),)


_COLORS = {0: "tab:red", 1: "tab:blue", 2: "tab:green", 3: "tab:purple", 4: "tab:orange"}


def _tag(r) -> str:
    return f"{r['strength']}_seed-{r['seed']}_rate-{r['rate_1_s']:g}"


def _tables(run, results) -> None:
    for r in results:
        rec, br = r["out"]["records"], r["out"]["breaks"]
        keys = list(rec)
        write_csv(run.path / f"curves_{_tag(r)}.csv", keys, np.column_stack([rec[k] for k in keys]).tolist())
        keys = list(br)
        rows = np.column_stack([br[k] for k in keys]).tolist() if len(br[keys[0]]) else []
        write_csv(run.path / f"breaks_{_tag(r)}.csv", keys, rows)
    cols = [
        "strength",
        "seed",
        "rate_1_s",
        "time_factor",
        "peak_stress_pa",
        "strain_at_peak",
        "peaked",
        "dilation_onset_strain",
        "volume_recovered_strain",
        "total_break_pct_final",
        "fraction_quasi_static",
        "inertia_bound_pa",
        "inertia_bound_ratio",
        "breaks_before_loading",
        "equilibrium_reached",
        "radial_method_version",
        "n_steps",
        "wall_time_s",
    ]
    write_csv(run.path / "peaks.csv", cols, [[r[c] for c in cols] for r in results])


def _by_rate(results, strength):
    rates = sorted({r["rate_1_s"] for r in results if r["strength"] == strength}, reverse=True)
    return [
        (k, rate, [r for r in results if r["strength"] == strength and r["rate_1_s"] == rate])
        for k, rate in enumerate(rates)
    ]


def _curves(
    run,
    results,
    strength,
    x_key,
    fname,
    xlabel,
    mirror_radial=False,
    y_key="axial_stress_pa",
    y_scale=1e-6,
    ylabel="axial stress (MPa)",
    title="Uniaxial CSR",
    zero_line=False,
) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for k, rate, rows in _by_rate(results, strength):
        for j, r in enumerate(rows):
            rec = r["out"]["records"]
            y = rec[y_key] * y_scale
            label = f"{rate:g} 1/s" if j == 0 else None
            ax.plot(100 * rec[x_key], y, color=_COLORS[k % 5], lw=1.5 if j == 0 else 0.7, label=label)
            if mirror_radial:
                ax.plot(100 * rec["radial_strain"], y, color=_COLORS[k % 5], lw=1.5 if j == 0 else 0.7, ls="--")
    if zero_line:
        ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}, {strength} bond strengths")
    ax.grid(alpha=0.3)
    ax.legend()
    save_png(fig, run.path / f"{fname}_{strength}.png")


def _breakage(run, results, strength) -> None:
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, key, title in zip(
        axes, ("normal_break_pct", "shear_break_pct", "total_break_pct"), ("normal (tension)", "shear", "total")
    ):
        for k, rate, rows in _by_rate(results, strength):
            for j, r in enumerate(rows):
                rec = r["out"]["records"]
                ax.plot(
                    100 * rec["axial_strain"],
                    rec[key],
                    color=_COLORS[k % 5],
                    lw=1.5 if j == 0 else 0.7,
                    label=f"{rate:g} 1/s" if j == 0 else None,
                )
        ax.set_title(f"{title} bond breakage")
        ax.set_xlabel("axial strain (%)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("broken bonds (% of initial bonds)")
    axes[0].legend()
    save_png(fig, run.path / f"breakage_{strength}.png")


def _front_view(run, results, strength, final_strain) -> None:
    """Front view (x-z) of the breakage positions of the first seed, as in the paper's figures.

    One row per rate, one column per strain level: each panel shows every bond broken by
    that axial strain (cumulative), the newest since the previous level in colour.
    """
    plt = pyplot()
    groups = _by_rate(results, strength)
    levels = strain_levels(final_strain)
    fig, axes = plt.subplots(
        len(groups),
        len(levels),
        figsize=(2.6 * len(levels), 4.6 * len(groups)),
        squeeze=False,
        sharex=True,
        sharey=True,
    )
    for row, (k, rate, rows) in zip(axes, groups):
        br = rows[0]["out"]["breaks"]
        eps = np.asarray(br["axial_strain"], float)
        loaded = np.asarray(br["during_loading"], float) > 0
        x, z = 1e3 * np.asarray(br["x_m"], float), 1e3 * np.asarray(br["z_m"], float)
        for j, (ax, level) in enumerate(zip(row, levels)):
            before = loaded & (eps <= (levels[j - 1] if j else -1.0))
            new = loaded & (eps <= level) & ~before
            ax.scatter(x[before], z[before], s=3, color="0.6")
            ax.scatter(x[new], z[new], s=3, color=_COLORS[k % 5])
            ax.set_title(f"{rate:g} 1/s, {100 * level:g} %: {int((before | new).sum())}", fontsize=8)
            ax.set_aspect("equal")
        row[0].set_ylabel("z (mm)")
    for ax in axes[-1]:
        ax.set_xlabel("x (mm)")
    fig.suptitle(
        f"Broken bonds by axial strain ({strength} strengths, seed {groups[0][2][0]['seed']}; grey: broken "
        "at the previous level)",
        fontsize=9,
    )
    save_png(fig, run.path / f"breakage_positions_{strength}.png")


def _vtk(run, r) -> None:
    """Breakage points for ParaView: one vertex per broken bond, with strain, mode and time."""
    import meshio

    br = r["out"]["breaks"]
    pts = np.column_stack([br["x_m"], br["y_m"], br["z_m"]]) if len(br["x_m"]) else np.zeros((0, 3))
    cells = [("vertex", np.arange(len(pts)).reshape(-1, 1))]
    data = {k: np.asarray(br[k], float) for k in ("axial_strain", "mode", "time_s", "during_loading")}
    path = run.path / f"breaks_{_tag(r)}.vtu"
    tmp = path.with_name(f".{path.name}.tmp.vtu")
    meshio.write(tmp, meshio.Mesh(pts, cells, point_data=data), file_format="vtu")
    atomic_write_bytes(path, tmp.read_bytes())
    tmp.unlink()


def _peak_fit(run, summary, test) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    lab = summary["lab"]
    all_rates = sorted(summary["rates_1_s"])
    x = np.geomspace(min(all_rates) / 1.5, max(all_rates) * 1.5, 50)
    ax.loglog(
        x,
        lab["sigma0_pa"] / 1e6 * (x / lab["rate0_1_s"]) ** lab["exponent"],
        "k--",
        label=f"lab: {lab['sigma0_pa'] / 1e6:g} MPa (r/{lab['rate0_1_s']:g})^{lab['exponent']:g}",
    )
    for j, (strength, s) in enumerate(summary["by_strength"].items()):
        rates = [p["rate_1_s"] for p in s["per_rate"]]
        peaks = [p["peak_stress_pa"] / 1e6 for p in s["per_rate"]]
        ax.loglog(rates, peaks, "o", color=_COLORS[j], label=f"DEM, {strength}")
        fit = s["fit"]
        if fit["exponent"] is not None:
            ax.loglog(
                x,
                fit["sigma0_pa"] / 1e6 * (x / lab["rate0_1_s"]) ** fit["exponent"],
                "-",
                color=_COLORS[j],
                label=f"fit: {fit['sigma0_pa'] / 1e6:.3g} MPa, n = {fit['exponent']:.3f}",
            )
    ax.set_xlabel("axial strain rate (1/s)")
    ax.set_ylabel("peak stress (MPa)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save_png(fig, run.path / "peak_vs_rate.png")


def write_outputs(run, test, specimens, results, summary) -> None:
    """Everything the study reports, written atomically into the run directory."""
    _tables(run, results)
    for strength in sorted({r["strength"] for r in results}):
        _curves(run, results, strength, "axial_strain", "stress_strain", "axial strain (%)")
        _curves(
            run,
            results,
            strength,
            "axial_strain",
            "stress_radial_strain",
            "strain (%): axial (solid), radial (dashed)",
            mirror_radial=True,
        )
        _breakage(run, results, strength)
        _curves(
            run,
            results,
            strength,
            "axial_strain",
            "volumetric_strain",
            "axial strain (%)",
            y_key="volumetric_strain",
            y_scale=100.0,
            ylabel="volumetric strain (%), compression positive",
            title="Volumetric strain",
            zero_line=True,
        )
        _front_view(run, results, strength, test.final_strain)
    for r in results:
        _vtk(run, r)
    _peak_fit(run, summary, test)
    atomic_write_json(run.path / "summary.json", summary)
    atomic_write_text(run.path / "report.md", report_md(summary, test, specimens))
    first = summary["by_strength"][next(iter(summary["by_strength"]))]
    run.update(
        particle_count=summary["particles"],
        wall_time_s=summary["wall_time_s"],
        fitted_exponent=first["fit"]["exponent"],
    )
