"""Meso-parameters of Yi et al. (2021): Burgers macro to contact conversion and inversion of calibration lines."""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from pavedem.analysis.tables import builtin_table, read_csv_table
from pavedem.errors import InputError

__all__ = [
    "AGEING_STATES",
    "BURGERS_COLUMNS",
    "BurgersMacro",
    "BurgersMeso",
    "geometry_factor_m",
    "specimen_geometry_factor",
    "tangential_from_normal",
    "burgers_macro_to_meso",
    "builtin_burgers_macro",
    "builtin_paper_meso",
    "read_burgers_macro",
    "compare_with_paper",
    "CalibrationLine",
    "paper_lines",
    "read_lines",
    "invert_lines",
    "builtin_lab_moduli",
    "builtin_bond_strengths",
    "builtin_dynamic_modulus",
]

AGEING_STATES = ("none", "2d", "5d", "8d")
# Table columns of the Burgers parameters: Maxwell spring, Maxwell dashpot, Kelvin spring, Kelvin dashpot.
BURGERS_COLUMNS = ("e1_pa", "eta1_pa_s", "e2_pa", "eta2_pa_s")


def _check_ageing(ageing: str) -> str:
    if ageing not in AGEING_STATES:
        raise InputError("--ageing", ageing, "one of " + ", ".join(AGEING_STATES))
    return ageing


def _positive(field: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise InputError(field, value, "a positive number") from exc
    if not (math.isfinite(v) and v > 0):
        raise InputError(field, value, "a positive finite number")
    return v


@dataclass(frozen=True)
class BurgersMacro:
    """Burgers parameters of a continuum (the mastic): Maxwell E1 (Pa), eta1 (Pa s), Kelvin E2, eta2."""

    e1_pa: float
    eta1_pa_s: float
    e2_pa: float
    eta2_pa_s: float

    def __post_init__(self):
        for name in BURGERS_COLUMNS:
            _positive(name, getattr(self, name))

    def values(self) -> np.ndarray:
        return np.array([getattr(self, c) for c in BURGERS_COLUMNS])


@dataclass(frozen=True)
class BurgersMeso:
    """Contact Burgers parameters: springs in N/m, dashpots in N s/m, normal and tangential.

    ``km``/``cm`` the Maxwell spring and dashpot, ``kk``/``ck`` the Kelvin ones; the ``s``
    suffix marks the tangential direction. ``t_m`` is the geometry factor A/L used and
    ``poisson`` the ratio of the tangential split.
    """

    km_n_m: float
    cm_ns_m: float
    kk_n_m: float
    ck_ns_m: float
    kms_n_m: float
    cms_ns_m: float
    kks_n_m: float
    cks_ns_m: float
    t_m: float
    poisson: float

    def to_dict(self) -> dict:
        return asdict(self)


def geometry_factor_m(radius1_m, radius2_m=None) -> np.ndarray:
    """Geometry factor t = A / L of ball-ball contacts (m), PFC's effective-modulus form.

    ``A = pi min(r1, r2)^2`` and ``L = r1 + r2`` (Potyondy & Cundall 2004; Yi et al. 2021
    Eqs. 1-8 write the contact stiffness as ``K = E A / L = E t``). For equal balls of radius r,
    ``t = pi r / 2``. ``radius2_m`` defaults to ``radius1_m`` (equal balls).
    """
    r1 = np.asarray(radius1_m, dtype=float)
    r2 = r1 if radius2_m is None else np.asarray(radius2_m, dtype=float)
    if r1.shape != r2.shape or r1.size == 0 or not np.all(np.isfinite(r1) & np.isfinite(r2) & (r1 > 0) & (r2 > 0)):
        raise InputError("contact radii", f"{r1.size} and {r2.size} values", "equal-length positive radii (m)")
    return math.pi * np.minimum(r1, r2) ** 2 / (r1 + r2)


def specimen_geometry_factor(bodies_npz, phase: int | None = 2, detection_factor: float = 1.05) -> dict:
    """t = A / L over the ball-ball contacts of a specimen file (``bodies.npz`` of `pavedem specimen`).

    Contacts are the pairs closer than ``detection_factor (r1 + r2)`` (the bond detection of the
    jobs); with ``phase`` (2 = mastic) only pairs of two balls of that phase count. Returns the
    mean, median, min and max of t (m) and the number of contacts.
    """
    from scipy.spatial import cKDTree

    from pavedem.specimen.bodies_file import read_bodies_file

    bodies = read_bodies_file(bodies_npz, "--specimen")
    pos, radius = bodies["pos_m"], bodies["radius_m"]
    phases = bodies["columns"].get("phase", np.full(len(radius), phase))
    pairs = cKDTree(pos).query_pairs(detection_factor * 2 * float(radius.max()), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    keep = np.linalg.norm(pos[i] - pos[j], axis=1) <= detection_factor * (radius[i] + radius[j])
    if phase is not None:
        keep &= (phases[i] == phase) & (phases[j] == phase)
    if not keep.any():
        raise InputError("--specimen", str(bodies_npz), "a specimen with ball-ball contacts of the mastic phase")
    t = geometry_factor_m(radius[i[keep]], radius[j[keep]])
    return {
        "mean_m": float(t.mean()),
        "median_m": float(np.median(t)),
        "min_m": float(t.min()),
        "max_m": float(t.max()),
        "n_contacts": int(t.size),
    }


def tangential_from_normal(value, poisson: float):
    """Tangential parameter from the normal one: ``value / (2 (1 + nu))`` (Yi et al. 2021, Eqs. 5-8)."""
    if not (-1.0 < poisson < 0.5):
        raise InputError("poisson", poisson, "a Poisson ratio between -1 and 0.5")
    return np.asarray(value, dtype=float) / (2.0 * (1.0 + poisson))


def burgers_macro_to_meso(macro: BurgersMacro, t_m: float, poisson: float = 0.25) -> BurgersMeso:
    """Contact Burgers parameters from the continuum ones (Yi et al. 2021, Eqs. 1-8).

    Normal: ``Kmn = E1 t``, ``Cmn = eta1 t``, ``Kkn = E2 t``, ``Ckn = eta2 t`` with ``t = A / L`` (m);
    tangential: each normal value over ``2 (1 + nu)``.
    """
    t_m = _positive("t_m", t_m)
    normal = macro.values() * t_m
    tangential = tangential_from_normal(normal, poisson)
    return BurgersMeso(*normal.tolist(), *tangential.tolist(), t_m=t_m, poisson=float(poisson))


def _rows(filename: str, ageing: str) -> pd.DataFrame:
    df = builtin_table(filename)
    return df[df["ageing"] == _check_ageing(ageing)]


def builtin_burgers_macro(ageing: str) -> BurgersMacro:
    """The paper's Table 2 (nanoindentation Burgers parameters) for one ageing state, in Pa and Pa s."""
    row = _rows("yi2021_burgers_macro.csv", ageing).iloc[0]
    return BurgersMacro(*(float(row[c]) for c in BURGERS_COLUMNS))


def read_burgers_macro(path, ageing: str | None = None, field: str = "--macro") -> BurgersMacro:
    """Burgers parameters from a user CSV (columns ageing, e1_pa, eta1_pa_s, e2_pa, eta2_pa_s).

    ``ageing`` picks the row by its ``ageing`` value; without it (or without an ``ageing``
    column) the file must hold one row. ``field`` names the option in error messages.
    """
    df = read_csv_table(path, field, "a Burgers CSV")
    missing = [c for c in BURGERS_COLUMNS if c not in df.columns]
    if missing:
        raise InputError(field, str(path), "columns " + ", ".join(BURGERS_COLUMNS) + f" (missing {', '.join(missing)})")
    if ageing is not None and "ageing" in df.columns:
        df = df[df["ageing"].astype(str) == ageing]
    if len(df) != 1:
        raise InputError("--ageing", ageing, f"a value naming exactly one row of {path} ({len(df)} match)")
    row = df.iloc[0]
    try:
        values = [float(row[c]) for c in BURGERS_COLUMNS]
    except (TypeError, ValueError) as exc:
        raise InputError(field, str(path), "numeric Burgers parameters") from exc
    return BurgersMacro(*values)


def builtin_paper_meso(ageing: str) -> dict:
    """The paper's Table 3 (its converted set) for one ageing state: {"normal": array, "tangential": array}.

    Values in the table's units, the same as Table 2 (Pa, Pa s), in ``BURGERS_COLUMNS`` order.
    """
    df = _rows("yi2021_burgers_meso.csv", ageing)
    return {
        d: df[df["direction"] == d][list(BURGERS_COLUMNS)].to_numpy(dtype=float)[0] for d in ("normal", "tangential")
    }


MATCH_TOLERANCE = 0.01  # relative: a Table 3 column "is" t x a Table 2 column within 1 %


def compare_with_paper(ageing: str, poisson: float = 0.25) -> list[dict]:
    """Per column: the paper's normal value over Table 2 (the t its Table 3 implies) and the tangential check.

    Under Eqs. 1-8 one t serves every column, so ``paper_over_macro`` would be the same in all
    four; ``relative_to_e1`` is that ratio over the E1 column's (1 where consistent).
    ``tangential_factor`` is normal over tangential in Table 3, against ``2 (1 + nu)``.
    ``best_match_column`` is the Table 2 column whose ratio to this Table 3 column comes nearest
    the E1 column's t (it shows columns exchanged in the paper's table), None unless within
    ``MATCH_TOLERANCE``; ``best_match_relative_to_e1`` is that ratio over t.
    """
    macro = builtin_burgers_macro(ageing).values()
    paper = builtin_paper_meso(ageing)
    ratio = paper["normal"] / macro
    expected_split = 2.0 * (1.0 + poisson)
    # For each Table 3 column, the Table 2 column whose ratio is nearest the E1 column's t.
    cross = paper["normal"][:, None] / macro[None, :]
    best = np.argmin(np.abs(np.log(cross / ratio[0])), axis=1)
    return [
        {
            "column": c,
            "macro": float(macro[i]),
            "paper_normal": float(paper["normal"][i]),
            "paper_tangential": float(paper["tangential"][i]),
            "paper_over_macro": float(ratio[i]),
            "relative_to_e1": float(ratio[i] / ratio[0]),
            "tangential_factor": float(paper["normal"][i] / paper["tangential"][i]),
            "expected_tangential_factor": expected_split,
            "best_match_column": (
                BURGERS_COLUMNS[best[i]] if abs(cross[i, best[i]] / ratio[0] - 1.0) <= MATCH_TOLERANCE else None
            ),
            "best_match_relative_to_e1": float(cross[i, best[i]] / ratio[0]),
        }
        for i, c in enumerate(BURGERS_COLUMNS)
    ]


@dataclass(frozen=True)
class CalibrationLine:
    """A fitted calibration line ``quantity = slope * parameter + intercept`` over a parameter range."""

    quantity: str
    parameter: str
    slope: float
    intercept: float
    x_min: float
    x_max: float

    def invert(self, y: float) -> float:
        """The parameter giving ``y`` on the line: ``(y - intercept) / slope``."""
        return (y - self.intercept) / self.slope

    def in_range(self, x: float) -> bool:
        return self.x_min <= x <= self.x_max


LINE_QUANTITIES = {"tensile_modulus_gpa": "pb_emod_gpa", "compressive_modulus_gpa": "emod_gpa", "poisson": "kratio"}


def _lines_from_table(df: pd.DataFrame, source: str) -> dict:
    need = ["quantity", "parameter", "slope", "intercept", "x_min", "x_max"]
    missing = [c for c in need if c not in df.columns]
    if missing:
        raise InputError(
            "--lines", source, "a CSV with columns " + ", ".join(need) + f" (missing {', '.join(missing)})"
        )
    lines, rows = {}, {}
    for k, (_, row) in enumerate(df.iterrows(), start=1):
        q = str(row["quantity"])
        if q not in LINE_QUANTITIES:
            raise InputError("--lines quantity", q, "one of " + ", ".join(LINE_QUANTITIES))
        if q in lines:
            raise InputError(f"--lines {q}", source, f"one line per quantity (rows {rows[q]} and {k} of {source})")
        try:
            nums = [float(row[c]) for c in need[2:]]
        except (TypeError, ValueError) as exc:
            raise InputError(f"--lines {q}", source, "numeric slope, intercept, x_min, x_max") from exc
        slope, _, x_min, x_max = nums
        # each calibrated quantity rises with its parameter (moduli with the moduli, Poisson with kn/ks)
        if not all(math.isfinite(v) for v in nums) or slope <= 0 or x_min >= x_max:
            raise InputError(
                f"--lines {q}", nums, f"finite numbers, a positive slope and x_min < x_max (row {k} of {source})"
            )
        lines[q], rows[q] = CalibrationLine(q, str(row["parameter"]), *nums), k
    absent = [q for q in LINE_QUANTITIES if q not in lines]
    if absent:
        raise InputError(
            "--lines", source, "a line for each of " + ", ".join(LINE_QUANTITIES) + f" (missing {', '.join(absent)})"
        )
    return lines


def paper_lines() -> dict:
    """The paper's fitted lines (Yi et al. 2021, Section 3.3) keyed by quantity."""
    return _lines_from_table(builtin_table("yi2021_calibration_lines.csv"), "paper")


def read_lines(path) -> dict:
    """Calibration lines from a CSV (columns quantity, parameter, slope, intercept, x_min, x_max)."""
    return _lines_from_table(read_csv_table(path, "--lines", "a calibration-lines CSV"), str(path))


def invert_lines(lines: dict, tensile_gpa: float, compressive_gpa: float, poisson: float, warn=None) -> dict:
    """Parallel-bond parameters for lab moduli and a target Poisson ratio by inverting the lines.

    ``pb_emod = (Et - b_t) / a_t``, ``emod = (Ec - b_c) / a_c``, ``kratio = (nu - b_nu) / a_nu``
    (Yi et al. 2021, Section 3.3, step 4). A parameter outside its line's fitted range is
    still returned but flagged (``in_range`` False) and a warning goes to ``warn`` (stderr
    by default): the lines are not meant to be extrapolated.
    """
    given = {
        "tensile_modulus_gpa": _positive("--tensile-gpa", tensile_gpa),
        "compressive_modulus_gpa": _positive("--compressive-gpa", compressive_gpa),
        "poisson": _positive("--poisson", poisson),
    }
    if given["poisson"] >= 0.5:
        raise InputError("--poisson", poisson, "a Poisson ratio below 0.5")
    warn = warn or (lambda text: print(f"pavedem: warning: {text}", file=sys.stderr))
    out = {}
    for q, y in given.items():
        line = lines[q]
        x = line.invert(y)
        ok = line.in_range(x)
        if not ok:
            warn(
                f"{q} = {y:g} inverts to {line.parameter} = {x:.4g}, outside the fitted range "
                f"{line.x_min:g}-{line.x_max:g}: the line is extrapolated there"
            )
        out[line.parameter] = {"value": float(x), "in_range": bool(ok), "from": q, "given": y, "line": asdict(line)}
    return out


def builtin_lab_moduli() -> pd.DataFrame:
    """The paper's Table 4: lab tensile and compressive moduli (Pa) per ageing state."""
    return builtin_table("yi2021_lab_moduli.csv")


def builtin_bond_strengths() -> pd.DataFrame:
    """The paper's Table 6: pull-off tensile and shear bond strengths (Pa) per ageing state."""
    return builtin_table("yi2021_bond_strengths.csv")


def builtin_dynamic_modulus() -> pd.DataFrame:
    """The paper's Table 7: lab dynamic modulus (Pa) per frequency (Hz) and ageing state."""
    return builtin_table("yi2021_dynamic_modulus.csv")
