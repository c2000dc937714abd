# ---- The script itself (the same for every run; the numbers above are the run's). ----
import math

# Linear springs and dashpots, as the case: ViscElMat given kn, ks, cn and cs (the explicit path of
# Ip2_ViscElMat_ViscElMat_ViscElPhys; its tc/en/et path would derive them from a contact time and
# restitutions). The contact takes each of the four from the two materials in series,
# 1/(1/x1 + 1/x2): a plane of the body's own material would halve them, so the material (the
# plane's too) is given twice the case's values, and the contact gets KN, KS, CN, CS themselves.
# The friction angle is the smaller of the two materials', so the plane's is the run's.
mat = O.materials.append(ViscElMat(kn=2.0 * KN, ks=2.0 * KS, cn=2.0 * CN, cs=2.0 * CS,
                                   frictionAngle=math.atan(MU), density=RHO, label='m'))
plane = O.bodies.append(utils.wall(0.0, axis=2, sense=1, material=mat))
ball = O.bodies.append(utils.sphere((0.0, 0.0, Z0), R, material=mat))
b = O.bodies[ball]
if DISK:
    # YADE has no disk: a sphere of the disk's radius stands for it, held in the plane of motion
    # (no translation along y, no spin about x or z; set on the state, utils.sphere takes no
    # blockedDOFs). utils.sphere gives it a sphere's mass and inertia, 4/3 pi r^3 rho and
    # 2/5 m r^2: they are set by hand to the disk's per metre of thickness, rho pi r^2 and
    # 1/2 m r^2 (a sphere's inertia would make a sliding disk's omega 25 % high).
    b.state.blockedDOFs = 'yXZ'
    b.state.mass = MASS
    b.state.inertia = Vector3(INERTIA, INERTIA, INERTIA)
# The case's mass and inertia: checked, not assumed.
assert abs(b.state.mass / MASS - 1.0) < 1e-12, (b.state.mass, MASS)
assert abs(b.state.inertia[1] / INERTIA - 1.0) < 1e-12, (b.state.inertia[1], INERTIA)

def sample():
    # Run before NewtonIntegrator: the positions and contact forces are of step n, at time
    # O.time = n dt, but YADE's leapfrog keeps the velocities of step n - 1/2. The case's series
    # are of one instant: the velocities are brought to step n with half a step of the forces.
    # The first row is t = 0: the grader integrates the rotation from it.
    f = O.forces.f(ball)
    t = O.forces.t(ball)
    v = b.state.vel[0] + 0.5 * O.dt * (f[0] / MASS + GX)
    w = b.state.angVel[1] + 0.5 * O.dt * t[1] / INERTIA
    # O.forces holds the contact's force alone (NewtonIntegrator adds gravity itself): its z part
    # is the plane's normal force and minus its x part the friction force.
    out.write('%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n' % (O.iter * DT, w, v, t[1], f[2], -f[0]))

O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
    InteractionLoop(
        [Ig2_Wall_Sphere_ScGeom()],
        # The normal force is kn delta + cn v_n, never pulling (YADE sets a negative sum to 0, as
        # the case). Not the case's law, and no parameter makes it so: YADE caps the tangential
        # spring alone at mu N and, while the spring is under the cap, adds the dashpot cs v_t
        # beyond it (the case caps the two together).
        [Ip2_ViscElMat_ViscElMat_ViscElPhys()],
        [Law2_ScGeom_ViscElPhys_Basic()]),
    PyRunner(command='sample()', iterPeriod=EVERY, initRun=True),
    # damping=0: NewtonIntegrator's default local damping (0.2) is not in the case.
    NewtonIntegrator(damping=0.0, gravity=(GX, 0.0, GZ)),
]
O.dt = DT
# Leapfrog from v(-dt/2) = -dt/2 a(0) is velocity Verlet from rest: the same positions at every
# step. (Starting from v = 0 puts the whole run half a step ahead.) a(0) is gravity's, less the
# normal part the plane carries when released at the static overlap; no friction acts at t = 0.
b.state.vel = (-0.5 * DT * GX, 0.0, -0.5 * DT * A0Z)
out = open(OUTPUT, 'w')
out.write('time,angular_velocity,velocity,torque,normal_force,friction_force\n')
# One step beyond the last sample: the sampler runs before that step's integration.
O.run(STEPS + 1, True)
out.close()
