"""Cross-engine scenes as engine-neutral specifications, and their closed-form answers."""

from __future__ import annotations

import math

import numpy as np

from pavedem.errors import InputError

__all__ = [
    "SCENES",
    "SIZES",
    "REFUSED",
    "missing_physics",
    "scene_spec",
    "impact_spec",
    "slide_roll_spec",
    "settle_spec",
    "compress_spec",
    "settle_container",
    "specimen_container",
    "read_specimen_bodies",
    "sphere_mass",
    "linear_impact",
    "slip_to_roll_time",
    "damping_for_ratio",
]

SIZES = ("test", "small", "large")
SCENES = ("impact", "slide-roll", "settle", "compress")
# scenes and studies of this package that need physics LIGGGHTS does not have: name -> missing physics
REFUSED = {
    "burgers-creep": "burgers",
    "bonded-tension": "parallel_bond",
    "parallel-bond": "parallel_bond",
    "bonded-beam": "parallel_bond",
    "four-point-bending": "parallel_bond",
    # the reference studies (shared/cases): bonded, visco-elastic asphalt specimens
    "cai2013-csr": "burgers",
    "yi2021-dynmod": "burgers",
    "dfos-4pb": "parallel_bond",
    # the contact-law verification scenes (pavedem verify laws)
    "creep_normal": "burgers",
    "creep_shear": "burgers",
    "relaxation": "burgers",
    "sine": "burgers",
    "bending": "burgers",
    "twisting": "burgers",
    "burgers_no_tension": "burgers",
    "burgers_slider": "burgers",
}
REFUSED_PREFIXES = {"pb_": "parallel_bond", "burgers": "burgers", "bonded": "parallel_bond"}


def missing_physics(scene: str):
    """The physics LIGGGHTS lacks that a scene of this package needs (a MISSING_PHYSICS key), or None."""
    if scene in REFUSED:
        return REFUSED[scene]
    for prefix, physics in REFUSED_PREFIXES.items():
        if scene.startswith(prefix):
            return physics
    return None


G_M_S2 = 9.81


def sphere_mass(radius_m, density_kg_m3):
    """m = 4/3 pi r^3 rho (kg)."""
    return 4.0 / 3.0 * math.pi * np.asarray(radius_m, float) ** 3 * density_kg_m3


def damping_for_ratio(ratio: float, kn_n_m: float, mass_kg: float) -> float:
    """Dashpot c = 2 zeta sqrt(k m) (kg/s) of a linear oscillator with damping ratio ``zeta``."""
    return 2.0 * ratio * math.sqrt(kn_n_m * mass_kg)


def linear_impact(kn_n_m: float, cn_kg_s: float, meff_kg: float, v0_m_s: float) -> dict:
    """Closed-form normal impact with a linear spring-dashpot whose force is clamped at zero.

    ``m x'' + c x' + k x = 0``, ``x(0) = 0``, ``x'(0) = v0``:
    ``x = v0/wd exp(-b t) sin(wd t)`` with ``b = c / 2m``, ``w0 = sqrt(k/m)``, ``wd = sqrt(w0^2 - b^2)``.
    The force ``k x + c x'`` first vanishes at ``t* = (pi - atan(2 b wd / (wd^2 - b^2))) / wd``
    (for ``b < w0 / sqrt 2``); there the rebound speed is exactly ``v0 exp(-b t*)``, so the
    restitution is ``e = exp(-b t*)`` (Schwager & Poeschel 2007, Gran. Matter 9:465; the
    same expression as YADE's ``get_en_from_cn``). The overlap then closes at constant
    speed: it ends ``x(t*) / (e v0)`` later.

    Returns
    -------
    dict
        ``force_duration_s`` (t*), ``overlap_duration_s``, ``restitution``, ``max_overlap_m``.
    """
    b = cn_kg_s / (2 * meff_kg)
    w0 = math.sqrt(kn_n_m / meff_kg)
    if b >= w0 / math.sqrt(2):
        raise InputError(
            "damping", cn_kg_s, f"below the clamped-contact limit {2 * meff_kg * w0 / math.sqrt(2):.4g} kg/s"
        )
    wd = math.sqrt(w0**2 - b**2)
    t_star = (math.pi - math.atan(2 * b * wd / (wd**2 - b**2))) / wd
    e = math.exp(-b * t_star)
    x_star = v0_m_s / wd * math.exp(-b * t_star) * math.sin(wd * t_star)
    t_peak = math.atan2(wd, b) / wd
    x_max = v0_m_s / wd * math.exp(-b * t_peak) * math.sin(wd * t_peak)
    return {
        "force_duration_s": t_star,
        "overlap_duration_s": t_star + x_star / (e * v0_m_s),
        "restitution": e,
        "max_overlap_m": x_max,
    }


def slip_to_roll_time(v0_m_s: float, friction: float, g_m_s2: float = G_M_S2) -> float:
    """Time for a solid sphere launched sliding without spin to start rolling: t = 2 v0 / (7 mu g).

    Sliding: ``v' = -mu g``, ``w' = 5 mu g / (2 R)`` (I = 2/5 m R^2); rolling when ``v = w R``;
    the rolling speed is then ``5/7 v0``.
    """
    return 2.0 * v0_m_s / (7.0 * friction * g_m_s2)


def _outputs(n_steps: int, n_thermo: int, n_frames: int) -> dict:
    """About ``n_thermo`` thermo rows and ``n_frames`` particle frames, and a step count that is a multiple.

    LIGGGHTS writes thermo and dump lines only on multiples of their intervals (and step 0),
    so the run is lengthened by less than one dump interval to end on one: both engines then
    output the same steps, the last one included.
    """
    thermo = max(1, int(round(n_steps / n_thermo)))
    intervals = int(math.ceil(n_steps / thermo))
    per_dump = int(math.ceil(intervals / n_frames))
    intervals = int(math.ceil(intervals / per_dump)) * per_dump
    return {"n_steps": intervals * thermo, "thermo_every": thermo, "dump_every": per_dump * thermo}


def _contact(kn, kt, cn, ct, mu):
    return {"kn_n_m": kn, "kt_n_m": kt, "gamman_kg_s": cn, "gammat_kg_s": ct, "friction": mu}


def _rigid_walls(pp: dict) -> dict:
    """Particle-wall constants of a rigid wall: twice the particle-particle stiffness and dashpot.

    A sphere on a rigid wall is one sphere's spring, two spheres in contact are two in series;
    with the same damping ratio and the wall's doubled effective mass the dashpot doubles too.
    """
    return {k: (2 * v if k != "friction" else v) for k, v in pp.items()}


def _check_size(size: str) -> None:
    if size not in SIZES:
        raise InputError("size", size, f"one of {', '.join(SIZES)}")


def impact_spec(size: str = "small") -> dict:
    """Two equal spheres (R 5 mm) meeting head-on at 0.5 m/s each, linear contact, damping ratio 0.1.

    k_n = 1e5 N/m; no gravity, no friction effect (central impact). One output per step.
    """
    _check_size(size)
    r, rho, kn = 0.005, 2500.0, 1.0e5
    m = float(sphere_mass(r, rho))
    cn = damping_for_ratio(0.1, kn, m / 2)
    pp = _contact(kn, kn * 2 / 7, cn, 0.0, 0.3)
    tc = math.pi * math.sqrt(m / 2 / kn)
    steps_per_contact = {"test": 250, "small": 500, "large": 2000}[size]
    dt = tc / steps_per_contact
    gap, v = 2.0e-5, 0.5
    n_steps = int(math.ceil((1.6 * tc + gap / (2 * v)) / dt))
    return {
        "name": "impact",
        "size": size,
        "dt_s": dt,
        **_outputs(n_steps, n_steps, n_steps),
        "gravity_m_s2": [0.0, 0.0, 0.0],
        "box_m": [[-0.03, 0.03], [-0.02, 0.02], [-0.02, 0.02]],
        "particles": {
            "radius_m": [r, r],
            "density_kg_m3": [rho, rho],
            "pos_m": [[-(r + gap / 2), 0.0, 0.0], [r + gap / 2, 0.0, 0.0]],
            "vel_m_s": [[v, 0.0, 0.0], [-v, 0.0, 0.0]],
        },
        "contact": {"model": "linear", "particle_particle": pp, "particle_wall": _rigid_walls(pp)},
        "walls": [],
        "meta": {"approach_speed_m_s": 2 * v, "meff_kg": m / 2},
    }


def slide_roll_spec(size: str = "small") -> dict:
    """A sphere (R 5 mm) put on a wall sliding at 1 m/s without spin, friction 0.3, gravity 9.81.

    Wall contact k_n = 1e5 N/m, k_t = 2/7 k_n, normal damping ratio 0.3, no tangential
    dashpot; the sphere starts at its static overlap m g / k_n so that it does not bounce.
    (A tangential dashpot would act differently in the first step of the contact: LIGGGHTS
    adds it while its zero-length spring is below the Coulomb limit, a one-step kick of
    ``gamma_t v0``; YADE adds this step's spring increment first and slips at once.)
    """
    _check_size(size)
    r, rho, kn, mu, v0 = 0.005, 2500.0, 1.0e5, 0.3, 1.0
    m = float(sphere_mass(r, rho))
    kt = kn * 2 / 7
    pw = _contact(kn, kt, damping_for_ratio(0.3, kn, m), 0.0, mu)
    pp = {k: (v / 2 if k != "friction" else v) for k, v in pw.items()}
    dt = {"test": 1.5e-5, "small": 1.0e-5, "large": 2.5e-6}[size]
    t_roll = slip_to_roll_time(v0, mu)
    n_steps = int(math.ceil(1.4 * t_roll / dt))
    z0 = r - m * G_M_S2 / kn
    length = v0 * 1.4 * t_roll + 0.02
    return {
        "name": "slide-roll",
        "size": size,
        "dt_s": dt,
        **_outputs(n_steps, 560, n_steps),
        "gravity_m_s2": [0.0, 0.0, -G_M_S2],
        "box_m": [[-0.01, length], [-0.01, 0.01], [-0.01, 0.02]],
        "particles": {"radius_m": [r], "density_kg_m3": [rho], "pos_m": [[0.0, 0.0, z0]], "vel_m_s": [[v0, 0.0, 0.0]]},
        "contact": {"model": "linear", "particle_particle": pp, "particle_wall": pw},
        "walls": [{"name": "floor", "axis": "z", "position_m": 0.0}],
        "meta": {"v0_m_s": v0, "friction": mu, "radius_m": r},
    }


_SETTLE = {"test": (300, 6), "small": (2000, 10), "large": (8000, 16)}  # particles, box side in diameters


def settle_spec(size: str = "small", seed: int = 0) -> dict:
    """Spheres (R 1.6-2.4 mm, seeded uniform) dropped from a jittered grid into a box under gravity.

    Linear contacts, k_n = 1e3 N/m between particles (2e3 at walls), friction 0.5,
    normal damping ratio 0.5 (restitution about 0.16) so that the packing comes to rest in
    about 0.4 s of simulated time. Sizes: test 300, small 2000, large 8000 particles.
    """
    _check_size(size)
    n, side = _SETTLE[size]
    rng = np.random.default_rng(seed)
    r0, rho, kn, mu = 0.002, 2500.0, 1.0e3, 0.5
    radius = rng.uniform(0.8 * r0, 1.2 * r0, n)
    m_mean = float(sphere_mass(r0, rho))
    pp = _contact(
        kn, kn * 2 / 7, damping_for_ratio(0.5, kn, m_mean / 2), damping_for_ratio(0.5, kn * 2 / 7, m_mean / 2), mu
    )
    width = side * 2 * r0 * 1.2
    pitch = 2.0 * 1.2 * r0 * 1.05
    per_side = int(width // pitch)
    layers = int(math.ceil(n / per_side**2))
    grid = np.array([(i, j, k) for k in range(layers) for j in range(per_side) for i in range(per_side)], float)[:n]
    offset = (width - (per_side - 1) * pitch) / 2
    pos = offset + grid * pitch
    pos[:, 2] = 1.2 * r0 * 1.05 + grid[:, 2] * pitch
    pos[:, :2] += rng.uniform(-0.02, 0.02, (n, 2)) * r0
    top = float(pos[:, 2].max() + 2 * r0)
    meff_min = float(sphere_mass(0.8 * r0, rho)) / 2
    dt = math.pi * math.sqrt(meff_min / kn) / 25
    fall = math.sqrt(2 * top / G_M_S2)
    n_steps = int(math.ceil((fall + 0.25) / dt))
    walls = [{"name": "floor", "axis": "z", "position_m": 0.0}]
    for a in ("x", "y"):
        walls += [
            {"name": f"{a}0", "axis": a, "position_m": 0.0, "per_particle_force": True},
            {"name": f"{a}1", "axis": a, "position_m": width, "per_particle_force": True},
        ]
    return {
        "name": "settle",
        "size": size,
        "dt_s": dt,
        **_outputs(n_steps, 100, 1),
        "contact_dump": True,
        "gravity_m_s2": [0.0, 0.0, -G_M_S2],
        "box_m": [[-0.2 * r0, width + 0.2 * r0], [-0.2 * r0, width + 0.2 * r0], [-0.2 * r0, top + 2 * r0]],
        "particles": {"radius_m": radius.tolist(), "density_kg_m3": rho, "pos_m": pos.tolist()},
        "contact": {"model": "linear", "particle_particle": pp, "particle_wall": _rigid_walls(pp)},
        "walls": walls,
        "meta": {"width_m": width, "seed": seed},
    }


def settle_container(settle: dict) -> dict:
    """The box of the settle scene as a container for :func:`compress_spec` (walls, contacts, dt)."""
    r0 = float(np.mean(settle["particles"]["radius_m"]))
    width = settle["meta"]["width_m"]
    return {
        "size": settle["size"],
        "dt_s": settle["dt_s"],
        "gravity_m_s2": settle["gravity_m_s2"],
        "box_m": settle["box_m"],
        "contact": settle["contact"],
        "density_kg_m3": settle["particles"]["density_kg_m3"],
        "walls": [dict(w, per_particle_force=False) for w in settle["walls"]],
        "platen_extent_m": [[-0.1 * r0, width + 0.1 * r0], [-0.1 * r0, width + 0.1 * r0]],
        "source": "settle",
    }


def _tube(radius: float, z0: float, z1: float, segments: int = 48) -> list:
    """Triangles of a vertical polygonal tube circumscribing a circle of ``radius`` about the z axis."""
    r = radius / math.cos(math.pi / segments)
    a = 2 * math.pi * np.arange(segments + 1) / segments
    ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
    tris = []
    for k in range(segments):
        (x0, y0), (x1, y1) = ring[k], ring[k + 1]
        tris.append([[x0, y0, z0], [x1, y1, z0], [x1, y1, z1]])
        tris.append([[x0, y0, z0], [x1, y1, z1], [x0, y0, z1]])
    return tris


def _positive_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0


def read_specimen_bodies(bodies_path, field: str = "--bodies") -> dict:
    """The bodies of a ``bodies.npz`` the compress scene can load (:func:`read_bodies_file`), or InputError.

    Besides a valid body table: ``aggregate_id`` per body, single spheres (not clumped
    aggregates) and a ``meta_json`` mould, a cylinder with ``radius_m`` or a prism (box) with
    ``length_m`` and ``width_m`` (positive, m).
    """
    from pavedem.specimen.bodies_file import read_bodies_file

    bodies = read_bodies_file(bodies_path, field, require=("aggregate_id",), meta=True)
    src, meta = str(bodies_path), bodies["meta"]
    if np.any(bodies["columns"]["aggregate_id"] >= 0) and meta.get("aggregate_mode", "sphere") != "sphere":
        raise InputError(
            field, src, "a specimen of single spheres (its aggregates are clumps, which this comparison does not model)"
        )
    mould = meta.get("mould")
    shape = mould.get("shape") if isinstance(mould, dict) else None
    dims = ("radius_m",) if shape == "cylinder" else ("length_m", "width_m")  # a prism (or box) otherwise
    if not isinstance(shape, str) or not all(_positive_number(mould.get(k)) for k in dims):
        raise InputError(
            field,
            src,
            f"a meta_json mould: a cylinder with radius_m or a prism with length_m, width_m (got {mould!r})",
        )
    return bodies


def specimen_container(bodies_path, modulus_pa: float = 1.0e8, density_kg_m3: float = 2500.0) -> tuple:
    """Packing and mould of a specimen saved by ``pavedem specimen`` (``bodies.npz``).

    Every ball is a free sphere (no bonds: an unbonded packing; a specimen whose aggregates
    are clumps is refused). The mould becomes the container: a box by its walls, a cylinder
    by a 48-sided tube (an STL mesh in LIGGGHTS, the same triangles as YADE facets). Linear
    contacts in PFC's effective-modulus form, ``k_n = E pi r^2 / (2 r) = E pi r / 2`` at the
    mean radius, ``k_t = 2/7 k_n``, friction 0.5, damping ratio 0.5; walls rigid.
    """
    bodies = read_specimen_bodies(bodies_path)
    radius, pos, mould = bodies["radius_m"], bodies["pos_m"], bodies["meta"]["mould"]
    r0, r_min = float(radius.mean()), float(radius.min())
    kn = modulus_pa * math.pi * r0 / 2
    m_mean = float(sphere_mass(r0, density_kg_m3))
    pp = _contact(
        kn, kn * 2 / 7, damping_for_ratio(0.5, kn, m_mean / 2), damping_for_ratio(0.5, kn * 2 / 7, m_mean / 2), 0.5
    )
    lo, hi = (pos - radius[:, None]).min(axis=0), (pos + radius[:, None]).max(axis=0)
    top = float(hi[2]) + 2 * r0
    walls = [{"name": "floor", "axis": "z", "position_m": min(0.0, float(lo[2]))}]
    if mould["shape"] == "cylinder":
        big = float(mould["radius_m"]) / math.cos(math.pi / 48) + 0.5 * r0
        walls.append({"name": "mould", "triangles_m": _tube(float(mould["radius_m"]), walls[0]["position_m"], top)})
        box = [[-big, big], [-big, big]]
    else:
        length, width = float(mould["length_m"]), float(mould["width_m"])
        walls += [
            {"name": "x0", "axis": "x", "position_m": 0.0},
            {"name": "x1", "axis": "x", "position_m": length},
            {"name": "y0", "axis": "y", "position_m": 0.0},
            {"name": "y1", "axis": "y", "position_m": width},
        ]
        box = [[-0.5 * r0, length + 0.5 * r0], [-0.5 * r0, width + 0.5 * r0]]
    dt = math.pi * math.sqrt(float(sphere_mass(r_min, density_kg_m3)) / 2 / kn) / 25
    container = {
        "size": "specimen",
        "dt_s": dt,
        "gravity_m_s2": [0.0, 0.0, -G_M_S2],
        "box_m": box + [[walls[0]["position_m"] - 0.5 * r0, top + 2 * r0]],
        "contact": {"model": "linear", "particle_particle": pp, "particle_wall": _rigid_walls(pp)},
        "density_kg_m3": density_kg_m3,
        "walls": walls,
        "platen_extent_m": box,
        "source": str(bodies_path),
    }
    return {"radius_m": radius, "pos_m": pos}, container


def compress_spec(packing: dict, container: dict, strain: float = 0.08, platen_speed_m_s: float = 0.04) -> dict:
    """Uniaxial (oedometric) compression of a packing in its container by a top platen moving down.

    ``packing`` holds the particles (``radius_m``, ``pos_m``), started at rest;
    ``container`` the walls, contacts, time step and domain (:func:`settle_container`,
    :func:`specimen_container`). The platen (an STL mesh in LIGGGHTS, a wall body with a
    prescribed velocity in YADE) starts 0.05 R above the highest particle and moves
    ``strain`` x the packing height down at ``platen_speed_m_s``, slow against the contact
    wave speed so that the loading is quasi-static. Gravity stays on.
    """
    pos = np.asarray(packing["pos_m"], float)
    radius = np.asarray(packing["radius_m"], float)
    top = float(np.max(pos[:, 2] + radius))
    r0 = float(np.mean(radius))
    start = top + 0.05 * r0
    travel = strain * (top - container["walls"][0]["position_m"])
    dt = container["dt_s"]
    n_steps = int(math.ceil((0.05 * r0 + travel) / platen_speed_m_s / dt))
    box = [list(container["box_m"][0]), list(container["box_m"][1]), [container["box_m"][2][0], start + 2 * r0]]
    walls = list(container["walls"]) + [
        {
            "name": "top",
            "axis": "z",
            "position_m": start,
            "velocity_m_s": -platen_speed_m_s,
            "extent_m": container["platen_extent_m"],
        }
    ]
    return {
        "name": "compress",
        "size": container["size"],
        "dt_s": dt,
        **_outputs(n_steps, 200, 1),
        "contact_dump": True,
        "gravity_m_s2": container["gravity_m_s2"],
        "box_m": box,
        "particles": {"radius_m": radius.tolist(), "density_kg_m3": container["density_kg_m3"], "pos_m": pos.tolist()},
        "contact": container["contact"],
        "walls": walls,
        "meta": {
            "platen_start_m": start,
            "platen_speed_m_s": platen_speed_m_s,
            "height_m": top,
            "strain": strain,
            "packing": container["source"],
        },
    }


def scene_spec(scene: str, size: str = "small", seed: int = 0) -> dict:
    """The specification of a scene that needs no earlier run (``compress`` needs a packing)."""
    physics = missing_physics(scene)
    if physics:
        from pavedem.liggghts_inputs.writer import MISSING_PHYSICS

        raise InputError(
            "scene", scene, f"a scene both engines can model ({', '.join(SCENES)}); {MISSING_PHYSICS[physics]}"
        )
    builders = {"impact": impact_spec, "slide-roll": slide_roll_spec}
    if scene == "settle":
        return settle_spec(size, seed)
    if scene not in builders:
        raise InputError("scene", scene, f"one of {', '.join(SCENES)} or all")
    return builders[scene](size)
