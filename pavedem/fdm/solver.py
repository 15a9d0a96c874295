"""Explicit Lagrangian time stepping of the sensor grid (FLAC-style central differences, vectorised)."""

# Engine side: standard library, numpy and scipy only.
#
# Equations
# ---------
# Grid point i (a node of the hexahedral zones) carries a lumped mass m_i and obeys
#
#     m_i dv_i/dt = F_i = F_int,i + F_ext,i - k_i (u_i - a_i),         du_i/dt = v_i,
#
# (k_i, a_i: optional interface springs and their anchors, used by the DEM coupling),
# advanced with FLAC's central differences (velocities at half steps):
#
#     v^{n+1/2} = v^{n-1/2} + dt F^n / m,    u^{n+1} = u^n + dt v^{n+1/2}.
#
# The internal force is the sum over zones of -int_V B^T sigma dV with sigma = D eps and
# eps = B u, i.e. F_int = -sum_e K_e u_e. For a linear elastic material in small strain this
# is the same as FLAC's sequence (strain rate from the grid-point velocities, stress increment
# D eps_dot dt, nodal forces from the zone stresses), because the stress is the time integral
# of D B v = D B du/dt; here the zone operator K_e (see ``element.py``) is formed once and the
# zone stresses are evaluated from the displacements when asked for.
#
# Local damping (FLAC): F <- F - alpha |F| sign(v) on each degree of freedom (alpha = 0.8 is
# FLAC's default for static solves, 0 for dynamics).
#
# Stable step: for central differences with lumped masses dt < 2 / omega_max, and by
# Gershgorin's theorem omega_max^2 <= max_i sum_j |K_ij| / m_i <= max_i (sum_e sum_j |K_e,ij|) / m_i,
# so dt = safety x 2 min_i sqrt(m_i / r_i) with r_i the element-wise absolute row sums; this
# bound is rigorous, hence stable for any grid. Local damping can raise a force opposing the
# motion by (1 + alpha), so with damping dt is further divided by sqrt(1 + alpha). Density
# scaling (static solves only) sets m_i = r_i (dt_crit / 2)^2, dt_crit the physical stable
# step, so every degree of freedom has the same stable step. Interface springs add k_i to
# r_i. ``scale_mass`` multiplies every mass by a factor (quasi-static coupling only).
#
# ``stable_step="exact"`` uses the limit itself, dt_crit = 2 / omega_max with omega_max^2 the
# largest eigenvalue of M^-1 (K + K_springs), found by Lanczos iteration (scipy's eigsh on the
# symmetric M^-1/2 (K + K_springs) M^-1/2, one internal-force evaluation per iteration: 80
# iterations, 0.06 s for the 12,423 degrees of freedom of the quick DFOS grid). The bound is
# 1.30x (quick grid), 1.33x (medium) and 1.43x (paper grid) below it, so the exact step takes up to
# that many fewer sub-steps for the same interval (12 -> 10 per exchange on the quick beam: the
# sub-step count is rounded up). Both are computed with every degree of freedom
# free: fixing some can only lower omega_max (eigenvalue interlacing), so the step stays stable
# whatever the boundary conditions.
#
# Assumptions and limits: small strain (the grid coordinates are not updated: FLAC's
# small-strain mode; fine for sensor strains of order 1e-3); linear elastic isotropic
# material; no gravity unless given as external forces; rigid-body modes must be removed by
# the boundary conditions for a static solve to converge.
#
# Layout and speed: state arrays have shape (3 P, L + 1): row 3 p + c is component c of
# section point p, column k is plane k. On an axially uniform grid (the usual case) plane k
# receives K_tb u_{k-1} + (K_bb + K_tt) u_k + K_bt u_{k+1} from its two slabs, with one set of
# 12 x 12 blocks per section zone: a step gathers the 12 rows of each section zone
# (contiguous rows), applies the three blocks with one batched BLAS product, adds the
# neighbour-plane terms as one-element shifts of the flat array, and scatters the rows back
# with a sparse 0/1 matrix (about 1.3e7 zone updates per CPU second on this machine for the
# 400 mm sensor at 1 mm). Distorted grids fall back to per-zone operators (einsum).

from __future__ import annotations

import numpy as np
from scipy import sparse

from pavedem.errors import InputError, RunFailedError
from pavedem.fdm.element import elasticity_matrix, zone_operators
from pavedem.fdm.grid import ExtrudedGrid
from pavedem.fdm.material import ElasticMaterial

__all__ = ["FDMSolver"]


class FDMSolver:
    """Explicit dynamic (or damped static) solver of a linear elastic extruded grid.

    Parameters
    ----------
    grid : ExtrudedGrid
        The sensor grid (m).
    material : ElasticMaterial
        Elastic constants and density.
    local_damping : float
        FLAC local damping coefficient alpha in [0, 1) (0: undamped dynamics).
    density_scaling : bool
        Scale nodal masses so that every degree of freedom has the same stable step
        (static solves only: the dynamics are no longer physical).
    safety_factor : float
        Fraction of the stable step used as the time step.
    stable_step : {"bound", "exact"}
        "bound": Gershgorin's bound on omega_max (rigorous, no iteration); "exact": the largest
        eigenvalue of M^-1 K by Lanczos iteration (the central-difference limit; 1.3-1.4x the
        bound's step on the DFOS grids).
    """

    def __init__(
        self,
        grid: ExtrudedGrid,
        material: ElasticMaterial,
        local_damping: float = 0.0,
        density_scaling: bool = False,
        safety_factor: float = 0.9,
        stable_step: str = "bound",
    ):
        if not isinstance(grid, ExtrudedGrid):
            raise InputError("sensor.grid", type(grid).__name__, "an ExtrudedGrid (box_grid or o_grid)")
        if not isinstance(material, ElasticMaterial):
            raise InputError("sensor.material", type(material).__name__, "an ElasticMaterial")
        if not 0.0 <= local_damping < 1.0:
            raise InputError("sensor.local_damping", local_damping, "a coefficient 0 <= alpha < 1")
        if not 0.0 < safety_factor <= 1.0:
            raise InputError("sensor.safety_factor", safety_factor, "a fraction 0 < f <= 1")
        if stable_step not in ("bound", "exact"):
            raise InputError("sensor.stable_step", stable_step, '"bound" (Gershgorin) or "exact" (eigenvalue)')
        self.stable_step = stable_step
        self.stable_step_fallback = False  # True when Lanczos did not converge and the bound was used
        self.grid = grid
        self.material = material
        self.local_damping = float(local_damping)
        self.d_matrix_pa = elasticity_matrix(material.modulus_pa, material.poisson_ratio)
        n_t = len(grid.section_zones)
        corners = grid.zone_corners_m()  # (T, L, 8, 3)
        if grid.axially_uniform:
            corners = corners[:, :1]
        try:
            ops = zone_operators(corners.reshape(-1, 8, 3), self.d_matrix_pa, material.density_kg_m3)
        except ValueError as exc:
            raise InputError("sensor.grid", grid.kind, f"a grid without inverted zones ({exc})") from exc
        n_k = corners.shape[1]
        self._stiff = ops["stiffness"].reshape(n_t, n_k, 24, 24)
        self._strain_op = ops["mean_strain"].reshape(n_t, n_k, 6, 24)
        self.zone_volume_m3 = np.broadcast_to(ops["volume"].reshape(n_t, n_k), (n_t, grid.n_planes - 1)).copy()
        self._shape = (3 * grid.n_section_points, grid.n_planes)
        self._rows = (3 * grid.section_zones[:, :, None] + np.arange(3)).reshape(-1)
        self._scatter = sparse.csr_matrix(
            (np.ones(len(self._rows)), (self._rows, np.arange(len(self._rows)))),
            shape=(self._shape[0], len(self._rows)),
        )
        mass_e = np.repeat(ops["mass"], 3, axis=1).reshape(n_t, n_k, 24)
        row_abs = np.abs(ops["stiffness"]).sum(axis=2).reshape(n_t, n_k, 24)
        self.physical_mass_kg = self._assemble(mass_e.transpose(0, 2, 1))
        self._row_abs = self._assemble(row_abs.transpose(0, 2, 1))
        self.mass_kg = self.physical_mass_kg
        self._springs = None  # (index, stiffness per dof, anchor displacements)
        self.stable_time_step_s = self._stable_step_s(self._row_abs)
        # Local damping multiplies a force opposing the motion by up to (1 + alpha), which acts
        # as a stiffer spring: the step shrinks by 1 / sqrt(1 + alpha) to stay stable.
        self.time_step_s = safety_factor * self.stable_time_step_s / np.sqrt(1.0 + self.local_damping)
        if density_scaling:
            self.mass_kg = self._row_abs * (self.stable_time_step_s / 2.0) ** 2
        else:
            self.mass_kg = self.physical_mass_kg.copy()
        self._u = np.zeros(self._shape)
        self._v = np.zeros(self._shape)
        self._f_ext = np.zeros(self._shape)
        self._free = np.ones(self._shape)
        self._inv_mass_free = self._free / self.mass_kg
        self.time_s = 0.0
        self.steps_done = 0
        self.safety_factor = float(safety_factor)

    # ----------------------------------------------------------------- interface springs
    def set_interface_springs(self, index, stiffness_n_m) -> float:
        """Tie the points of a ``point_index`` to anchors by springs of the given stiffness (N/m).

        The spring force -k (u - u_anchor) is added at every step, with the anchors at the
        current displacements (``anchor_interface_springs`` moves them). A coupling uses it to
        give the FDM the stiffness of the DEM bonds on its surface over a sub-cycled
        interval: the force the DEM sent is updated for the FDM's own motion during the
        interval, so the exchange stays stable when the DEM step exceeds 2 sqrt(m / k) of
        a surface grid point. Returns the new stable step (s); ``time_step_s`` is lowered
        to fit it if needed.
        """
        k = np.repeat(np.asarray(stiffness_n_m, dtype=float).reshape(-1), 3)
        if k.shape != index[0].shape or np.any(k < 0) or not np.all(np.isfinite(k)):
            raise InputError("sensor.interface_stiffness_n_m", "shape or sign", "one finite stiffness >= 0 per point")
        self._springs = (index, k, self._u[index].copy())
        row_abs = self._row_abs.copy()
        np.add.at(row_abs, index, k)
        self.stable_time_step_s = self._stable_step_s(row_abs)
        self.time_step_s = min(
            self.time_step_s, self.safety_factor * self.stable_time_step_s / np.sqrt(1.0 + self.local_damping)
        )
        return self.stable_time_step_s

    def _stable_step_s(self, row_abs: np.ndarray) -> float:
        """2 / omega_max (s) with the current masses and springs: bounded (Gershgorin) or exact.

        ``row_abs``: the element-wise absolute row sums of K + K_springs (state layout).
        """
        bound = float(2.0 * np.sqrt(np.min(self.mass_kg / row_abs)))
        if self.stable_step == "bound":
            return bound
        from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh

        inv_sqrt_m = 1.0 / np.sqrt(self.mass_kg)
        shape, n = self._shape, self.mass_kg.size
        springs = np.zeros(shape)
        if self._springs is not None:
            np.add.at(springs, self._springs[0], self._springs[1])

        def matvec(x):  # M^-1/2 (K + K_springs) M^-1/2 x, K x = -F_int(x)
            y = x.reshape(shape) * inv_sqrt_m
            return ((springs * y - self._internal_force(y)) * inv_sqrt_m).reshape(-1)

        op = LinearOperator((n, n), matvec=matvec, dtype=float)
        # A random start vector: a symmetric one (all ones) can miss the top mode of a symmetric
        # grid altogether, and Lanczos then converges to the next eigenvalue down (a step 1-2 %
        # too long on small box and O-grids; a review found it, 2026-12-24). Seeded: the same
        # grid gives the same step.
        v0 = np.random.default_rng(0).standard_normal(n)
        try:
            lam = eigsh(op, k=1, which="LA", tol=1e-8, v0=v0, return_eigenvectors=False)[0]
        except ArpackNoConvergence:
            self.stable_step_fallback = True
            return bound  # the rigorous bound is always safe
        self.stable_step_fallback = False
        # Lanczos' Ritz value approaches omega_max^2 from below (to within tol; the safety factor
        # covers that); the bound is a floor the exact step can never be under
        return max(bound, float(2.0 / np.sqrt(lam)))

    def scale_mass(self, factor: float) -> None:
        """Multiply every grid-point mass by ``factor`` (>= 1): the stable step grows by sqrt(factor).

        For quasi-static runs only (the inertia is no longer physical); ``physical_mass_kg``
        keeps the true masses.
        """
        if not factor >= 1.0:
            raise InputError("sensor.mass_factor", factor, "a factor >= 1")
        self.mass_kg = self.mass_kg * factor
        self._inv_mass_free = self._free / self.mass_kg
        self.stable_time_step_s *= float(np.sqrt(factor))
        self.time_step_s *= float(np.sqrt(factor))

    def anchor_interface_springs(self) -> None:
        """Put the spring anchors at the current displacements (the springs carry no force)."""
        if self._springs is not None:
            index, k, _ = self._springs
            self._springs = (index, k, self._u[index].copy())

    # ----------------------------------------------------------------- layout helpers
    def _to_state(self, per_point: np.ndarray) -> np.ndarray:
        """(N, 3) per-grid-point array -> (3 P, L + 1) state layout."""
        g = self.grid
        return np.ascontiguousarray(per_point.reshape(g.n_planes, g.n_section_points * 3).T)

    def _to_points(self, state: np.ndarray) -> np.ndarray:
        """(3 P, L + 1) state layout -> (N, 3) per-grid-point array (a copy)."""
        return np.ascontiguousarray(state.T).reshape(-1, 3)

    def _state_index(self, points, components) -> tuple[np.ndarray, np.ndarray]:
        points = np.asarray(points, dtype=np.int64).reshape(-1)
        if points.size and (points.min() < 0 or points.max() >= self.grid.n_points):
            raise InputError("sensor.points", int(points.max()), f"grid-point indices in [0, {self.grid.n_points})")
        comps = np.asarray(components, dtype=np.int64).reshape(-1)
        k, p = np.divmod(points, self.grid.n_section_points)
        rows = (3 * p[:, None] + comps[None, :]).ravel()
        cols = np.repeat(k, len(comps))
        return rows, cols

    def _zone_apply(self, left: np.ndarray, right: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Apply per-zone operators [left | right] (T, Lk, r, 12) to the corner values: (T, r, L)."""
        n_t = left.shape[0]
        g = state[self._rows].reshape(n_t, 12, -1)
        if left.shape[1] == 1:
            return np.matmul(left[:, 0], g[:, :, :-1]) + np.matmul(right[:, 0], g[:, :, 1:])
        return np.einsum("tkij,tjk->tik", left, g[:, :, :-1]) + np.einsum("tkij,tjk->tik", right, g[:, :, 1:])

    def _assemble(self, zone_values: np.ndarray) -> np.ndarray:
        """Sum per-zone corner values (T, 24, L or 1) into the (3 P, L + 1) state layout."""
        n_t = zone_values.shape[0]
        n_l = self._shape[1] - 1
        zone_values = np.broadcast_to(zone_values, (n_t, 24, n_l))
        h = np.zeros((n_t, 12, n_l + 1))
        h[:, :, :-1] = zone_values[:, :12]
        h[:, :, 1:] += zone_values[:, 12:]
        return np.asarray(self._scatter @ h.reshape(n_t * 12, n_l + 1))

    # ----------------------------------------------------------------- forces and step
    def _plane_operators(self) -> None:
        """Per section zone, the operators from planes k-1, k, k+1 onto plane k (uniform grids).

        With the zone stiffness split into bottom (b) and top (t) corner blocks, plane k
        receives K_tb u_{k-1} + (K_bb + K_tt) u_k + K_bt u_{k+1} from its two slabs; the end
        planes have one slab only, which the end corrections restore.
        """
        k = self._stiff[:, 0]
        k_bb, k_bt, k_tb, k_tt = k[:, :12, :12], k[:, :12, 12:], k[:, 12:, :12], k[:, 12:, 12:]
        # [0]: to the plane above from the plane below, [1]: within the plane, [2]: to the plane below
        self._stacked = np.ascontiguousarray(np.stack([k_tb, k_bb + k_tt, k_bt]))
        self._end_corrections = (np.ascontiguousarray(k_tt), np.ascontiguousarray(k_bb))
        n_t, n_l1 = k.shape[0], self._shape[1]
        self._buf_r = np.empty((3, n_t, 12, n_l1))

    def _internal_force(self, u_state: np.ndarray) -> np.ndarray:
        if not self.grid.axially_uniform:
            op = self._stiff
            return -self._assemble(self._zone_apply(op[..., :12], op[..., 12:], u_state))
        if not hasattr(self, "_stacked"):
            self._plane_operators()
        n_t = self._stacked.shape[1]
        g = u_state[self._rows].reshape(n_t, 12, -1)
        r = self._buf_r
        np.matmul(self._stacked, g[None], out=r)
        # Shift by one plane = one element of the flat (T, 12, L + 1) layout; zeroing the
        # columns that have no neighbour makes the wrap-around between rows add nothing.
        r[0, :, :, -1] = 0.0
        r[2, :, :, 0] = 0.0
        h = r[1]
        flat = h.reshape(-1)
        flat[1:] += r[0].reshape(-1)[:-1]
        flat[:-1] += r[2].reshape(-1)[1:]
        k_tt, k_bb = self._end_corrections
        h[:, :, 0] -= np.einsum("tij,tj->ti", k_tt, g[:, :, 0])
        h[:, :, -1] -= np.einsum("tij,tj->ti", k_bb, g[:, :, -1])
        return -np.asarray(self._scatter @ h.reshape(n_t * 12, -1))

    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` central-difference steps of ``time_step_s``.

        Raises
        ------
        RunFailedError
            If the state is no longer finite after the steps (the FDM went unstable).
        """
        dt = self.time_step_s
        alpha = self.local_damping
        u, v = self._u, self._v
        tmp = np.empty_like(u)
        with np.errstate(over="ignore", invalid="ignore"):  # a blow-up is reported below
            for i in range(int(n_steps)):
                self._one_step(u, v, tmp, dt, alpha)
                if i % 500 == 499 and not np.isfinite(u[:, -1].sum()):
                    n_steps = i + 1
                    break
        self.steps_done += int(n_steps)
        self.time_s += int(n_steps) * dt
        if not np.isfinite(u.sum() + v.sum()):
            raise RunFailedError(
                f"the FDM sensor went unstable by step {self.steps_done} (t = {self.time_s:.6g} s, dt = {dt:.3g} s)"
            )

    def _one_step(self, u, v, tmp, dt, alpha) -> None:
        """One central-difference step, vectorised over the grid (no loop over zones or points)."""
        force = self._total_force(u)
        if alpha:  # F <- F (1 - alpha sign(F v)) = F - alpha |F| sign(v)
            np.multiply(force, v, out=tmp)
            np.sign(tmp, out=tmp)
            tmp *= -alpha
            tmp += 1.0
            force *= tmp
        force *= self._inv_mass_free
        force *= dt
        v += force
        np.multiply(v, dt, out=tmp)
        u += tmp

    def _total_force(self, u: np.ndarray) -> np.ndarray:
        """Internal + external + interface-spring forces on every degree of freedom (state layout)."""
        force = self._internal_force(u)
        force += self._f_ext
        if self._springs is not None:
            index, k, anchor = self._springs
            force[index] -= k * (u[index] - anchor)
        return force

    def unbalanced_force_ratio(self) -> float:
        """max |F_int + F_ext + F_springs| over free degrees of freedom / max nodal force magnitude (FLAC's ratio)."""
        f_int = self._internal_force(self._u)
        unbalanced = np.abs(self._total_force(self._u) * self._free).max()
        scale = max(np.abs(f_int).max(), np.abs(self._f_ext).max())
        return float(unbalanced / scale) if scale > 0 else 0.0

    def solve_static(self, ratio_tolerance: float = 1e-6, max_steps: int = 200_000, check_every: int = 200) -> int:
        """Step until the unbalanced force ratio is below ``ratio_tolerance``; returns the steps taken.

        Raises
        ------
        RunFailedError
            If the ratio is not reached within ``max_steps`` or the solver goes unstable.
        """
        start = self.steps_done
        while self.steps_done - start < max_steps:
            self.step(check_every)
            ratio = self.unbalanced_force_ratio()
            if ratio < ratio_tolerance:
                return self.steps_done - start
        raise RunFailedError(
            f"the FDM static solve did not reach an unbalanced force ratio of {ratio_tolerance:g} in {max_steps} steps (ratio {ratio:.3g})"
        )

    # ----------------------------------------------------------------- boundary conditions
    def fix(self, points, components=(0, 1, 2), velocity_m_s=0.0) -> None:
        """Fix degrees of freedom of grid points, optionally at a prescribed velocity (m/s)."""
        rows, cols = self._state_index(points, components)
        self._free[rows, cols] = 0.0
        self._v[rows, cols] = np.broadcast_to(
            np.asarray(velocity_m_s, dtype=float), (len(np.atleast_1d(points)), len(np.atleast_1d(components)))
        ).ravel()
        self._inv_mass_free = self._free / self.mass_kg

    def release(self, points, components=(0, 1, 2)) -> None:
        """Free degrees of freedom fixed before."""
        rows, cols = self._state_index(points, components)
        self._free[rows, cols] = 1.0
        self._inv_mass_free = self._free / self.mass_kg

    def set_external_force(self, points, force_n) -> None:
        """Set the external force (N) on grid points, (n, 3) or (3,); other points keep theirs."""
        rows, cols = self._state_index(points, (0, 1, 2))
        n = len(np.atleast_1d(points))
        self._f_ext[rows, cols] = np.broadcast_to(np.asarray(force_n, dtype=float), (n, 3)).ravel()

    def point_index(self, points) -> tuple[np.ndarray, np.ndarray]:
        """Precomputed state index of grid points, for the repeated ``*_at`` accessors (coupling)."""
        return self._state_index(points, (0, 1, 2))

    def displacement_at(self, index) -> np.ndarray:
        """Displacements (n, 3) (m) of the points of a ``point_index``."""
        return self._u[index].reshape(-1, 3)

    def set_external_force_at(self, index, force_n: np.ndarray) -> None:
        """Set the external forces (n, 3) (N) of the points of a ``point_index``."""
        self._f_ext[index] = np.asarray(force_n, dtype=float).reshape(-1)

    def external_force_total_n(self) -> np.ndarray:
        """Sum of the external forces over the grid (3,) (N)."""
        return self._f_ext.reshape(self.grid.n_section_points, 3, -1).sum(axis=(0, 2))

    def clear_external_force(self) -> None:
        """Remove every external force."""
        self._f_ext[:] = 0.0

    # ----------------------------------------------------------------- outputs
    @property
    def displacement_m(self) -> np.ndarray:
        """Grid-point displacements (N, 3) (m), a copy."""
        return self._to_points(self._u)

    @displacement_m.setter
    def displacement_m(self, value) -> None:
        self._u[:] = self._to_state(np.asarray(value, dtype=float))

    @property
    def velocity_m_s(self) -> np.ndarray:
        """Grid-point velocities (N, 3) (m/s), a copy."""
        return self._to_points(self._v)

    @velocity_m_s.setter
    def velocity_m_s(self, value) -> None:
        self._v[:] = self._to_state(np.asarray(value, dtype=float))

    @property
    def external_force_n(self) -> np.ndarray:
        """External forces on the grid points (N, 3) (N), a copy."""
        return self._to_points(self._f_ext)

    def internal_force_n(self) -> np.ndarray:
        """Internal (zone) forces on the grid points (N, 3) (N); at fixed points minus the reaction."""
        return self._to_points(self._internal_force(self._u))

    def zone_strain(self) -> np.ndarray:
        """Volume-average strain of every zone (T, L, 6), Voigt xx, yy, zz, yz, xz, xy (engineering shear)."""
        op = self._strain_op
        return self._zone_apply(op[..., :12], op[..., 12:], self._u).transpose(0, 2, 1)

    def zone_stress_pa(self) -> np.ndarray:
        """Zone stresses (T, L, 6) (Pa, tension positive), sigma = D eps."""
        return self.zone_strain() @ self.d_matrix_pa.T

    def kinetic_energy_j(self) -> float:
        """sum 1/2 m v^2 over grid points with the (possibly scaled) masses (J)."""
        return float(0.5 * np.sum(self.mass_kg * self._v**2))
