"""Straight-line fits with R^2 and confidence intervals; DFOS (OFDR) strain calibration and correction."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd
from scipy import stats

from pavedem.analysis.tables import builtin_table, read_csv_table
from pavedem.errors import InputError

__all__ = [
    "LineFit",
    "linear_fit",
    "DfosCalibration",
    "read_calibration_table",
    "builtin_calibration_table",
    "calibrate_dfos",
    "format_calibration",
    "shift_to_strain",
]


@dataclass(frozen=True)
class LineFit:
    """Least-squares line ``y = slope x + intercept`` (intercept 0 when through the origin).

    ``r2`` is always ``1 - SS_res / sum (y - mean y)^2`` (the centred form), so the fits
    through the origin and with an intercept are compared on the same scale; the uncentred
    form that some packages report for through-origin fits is near 1 for almost any data.
    ``slope_ci`` is the two-sided confidence interval of the slope from Student's t with
    ``n - p`` degrees of freedom (p = 1 or 2 parameters).
    """

    slope: float
    intercept: float
    r2: float
    n: int
    through_origin: bool
    slope_stderr: float
    slope_ci: tuple
    confidence: float

    def to_dict(self) -> dict:
        d = asdict(self)
        d["slope_ci"] = list(self.slope_ci)
        return d


def linear_fit(x, y, through_origin: bool = False, confidence: float = 0.95) -> LineFit:
    """Ordinary least squares of y on x.

    Through the origin: ``slope = sum(x y) / sum(x^2)``, ``var(slope) = s^2 / sum(x^2)`` with
    ``s^2 = SS_res / (n - 1)``. With an intercept: ``slope = S_xy / S_xx``, ``var(slope) =
    s^2 / S_xx`` with ``s^2 = SS_res / (n - 2)`` (Montgomery & Runger, *Applied Statistics and
    Probability for Engineers*, ch. 11).

    Parameters
    ----------
    x, y : array_like
        Equal-length 1-D samples.
    through_origin : bool
        Fit ``y = slope x`` when True.
    confidence : float
        Level of the slope's confidence interval (0 < confidence < 1).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = len(x)
    n_par = 1 if through_origin else 2
    if n != len(y) or n < n_par + 1:
        raise InputError("fit data", f"{n} x and {len(y)} y values", f"equal lengths of at least {n_par + 1}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError("fit data", "NaN or infinity", "finite numbers")
    if through_origin:
        sxx = float(np.sum(x * x))
        if sxx == 0:
            raise InputError("fit data x", "all zero", "some non-zero x")
        slope, intercept = float(np.sum(x * y) / sxx), 0.0
    else:
        sxx = float(np.sum((x - x.mean()) ** 2))
        if sxx == 0:
            raise InputError("fit data x", "all equal", "at least two distinct x")
        slope = float(np.sum((x - x.mean()) * (y - y.mean())) / sxx)
        intercept = float(y.mean() - slope * x.mean())
    resid = y - (slope * x + intercept)
    ss_res = float(np.sum(resid**2))
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
    dof = n - n_par
    stderr = float(np.sqrt(ss_res / dof / sxx))
    half = float(stats.t.ppf(0.5 + confidence / 2, dof)) * stderr
    return LineFit(slope, intercept, r2, n, through_origin, stderr, (slope - half, slope + half), confidence)


@dataclass
class DfosCalibration:
    """Strain coefficient of an OFDR sensor from a tensile calibration.

    The shift is fitted against the imposed strain (``shift_ghz = s * strain_ue [+ b]``):
    the imposed strain is the controlled quantity and the measured shift carries the
    scatter, so least squares go on the shift. The coefficient is ``1 / s`` in microstrain
    per GHz, so that ``strain_ue = coefficient * shift_ghz``. The primary fit passes through
    the origin (zero strain gives zero shift by the definition of the shift against the
    unstrained reference scan); the fit with an intercept is given for comparison, its
    intercept showing any offset of the test. The mean coefficient is the mean of the
    per-test coefficients (as in the DFOS study), with their sample standard deviation.
    """

    tests: list
    per_test: list
    mean_ue_per_ghz: float
    std_ue_per_ghz: float
    mean_with_intercept_ue_per_ghz: float
    pooled: dict
    mean_ci95_ue_per_ghz: list | None = None

    def to_json_dict(self) -> dict:
        return {
            "fit": "shift_ghz = s * strain_ue by least squares (through the origin; with an intercept "
            "for comparison); coefficient_ue_per_ghz = 1 / s; strain_ue = coefficient * shift_ghz",
            "coefficient_ue_per_ghz": self.mean_ue_per_ghz,
            "coefficient_std_ue_per_ghz": self.std_ue_per_ghz,
            "coefficient_ci95_ue_per_ghz": self.mean_ci95_ue_per_ghz,
            "coefficient_with_intercept_ue_per_ghz": self.mean_with_intercept_ue_per_ghz,
            "tests": self.per_test,
            "pooled": self.pooled,
        }


def _read_numeric(df: pd.DataFrame, what: str) -> pd.DataFrame:
    num = df.apply(pd.to_numeric, errors="coerce")
    bad = num.isna() & df.notna()
    if bad.any().any():
        col = bad.any().idxmax()
        row = int(bad[col].to_numpy().argmax())
        raise InputError(f"{what} column {col}", df[col].iloc[row], f"a number (row {row + 1})")
    return num


def read_calibration_table(path) -> pd.DataFrame:
    """Read a calibration CSV: first column the imposed strain (microstrain), then one shift
    column (GHz) per test. InputError when the table does not fit."""
    df = read_csv_table(path, "calibration table", "imposed strain then shift columns")
    return _check_calibration_table(df)


def _check_calibration_table(df: pd.DataFrame) -> pd.DataFrame:
    if df.shape[1] < 2:
        raise InputError(
            "calibration table columns",
            list(df.columns),
            "the imposed strain (microstrain) then one shift column (GHz) per test",
        )
    if len(df) < 3:
        raise InputError("calibration table rows", len(df), "at least 3 strain steps")
    num = _read_numeric(df, "calibration")
    if num.isna().any().any():
        col = num.isna().any().idxmax()
        raise InputError(f"calibration column {col}", "empty cell", "a number in every row")
    if (num.iloc[:, 0] == 0).all():
        raise InputError(f"calibration column {df.columns[0]}", "all zero", "imposed strains, not all zero")
    return num


def builtin_calibration_table() -> pd.DataFrame:
    """The DFOS study's calibration table (case file dfos-4pb), shipped as package data."""
    return _check_calibration_table(builtin_table("dfos_calibration.csv"))


def calibrate_dfos(table: pd.DataFrame) -> DfosCalibration:
    """Fit the strain coefficient (microstrain per GHz) per test and their mean; see
    :class:`DfosCalibration` for the fit and why."""
    strain = table.iloc[:, 0].to_numpy(dtype=float)
    tests = [str(c) for c in table.columns[1:]]
    per_test, k0, k1 = [], [], []
    for t in tests:
        shift = table[t].to_numpy(dtype=float)
        with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused just below, by name
            f0 = linear_fit(strain, shift, through_origin=True)
            f1 = linear_fit(strain, shift, through_origin=False)
        if f0.slope == 0 or f1.slope == 0:
            raise InputError(f"calibration column {t}", "no shift", "a shift that changes with strain")
        fitted = (f0.slope, f1.slope, f1.intercept, f0.r2, f1.r2)
        if not all(np.isfinite(fitted)):  # values near the float limit overflow in the sums of the fit
            raise InputError(f"calibration column {t}", "overflow", "strains and shifts of a size whose fit is finite")
        k0.append(1.0 / f0.slope)
        k1.append(1.0 / f1.slope)
        per_test.append(
            {
                "test": t,
                "coefficient_ue_per_ghz": k0[-1],
                "r2": f0.r2,
                "slope_ghz_per_ue": f0.slope,
                "coefficient_with_intercept_ue_per_ghz": k1[-1],
                "intercept_ghz": f1.intercept,
                "r2_with_intercept": f1.r2,
            }
        )
    pooled_x = np.tile(strain, len(tests))
    pooled_y = np.concatenate([table[t].to_numpy(dtype=float) for t in tests])
    pf = linear_fit(pooled_x, pooled_y, through_origin=True)
    pooled = {"coefficient_ue_per_ghz": 1.0 / pf.slope, "r2": pf.r2, "n": pf.n}
    std = float(np.std(k0, ddof=1)) if len(k0) > 1 else float("nan")
    mean, ci = float(np.mean(k0)), None
    if len(k0) > 1:  # Student t interval of the mean of the per-test coefficients
        half = float(stats.t.ppf(0.975, len(k0) - 1)) * std / np.sqrt(len(k0))
        ci = [mean - half, mean + half]
    return DfosCalibration(tests, per_test, mean, std, float(np.mean(k1)), pooled, ci)


def format_calibration(cal: DfosCalibration) -> str:
    """Plain-text table of the per-test coefficients and their mean."""
    lines = [
        "DFOS strain coefficient: shift_ghz = s * strain_ue fitted per test, coefficient = 1/s",
        f"{'test':<14} {'ue/GHz (origin)':>16} {'R^2':>8} {'ue/GHz (intercept)':>19} {'intercept GHz':>14} {'R^2':>8}",
    ]
    for r in cal.per_test:
        lines.append(
            f"{r['test']:<14.14} {r['coefficient_ue_per_ghz']:>16.4f} {r['r2']:>8.5f} "
            f"{r['coefficient_with_intercept_ue_per_ghz']:>19.4f} {r['intercept_ghz']:>14.4f} "
            f"{r['r2_with_intercept']:>8.5f}"
        )
    lines.append(f"{'mean':<14} {cal.mean_ue_per_ghz:>16.4f} {'':>8} {cal.mean_with_intercept_ue_per_ghz:>19.4f}")
    ci = cal.mean_ci95_ue_per_ghz
    if ci:
        lines.append(
            f"95 % interval of the mean (Student t, {len(cal.per_test) - 1} df): {ci[0]:.4f} to {ci[1]:.4f} ue/GHz"
        )
    lines.append(
        f"std of the per-test coefficients: {cal.std_ue_per_ghz:.4f} ue/GHz; "
        f"pooled fit through the origin: {cal.pooled['coefficient_ue_per_ghz']:.4f} ue/GHz "
        f"(R^2 {cal.pooled['r2']:.5f})"
    )
    lines.append(
        "use: strain_ue = coefficient_ue_per_ghz * shift_ghz (pavedem dfos correct --coefficient-ue-per-ghz X)"
    )
    return "\n".join(lines)


def shift_to_strain(
    df: pd.DataFrame,
    coefficient_ue_per_ghz: float,
    correction_factor: float | None = None,
    columns: list[str] | None = None,
    names: dict | None = None,
) -> pd.DataFrame:
    """Convert OFDR frequency-shift columns (GHz) to strain and optionally correct it.

    ``strain_ue = coefficient_ue_per_ghz * shift_ghz``; with a strain correction coefficient C
    (reference strain = C x DFOS strain, the DFOS study's definition) also
    ``corrected_ue = C * strain_ue``. For a shift column ``X_ghz`` (or ``X``) the new
    columns are ``X_ue`` and ``X_corrected_ue``; other columns are kept as they are.

    Parameters
    ----------
    df : pandas.DataFrame
        The OFDR table.
    coefficient_ue_per_ghz : float
        Strain coefficient from :func:`calibrate_dfos` (microstrain per GHz, non-zero).
    correction_factor : float, optional
        Strain correction coefficient C (> 0).
    columns : list of str, optional
        Shift columns; default: every column whose name ends in ``_ghz``, or else every
        column but the first (taken as the position).
    names : dict, optional
        How the messages name the arguments (e.g. the command-line flags): keys
        ``coefficient_ue_per_ghz``, ``correction_factor``, ``columns``.
    """
    field = {
        "coefficient_ue_per_ghz": "coefficient_ue_per_ghz",
        "correction_factor": "correction_factor",
        "columns": "shift columns",
        **(names or {}),
    }
    if not np.isfinite(coefficient_ue_per_ghz) or coefficient_ue_per_ghz == 0:
        raise InputError(field["coefficient_ue_per_ghz"], coefficient_ue_per_ghz, "a finite non-zero number")
    if correction_factor is not None and not (np.isfinite(correction_factor) and correction_factor > 0):
        raise InputError(field["correction_factor"], correction_factor, "a finite number > 0")
    table_columns = [str(c) for c in df.columns]
    if columns is None:
        columns = [c for c in table_columns[1:] if c.lower().endswith("_ghz")] or table_columns[1:]
    twice = sorted({c for c in columns if columns.count(c) > 1})
    if twice:
        raise InputError(field["columns"], twice[0], "each shift column once")
    missing = [c for c in columns if c not in table_columns]
    if missing or not columns:
        raise InputError(field["columns"], missing or columns, f"columns of the table: {', '.join(table_columns)}")
    if table_columns[0] in columns:
        raise InputError(
            field["columns"],
            table_columns[0],
            f"shift columns, not the position column (the first): {table_columns[1:]}",
        )
    num = _read_numeric(df[columns], "shift")
    bad = ~np.isfinite(num.to_numpy(dtype=float))  # empty cells and infinities (text is refused above)
    if bad.any():
        row, k = (int(v[0]) for v in np.nonzero(bad))
        cell = df[columns[k]].iloc[row]
        cell = "" if pd.isna(cell) else cell if isinstance(cell, str) else float(cell)
        raise InputError(f"shift column {columns[k]}", cell, f"a finite number (row {row + 1})")
    out = df.copy()
    for c in columns:
        base = c[:-4] if c.lower().endswith("_ghz") else c
        for new in (f"{base}_ue", f"{base}_corrected_ue"):
            if new in table_columns:
                raise InputError("shift column", c, f"a table without a column {new} already")
        out[f"{base}_ue"] = coefficient_ue_per_ghz * num[c]
        if correction_factor is not None:
            out[f"{base}_corrected_ue"] = correction_factor * out[f"{base}_ue"]
    return out
