//! One FCC test on our engine: the lattice, the stress servo, consolidation and shear.

use super::*;

/// Builds the lattice at the isotropic overlap: positions, and the periodic cell.
pub fn lattice(spec: &FccSpec, mu: f64, size: (usize, usize), dt: f64) -> World<HertzMindlin> {
    let (k, layers) = size;
    let (_, delta) = spec.isotropic_contact();
    let a = spec.diameter - delta;
    let h = a / 2f64.sqrt();
    let mut world = World::new(Dimension::Three, spec.law(mu), dt);
    world.params.rotations_blocked = true;
    world.params.local_damping = spec.local_damping;
    let (m, r) = (spec.mass(), spec.radius());
    // Between walls the first layer sits at the wall overlap that carries its four upward
    // contacts (2√2 f along z), so the column starts in equilibrium.
    let (height, z0) = match spec.boundary {
        Boundary::Periodic => (layers as f64 * h, 0.5 * h),
        // A bounded block has its own lattice (`bounded::lattice`).
        Boundary::WallsZ | Boundary::Bounded => {
            let gap = r - spec.wall_overlap();
            (2.0 * gap + (layers - 1) as f64 * h, gap)
        }
    };
    let mut cell = Cell::periodic(Vector3::new(k as f64 * a, k as f64 * a, height));
    if spec.boundary == Boundary::WallsZ {
        cell.periodic[2] = false;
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
        world.params.wall_friction = Some(0.0);
    }
    world.cell = Some(cell);
    for layer in 0..layers {
        let shift = if layer % 2 == 1 { 0.5 * a } else { 0.0 };
        for iy in 0..k {
            for ix in 0..k {
                let x = Vector3::new(
                    (ix as f64 + 0.25) * a + shift,
                    (iy as f64 + 0.25) * a + shift,
                    match spec.boundary {
                        Boundary::Periodic => (layer as f64 + 0.5) * h,
                        Boundary::WallsZ | Boundary::Bounded => z0 + layer as f64 * h,
                    },
                );
                world.particles.push(x, r, m, 0.4 * m * r * r);
            }
        }
    }
    world.neighbors.skin = 0.1 * spec.diameter;
    world
}

/// Steps between checks for a run gone unstable (non-finite state, absurd overlap).
const HEALTH_EVERY: u64 = 10;
/// Steps between refreshes of the servo's stiffness during shear.
const STIFFNESS_EVERY: u64 = 8;
/// Steps between counts of the sliding contacts (with the stiffness). Every fourth stiffness
/// step was too late: a damped lattice's peak (e 0.5, μ 0.45, b 0.9), where a second family
/// starts sliding, then fell after its homogeneous motion ended, and no peak was judged.
const SLIDING_EVERY: u64 = STIFFNESS_EVERY;
/// Consecutive steps within 1e-9 of p0 that end the isotropic consolidation.
const SETTLED_STEPS: u32 = 50;

/// Columns of an FCC series; a wall-bounded column adds the walls' σzz (`wall_szz`).
pub fn columns(boundary: Boundary) -> Vec<Column> {
    let mut columns: Vec<Column> = [
        ("axial_strain", "1"),
        ("stress_ratio", "1"),
        ("intermediate_ratio", "1"),
        ("b", "1"),
        ("sxx", "Pa"),
        ("syy", "Pa"),
        ("szz", "Pa"),
        ("servo_error", "1"),
        ("servo_error_max", "1"),
        ("contacts_per_sphere", "1"),
        ("sliding_fraction", "1"),
        ("contact_angle", "deg"),
        ("corrected_ratio", "1"),
        ("corrected_intermediate", "1"),
        ("kinetic_energy", "J"),
        ("elastic_energy", "J"),
        ("friction_slip_angle", "deg"),
    ]
    .iter()
    .map(|(n, u)| Column::new(n, u))
    .collect();
    // The lattice's geometry, from which a grader recomputes the deformed-cell reference.
    columns.push(Column::new("lx", "m"));
    columns.push(Column::new("ly", "m"));
    columns.push(Column::new("layer_spacing", "m"));
    for axis in ["x", "y", "z"] {
        columns.push(Column::new(&format!("strain_rate_{axis}"), "1/s"));
    }
    if boundary != Boundary::Periodic {
        columns.push(Column::new("wall_szz", "Pa"));
    }
    if boundary == Boundary::Bounded {
        // The whole block's ratio: the walls' σzz over the σxx the face forces apply.
        columns.push(Column::new("whole_ratio", "1"));
    }
    columns
}

/// The cell's lengths if one has moved by more than half from `reference`: no servo step does
/// that to a lattice still in hand.
fn cell_lost(world: &World<HertzMindlin>, reference: &Vector3<f64>) -> Option<[f64; 3]> {
    let lengths = world.cell.as_ref().expect("periodic").lengths;
    let lost = lengths
        .iter()
        .zip(reference.iter())
        .any(|(l, l0)| !(l / l0 - 1.0).abs().le(&0.5));
    lost.then(|| [lengths.x, lengths.y, lengths.z])
}

/// What a wall-bounded column says about its interior, the lattice between the centres of its
/// first and last layers.
struct Interior {
    /// Love–Weber stress of that volume, A (L − 1) h̄: the inter-layer contacts in full, the in-layer
    /// ones at (L − 1)/L (the two end layers lie on its faces and count half).
    stress: nalgebra::Matrix3<f64>,
    /// Mean layer spacing h̄ (m).
    spacing: f64,
    /// Its axial strain rate from the walls' speeds (1/s).
    axial_rate: f64,
    /// σzz from the wall forces over the cross-section (Pa).
    wall_stress: f64,
    /// Kinetic energy about the walls' linear velocity field (J).
    fluctuation_energy: f64,
}

fn interior(world: &World<HertzMindlin>, k: usize, layers: usize) -> Interior {
    let cell = world.cell.as_ref().expect("periodic laterally");
    let p = &world.particles;
    let per_layer = k * k;
    let mean_z = |layer: usize| {
        p.position[layer * per_layer..(layer + 1) * per_layer]
            .iter()
            .map(|x| x.z)
            .sum::<f64>()
            / per_layer as f64
    };
    let spacing = (mean_z(layers - 1) - mean_z(0)) / (layers - 1) as f64;
    let area = cell.lengths.x * cell.lengths.y;
    let mut virial = nalgebra::Matrix3::zeros();
    let in_layer = (layers - 1) as f64 / layers as f64;
    for ([i, j], o) in world.touching_pairs() {
        let (i, j) = (i as usize, j as usize);
        let branch = cell.branch(&p.position[i], &p.position[j]);
        let weight = if i / per_layer == j / per_layer {
            in_layer
        } else {
            1.0
        };
        virial += weight * o.force * branch.transpose();
    }
    let stress = virial / (area * (layers - 1) as f64 * spacing);
    let walls = &world.walls;
    // Both walls carry the column's axial force: their mean.
    let wall_force: f64 = world
        .wall_contacts
        .iter()
        .filter(|w| w.active)
        .map(|w| w.force.normal)
        .sum();
    let (bottom, top) = (&walls[0], &walls[1]);
    let gap = top.point.z - bottom.point.z;
    let slope = (top.velocity.z - bottom.velocity.z) / gap;
    let fluctuation_energy = p
        .position
        .iter()
        .zip(&p.velocity)
        .zip(&p.mass)
        .map(|((x, v), m)| {
            let field = bottom.velocity.z + slope * (x.z - bottom.point.z);
            0.5 * m * (v.x * v.x + v.y * v.y + (v.z - field).powi(2))
        })
        .sum();
    Interior {
        stress,
        spacing,
        axial_rate: slope,
        wall_stress: 0.5 * wall_force / area,
        fluctuation_energy,
    }
}

/// What sampling reads of the contacts, in one pass over the pair list.
#[derive(Clone, Copy, Debug, Default)]
struct ContactSummary {
    touching: usize,
    sliding: usize,
    /// Σ 0.4 f_n δ: the Hertz normal springs' energy (J).
    elastic: f64,
    /// The largest angle (rad) between a sliding contact's friction force and the direction
    /// opposite to its slip, the slip taken from the affine field at the cell's rate in this
    /// step (the spring integrates the slip step by step, and a mean over the output interval
    /// would mix in the turns of a contact family opening within it): zero where the friction
    /// lies along the sliding direction, as the deformed-cell mechanism assumes.
    misalignment: f64,
}

fn contact_summary(world: &World<HertzMindlin>, rate: &Vector3<f64>) -> ContactSummary {
    let cell = world.cell.as_ref().expect("periodic");
    let p = &world.particles;
    world.fold_touching(
        ContactSummary::default(),
        |mut acc, [i, j], o| {
            acc.touching += 1;
            acc.elastic += 0.4 * o.normal_force * o.overlap;
            if o.sliding {
                acc.sliding += 1;
                let branch = cell.branch(&p.position[i as usize], &p.position[j as usize]);
                let n = branch.normalize();
                let v = rate.component_mul(&branch);
                let slip = v - n * v.dot(&n);
                let friction = o.force - n * o.force.dot(&n);
                if slip.norm() > 0.0 && friction.norm() > 0.0 {
                    let angle = friction.cross(&slip).norm().atan2(-friction.dot(&slip));
                    acc.misalignment = acc.misalignment.max(angle);
                }
            }
            acc
        },
        |a, b| ContactSummary {
            touching: a.touching + b.touching,
            sliding: a.sliding + b.sliding,
            elastic: a.elastic + b.elastic,
            misalignment: a.misalignment.max(b.misalignment),
        },
    )
}

/// The shear phase's wall-clock time, and its engine phases when asked for (what `bench fcc`
/// reports; the rest of the shear is the stress, the servo and the sampling).
#[derive(Clone, Copy, Debug)]
pub struct Shear {
    pub wall: std::time::Duration,
    pub phases: Option<PhaseTimes>,
    /// The lattice and its first forces (with the first neighbour list).
    pub setup: std::time::Duration,
    /// The isotropic consolidation, up to the shear.
    pub consolidation: std::time::Duration,
    /// Neighbour-list builds over the whole test, and their summed wall-clock time.
    pub list_builds: u64,
    pub list_build: std::time::Duration,
}

/// One test: isotropic consolidation to p0, then shear to the axial strain.
pub fn simulate(spec: &FccSpec, run: &RunSpec, progress: &ProgressBar) -> Result<Run, RunError> {
    simulate_timed(spec, run, progress, false).map(|(r, _)| r)
}

/// `simulate`, and the wall-clock time of its shear phase (what `bench fcc` reports).
pub fn simulate_timed(
    spec: &FccSpec,
    run: &RunSpec,
    progress: &ProgressBar,
    phases: bool,
) -> Result<(Run, Shear), RunError> {
    let RunSpec {
        mu, mode, b, size, ..
    } = *run;
    let stop = |context: String, instability: Option<crate::engine::Instability>| RunError {
        case: spec.common.id.clone(),
        run: format!("μ = {mu}, {}", mode.name()),
        context,
        instability,
    };
    let fail = |reason: String| stop(reason, None);
    let unstable = |context: String, e: crate::engine::Instability| match e {
        // Not a numerical instability: the contacts left the range the Hertz law is run to.
        crate::engine::Instability::Overlap { .. } => {
            let seen = run.spec(spec);
            stop(
                format!(
                    "{}, where the contacts left the range the Hertz law is run to (at p0 = {} Pa they overlap by \
                     {:.4} of the radius before the shear, and the shear loads the axial ones further): a lower \
                     loading.confining_stress, or stiffer contacts (contact.youngs_modulus or shear_modulus), keeps \
                     them within it",
                    context.replacen("unstable", "stopped", 1),
                    crate::spec::short(seen.confining_stress),
                    seen.isotropic_contact().1 / seen.radius(),
                ),
                Some(e),
            )
        }
        _ => stop(context, Some(e)),
    };
    let dt = run.timestep(spec);
    let setup_clock = std::time::Instant::now();
    let mut world = lattice(spec, mu, size, dt);
    let p0 = spec.confining_stress;
    // The stress is read before every step: its kinetic part comes from the step before.
    world.requests.kinetic = true;
    world.prepare();
    let setup = setup_clock.elapsed();
    let consolidation_clock = std::time::Instant::now();
    let (k, layers) = size;
    let n = world.particles.len() as f64;
    let particles = world.particles.len() as u64;
    let mut budget = crate::plan::Budget::new(
        progress,
        (spec.steps() + super::CONSOLIDATION_ESTIMATE).saturating_mul(particles),
    );
    let volume = |w: &World<HertzMindlin>| w.cell.as_ref().map(Cell::volume).unwrap_or(1.0);
    let mut servo = StressServo::default();
    let walls = spec.boundary == Boundary::WallsZ;
    // Between walls the column starts in equilibrium at the isotropic overlaps; the walls stay put
    // and the servo sets the lateral stress.
    let controlled = if walls { 2 } else { 3 };
    let consolidation_target = [Some(p0), Some(p0), if walls { None } else { Some(p0) }];

    // (i) Isotropic: servo on all (lateral) axes until their stresses are within 1e-9 of p0 for
    // SETTLED_STEPS steps.
    let mut settled = 0;
    let mut consolidation_steps = 0u64;
    let start_lengths = world.cell.as_ref().expect("periodic").lengths;
    while settled < SETTLED_STEPS {
        let sigma = world.stress(volume(&world));
        let stiffness = world.sums.stiffness / volume(&world);
        servo.damping = world.sums.damping / volume(&world);
        let worst = (0..controlled)
            .map(|a| (sigma[(a, a)] / p0 - 1.0).abs())
            .fold(0.0, f64::max);
        settled = if worst < 1e-9 { settled + 1 } else { 0 };
        let rates = servo.rates(
            &sigma,
            &stiffness,
            consolidation_target,
            Vector3::zeros(),
            false,
            dt,
        );
        world.cell.as_mut().expect("periodic").strain_rate = rates;
        // The shear's first sample reads the contacts of the last consolidation step only.
        world.requests.diagnostics = settled >= SETTLED_STEPS;
        world.step();
        consolidation_steps += 1;
        if consolidation_steps.is_multiple_of(HEALTH_EVERY) {
            world.check_health().map_err(|e| {
                unstable(
                    format!("unstable during consolidation (step {consolidation_steps})"),
                    e,
                )
            })?;
        }
        if let Some(lengths) = cell_lost(&world, &start_lengths) {
            return Err(fail(format!(
                "the servo lost control of the cell during consolidation (step {consolidation_steps}, lengths {lengths:?} m)"
            )));
        }
        if consolidation_steps > 20_000 {
            return Err(fail(format!(
                "isotropic consolidation did not settle (worst |σ/p0 − 1| = {worst:.2e})"
            )));
        }
    }
    budget.add(
        consolidation_steps
            .min(super::CONSOLIDATION_ESTIMATE)
            .saturating_mul(particles),
    );
    let initial_lengths = world.cell.as_ref().expect("periodic").lengths;
    let lz0 = initial_lengths.z;

    // (ii) Shear.
    let strain_rate = run.strain_rate(spec);
    let steps = (spec.axial_strain / (strain_rate * dt)).ceil() as u64;
    let every = (steps / spec.output_points as u64).max(1);
    let mut series = Series::new(columns(spec.boundary));
    let mut servo = StressServo::default();
    let mut max_servo_error = 0.0f64;
    let mut interval_servo_error = 0.0f64;
    let mut max_dt_ratio = 0.0f64;
    let limit = spec.lattice_limit();
    let ramp_steps = run.ramp_steps(spec);
    // Where the lattice first left its homogeneous motion, and why the run ended before its end.
    let mut departed: Option<f64> = None;
    let mut ended: Option<String> = None;
    if phases {
        world.timing = Some(PhaseTimes::default());
    }
    world.sums.peak_pair_overlap_ratio = 0.0;
    // An extra sample where the count of sliding contacts changes (read every `SLIDING_EVERY`
    // steps), at most one between regular samples: the servo turns the lateral path there within
    // a few steps, a corner the regular samples cut (see `affine::strain_path`).
    let (mut sliding_seen, mut extra_at, mut extra_taken): (Option<u64>, Option<u64>, bool) =
        (None, None, false);
    let consolidation = consolidation_clock.elapsed();
    let shear_clock = std::time::Instant::now();
    for step in 0..=steps {
        let v = volume(&world);
        let sigma = world.stress(v);
        let stiffness = world.sums.stiffness / v;
        servo.damping = world.sums.damping / v;
        let (mut sxx, mut syy, mut szz) = (sigma[(0, 0)], sigma[(1, 1)], sigma[(2, 2)]);
        if !(sxx.is_finite() && szz.is_finite()) || sxx <= 0.0 {
            return Err(fail(format!(
                "the cell lost its lateral stress at step {step} (σxx = {sxx:.3e} Pa)"
            )));
        }
        let servo_error = sxx / p0 - 1.0;
        if step > 0 {
            max_servo_error = max_servo_error.max(servo_error.abs());
            interval_servo_error = interval_servo_error.max(servo_error.abs());
        }
        let regular = step % every == 0 || step == steps;
        if regular {
            extra_taken = false;
        }
        if regular || extra_at == Some(step) {
            if !regular {
                (extra_at, extra_taken) = (None, true);
            }
            let cell = world.cell.as_ref().expect("periodic");
            let strain = 1.0 - cell.lengths.z / lz0;
            let mut rate = cell.strain_rate;
            let (ax, ay, mut h) = (
                cell.lengths.x / k as f64,
                cell.lengths.y / k as f64,
                cell.lengths.z / layers as f64,
            );
            let mut kinetic = world.kinetic_energy();
            let mut wall_szz = f64::NAN;
            if walls {
                let inner = interior(&world, k, layers);
                (sxx, syy, szz) = (inner.stress[(0, 0)], inner.stress[(1, 1)], inner.stress[(2, 2)]);
                h = inner.spacing;
                rate.z = inner.axial_rate;
                kinetic = inner.fluctuation_energy;
                wall_szz = inner.wall_stress;
            }
            let contacts = contact_summary(&world, &rate);
            let moving = kinetic > kinetic_limit(spec) * contacts.elastic;
            if departed.is_none() && moving {
                departed = Some(strain);
            }
            // Above the critical step a mode that flips sign every step grows until contacts
            // open, and may then saturate with nothing non-finite: the lattice's motion off its
            // homogeneous solution, with the step over the limit at the stiffest contact, is that.
            let over = dt / limit.at(world.sums.peak_pair_overlap_ratio * 0.5 * spec.diameter);
            if over > 1.0 && moving {
                return Err(fail(format!(
                    "unstable at axial strain {strain:.3e}: the time step is {over:.3} of the lattice's critical step at its stiffest contact and the lattice has left its homogeneous motion (kinetic energy {:.2e} of the elastic, above {:.0e})",
                    kinetic / contacts.elastic,
                    kinetic_limit(spec)
                )));
            }
            let theta = thornton::interlayer_angle(ax, ay, h);
            let (corrected, inter_layer_yy) =
                thornton::sliding_ratios(mu, [ax, ay, h], [rate.x, rate.y, rate.z]);
            // The in-layer y contacts add their own force to σyy (plane strain keeps them loaded).
            let y_overlap = spec.diameter - ay;
            let y_force = if y_overlap > 0.0 {
                crate::engine::ContactLaw::coefficients(
                    &world.law,
                    y_overlap,
                    spec.diameter / 4.0,
                    spec.mass() / 2.0,
                )
                .normal_force
            } else {
                0.0
            };
            let corrected_intermediate = inter_layer_yy + y_force / (ax * h * sxx);
            let (touching, sliding) = (contacts.touching, contacts.sliding);
            let mut row = leading_columns(
                strain,
                [sxx, syy, szz],
                [servo_error, std::mem::take(&mut interval_servo_error)],
                (touching, sliding),
                n,
            );
            row.extend([
                theta.to_degrees(),
                corrected,
                corrected_intermediate,
                kinetic,
                contacts.elastic,
                contacts.misalignment.to_degrees(),
            ]);
            series.rows.push(row);
            let row = series.rows.last_mut().expect("just pushed");
            row.extend([cell.lengths.x, cell.lengths.y, h, rate.x, rate.y, rate.z]);
            if walls {
                row.push(wall_szz);
            }
            world
                .check_health()
                .map_err(|e| unstable(format!("unstable at axial strain {strain:.3e}"), e))?;
            if regular {
                budget.add(every.saturating_mul(particles));
            }
        }
        if step == steps {
            break;
        }
        // The axial rate ramps up over the first steps so the servo can follow it from rest.
        let axial = -strain_rate * ((step + 1) as f64 / ramp_steps as f64).min(1.0);
        let lateral = match mode {
            Mode::Axisymmetric => Some(p0),
            Mode::PlaneStrain => None,
            Mode::TrueTriaxial => Some(p0 + b.unwrap_or(0.0) * (szz - p0)),
        };
        let tie = mode == Mode::Axisymmetric;
        let rates = servo.rates(
            &sigma,
            &stiffness,
            [Some(p0), lateral, None],
            Vector3::new(0.0, 0.0, axial),
            tie,
            dt,
        );
        world.cell.as_mut().expect("periodic").strain_rate = rates;
        if walls {
            // The walls close at the axial rate, symmetrically; they move with the drift.
            let gap = world.walls[1].point.z - world.walls[0].point.z;
            let speed = -0.5 * axial * gap;
            world.walls[0].velocity.z = speed;
            world.walls[1].velocity.z = -speed;
            for wall in world.walls.iter_mut() {
                wall.point += wall.velocity * dt;
            }
            let gap = world.walls[1].point.z - world.walls[0].point.z;
            world.cell.as_mut().expect("periodic").lengths.z = gap;
        }
        // The servo's stiffness changes slowly: refresh it every few steps (and at every sample).
        let sample_next = (step + 1) % every == 0 || step + 1 == steps || extra_at == Some(step + 1);
        world.requests.stiffness = step % STIFFNESS_EVERY == 0 || sample_next;
        world.requests.sliding = step % SLIDING_EVERY == 0 && !walls;
        world.requests.diagnostics = sample_next || step % every == 0;
        world.step();
        if world.requests.sliding {
            let now = world.sums.sliding;
            let changed = sliding_seen.is_some_and(|before| before != now);
            // Two steps on: the next step's forces then carry the sample's diagnostics.
            // A regular sample at the next step records the change itself.
            let regular_next = (step + 1) % every == 0 || step + 1 == steps;
            if changed
                && !regular_next
                && !extra_taken
                && extra_at.is_none()
                && step + 2 < steps
                && (step + 2) % every != 0
            {
                extra_at = Some(step + 2);
            }
            sliding_seen = Some(now);
        }
        if step.is_multiple_of(HEALTH_EVERY) {
            world
                .check_health()
                .map_err(|e| unstable(format!("unstable at step {step} of the shear"), e))?;
        }
        if let Some(lengths) = cell_lost(&world, &initial_lengths) {
            // A lattice that has left its homogeneous motion (a frictionless one past its peak,
            // whose cell is a mechanism in the lateral axes' antisymmetric mode) has nothing more
            // to judge: the run ends there and what was judged stands.
            if let Some(at) = departed {
                ended = Some(format!(
                    "the servo lost the cell at step {step} of {steps}, after the lattice left its homogeneous motion at axial strain {at:.3e}"
                ));
                break;
            }
            return Err(fail(format!(
                "the servo lost control of the cell at step {step} (lengths {lengths:?} m)"
            )));
        }
        // Largest contact stiffness seen against the lattice's limit.
        if step % every == 0 {
            // Equal spheres: the largest overlap is the running ratio times the radius.
            let overlap = world.sums.peak_pair_overlap_ratio * 0.5 * spec.diameter;
            max_dt_ratio = max_dt_ratio.max(dt / limit.at(overlap));
        }
    }
    let shear = Shear {
        wall: shear_clock.elapsed(),
        phases: world.timing,
        setup,
        consolidation,
        list_builds: world.neighbors.builds,
        list_build: std::time::Duration::from_secs_f64(world.neighbors.build_seconds),
    };
    let (label, params) = identity(spec, run);
    let mut summary = Params::new();
    summary.insert("particles".into(), json!(world.particles.len()));
    summary.insert("consolidation_steps".into(), json!(consolidation_steps));
    summary.insert("shear_steps".into(), json!(steps));
    summary.insert("max_servo_error".into(), json!(max_servo_error));
    summary.insert("max_timestep_over_critical".into(), json!(max_dt_ratio));
    summary.insert("neighbor_builds".into(), json!(world.neighbors.builds));
    summary.insert("kinetic_limit".into(), json!(kinetic_limit(spec)));
    summary.insert("ramp_steps".into(), json!(ramp_steps));
    if let Some(reason) = ended {
        summary.insert("ended_early".into(), json!(reason));
    }
    if let Some(mismatch) = super::judge::wall_stress_mismatch(spec, run, &series) {
        summary.insert("max_wall_stress_mismatch".into(), json!(mismatch));
    }
    Ok((
        Run {
            label,
            params,
            series,
            summary,
        },
        shear,
    ))
}

pub fn run(spec: &FccSpec, progress: &ProgressBar) -> Result<Outcome, RunError> {
    let runs: Vec<Run> = spec
        .runs()
        .par_iter()
        .map(|run| {
            let simulated = if spec.boundary == Boundary::Bounded {
                super::bounded::simulate(&run.spec(spec), run, progress)
            } else {
                simulate(&run.spec(spec), run, progress)
            };
            match simulated {
                // A study run that stops is that run's result (above the critical step it is meant
                // to): recorded and judged, while the case's other runs stand.
                Err(e) if run.timestep_fraction.is_some() || run.confining_stress.is_some() => {
                    Ok(stopped_run(spec, run, &e))
                }
                other => other,
            }
        })
        .collect::<Result<_, _>>()?;
    Ok(Outcome {
        parameters: parameters(spec),
        runs,
        scalars: Vec::new(),
    })
}

/// A run's label (its CSV file's name) and parameters: what tells it from the other runs.
pub(super) fn identity(spec: &FccSpec, run: &RunSpec) -> (String, Params) {
    let RunSpec {
        mu, mode, b, size, ..
    } = *run;
    let particles = spec.spheres(size);
    let mut params = Params::new();
    params.insert("mu".into(), json!(mu));
    params.insert("mode".into(), json!(mode.name()));
    if let Some(b) = b {
        params.insert("b".into(), json!(b));
    }
    if spec.sizes().len() > 1 {
        params.insert("particles".into(), json!(particles));
    }
    if let Some(f) = run.timestep_fraction {
        params.insert("dt_over_crit".into(), json!(f));
    }
    if let Some(p) = run.confining_stress {
        params.insert("p0".into(), json!(p));
    }
    let mut label = match b {
        Some(b) => format!("{}_mu{}_b{}", mode.name(), mu, b),
        None => format!("{}_mu{}", mode.name(), mu),
    }
    .replace('.', "p");
    if spec.sizes().len() > 1 {
        label.push_str(&format!("_n{particles}"));
    }
    if let Some(f) = run.timestep_fraction {
        label.push_str(&format!("_dt{f}").replace('.', "p"));
    }
    if let Some(p) = run.confining_stress {
        label.push_str(&format!("_p{p:e}").replace('.', "p"));
    }
    (label, params)
}

/// A study run that stopped (unstable, or its consolidation or servo failed): no series, the
/// reason in its summary. It is that run's failure, judged as such; the case's other runs stand.
fn stopped_run(spec: &FccSpec, run: &RunSpec, error: &RunError) -> Run {
    let (label, params) = identity(spec, run);
    let mut summary = Params::new();
    summary.insert("unstable".into(), json!(true));
    summary.insert("reason".into(), json!(error.reason()));
    summary.insert("timestep_s".into(), json!(run.timestep(spec)));
    Run {
        label,
        params,
        series: Series::new(columns(spec.boundary)),
        summary,
    }
}

/// The columns every FCC series starts with: axial strain, σzz/σxx, σyy/σxx, b, the stresses, the
/// servo's error at the sample and its largest since the last, the coordination number and the
/// sliding fraction.
pub(super) fn leading_columns(
    strain: f64,
    [sxx, syy, szz]: [f64; 3],
    [servo, interval]: [f64; 2],
    (touching, sliding): (usize, usize),
    particles: f64,
) -> Vec<f64> {
    vec![
        strain,
        szz / sxx,
        syy / sxx,
        if szz != sxx {
            (syy - sxx) / (szz - sxx)
        } else {
            0.0
        },
        sxx,
        syy,
        szz,
        servo,
        interval,
        2.0 * touching as f64 / particles,
        if touching > 0 {
            sliding as f64 / touching as f64
        } else {
            0.0
        },
    ]
}
