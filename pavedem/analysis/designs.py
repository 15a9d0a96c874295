"""Designed experiments: orthogonal arrays by construction, full factorials and run lists."""

from __future__ import annotations

import collections
import csv
import itertools
import math
import re
from dataclasses import dataclass, field
from importlib import resources

import numpy as np

from pavedem.analysis.galois import galois_field
from pavedem.errors import InputError

__all__ = [
    "ARRAYS",
    "BUILTIN_RUN_LISTS",
    "MAX_FULL_FACTORIAL_RUNS",
    "Design",
    "rao_hamming",
    "orthogonal_array",
    "resolve_array_name",
    "is_orthogonal",
    "orthogonal_design",
    "full_factorial",
    "run_list",
    "builtin_design",
    "make_design",
    "parse_factor_spec",
    "parse_value",
]

# name -> (levels q, exponent k): q^k runs and (q^k - 1)/(q - 1) columns.
ARRAYS = {
    "L4(2^3)": (2, 2),
    "L8(2^7)": (2, 3),
    "L9(3^4)": (3, 2),
    "L16(4^5)": (4, 2),
    "L16(2^15)": (2, 4),
    "L25(5^6)": (5, 2),
    "L27(3^13)": (3, 3),
    "L32(2^31)": (2, 5),
}

# Explicit run lists shipped with the package: name -> (CSV in pavedem/analysis/data, factor columns).
BUILTIN_RUN_LISTS = {
    "dfos-table9": ("dfos_table9.csv", ("modulus_pa", "width_m", "height_m")),
}

# A full factorial of more runs is refused: 2^20 runs already take 1.5 GB and 12 s to build.
MAX_FULL_FACTORIAL_RUNS = 100_000

_LEVEL_TYPES = (int, float, str, bool)


def rao_hamming(q: int, k: int) -> np.ndarray:
    """Orthogonal array of strength 2 with q^k runs over GF(q) (Rao-Hamming construction).

    Each run is a vector x in GF(q)^k and each column a vector c of GF(q)^k, one per
    one-dimensional subspace; the entry is the inner product ``sum_i c_i x_i`` in GF(q)
    (Hedayat, Sloane & Stufken, *Orthogonal Arrays*, 1999, sec. 3.4). Two columns whose
    vectors are independent take every pair of levels exactly q^(k-2) times.

    Runs are ordered with x_0 varying slowest. Columns are ordered by the highest index j with
    c_j != 0 (normalised to c_j = 1), then by (c_0, ..., c_{j-1}) with c_0 varying fastest.
    For q = 2 this is Yates' order (column m is the sum of the basic columns of the bits of m)
    and gives Taguchi's standard L4, L8 and L16(2^15); for L9 and L16(4^5) it gives Taguchi's
    tables too.

    Parameters
    ----------
    q : int
        Number of levels (a prime or a prime power available in :mod:`pavedem.analysis.galois`).
    k : int
        Exponent (>= 2).

    Returns
    -------
    numpy.ndarray of int, shape (q**k, (q**k - 1) // (q - 1))
        Levels 0..q-1.
    """
    gf = galois_field(q)
    runs = np.array(list(itertools.product(range(q), repeat=k)), dtype=int)  # x_0 slowest
    vectors = []
    for j in range(k):
        for low in itertools.product(range(q), repeat=j):
            vectors.append(list(reversed(low)) + [1] + [0] * (k - j - 1))  # c_0 fastest
    columns = []
    for c in vectors:
        acc = np.zeros(len(runs), dtype=int)
        for i, ci in enumerate(c):
            acc = gf.add[acc, gf.mul[ci, runs[:, i]]]
        columns.append(acc)
    return np.column_stack(columns)


def orthogonal_array(name: str) -> np.ndarray:
    """The standard array ``name`` (a key of :data:`ARRAYS`), levels 0-based."""
    if name not in ARRAYS:
        raise InputError("array", name, f"one of {', '.join(ARRAYS)}")
    return rao_hamming(*ARRAYS[name])


def _array_matches(name) -> list:
    """The arrays a name may mean: its exact full name, else every array whose short name it is."""
    compact = str(name).replace(" ", "").upper()
    exact = [full for full in ARRAYS if compact == full.upper()]
    return exact or [full for full in ARRAYS if full.upper().startswith(compact + "(")]


def resolve_array_name(name: str, n_levels: int | None = None) -> str:
    """Full array name from a short one: "L16" with 4-level factors -> "L16(4^5)".

    Raises InputError when the name is unknown or ambiguous without ``n_levels``.
    """
    matches = _array_matches(name)
    if len(matches) == 1 and matches[0].upper() == str(name).replace(" ", "").upper():
        return matches[0]
    if n_levels is not None:
        matches = [m for m in matches if ARRAYS[m][0] == n_levels]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        fitting = [a for a in ARRAYS if n_levels is None or ARRAYS[a][0] == n_levels]
        hint = f" with {n_levels}-level factors" if n_levels else ""
        raise InputError(
            "array",
            name,
            f"a standard array{hint}: one of {', '.join(fitting) or 'none'}"
            + ("" if fitting else f" (arrays: {', '.join(ARRAYS)}; or use 'full')"),
        )
    raise InputError("array", name, f"one of {', '.join(matches)} (the name is ambiguous)")


def is_orthogonal(matrix: np.ndarray) -> bool:
    """True when every pair of columns shows every pair of levels equally often (strength 2)."""
    matrix = np.asarray(matrix)
    for a, b in itertools.combinations(range(matrix.shape[1]), 2):
        la, lb = np.unique(matrix[:, a]), np.unique(matrix[:, b])
        counts = [np.sum((matrix[:, a] == u) & (matrix[:, b] == v)) for u in la for v in lb]
        if len(set(counts)) != 1:
            return False
    return True


@dataclass(frozen=True)
class Design:
    """A list of named runs, each a mapping factor -> value.

    Attributes
    ----------
    name : str
        What produced it ("L16(4^5)", "full factorial", "dfos-table9", "run list").
    factors : dict
        Factor name -> tuple of its levels, in level order.
    runs : tuple of dict
        One mapping per run, factor name -> value.
    run_names : tuple of str
    columns : tuple of int
        For an orthogonal array, the 1-based array column of each factor; empty otherwise.
    """

    name: str
    factors: dict
    runs: tuple
    run_names: tuple
    columns: tuple = field(default=())

    def to_records(self) -> list[dict]:
        """One dict per run: ``{"run": name, factor: value, ...}``."""
        return [{"run": n, **r} for n, r in zip(self.run_names, self.runs)]

    def to_json_dict(self) -> dict:
        """JSON-ready description of the design."""
        return {
            "design": self.name,
            "factors": {k: list(v) for k, v in self.factors.items()},
            "columns": dict(zip(self.factors, self.columns)) if self.columns else None,
            "runs": self.to_records(),
        }


def _run_names(n: int) -> tuple:
    width = max(2, len(str(n)))
    return tuple(f"run{i + 1:0{width}d}" for i in range(n))


def _check_factors(factors: dict, field: str = "factors") -> dict:
    """Factor name -> tuple of levels; ``field`` names the factors in errors (a plan's design.factors)."""
    if not isinstance(factors, dict):
        raise InputError(field, factors, "a table of factor name -> list of levels, e.g. {a = [1.0, 2.0]}")
    if not factors:
        raise InputError(field, factors, "at least one factor NAME=LEVEL1,LEVEL2,...")
    out = {}
    for name, levels in factors.items():
        if isinstance(levels, (range, np.ndarray, tuple)):  # API callers: numpy arrays and ranges of levels
            levels = list(levels)
        if isinstance(levels, list):
            levels = [v.item() if isinstance(v, np.generic) else v for v in levels]
        if not isinstance(levels, (list, tuple)) or not all(isinstance(v, _LEVEL_TYPES) for v in levels):
            raise InputError(f"{field}.{name}", levels, "a list of levels (numbers or strings), e.g. [1.0, 2.0]")
        levels = tuple(levels)
        if not re.fullmatch(r"[A-Za-z_][\w.]*", str(name)):
            raise InputError("factor name", name, "a letter or _ then letters, digits, _ or . (a dotted case key)")
        if len(levels) < 2:
            raise InputError(f"levels of {name}", list(levels), "at least two levels")
        if len(set(levels)) != len(levels):
            raise InputError(f"levels of {name}", list(levels), "distinct levels")
        out[str(name)] = levels
    return out


def orthogonal_design(array: str, factors: dict, columns: list[int] | None = None, field: str = "factors") -> Design:
    """Assign factors to columns of a standard array and map levels to values.

    Parameters
    ----------
    array : str
        Array name, full ("L16(4^5)") or short ("L16", resolved by the factors' level count).
    factors : dict
        Factor name -> list of level values; all factors need the array's level count.
    columns : list of int, optional
        1-based array column of each factor, in the order of ``factors`` (default 1, 2, ...).
        Choose columns by the array's interaction table when interactions matter.
    field : str
        Name of ``factors`` in error messages.
    """
    if not _array_matches(array):  # an unknown array first: its factors cannot be judged
        raise InputError("array", array, f"a known orthogonal array: one of {', '.join(ARRAYS)}")
    factors = _check_factors(factors, field)
    counts = {len(v) for v in factors.values()}
    name = resolve_array_name(array, counts.pop() if len(counts) == 1 else None)
    q, _ = ARRAYS[name]
    for fname, levels in factors.items():
        if len(levels) != q:
            raise InputError(f"levels of {fname}", list(levels), f"{q} levels to fit {name}")
    matrix = orthogonal_array(name)
    n_cols = matrix.shape[1]
    if columns is None:
        columns = list(range(1, len(factors) + 1))
    if not isinstance(columns, (list, tuple)):
        raise InputError("columns", columns, f"a list of {len(factors)} column numbers in 1..{n_cols}")
    columns = list(columns)
    if len(factors) > n_cols:
        raise InputError("factors", list(factors), f"at most {n_cols} factors for {name}")
    if (
        len(columns) != len(factors)
        or len(set(columns)) != len(columns)
        or not all(isinstance(c, int) and 1 <= c <= n_cols for c in columns)
    ):
        raise InputError("columns", columns, f"{len(factors)} distinct column numbers in 1..{n_cols}")
    runs = tuple({f: levels[row[c - 1]] for (f, levels), c in zip(factors.items(), columns)} for row in matrix)
    return Design(name, factors, runs, _run_names(len(runs)), tuple(columns))


def full_factorial(factors: dict, field: str = "factors") -> Design:
    """Every combination of the factors' levels (first factor varying slowest).

    At most :data:`MAX_FULL_FACTORIAL_RUNS` runs (the product of the level counts, checked
    before any run is built); ``field`` names the factors in error messages.
    """
    factors = _check_factors(factors, field)
    n_runs = math.prod(len(levels) for levels in factors.values())
    if n_runs > MAX_FULL_FACTORIAL_RUNS:
        tally = collections.Counter(len(levels) for levels in factors.values())
        counts = " x ".join(f"{q}^{n}" if n > 1 else str(q) for q, n in tally.items())
        raise InputError(
            field,
            list(factors),
            f"at most {MAX_FULL_FACTORIAL_RUNS:,} runs in a full factorial ({counts} levels give {n_runs:,}); "
            "use fewer factors or levels, or an orthogonal array (e.g. L16)",
        )
    runs = tuple(dict(zip(factors, combo)) for combo in itertools.product(*factors.values()))
    return Design("full factorial", factors, runs, _run_names(len(runs)))


def run_list(runs: list[dict], names: list[str] | None = None, name: str = "run list") -> Design:
    """A design from explicit runs (each a dict factor -> value, all with the same factors)."""
    if not runs:
        raise InputError("runs", runs, "at least one run")
    keys = list(runs[0])
    for i, r in enumerate(runs):
        if list(r) != keys:
            raise InputError(f"run {i + 1}", r, f"the same factors as the first run: {keys}")
    names = tuple(names) if names is not None else _run_names(len(runs))
    if len(names) != len(runs):
        raise InputError("run names", list(names), f"{len(runs)} names, one per run")
    dup = sorted({n for n in names if list(names).count(n) > 1})
    if dup:
        raise InputError("run names", dup, "unique run names")
    factors = {k: tuple(dict.fromkeys(r[k] for r in runs)) for k in keys}
    return Design(name, factors, tuple(dict(r) for r in runs), names)


def builtin_design(name: str) -> Design:
    """A run list shipped with the package, e.g. ``dfos-table9`` (the DFOS study's L16(4^3))."""
    if name not in BUILTIN_RUN_LISTS:
        raise InputError("design", name, f"one of {', '.join(BUILTIN_RUN_LISTS)}")
    filename, cols = BUILTIN_RUN_LISTS[name]
    text = resources.files("pavedem.analysis").joinpath("data", filename).read_text()
    rows = list(csv.DictReader(text.splitlines()))
    runs = [{c: float(r[c]) for c in cols} for r in rows]
    return run_list(runs, [f"run{int(r['run']):02d}" for r in rows], name=name)


def parse_value(text: str):
    """A level value from text: int, then float, else the stripped string."""
    text = text.strip()
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def parse_factor_spec(spec: str) -> tuple[str, list]:
    """``"modulus_pa=3e8,1.2e9"`` -> ``("modulus_pa", [3e8, 1.2e9])``."""
    name, sep, values = spec.partition("=")
    if not sep or not name.strip() or not values.strip():
        raise InputError("factor", spec, "NAME=LEVEL1,LEVEL2,... (e.g. width_m=0.004,0.006)")
    return name.strip(), [parse_value(v) for v in values.split(",")]


def make_design(
    kind: str,
    factors: dict | None = None,
    columns: list[int] | None = None,
    runs: list[dict] | None = None,
    field: str = "factors",
) -> Design:
    """One entry point: an array name, ``full``, ``list`` (with ``runs``) or a built-in run list.

    ``field`` names the factors in error messages (``design.factors`` for a batch plan).
    """
    if not isinstance(kind, str) or (kind not in (*BUILTIN_RUN_LISTS, "full", "list") and not _array_matches(kind)):
        raise InputError(
            "design",
            kind,
            f"an orthogonal array ({', '.join(ARRAYS)}; short names like L16 resolve by level count), "
            f"full, list or a built-in run list ({', '.join(BUILTIN_RUN_LISTS)})",
        )
    if kind in BUILTIN_RUN_LISTS:
        if factors:
            raise InputError(field, factors, f"none: {kind} fixes its own factors and levels")
        return builtin_design(kind)
    if kind == "full":
        return full_factorial({} if factors is None else factors, field)
    if kind == "list":
        return run_list(runs or [])
    if columns is not None and not factors:
        raise InputError("columns", columns, "factors to assign them to")
    return orthogonal_design(kind, {} if factors is None else factors, columns, field)
