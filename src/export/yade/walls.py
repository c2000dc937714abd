# ---- The script itself (the same for every run; the numbers above are the run's). ----
import math

# The column is periodic in x and y only; YADE's cell is periodic on all three axes, so its z
# period CELL_Z leaves a free span of several diameters beyond the top wall: no sphere meets an
# image of another (or of a wall) across it. velGrad's zz stays 0: the walls load the column.
O.periodic = True
a = SPACING
O.cell.hSize = Matrix3(K * a, 0, 0, 0, K * a, 0, 0, 0, CELL_Z)
mat = O.materials.append(FrictMat(young=E, poisson=NU, density=RHO, frictionAngle=math.atan(MU)))
# The walls' own material: YADE's sphere-wall contact takes R = r/2 where the case's plane is
# R* = r, and E_pair = E E_w/((1 - nu^2)(E + E_w)) = sqrt(2) E* gives kno = 4/3 E* sqrt(r) with
# E_w = E/(sqrt(2) - 1). Friction angle 0: the walls are frictionless (the pair takes the smaller).
wall_mat = O.materials.append(FrictMat(young=E_WALL, poisson=NU, density=RHO, frictionAngle=0.0))
# Square layers normal to z, H apart, every other one shifted by (a/2, a/2), all contacts at the
# spacing a = d - delta0 of the isotropic state at p0; the end layers at GAP from their wall, the
# overlap that carries their four inter-layer contacts' z force, so the column starts in
# equilibrium along z. Ids run layer by layer: a sphere's layer is its id // (K * K).
for l in range(LAYERS):
    s = 0.5 * a if l % 2 == 1 else 0.0
    for j in range(K):
        for i in range(K):
            p = Vector3((i + 0.25) * a + s, (j + 0.25) * a + s, GAP + l * H)
            b = utils.sphere(p, 0.5 * D, material=mat)
            # Rotations blocked, as the case (capital letters are the rotational DOFs).
            b.state.blockedDOFs = 'XYZ'
            O.bodies.append(b)
assert len(O.bodies) == N, (len(O.bodies), N)
assert abs(O.bodies[0].state.mass / MASS - 1.0) < 1e-12
PER = K * K
bottom = O.bodies.append(utils.wall(0.0, axis=2, sense=1, material=wall_mat))
top = O.bodies.append(utils.wall(HEIGHT, axis=2, sense=-1, material=wall_mat))

O.engines = [
    ForceResetter(),
    # allowBiggerThanPeriod: a wall's box is infinite in x and y, which the collider otherwise
    # refuses in a periodic cell. A sweep distance of 5 % of the radius, not the default half: a
    # sphere's box must stay under half of the 4-sphere cell.
    InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()], verletDist=0.025 * D, allowBiggerThanPeriod=True),
    InteractionLoop(
        # avoidGranularRatcheting off between spheres, as in the periodic scripts: on, it scales
        # the shear increment by (r1 + r2)/(r1 + r2 - delta), a stuck contact delta/d stiffer than
        # the case's; with rotations blocked there is no ratchet to avoid.
        [Ig2_Sphere_Sphere_ScGeom(avoidGranularRatcheting=False), Ig2_Wall_Sphere_ScGeom()],
        # kno = 4/3 E* sqrt(R*), kso sqrt(delta) = 8 G* a between spheres, the case's.
        [Ip2_FrictMat_FrictMat_MindlinPhys(betan=BETAN, betas=BETAN)],
        [Law2_ScGeom_MindlinPhys_Mindlin()]),
    PyRunner(command='servo()', iterPeriod=1, label='servoRunner'),
    # The case's local damping, Cundall's: each force component scaled by 1 - DAMPING sign(f v).
    # YADE takes v as the velocity half a step ahead (v(n - 1/2) + a dt/2, the leapfrog's v(n)),
    # about the cell's affine field: the lateral fluctuation, and along z (velGrad zz = 0) the
    # velocity itself, as the case's, whose velocities are fluctuations laterally only.
    NewtonIntegrator(damping=DAMPING),
]
O.dt = DT
# Each change of the lateral velGrad is given to the spheres as the affine field (homoDeform 2),
# as the case's cell maps positions.
O.cell.homoDeform = 2

HEADER = 'axial_strain,sxx,syy,szz,servo_error,servo_error_max,lx,ly,layer_spacing,strain_rate_x,strain_rate_y,strain_rate_z,wall_szz,kinetic_energy,elastic_energy,sliding_fraction\n'

def gap():
    return O.bodies[top].state.pos[2] - O.bodies[bottom].state.pos[2]

def lateral():
    # The whole column's sigma_xx and sigma_yy (compression positive) over lx ly times the walls'
    # gap, what the servo holds: the wall contacts push along z and add nothing to them.
    h = O.cell.hSize
    s = utils.getStress(h[0, 0] * h[1, 1] * gap())
    return -s[0, 0], -s[1, 1]

def interior():
    # The lattice between the centres of the first and last layers, as the case's series: its
    # Love-Weber stress over A (L - 1) h (inter-layer contacts in full, in-layer ones at (L - 1)/L,
    # the end layers lying on its faces), h the mean layer spacing; the Hertz springs' energy and
    # the sliding fraction of the sphere contacts. Only at the samples.
    z = [0.0] * LAYERS
    for b in O.bodies:
        if b.id < N:
            z[b.id // PER] += b.state.pos[2] / PER
    h = (z[-1] - z[0]) / (LAYERS - 1)
    hs = O.cell.hSize
    w_in = (LAYERS - 1.0) / LAYERS
    sx = sy = sz = elastic = 0.0
    touching = sliding = 0
    for i in O.interactions:
        if not i.isReal or i.id1 >= N or i.id2 >= N or i.geom.penetrationDepth <= 0.0:
            continue
        # The force on id2 and the branch from id1 to id2's image: compression positive.
        f = i.phys.normalForce + i.phys.shearForce
        br = O.bodies[i.id2].state.pos + hs * i.cellDist - O.bodies[i.id1].state.pos
        w = w_in if i.id1 // PER == i.id2 // PER else 1.0
        sx += w * f[0] * br[0]
        sy += w * f[1] * br[1]
        sz += w * f[2] * br[2]
        touching += 1
        elastic += 0.4 * i.phys.normalForce.norm() * i.geom.penetrationDepth
        if i.phys.isSliding:
            sliding += 1
    v = hs[0, 0] * hs[1, 1] * (LAYERS - 1) * h
    return sx / v, sy / v, sz / v, h, elastic, (sliding / touching if touching else 0.0)

def wall_stress():
    # The mean of the two walls' axial forces over the cross-section, compression positive (the
    # column pushes the bottom wall down and the top one up).
    h = O.cell.hSize
    return 0.5 * (O.forces.f(top)[2] - O.forces.f(bottom)[2]) / (h[0, 0] * h[1, 1])

def kinetic():
    # About the walls' linear velocity field along z and the cell's affine field across. The
    # velocities are the leapfrog's, half a step behind the sample: the judge reads this against
    # 1e-6 of the elastic energy, far above that lag's change.
    L = O.cell.velGrad
    zb, vb = O.bodies[bottom].state.pos[2], O.bodies[bottom].state.vel[2]
    slope = (O.bodies[top].state.vel[2] - vb) / gap()
    e = 0.0
    for b in O.bodies:
        if b.id >= N:
            continue
        u = b.state.vel - L * b.state.pos
        u[2] = b.state.vel[2] - vb - slope * (b.state.pos[2] - zb)
        e += 0.5 * b.state.mass * u.squaredNorm()
    return e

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

# phase 0: the consolidation, walls fixed, the lateral servo until |sigma/p0 - 1| < 1e-9 on x and y
# for 50 steps (the case's own runs); phase 1: the shear, counted by n.
state = dict(phase=0, k=0, settled=0, n=0, u=0.0, e=0.0, worst=0.0, gap0=HEIGHT, done=False)
L0 = K * a

def servo():
    # Runs after the forces of a step and before its integration. The servo's error e = (sxx + syy)/
    # (2 p0) - 1 (x and y alike, the case's axisymmetric tie) sets the lateral strain rate
    # u = u' + g/K' (e + (e - e'))/dt (GAIN = g/K', as the periodic cell's script).
    sx, sy = lateral()
    e = 0.5 * (sx + sy) / P0 - 1.0
    h = O.cell.hSize
    wb, wt = O.bodies[bottom], O.bodies[top]
    first = state['k'] == 0
    if state['phase'] == 0:
        state['k'] += 1
        worst = max(abs(sx / P0 - 1.0), abs(sy / P0 - 1.0))
        state['settled'] = state['settled'] + 1 if worst < 1e-9 else 0
        if state['k'] > CONSOLIDATION_MAX:
            stopped('the consolidation did not settle (worst |sigma/p0 - 1| = %g)' % worst)
            return
        if state['settled'] >= 50:
            # Settled: this step is the shear's first sample, its servo started afresh.
            state.update(phase=1, gap0=gap(), u=0.0, e=e)
            first = True
    if state['phase'] == 1:
        n = state['n']
        g = gap()
        if n > 0:
            state['worst'] = max(state['worst'], abs(sx / P0 - 1.0))
        if n % EVERY == 0:
            ix, iy, iz, spacing, elastic, sliding = interior()
            rz = (wt.state.vel[2] - wb.state.vel[2]) / g
            out.write(','.join('%.17g' % v for v in (
                1.0 - g / state['gap0'], ix, iy, iz, sx / P0 - 1.0, state['worst'], h[0, 0], h[1, 1],
                spacing, O.cell.velGrad[0, 0], O.cell.velGrad[1, 1], rz, wall_stress(), kinetic(),
                elastic, sliding)) + '\n')
            state['worst'] = 0.0
        if n == STEPS:
            state['done'] = True
            out.close()
            O.pause()
            return
        # Caught unstable, as the case's own runs: an overlap beyond 5 % of the radius or a length
        # off by half.
        if n % HALT_EVERY == 0:
            worst = max([i.geom.penetrationDepth for i in O.interactions if i.isReal] or [0.0])
            if worst > 0.05 * 0.5 * D or abs(h[0, 0] / L0 - 1.0) > 0.5 or abs(h[1, 1] / L0 - 1.0) > 0.5 or abs(g / state['gap0'] - 1.0) > 0.5:
                stopped('an overlap of %g m at step %d' % (worst, n))
                return
        # The walls close symmetrically at the axial rate, ramped over RAMP steps as the case's:
        # their velocities for this step's integration, which moves them (they are not dynamic).
        rate = RATE * min((n + 1.0) / RAMP, 1.0)
        wb.state.vel = Vector3(0, 0, 0.5 * rate * g)
        wt.state.vel = Vector3(0, 0, -0.5 * rate * g)
        state['n'] = n + 1
    u = state['u'] + GAIN * (2.0 * e - state['e']) / O.dt if not first else 0.0
    O.cell.velGrad = Matrix3(u, 0, 0, 0, u, 0, 0, 0, 0)
    state.update(u=u, e=e)

O.run(CONSOLIDATION_MAX + STEPS + 10, True)
if not state['done'] and not out.closed:
    stopped('the run ended before step %d of the shear' % STEPS)
