"""The study registry: every study `reproduce`, `run`, `resume` and `validate` know, in one table.

A study is a maker dataclass (its parameters and ``make(run)``, as the jobflow makers) that also
says how it meets the command line and its run directory:

- ``add_arguments(parser)`` (static): the study's own options; a flag of another study is an
  error (exit 2), since each study has its own subparser;
- ``from_args(case, args)`` (class method): the maker from a validated case and parsed options;
- ``inputs()``: what goes into ``inputs.json`` besides ``kind`` and ``case`` (results-relevant
  only; execution options go to the manifest), read back by ``from_inputs(case, inputs,
  progress, execution)`` on ``pavedem resume``;
- ``print_summary(summary)`` (static): the lines a user reads (the CLI sets the exit code).

A study registers a :class:`Study` here: its name (also the run kind), its case (a built-in name
or a TOML file), its maker, and the ``[test]`` kind it runs with the model that validates that
section. Adding a study is one module with its maker plus one :func:`register_study` call (the
built-in ones are listed below); ``docs/architecture.md`` has the recipe.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from pavedem.errors import InputError

__all__ = ["Study", "register_study", "get_study", "studies", "study_for_test", "check_test_section", "make_from_run"]


@dataclass(frozen=True)
class Study:
    """One registered study.

    Parameters
    ----------
    name : str
        ``pavedem reproduce NAME`` and the run kind in the manifest.
    case : str
        Its case: a built-in case name or the path of a TOML case file.
    maker : str
        ``"module:Class"`` of the maker dataclass (imported when the study is used).
    test_kind : str
        The ``[test] kind`` the study runs.
    test_model : str
        ``"module:Class"`` of the pydantic model of that ``[test]`` section.
    summary : str or None
        ``"module:Class"`` of the pydantic model of the run's ``summary.json``.
    check : str or None
        ``"module:function"``, ``f(case)`` -> the test model checked against the whole case
        (specimen shape, spans...); default the test model alone.
    runs_case_files : bool
        ``pavedem run CASE`` with this ``test_kind`` runs this study (one study per kind).
    help : str
        One line for ``pavedem reproduce --help``.
    """

    name: str
    case: str
    maker: str
    test_kind: str
    test_model: str
    summary: str | None = None
    check: str | None = None
    runs_case_files: bool = True
    help: str = ""

    def maker_class(self):
        return _attr(self.maker)

    def summary_model(self):
        """The study's ``summary.json`` model (None when it declares none)."""
        return _attr(self.summary) if self.summary else None

    def check_case(self, case, section_only: bool = False):
        """The study's validated ``[test]`` section of ``case`` (CaseInputError naming ``test.*`` on bad input);
        ``section_only``: the section's model alone, not the study's checks against the rest of the case."""
        from pavedem.config.validation import CaseInputError, validate_model

        try:
            if self.check and not section_only:
                return _attr(self.check)(case)
            return validate_model(_attr(self.test_model), case.test, case.name)
        except CaseInputError as exc:  # name the fields as the case file spells them
            problems = [
                (f if f.startswith("test.") or f == "(top level)" else f"test.{f}", v, e) for f, v, e in exc.problems
            ]
            raise CaseInputError(problems, case.name) from None


_STUDIES: dict[str, Study] = {}


def _attr(ref: str):
    module, name = ref.split(":")
    return getattr(importlib.import_module(module), name)


def register_study(study: Study) -> Study:
    """Add ``study`` (or replace the one of the same name); returns it."""
    if study.runs_case_files:
        for other in _STUDIES.values():
            if other.name != study.name and other.runs_case_files and other.test_kind == study.test_kind:
                raise ValueError(f"test kind {study.test_kind!r} is already run by study {other.name!r}")
    _STUDIES[study.name] = study
    return study


def studies() -> dict:
    """The registered studies by name."""
    return dict(_STUDIES)


def get_study(name: str) -> Study:
    if name not in _STUDIES:
        raise InputError("study", name, f"one of {', '.join(sorted(_STUDIES))}")
    return _STUDIES[name]


def study_for_test(kind) -> Study:
    """The study that ``pavedem run`` uses for a case whose ``[test] kind`` is ``kind``."""
    for s in _STUDIES.values():
        if s.runs_case_files and s.test_kind == kind:
            return s
    kinds = sorted(s.test_kind for s in _STUDIES.values() if s.runs_case_files)
    raise InputError("test.kind", kind, f"a workflow: {', '.join(kinds)}")


def check_test_section(case, whole_case: bool = True):
    """Validate ``case.test`` with its kind's model; None for a case without a ``[test]`` section.

    ``whole_case``: also the study's checks against the rest of the case (spans within the beam,
    the specimen's shape...), which ``validate`` and the studies make; loading a case checks the
    section alone, so that a specimen build of an edited mould is not refused for its test's spans.
    """
    if not case.test:
        return None
    study = study_for_test(case.test.get("kind"))
    if whole_case:
        return study.check_case(case)
    return study.check_case(case, section_only=True)


def make_from_run(run, progress: bool = True) -> dict:
    """Make (or resume) a study's run from its ``inputs.json``; finished steps are skipped."""
    from pavedem.config.case import Case, with_former_defaults
    from pavedem.config.validation import validate_model

    inputs = run.require_inputs(("kind", "case"))
    study = get_study(inputs["kind"])
    case = validate_model(Case, with_former_defaults(inputs["case"]), str(run.path / "inputs.json"))
    execution = run.manifest().get("execution", {})
    try:  # the maker's own keys (seeds, spans, rates ...); nothing is written yet
        maker = study.maker_class().from_inputs(case, inputs, progress=progress, execution=execution)
    except KeyError as exc:
        raise InputError(
            f"{run.path / 'inputs.json'}: {exc.args[0]}",
            "missing",
            f"the {study.name} inputs as written when the run was made",
        ) from None
    return maker.make(run)


# the built-in studies
for _s in (
    Study(
        "dfos-4pb",
        "dfos-4pb",
        "pavedem.workflows.dfos_4pb:DfosFourPointBending",
        "four_point_bending",
        "pavedem.workflows.bending:BendingTest",
        summary="pavedem.workflows.dfos_4pb:DfosSummary",
        check="pavedem.workflows.bending:bending_test",
        help="four-point bending with and without an embedded DFOS: strain correction coefficients",
    ),
    Study(
        "dfos-orthogonal",
        "dfos-4pb",
        "pavedem.workflows.dfos_orthogonal:DfosOrthogonal",
        "four_point_bending",
        "pavedem.workflows.bending:BendingTest",
        summary="pavedem.workflows.dfos_orthogonal:OrthogonalSummary",
        check="pavedem.workflows.bending:bending_test",
        runs_case_files=False,
        help="the L16 sweep of sensor modulus and size: coefficients, ranges, ANOVA",
    ),
    Study(
        "cai2013-csr",
        "cai2013-csr",
        "pavedem.workflows.cai2013:CaiCsr",
        "uniaxial_csr",
        "pavedem.workflows.cai2013:CsrTest",
        summary="pavedem.workflows.cai2013:CsrSummary",
        check="pavedem.workflows.cai2013:csr_test",
        help="uniaxial compression at constant strain rates: peak stress against rate",
    ),
    Study(
        "yi2021-dynmod",
        "yi2021-dynmod",
        "pavedem.workflows.yi2021:Yi2021DynamicModulus",
        "dynamic_modulus",
        "pavedem.workflows.yi2021:DynamicModulusTest",
        summary="pavedem.workflows.yi2021:DynamicModulusSummary",
        check="pavedem.workflows.yi2021:dynmod_test",
        help="dynamic modulus and phase angle per frequency and ageing state",
    ),
):
    register_study(_s)
