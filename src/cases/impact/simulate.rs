//! The impacts on our engine: one sphere and a wall (or two spheres), the law of the run, and a
//! sample at every output step.

use nalgebra::Vector3;
use rayon::prelude::*;
use serde_json::json;

use super::*;
use crate::analytic::impact::{SlipToRoll, StartUp};
use crate::engine::{ContactLaw, Dimension, HertzMindlin, LinearSpring, Wall, World};
use crate::outcome::Run;

/// Steps of approach before first touch.
const APPROACH_STEPS: f64 = 10.0;
/// Samples kept after the contact ends, in contact durations.
const TAIL: f64 = 0.02;
/// A rolling run's steps per normal period at rest, as a fraction of `contact_steps` (the sphere
/// rests on the wall: its normal contact is static and needs far fewer steps than an impact).
pub const ROLLING_STEP_FRACTION: f64 = 0.1;
/// Samples of a bouncing run.
const BOUNCE_SAMPLES: f64 = 4000.0;
/// Samples of a rolling run.
const ROLLING_SAMPLES: f64 = 600.0;

/// How one run is set up: its step, its time scale and where it starts.
#[derive(Clone, Debug)]
pub struct Setup {
    pub dt: f64,
    /// T: the elastic contact duration at the run's normal speed, or the normal period at rest.
    pub reference_time: f64,
    /// The largest overlap expected (m).
    pub reference_overlap: f64,
    pub output_every: u64,
    /// The run stops by this time at the latest.
    pub end_time: f64,
    /// The field a too-fast impact is refused under.
    pub speed_field: &'static str,
    /// Rows kept beside the planned samples: a bounce keeps every step of its contacts.
    pub contact_rows: f64,
}

impl Setup {
    pub fn planned_steps(&self) -> f64 {
        self.end_time / self.dt
    }

    /// The rows of the run's series: its samples, the first and last, and its contacts' steps.
    pub fn planned_rows(&self) -> f64 {
        self.planned_steps() / self.output_every as f64 + 2.0 + self.contact_rows
    }
}

impl ImpactSpec {
    /// The law of a run: Hertz–Mindlin against the wall (or the other sphere), or the linear one.
    pub fn law(&self, run: &RunKind) -> Law {
        if let (RunKind::Bounce { nominal }, Some(b)) = (run, &self.bounce) {
            return Law::Linear(LinearSpring {
                normal_stiffness: b.linear_stiffness,
                shear_stiffness: 2.0 / 7.0 * b.linear_stiffness,
                damping_ratio: LinearImpact::damping_for(*nominal),
                friction: self.friction,
            });
        }
        let beta = |nominal: f64| hertz::restitution_beta(nominal);
        let (we, wg) = self.wall_moduli();
        match *run {
            RunKind::Normal { partner, .. } => {
                let (e, g) = match partner {
                    Partner::Wall => (we, wg),
                    Partner::Sphere => self.pair_moduli(),
                };
                Law::Hertz(HertzMindlin::new(e, g, 0.0, self.friction))
            }
            RunKind::Restitution {
                law: DampingLaw::HertzMindlin,
                nominal,
                ..
            } => Law::Hertz(HertzMindlin::new(we, wg, beta(nominal), 0.0)),
            RunKind::Restitution {
                law: DampingLaw::Linear,
                nominal,
                ..
            } => {
                let l = self.linear_impact(nominal);
                Law::Linear(LinearSpring {
                    normal_stiffness: l.stiffness,
                    shear_stiffness: 2.0 / 7.0 * l.stiffness,
                    damping_ratio: l.damping_ratio,
                    friction: 0.0,
                })
            }
            RunKind::Bounce { .. } => unreachable!("a bounce run has its family"),
            RunKind::Oblique { nominal, .. }
            | RunKind::Spinning { nominal, .. }
            | RunKind::Rolling { nominal, .. } => {
                Law::Hertz(HertzMindlin::new(we, wg, beta(nominal), self.friction))
            }
        }
    }

    /// The normal approach speed of a run (m/s).
    pub fn normal_speed(run: &RunKind) -> f64 {
        match *run {
            RunKind::Normal { speed, .. }
            | RunKind::Restitution { speed, .. }
            | RunKind::Spinning { speed, .. } => speed,
            RunKind::Oblique {
                incidence_deg, speed, ..
            } => speed * incidence_deg.to_radians().cos(),
            RunKind::Rolling { .. } | RunKind::Bounce { .. } => 0.0,
        }
    }

    /// The most a run's sphere moves at its surface, |v| + |ω| r (m/s), as the health check
    /// measures a step against the radius: a bounce lands at √(2 g h); a rolling sphere ends at
    /// 5/7 of its speed with ω r as large (10/7 in all); an oblique impact keeps |v| ≤ v0 and
    /// turns at most 5/7 of its tangential speed into ω r; a spinning one's friction takes more
    /// from ω r than it gives v; each sphere of a pair moves at half the approach speed.
    pub fn top_speed(&self, run: &RunKind) -> f64 {
        match *run {
            RunKind::Bounce { .. } => self
                .bounce
                .as_ref()
                .map_or(0.0, |b| (2.0 * b.gravity * b.height).sqrt()),
            RunKind::Rolling { speed, .. } => speed * 10.0 / 7.0,
            RunKind::Oblique {
                incidence_deg, speed, ..
            } => speed * (1.0 + 5.0 / 7.0 * incidence_deg.to_radians().sin()),
            RunKind::Spinning { spin, speed, .. } => speed + spin.abs() * self.radius(),
            RunKind::Normal {
                partner: Partner::Sphere,
                speed,
            } => 0.5 * speed,
            _ => Self::normal_speed(run),
        }
    }

    /// The static overlap of the rolling sphere, M g = (4/3) E* √r δ^{3/2}.
    pub fn resting_overlap(&self, gravity: f64) -> f64 {
        hertz::static_overlap(self.mass() * gravity, self.wall_moduli().0, self.radius())
    }

    /// The normal period at rest, 2π √(M / S_n) with S_n = 2 E* √(r δ₀).
    pub fn resting_period(&self, gravity: f64) -> f64 {
        let sn = 2.0 * self.wall_moduli().0 * (self.radius() * self.resting_overlap(gravity)).sqrt();
        2.0 * std::f64::consts::PI * (self.mass() / sn).sqrt()
    }

    /// The slip to rolling of a rolling run (`None` for another run), its tangential spring taken
    /// from the run's law at the resting overlap.
    pub fn slip_to_roll(&self, run: &RunKind) -> Option<SlipToRoll> {
        let RunKind::Rolling { speed, gravity, .. } = *run else {
            return None;
        };
        let (overlap, r, m) = (self.resting_overlap(gravity), self.radius(), self.mass());
        let c = match self.law(run) {
            Law::Hertz(law) => law.coefficients(overlap, r, m),
            Law::Linear(law) => law.coefficients(overlap, r, m),
        };
        Some(SlipToRoll {
            speed,
            spin: 0.0,
            radius: r,
            friction: self.friction,
            gravity,
            inertia_factor: 0.4,
            start_up: Some(StartUp {
                stiffness: c.tangential_stiffness,
                damping: c.tangential_damping,
                mass: m,
            }),
        })
    }

    pub fn setup(&self, run: &RunKind) -> Setup {
        let steps = self.contact_steps;
        match *run {
            RunKind::Bounce { nominal } => {
                let b = self.bounce.as_ref().expect("a bounce run has its family");
                let bounce = self.linear_bounce(nominal).expect("a bounce run has its family");
                let period = std::f64::consts::PI / bounce.natural;
                let dt = period / steps;
                let apexes = bounce.apexes(b.bounces);
                let last = apexes.last().map_or(0.0, |a| a.time);
                // A little past the last apex, so that it has samples on both sides.
                let end_time = last + 0.1 * (2.0 * b.height / b.gravity).sqrt();
                Setup {
                    dt,
                    reference_time: period,
                    reference_overlap: (2.0 * b.gravity * b.height).sqrt() / bounce.natural,
                    output_every: ((end_time / dt / BOUNCE_SAMPLES) as u64).max(1),
                    end_time,
                    speed_field: "bounce.height",
                    // A contact of one half period, a step either side, before each apex.
                    contact_rows: apexes.len() as f64 * (steps + 2.0),
                }
            }
            RunKind::Rolling { gravity, .. } => {
                let period = self.resting_period(gravity);
                let dt = period / (steps * ROLLING_STEP_FRACTION);
                let slip = self.slip_to_roll(run).expect("a rolling run").slip_time();
                let end_time = (1.5 * slip).max(slip + 50.0 * period);
                Setup {
                    dt,
                    reference_time: period,
                    reference_overlap: 2.0 * self.resting_overlap(gravity),
                    output_every: ((end_time / dt / ROLLING_SAMPLES) as u64).max(1),
                    end_time,
                    speed_field: "rolling.speeds",
                    contact_rows: 0.0,
                }
            }
            _ => {
                let speed = Self::normal_speed(run);
                let (time, overlap) = match *run {
                    RunKind::Restitution {
                        law: DampingLaw::Linear,
                        nominal,
                        ..
                    } => {
                        let l = self.linear_impact(nominal);
                        let undamped = LinearImpact {
                            damping_ratio: 0.0,
                            ..l
                        };
                        (undamped.nominal_duration(), speed * (l.mass / l.stiffness).sqrt())
                    }
                    RunKind::Normal {
                        partner: Partner::Sphere,
                        ..
                    } => {
                        let h = self.hertz_impact(Partner::Sphere, speed);
                        (h.duration(), h.max_overlap())
                    }
                    _ => {
                        let h = self.hertz_impact(Partner::Wall, speed);
                        (h.duration(), h.max_overlap())
                    }
                };
                let dt = time / steps;
                Setup {
                    dt,
                    reference_time: time,
                    reference_overlap: overlap,
                    output_every: 1,
                    // Approach, a contact no longer than the elastic one, and the tail; the run
                    // stops once the tail is sampled.
                    end_time: dt * APPROACH_STEPS + time * (1.0 + 2.0 * TAIL) + 4.0 * dt,
                    speed_field: match run {
                        RunKind::Normal { .. } => "normal.speeds",
                        RunKind::Restitution { .. } => "restitution.speed",
                        RunKind::Spinning { .. } => "spinning.speed",
                        _ => "oblique.speed",
                    },
                    // Every step is kept.
                    contact_rows: 0.0,
                }
            }
        }
    }
}

impl ImpactSpec {
    /// The largest stable step of a rolling run, at its resting overlap: the sphere lies on the
    /// wall, and its normal and tangential–rotational modes take a tenth of an impact's steps.
    pub fn rolling_step_limit(&self, run: &RunKind) -> Option<crate::engine::stability::StepLimit> {
        let RunKind::Rolling { gravity, .. } = *run else {
            return None;
        };
        let overlap = self.resting_overlap(gravity);
        let (r, m, i) = (self.radius(), self.mass(), self.inertia());
        Some(match self.law(run) {
            Law::Hertz(law) => crate::engine::stability::wall_contact_limit(&law, overlap, r, m, i),
            Law::Linear(law) => crate::engine::stability::wall_contact_limit(&law, overlap, r, m, i),
        })
    }

    /// The overlap at which a run's contact, separating at speed `v`, has no force left: where the
    /// spring's push equals the dashpot's pull (zero without dashpots). The force is clamped there.
    pub fn end_overlap(&self, run: &RunKind, v: f64) -> f64 {
        match self.law(run) {
            Law::Hertz(law) => clamp_overlap(&law, self.radius(), self.mass(), v),
            Law::Linear(law) => clamp_overlap(&law, self.radius(), self.mass(), v),
        }
    }
}

/// The overlap δ* > 0 with F_el(δ*) = γ_n(δ*) v: the spring grows faster with δ than the dashpot,
/// so there is one; bisection in log δ between where the dashpot wins and where the spring does.
fn clamp_overlap<L: ContactLaw>(law: &L, radius: f64, mass: f64, v: f64) -> f64 {
    if !law.viscous() || v <= 0.0 {
        return 0.0;
    }
    let pushes = |d: f64| {
        let c = law.coefficients(d, radius, mass);
        c.normal_force > c.normal_damping * v
    };
    let (mut lo, mut hi) = (1e-30 * radius, radius);
    if pushes(lo) || !pushes(hi) {
        return 0.0;
    }
    for _ in 0..200 {
        let mid = (lo * hi).sqrt();
        if pushes(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The law of one run, whatever its type.
#[derive(Clone, Copy, Debug)]
pub enum Law {
    Hertz(HertzMindlin),
    Linear(LinearSpring),
}

/// What a run starts with and samples.
struct Start {
    pair: bool,
    position: Vector3<f64>,
    velocity: Vector3<f64>,
    spin: f64,
    gravity: f64,
}

fn start(spec: &ImpactSpec, run: &RunKind, setup: &Setup) -> Start {
    let r = spec.radius();
    let approach = APPROACH_STEPS * setup.dt;
    match *run {
        RunKind::Normal {
            partner: Partner::Sphere,
            speed,
        } => Start {
            pair: true,
            position: Vector3::new(r + 0.5 * speed * approach, 0.0, 0.0),
            velocity: Vector3::new(0.5 * speed, 0.0, 0.0),
            spin: 0.0,
            gravity: 0.0,
        },
        RunKind::Bounce { .. } => {
            let b = spec.bounce.as_ref().expect("a bounce run has its family");
            Start {
                pair: false,
                position: Vector3::new(0.0, 0.0, r + b.height),
                velocity: Vector3::zeros(),
                spin: 0.0,
                gravity: b.gravity,
            }
        }
        RunKind::Rolling { speed, gravity, .. } => Start {
            pair: false,
            position: Vector3::new(0.0, 0.0, r - spec.resting_overlap(gravity)),
            velocity: Vector3::new(speed, 0.0, 0.0),
            spin: 0.0,
            gravity,
        },
        RunKind::Oblique {
            incidence_deg, speed, ..
        } => {
            let (s, c) = incidence_deg.to_radians().sin_cos();
            Start {
                pair: false,
                position: Vector3::new(0.0, 0.0, r + speed * c * approach),
                velocity: Vector3::new(speed * s, 0.0, -speed * c),
                spin: 0.0,
                gravity: 0.0,
            }
        }
        _ => {
            let v = ImpactSpec::normal_speed(run);
            Start {
                pair: false,
                position: Vector3::new(0.0, 0.0, r + v * approach),
                velocity: Vector3::new(0.0, 0.0, -v),
                spin: match *run {
                    RunKind::Spinning { spin, .. } => spin,
                    _ => 0.0,
                },
                gravity: 0.0,
            }
        }
    }
}

/// Runs one impact with law `law`.
fn simulate<L: ContactLaw>(
    spec: &ImpactSpec,
    run: &RunKind,
    law: L,
    progress: &ProgressBar,
) -> Result<Series, RunError> {
    let setup = spec.setup(run);
    let s = start(spec, run, &setup);
    let (r, m, inertia) = (spec.radius(), spec.mass(), spec.inertia());
    let mut world = World::new(Dimension::Three, law, setup.dt);
    world.params.gravity = Vector3::new(0.0, 0.0, -s.gravity);
    if s.pair {
        // Two spheres meeting at x = 0, each at half the approach speed.
        for sign in [-1.0, 1.0] {
            let i = world
                .particles
                .push(Vector3::new(sign * s.position.x, 0.0, 0.0), r, m, inertia);
            world.particles.velocity[i] = -sign * s.velocity;
        }
    } else {
        world.walls.push(Wall {
            point: Vector3::zeros(),
            normal: Vector3::z(),
            velocity: Vector3::zeros(),
        });
        world.particles.push(s.position, r, m, inertia);
        world.particles.velocity[0] = s.velocity;
        world.particles.angular_velocity[0] = Vector3::new(0.0, s.spin, 0.0);
    }
    let failed = |context: String, instability| RunError {
        case: spec.common.id.clone(),
        run: run.label(),
        context,
        instability,
    };
    let sample = |world: &World<L>| -> Vec<f64> {
        let p = &world.particles;
        if s.pair {
            let out = world.touching_pairs().next().map(|(_, o)| *o);
            vec![
                world.time,
                2.0 * r - (p.position[1] - p.position[0]).norm(),
                out.map_or(0.0, |o| o.normal_force),
                0.0,
                0.0,
                (p.velocity[1] - p.velocity[0]).x,
                0.0,
            ]
        } else {
            let c = &world.wall_contacts[0];
            let (normal, tangential) = if c.active {
                (c.force.normal, c.force.tangential.x)
            } else {
                (0.0, 0.0)
            };
            vec![
                world.time,
                r - p.position[0].z,
                normal,
                tangential,
                p.velocity[0].x,
                p.velocity[0].z,
                p.angular_velocity[0].y,
            ]
        }
    };
    world.prepare();
    let mut series = Series::new(columns());
    series.rows.push(sample(&world));
    let steps = setup.planned_steps().ceil() as u64;
    let mut budget = crate::plan::Budget::new(progress, steps);
    let impact = !matches!(run, RunKind::Rolling { .. } | RunKind::Bounce { .. });
    let bounce = matches!(run, RunKind::Bounce { .. });
    let mut ended_at: Option<f64> = None;
    let mut touched = false;
    let mut was_touching = false;
    for step in 1..=steps {
        world.step();
        let row = sample(&world);
        let touching = row[2] > 0.0;
        touched |= touching;
        if impact && touched && !touching && ended_at.is_none() {
            ended_at = Some(world.time);
        }
        if impact && touching {
            ended_at = None;
        }
        // Impacts keep every step; a bounce every step of its contacts and one either side; a
        // rolling sphere, always touching, its planned samples.
        let contact_edge = bounce && (touching || was_touching);
        if step % setup.output_every == 0 || impact || contact_edge {
            series.rows.push(row);
        }
        was_touching = touching;
        if step % 4096 == 0 {
            budget.add(4096);
            world
                .check_health()
                .map_err(|i| failed(format!("at t = {:e} s", world.time), Some(i)))?;
        }
        if let Some(t) = ended_at {
            if world.time - t > TAIL * setup.reference_time && step > 4 {
                break;
            }
        }
    }
    world
        .check_health()
        .map_err(|i| failed(format!("at t = {:e} s", world.time), Some(i)))?;
    if impact && (!touched || ended_at.is_none()) {
        return Err(failed(
            format!(
                "the contact {} within {:e} s",
                if touched { "did not end" } else { "never began" },
                setup.end_time
            ),
            None,
        ));
    }
    Ok(series)
}

/// Runs every run of the case, side by side.
pub fn run(spec: &ImpactSpec, progress: &ProgressBar) -> Result<Outcome, RunError> {
    let runs = spec.runs();
    let series: Vec<Series> = runs
        .par_iter()
        .map(|run| match spec.law(run) {
            Law::Hertz(law) => simulate(spec, run, law, progress),
            Law::Linear(law) => simulate(spec, run, law, progress),
        })
        .collect::<Result<_, _>>()?;
    let runs = runs
        .iter()
        .zip(series)
        .map(|(kind, series)| {
            let setup = spec.setup(kind);
            let mut summary = Params::new();
            summary.insert("timestep_s".into(), json!(setup.dt));
            summary.insert("steps_per_contact".into(), json!(setup.reference_time / setup.dt));
            Run {
                label: kind.label(),
                params: kind.params(),
                series,
                summary,
            }
        })
        .collect();
    Ok(Outcome {
        parameters: parameters(spec),
        runs,
        scalars: Vec::new(),
    })
}

/// What the report states of the case's derived values.
pub fn parameters(spec: &ImpactSpec) -> Params {
    let (we, wg) = spec.wall_moduli();
    let (pe, pg) = spec.pair_moduli();
    let mut p = Params::new();
    p.insert("mass_kg".into(), json!(spec.mass()));
    p.insert("inertia_kg_m2".into(), json!(spec.inertia()));
    p.insert("wall".into(), json!(spec.wall.name()));
    p.insert("wall_e_star_pa".into(), json!(we));
    p.insert("wall_g_star_pa".into(), json!(wg));
    p.insert("pair_e_star_pa".into(), json!(pe));
    p.insert("pair_g_star_pa".into(), json!(pg));
    p.insert("friction".into(), json!(spec.friction));
    p.insert("contact_steps".into(), json!(spec.contact_steps));
    p
}
