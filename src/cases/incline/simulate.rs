//! The incline on our engine: the contact law chosen once per run, the release, the samples,
//! the regimes and the transition search.

use super::*;

/// Something to do with the case's contact law, whatever its type (one dispatch per run, none in
/// the force loop).
pub trait WithLaw {
    type Output;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> Self::Output;
}

/// Overlap at which the elastic normal force equals a given force.
pub trait InverseNormal {
    fn overlap_for(&self, force: f64, eff_radius: f64) -> f64;
}

impl InverseNormal for HertzMindlin {
    fn overlap_for(&self, force: f64, eff_radius: f64) -> f64 {
        hertz::static_overlap(force, self.e_star, eff_radius)
    }
}

impl InverseNormal for LinearSpring {
    fn overlap_for(&self, force: f64, _eff_radius: f64) -> f64 {
        force / self.normal_stiffness
    }
}

/// Builds the contact law of the case at friction angle `friction_deg` and hands it to `job`.
/// The wall is of the particle's material (as with one atom type in LIGGGHTS):
/// E* = E / (2(1-ν²)), G* = E / (4(2-ν)(1+ν)).
pub fn with_law<J: WithLaw>(spec: &InclineSpec, friction_deg: f64, job: J) -> J::Output {
    let mu = friction_deg.to_radians().tan();
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus: e,
            poisson_ratio: nu,
            restitution,
        } => job.call(spec, crate::cases::common::hertz_mindlin(e, nu, restitution, mu)),
        ContactSpec::Linear {
            normal_stiffness,
            shear_stiffness,
            damping_ratio,
        } => job.call(
            spec,
            LinearSpring {
                normal_stiffness,
                shear_stiffness,
                damping_ratio,
                friction: mu,
            },
        ),
    }
}

/// The best wall-clock time (s) of `repeats` runs of `steps` steps of the release at
/// `friction_deg` (what `bench incline` reports).
pub fn time_steps(spec: &InclineSpec, friction_deg: f64, steps: u64, repeats: usize) -> f64 {
    struct Timed(u64, usize);
    impl WithLaw for Timed {
        type Output = f64;
        fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> f64 {
            let mut best = f64::INFINITY;
            for _ in 0..self.1 {
                let mut world = build_world(spec, law);
                world.prepare();
                let start = std::time::Instant::now();
                world.steps(self.0);
                best = best.min(start.elapsed().as_secs_f64());
                std::hint::black_box(world.particles.position[0]);
            }
            best
        }
    }
    with_law(spec, friction_deg, Timed(steps, repeats))
}

pub(super) struct StepLimitProbe;

impl WithLaw for StepLimitProbe {
    type Output = StepLimit;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> StepLimit {
        let (mass, inertia) = spec.mass_inertia();
        // Twice the static overlap bounds the peak of a release from touching (1.84 δ0 for Hertz).
        let overlap = 2.0 * law.overlap_for(spec.resting_normal_force(), spec.radius());
        // The incline has no local damping: the world predicts when the law is viscous.
        wall_contact_limit(&law, overlap, spec.radius(), mass, inertia)
    }
}

pub(super) struct TangentialProbe;

impl WithLaw for TangentialProbe {
    type Output = TangentialContact;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> TangentialContact {
        let (_, c) = RestingContact.call(spec, law);
        TangentialContact {
            stiffness: c.tangential_stiffness,
            damping: c.tangential_damping,
        }
    }
}

/// The contact at the static overlap: that overlap and the law's coefficients there.
pub(super) struct RestingContact;

impl WithLaw for RestingContact {
    type Output = (f64, crate::engine::contact::ContactCoefficients);
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> Self::Output {
        let (mass, _) = spec.mass_inertia();
        let overlap = law.overlap_for(spec.resting_normal_force(), spec.radius());
        (overlap, law.coefficients(overlap, spec.radius(), mass))
    }
}

pub(super) struct InitialOverlap;

impl WithLaw for InitialOverlap {
    type Output = f64;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> f64 {
        match spec.initial_state {
            InitialState::StaticOverlap => law.overlap_for(spec.resting_normal_force(), spec.radius()),
            InitialState::Touching => 0.0,
        }
    }
}

/// Period of the normal contact's small oscillation about the static overlap, 2π √(M / S_n) with
/// S_n = dF_n/dδ there (s).
pub(super) struct NormalPeriod;

impl WithLaw for NormalPeriod {
    type Output = f64;
    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> f64 {
        let (_, c) = RestingContact.call(spec, law);
        std::f64::consts::TAU * (spec.mass_inertia().0 / c.normal_stiffness).sqrt()
    }
}

/// Columns of an incline series, in order; forces and torques per metre of thickness for the disk.
pub fn columns(shape: Shape) -> Vec<Column> {
    [
        ("time", "s"),
        ("torque", "N m"),
        ("angular_velocity", "rad/s"),
        ("rotation", "rad"),
        ("velocity", "m/s"),
        ("displacement", "m"),
        ("normal_force", "N"),
        ("friction_force", "N"),
        ("slip_velocity", "m/s"),
    ]
    .iter()
    .map(|(n, u)| {
        let extensive = u.starts_with('N');
        Column::new(
            n,
            &if extensive {
                per_thickness(shape, u)
            } else {
                u.to_string()
            },
        )
    })
    .collect()
}

/// A unit of an extensive quantity (mass, force, torque, stiffness): per metre of thickness for
/// the 2D disk, as written for the sphere.
pub fn per_thickness(shape: Shape, unit: &str) -> String {
    match (shape, unit) {
        (Shape::Sphere, _) => unit.to_string(),
        (Shape::Disk, "N/m") | (Shape::Disk, "N s/m") => format!("{unit} per m"),
        (Shape::Disk, _) => format!("{unit}/m"),
    }
}

/// The state at the end of a run, and its samples when asked for.
#[derive(Clone, Debug)]
pub struct Simulated {
    pub friction_deg: f64,
    pub series: Series,
    pub end: Vec<f64>,
    /// (normal force, friction force) at the sample instants of the regime window, also when
    /// the series is not kept: the regime is read from them.
    pub window: Vec<(f64, f64)>,
}

/// The regimes are read over the last fifth of a run.
pub const REGIME_WINDOW: f64 = 0.2;

/// Relative margin under the Coulomb cap μN at which a contact counts as sticking: the capped
/// force sits at μN to round-off.
const CAP_MARGIN: f64 = 1e-9;

/// Whether the contact sticks: it carries a normal force and its friction stays under the cap.
pub fn sticks(mu: f64, normal: f64, friction: f64) -> bool {
    normal > 0.0 && friction.abs() < mu * normal * (1.0 - CAP_MARGIN)
}

/// The regime from the contact over the window: sliding when the Coulomb cap holds at every
/// sample (or the body is off the plane), rolling when the contact sticks at some; and the
/// fraction of the samples at which it sticks. This is what the rigid-body regimes mean, and it
/// survives an undamped contact's oscillation, where the kinematic slip never settles.
pub fn contact_regime(friction_deg: f64, window: &[(f64, f64)]) -> Option<(Regime, f64)> {
    if window.is_empty() {
        return None;
    }
    let mu = friction_deg.to_radians().tan();
    let sticking = window.iter().filter(|(n, f)| sticks(mu, *n, *f)).count();
    let fraction = sticking as f64 / window.len() as f64;
    Some((
        if sticking == 0 {
            Regime::Sliding
        } else {
            Regime::Rolling
        },
        fraction,
    ))
}

/// (normal force, friction force) of a series' samples in the regime window, where it has both.
pub fn window_of(spec: &InclineSpec, series: &Series) -> Option<Vec<(f64, f64)>> {
    let (t, n, f) = (
        series.column("time")?,
        series.column("normal_force")?,
        series.column("friction_force")?,
    );
    let start = (1.0 - REGIME_WINDOW) * spec.duration;
    Some(
        (0..t.len())
            .filter(|&i| t[i] >= start)
            .map(|i| (n[i], f[i]))
            .collect(),
    )
}

/// One release at one friction angle.
pub struct Release<'a> {
    pub friction_deg: f64,
    pub sampled: bool,
    pub progress: &'a ProgressBar,
}

impl WithLaw for Release<'_> {
    type Output = Result<Simulated, RunError>;

    fn call<L: ContactLaw + InverseNormal + Copy>(self, spec: &InclineSpec, law: L) -> Self::Output {
        let mut world = build_world(spec, law);
        world.prepare();
        let mut series = Series::new(columns(spec.shape));
        let sample = |world: &World<L>| sample_row(spec, world);
        if self.sampled {
            series.rows.push(sample(&world));
        }
        let total = spec.steps();
        let chunk = spec.steps_per_sample();
        let window_start = (1.0 - REGIME_WINDOW) * spec.duration;
        let (normal_col, friction_col) = (
            columns(spec.shape)
                .iter()
                .position(|c| c.name == "normal_force")
                .expect("a column"),
            columns(spec.shape)
                .iter()
                .position(|c| c.name == "friction_force")
                .expect("a column"),
        );
        let mut window = Vec::new();
        let mut budget = crate::plan::Budget::new(self.progress, total);
        let mut done = 0;
        while done < total {
            let n = chunk.min(total - done);
            world.steps(n);
            done += n;
            world.check_health().map_err(|reason| RunError {
                case: spec.common.id.clone(),
                run: format!("friction {}°", self.friction_deg),
                context: format!("unstable at t = {:.6e} s", world.time),
                instability: Some(reason),
            })?;
            if self.sampled || world.time >= window_start {
                let row = sample(&world);
                if world.time >= window_start {
                    window.push((row[normal_col], row[friction_col]));
                }
                if self.sampled {
                    series.rows.push(row);
                }
            }
            budget.add(n);
        }
        Ok(Simulated {
            friction_deg: self.friction_deg,
            end: sample(&world),
            series,
            window,
        })
    }
}

/// The scene: one body on the plane y = 0 under tilted gravity.
pub fn build_world<L: ContactLaw + InverseNormal + Copy>(spec: &InclineSpec, law: L) -> World<L> {
    let dimension = match spec.shape {
        Shape::Sphere => Dimension::Three,
        Shape::Disk => Dimension::Two,
    };
    let overlap = InitialOverlap.call(spec, law);
    let mut world = World::new(dimension, law, spec.timestep);
    let beta = spec.angle();
    world.params.gravity = Vector3::new(beta.sin(), -beta.cos(), 0.0) * spec.gravity;
    world.walls.push(Wall {
        point: Vector3::zeros(),
        normal: Vector3::y(),
        velocity: Vector3::zeros(),
    });
    let (mass, inertia) = spec.mass_inertia();
    let r = spec.radius();
    world
        .particles
        .push(Vector3::new(0.0, r - overlap, 0.0), r, mass, inertia);
    world
}

/// Axis of downhill rolling: n × downhill = y × x = -z.
const ROLLING_AXIS: Vector3<f64> = Vector3::new(0.0, 0.0, -1.0);

fn sample_row<L: ContactLaw>(spec: &InclineSpec, world: &World<L>) -> Vec<f64> {
    let p = &world.particles;
    let contact = &world.wall_contacts[0];
    let r = spec.radius();
    let lever = Vector3::new(0.0, -r, 0.0);
    let torque = if contact.active {
        lever.cross(&contact.force.tangential).dot(&ROLLING_AXIS)
    } else {
        0.0
    };
    let slip = (p.velocity[0] + p.angular_velocity[0].cross(&lever)).x;
    vec![
        world.time,
        torque,
        p.angular_velocity[0].dot(&ROLLING_AXIS),
        p.rotation[0].dot(&ROLLING_AXIS),
        p.velocity[0].x,
        p.position[0].x,
        if contact.active { contact.force.normal } else { 0.0 },
        // Friction acts up the slope: -x.
        if contact.active {
            -contact.force.tangential.x
        } else {
            0.0
        },
        slip,
    ]
}

/// Regime from a simulated end state: rolling when the slip ratio is under the threshold.
pub fn classify(end_velocity: f64, end_slip: f64, threshold: f64) -> (Regime, f64) {
    let ratio = if end_velocity != 0.0 {
        end_slip / end_velocity
    } else {
        0.0
    };
    let regime = if ratio.abs() <= threshold {
        Regime::Rolling
    } else {
        Regime::Sliding
    };
    (regime, ratio)
}

/// A run's regime from its contact over the window, its sticking fraction, and its kinematic
/// slip ratio at the end (reported beside it).
fn end_regime(spec: &InclineSpec, sim: &Simulated) -> (Regime, f64, f64) {
    let idx = |name: &str| columns(spec.shape).iter().position(|c| c.name == name).unwrap();
    let (kinematic, ratio) = classify(
        sim.end[idx("velocity")],
        sim.end[idx("slip_velocity")],
        spec.tolerances.regime_threshold,
    );
    let (regime, sticking) = contact_regime(sim.friction_deg, &sim.window).unwrap_or((kinematic, f64::NAN));
    (regime, sticking, ratio)
}

/// Bracket width at which the bisection stops, ±0.01°, unless the tolerance asks for less
/// (`InclineSpec::transition_resolution`).
pub const TRANSITION_RESOLUTION_DEG: f64 = 0.02;

/// Finds the sliding–rolling transition from simulations alone: starts from the sweep's largest
/// sliding and smallest rolling angle (or from 0° and β), then splits the bracket in three with two
/// runs in parallel per round until it is under `transition_resolution` wide (0.02°). Found only when runs of both regimes
/// bound it: a bracket that still ends at 0° or β is "no transition within" it, never a value.
fn find_transition(
    spec: &InclineSpec,
    sweep: &[Simulated],
    progress: &ProgressBar,
) -> Result<Scalar, RunError> {
    let mut lo = 0.0f64;
    let mut hi = spec.angle_deg;
    let (mut slid, mut rolled) = (false, false);
    for sim in sweep {
        match end_regime(spec, sim).0 {
            Regime::Sliding => {
                lo = lo.max(sim.friction_deg);
                slid = true;
            }
            Regime::Rolling => {
                hi = hi.min(sim.friction_deg);
                rolled = true;
            }
        }
    }
    let mut evaluations = Vec::new();
    let consistent = lo < hi;
    while consistent && hi - lo > spec.transition_resolution() {
        let third = (hi - lo) / 3.0;
        let probes = [lo + third, hi - third];
        let found: Vec<Simulated> = probes
            .par_iter()
            .map(|&phi| {
                with_law(
                    spec,
                    phi,
                    Release {
                        friction_deg: phi,
                        sampled: false,
                        progress,
                    },
                )
            })
            .collect::<Result<_, _>>()?;
        let regimes: Vec<(Regime, f64, f64)> = found.iter().map(|s| end_regime(spec, s)).collect();
        for (phi, (regime, sticking, ratio)) in probes.iter().zip(&regimes) {
            evaluations.push(json!({"friction_deg": phi, "regime": regime.name(),
                "sticking_fraction": sticking, "slip_ratio": ratio}));
            slid |= *regime == Regime::Sliding;
            rolled |= *regime == Regime::Rolling;
        }
        match (regimes[0].0, regimes[1].0) {
            (Regime::Rolling, _) => hi = probes[0],
            (Regime::Sliding, Regime::Rolling) => {
                lo = probes[0];
                hi = probes[1];
            }
            (Regime::Sliding, Regime::Sliding) => lo = probes[1],
        }
    }
    let found = consistent && slid && rolled;
    let mut detail = json!({
        "bracket_deg": [lo, hi],
        "consistent": consistent,
        "found": found,
        "evaluations": evaluations,
    });
    if !found {
        detail["finding"] = json!(no_transition(spec, slid, rolled));
    }
    Ok(Scalar {
        quantity: "transition_friction_deg".into(),
        unit: "deg".into(),
        params: Params::new(),
        value: if found { 0.5 * (lo + hi) } else { f64::NAN },
        uncertainty: found.then_some(0.5 * (hi - lo)),
        detail,
    })
}

/// What a search without both regimes says instead of a value.
pub fn no_transition(spec: &InclineSpec, slid: bool, rolled: bool) -> String {
    let seen = match (slid, rolled) {
        (true, false) => "every run slid",
        (false, true) => "every run rolled",
        _ => "the regimes did not order by friction angle",
    };
    format!("no transition within [0°, {}°]: {seen}", spec.angle_deg)
}

pub(super) fn friction_params(friction_deg: f64) -> Params {
    let mut p = Params::new();
    p.insert("friction_deg".into(), json!(friction_deg));
    p
}

/// Label of a run's CSV file.
pub fn run_label(friction_deg: f64) -> String {
    format!("friction_{}deg", format!("{friction_deg}").replace('.', "p"))
}

/// Runs the sweep (in parallel) and the transition search.
pub fn run(spec: &InclineSpec, progress: &ProgressBar) -> Result<Outcome, RunError> {
    let sweep: Vec<Simulated> = spec
        .friction_deg
        .par_iter()
        .map(|&phi| {
            with_law(
                spec,
                phi,
                Release {
                    friction_deg: phi,
                    sampled: true,
                    progress,
                },
            )
        })
        .collect::<Result<_, _>>()?;
    let transition = find_transition(spec, &sweep, progress)?;
    let runs = sweep
        .into_iter()
        .map(|sim| {
            let (regime, sticking, ratio) = end_regime(spec, &sim);
            let mut summary = Params::new();
            summary.insert("regime".into(), json!(regime.name()));
            summary.insert("sticking_fraction".into(), json!(sticking));
            summary.insert(
                "regime_analytic".into(),
                json!(spec.analytic(sim.friction_deg).regime().name()),
            );
            summary.insert("slip_ratio_at_end".into(), json!(ratio));
            Run {
                label: run_label(sim.friction_deg),
                params: friction_params(sim.friction_deg),
                series: sim.series,
                summary,
            }
        })
        .collect();
    Ok(Outcome {
        parameters: parameters(spec),
        runs,
        scalars: vec![transition],
    })
}
