"""The search space of a calibration: case-file paths with bounds, parsed from ``PATH=LO:HI[:log],...``."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

from pavedem.config.loader import AmbiguousEntry, array_entry
from pavedem.errors import InputError

__all__ = ["Parameter", "parse_params", "get_path", "set_path", "apply_params", "to_unit", "from_unit"]


@dataclass(frozen=True)
class Parameter:
    """One calibrated case value: ``path`` (dotted case-file path), bounds ``lo`` < ``hi`` and scale.

    Paths go through tables by key and through arrays of tables by index or by the entry's
    ``kind``: ``contacts.pairs.mortar-mortar.burgers.km_n_m`` is the ``km_n_m`` of the Burgers
    entry of the mortar-mortar pair (``contacts.pairs.mortar-mortar.1.km_n_m`` the same by index);
    ``contacts.pairs.aggregate-aggregate.burgers.normal_strength_n.mean`` a strength draw's mean.
    With ``log`` the search runs in ``ln(value)`` (bounds must then be positive).
    """

    path: str
    lo: float
    hi: float
    log: bool = False

    @property
    def name(self) -> str:
        return self.path

    def to_unit(self, value: float) -> float:
        """``(value - lo) / (hi - lo)``, in logarithms with ``log``."""
        f = math.log if self.log else float
        return (f(value) - f(self.lo)) / (f(self.hi) - f(self.lo))

    def from_unit(self, u: float) -> float:
        """The inverse of :meth:`to_unit` (``u`` in [0, 1])."""
        if self.log:
            return math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        return self.lo + u * (self.hi - self.lo)


def _step(node, part: str, path: str):
    """One path step: a table key, an array index, or the array entry whose ``kind`` is ``part``."""
    if isinstance(node, dict):
        if part not in node:
            raise KeyError(part)
        return node[part]
    if isinstance(node, list):
        try:
            return array_entry(node, part)
        except AmbiguousEntry as exc:
            raise InputError("--params", path, f"an unambiguous entry: {exc}") from None
        except LookupError:
            raise KeyError(part) from None
    raise KeyError(part)


def get_path(case: dict, path: str):
    """The value at a dotted ``path`` of a case dict (InputError naming the path when absent)."""
    node = case
    parts = path.split(".")
    for i, part in enumerate(parts):
        try:
            node = _step(node, part, path)
        except KeyError as exc:
            where = ".".join(parts[:i]) or "the case"
            if isinstance(node, list):  # an array of tables: its entries by kind (or index)
                options = [str(e.get("kind", i)) if isinstance(e, dict) else str(i) for i, e in enumerate(node)]
            else:
                options = sorted(node) if isinstance(node, dict) else []
            what = "entries" if isinstance(node, list) else "keys"
            hint = f"; {what} there: {', '.join(options)}" if options and len(options) <= 40 else ""
            raise InputError(
                "--params", path, f"a path of the case ({exc.args[0]!s} is not in {where}{hint})"
            ) from None
    return node


def set_path(case: dict, path: str, value) -> None:
    """Set the value at an existing dotted ``path`` (see :func:`get_path`)."""
    parent_path, _, last = path.rpartition(".")
    parent = get_path(case, parent_path) if parent_path else case
    get_path(case, path)  # exists
    if isinstance(parent, list):
        parent[int(last) if last.isdigit() else parent.index(_step(parent, last, path))] = value
    else:
        parent[last] = value


def apply_params(case: dict, values: dict) -> dict:
    """A copy of ``case`` with ``values`` (path -> value) set."""
    out = copy.deepcopy(case)
    for path, value in values.items():
        set_path(out, path, float(value))
    return out


def _number(text: str, path: str, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise InputError("--params", f"{path}={text}", f"{what} as a number") from None
    if not math.isfinite(value):
        raise InputError("--params", f"{path}={text}", f"a finite {what}")
    return value


def parse_params(text: str, case: dict) -> tuple:
    """``"PATH=LO:HI[:log],..."`` -> Parameters, each checked against ``case`` (a case dict).

    Refused (InputError, exit 2) with the field, the value and what was expected: a malformed
    item, a path the case does not have or whose value is not a number, ``LO >= HI``, ``log``
    with ``LO <= 0``, a path given twice.
    """
    if not text or not text.strip():
        raise InputError(
            "--params", text, "PATH=LO:HI[:log],... e.g. contacts.pairs.mortar-mortar.burgers.km_n_m=1e9:5e10:log"
        )
    params = []
    for item in (s.strip() for s in text.split(",")):
        path, eq, bounds = item.partition("=")
        path = path.strip()
        parts = bounds.split(":")
        if (
            not eq
            or not path
            or len(parts) not in (2, 3)
            or (len(parts) == 3 and parts[2].strip() not in ("log", "lin"))
        ):
            raise InputError("--params", item, "PATH=LO:HI or PATH=LO:HI:log")
        lo, hi = _number(parts[0], path, "lower bound LO"), _number(parts[1], path, "upper bound HI")
        log = len(parts) == 3 and parts[2].strip() == "log"
        if lo >= hi:
            raise InputError("--params", item, f"LO < HI (got LO {lo:g} >= HI {hi:g})")
        if log and lo <= 0:
            raise InputError("--params", item, f"LO > 0 for a log-scaled parameter (got LO {lo:g})")
        current = get_path(case, path)
        if isinstance(current, bool) or not isinstance(current, (int, float)):
            raise InputError(
                "--params",
                path,
                f"a path to a number (the case holds {type(current).__name__} there: {str(current)[:80]})",
            )
        if isinstance(current, int):  # a count or a seed: fractional trial values would be refused by the case
            raise InputError(
                "--params", path, f"a path to a real-valued parameter (the case holds the integer {current})"
            )
        if path in (p.path for p in params):
            raise InputError("--params", path, "each path once")
        params.append(Parameter(path, lo, hi, log))
    return tuple(params)


def to_unit(params, values: dict) -> list:
    """Physical values (path -> value) to the unit cube, in the order of ``params``."""
    return [p.to_unit(values[p.path]) for p in params]


def from_unit(params, u) -> dict:
    """Unit-cube coordinates to physical values (path -> value), clipped to [0, 1]."""
    return {p.path: p.from_unit(min(1.0, max(0.0, float(x)))) for p, x in zip(params, u)}
