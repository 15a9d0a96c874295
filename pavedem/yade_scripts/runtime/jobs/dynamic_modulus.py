"""Job `dynamic_modulus`: a bonded cylinder between platens under haversine axial compression at one frequency."""

from __future__ import annotations

import math
import time

import numpy as np

from pavedem.yade_scripts.runtime import state
from pavedem.yade_scripts.runtime.bending.rollers import force_z_n, set_velocity
from pavedem.yade_scripts.runtime.loop import run_steps
from pavedem.yade_scripts.runtime.scene import bonded_engines, end_bonding
from pavedem.yade_scripts.runtime.timestep import contact_timestep_s

__all__ = ["run", "DEFAULTS", "HaversineDriver", "platen_displacement_m", "rod_inertia", "ROD_GAUGE_COEFFICIENT"]

# |E*| read from the top force over the middle-half gauge of a rod fixed at the bottom and driven at the top:
# E_app / E = 1 - ROD_GAUGE_COEFFICIENT theta^2 + O(theta^4), theta = w H / c (see rod_inertia)
ROD_GAUGE_COEFFICIENT = 35.0 / 96.0

# The one copy of the job's defaults: the driver's `[test]` model (pavedem.workflows.yi2021.DynamicModulusTest)
# takes its defaults from here (the engine side cannot import pydantic), so the two cannot disagree.
DEFAULTS = {
    "specimen_file": None,  # NPZ with pos_m (N,3), radius_m (N,), phase (N,) [, aggregate_id]
    "contacts": None,  # LawTable parameters ([contacts].to_job()); required
    "cylinder": {"radius_m": 0.05, "height_m": 0.15},
    "loading": {
        "frequency_hz": 25.0,  # physical (lab) frequency
        # scaled-time frequency (the study's default, issue 15: the job had None); None = physical (time scale 1)
        "simulated_frequency_hz": 1000.0,
        "n_cycles": 5,
        "fit_cycles": 3.0,
        "seating_strain": 5e-5,  # static pre-strain reached before the cycles (keeps the platen in contact)
        "seating_cycles": 0.5,  # length of the (half-cosine) seating ramp, in simulated periods
        "peak_strain": 1e-4,  # peak-to-peak haversine strain (cyclic amplitude = half of it)
        "samples_per_cycle": 40,
        "chunk_steps": 200,
        "law_passes_per_cycle": 20.0,  # the study's default (issue 15: the job had None); None: adaptive
    },
    # YADE's own CohFrictPhys for contacts the law table leaves alone (balls of one aggregate when the
    # table has no "interior" pair: bonded, aggregate modulus, strong) and until the first pass
    "material": {"young_pa": 55.0e9, "poisson": 0.25, "density_kg_m3": 2400.0, "cohesion_pa": 1.0e9},
    "bond_detection_factor": 1.05,
    "density_scaling": 1.0,
    "timestep_safety": 0.4,
    "damping": 0.05,  # YADE's local damping (non-physical; small, see rod_inertia)
    "gauge_fraction": 0.5,  # middle part of the height over which the specimen strain is measured
    "law_pass_interval": None,  # fixed contact-law pass interval (steps); None: law_passes_per_cycle or adaptive
    # passes per simulated cycle (k = steps per cycle / this): the passes (the parallel bond's
    # compression/tension switch and slider act there) fall at the same points of the cycle at every time
    # scaling; the pass schedule moves |E*| by a few %; None: adaptive
}

_PHASE_NAMES = {1: "aggregate", 2: "mortar"}


def _merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(base[k], v) if isinstance(v, dict) and isinstance(base.get(k), dict) else v
    return out


def time_scale(loading: dict) -> float:
    """Factor S of the scaled run: the load goes S times faster and every viscosity is divided by S.

    For Burgers contacts this is the same test in scaled time (McDowell et al. 2009): the
    dimensionless groups ``eta omega / K`` are unchanged. Elastic contacts do not see it; only
    inertia does, which is why the driver checks a run at half the scaling.
    """
    f_sim = loading.get("simulated_frequency_hz") or loading["frequency_hz"]
    return float(f_sim) / float(loading["frequency_hz"])


def platen_displacement_m(time_s: float, height_m: float, loading: dict) -> float:
    """Downward travel of the top platen at scaled time ``time_s`` (m).

    Seating ramp ``u = u_s (1 - cos(pi t / t_r)) / 2`` for ``t < t_r`` (starts and ends at rest,
    so it launches no velocity step into the specimen), then the haversine
    ``u = u_s + u_p (1 - cos(2 pi f_sim (t - t_r))) / 2`` (AASHTO TP62 style compression-only
    loading), ``u_s = seating_strain H``, ``u_p = peak_strain H``, ``t_r = seating_cycles / f_sim``.
    """
    f_sim = time_scale(loading) * loading["frequency_hz"]
    t_ramp = loading["seating_cycles"] / f_sim
    u_s = loading["seating_strain"] * height_m
    if time_s < t_ramp:
        return u_s * (1.0 - math.cos(math.pi * time_s / t_ramp)) / 2.0
    u_p = loading["peak_strain"] * height_m
    return u_s + u_p * (1.0 - math.cos(2.0 * math.pi * f_sim * (time_s - t_ramp))) / 2.0


def rod_inertia(
    simulated_frequency_hz: float, height_m: float, modulus_pa: float, bulk_density_kg_m3: float, damping: float = 0.0
) -> dict:
    """A-priori size of the inertial error of the scaled test, from an elastic rod (1-D wave equation).

    A rod of height H, fixed at the bottom, the top displaced by ``U e^{i w t}``:
    ``u(x) = U sin(k x) / sin(k H)``, ``k = w / c``, ``c = sqrt(E / rho)``, ``theta = k H = w H / c``
    (w the simulated angular frequency: ``2 pi / theta`` wave transits ``H / c`` per period).
    Top stress ``E U k cos(theta) / sin(theta)``, bottom stress ``E U k / sin(theta)``, strain
    between ``H/4`` and ``3H/4`` (the job's gauge, ``gauge_fraction`` 0.5)
    ``2 U cos(theta/2) sin(theta/4) / (sin(theta) H / 2)``, so

    ``E_app / E = theta cos(theta) / (4 cos(theta/2) sin(theta/4)) = 1 - (35/96) theta^2 + O(theta^4)``,
    ``F_bottom / F_top = 1 / cos(theta) = 1 + theta^2 / 2 + ...``:

    inertia lowers the modulus read and raises the bottom force. YADE's local damping
    ``F (1 - d sgn(F v))`` multiplies the inertial force ``m a`` of a harmonic motion by
    ``1 / (1 - d sgn(a v)) = A + B sgn(a v)``, ``A = 1 / (1 - d^2)``, ``B = d A``, whose
    fundamental harmonic is ``A`` in phase with ``a`` and ``2 B / pi`` in quadrature: the
    inertial terms grow by ``mu = |A + 2 i B / pi|`` (1.003 at d = 0.05, 2.15 at d = 0.7).
    Returned: ``theta``, ``transit_s`` (H / c), ``mass_factor`` mu and ``modulus_error``
    ``(35/96) mu theta^2`` (the estimate of ``1 - E_app / E``).
    """
    c_m_s = math.sqrt(modulus_pa / bulk_density_kg_m3)
    theta = 2.0 * math.pi * simulated_frequency_hz * height_m / c_m_s
    a = 1.0 / (1.0 - damping * damping)
    mu = math.hypot(a, 2.0 * damping * a / math.pi)
    return {
        "wave_speed_m_s": c_m_s,
        "transit_s": height_m / c_m_s,
        "theta": theta,
        "mass_factor": mu,
        "modulus_error": ROD_GAUGE_COEFFICIENT * mu * theta * theta,
        "bottom_over_top_force_amplitude": 1.0 / math.cos(theta) if theta < math.pi / 2 else None,
    }


class HaversineDriver:
    """PyRunner every step: sets the top platen's velocity so that it follows the haversine exactly.

    Records every ``record_every`` steps: time, platen travel, top and bottom platen forces,
    and the mean z of the gauge bands. Registered for checkpoints.
    """

    def __init__(self, top_ids, bottom_ids, band_low, band_high, height_m, loading, record_every, t0_s, z_top0_m):
        self.top_ids, self.bottom_ids = list(top_ids), list(bottom_ids)
        self.band_low, self.band_high = list(band_low), list(band_high)
        self.height_m, self.loading = float(height_m), dict(loading)
        self.record_every = int(record_every)
        self.t0_s, self.z_top0_m = float(t0_s), float(z_top0_m)
        self.rows: list = []

    def step(self) -> None:
        from yade import O

        t_next = O.time + O.dt - self.t0_s
        z_target = self.z_top0_m - platen_displacement_m(t_next, self.height_m, self.loading)
        z_now = O.bodies[self.top_ids[0]].state.pos[2]
        set_velocity(self.top_ids, (z_target - z_now) / O.dt)
        if O.iter % self.record_every == 0:
            self.record()

    def record(self) -> None:
        from yade import O

        z_low = float(np.mean([O.bodies[i].state.pos[2] for i in self.band_low]))
        z_high = float(np.mean([O.bodies[i].state.pos[2] for i in self.band_high]))
        travel = self.z_top0_m - O.bodies[self.top_ids[0]].state.pos[2]
        self.rows.append(
            [
                float(O.time - self.t0_s),
                float(travel),
                force_z_n(self.top_ids),
                -force_z_n(self.bottom_ids),
                z_low,
                z_high,
            ]
        )

    def get_state(self) -> dict:
        return {"rows": np.asarray(self.rows, float).reshape(-1, 6)}

    def set_state(self, st: dict) -> None:
        self.rows = np.asarray(st["rows"], float).tolist()


def _platen(z_m: float, half_m: float, material) -> list:
    """A square facet platen (two triangles) at height ``z_m``; returns its body ids."""
    from yade import O, utils

    a, b, c, d = ((-half_m, -half_m, z_m), (half_m, -half_m, z_m), (half_m, half_m, z_m), (-half_m, half_m, z_m))
    return list(
        O.bodies.append(
            [
                utils.facet((a, b, c), material=material, fixed=True, wire=False),
                utils.facet((a, c, d), material=material, fixed=True, wire=False),
            ]
        )
    )


def _phases(data, n_bodies: int):
    n = len(data["radius_m"])
    phases = [_PHASE_NAMES.get(int(c), "mortar") for c in data["phase"]] + ["wall"] * (n_bodies - n)
    radii = list(map(float, data["radius_m"])) + [0.0] * (n_bodies - n)
    agg = list(map(int, data["aggregate_id"])) if "aggregate_id" in data else [-1] * n
    agg += [-1] * (n_bodies - n)
    # aggregate ids are per aggregate; mortar balls carry -1 (or their own) and never form "interior"
    agg = [a if ph == "aggregate" else -1 for a, ph in zip(agg, phases)]
    return phases, radii, agg


def _extension(ctx, p, k=None):
    from yade import O

    from pavedem.yade_scripts.runtime.laws.assign import LawTable
    from pavedem.yade_scripts.runtime.laws.engine import LawExtension

    data = np.load(p["specimen_file"])
    phases, radii, agg = _phases(data, len(O.bodies))
    contacts = dict(p["contacts"], time_scale=time_scale(p["loading"]) * float(p["contacts"].get("time_scale", 1.0)))
    ext = LawExtension(
        LawTable.from_params(contacts),
        phases,
        radii,
        np.random.default_rng(ctx.seed),
        clumps=agg,
        k=k or p.get("law_pass_interval"),
    )
    # passes raised for fast Burgers contacts (the driver's test.viscous_step_max): the bonds' split keeps
    # its own passes per cycle (set here, so that a resumed job has it too)
    per_cycle, bond_per_cycle = (p["loading"].get(key) for key in ("law_passes_per_cycle", "bond_passes_per_cycle"))
    if per_cycle and bond_per_cycle and not p.get("law_pass_interval"):
        ext.pbond_every = max(1, round(float(per_cycle) / float(bond_per_cycle)))
    state.register("laws", ext)
    return ext


def _build(ctx, p):
    from yade import O, utils
    from yade.wrapper import CohFrictMat

    if not p["contacts"]:
        raise ValueError("dynamic_modulus needs contacts (the case's [contacts] section)")
    data = np.load(p["specimen_file"])
    pos, radius = data["pos_m"], data["radius_m"]
    m = p["material"]
    rho = m["density_kg_m3"] * p["density_scaling"]
    ball_mat = O.materials.append(
        CohFrictMat(
            young=m["young_pa"],
            poisson=m["poisson"],
            density=rho,
            frictionAngle=0.5,
            normalCohesion=m["cohesion_pa"],
            shearCohesion=m["cohesion_pa"],
            isCohesive=True,
            momentRotationLaw=True,
            label="balls",
        )
    )
    wall_mat = O.materials.append(
        CohFrictMat(
            young=m["young_pa"], poisson=m["poisson"], density=rho, frictionAngle=0.5, isCohesive=False, label="platens"
        )
    )
    ids = O.bodies.append([utils.sphere(tuple(c), float(r), material=ball_mat) for c, r in zip(pos, radius)])
    z_bot = float(np.min(pos[:, 2] - radius))
    z_top = float(np.max(pos[:, 2] + radius))
    half = p["cylinder"]["radius_m"] * 1.2
    bottom = _platen(z_bot, half, wall_mat)
    top = _platen(z_top, half, wall_mat)
    O.engines = bonded_engines(p["bond_detection_factor"], 0.0, p["damping"])
    O.dt = 1e-9
    O.step()  # create the initial contacts and bond them
    end_bonding()
    ext = _extension(ctx, p)
    ext.attach(bonded=True)
    O.dt = contact_timestep_s(p["timestep_safety"])
    law_k = _pass_interval(ext, p)
    height = z_top - z_bot
    g = p["gauge_fraction"]
    z_mid, band = (z_bot + z_top) / 2, float(np.mean(radius)) * 2
    lo_edge, hi_edge = z_mid - g * height / 2, z_mid + g * height / 2
    low = [int(i) for i, z in zip(ids, pos[:, 2]) if abs(z - lo_edge) <= band]
    high = [int(i) for i, z in zip(ids, pos[:, 2]) if abs(z - hi_edge) <= band]
    if not low or not high:
        raise ValueError("no particles in a gauge band: specimen too coarse for gauge_fraction")
    mass_kg = float(sum(O.bodies[i].state.mass for i in ids))
    return {
        "top_ids": top,
        "bottom_ids": bottom,
        "band_low": low,
        "band_high": high,
        "n_spheres": len(ids),
        "law_k": law_k,
        "bulk_density_kg_m3": mass_kg / (math.pi * p["cylinder"]["radius_m"] ** 2 * height),
        "height_m": height,
        "z_top_m": z_top,
        "dt_s": float(O.dt),
        "n_contacts": int(O.interactions.countReal()),
        "gauge_length_m": float(np.mean(pos[np.array(high) - ids[0], 2]) - np.mean(pos[np.array(low) - ids[0], 2])),
        "area_m2": math.pi * p["cylinder"]["radius_m"] ** 2,
    }


def _pass_interval(ext, p):
    """Fix the law pass interval at ``law_passes_per_cycle`` per simulated cycle (when given); the k used."""
    per_cycle = p["loading"].get("law_passes_per_cycle")
    if p.get("law_pass_interval") or not per_cycle:
        return p.get("law_pass_interval")
    k = max(1, int(_steps_per_cycle(p["loading"]) / float(per_cycle)))
    ext.fixed_k = ext.k = k
    ext._runner.iterPeriod = k
    return k


def _steps_per_cycle(loading: dict) -> float:
    from yade import O

    return 1.0 / (time_scale(loading) * loading["frequency_hz"] * O.dt)


def _driver(ctx, p, b, t0_s: float, insert: bool = True):
    from yade import O
    from yade.wrapper import PyRunner

    lo = p["loading"]
    steps_per_cycle = _steps_per_cycle(lo)
    record_every = max(1, int(steps_per_cycle / lo["samples_per_cycle"]))
    drv = HaversineDriver(
        b["top_ids"],
        b["bottom_ids"],
        b["band_low"],
        b["band_high"],
        b["height_m"],
        lo,
        record_every,
        t0_s,
        b["z_top_m"],
    )
    state.register("dynmod", drv)
    ctx.expose("pavedem_dynmod", drv)
    if not insert:  # resumed: the PyRunner came back with the scene
        return drv
    engines = list(O.engines)
    engines.insert(len(engines) - 1, PyRunner(command="pavedem_dynmod.step()", iterPeriod=1, label="dynmod"))
    O.engines = engines
    return drv


def _load(ctx, p):
    from yade import O

    b = ctx.store["stage_result:build"]
    lo = p["loading"]
    ctx.store.setdefault("t0_s", float(O.time))
    if "dynmod" not in state.registered():  # on resume run() re-created it (its PyRunner is in the scene)
        _driver(ctx, p, b, ctx.store["t0_s"])
    steps_per_cycle = _steps_per_cycle(lo)
    n_steps = int(math.ceil((lo["seating_cycles"] + lo["n_cycles"]) * steps_per_cycle))
    ctx.store["steps_per_cycle"] = steps_per_cycle
    run_steps(ctx, n_steps, "cycles", chunk_steps=lo["chunk_steps"])


def _report(ctx, p):
    from yade import O

    from pavedem.yade_scripts.runtime.sine_fit import dynamic_modulus

    b = ctx.store["stage_result:build"]
    lo = p["loading"]
    rows = np.asarray(state.registered()["dynmod"].rows, float)
    t, travel, f_top, f_bot, z_low, z_high = rows.T
    stress = f_top / b["area_m2"]
    platen_strain = travel / b["height_m"]
    gauge_strain = -((z_high - z_low) - b["gauge_length_m"]) / b["gauge_length_m"]
    ctx.write_csv(
        "cycles.csv",
        ["time_s", "platen_travel_m", "top_force_n", "bottom_force_n", "stress_pa", "platen_strain", "gauge_strain"],
        np.column_stack([t, travel, f_top, f_bot, stress, platen_strain, gauge_strain]),
    )
    f_sim = time_scale(lo) * lo["frequency_hz"]
    gauge = dynamic_modulus(t, stress, gauge_strain, f_sim, lo["fit_cycles"])
    platen = dynamic_modulus(t, stress, platen_strain, f_sim, lo["fit_cycles"])
    last = t >= t[-1] - lo["fit_cycles"] / f_sim
    ext = state.registered().get("laws")
    rod = rod_inertia(f_sim, b["height_m"], gauge.modulus_pa, b["bulk_density_kg_m3"], p["damping"])
    rod["transit_steps"] = rod["transit_s"] / b["dt_s"]
    ctx.write_json(
        "summary.json",
        {
            "frequency_hz": lo["frequency_hz"],
            "simulated_frequency_hz": f_sim,
            "time_scale": time_scale(lo),
            "dynamic_modulus_pa": gauge.modulus_pa,
            "phase_angle_deg": gauge.phase_deg,
            "gauge": gauge.to_dict(),
            "platen": platen.to_dict(),
            "bottom_over_top_force_amplitude": float(np.ptp(f_bot[last]) / np.ptp(f_top[last]))
            if np.ptp(f_top[last])
            else None,
            "min_top_force_n": float(np.min(f_top[last])),  # <= 0: the platen lost contact (the fit is not valid)
            "steps_per_cycle": ctx.store["steps_per_cycle"],
            "n_spheres": b["n_spheres"],
            "n_contacts": b["n_contacts"],
            "dt_s": b["dt_s"],
            "height_m": b["height_m"],
            "gauge_length_m": b["gauge_length_m"],
            "bulk_density_kg_m3": b["bulk_density_kg_m3"],
            "damping": p["damping"],
            "rod_inertia": rod,
            "n_steps": int(O.iter),
            "cpu_s": time.process_time(),
            "laws": ext.summary() if ext is not None else None,
        },
    )


def run(ctx):
    p = _merge(DEFAULTS, ctx.params)
    ctx.stage("build", _build, ctx, p)
    if ctx.resumed:  # the scene came from the checkpoint: re-create the Python halves
        _extension(ctx, p, ctx.store["stage_result:build"].get("law_k"))
        if "t0_s" in ctx.store:
            _driver(ctx, p, ctx.store["stage_result:build"], ctx.store["t0_s"], insert=False)
    ctx.stage("load", _load, ctx, p)
    ctx.stage("report", _report, ctx, p)
