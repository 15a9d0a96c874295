"""The FDM sensor solver on closed-form cases: rigid motion, uniform strain, bar, stability, damping."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pavedem.errors import InputError, RunFailedError
from pavedem.fdm import ElasticMaterial, FDMSolver, box_grid, o_grid
from pavedem.fdm.readout import core_axial_strain
from pavedem.fdm.verify import end_face_forces, run_checks

MAT = ElasticMaterial(3.0e9, 0.25, 1080.0)
GRAD = np.array([[1.0, 0.3, -0.2], [0.1, -0.6, 0.4], [0.25, 0.15, 0.8]]) * 1e-3


def _grids():
    return [box_grid(4e-3, 6e-3, 20e-3, 2, 3, 5), o_grid(3e-3, 20e-3, 3, 2, 5)]


@pytest.mark.parametrize("grid", _grids(), ids=["box", "o-grid"])
def test_rigid_motion_gives_no_force(grid):
    solver = FDMSolver(grid, MAT)
    skew = np.array([[0.0, -1.0, 0.5], [1.0, 0.0, -0.2], [-0.5, 0.2, 0.0]]) * 1e-3
    solver.displacement_m = grid.points_m @ skew.T + np.array([1e-4, -2e-4, 3e-4])
    scale = MAT.modulus_pa * 1e-3 * 1e-6  # force of a 1e-3 strain on 1 mm2
    assert np.abs(solver.internal_force_n()).max() < 1e-9 * scale


@pytest.mark.parametrize("grid", _grids(), ids=["box", "o-grid"])
def test_linear_field_gives_uniform_strain_and_stress(grid):
    solver = FDMSolver(grid, MAT)
    solver.displacement_m = grid.points_m @ GRAD.T
    sym = 0.5 * (GRAD + GRAD.T)
    expected = np.array([sym[0, 0], sym[1, 1], sym[2, 2], 2 * sym[1, 2], 2 * sym[0, 2], 2 * sym[0, 1]])
    np.testing.assert_allclose(
        solver.zone_strain().reshape(-1, 6), np.broadcast_to(expected, (grid.n_zones, 6)), atol=1e-15
    )
    lam = MAT.modulus_pa * MAT.poisson_ratio / ((1 + MAT.poisson_ratio) * (1 - 2 * MAT.poisson_ratio))
    sxx = lam * np.trace(GRAD) + 2 * MAT.shear_modulus_pa * sym[0, 0]
    np.testing.assert_allclose(solver.zone_stress_pa()[..., 0], sxx, rtol=1e-12)
    # a uniform stress is self-equilibrated: no force on interior points, none in total
    force = solver.internal_force_n()
    assert np.abs(force.sum(axis=0)).max() < 1e-9 * np.abs(force).max()


def test_fast_plane_path_equals_generic_zone_path():
    grid = o_grid(3e-3, 20e-3, 2, 2, 6)
    solver = FDMSolver(grid, MAT)
    assert grid.axially_uniform
    u = np.random.default_rng(3).normal(size=solver._shape) * 1e-6
    op = solver._stiff
    generic = -solver._assemble(solver._zone_apply(op[..., :12], op[..., 12:], u))
    np.testing.assert_allclose(solver._internal_force(u), generic, rtol=1e-11, atol=1e-12 * np.abs(generic).max())


def test_lumped_mass_is_the_grid_mass():
    grid = o_grid(3e-3, 30e-3, 3, 2, 6)
    solver = FDMSolver(grid, MAT)
    # three components per point carry the same mass; the area-preserving O-grid has area pi R^2
    total = solver.physical_mass_kg.sum() / 3
    assert total == pytest.approx(MAT.density_kg_m3 * math.pi * 3e-3**2 * 30e-3, rel=1e-12)


def test_bar_under_end_force_strains_f_over_ea():
    grid = box_grid(4e-3, 4e-3, 24e-3, 2, 2, 6)
    solver = FDMSolver(grid, MAT, local_damping=0.8, density_scaling=True)
    start = grid.end_points("start")
    solver.fix(start, (2,))
    solver.fix(start[4], (0, 1))  # centre point of the 3 x 3 section
    solver.fix(start[7], (1,))  # point (w/2, 0): y fixed stops the spin about z, not the contraction
    force = 20.0
    end, f = end_face_forces(grid, "end", (0.0, 0.0, force / 16e-6))
    solver.set_external_force(end, f)
    solver.solve_static(1e-8)
    strain = force / (MAT.modulus_pa * 16e-6)
    _, core = core_axial_strain(solver)
    np.testing.assert_allclose(core, strain, rtol=1e-5)
    lateral = solver.zone_strain()[..., 0]
    np.testing.assert_allclose(lateral, -MAT.poisson_ratio * strain, rtol=1e-4)
    assert solver.displacement_m[end, 2].mean() == pytest.approx(strain * 24e-3, rel=1e-5)


def test_undamped_steps_at_the_stable_step_stay_bounded():
    grid = box_grid(4e-3, 4e-3, 20e-3, 2, 2, 10)
    solver = FDMSolver(grid, MAT)
    solver.fix(grid.end_points("start"))
    solver.velocity_m_s = np.random.default_rng(0).normal(size=(grid.n_points, 3)) * 1e-3
    solver.fix(grid.end_points("start"))
    e0 = solver.kinetic_energy_j()
    solver.step(3000)
    assert solver.kinetic_energy_j() < 10 * e0


def test_time_step_beyond_the_bound_is_reported_as_unstable():
    grid = box_grid(4e-3, 4e-3, 20e-3, 2, 2, 10)
    solver = FDMSolver(grid, MAT)
    solver.velocity_m_s = np.random.default_rng(0).normal(size=(grid.n_points, 3)) * 1e-3
    solver.time_step_s = 3.0 * solver.stable_time_step_s
    with pytest.raises(RunFailedError, match="unstable by step"):
        solver.step(2000)


def test_local_damping_removes_kinetic_energy():
    grid = box_grid(4e-3, 4e-3, 20e-3, 2, 2, 10)
    solver = FDMSolver(grid, MAT, local_damping=0.8)
    solver.fix(grid.end_points("start"))
    solver.displacement_m = np.random.default_rng(1).normal(size=(grid.n_points, 3)) * 1e-7
    solver.fix(grid.end_points("start"))
    solver.step(50)
    e_early = solver.kinetic_energy_j()
    solver.step(2000)
    assert solver.kinetic_energy_j() < 1e-3 * e_early


def test_prescribed_velocity_moves_points_at_that_speed():
    grid = box_grid(4e-3, 4e-3, 20e-3, 2, 2, 4)
    solver = FDMSolver(grid, MAT)
    end = grid.end_points("end")
    solver.fix(end, (2,), 0.01)
    solver.step(100)
    np.testing.assert_allclose(solver.displacement_m[end, 2], 0.01 * solver.time_s, rtol=1e-12)


def test_verify_suite_quick_passes():
    rows = run_checks(quick=True)
    failed = [(c.case, c.quantity, c.obtained, c.expected) for c in rows if not c.passed]
    assert not failed
    assert {"axial bar", "cantilever (default grid)", "patch test (distorted O-grid)", "P-wave (1-D strain bar)"} <= {
        c.case for c in rows
    }


def test_interface_springs_share_the_load_with_the_bar():
    # end face tied to anchors by springs proportional to its nodal areas (total k_tot):
    # F = (EA / L + k_tot) u_end, the bar and the springs in parallel (nu = 0: the springs act
    # in all three directions and would otherwise restrain the end face's lateral contraction)
    mat = ElasticMaterial(3.0e9, 0.0, 1080.0)
    grid = box_grid(4e-3, 4e-3, 24e-3, 2, 2, 6)
    solver = FDMSolver(grid, mat, local_damping=0.8)
    start = grid.end_points("start")
    solver.fix(start, (2,))
    solver.fix(start[4], (0, 1))
    solver.fix(start[7], (1,))
    area, length, force = 16e-6, 24e-3, 20.0
    end, f = end_face_forces(grid, "end", (0.0, 0.0, force / area))
    k_tot = 0.5 * mat.modulus_pa * area / length
    weights = f[:, 2] / f[:, 2].sum()
    dt_before = solver.stable_time_step_s
    solver.set_interface_springs(solver.point_index(end), k_tot * weights)
    assert solver.stable_time_step_s < dt_before
    solver.set_external_force(end, f)
    solver.solve_static(1e-9)
    expected = force / (mat.modulus_pa * area / length + k_tot)
    np.testing.assert_allclose(solver.displacement_m[end, 2], expected, rtol=1e-6)


def _kicked(grid, **kw):
    solver = FDMSolver(grid, MAT, **kw)
    solver.velocity_m_s = np.random.default_rng(3).normal(size=(grid.n_points, 3)) * 1e-3
    return solver


def _dense_stable_step_s(solver) -> float:
    """2 / omega_max from the dense eigenvalues of M^-1/2 (K + K_springs) M^-1/2, K assembled column by
    column from the solver's own internal force (small grids only)."""
    shape, n = solver.mass_kg.shape, solver.mass_kg.size
    inv_sqrt_m = 1.0 / np.sqrt(solver.mass_kg.reshape(-1))
    springs = np.zeros(shape)
    if solver._springs is not None:
        np.add.at(springs, solver._springs[0], solver._springs[1])
    columns = []
    for j in range(n):
        e = np.zeros(n)
        e[j] = 1.0
        columns.append((springs * e.reshape(shape) - solver._internal_force(e.reshape(shape))).reshape(-1))
    a = inv_sqrt_m[:, None] * np.array(columns).T * inv_sqrt_m[None, :]
    return 2.0 / np.sqrt(np.linalg.eigvalsh(0.5 * (a + a.T))[-1])


# symmetric grids whose top mode is orthogonal to a uniform start vector (a Lanczos run started from
# all ones converged 1-2 % below their omega_max^2)
SYMMETRIC = [_grids()[1], box_grid(4e-3, 4e-3, 20e-3, 3, 3, 8), o_grid(3e-3, 20e-3, 2, 1, 8)]


@pytest.mark.parametrize("grid", SYMMETRIC, ids=["o-grid-3-2-5", "box-3-3-8", "o-grid-2-1-8"])
def test_exact_stable_step_is_the_dense_eigenvalue_limit(grid):
    solver = FDMSolver(grid, MAT, stable_step="exact")
    assert not solver.stable_step_fallback
    assert solver.stable_time_step_s == pytest.approx(_dense_stable_step_s(solver), rel=1e-6)
    assert solver.stable_time_step_s > 1.1 * FDMSolver(grid, MAT).stable_time_step_s  # Gershgorin is conservative


@pytest.mark.parametrize("grid", _grids(), ids=["box", "o-grid"])
def test_exact_stable_step_is_the_central_difference_limit(grid):
    # 2 / omega_max is where central differences turn unstable: just below it an undamped free
    # grid keeps its energy, just above it the highest mode grows without bound
    exact = FDMSolver(grid, MAT, stable_step="exact").stable_time_step_s
    below = _kicked(grid, stable_step="exact")
    e0 = below.kinetic_energy_j()
    below.time_step_s = 0.98 * exact
    below.step(5000)
    assert below.kinetic_energy_j() < 2.0 * e0
    above = _kicked(grid, stable_step="exact")
    above.time_step_s = 1.03 * exact
    with pytest.raises(RunFailedError, match="unstable by step"):
        above.step(5000)


def test_exact_stable_step_with_damping_springs_and_mass_factor_in_the_sensors_order():
    # the embedded sensor: damped (the beam's 0.3), masses scaled first, interface springs at the
    # first exchange; the step it then uses must be stable, and the limit must be the dense one
    grid = box_grid(4e-3, 4e-3, 20e-3, 2, 2, 10)
    end = grid.end_points("end")
    solver = _kicked(grid, stable_step="exact", local_damping=0.3)
    free = solver.stable_time_step_s
    solver.scale_mass(4.0)
    solver.set_interface_springs(solver.point_index(end), np.full(len(end), 2.0e7))
    assert solver.stable_time_step_s < 2.0 * free  # the springs shorten it
    assert solver.stable_time_step_s == pytest.approx(_dense_stable_step_s(solver), rel=1e-6)
    e0 = solver.kinetic_energy_j()
    solver.step(5000)  # at its own time step (0.9 of the damped limit)
    assert solver.kinetic_energy_j() < e0
    # and the undamped limit with the springs is the true one: just above it the grid blows up
    above = _kicked(grid, stable_step="exact")
    above.scale_mass(4.0)
    above.set_interface_springs(above.point_index(end), np.full(len(end), 2.0e7))
    above.time_step_s = 1.03 * above.stable_time_step_s
    with pytest.raises(RunFailedError, match="unstable by step"):
        above.step(5000)


def test_unknown_stable_step_is_refused_by_name():
    with pytest.raises(InputError, match="sensor.stable_step"):
        FDMSolver(box_grid(4e-3, 4e-3, 20e-3, 2, 2, 4), MAT, stable_step="guess")
