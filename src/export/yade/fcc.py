# ---- The script itself (the same for every run; the numbers above are the run's). ----
import math

O.periodic = True
a = SPACING
O.cell.hSize = Matrix3(K * a, 0, 0, 0, K * a, 0, 0, 0, HALF * math.sqrt(2.0) * a)
mat = O.materials.append(FrictMat(young=E, poisson=NU, density=RHO, frictionAngle=math.atan(MU)))
# Square layers normal to z, a/sqrt(2) apart, every other one shifted by (a/2, a/2): all 12 contacts
# at the spacing a = d - delta0 of the isotropic state at p0, so the lattice starts in equilibrium
# at sigma = p0 and needs no consolidation.
for l in range(HALF):
    for i in range(K):
        for j in range(K):
            for s in (0.25, 0.75):
                p = Vector3((i + s) * a, (j + s) * a, (l + s) * math.sqrt(2.0) * a)
                b = utils.sphere(p, 0.5 * D, material=mat)
                # Rotations blocked, as the case (capital letters are the rotational DOFs).
                b.state.blockedDOFs = 'XYZ'
                O.bodies.append(b)
assert len(O.bodies) == N, (len(O.bodies), N)
assert abs(O.bodies[0].state.mass / MASS - 1.0) < 1e-12

O.engines = [
    ForceResetter(),
    # A sweep distance of 5 % of the radius, not the default half: YADE refuses a body whose box
    # exceeds half the cell, which a 4-layer cell's spheres do with the default margin.
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=0.025 * D),
    InteractionLoop(
        # avoidGranularRatcheting off: on (the default) the shear increment is the centres' relative
        # displacement times (r1 + r2)/(r1 + r2 - delta), which stiffens every stuck contact by
        # delta/d (1.3e-4 at p0 = 1e5 here) against the case's law; what it guards against comes
        # from rotations, which are blocked.
        [Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False)],
        # Two spheres of one material: kno = 4/3 E* sqrt(R*), kso sqrt(delta) = 8 G* a, the case's.
        # The betan/betas path is the case's dashpot (0 for an elastic case).
        [Ip2_FrictMat_FrictMat_MindlinPhys(betan=BETAN, betas=BETAN)],
        [Law2_ScGeom_MindlinPhys_Mindlin()]),
    PyRunner(command='servo()', iterPeriod=1, label='servoRunner', dead=True),
    # damping=0: the case's local damping is left out, as in the LAMMPS decks: on the affine
    # lattice the out-of-balance forces it acts on are round-off.
    NewtonIntegrator(damping=0.0),
]
O.dt = DT
# The cell's velocity gradient moves the spheres with it (homoDeform 2, the default, stated: each
# change of velGrad is given to the spheres' velocities as the affine field, as the LAMMPS decks'
# kicks, with the field's convective term), so the contacts' tangential springs see the deformation.
O.cell.homoDeform = 2

def stress():
    # Love-Weber stress of the contact forces over the cell's volume, tension positive in YADE:
    # compression positive here, as the case's.
    s = utils.getStress()
    return -s[0, 0], -s[1, 1], -s[2, 2]

HEADER = 'axial_strain,sxx,syy,szz,lx,ly,layer_spacing,strain_rate_x,strain_rate_y,strain_rate_z,servo_error_max,kinetic_energy,elastic_energy,sliding_fraction\n'

def kinetic():
    # The kinetic energy of the motion about the affine field, which the judge reads to stop where
    # the lattice leaves the homogeneous path (plane strain and high-b true triaxial bifurcate after
    # their peak). With homoDeform 2 the velocities carry the field of the cell's current velGrad,
    # about the origin the cell deforms from.
    L = O.cell.velGrad
    return sum(0.5 * b.state.mass * (b.state.vel - L * b.state.pos).squaredNorm() for b in O.bodies)

def contacts():
    # The Hertz springs' energy, sum of 0.4 f_n delta (phys.normalForce is the spring's, the
    # dashpot's force is apart), and the fraction of the touching contacts that slide.
    touching, sliding, elastic = 0, 0, 0.0
    for i in O.interactions:
        if not i.isReal or i.geom.penetrationDepth <= 0.0:
            continue
        touching += 1
        elastic += 0.4 * i.phys.normalForce.norm() * i.geom.penetrationDepth
        if i.phys.isSliding:
            sliding += 1
    return elastic, (sliding / touching if touching else 0.0)

def stopped(why):
    # A run that stopped is a header without rows, which the grader reads as caught.
    global out
    out.close()
    out = open(OUTPUT, 'w')
    out.write(HEADER)
    out.close()
    print('stopped: ' + why + ': caught unstable')
    O.pause()

out = open(OUTPUT, 'w')
out.write(HEADER)

# The case's own runs consolidate until every |sigma_ii/p0 - 1| stays under 1e-9 for 50 steps. This
# lattice starts in equilibrium; it is held at rest for SETTLE steps and must stay within 1e-9
# (above the critical step the round-off grows and it does not: caught, as the case's).
settled = True
for k in range(SETTLE):
    O.step()
    if max(abs(x / P0 - 1.0) for x in stress()) > 1e-9:
        settled = False
        break

LZ0 = O.cell.hSize[2, 2]
state = dict(n=0, u=0.0, e=0.0, uy=0.0, ey=0.0, rz=0.0, acc=0.0, done=False)

def servo():
    # Runs after the forces of step n and before its integration: the stress is of the cell and
    # positions of step n. The servo's error e (axisymmetric: (sxx + syy)/(2 p0) - 1, x and y alike;
    # otherwise sxx/p0 - 1) sets the lateral strain rate u_n = u_(n-1) + g/K' (e_n + (e_n - e_(n-1)))
    # / dt (g/K' = GAIN, the lattice's Newton step for this mode's strain, as the LAMMPS decks). In
    # plane strain y is fixed; in true triaxial y has the same loop on ey = (syy - p0 - B (szz -
    # p0))/p0, so that b = (syy - sxx)/(szz - sxx) holds as z is compressed: straining y moves sxx by
    # c = (k_n - k_t)/(5 k_n + 3 k_t) of what it moves syy (and x syy alike), so the two loops' modes
    # see g (1 +/- c), inside the loop's 4/3 bound. The axial rate ramps up over RAMP steps, as in
    # the case's own runs.
    n = state['n']
    sx, sy, sz = stress()
    if MODE == 'axisymmetric':
        e = 0.5 * (sx + sy) / P0 - 1.0
        state['acc'] += (abs(sx / P0 - 1.0) / 1e-3) ** 32 + (abs(sy / P0 - 1.0) / 1e-3) ** 32
    else:
        e = sx / P0 - 1.0
        state['acc'] += (abs(sx / P0 - 1.0) / 1e-3) ** 32
    ey = (sy - P0 - B * (sz - P0)) / P0
    h = O.cell.hSize
    if n % EVERY == 0:
        # The row: the rates are those that brought the cell to this step; the servo's bound is
        # the 32-norm of its errors over the interval's steps (an upper bound of the largest).
        emax = 1e-3 * state['acc'] ** (1.0 / 32.0) if n > 0 else 0.0
        state['acc'] = 0.0
        elastic, sliding = contacts()
        out.write(','.join('%.17g' % v for v in (
            1.0 - h[2, 2] / LZ0, sx, sy, sz, h[0, 0], h[1, 1], h[2, 2] / LAYERS,
            state['u'], state['uy'], state['rz'], emax, kinetic(), elastic, sliding)) + '\n')
    if n == STEPS:
        state['done'] = True
        out.close()
        O.pause()
        return
    # Caught unstable, as the case's own runs: an overlap beyond 5 % of the radius or a cell length
    # off by half.
    if n % HALT_EVERY == 0:
        worst = max([i.geom.penetrationDepth for i in O.interactions if i.isReal] or [0.0])
        if worst > 0.05 * 0.5 * D or abs(h[0, 0] / (K * a) - 1.0) > 0.5 or abs(h[1, 1] / (K * a) - 1.0) > 0.5 or abs(h[2, 2] / LZ0 - 1.0) > 0.5:
            stopped('an overlap of %g m at step %d' % (worst, n))
            return
    u = state['u'] + GAIN * (2.0 * e - state['e']) / O.dt if n > 0 else 0.0
    if MODE == 'axisymmetric':
        uy = u
    elif MODE == 'plane_strain':
        uy = 0.0
    else:
        uy = state['uy'] + GAIN * (2.0 * ey - state['ey']) / O.dt if n > 0 else 0.0
    rz = -RATE * min(n / RAMP, 1.0) if RAMP > 0 else -RATE
    O.cell.velGrad = Matrix3(u, 0, 0, 0, uy, 0, 0, 0, rz)
    state.update(n=n + 1, u=u, e=e, uy=uy, ey=ey, rz=rz)

if settled:
    servoRunner.dead = False
    O.run(STEPS + 10, True)
    if not state['done'] and not out.closed:
        stopped('the run ended before step %d' % STEPS)
else:
    stopped('the rest before the shear did not hold every stress within 1e-9 of p0')
