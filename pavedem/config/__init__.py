"""Case files: validated configuration of every run (TOML, SI units, built-in studies)."""

from __future__ import annotations

from pavedem.config.loader import PRESETS, builtin_cases, case_data, to_toml

__all__ = ["load_case", "builtin_cases", "case_data", "PRESETS", "to_toml", "case_description"]


def load_case(name_or_path, preset: str | None = None, overrides=None):
    """Read, merge (preset, overrides) and validate a case; raise CaseInputError (exit 2) on bad input.

    The ``[test]`` section is checked by the model of the study its ``kind`` names (the study
    registry): an unknown or misspelt test key is refused here; ``validate`` and the studies also
    check it against the rest of the case.
    """
    from pavedem.config.case import Case
    from pavedem.config.validation import validate_model
    from pavedem.workflows.registry import check_test_section

    data, source = case_data(name_or_path, preset, overrides)
    case = validate_model(Case, data, source)
    check_test_section(case, whole_case=False)
    if case.specimen.method == "ball_array":  # the aggregate meshes are read (and checked) now, not mid-run
        from pavedem.config.meshes import resolve_templates

        resolve_templates(case.specimen.aggregates.templates)
    return case


def case_description(name: str) -> str:
    """The one-line description of a built-in case."""
    data, _ = case_data(name)
    return data.get("description", "").strip().splitlines()[0] if data.get("description") else ""
