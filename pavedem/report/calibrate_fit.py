"""Outputs of `calibrate fit`: best case file, trials table, convergence and fit figures, ranking, report."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pavedem.analysis.atomic import atomic_write_json, atomic_write_text, atomic_writer, save_png
from pavedem.calibration.space import apply_params
from pavedem.calibration.targets import objective_parts

__all__ = ["write_fit_outputs", "write_screen_outputs", "trials_frame"]

# x axis of the fit figure per target form: (key in a point's `where`, label, scale)
_X = {
    "peaks": ("rate_1_s", "strain rate (1/s)", 1.0),
    "curve": ("axial_strain", "axial strain (%)", 100.0),
    "dynmod": ("frequency_hz", "frequency (Hz)", 1.0),
    "load_displacement": ("roller_travel_m", "roller travel (mm)", 1e3),
}
_Y = {
    "peak_stress_pa": ("peak stress (MPa)", 1e-6),
    "axial_stress_pa": ("axial stress (MPa)", 1e-6),
    "dynamic_modulus_pa": ("|E*| (MPa)", 1e-6),
    "phase_angle_deg": ("phase angle (deg)", 1.0),
    "load_n": ("load (N)", 1.0),
}


def _write_csv(path, frame: pd.DataFrame) -> None:
    with atomic_writer(path) as tmp:
        frame.to_csv(tmp, index=False)


def trials_frame(search) -> pd.DataFrame:
    """One row per trial: number, phase, state, parameter values, objective, largest error, run, wall time."""
    rows = []
    for t in search.study.trials:
        a = t.user_attrs
        row = {"trial": t.number, "phase": a.get("phase"), "state": t.state.name}
        row.update({p.path: (a.get("values") or {}).get(p.path) for p in search.params})
        row.update(
            objective=t.value,
            max_abs_error=a.get("max_abs_error"),
            run=a.get("run"),
            status=a.get("status"),
            wall_s=a.get("wall_s"),
        )
        for i, v in enumerate(a.get("simulated") or []):
            row[f"simulated_{i}"] = v
        rows.append(row)
    return pd.DataFrame(rows)


def _convergence_png(frame: pd.DataFrame, path) -> None:
    from pavedem.report.figures import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    ok = frame[frame["state"] == "COMPLETE"]
    for phase, marker in (("start", "s"), ("explore", "o"), ("polish", "^")):
        sub = ok[ok["phase"] == phase]
        ax.plot(sub["trial"] + 1, 100 * sub["objective"], marker, label=phase, alpha=0.8)
    if len(ok):
        ax.step(ok["trial"] + 1, 100 * ok["objective"].cummin(), where="post", color="k", label="best so far")
        ax.set_yscale("log")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective: weighted RMS error (%)")
    ax.legend()
    ax.grid(alpha=0.3)
    save_png(fig, path)
    plt.close(fig)


def _fit_png(target, parts: dict, path, title: str) -> None:
    from pavedem.report.figures import pyplot

    plt = pyplot()
    quantities = list(dict.fromkeys(p.quantity for p in target.points))
    fig, axes = plt.subplots(1, len(quantities), figsize=(5.2 * len(quantities), 4.0), squeeze=False)
    xkey, xlabel, xs = _X[target.form]
    for ax, q in zip(axes[0], quantities):
        pts = [(p, part) for p, part in zip(target.points, parts["parts"]) if p.quantity == q]
        groups = {p.where.get("rate_1_s") if target.form == "curve" else p.where.get("ageing") for p, _ in pts}
        for g in sorted(groups, key=str):
            sel = [
                (p, part)
                for p, part in pts
                if (p.where.get("rate_1_s") if target.form == "curve" else p.where.get("ageing")) == g
            ]
            x = [p.where[xkey] * xs for p, _ in sel]
            tag = "" if g is None else f" ({g:g} 1/s)" if isinstance(g, float) else f" ({g})"
            ax.plot(x, [p.value * _Y[q][1] for p, _ in sel], "ko", mfc="none", label="target" + tag)
            ax.plot(x, [(part["simulated"] or np.nan) * _Y[q][1] for _, part in sel], "-x", label="best fit" + tag)
        if target.form in ("peaks", "dynmod"):
            ax.set_xscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(_Y[q][0])
        ax.set_ylim(bottom=0)  # errors read against the whole value, not a zoomed axis
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _ranking(search, sensitivity) -> list:
    """Parameter importance: optuna's PED-ANOVA over the trials (NumPy only; its fANOVA needs
    scikit-learn), and the polish's local sensitivity."""
    import warnings

    import optuna

    importance = {}
    try:
        if sum(t.state.name == "COMPLETE" for t in search.study.trials) >= 4:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                imp = optuna.importance.get_param_importances(
                    search.study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
                )
            importance = {search.params[int(k[1:])].path: float(v) for k, v in imp.items()}
    except (RuntimeError, ValueError, ImportError, ZeroDivisionError):  # too few distinct trials
        importance = {}
    rows = [
        {
            "parameter": p.path,
            "ped_anova_importance": importance.get(p.path),
            "local_sensitivity": None if sensitivity is None else sensitivity[i],
        }
        for i, p in enumerate(search.params)
    ]
    return sorted(
        rows,
        key=lambda r: (
            -(r["ped_anova_importance"] if r["ped_anova_importance"] is not None else (r["local_sensitivity"] or 0.0))
        ),
    )


def write_fit_outputs(run, fit, result: dict, wall_s: float) -> dict:
    """Write the fit's files in ``run.path``; returns the summary (also ``summary.json``)."""
    from pavedem.config import to_toml

    search, polish = result["search"], result["polish"]
    frame = trials_frame(search)
    _write_csv(run.path / "trials.csv", frame)
    best = search.best()
    summary = {
        "study": fit.study,
        "case": fit.case.name,
        "target": fit.target.source,
        "objective_kind": fit.objective,
        "parameters": [{"path": p.path, "lo": p.lo, "hi": p.hi, "log": p.log} for p in fit.params],
        "budget": fit.budget,
        "evaluations": search.n_trials(),
        "new_evaluations": search.new_runs,
        "stored_before": result["stored_before"],
        "failed_evaluations": int((frame["state"] == "FAIL").sum()) if len(frame) else 0,
        "explore_trials": fit.n_explore(),
        "polish": {k: v for k, v in polish.items() if k != "jacobian"},
        "polish_fd_step": fit.polish_fd_step(),
        # the steps the polish trials ran with (None: a trial stored before the step was recorded)
        "polish_fd_steps_used": search.polish_steps(),
        "stop_within_pct": None if fit.stop_within is None else round(100 * fit.stop_within, 9),
        "reached_trial": search.reached,
        "seeds": fit.seeds,
        "wall_time_s": round(wall_s, 1),
        "best": None,
        "evaluations_wall_s": round(float(pd.to_numeric(frame.get("wall_s"), errors="coerce").sum()), 1)
        if len(frame)
        else 0.0,
    }
    if best is not None:
        parts = objective_parts(fit.target, best.user_attrs["simulated"], fit.objective)
        values = best.user_attrs["values"]
        summary["best"] = {
            "trial": best.number,
            "values": values,
            "objective": parts["objective"],
            "max_abs_error": parts["max_abs_error"],
            "parts": parts["parts"],
            "run": best.user_attrs["run"],
        }
        case_doc = apply_params(fit.base_case(), values)
        header = (
            f"Written by pavedem calibrate fit: trial {best.number} of {search.n_trials()}, objective "
            f"{100 * parts['objective']:.2f} % (weighted RMS {fit.objective} error) against {fit.target.source}.\n"
            + "\n".join(
                f"{p.path} = {values[p.path]:.6g} (searched {p.lo:g} .. {p.hi:g}{', log' if p.log else ''})"
                for p in fit.params
            )
            + "\nRun it: pavedem run best_case.toml"
        )
        atomic_write_text(run.path / "best_case.toml", to_toml(case_doc, header))
        _fit_png(
            fit.target,
            parts,
            run.path / "fit.png",
            f"{fit.study}: best of {search.n_trials()} evaluations, objective {100 * parts['objective']:.2f} %",
        )
    _convergence_png(frame, run.path / "convergence.png")
    ranking = _ranking(search, result["sensitivity"])
    _write_csv(run.path / "ranking.csv", pd.DataFrame(ranking))
    summary["ranking"] = ranking
    atomic_write_text(run.path / "report.md", _report(fit, summary))
    atomic_write_json(run.path / "summary.json", summary)
    run.update(evaluations=summary["evaluations"], best_objective=(summary["best"] or {}).get("objective"))
    return summary


def _num(x, digits: int = 6) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}g}"


def _pct(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:+.2f} %"


def _search_line(s: dict) -> str:
    """How the search went and why it stopped."""
    if s["polish"]["stopped"] == "target":
        return (
            f"**Search**: stopped at trial {s['reached_trial']}, the first evaluation within {s['stop_within_pct']:g} % "
            f"of the lab at every target point (`--stop-within`; the case's own values go first when inside "
            f"the bounds), after {s['evaluations']} evaluation(s): the start and TPE trials up to {s['explore_trials']}, then "
            f"the least-squares polish (finite-difference step {_fd(s)} of each parameter's range)."
        )
    return (
        f"**Search**: the start and TPE trials up to {s['explore_trials']} evaluations (optuna; the case's own values first when inside the "
        f"bounds), then SciPy least squares (trf) with a batched finite-difference Jacobian (step {_fd(s)} of "
        f"each parameter's range): {s['polish']['stopped']} ({s['polish']['message']})."
    )


def _fd(s: dict) -> str:
    step = s.get("polish_fd_step")
    if step is None:
        return "n/a"
    other = [x for x in s.get("polish_fd_steps_used", [step]) if x != step]
    if not other:
        return f"{100 * step:g} %"
    said = ", ".join("not recorded" if x is None else f"{100 * x:g} %" for x in other)
    return f"{100 * step:g} %; earlier polish trials of this calibration: {said}"


def _report(fit, s: dict) -> str:
    lines = [f"# Calibration of {fit.case.name} ({fit.study}) against `{fit.target.source}`", ""]
    b = s["best"]
    if b is None:
        lines += ["No evaluation finished: nothing fitted. See `calibration.log` and `evaluations/*/run.log`.", ""]
    else:
        lines += [
            f"**Remaining error**: objective {100 * b['objective']:.2f} % (weighted RMS of the "
            f"{fit.objective} errors), largest single error {100 * b['max_abs_error']:.2f} %; "
            f"best trial {b['trial']} (`evaluations/{b['run']}/`).",
            f"**Runs**: {s['evaluations']} evaluations of the budget {s['budget']} ({s['new_evaluations']} run in this "
            f"invocation, {s['stored_before']} stored before), {s['failed_evaluations']} failed, each "
            f"{fit.seeds} specimen(s); {s['evaluations_wall_s']} s of evaluation wall time in all (summed over "
            f"the runs), {s['wall_time_s']} s wall in this invocation.",
            _search_line(s),
            "",
            "| parameter | best | searched |",
            "|---|---|---|",
        ]
        lines += [
            f"| `{p['path']}` | {b['values'][p['path']]:.6g} | {p['lo']:g} .. {p['hi']:g}{' (log)' if p['log'] else ''} |"
            for p in s["parameters"]
        ]
        lines += ["", "| point | lab | best fit | error | share of objective^2 |", "|---|---|---|---|---|"]
        lines += [
            f"| {p['point']} | {p['lab']:.6g} | {_num(p['simulated'])} | {_pct(p['error'])} "
            f"| {100 * p['share_of_objective']:.1f} % |"
            for p in b["parts"]
        ]
    lines += [
        "",
        "## Parameter ranking",
        "",
        "PED-ANOVA importance (optuna, over all trials) and local sensitivity |dr/du| at the polish's last "
        "point (u: the parameter's range mapped to 0..1).",
        "",
        "| parameter | PED-ANOVA | local |",
        "|---|---|---|",
    ]
    lines += [
        f"| `{r['parameter']}` | {_num(r['ped_anova_importance'], 3)} | {_num(r['local_sensitivity'], 4)} |"
        for r in s["ranking"]
    ]
    lines += [
        "",
        "Files: `best_case.toml` (ready for `pavedem run`), `trials.csv`, `convergence.png`, `fit.png`, "
        "`ranking.csv`, `summary.json`, `trials.journal` (optuna's journal: rerunning the same command "
        "continues from it), `evaluations/trial-NNNN/seed-S/` (each a normal run directory).",
        "",
    ]
    return "\n".join(lines)


def write_screen_outputs(run, fit, result: dict, wall_s: float) -> dict:
    """Morris screening: ``screening.csv`` (the runs), ``ranking.csv``, ``report.md``, ``summary.json``."""
    _write_csv(run.path / "screening.csv", pd.DataFrame(result["runs"]))
    _write_csv(run.path / "ranking.csv", pd.DataFrame(result["ranking"]))
    summary = {
        "study": fit.study,
        "case": fit.case.name,
        "target": fit.target.source,
        "method": "morris",
        "trajectories": result["trajectories"],
        "evaluations": len(result["runs"]),
        "new_evaluations": result["new_runs"],
        "ranking": result["ranking"],
        "wall_time_s": round(wall_s, 1),
    }
    lines = [
        f"# Screening of {fit.case.name} ({fit.study}) against `{fit.target.source}`",
        "",
        f"Morris elementary effects (SALib), {result['trajectories']} trajectories, {len(result['runs'])} runs; "
        "mu* is the mean absolute elementary effect: the change of the objective per unit of a parameter's "
        "range (steps of 2/3 of the range on a 4-level grid); sigma large against mu*: interactions or "
        "non-linearity.",
        "",
        "| rank | parameter | mu* | sigma | mu* 95 % conf. |",
        "|---|---|---|---|---|",
    ]
    lines += [
        f"| {i + 1} | `{r['parameter']}` | {r['mu_star']:.4g} | {r['sigma']:.4g} | {r['mu_star_conf']:.4g} |"
        for i, r in enumerate(result["ranking"])
    ]
    atomic_write_text(run.path / "report.md", "\n".join(lines) + "\n")
    atomic_write_json(run.path / "summary.json", summary)
    return summary
