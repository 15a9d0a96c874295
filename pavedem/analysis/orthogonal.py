"""ANOVA and range analysis of an orthogonal (or any main-effects) experiment table."""

from __future__ import annotations

import itertools
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from pavedem.analysis.atomic import atomic_write_json, atomic_writer, save_png
from pavedem.analysis.tables import read_csv_table
from pavedem.errors import InputError

__all__ = [
    "OrthogonalAnalysis",
    "read_table",
    "check_table",
    "anova",
    "range_analysis",
    "analyze_orthogonal",
    "format_analysis",
    "plot_main_effects",
    "write_analysis",
    "significance_stars",
    "default_factors",
    "BOOKKEEPING",
]


@dataclass
class OrthogonalAnalysis:
    """Result of :func:`analyze_orthogonal`.

    Attributes
    ----------
    response : str
    factors : list of str
    anova : pandas.DataFrame
        Rows per factor, then ``residual`` and ``total``; columns ``source, SS, df, MS, F, p,
        significance``.
    levels : pandas.DataFrame
        Range analysis per factor level: ``factor, level, n, K, K_avg``.
    ranges : pandas.DataFrame
        Per factor: ``factor, R, rank`` (rank 1 = largest range R).
    r2 : float
        R^2 of the OLS main-effects fit, 1 - SS_residual / SS_total.
    balanced : bool
        Whether every pair of factors shows every level pair equally often.
    notes : list of str
    """

    response: str
    factors: list
    anova: pd.DataFrame
    levels: pd.DataFrame
    ranges: pd.DataFrame
    r2: float
    balanced: bool
    notes: list = field(default_factory=list)

    def to_json_dict(self) -> dict:
        """JSON-ready form (NaN becomes null when written)."""
        return {
            "response": self.response,
            "factors": list(self.factors),
            "r2": self.r2,
            "balanced": self.balanced,
            "anova": self.anova.to_dict(orient="records"),
            "range_levels": self.levels.to_dict(orient="records"),
            "ranges": self.ranges.to_dict(orient="records"),
            "notes": list(self.notes),
        }


def read_table(path) -> pd.DataFrame:
    """Read an experiment table (CSV); InputError when it is missing or not a table."""
    return read_csv_table(path, "table", "a CSV table of factor columns and a response column")


# Bookkeeping columns of a batch results table (pavedem.batch.collect), never factors by default.
BOOKKEEPING = ("run", "seed", "status", "attempts", "wall_s", "input_hash", "error")


def default_factors(df: pd.DataFrame, response: str) -> tuple[list, list]:
    """Default factor columns and the columns left out.

    Every column but the response, except the bookkeeping columns of a batch table
    (:data:`BOOKKEEPING`) and columns whose values are all distinct (a measured quantity, not a
    factor: as a factor it would use up every degree of freedom).
    """
    factors, left_out = [], []
    for c in (str(c) for c in df.columns):
        if c == response:
            continue
        if c in BOOKKEEPING or df[c].nunique() == len(df):
            left_out.append(c)
        else:
            factors.append(c)
    return factors, left_out


def check_table(df: pd.DataFrame, response: str, factors: list[str] | None = None) -> tuple:
    """Validate the response and factor columns; returns ``(y, factors)``.

    Default factors: see :func:`default_factors`.
    """
    columns = [str(c) for c in df.columns]
    if response not in columns:
        raise InputError("response", response, f"a column of the table: {', '.join(columns)}")
    y = pd.to_numeric(df[response], errors="coerce")
    bad = df[response][y.isna()]
    if len(bad):
        raise InputError("response", response, f"numbers in every row (row {bad.index[0] + 1} holds {bad.iloc[0]!r})")
    bad = df[response][~np.isfinite(y)]  # inf or -inf: no sum of squares is defined
    if len(bad):
        raise InputError(
            "response", response, f"finite numbers in every row (row {bad.index[0] + 1} holds {float(bad.iloc[0])!r})"
        )
    if factors is None:
        factors = default_factors(df, response)[0]
    factors = list(factors)
    missing = [f for f in factors if f not in columns]
    if missing:
        raise InputError("factors", missing, f"columns of the table: {', '.join(columns)}")
    if not factors:
        raise InputError("factors", factors, "at least one factor column")
    if response in factors or len(set(factors)) != len(factors):
        raise InputError("factors", factors, "distinct columns other than the response")
    for f in factors:
        if df[f].isna().any():
            raise InputError(f"factor {f}", "empty cell", "a level in every row")
        if df[f].nunique() < 2:
            raise InputError(f"factor {f}", df[f].iloc[0], "at least two distinct levels")
    if len(df) < 3:
        raise InputError("table", f"{len(df)} rows", "at least 3 runs")
    return y.to_numpy(dtype=float), factors


def _levels(series: pd.Series) -> list:
    """Levels in a stable order: sorted when they all sort, else in order of appearance."""
    values = list(dict.fromkeys(series.tolist()))
    try:
        return sorted(values)
    except TypeError:
        return values


def significance_stars(p: float) -> str:
    """``"**"`` for p < 0.01, ``"*"`` for p < 0.05, else ``""`` (NaN gives ``""``)."""
    if not np.isfinite(p):
        return ""
    return "**" if p < 0.01 else "*" if p < 0.05 else ""


def _is_balanced(df: pd.DataFrame, factors: list[str]) -> bool:
    for f in factors:
        if df[f].value_counts().nunique() != 1:
            return False
    for a, b in itertools.combinations(factors, 2):
        counts = pd.crosstab(df[a], df[b])
        if counts.to_numpy().min() == 0 or len(np.unique(counts.to_numpy())) != 1:
            return False
    return True


def _fit(df: pd.DataFrame, y: np.ndarray, factors: list[str], drop: int | None = None):
    """OLS of ``y`` on the factors as categorical terms (factor ``drop`` left out).

    The columns are renamed ``f0, f1, ...`` (levels as integer codes), so any column name and
    any level type works in the formula.
    """
    from statsmodels.formula.api import ols

    data = pd.DataFrame({"y": y, **{f"f{i}": pd.factorize(df[f])[0] for i, f in enumerate(factors)}})
    terms = [f"C(f{i})" for i in range(len(factors)) if i != drop]
    return ols("y ~ " + (" + ".join(terms) or "1"), data=data).fit()


def anova(df: pd.DataFrame, y: np.ndarray, factors: list[str]) -> tuple[pd.DataFrame, float]:
    """Main-effects ANOVA: type II sums of squares of an OLS fit with the factors as categorical terms.

    ``SS_f`` is the rise of the residual sum of squares when factor f leaves the model (each
    factor adjusted for the others), ``df_f = levels - 1``, ``MS = SS/df``; ``SS_residual`` and
    ``df_residual = n - rank`` of the full model; ``F = MS_f / MS_residual``, p = upper tail of
    F(df_f, df_residual); R^2 of the OLS fit. On an orthogonal (balanced) table these are the
    additive sums of squares of the case file's method (the DFOS study's Table 10,
    ``SS_f = sum_levels n_l (mean_l - mean)^2``; Montgomery, *Design and Analysis of
    Experiments*, ch. 5); on an unbalanced one they do not add up to the total.

    Returns
    -------
    (pandas.DataFrame, float)
        The table (rows per factor, ``residual``, ``total``) and R^2.
    """
    # statsmodels (type II anova_lm) instead of the sums over level means of the case file's
    # method: those are wrong on unbalanced tables (a batch with failed runs).
    from statsmodels.stats.anova import anova_lm

    with warnings.catch_warnings():
        # degenerate designs (saturated, confounded, constant response) are handled below
        warnings.simplefilter("ignore")
        fit = _fit(df, y, factors)
        ss_total = float(fit.centered_tss)
        # round-off of the least-squares solve: sums of squares below this are zero
        tiny = 1e-12 * max(ss_total, 1e-12 * float(np.dot(y, y)), 1e-300)

        def snap(ss) -> float:
            return 0.0 if abs(ss) < tiny else float(ss)

        ss_total, ss_res, df_res = snap(ss_total), snap(fit.ssr), int(fit.df_resid)
        ms_res = ss_res / df_res if df_res > 0 else float("nan")
        nan = float("nan")
        dofs = [int(df[f].nunique()) - 1 for f in factors]
        if df_res > 0:
            ref = anova_lm(fit, typ=2)
            terms = [f"C(f{i})" for i in range(len(factors))]
            ss = ref.loc[terms, "sum_sq"].tolist()
            tests = list(zip(ref.loc[terms, "F"], ref.loc[terms, "PR(>F)"]))
        else:
            # saturated: anova_lm needs a residual variance; the type II SS by their definition
            ss = [_fit(df, y, factors, drop=i).ssr - fit.ssr for i in range(len(factors))]
            tests = [(nan, nan)] * len(factors)
    # confounded factors (the fit's rank is short of 1 + sum df_f): no meaningful F test
    testable = df_res > 0 and ms_res > 0 and df_res == len(y) - 1 - sum(dofs)
    rows = []
    for f, s, dof, (F, p) in zip(factors, map(snap, ss), dofs, tests):
        F, p = (float(F), float(p)) if testable else (nan, nan)
        rows.append(
            {"source": f, "SS": s, "df": dof, "MS": s / dof, "F": F, "p": p, "significance": significance_stars(p)}
        )
    rows.append(
        {"source": "residual", "SS": ss_res, "df": df_res, "MS": ms_res, "F": nan, "p": nan, "significance": ""}
    )
    rows.append(
        {"source": "total", "SS": ss_total, "df": len(y) - 1, "MS": nan, "F": nan, "p": nan, "significance": ""}
    )
    r2 = float(fit.rsquared) if ss_total > 0 else nan
    return pd.DataFrame(rows, columns=["source", "SS", "df", "MS", "F", "p", "significance"]), r2


def range_analysis(df: pd.DataFrame, y: np.ndarray, factors: list[str]) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Range analysis: K (sum of results at a level), K_avg = K / n, R = max - min K_avg.

    Returns the per-level table ``factor, level, n, K, K_avg`` and the per-factor table
    ``factor, R, rank`` (rank 1 = the largest R, the most influential factor).
    """
    level_rows, range_rows = [], []
    ys = pd.Series(y)
    for f in factors:
        col = df[f].to_numpy()
        avgs = []
        for level in _levels(df[f]):
            sel = ys[col == level]
            level_rows.append(
                {"factor": f, "level": level, "n": int(len(sel)), "K": float(sel.sum()), "K_avg": float(sel.mean())}
            )
            avgs.append(float(sel.mean()))
        range_rows.append({"factor": f, "R": max(avgs) - min(avgs)})
    ranges = pd.DataFrame(range_rows)
    ranges["rank"] = ranges["R"].rank(ascending=False, method="min").astype(int)
    return pd.DataFrame(level_rows), ranges.sort_values("rank", kind="stable").reset_index(drop=True)


def analyze_orthogonal(df: pd.DataFrame, response: str, factors: list[str] | None = None) -> OrthogonalAnalysis:
    """Validate the table, then run the ANOVA and the range analysis."""
    factors_given = factors
    y, factors = check_table(df, response, factors)
    table, r2 = anova(df, y, factors)
    levels, ranges = range_analysis(df, y, factors)
    balanced = _is_balanced(df, factors)
    notes = []
    if factors_given is None:
        left_out = default_factors(df, response)[1]
        if left_out:
            notes.append("columns not taken as factors: " + ", ".join(left_out) + " (pass --factors to choose)")
    if not balanced:
        notes.append(
            "the factors are not balanced (some level pairs occur more often than others): "
            "the factor sums of squares are type II (each factor adjusted for the others) "
            "and do not add up to the total"
        )
    df_res = int(table.loc[table.source == "residual", "df"].iloc[0])
    if df_res > len(y) - 1 - int(table["df"].iloc[: len(factors)].sum()):
        notes.append(
            "some factors are confounded (the table cannot separate their effects): "
            "their sums of squares are not meaningful and F and p are left undefined"
        )
    if df_res <= 0:
        notes.append("no residual degrees of freedom (the design is saturated): F and p are undefined")
    return OrthogonalAnalysis(response, factors, table, levels, ranges, r2, balanced, notes)


def _fmt(v, width: int, spec: str = ".5g") -> str:
    """``v`` right-aligned in ``width`` characters; NaN as "-", floats in ``spec``."""
    if isinstance(v, (float, np.floating)):
        text = format(v, spec) if np.isfinite(v) else "-"
    else:
        text = str(v)
    return text.rjust(width)


def format_analysis(result: OrthogonalAnalysis) -> str:
    """The ANOVA and range tables as plain text."""
    out = [
        f"ANOVA of {result.response} (main effects)",
        f"{'source':<20} {'SS':>12} {'df':>4} {'MS':>12} {'F':>9} {'p':>9}  sig",
    ]
    for r in result.anova.itertuples(index=False):
        out.append(
            f"{r.source:<20.20} {_fmt(r.SS, 12)} {r.df:>4d} {_fmt(r.MS, 12)} "
            f"{_fmt(r.F, 9, '.4g')} {_fmt(r.p, 9, '.4f')}  {r.significance}"
        )
    out.append(f"R^2 = {result.r2:.4f}   (* p < 0.05, ** p < 0.01)")
    out.append("")
    out.append(f"Range analysis of {result.response}")
    out.append(f"{'factor':<20} {'level':>12} {'n':>3} {'K':>12} {'K_avg':>12}")
    for r in result.levels.itertuples(index=False):
        out.append(f"{r.factor:<20.20} {_fmt(r.level, 12, 'g')} {r.n:>3d} {r.K:>12.5g} {r.K_avg:>12.5g}")
    out.append(f"{'factor':<20} {'R':>12} {'rank':>5}")
    for r in result.ranges.itertuples(index=False):
        out.append(f"{r.factor:<20.20} {r.R:>12.5g} {r.rank:>5d}")
    out.append("ranking: " + " > ".join(result.ranges["factor"]))
    out.extend(f"note: {n}" for n in result.notes)
    return "\n".join(out)


def plot_main_effects(result: OrthogonalAnalysis, path) -> Path:
    """Main-effects plot (K_avg against level, one panel per factor) written as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(result.factors)
    fig, axes = plt.subplots(1, n, figsize=(3.2 * n + 0.6, 3.4), sharey=True, squeeze=False)
    grand = float(
        result.levels.loc[result.levels.factor == result.factors[0], "K"].sum()
        / result.levels.loc[result.levels.factor == result.factors[0], "n"].sum()
    )
    for ax, f in zip(axes[0], result.factors):
        sub = result.levels[result.levels.factor == f]
        x = np.arange(len(sub))
        ax.plot(x, sub["K_avg"], "o-", color="tab:blue")
        ax.axhline(grand, color="0.6", ls="--", lw=0.8)
        ax.set_xticks(x, [f"{v:g}" if isinstance(v, (int, float, np.number)) else str(v) for v in sub["level"]])
        r = float(result.ranges.loc[result.ranges.factor == f, "R"].iloc[0])
        ax.set_title(f"{f}\nR = {r:.4g}", fontsize=9)
        ax.set_xlabel("level")
    axes[0][0].set_ylabel(f"mean {result.response}")
    fig.suptitle(f"Main effects on {result.response} (dashed: grand mean)", fontsize=10)
    fig.tight_layout()
    return save_png(fig, path)


def write_analysis(result: OrthogonalAnalysis, out_dir) -> dict:
    """Write ``anova.csv``, ``range_levels.csv``, ``ranges.csv``, ``analysis.json`` and
    ``main_effects.png`` into ``out_dir``; returns name -> path."""
    out_dir = Path(out_dir)
    paths = {}
    for name, frame in (("anova", result.anova), ("range_levels", result.levels), ("ranges", result.ranges)):
        with atomic_writer(out_dir / f"{name}.csv") as tmp:
            frame.to_csv(tmp, index=False)
        paths[name] = out_dir / f"{name}.csv"
    paths["json"] = atomic_write_json(out_dir / "analysis.json", result.to_json_dict())
    paths["plot"] = plot_main_effects(result, out_dir / "main_effects.png")
    return paths
