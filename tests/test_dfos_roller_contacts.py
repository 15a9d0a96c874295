"""dfos-4pb's roller contacts: with ``test.readopt = "walls"`` every ball-roller contact keeps the case's
wall law (Table 7: friction 0.5, kn = ks = 1e8 N/m) at every stage, and Condition I no longer depends on
the time step.

Without it a ball that leaves a roller facet and touches it again between two law passes gets YADE's
stock physics (here friction 0 and kn about 6.7e6 N/m, 15 x softer), and how many do depends on the step:
on this tiny beam the Condition I beam modulus was 90 MPa at the default step and 70 MPa at twice it
(measured 2026-12-22). With the walls re-adopted: 93.8 and 94.6 MPa; the exact law (a pass every step,
nothing to re-adopt) gave 92.1 MPa. The tolerance, 3 %, is the spread of those three.
"""

from __future__ import annotations

import pytest

from pavedem.config import load_case
from pavedem.workflows.bending import bending_step, bending_test, step_beam_modulus_pa
from pavedem.workflows.dfos_4pb import condition_cases, reference_params
from pavedem.workflows.specimen import specimen_inputs, specimen_step

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

TABLE7_WALL_FRICTION = 0.5
MODULUS_TOL = 0.03


@pytest.fixture(scope="module")
def condition_i(tmp_path_factory, tiny_beam_overrides):
    root = tmp_path_factory.mktemp("rollers")
    case = load_case("dfos-4pb", overrides=[*tiny_beam_overrides, "test.readopt=walls"])
    case_i, _ = condition_cases(case)
    spec = specimen_step(root / "specimen", specimen_inputs(case_i, case.seed), progress=False)
    runs = {}
    for safety in (0.4, 0.8):
        test = bending_test(case.model_copy(update={"test": dict(case.test, timestep_safety=safety)}))
        params = reference_params(case, test, spec / "bodies.npz")
        runs[safety] = bending_step(root, f"condition-I-{safety:g}", params, seed=case.seed, progress=False)
    return runs


def test_roller_contacts_keep_the_wall_law_at_every_stage(condition_i):
    for run in condition_i.values():
        friction = [float(f) for f in run["stages"]["roller_friction_mean"]]
        assert friction and all(f == pytest.approx(TABLE7_WALL_FRICTION) for f in friction), friction


def test_beam_modulus_does_not_depend_on_the_time_step(condition_i):
    small, large = (step_beam_modulus_pa(condition_i[s]) for s in (0.4, 0.8))
    assert small > 0
    assert abs(large - small) <= MODULUS_TOL * small, (small, large)
    assert condition_i[0.8]["summary"]["dt_s"] == pytest.approx(2 * condition_i[0.4]["summary"]["dt_s"])
