# ruff: noqa  (a YADE script: yade provides O, utils and the classes)
# bonded3d -- YADE side of benchmarks/bonded3d.py: every touching pair of a sphere packing
# bonded with CohFrictMat (Ip2_CohFrictMat_CohFrictMat_CohFrictPhys, setCohesionNow) and
# Law2_ScGeom6D_CohFrictPhys_CohesionMoment (total-angle bending and twist moments), the
# sample compressed between two frictionless plane walls (bottom fixed, top moving down at
# `vel`), no gravity, Cundall local damping `damping`; strengths huge (nothing breaks).
# Run: OMP_NUM_THREADS=1 yade -x -n -j1 bonded3d_yade.py key=value ...
# Keys: data (the gen_packing3d.py format: '#' header lines, then "x y z r" per sphere, SI)
#   young poisson alphakr alphaktw [Pa, -, -, -]: CohFrictPhys of a pair (same material):
#     kn = 2 E R1 R2/(R1 + R2), ks = poisson kn, kr = R1 R2 ks alphaKr, ktw = R1 R2 ks alphaKtw
#   coh [Pa]: normalCohesion = shearCohesion (adhesions coh min(R1, R2)^2: make it huge)
#   mu (sphere friction, for contacts made after bonding), vel [m/s], dt [s], damping [-],
#   detect (interactionDetectionFactor = aabbEnlargeFactor of the bonding step, then 1),
#   nwarm nsteps nsample (timed window in chunks of nsample steps), out (prefix),
#   targetinterv (InsertionSortCollider.targetInterv, default -1: see its comment), verlet
#   (its verletDist, default YADE's -0.5: half the smallest radius),
#   timing=1 (print yade.timing.stats(): per-engine times, warm-up included)
# The bonding step runs with the integrator off (its forces dropped: O.forces.reset after a
# sync, else YADE adds them to the next step's) and each bond's plastic normal offset unp is
# set to its penetration at bonding, so every bond starts unstressed from the packing's
# positions (bondem's bonds take the current distance as the reference; YADE's Fn is
# kn (un - unp), unp = 0 by default: a bond made across an overlap would start loaded).
# Prints SAMPLE lines and one line "BONDED3D_RESULT {json}".
import json
import math
import sys
import time

args = dict(a.split("=", 1) for a in sys.argv[1:] if "=" in a)
data = args["data"]
E = float(args.get("young", "1e8"))
nu = float(args.get("poisson", "0.5"))
akr = float(args.get("alphakr", "2.0"))
aktw = float(args.get("alphaktw", akr))
coh = float(args.get("coh", "1e30"))
mu = float(args.get("mu", "0.5"))
vel = float(args.get("vel", "0.01"))
dt = float(args["dt"])
damping = float(args.get("damping", "0.2"))
detect = float(args.get("detect", "1.000001"))
nwarm = int(args.get("nwarm", "100"))
nsteps = int(args.get("nsteps", "300"))
nsample = int(args.get("nsample", "100"))
density = float(args.get("density", "2500"))
out = args.get("out", "bonded3d_yade")
# InsertionSortCollider.targetInterv: YADE's default 100 sizes each body's sweep from its
# velocity at the last collider run: a sample starting at rest gets near-zero sweeps and the
# collider then runs at most steps (about 13 ms a run here); -1 (the default of this script):
# every sweep is verletDist, the collider runs rarely, YADE's fastest setting for this case
interv = int(args.get("targetinterv", "-1"))
verlet = float(args.get("verlet", "-0.5"))  # InsertionSortCollider.verletDist (< 0: x min R)
timing = args.get("timing", "0") == "1"  # per-engine times (yade.timing.stats()) at the end

grain = O.materials.append(CohFrictMat(
    young=E, poisson=nu, frictionAngle=math.atan(mu), density=density, normalCohesion=coh,
    shearCohesion=coh, momentRotationLaw=True, isCohesive=True, fragile=True,
    alphaKr=akr, alphaKtw=aktw, label="grain"))
platen = O.materials.append(FrictMat(young=E, poisson=nu, frictionAngle=0.0, density=density,
                                     label="platen"))

X = []
with open(data) as f:
    for ln in f:
        if ln.startswith("#") or not ln.strip():
            continue
        X.append(tuple(map(float, ln.split()[:4])))
zbot = min(z - r for x, y, z, r in X)
ztop = max(z + r for x, y, z, r in X)
H = ztop - zbot
bot = O.bodies.append(utils.wall(zbot, axis=2, material=platen))
top = O.bodies.append(utils.wall(ztop, axis=2, material=platen))
sphIds = O.bodies.append([utils.sphere((x, y, z), r, material=grain) for x, y, z, r in X])
N = len(sphIds)

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=detect, label="bo1s"),
                           Bo1_Wall_Aabb()], targetInterv=interv, verletDist=verlet,
                          label="collider"),
    InteractionLoop(
        [Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=detect, label="ig2ss"),
         Ig2_Wall_Sphere_ScGeom()],
        [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True,
                                                  setCohesionOnNewContacts=False,
                                                  label="ip2coh"),
         Ip2_FrictMat_FrictMat_FrictPhys()],
        [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(label="law2coh"),
         Law2_ScGeom_FrictPhys_CundallStrack()],
    ),
    NewtonIntegrator(damping=damping, gravity=(0, 0, 0), label="newton"),
]
O.dt = dt

# the bonding step: every pair with d < detect (R1 + R2) gets a cohesive CohFrictPhys
t_setup = time.perf_counter()
newton.dead = True
O.step()
newton.dead = False
O.forces.f(sphIds[0], sync=True)  # merge the threads' buffers of the bonding step's forces,
O.forces.reset()  # then drop them (unsynced buffers would be added to the next step's)
bo1s.aabbEnlargeFactor = -1  # back to 1 (YADE's "unset"): no new far pairs
ig2ss.interactionDetectionFactor = -1


def bonds():
    nb = 0
    for i in O.interactions:
        if i.isReal and isinstance(i.phys, CohFrictPhys) and not i.phys.cohesionBroken:
            nb += 1
    return nb


kn = []
sample_bond = None
for i in O.interactions:
    if i.isReal and isinstance(i.phys, CohFrictPhys):
        i.phys.unp = i.geom.penetrationDepth  # unstressed at bonding
        kn.append(i.phys.kn)
        if sample_bond is None:
            p = i.phys
            sample_bond = dict(id1=i.id1, id2=i.id2, r1=O.bodies[i.id1].shape.radius,
                               r2=O.bodies[i.id2].shape.radius,
                               kn=p.kn, ks=p.ks, kr=p.kr, ktw=p.ktw,
                               normalAdhesion=p.normalAdhesion, shearAdhesion=p.shearAdhesion)
nb0 = bonds()
t_setup = time.perf_counter() - t_setup
print("YADE_BOND " + json.dumps(sample_bond))
print("YADE_INFO threads=%d N=%d bonds=%d Z_bonded=%.3f dt=%.4e PWave=%.4e H=%.6f "
      "kn_mean=%.6g setup_s=%.2f" % (O.numThreads, N, nb0, 2.0 * nb0 / N, O.dt,
                                     utils.PWaveTimeStep(), H, sum(kn) / len(kn), t_setup))
O.bodies[top].state.vel = (0, 0, -vel)


def sample(step):
    return dict(step=step, f_top=O.forces.f(top)[2], f_bot=-O.forces.f(bot)[2],
                ke=utils.kineticEnergy(), interactions=O.interactions.countReal(),
                listed=len(O.interactions),
                strain=(ztop - O.bodies[top].state.pos[2]) / H)


def show(s):
    print("SAMPLE step=%d strain=%.6e f_top=%.6e f_bot=%.6e ke=%.6e interactions=%d "
          "listed=%d" % (s["step"], s["strain"], s["f_top"], s["f_bot"], s["ke"],
                         s["interactions"], s["listed"]))
    sys.stdout.flush()


if timing:
    O.timingEnabled = True
t0 = time.perf_counter()
if nwarm > 0:  # O.run(0) would run forever
    O.run(nwarm, True)
twarm = time.perf_counter() - t0
hist = [sample(nwarm)]
show(hist[0])
wall = cpu = 0.0
done = 0
chunks = []
while done < nsteps:
    n = min(nsample, nsteps - done)
    t0 = time.perf_counter(); c0 = time.process_time()
    O.run(n, True)
    w = time.perf_counter() - t0
    wall += w; cpu += time.process_time() - c0
    done += n
    chunks.append(w / n)
    hist.append(sample(nwarm + done))
    show(hist[-1])
if timing:
    from yade import timing as yade_timing
    yade_timing.stats()
nb1 = bonds()
# the plates' contacts (FrictPhys): (plate, sphere radius, kn) -- bondem's plate stiffness
plates = [[i.id1 if i.id1 in (bot, top) else i.id2,
           O.bodies[i.id2 if i.id1 in (bot, top) else i.id1].shape.radius, i.phys.kn]
          for i in O.interactions if i.isReal and (i.id1 in (bot, top) or i.id2 in (bot, top))]
# interactions of the timed window: the mean of the samples (bonds, new contacts, walls)
n_int = sum(s["interactions"] for s in hist) / len(hist)
# pairs the InteractionLoop visits: real ones plus the collider's potential (Aabb overlap) ones
n_listed = sum(s["listed"] for s in hist) / len(hist)
res = dict(code="yade", law="CohFrictPhys/CohesionMoment", threads=O.numThreads,
           n_spheres=N, n_interactions=nb0, n_bonds_end=nb1, n_real_interactions=n_int, n_listed_pairs=n_listed,
           steps=done, warm_steps=nwarm, seconds=wall, warm_seconds=twarm,
           ms_per_step=1e3 * wall / done, best_chunk_ms_per_step=1e3 * min(chunks),
           ns_per_interaction_step=wall / (done * n_int) * 1e9,
           ns_per_bond_step=wall / (done * nb0) * 1e9,
           ns_per_listed_pair_step=wall / (done * n_listed) * 1e9,
           cpu_frac=cpu / wall, dt=O.dt, young=E, poisson=nu, alphaKr=akr, alphaKtw=aktw,
           vel=vel, damping=damping, detect=detect, H=H, zbot=zbot, ztop=ztop,
           f_top=hist[-1]["f_top"], f_bot=hist[-1]["f_bot"], ke=hist[-1]["ke"],
           strain=hist[-1]["strain"], collider_runs=collider.numAction, target_interv=interv,
           verlet_dist=collider.verletDist,
           plate_contacts=plates,
           samples=[[s["step"], s["f_top"], s["f_bot"], s["ke"]] for s in hist])
print("BONDED3D_RESULT " + json.dumps(res))
