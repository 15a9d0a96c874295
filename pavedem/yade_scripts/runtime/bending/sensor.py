"""The embedded FDM sensor of a bending beam: solver, coupling, surface bodies, bonds, read-out, state."""

# Engine side: standard library and numpy (and pavedem.fdm) only; yade imported inside functions.

from __future__ import annotations

import numpy as np

from pavedem.fdm.coupling import SensorCoupling
from pavedem.fdm.grid import box_grid, o_grid
from pavedem.fdm.material import ElasticMaterial
from pavedem.fdm.readout import core_axial_strain
from pavedem.fdm.solver import FDMSolver
from pavedem.fdm.yade_sensor import SURFACE_MASK, YadeSensorExchange, bond_to_nearest, build_surface, exchange_runner

__all__ = ["EmbeddedSensor", "sensor_grid", "fit_surface_radii"]


def sensor_grid(spec: dict):
    """The FDM grid of the sensor (local axis z along the sensor, origin at its start face centre).

    Circular: an O-grid with section zones of about D / zones_across; rectangular: a box
    grid of zones_across zones on the shorter side. Axial zones of ``axial_spacing_m``.
    """
    n_axial = max(2, round(spec["length_m"] / spec["axial_spacing_m"]))
    across = int(spec["zones_across"])
    if spec["section"] == "circular":
        h = spec["diameter_m"] / across
        n_core = max(2, int(np.ceil(np.pi * spec["diameter_m"] / (4 * h) - 1e-9)))
        n_ring = max(1, int(np.ceil(spec["diameter_m"] / 2 / (2 * h) - 1e-9)))
        return o_grid(spec["diameter_m"] / 2, spec["length_m"], n_core, n_ring, n_axial)
    w, h = spec["width_m"], spec["height_m"]
    size = min(w, h) / across
    return box_grid(w, h, spec["length_m"], max(across, round(w / size)), max(across, round(h / size)), n_axial)


def fit_surface_radii(
    surface_ids,
    surface_pos_m,
    ball_pos_m,
    ball_radius_m,
    radius_m: float,
    fill: float = 0.9,
    min_radius_m: float = 1e-7,
) -> np.ndarray:
    """Shrink each surface sphere to ``fill`` x its gap to the nearest ball surface (at most ``radius_m``).

    The surface spheres only carry contacts at the FDM grid points (the sensor's surface is
    the grid, and the contact laws give a surface sphere the stiffness of a matrix ball
    whatever its size), but their radius enters the contact geometry: a ball that touches
    the channel wall would overlap a full-size sphere by its radius, and the linear part of
    a parallel bond turns that overlap into a force of kn x overlap at the first step
    (measured: up to 960 N on one sphere of the quick beam, enough to strain a 300 MPa
    sensor by 7 % at once). Returns the radii (m).
    """
    from yade import O

    balls = np.asarray(ball_pos_m, float)
    r_ball = np.broadcast_to(np.asarray(ball_radius_m, float), (len(balls),))
    pts = np.asarray(surface_pos_m, float)
    radii = np.full(len(pts), float(radius_m))
    if len(balls):
        from scipy.spatial import cKDTree

        tree = cKDTree(balls)
        reach = float(radius_m + r_ball.max())
        for i, near in enumerate(tree.query_ball_point(pts, reach)):
            if near:
                gap = float(np.min(np.linalg.norm(balls[near] - pts[i], axis=1) - r_ball[near]))
                radii[i] = min(radius_m, max(fill * gap, min_radius_m))
    for bid, r in zip(surface_ids, radii.tolist()):
        O.bodies[int(bid)].shape.radius = r
    return radii


class EmbeddedSensor:
    """A sensor along x in the beam, coupled to YADE through driven surface spheres.

    Parameters
    ----------
    spec : dict
        ``section``, ``diameter_m`` / ``width_m`` / ``height_m``, ``length_m``, ``x0_m``
        (start of the sensor), ``y_m`` and ``z_m`` (its axis), ``modulus_pa``, ``poisson``,
        ``density_kg_m3``, ``zones_across``, ``axial_spacing_m``, ``mass_scaling``, and ``stable_step`` and
        ``mass_factor`` (sent when not ``"bound"`` and 1, how jobs ran before 2026-12-24).
    damping : float
        FLAC local damping of the sensor solver (the beam's quasi-static damping).
    exchange_every : int
        DEM steps between exchanges (the FDM sub-cycles over the interval).
    """

    def __init__(self, spec: dict, damping: float, exchange_every: int = 1, log_path=None):
        # the sensor sub-cycles over each exchange interval; spec["mass_factor"] > 1 (quasi-static runs
        # only, the bending test proves each stage static) lengthens its sub-step, spec["mass_scaling"]
        # makes one sub-step span the interval (statics unchanged either way)
        self.spec = dict(spec)
        material = ElasticMaterial(spec["modulus_pa"], spec["poisson"], spec["density_kg_m3"])
        # absent keys mean how jobs ran before they existed (the driver leaves them out then, so a job made
        # before 2026-12-24 keeps its parameters on resume: config.case.ADDED_FIELDS)
        self.solver = FDMSolver(
            sensor_grid(spec), material, local_damping=damping, stable_step=spec.get("stable_step", "bound")
        )
        if spec.get("mass_factor", 1.0) > 1.0:  # quasi-static runs only: statics unchanged
            self.solver.scale_mass(float(spec["mass_factor"]))
        self.coupling = SensorCoupling(
            self.solver,
            origin_m=(spec["x0_m"], spec["y_m"], spec["z_m"]),
            axis=(1.0, 0.0, 0.0),
            log_path=log_path,
            mass_scaling=bool(spec["mass_scaling"]),  # the driver always sends it (config.sensor)
        )
        self.exchange_every = int(exchange_every)
        self.exchange = None

    # -- scene ------------------------------------------------------------------------------
    def add_to_scene(
        self, material_id: int, ball_ids, ball_pos_m, ball_radius_m, surface_radius_m: float, bond_kn_n_m: float
    ) -> dict:
        """Add the surface spheres, bond the balls around the sensor to them, insert the exchange.

        Every ball whose centre lies within ``R + 2 r`` of the axis (R the sensor's half
        height, r the ball radius) and along the sensor is bonded to its nearest surface
        sphere, unstressed (the contact laws then take the bond over as mortar-sensor or
        aggregate-sensor). Surface spheres are shrunk where a ball is closer than their
        radius (:func:`fit_surface_radii`), so no contact starts compressed. Returns the
        surface body ids and the number of bonds.
        """
        from yade import O

        surface = build_surface(self.coupling, "spheres", surface_radius_m, material_id)
        pos = np.asarray(ball_pos_m, float)
        fit_surface_radii(surface["exchange_ids"], surface["bond_positions_m"], pos, ball_radius_m, surface_radius_m)
        s = self.spec
        half = s["diameter_m"] / 2 if s["section"] == "circular" else max(s["width_m"], s["height_m"]) / 2
        d_axis = np.hypot(pos[:, 1] - s["y_m"], pos[:, 2] - s["z_m"])
        along = (pos[:, 0] >= s["x0_m"]) & (pos[:, 0] <= s["x0_m"] + s["length_m"])
        reach = half + 2.0 * np.broadcast_to(np.asarray(ball_radius_m, float), d_axis.shape)
        near = np.flatnonzero(along & (d_axis <= reach))
        ids = np.asarray(ball_ids)[near]
        n_bonds = bond_to_nearest(ids, pos[near], surface, bond_kn_n_m, n_nearest=1)
        self.attach(surface["exchange_ids"])
        engines = list(O.engines)
        newton = next(j for j, e in enumerate(engines) if type(e).__name__ == "NewtonIntegrator")
        engines.insert(newton, exchange_runner(self.exchange_every))
        O.engines = engines
        return {"surface_ids": [int(i) for i in surface["exchange_ids"]], "n_sensor_bonds": int(n_bonds)}

    def attach(self, surface_ids) -> None:
        """Create and register the exchange for the surface bodies (also after a resume)."""
        self.exchange = YadeSensorExchange(self.coupling, list(surface_ids), every=self.exchange_every)
        self.exchange.register()

    # -- read-out ---------------------------------------------------------------------------
    def core_strain(self) -> tuple:
        """Global x positions (m) and axial strain of the core line, at the zone mid-planes."""
        z, strain = core_axial_strain(self.solver)
        return self.spec["x0_m"] + z, strain

    # -- checkpoints ------------------------------------------------------------------------
    def get_state(self) -> dict:
        c = self.coupling
        return {
            "u": self.solver.displacement_m.copy(),
            "v": self.solver.velocity_m_s.copy(),
            "time_s": c.time_s,
            "exchanges": c.exchanges,
            "solver_time_s": self.solver.time_s,
            "solver_steps": self.solver.steps_done,
        }

    def set_state(self, st: dict) -> None:
        self.solver.displacement_m = st["u"]
        self.solver.velocity_m_s = st["v"]
        self.solver.time_s, self.solver.steps_done = st["solver_time_s"], st["solver_steps"]
        self.coupling.time_s, self.coupling.exchanges = st["time_s"], st["exchanges"]

    @staticmethod
    def is_surface(body) -> bool:
        """True for the sensor's surface bodies (by their collision mask)."""
        return body.mask == SURFACE_MASK
