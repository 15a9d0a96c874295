"""Turn pydantic validation errors into pavedem InputErrors that name field, value and expectation."""

from __future__ import annotations

import re

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from pavedem.errors import InputError

__all__ = ["StrictModel", "SummaryModel", "validate_model", "CaseInputError", "repeated_tags"]


class StrictModel(BaseModel):
    """Base of every configuration model: unknown keys are errors, values are validated on assignment.

    Infinite and NaN floats are refused everywhere (``allow_inf_nan=False``): ``gt=0`` alone lets
    ``inf`` through (a mould height of inf started YADE; the gradation printed NaN counts).
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=True, frozen=False, allow_inf_nan=False)


class SummaryModel(BaseModel):
    """Base of a study's ``summary.json`` schema: the declared fields are required and typed, with
    their units in the description; further fields are kept (a summary is a document)."""

    model_config = ConfigDict(extra="allow")

    case: str = Field(description="case name")
    preset: str | None = Field(description="resolution preset")
    wall_time_s: float = Field(description="wall time of the command that made (or resumed) the run, s")


class CaseInputError(InputError):
    """One or more invalid fields of a case file (exit code 2); one line per field."""

    def __init__(self, problems: list, source: str = "case"):
        self.problems = problems
        field, value, expected = problems[0]
        super().__init__(field, value, expected)
        lines = [f"{source}: {len(problems)} invalid field(s)"]
        lines += [_line(f, v, e) for f, v, e in problems]
        self.args = ("\n".join(lines),)

    def __str__(self) -> str:
        return self.args[0]


_MISSING = "a value (this field is required)"


def _line(field: str, value, expected: str) -> str:
    """One problem line; a model-level check already names its fields and values in its message."""
    if value == "{...}" and ": expected " in expected:
        return f"  {field}: {expected}" if field != "(top level)" else f"  {expected}"
    if value == "{...}" and expected == _MISSING:  # pydantic hands the parent table as the value
        return f"  {field}: missing, expected {expected}"
    return f"  {field} = {value!r}: expected {expected}"


def _expected(err: dict) -> str:
    kind = err.get("type", "")
    msg = err.get("msg", "")
    if kind == "extra_forbidden":
        return "no such key (unknown keys are refused; check the spelling)"
    if kind == "missing":
        return _MISSING
    for prefix in ("Value error, ", "Input should be "):
        if msg.startswith(prefix):
            msg = msg[len(prefix) :]
    table = _INSTANCE_OF.match(msg)
    if table:  # a union's table member: say what it is, not how pydantic names it
        return f"a table ({table.group(1)})"
    return msg


# A union's members appear in pydantic's error locations by their schema names ("constrained-float",
# "StrengthSpec", "function-after[...]"). The location is followed through the input: an element
# that is a key (or index) of the input there is the user's and is kept; one that is not, and has
# the form of a schema name, is left out, and the members' messages for one field are joined by
# "or" into one line.
_UNION_MEMBER = re.compile(
    r"^(?:[A-Z][A-Za-z0-9]*|constrained-[a-z]+|float|int|str|bool|none|"
    r"(?:function-(?:after|before|wrap|plain)|list|dict|tuple|set|literal|nullable|tagged-union|"
    r"json-or-python|lax-or-strict|is-instance|chain)\[.*)$"
)
_INSTANCE_OF = re.compile(r"^a valid dictionary or instance of ([A-Za-z0-9_]+)$")


def _field_path(loc, data, kind: str) -> str:
    parts, node = [], data
    for i, p in enumerate(loc):
        if isinstance(node, dict) and p in node:
            node = node[p]
        elif isinstance(node, list) and isinstance(p, int) and 0 <= p < len(node):
            node = node[p]
        elif i == len(loc) - 1 and kind in ("extra_forbidden", "missing"):
            node = None  # the user's unknown key, or the missing one
        elif isinstance(p, str) and _UNION_MEMBER.match(p):
            continue  # a union member's schema name, not a field
        else:
            node = None  # past a value a validator reshaped: the rest is kept as it is
        parts.append(str(p))
    return ".".join(parts) or "(top level)"


def validate_model(model: type, data: dict, source: str = "case"):
    """``model.model_validate(data)``, raising :class:`CaseInputError` on bad input."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        merged: dict = {}  # field -> (value, [expected, ...]) in pydantic's order
        for err in exc.errors():
            value = err.get("input")
            if isinstance(value, dict):
                value = "{...}"
            expected = _expected(err)
            entry = merged.setdefault(_field_path(err["loc"], data, err.get("type", "")), (value, []))
            if expected not in entry[1]:
                entry[1].append(expected)
        problems = [(field, value, ", or ".join(exp)) for field, (value, exp) in merged.items()]
        raise CaseInputError(problems, source) from None


def repeated_tags(values, tag) -> list:
    """The values of ``values`` whose step tag ``tag(value)`` another value already has.

    A study runs one engine step per value under a directory named by its tag (``rate-0.005``,
    ``10hz``, ``span-100mm``): two values with one tag would share, and restart, one step.
    """
    seen, repeated = set(), []
    for v in values:
        t = tag(v)
        if t in seen:
            repeated.append(v)
        seen.add(t)
    return repeated
