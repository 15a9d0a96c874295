"""Batch plans: a base case, a design and seeds expanded into named runs with input hashes."""

from __future__ import annotations

import copy
import importlib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from pavedem.analysis.designs import Design, make_design, run_list
from pavedem.batch.cluster import ClusterSpec, cluster_spec
from pavedem.errors import InputError
from pavedem.runs.rundir import input_hash

__all__ = ["RunSpec", "Plan", "expand_runs", "load_plan", "plan_from_dict", "resolve_callable", "set_key"]

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


@dataclass(frozen=True)
class RunSpec:
    """One run of a batch.

    Attributes
    ----------
    name : str
        Unique within the batch; also the name of the run's directory.
    case : dict
        The full case handed to ``run_one`` (base case with the factor values and the seed set).
    factors : dict
        Factor (case key) -> value of this run, for the results table.
    seed : int or None
    input_hash : str
        SHA-256 of ``{"run_one": ..., "case": ...}``: the same inputs give the same hash. A caller
        may add to ``case`` afterwards what changes only how the run is made, never its results
        (a calibration's ``workers``), so that a rerun with other settings still skips it.
    """

    name: str
    case: dict
    factors: dict
    seed: int | None
    input_hash: str


@dataclass
class Plan:
    """A batch: what to run (``run_one``, "module:function"), where, and the expanded runs."""

    name: str
    run_one: str
    out_dir: Path
    runs: list = field(default_factory=list)
    design: Design | None = None
    cluster: ClusterSpec | None = None


def _get_parent(case: dict, key: str, create: bool = False):
    parts = key.split(".")
    node = case
    for part in parts[:-1]:
        if not isinstance(node, dict) or part not in node:
            if create and isinstance(node, dict):
                node[part] = {}
            else:
                return None, parts[-1]
        node = node[part]
    return (node if isinstance(node, dict) else None), parts[-1]


def set_key(case: dict, key: str, value, must_exist: bool = True) -> None:
    """Set a dotted key (``"sensor.modulus_pa"``) in a nested dict.

    Raises InputError when ``must_exist`` and the key is not already in the case (an
    unknown factor is refused before anything runs).
    """
    well_formed = isinstance(key, str) and all(key.split("."))
    parent, last = _get_parent(case, key, create=not must_exist) if well_formed else (None, "")
    if parent is None or (must_exist and last not in parent):
        raise InputError("factor", key, "a key of the base case (dotted for nested tables, e.g. sensor.modulus_pa)")
    parent[last] = value


def resolve_callable(path: str):
    """Import ``"package.module:function"``; InputError when it is not an importable callable."""
    module_name, sep, func_name = str(path).partition(":")
    if not sep or not module_name or not func_name:
        raise InputError("run_one", path, '"package.module:function"')
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise InputError("run_one", path, f"an importable module ({exc})") from exc
    func = getattr(module, func_name, None)
    if not callable(func):
        raise InputError("run_one", path, f"a function {func_name} in {module_name}")
    return func


def expand_runs(
    base: dict,
    design: Design,
    run_one: str,
    seeds: list[int] | None = None,
    seed_key: str = "seed",
    keys: dict | None = None,
    hash_view=None,
) -> list[RunSpec]:
    """Expand a base case, a design and seeds into runs (design order, seeds innermost).

    Parameters
    ----------
    base : dict
        Base case; every design factor must already be a (dotted) key of it.
    design : Design
    run_one : str
        "module:function" that runs one case; part of every input hash.
    seeds : list of int, optional
        One run per design run and seed, named ``<run>-s<seed>``; the seed is set at
        ``seed_key`` (created if absent). Without seeds, one run per design run.
    keys : dict, optional
        Design factor name -> case key, when they differ (e.g. ``modulus_pa`` ->
        ``sensor.modulus_pa`` for the built-in ``dfos-table9`` run list).
    hash_view : callable, optional
        What of each run's case its input hash covers (default: all of it); the run itself gets
        the whole case.
    """
    keys = {} if keys is None else keys
    if not isinstance(keys, dict) or not all(isinstance(v, str) and v for v in keys.values()):
        raise InputError(
            "design.keys", keys, 'a table of design factor -> case key, e.g. {modulus_pa = "sensor.modulus_pa"}'
        )
    unknown = [k for k in keys if k not in design.factors]
    if unknown:
        raise InputError("design.keys", unknown, f"factors of the design: {', '.join(design.factors)}")
    if seeds is not None:
        if isinstance(seeds, (range, tuple)) or type(seeds).__module__ == "numpy":  # API callers
            seeds = [s.item() if hasattr(s, "item") else s for s in list(seeds)]  # np.int64 -> int
        if (
            not isinstance(seeds, (list, tuple))
            or not seeds
            or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
            or len(set(seeds)) != len(seeds)
        ):
            raise InputError("seeds", seeds, "a list of distinct integers >= 0, e.g. seeds = [1, 2, 3]")
    runs = []
    for run_name, values in zip(design.run_names, design.runs):
        if not isinstance(run_name, str) or not _NAME.fullmatch(run_name):
            raise InputError("run name", run_name, "letters, digits, _ . + - (a directory name)")
        for seed in seeds if seeds is not None else [None]:
            case = copy.deepcopy(base)
            factors = {}
            for f, v in values.items():
                key = keys.get(f, f)
                set_key(case, key, v)
                factors[key] = v
            if seed is not None:
                set_key(case, seed_key, seed, must_exist=False)
            name = run_name if seed is None else f"{run_name}-s{seed}"
            hashed = case if hash_view is None else hash_view(case)
            runs.append(RunSpec(name, case, factors, seed, input_hash({"run_one": run_one, "case": hashed})))
    names = [r.name for r in runs]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError("run names", dup, "unique run names")
    return runs


def _dotted(table: dict, prefix: str = "") -> dict:
    """Nested tables as dotted keys: TOML reads ``sensor.modulus_pa = [..]`` as a nested table."""
    flat = {}
    for key, value in table.items():
        if isinstance(value, dict):
            flat.update(_dotted(value, f"{prefix}{key}."))
        else:
            flat[f"{prefix}{key}"] = value
    return flat


def _read_toml(path: Path, field: str) -> dict:
    """A TOML file as a dict; InputError naming ``field`` when it is missing or not valid UTF-8 TOML."""
    if not path.is_file():
        raise InputError(field, str(path), "an existing TOML file")
    try:
        return tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(field, str(path), f"a readable, valid TOML file ({exc})") from exc


def _string(batch: dict, key: str, expected: str, pattern: re.Pattern | None = None):
    """``batch[key]`` when it is a non-empty string (matching ``pattern``), else InputError."""
    value = batch.get(key)
    if not isinstance(value, str) or not value.strip() or (pattern is not None and not pattern.fullmatch(value)):
        raise InputError(f"batch.{key}", value, expected)
    return value


def _design_runs(runs) -> tuple[list, list | None]:
    """The ``[[design.runs]]`` tables as (factor values, names or None)."""
    if not isinstance(runs, list) or not runs or not all(isinstance(r, dict) for r in runs):
        raise InputError("design.runs", runs, "a list of [[design.runs]] tables (name and factor values)")
    names = [r.get("name") for r in runs]
    values = [_dotted({k: v for k, v in r.items() if k != "name"}) for r in runs]
    return values, (names if all(names) else None)


def plan_from_dict(doc: dict, root: Path | None = None) -> Plan:
    """A plan from its TOML document (see :func:`load_plan`); paths relative to ``root``."""
    root = Path(root or ".")
    unknown = sorted(set(doc) - {"batch", "base", "design", "cluster"})
    if unknown:
        raise InputError("plan tables", unknown, "only [batch], [base], [design] and [cluster]")
    for table in ("batch", "base", "design"):
        if table in doc and not isinstance(doc[table], dict):
            raise InputError(table, doc[table], f"a [{table}] table")
    cluster = None
    if "cluster" in doc:
        table = dict(doc["cluster"]) if isinstance(doc["cluster"], dict) else {}
        cluster = cluster_spec(table.pop("kind", None), table, source="cluster")
    batch = doc.get("batch", {})
    bad = sorted(set(batch) - {"name", "run_one", "out_dir", "seeds", "n_seeds", "seed_key", "base_case"})
    if bad:
        raise InputError("batch keys", bad, "name, run_one, out_dir, seeds or n_seeds, seed_key, base_case")
    for required in ("name", "run_one"):
        if required not in batch:
            raise InputError(f"batch.{required}", None, "a value in the [batch] table")
    # without out_dir the name is a directory under runs/batch/: one path component, never "." or "..";
    # with it the name is free text (e.g. "Table 9 sweep")
    name = (
        _string(batch, "name", "a non-empty string")
        if "out_dir" in batch
        else _string(
            batch,
            "name",
            "a directory name: letters, digits, _ . + - from a letter or digit (no /, not . or ..)",
            _NAME,
        )
    )
    resolve_callable(batch["run_one"])
    out_dir = root / (
        _string(batch, "out_dir", "a directory path (a non-empty string)")
        if "out_dir" in batch
        else f"runs/batch/{name}"
    )
    seed_key = _string(batch, "seed_key", "a (dotted) case key, e.g. seed") if "seed_key" in batch else "seed"
    if "base_case" in batch:
        if "base" in doc:
            raise InputError("base", "both [base] and batch.base_case", "one of them")
        base = _read_toml(root / _string(batch, "base_case", "a path to a TOML file"), "batch.base_case")
    else:
        base = doc.get("base", {})
    if "seeds" in batch and "n_seeds" in batch:
        raise InputError("batch.seeds", batch["seeds"], "either seeds or n_seeds")
    seeds = batch.get("seeds")
    if "n_seeds" in batch:
        n = batch["n_seeds"]
        if not isinstance(n, int) or isinstance(n, bool) or n < 1:
            raise InputError("batch.n_seeds", n, "an integer >= 1")
        seeds = list(range(1, n + 1))
    design_doc = dict(doc.get("design", {}))
    kind = design_doc.pop("kind", None)
    if not isinstance(kind, str):
        raise InputError("design.kind", kind, "an array name (e.g. L16), full, list or a built-in run list")
    factors = design_doc.pop("factors", None)
    factors = _dotted(factors) if isinstance(factors, dict) else factors
    columns = design_doc.pop("columns", None)
    keys = design_doc.pop("keys", None)
    runs = design_doc.pop("runs", None)
    if design_doc:
        raise InputError("design keys", sorted(design_doc), "kind, factors, columns, keys, runs")
    if kind == "list":
        design = run_list(*_design_runs(runs))
    else:
        design = make_design(kind, factors, columns, field="design.factors")
    specs = expand_runs(base, design, batch["run_one"], seeds, seed_key, keys)
    return Plan(name, batch["run_one"], out_dir, specs, design, cluster)


def load_plan(path) -> Plan:
    """Read a batch plan (TOML).

    ``[batch]``: ``name``, ``run_one`` ("module:function"), ``out_dir`` (default
    ``runs/batch/<name>``, relative to the plan's folder), ``seeds = [..]`` or ``n_seeds = N``,
    ``seed_key`` (default ``seed``), optionally ``base_case`` (a TOML file) instead of ``[base]``.
    ``[base]``: the base case. ``[design]``: ``kind`` (array name, ``full``, ``list`` or a
    built-in run list), ``factors`` (case key -> levels), ``columns``, ``keys`` (design factor
    -> case key) and, for ``list``, ``[[design.runs]]`` tables (``name`` and factor values).
    ``[cluster]`` (optional): ``kind = "slurm"`` or ``"pbs"`` and the job options of
    :data:`pavedem.batch.cluster.OPTIONS` (queue, account, walltime, cores, memory, jobs, ...);
    how the batch runs, not what it computes (not part of any input hash).
    """
    path = Path(path)
    return plan_from_dict(_read_toml(path, "PLAN"), path.parent)
