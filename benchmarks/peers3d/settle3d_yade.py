# ruff: noqa  (a YADE script: yade provides O, utils and the classes)
# settle3d -- YADE side of benchmarks/settle3d.py: spheres settling under gravity in a box,
# linear spring-dashpot + Coulomb friction (no rolling resistance), as ../shared/peers'
# settle2d.py does in 2D.
# Run: OMP_NUM_THREADS=1 yade -x -n -j1 settle3d_yade.py key=value ...
# Keys: data width kn kt eta mu dt nwarm nsteps nsample out [verlet] [law]
#   law=viscel (default): ViscElMat + Law2_ScGeom_ViscElPhys_Basic: contact kn, ks and a
#     constant normal dashpot cn = eta (the materials' values are doubled: ViscEl combines
#     them in series), |Fs| <= tan(phi) Fn -- the same law as bondem's and LAMMPS's.
#   law=frict: FrictMat + Law2_ScGeom_FrictPhys_CundallStrack (YADE's default law: no
#     dashpot, kn = 2 E R1 R2/(R1 + R2) depends on the radii: E is set so that the mean pair
#     has kn; ks = kt/kn kn): the cheapest YADE law, for the timing only.
import math
import sys
import time

args = dict(a.split("=", 1) for a in sys.argv[1:] if "=" in a)
data = args["data"]; W = float(args["width"])
kn = float(args["kn"]); kt = float(args["kt"]); eta = float(args["eta"]); mu = float(args["mu"])
dt = float(args["dt"]); nwarm = int(args["nwarm"]); nsteps = int(args["nsteps"])
nsample = int(args["nsample"]); out = args.get("out", "settle3d_yade")
verlet = float(args.get("verlet", "-0.5")); law = args.get("law", "viscel")
density = float(args.get("density", "2500"))

if law == "viscel":
    mat = O.materials.append(ViscElMat(kn=2 * kn, ks=2 * kt, cn=2 * eta, cs=0.0,
                                       frictionAngle=math.atan(mu), density=density))
    ip2, law2 = Ip2_ViscElMat_ViscElMat_ViscElPhys(), Law2_ScGeom_ViscElPhys_Basic()
else:
    rmean = 1.0e-3  # kn = 2 E R1 R2 / (R1 + R2) = E R for two mean spheres
    mat = O.materials.append(FrictMat(young=kn / rmean, poisson=kt / kn,
                                      frictionAngle=math.atan(mu), density=density))
    ip2, law2 = Ip2_FrictMat_FrictMat_FrictPhys(), Law2_ScGeom_FrictPhys_CundallStrack()

walls = [utils.wall(0.0, axis=0, material=mat), utils.wall(W, axis=0, material=mat),
         utils.wall(0.0, axis=1, material=mat), utils.wall(W, axis=1, material=mat),
         utils.wall(0.0, axis=2, material=mat)]
wallIds = O.bodies.append(walls)
sph = []
with open(data) as f:
    for ln in f:
        if ln.startswith("#") or not ln.strip():
            continue
        x, y, z, r = map(float, ln.split()[:4])
        sph.append(utils.sphere((x, y, z), r, material=mat))
sphIds = O.bodies.append(sph)
N = len(sphIds)

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=verlet,
                          label="collider"),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Wall_Sphere_ScGeom()], [ip2], [law2]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, -9.81), label="newton"),
]
O.dt = dt
nw = len(wallIds)


def n_sphere_contacts():
    wc = sum(len(O.bodies[i].intrs()) for i in wallIds)
    return O.interactions.countReal() - wc


print("YADE_INFO threads=%d N=%d dt=%g law=%s" % (O.numThreads, N, O.dt, law))
t0 = time.perf_counter()
if nwarm > 0:  # O.run(0) would run forever
    O.run(nwarm, True)
twarm = time.perf_counter() - t0
for i in O.interactions:
    if i.isReal and i.id1 >= nw and i.id2 >= nw:
        print("YADE_CONTACT kn=%g ks=%g tanphi=%g" % (i.phys.kn, i.phys.ks,
                                                      i.phys.tangensOfFrictionAngle))
        break
print("YADE_INFO verletDist_effective=%g warm_s=%.3f" % (collider.verletDist, twarm))
print("SAMPLE step=%d ke=%.10e contacts=%d" % (0, utils.kineticEnergy(), n_sphere_contacts()))
wall = 0.0
cpu = 0.0
done = 0
c = 0
while done < nsteps:
    n = min(nsample, nsteps - done)
    t0 = time.perf_counter(); c0 = time.process_time()
    O.run(n, True)
    wall += time.perf_counter() - t0; cpu += time.process_time() - c0
    done += n
    c = n_sphere_contacts()
    print("SAMPLE step=%d ke=%.10e contacts=%d" % (done, utils.kineticEnergy(), c))
print("RESULT code=yade law=%s n=%d steps=%d wall_s=%.4f contacts=%d ke=%.10e "
      "collider_runs=%d cpu_frac=%.3f" % (law, N, nsteps, wall, c, utils.kineticEnergy(),
                                          collider.numAction, cpu / wall))
with open(out + "_final.txt", "w") as f:
    for i in sphIds:
        b = O.bodies[i]
        f.write("%.12e %.12e %.12e %.12e\n" % (b.state.pos[0], b.state.pos[1], b.state.pos[2],
                                              b.shape.radius))
