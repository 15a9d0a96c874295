"""Case files: built-in cases (package data), presets, overrides, TOML reading and writing."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources
from pathlib import Path

from pavedem.errors import InputError

__all__ = [
    "builtin_cases",
    "PRESETS",
    "case_data",
    "deep_merge",
    "parse_override",
    "to_toml",
    "array_entry",
    "AmbiguousEntry",
]

PRESETS = ("quick", "medium", "paper")
DEFAULT_PRESET = "quick"


def _cases_root():
    return resources.files("pavedem.config") / "cases"


def builtin_cases() -> list:
    """Names of the built-in cases."""
    return sorted(p.name for p in _cases_root().iterdir() if p.is_dir() and (p / "case.toml").is_file())


def deep_merge(base: dict, over: dict) -> dict:
    """A copy of ``base`` with ``over`` merged in (tables merged key by key, values replaced)."""
    out = copy.deepcopy(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = deep_merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _read_toml(path, source: str) -> dict:
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(source, str(path), f"valid TOML ({exc})") from None
    except UnicodeDecodeError as exc:  # a binary file: TOML is UTF-8 text
        raise InputError(source, str(path), f"a UTF-8 TOML text file ({exc.reason} at byte {exc.start})") from None


def _builtin_raw(name: str) -> dict:
    folder = _cases_root() / name
    data: dict = {}
    for part in sorted(folder.iterdir(), key=lambda p: (p.name != "case.toml", p.name)):
        if part.name.endswith(".toml"):
            data = deep_merge(data, _read_toml(part, f"built-in case {name}/{part.name}"))
    return data


def parse_override(text: str) -> tuple:
    """``"specimen.mould.height_m=0.05"`` -> (["specimen", "mould", "height_m"], 0.05); the value is read as TOML (or a string)."""
    if "=" not in text:
        raise InputError("--set", text, "KEY.PATH=VALUE, e.g. seed=3 or specimen.matrix.ball_radius_m=0.0025")
    key, raw = text.split("=", 1)
    try:
        value = tomllib.loads(f"v = {raw.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    return key.strip().split("."), value


class AmbiguousEntry(LookupError):
    """Several entries of an array of tables have the kind asked for."""


def array_entry(entries: list, part: str) -> dict:
    """The entry of an array of tables named by ``part``: its index, or its ``kind`` when one entry has it.

    Raises LookupError with what the array holds (or that the kind is ambiguous).
    """
    if part.isdigit() and int(part) < len(entries):
        return entries[int(part)]
    hits = [e for e in entries if isinstance(e, dict) and e.get("kind") == part]
    if len(hits) == 1:
        return hits[0]
    if hits:
        raise AmbiguousEntry(f"{len(hits)} entries of kind {part!r}: pick one by index (0..{len(entries) - 1})")
    kinds = ", ".join(str(e.get("kind", i)) if isinstance(e, dict) else str(i) for i, e in enumerate(entries))
    raise LookupError(f"{part} is not an index or a kind of the array (entries: {kinds})")


def case_data(name_or_path, preset: str | None = None, overrides=None) -> tuple:
    """The raw (unvalidated) case dict and where it came from.

    ``name_or_path`` is a built-in case name or a TOML file. Built-in cases (and user
    files that keep a ``[presets]`` table) get ``preset`` (default ``quick``) merged in.
    ``overrides`` is a list of ``KEY.PATH=VALUE`` strings applied last.
    """
    text = str(name_or_path)
    path = Path(text)
    if text in builtin_cases():
        data, source = _builtin_raw(text), f"built-in case {text}"
    elif path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise InputError("CASE", text, f"a built-in case ({', '.join(builtin_cases())}) or an existing TOML file")
        data, source = _read_toml(path, "CASE"), str(path)
    else:
        raise InputError("CASE", text, f"a built-in case ({', '.join(builtin_cases())}) or a .toml file")
    presets = data.pop("presets", {})
    if preset is not None or presets:
        chosen = preset or data.get("preset") or DEFAULT_PRESET
        if chosen not in PRESETS:
            raise InputError("--preset", chosen, f"one of {', '.join(PRESETS)}")
        if presets and chosen not in presets and preset is not None:
            raise InputError("--preset", chosen, f"a preset this case defines ({', '.join(presets)})")
        data = deep_merge(data, presets.get(chosen, {}))
        data["preset"] = chosen
    for item in overrides or []:
        keys, value = parse_override(item)
        node = data
        for k in keys[:-1]:
            if isinstance(node, list):  # an array of tables: an entry by index or kind, as --params takes
                try:
                    node = array_entry(node, k)
                except LookupError as exc:
                    raise InputError("--set", item, f"a path through tables; {exc}") from None
            else:
                node = node.setdefault(k, {})
            if not isinstance(node, (dict, list)):
                raise InputError("--set", item, f"a path through tables; {k} is a value")
        if isinstance(node, list):
            raise InputError("--set", item, "a value inside an array entry (PATH.ENTRY.KEY=VALUE), not a whole entry")
        node[keys[-1]] = value
    return data, source


def _drop_none(value):
    """TOML has no null: drop ``None`` values from tables and arrays (an unset optional)."""
    if isinstance(value, dict):
        return {k: _drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, (list, tuple)):
        return [_drop_none(v) for v in value if v is not None]
    return value


def to_toml(data: dict, header: str = "") -> str:
    """TOML text of a nested dict, written by tomli-w, after ``header`` as ``#`` comment lines.

    tomli-w (a maintained writer) replaced a hand-written one that could not write a table
    inside an array of tables and emitted invalid TOML for strings with control characters.
    """
    import tomli_w

    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    body = tomli_w.dumps(_drop_none(data))
    return "\n".join(lines) + ("\n\n" if lines else "") + body
