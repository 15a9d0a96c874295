"""The law pass's bulk reads and writes of YADE vectors and scalars give the same numbers, bit for bit, as plain access."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import pytest

pytestmark = [pytest.mark.engine, pytest.mark.usefixtures("yade_available")]

ROOT = Path(__file__).resolve().parents[1]

# Two bonded spheres sheared and twisted for a few steps (non-trivial shear force and moments), then
# pulled apart: read_vectors / write_vectors against Vector3 component access, alive() on the way.
SCRIPT = """
import json, sys
sys.path.insert(0, {root!r})
from yade import O, utils, Vector3
from yade.wrapper import *
from pavedem.yade_scripts.runtime.laws.groups import LinearGroup, read_scalars, read_vectors, write_vectors
O.materials.append(CohFrictMat(young=1e7, poisson=0.3, density=2500, frictionAngle=0.5, isCohesive=True,
                               momentRotationLaw=True, normalCohesion=1e9, shearCohesion=1e9))
O.bodies.append([utils.sphere((0, 0, 0), 0.01, fixed=True), utils.sphere((0.0199, 0, 0), 0.01)])
O.engines = [ForceResetter(), InsertionSortCollider([Bo1_Sphere_Aabb()]),
             InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D()], [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True)],
                             [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=True)]), NewtonIntegrator()]
O.dt = 1e-6
O.bodies[1].state.blockedDOFs = "xyzXYZ"
O.bodies[1].state.vel, O.bodies[1].state.angVel = (0, 0.3, 0.1), (0.7, 2.0, -1.1)
for _ in range(50):
    O.step()
inter = [O.interactions[0, 1]]
phys = [i.phys for i in inter]
out = {{}}
for attr in ("shearForce", "moment_bending", "moment_twist"):
    v = getattr(phys[0], attr)
    out[attr] = [v[0], v[1], v[2]]
    out[attr + "_read"] = read_vectors(phys, attr).tolist()[0]
    out[attr + "_read_twice"] = read_vectors(phys * 2, attr).tolist()  # rows in order
geom = [i.geom for i in inter]
out["un"], out["un_read"] = geom[0].penetrationDepth, read_scalars(geom * 3, "penetrationDepth").tolist()
phys[0].unp = 1.0 / 7.0
out["unp"], out["unp_read"] = phys[0].unp, read_scalars(phys, "unp").tolist()
out["empty"] = [list(read_vectors([], "shearForce").shape), list(read_scalars([], "unp").shape)]
new = [[1.0 / 3.0, -2.0e-17, 7.123456789012345e5]]
import numpy as np
write_vectors(phys, "shearForce", np.array(new))
v = phys[0].shearForce
out["written"], out["expected"] = [v[0], v[1], v[2]], new[0]
group = LinearGroup()
group.append(inter, {{"id1": [0], "id2": [1], "model": [0], "state": [0], "kn": [1.0], "ks": [1.0], "mu": [0.5]}})
out["alive_bonded"] = group.alive().tolist()
phys[0].cohesionBroken, phys[0].normalAdhesion = True, 0.0
O.bodies[1].state.vel, O.bodies[1].state.angVel = (1, 0, 0), (0, 0, 0)
for _ in range(200):
    O.step()
out["alive_apart"] = group.alive().tolist()
out["real_apart"] = inter[0].isReal
print("@@result " + json.dumps(out))
"""


def test_bulk_vector_reads_and_writes_are_bit_exact(tmp_path):
    from pavedem.engines import require_yade, yade_env

    script = tmp_path / "vector_io.py"
    script.write_text(SCRIPT.format(root=str(ROOT)))
    proc = subprocess.run(
        [require_yade().path, "-n", "-x", "-j1", str(script)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
        env=yade_env(),
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@result ")]
    assert proc.returncode == 0 and lines, proc.stdout[-2000:] + proc.stderr[-2000:]
    out = json.loads(lines[-1][len("@@result ") :])
    for attr in ("shearForce", "moment_bending", "moment_twist"):
        assert any(x != 0.0 for x in out[attr]), attr  # the scene loads each quantity
        assert out[attr + "_read"] == out[attr], attr  # the same doubles
        assert out[attr + "_read_twice"] == [out[attr]] * 2, attr
    assert out["un"] > 0 and out["un_read"] == [out["un"]] * 3
    assert out["unp_read"] == [out["unp"]] and out["unp"] == 1.0 / 7.0
    assert out["empty"] == [[0, 3], [0]]
    assert out["written"] == out["expected"]
    assert out["alive_bonded"] == [True]
    assert out["real_apart"] is False and out["alive_apart"] == [False]
