//! O'Donovan's bounded sample (Trubal's triaxial set-up): an FCC block between rigid frictionless
//! walls at top and bottom, with no lateral periodicity; the confining pressure acts as forces on
//! the spheres of the four lateral faces.
//!
//! The block is cut along the lattice's cube planes: with s = a/√2 (a the contact spacing) the
//! sites are the points (i, j, l) s of a simple cubic grid with i + j + l even, i and j in
//! [0, k − 1] (k odd), l in [0, L − 1]. Layers of constant l are the square layers, s apart
//! vertically; the lateral faces i = 0, k − 1 and j = 0, k − 1 are {100} planes, whose spheres
//! form a square lattice of side a (area a² = 2s² each). In a homogeneous axisymmetric state the
//! four contacts a face sphere misses carry exactly σxx a² normal to the face, so a force p0 a² on
//! it is what the missing half-space would give, before and after the in-layer contacts open. Only
//! the edges (where faces meet each other or a wall) are not exact.

use super::*;

/// Grid position (i, j, l) of each sphere, in the order of the world's particles.
#[derive(Clone, Debug)]
pub struct Block {
    pub k: usize,
    pub layers: usize,
    pub sites: Vec<[usize; 3]>,
}

impl Block {
    pub fn new(k: usize, layers: usize) -> Block {
        let mut sites = Vec::new();
        for l in 0..layers {
            for j in 0..k {
                for i in 0..k {
                    if (i + j + l).is_multiple_of(2) {
                        sites.push([i, j, l]);
                    }
                }
            }
        }
        Block { k, layers, sites }
    }

    /// Spheres of a block: k² L / 2 for k odd and L even.
    pub fn count(k: usize, layers: usize) -> usize {
        Block::new(k, layers).sites.len()
    }
}

/// The twelve contact directions of the grid: two of (i, j, l) change by one.
pub const CONTACTS: [[i64; 3]; 12] = [
    [1, 1, 0],
    [1, -1, 0],
    [-1, 1, 0],
    [-1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [-1, 0, 1],
    [-1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
    [0, -1, 1],
    [0, -1, -1],
];

/// A sphere's shares of the lateral surface, per axis, in units of s² (s the grid spacing): the
/// projections of the facets of its Voronoi cell (the lattice's rhombic dodecahedron, one facet
/// of area a²/(2√2) towards each of its twelve neighbours) that face a neighbour missing beyond
/// a lateral face. Each such facet projects to s²/2 on each axis along which it faces; pressed
/// by p0, it gives the force that the missing neighbour's contact carries in the lattice under
/// isotropic p0, so the perfect lattice under these forces is in equilibrium. Neighbours beyond a
/// wall are the wall's. Mid-face: 2 (a²) along the inward normal; on a vertical edge 3/2 on each
/// of its faces; in an end layer 3/2 inwards and 1/2 towards its wall (the missing neighbour's
/// contact leant on it).
pub fn shares(site: [usize; 3], k: usize, layers: usize) -> Vector3<f64> {
    let mut share = Vector3::zeros();
    for d in CONTACTS {
        let n = [
            site[0] as i64 + d[0],
            site[1] as i64 + d[1],
            site[2] as i64 + d[2],
        ];
        let outside = |v: i64, size: usize| v < 0 || v >= size as i64;
        let lateral = outside(n[0], k) || outside(n[1], k);
        if lateral && !outside(n[2], layers) {
            for axis in 0..3 {
                // The missing neighbour pushed the sphere away from itself.
                share[axis] -= 0.5 * d[axis] as f64;
            }
        }
    }
    share
}

/// The block's current extent: mean positions of its outer grid planes.
#[derive(Clone, Copy, Debug)]
pub struct Extent {
    /// Mean x of the spheres with i = m and i = k − 1 − m, for the planes asked for (m = inset).
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// Mean z of the first and last layers.
    pub z: [f64; 2],
}

impl Extent {
    pub fn of(block: &Block, positions: &[Vector3<f64>], inset: usize) -> Extent {
        let (k, top) = (block.k, block.layers - 1);
        let mut sum = [[0.0f64; 2]; 3];
        let mut count = [[0usize; 2]; 3];
        for (site, x) in block.sites.iter().zip(positions) {
            for axis in 0..3 {
                let (lo, hi) = if axis == 2 {
                    (0, top)
                } else {
                    (inset, k - 1 - inset)
                };
                for (side, plane) in [lo, hi].into_iter().enumerate() {
                    if site[axis] == plane {
                        sum[axis][side] += x[axis];
                        count[axis][side] += 1;
                    }
                }
            }
        }
        let mean = |a: usize| [sum[a][0] / count[a][0] as f64, sum[a][1] / count[a][1] as f64];
        Extent {
            x: mean(0),
            y: mean(1),
            z: mean(2),
        }
    }

    pub fn widths(&self) -> Vector3<f64> {
        Vector3::new(
            self.x[1] - self.x[0],
            self.y[1] - self.y[0],
            self.z[1] - self.z[0],
        )
    }
}

/// The forces p0 puts on the spheres of the lateral faces at the block's current size: each
/// share times the face's mean grid cell normal to its axis (grid intervals of the outer planes).
pub fn confining_forces(block: &Block, positions: &[Vector3<f64>], p0: f64, out: &mut Vec<Vector3<f64>>) {
    let w = Extent::of(block, positions, 0).widths();
    let (k, layers) = (block.k, block.layers);
    let s = Vector3::new(
        w.x / (k - 1) as f64,
        w.y / (k - 1) as f64,
        w.z / (layers - 1) as f64,
    );
    let area = Vector3::new(s.y * s.z, s.x * s.z, s.x * s.y);
    out.clear();
    out.extend(
        block
            .sites
            .iter()
            .map(|&site| shares(site, k, layers).component_mul(&area) * p0),
    );
}

/// Spheres of a layer of the block, on average: the cross-section of their Voronoi cells is that
/// many times a² = 2 s_x s_y.
pub fn mean_per_layer(block: &Block) -> f64 {
    block.sites.len() as f64 / block.layers as f64
}

/// Weight of a contact between two sites in the Love–Weber sum of the box of sites
/// [m, k − 1 − m]² × [0, L − 1]: the fraction of its branch inside the box, a branch lying in a
/// face of the box counting half (and a quarter on an edge), so that a perfect lattice gives its
/// own stress. Contacts join sites at most one grid step apart along each axis.
pub fn box_weight(a: [usize; 3], b: [usize; 3], k: usize, layers: usize, inset: usize) -> f64 {
    let mut w = 1.0;
    for axis in 0..3 {
        let (lo, hi) = if axis == 2 {
            (0, layers - 1)
        } else {
            (inset, k - 1 - inset)
        };
        let (p, q) = (a[axis].min(b[axis]), a[axis].max(b[axis]));
        if p < lo || q > hi {
            return 0.0;
        }
        if p == q && (p == lo || p == hi) {
            w *= 0.5;
        }
    }
    w
}

/// What a sample reads of the block.
pub struct Reading {
    /// Love–Weber stress of the inner box (Pa).
    pub inner: nalgebra::Matrix3<f64>,
    /// The inner box's widths (m).
    pub inner_widths: Vector3<f64>,
    /// Whole-sample σzz: the walls' mean force over the block's cross-section, its layers'
    /// Voronoi cells (a layer's spheres times a² = 2 s_x s_y) (Pa).
    pub whole_szz: f64,
    /// Whole-sample σxx: the force applied to the x = 0 face over the area its shares add up to
    /// (Pa): p0 by construction, recomputed from the forces applied.
    pub whole_sxx: f64,
    /// Kinetic energy about the block's linear velocity field (J).
    pub fluctuation_energy: f64,
    /// The inner box's axial and lateral strain rates from that field (1/s).
    pub rates: Vector3<f64>,
}

pub fn read(world: &World<HertzMindlin>, block: &Block, inset: usize) -> Reading {
    let p = &world.particles;
    let (k, layers) = (block.k, block.layers);
    let inner_extent = Extent::of(block, &p.position, inset);
    let inner_widths = inner_extent.widths();
    let mut virial = nalgebra::Matrix3::zeros();
    for ([i, j], o) in world.touching_pairs() {
        let (i, j) = (i as usize, j as usize);
        let w = box_weight(block.sites[i], block.sites[j], k, layers, inset);
        if w > 0.0 {
            let branch = p.position[i] - p.position[j];
            virial += w * o.force * branch.transpose();
        }
    }
    let inner = virial / (inner_widths.x * inner_widths.y * inner_widths.z);
    let outer = Extent::of(block, &p.position, 0);
    let w = outer.widths();
    let wall_force: f64 = world
        .wall_contacts
        .iter()
        .filter(|c| c.active)
        .map(|c| c.force.normal)
        .sum();
    let on_face = block.sites.iter().zip(&world.applied).filter(|(s, _)| s[0] == 0);
    let (applied_x, share_x) = on_face.fold((0.0, 0.0), |(f, a), (site, force)| {
        (f + force.x, a + shares(*site, k, layers).x)
    });
    let grid = Vector3::new(
        w.x / (k - 1) as f64,
        w.y / (k - 1) as f64,
        w.z / (layers - 1) as f64,
    );
    // The velocity field the block's outer planes and the walls span.
    let mean_velocity = |axis: usize, plane: usize| {
        let (sum, n) = block
            .sites
            .iter()
            .zip(&p.velocity)
            .filter(|(s, _)| s[axis] == plane)
            .fold((0.0, 0usize), |(a, n), (_, v)| (a + v[axis], n + 1));
        sum / n as f64
    };
    let (bottom, top) = (&world.walls[0], &world.walls[1]);
    let gap = top.point.z - bottom.point.z;
    let rates = Vector3::new(
        (mean_velocity(0, k - 1) - mean_velocity(0, 0)) / w.x,
        (mean_velocity(1, k - 1) - mean_velocity(1, 0)) / w.y,
        (top.velocity.z - bottom.velocity.z) / gap,
    );
    let centre = Vector3::new(
        0.5 * (outer.x[0] + outer.x[1]),
        0.5 * (outer.y[0] + outer.y[1]),
        0.0,
    );
    let fluctuation_energy = p
        .position
        .iter()
        .zip(&p.velocity)
        .zip(&p.mass)
        .map(|((x, v), m)| {
            let field = Vector3::new(
                rates.x * (x.x - centre.x),
                rates.y * (x.y - centre.y),
                bottom.velocity.z + rates.z * (x.z - bottom.point.z),
            );
            0.5 * m * (v - field).norm_squared()
        })
        .sum();
    Reading {
        inner,
        inner_widths,
        whole_szz: 0.5 * wall_force / (mean_per_layer(block) * 2.0 * grid.x * grid.y),
        whole_sxx: applied_x / (share_x * grid.y * grid.z),
        fluctuation_energy,
        rates,
    }
}

/// The block at the isotropic overlap between its walls, the confining forces on its faces.
pub fn lattice(spec: &FccSpec, mu: f64, size: (usize, usize), dt: f64) -> (World<HertzMindlin>, Block) {
    let (k, layers) = size;
    let block = Block::new(k, layers);
    let (_, delta) = spec.isotropic_contact();
    let s = (spec.diameter - delta) / 2f64.sqrt();
    let mut world = World::new(Dimension::Three, spec.law(mu), dt);
    world.params.rotations_blocked = true;
    world.params.local_damping = spec.local_damping;
    world.params.wall_friction = Some(0.0);
    let (m, r) = (spec.mass(), spec.radius());
    let gap = r - spec.wall_overlap();
    let height = 2.0 * gap + (layers - 1) as f64 * s;
    // Room for the block to widen; no axis is periodic, the cell only bins the neighbour search.
    let margin = 2.0 * spec.diameter;
    let width = (k - 1) as f64 * s + 2.0 * margin;
    let mut cell = Cell::periodic(Vector3::new(width, width, height));
    cell.periodic = [false; 3];
    world.cell = Some(cell);
    world.walls = vec![
        Wall {
            point: Vector3::zeros(),
            normal: Vector3::z(),
            velocity: Vector3::zeros(),
        },
        Wall {
            point: Vector3::new(0.0, 0.0, height),
            normal: -Vector3::z(),
            velocity: Vector3::zeros(),
        },
    ];
    for &[i, j, l] in &block.sites {
        let x = Vector3::new(margin + i as f64 * s, margin + j as f64 * s, gap + l as f64 * s);
        world.particles.push(x, r, m, 0.4 * m * r * r);
    }
    world.neighbors.skin = 0.1 * spec.diameter;
    let mut applied = Vec::new();
    confining_forces(
        &block,
        &world.particles.position,
        spec.confining_stress,
        &mut applied,
    );
    world.applied = applied;
    (world, block)
}

/// Grid planes between the block's faces and its inner part: the inner box leaves out the face
/// spheres and the row behind them, where the faces' edges disturb the lattice.
pub const INNER_INSET: usize = 2;

/// Consecutive steps of small motion that end the isotropic settling.
const SETTLED_STEPS: u32 = 50;

/// One test of the bounded block: settling under p0, then the walls close.
pub fn simulate(spec: &FccSpec, run: &RunSpec, progress: &ProgressBar) -> Result<Run, RunError> {
    let RunSpec { mu, mode, size, .. } = *run;
    let stop = |context: String, instability: Option<crate::engine::Instability>| RunError {
        case: spec.common.id.clone(),
        run: format!("μ = {mu}, {}", mode.name()),
        context,
        instability,
    };
    let dt = run.timestep(spec);
    let (mut world, block) = lattice(spec, mu, size, dt);
    let p0 = spec.confining_stress;
    world.prepare();
    let particles = world.particles.len() as u64;
    let mut budget = crate::plan::Budget::new(
        progress,
        (spec.steps() + super::CONSOLIDATION_ESTIMATE).saturating_mul(particles),
    );
    world.requests.stiffness = false;
    let elastic = |w: &World<HertzMindlin>| {
        w.fold_touching(
            0.0,
            |acc, _, o| acc + 0.4 * o.normal_force * o.overlap,
            |a, b| a + b,
        )
    };

    let limit = spec.lattice_limit();
    // The step over the lattice's limit at its stiffest contact so far.
    let over_limit = |w: &World<HertzMindlin>| dt / limit.at(w.sums.peak_pair_overlap_ratio * spec.radius());
    // A health failure after the block left its quasi-static motion (at `departed`) ends the run
    // with what was judged; before it, it stops the run.
    let end_or_stop = |e: crate::engine::Instability, departed: Option<f64>, place: String| match departed {
        Some(at) => Ok(format!(
            "{e} {place}, after the block left its quasi-static motion at axial strain {at:.3e}"
        )),
        None => Err(stop(format!("unstable {place}"), Some(e))),
    };
    // (i) Settling: the walls stay put, the faces carry p0; the edges, which the shares do not
    // balance exactly, move until the block is at rest.
    let mut settled = 0;
    let mut consolidation_steps = 0u64;
    let mut applied = std::mem::take(&mut world.applied);
    while settled < SETTLED_STEPS {
        confining_forces(&block, &world.particles.position, p0, &mut applied);
        world.applied = std::mem::take(&mut applied);
        world.requests.diagnostics = true;
        world.step();
        applied = std::mem::take(&mut world.applied);
        world.applied = applied.clone();
        consolidation_steps += 1;
        let reading = read(&world, &block, INNER_INSET);
        let settled_elastic = elastic(&world);
        let quiet = reading.fluctuation_energy < 1e-3 * QUASI_STATIC * settled_elastic;
        settled = if quiet { settled + 1 } else { 0 };
        // Settling from rest moves the edges by round-off (1e-25 of the elastic energy); a step
        // above the limit at the stiffest contact grows that mode until contacts open, and it
        // saturates above the quiet level in a block no longer at p0.
        let over = over_limit(&world);
        if over > 1.0 && !quiet {
            return Err(stop(
                format!(
                    "unstable while settling (step {consolidation_steps}): the time step is {over:.3} of the lattice's critical step at its stiffest contact and the block's motion grew to {:.2e} of its elastic energy, above the {:.0e} it settles to",
                    reading.fluctuation_energy / settled_elastic,
                    1e-3 * QUASI_STATIC
                ),
                None,
            ));
        }
        if consolidation_steps.is_multiple_of(10) {
            world.check_health().map_err(|e| {
                stop(
                    format!("unstable while settling (step {consolidation_steps})"),
                    Some(e),
                )
            })?;
        }
        if consolidation_steps > 50_000 {
            return Err(stop(
                format!(
                    "the block did not come to rest under p0 (kinetic over elastic energy {:.2e})",
                    reading.fluctuation_energy / elastic(&world)
                ),
                None,
            ));
        }
    }
    budget.add(
        consolidation_steps
            .min(super::CONSOLIDATION_ESTIMATE)
            .saturating_mul(particles),
    );

    // (ii) Shear: the walls close at the axial rate, ramped up; the faces keep p0 at their size.
    let gap0 = world.walls[1].point.z - world.walls[0].point.z;
    let strain_rate = run.strain_rate(spec);
    let steps = (spec.axial_strain / (strain_rate * dt)).ceil() as u64;
    let every = (steps / spec.output_points as u64).max(1);
    let mut series = Series::new(columns(spec.boundary));
    let ramp_steps = run.ramp_steps(spec);
    let mut max_lateral_error = 0.0f64;
    let mut max_dt_ratio = 0.0f64;
    world.sums.peak_pair_overlap_ratio = 0.0;
    let mut interval_error = 0.0f64;
    // Where the block first left its quasi-static motion, and why the run ended before its end.
    let mut departed: Option<f64> = None;
    let mut ended: Option<String> = None;
    for step in 0..=steps {
        if step % every == 0 || step == steps {
            let reading = read(&world, &block, INNER_INSET);
            let s = &reading.inner;
            let (sxx, syy, szz) = (s[(0, 0)], s[(1, 1)], s[(2, 2)]);
            let lateral = sxx / p0 - 1.0;
            max_lateral_error = max_lateral_error.max(lateral.abs());
            interval_error = interval_error.max(lateral.abs());
            let widths = reading.inner_widths;
            let inner_k = (block.k - 1 - 2 * INNER_INSET) as f64;
            // The square layers' contact spacing: the grid's diagonal.
            let (ax, ay) = (2f64.sqrt() * widths.x / inner_k, 2f64.sqrt() * widths.y / inner_k);
            let h = widths.z / (block.layers - 1) as f64;
            let theta = thornton::interlayer_angle(ax, ay, h);
            let corrected = thornton::axisymmetric_ratio_at_angle(mu, theta);
            let contacts = world.fold_touching(
                (0usize, 0usize, 0.0f64),
                |(t, sl, e), _, o| {
                    (
                        t + 1,
                        sl + usize::from(o.sliding),
                        e + 0.4 * o.normal_force * o.overlap,
                    )
                },
                |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2),
            );
            let strain = 1.0 - (world.walls[1].point.z - world.walls[0].point.z) / gap0;
            // As in the cell: above the step limit at its stiffest contact a mode that flips sign
            // every step grows until contacts open and then saturates, nothing non-finite; the
            // block's motion off its linear velocity field with the step over the limit is that.
            let over = over_limit(&world);
            let moving = reading.fluctuation_energy > kinetic_limit(spec) * contacts.2;
            if over > 1.0 && moving {
                return Err(stop(
                    format!(
                        "unstable at axial strain {strain:.3e}: the time step is {over:.3} of the lattice's critical step at its stiffest contact and the block has left its quasi-static motion (kinetic energy about its linear velocity field {:.2e} of the elastic, above {:.0e})",
                        reading.fluctuation_energy / contacts.2,
                        kinetic_limit(spec)
                    ),
                    None,
                ));
            }
            if departed.is_none() && moving {
                departed = Some(strain);
            }
            let mut row = super::simulate::leading_columns(
                strain,
                [sxx, syy, szz],
                [lateral, std::mem::take(&mut interval_error)],
                (contacts.0, contacts.1),
                particles as f64,
            );
            row.extend([
                theta.to_degrees(),
                corrected,
                // The in-layer contacts are open at the peak: σyy/σxx is 1 by symmetry.
                1.0,
                reading.fluctuation_energy,
                contacts.2,
                // Axisymmetric: the friction lies along the sliding direction by symmetry.
                0.0,
            ]);
            row.extend([
                widths.x,
                widths.y,
                h,
                reading.rates.x,
                reading.rates.y,
                reading.rates.z,
            ]);
            row.push(reading.whole_szz);
            row.push(reading.whole_szz / reading.whole_sxx);
            series.rows.push(row);
            if let Err(e) = world.check_health() {
                // A block that has left its quasi-static motion (a frictionless one collapsing past
                // its peak) has nothing more to judge.
                ended = Some(end_or_stop(e, departed, format!("at axial strain {strain:.3e}"))?);
                series.rows.pop();
                break;
            }
            budget.add(every.saturating_mul(particles));
        }
        if step == steps {
            break;
        }
        let axial = -strain_rate * ((step + 1) as f64 / ramp_steps as f64).min(1.0);
        let gap = world.walls[1].point.z - world.walls[0].point.z;
        let speed = -0.5 * axial * gap;
        world.walls[0].velocity.z = speed;
        world.walls[1].velocity.z = -speed;
        for wall in world.walls.iter_mut() {
            wall.point += wall.velocity * dt;
        }
        let gap = world.walls[1].point.z - world.walls[0].point.z;
        world.cell.as_mut().expect("binning box").lengths.z = gap;
        confining_forces(&block, &world.particles.position, p0, &mut applied);
        std::mem::swap(&mut world.applied, &mut applied);
        let sample_next = (step + 1) % every == 0 || step + 1 == steps;
        world.requests.diagnostics = sample_next;
        world.step();
        if step.is_multiple_of(10) {
            if let Err(e) = world.check_health() {
                ended = Some(end_or_stop(
                    e,
                    departed,
                    format!("at step {step} of {steps} of the shear"),
                )?);
                break;
            }
        }
        if step % every == 0 {
            // The stiffest contact so far against the lattice's limit, as for the other boundaries.
            max_dt_ratio = max_dt_ratio.max(over_limit(&world));
        }
    }
    let (label, params) = simulate::identity(spec, run);
    let mut summary = Params::new();
    summary.insert("particles".into(), json!(world.particles.len()));
    summary.insert("consolidation_steps".into(), json!(consolidation_steps));
    summary.insert("shear_steps".into(), json!(steps));
    summary.insert("max_lateral_stress_error".into(), json!(max_lateral_error));
    summary.insert("max_timestep_over_critical".into(), json!(max_dt_ratio));
    summary.insert("neighbor_builds".into(), json!(world.neighbors.builds));
    summary.insert("kinetic_limit".into(), json!(kinetic_limit(spec)));
    summary.insert("ramp_steps".into(), json!(ramp_steps));
    summary.insert("inner_inset".into(), json!(INNER_INSET));
    if let Some(reason) = ended {
        summary.insert("ended_early".into(), json!(reason));
    }
    Ok(Run {
        label,
        params,
        series,
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shares_are_the_facets_facing_missing_neighbours() {
        for (k, layers) in [(7, 4), (9, 10), (11, 6)] {
            let block = Block::new(k, layers);
            assert_eq!(block.sites.len(), k * k * layers / 2);
            let (mid, last) = (layers / 2, layers - 1);
            // Mid-face: a² = 2 s² along the inward normal; inside: nothing.
            assert_eq!(shares([0, 2, mid], k, layers), Vector3::new(2.0, 0.0, 0.0));
            assert_eq!(shares([k - 1, 3, mid], k, layers), Vector3::new(-2.0, 0.0, 0.0));
            assert_eq!(shares([2, 2, mid], k, layers), Vector3::zeros());
            // A vertical edge: three of the four facets on each face (the fourth faces the other).
            assert_eq!(shares([0, 0, mid], k, layers), Vector3::new(1.5, 1.5, 0.0));
            // End layers: three facets inwards, the one leaning on the wall pushes towards it.
            assert_eq!(shares([0, 2, 0], k, layers), Vector3::new(1.5, 0.0, -0.5));
            let top = block.sites.iter().find(|s| s[0] == 0 && s[2] == last).unwrap();
            assert_eq!(shares(*top, k, layers).z, 0.5);
            assert_eq!(shares([0, 0, 0], k, layers), Vector3::new(1.0, 1.0, -1.0));
        }
    }

    #[test]
    fn a_perfect_lattice_under_its_forces_has_the_stress_p0_in_every_box() {
        // The lattice's own contact forces (all f, σ = p0 isotropic) weighed by `box_weight` over
        // a box of the grid give p0 on each axis, whatever the inset; the applied forces on
        // face x = 0 sum to p0 over its rectangle.
        let (k, layers) = (9, 8);
        let block = Block::new(k, layers);
        let s = 1.0;
        let p0 = 2.0;
        // σ = 2√2 f / a² with a² = 2s²: f = p0 a² / (2√2).
        let f = p0 * 2.0 * s * s / (2.0 * 2f64.sqrt());
        let index: std::collections::HashMap<[usize; 3], usize> =
            block.sites.iter().enumerate().map(|(n, s)| (*s, n)).collect();
        let x = |site: [usize; 3]| Vector3::new(site[0] as f64, site[1] as f64, site[2] as f64) * s;
        for inset in 0..3 {
            let mut virial = nalgebra::Matrix3::<f64>::zeros();
            for &a in index.keys() {
                for d in [
                    [1i64, 1, 0],
                    [1, -1, 0],
                    [1, 0, 1],
                    [1, 0, -1],
                    [0, 1, 1],
                    [0, 1, -1],
                ] {
                    let b = [a[0] as i64 + d[0], a[1] as i64 + d[1], a[2] as i64 + d[2]];
                    if b.iter().any(|c| *c < 0) {
                        continue;
                    }
                    let b = [b[0] as usize, b[1] as usize, b[2] as usize];
                    if !index.contains_key(&b) {
                        continue;
                    }
                    let l = x(a) - x(b);
                    let force = l.normalize() * f;
                    virial += box_weight(a, b, k, layers, inset) * force * l.transpose();
                }
            }
            let width = (k - 1 - 2 * inset) as f64 * s;
            let volume = width * width * (layers - 1) as f64 * s;
            for axis in 0..3 {
                let sigma = virial[(axis, axis)] / volume;
                assert!(
                    (sigma / p0 - 1.0).abs() < 1e-12,
                    "inset {inset}, axis {axis}: {sigma}"
                );
            }
        }
        let positions: Vec<Vector3<f64>> = block.sites.iter().map(|&t| x(t)).collect();
        let mut forces = Vec::new();
        confining_forces(&block, &positions, p0, &mut forces);
        // The applied forces balance the lattice's contacts on every sphere: the perfect lattice
        // is in equilibrium under p0.
        for (n, &a) in block.sites.iter().enumerate() {
            let mut total = forces[n];
            for d in CONTACTS {
                let b = [a[0] as i64 + d[0], a[1] as i64 + d[1], a[2] as i64 + d[2]];
                let branch = Vector3::new(-d[0] as f64, -d[1] as f64, -d[2] as f64) * s;
                if b[2] >= layers as i64 {
                    // Beyond the top wall: the wall pushes down on each of these.
                    total += branch.normalize().z * f * Vector3::z();
                    continue;
                }
                if b.iter().any(|c| *c < 0) {
                    continue;
                }
                if index.contains_key(&[b[0] as usize, b[1] as usize, b[2] as usize]) {
                    total += branch.normalize() * f;
                }
            }
            // Below the bottom wall: the walls carry the z part of the missing neighbours.
            if a[2] == 0 {
                total += 4.0 * f / 2f64.sqrt() * Vector3::z();
            }
            assert!(total.norm() < 1e-12 * f, "site {a:?}: {total:?}");
        }
        // Mid-face: p0 a² along the inward normal, nothing else.
        let mid = block.sites.iter().position(|t| *t == [k - 1, 2, 2]).unwrap();
        assert_eq!(forces[mid], Vector3::new(-p0 * 2.0 * s * s, 0.0, 0.0));
        // Inside: nothing.
        let inside = block.sites.iter().position(|t| *t == [2, 2, 2]).unwrap();
        assert_eq!(forces[inside], Vector3::zeros());
    }
}

/// The report's view of the bounded runs: the inner part's ratio and the whole block's against
/// axial strain, the peaks against the block's size, and a table of both studies.
pub mod present {
    use super::super::figures::{is_main, label, num, peak, points, thin};
    use super::*;
    use crate::report::figure::{Axis, Curve, Figure, Style, BLACK_INDEX};
    use crate::report::format::{sci, sig};
    use crate::report::Table;

    /// The whole block's peak: the largest whole-sample ratio of the run.
    pub fn whole_peak(run: &Run) -> Option<f64> {
        let whole = run.series.column("whole_ratio")?;
        whole.into_iter().filter(|v| v.is_finite()).reduce(f64::max)
    }

    /// First-order estimate of the whole block's peak over the inner part's: every contact at
    /// the inner part's force, the lateral faces exact. A layer's 2k(k − 1) inter-layer contacts
    /// (every edge of the k × k grid joins two layers) carry the walls' force, where its
    /// k²/2 spheres' Voronoi cells, at four contacts each, would carry 2k²: (k − 1)/k.
    pub fn whole_estimate(k: usize) -> f64 {
        (k - 1) as f64 / k as f64
    }

    fn sites(run: &Run, spec: &FccSpec) -> Option<usize> {
        let n = num(run, "particles").map(|n| n as usize);
        spec.sizes()
            .iter()
            .find(|s| Some(Block::count(s.0, s.1)) == n || spec.sizes().len() == 1)
            .map(|s| s.0)
    }

    pub fn figures(spec: &FccSpec, outcome: &Outcome) -> Vec<Figure> {
        let mut curves = Vec::new();
        let rigid = thornton::axisymmetric_ratio(spec.friction[0]);
        let mut strain_max = 0.0f64;
        for (c, run) in outcome.runs.iter().enumerate() {
            let inner = points(run, "axial_strain", "stress_ratio");
            strain_max = strain_max.max(inner.last().map_or(0.0, |p| p.0));
            curves.push(Curve {
                label: format!("{}, inner part", label(run)),
                colour: c,
                style: Style::Markers,
                points: thin(inner),
                legend: true,
            });
            curves.push(Curve {
                label: format!("{}, whole block", label(run)),
                colour: c,
                style: Style::Line,
                points: points(run, "axial_strain", "whole_ratio"),
                legend: true,
            });
        }
        curves.push(Curve {
            label: "Thornton, 2(1 + μ)/(1 − μ)".into(),
            colour: BLACK_INDEX,
            style: Style::Dashed,
            points: vec![(0.0, rigid), (strain_max, rigid)],
            legend: true,
        });
        let mut out = vec![Figure {
            id: "bounded-inner-whole".into(),
            title: "The inner part and the whole block: stress ratio against axial strain".into(),
            caption: "Markers: σzz/σxx of the inner part (Love–Weber, two grid planes in from each \
                      lateral face, between the centres of the end layers). Lines: the whole block, \
                      the walls' force over the block's cross-section against the p0 its faces \
                      carry. Dashed: Thornton's rigid value."
                .into(),
            x: Axis::linear("axial strain ε_zz", "1"),
            y: Axis::linear("stress ratio σ_zz / σ_xx", "1"),
            curves,
            markers: Vec::new(),
            key: vec!["markers: inner part, lines: whole block, dashed: Thornton".into()],
        }];
        // Peaks against the size.
        let main: Vec<&Run> = outcome.runs.iter().filter(|r| is_main(r)).collect();
        if main.len() > 1 {
            let mut inner = Vec::new();
            let mut whole = Vec::new();
            let mut ks = Vec::new();
            for run in &main {
                let Some(k) = sites(run, spec) else { continue };
                if let (Some((_, p)), Some(w)) = (peak(spec, run), whole_peak(run)) {
                    inner.push((k as f64, p));
                    whole.push((k as f64, w));
                    ks.push(k);
                }
            }
            inner.sort_by(|a, b| a.0.total_cmp(&b.0));
            whole.sort_by(|a, b| a.0.total_cmp(&b.0));
            let (lo, hi) = (
                ks.iter().copied().min().unwrap_or(5),
                ks.iter().copied().max().unwrap_or(25) + 8,
            );
            let estimate: Vec<(f64, f64)> = (lo..=hi)
                .filter(|k| k % 2 == 1)
                .map(|k| (k as f64, rigid * whole_estimate(k)))
                .collect();
            out.push(Figure {
                id: "bounded-size".into(),
                title: "Peak stress ratio against the block's size".into(),
                caption: "The inner part's peak (circles) and the whole block's (squares) against the \
                          sites a side k. Solid: the first-order estimate of the whole block's peak, \
                          (k − 1)/k of Thornton's (the face spheres miss a quarter of their inter-layer \
                          contacts). Dashed: Thornton."
                    .into(),
                x: Axis::linear("sites a side k", "1"),
                y: Axis::linear("peak σ_zz / σ_xx", "1"),
                curves: vec![
                    Curve {
                        label: "inner part".into(),
                        colour: 0,
                        style: Style::Markers,
                        points: inner,
                        legend: true,
                    },
                    Curve {
                        label: "whole block".into(),
                        colour: 1,
                        style: Style::Markers,
                        points: whole,
                        legend: true,
                    },
                    Curve {
                        label: "estimate (k − 1)/k × Thornton".into(),
                        colour: 1,
                        style: Style::Line,
                        points: estimate,
                        legend: true,
                    },
                    Curve {
                        label: "Thornton".into(),
                        colour: BLACK_INDEX,
                        style: Style::Dashed,
                        points: vec![(lo as f64, rigid), (hi as f64, rigid)],
                        legend: true,
                    },
                ],
                markers: Vec::new(),
                key: Vec::new(),
            });
        }
        out
    }

    pub fn table(spec: &FccSpec, outcome: &Outcome) -> Table {
        let rigid = thornton::axisymmetric_ratio(spec.friction[0]);
        let mut rows = Vec::new();
        for run in &outcome.runs {
            let k = sites(run, spec);
            let size = spec
                .sizes()
                .iter()
                .find(|s| Some(s.0) == k)
                .map(|s| format!("{} × {} ({})", s.0, s.1, Block::count(s.0, s.1)))
                .unwrap_or_else(|| "—".into());
            let p0 = num(run, "p0").unwrap_or(spec.confining_stress);
            let inner = peak(spec, run).map(|(_, p)| p);
            let whole = whole_peak(run);
            let lateral = run
                .summary
                .get("max_lateral_stress_error")
                .and_then(Value::as_f64);
            let cell = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map(f).unwrap_or_else(|| "—".into());
            rows.push(vec![
                size,
                format!("{} kPa", sig(p0 / 1e3, 3)),
                cell(inner, &|p| format!("{p:.5}")),
                cell(inner, &|p| sci(p / rigid - 1.0)),
                cell(whole, &|w| format!("{w:.4}")),
                cell(whole, &|w| sig(w / rigid, 4)),
                cell(k.filter(|_| whole.is_some()).map(|k| k as f64), &|k| {
                    sig(whole_estimate(k as usize), 4)
                }),
                cell(lateral, &|e| sig(100.0 * e, 2)),
            ]);
        }
        Table {
            caption: format!(
                "The size and confining-stress studies: the inner part's peak against Thornton's {rigid:.5}, \
                 the whole block's peak and its fraction of Thornton's beside the first-order estimate \
                 (k − 1)/k, and the largest departure of the inner part's lateral stress from p0 over \
                 the shear."
            ),
            header: [
                "Block k × L (spheres)",
                "p0",
                "Inner peak",
                "Inner / Thornton − 1",
                "Whole peak",
                "Whole / Thornton",
                "(k − 1)/k",
                "max |σxx,inner/p0 − 1| (%)",
            ]
            .map(String::from)
            .to_vec(),
            rows,
            math_columns: vec![],
        }
    }
}
