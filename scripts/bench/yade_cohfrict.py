# Yade counterpart of fedem's bonded benchmark (scripts/bench/cohesion_vs_yade.sh).
#
#   yade -jT -n -x scripts/bench/yade_cohfrict.py N STEPS
#
# N disks (spheres with blockedDOFs 'zXY': plane motion and rotation about z) on a hexagonal
# lattice of spacing 1 cm, each bonded to its six neighbours by CohFrictMat cohesion with the
# moment law on (Law2_ScGeom6D_CohFrictPhys_CohesionMoment, always_use_moment_law): normal,
# shear and rolling (bending) resistance and strength — the closest Yade analogue of fedem's
# beam bonds (axial, shear and bending stiffness; a strength). About 3 bonds per particle, as
# the Voronoi beam network has 2.9. The bottom row is held, the top row is driven down at
# 40 cm/s (fedem's compression_beam drives its rows the same way); ρ = 5000 kg/m³,
# Δt = 1e-6 s as in fedem; local damping 0. Prints one JSON line with the particle-steps per
# second and the number of bonds.
import json
import math
import sys
import time

from yade import O, utils
from yade.wrapper import (
    Bo1_Sphere_Aabb, CohFrictMat, ForceResetter, Ig2_Sphere_Sphere_ScGeom6D,
    InsertionSortCollider, InteractionLoop, Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
    Law2_ScGeom6D_CohFrictPhys_CohesionMoment, NewtonIntegrator,
)
from yade.minieigenHP import Vector3

args = [a for a in sys.argv[1:] if not a.endswith(".py")]
n_target = int(args[0]) if len(args) > 0 else 1000
steps = int(args[1]) if len(args) > 1 else 3000

spacing = 0.01  # m
r = 0.5 * spacing
ny = int(round(math.sqrt(1.6 * n_target * 2 / math.sqrt(3))))
nx = int(math.ceil(n_target / ny))
mat = O.materials.append(CohFrictMat(
    young=1e9, poisson=0.3, frictionAngle=0.5, density=5000,
    isCohesive=True, normalCohesion=1e8, shearCohesion=1e8,
    momentRotationLaw=True, alphaKr=1.0, alphaKtw=1.0, etaRoll=1.0, etaTwist=1.0,
))
count = 0
top, bottom = [], []
for j in range(ny):
    for i in range(nx):
        if count >= n_target:
            break
        x = (i + 0.5 * (j % 2)) * spacing
        y = j * spacing * math.sqrt(3.0) / 2.0
        b = utils.sphere((x, y, 0.0), r, material=mat)
        b.state.blockedDOFs = "zXY"
        k = O.bodies.append(b)
        if j == 0:
            bottom.append(k)
        elif j == ny - 1:
            top.append(k)
        count += 1
for k in bottom + top:
    O.bodies[k].state.blockedDOFs = "xyzXYZ"
for k in top:
    O.bodies[k].state.vel = Vector3(0, -0.4, 0)

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=1.1)]),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.1)],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, setCohesionOnNewContacts=False)],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(useIncrementalForm=True, always_use_moment_law=True)],
    ),
    NewtonIntegrator(damping=0.0),
]
O.dt = 1e-6
O.run(200, True)
bonds = sum(1 for i in O.interactions if i.isReal)
t0 = time.time()
O.run(steps, True)
el = time.time() - t0
print(json.dumps({
    "code": "yade",
    "particles": count,
    "bonds": bonds,
    "steps": steps,
    "threads": O.numThreads,
    "seconds": el,
    "particle_steps_per_s": count * steps / el,
}))
