//! What the incline case shows in the report: its figures, tables and narrative values.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::{per_thickness, InclineSpec};
use crate::analytic::incline::{seed_eq_2_1_disk_limit, Regime, Shape};
use crate::cases::common::ContactSpec;
use crate::check::Check;
use crate::outcome::Outcome;
use crate::report::figure::Axis;
use crate::report::format::{percent, sci, sig};
use crate::report::{Presentation, Table};

use super::figures::*;
use super::schematic::schematic;
use crate::report::row;

fn num(params: &crate::outcome::Params, key: &str) -> f64 {
    params.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn tables(spec: &InclineSpec, outcome: &Outcome) -> BTreeMap<String, Table> {
    let p = &outcome.parameters;
    let per = |unit: &str| per_thickness(spec.shape, unit);
    let source = &spec.common.reference;
    let mut rows = vec![
        row(&["Shape", "", spec.shape.name(), "", source]),
        row(&["Diameter", "2r", &sig(spec.diameter, 6), "m", source]),
        row(&["Density", r"\rho", &sig(spec.density, 6), "kg/m³", source]),
        row(&["Mass", "M", &sig(num(p, "mass_kg"), 6), &per("kg"), "derived"]),
        row(&[
            "Moment of inertia",
            "I",
            &sig(num(p, "inertia_kg_m2"), 6),
            &per("kg m²"),
            "derived",
        ]),
    ];
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus,
            poisson_ratio,
            restitution,
        } => {
            let c = &p["contact"];
            rows.push(row(&[
                "Young's modulus",
                "E",
                &sig(youngs_modulus, 6),
                "Pa",
                source,
            ]));
            rows.push(row(&[
                "Poisson's ratio",
                r"\nu",
                &sig(poisson_ratio, 6),
                "",
                source,
            ]));
            rows.push(row(&[
                "Coefficient of restitution",
                "e",
                &sig(restitution, 6),
                "",
                source,
            ]));
            rows.push(row(&[
                "Effective modulus (wall of the same material)",
                "E^*",
                &sig(c["e_star_pa"].as_f64().unwrap_or(f64::NAN), 6),
                "Pa",
                "derived",
            ]));
            rows.push(row(&[
                "Effective shear modulus",
                "G^*",
                &sig(c["g_star_pa"].as_f64().unwrap_or(f64::NAN), 6),
                "Pa",
                "derived",
            ]));
            rows.push(row(&[
                "Damping parameter ln e / √(ln²e + π²)",
                r"\beta_e",
                &sig(c["beta"].as_f64().unwrap_or(f64::NAN), 6),
                "",
                "derived",
            ]));
        }
        ContactSpec::Linear {
            normal_stiffness,
            shear_stiffness,
            damping_ratio,
        } => {
            rows.push(row(&[
                "Normal stiffness",
                "k_n",
                &sig(normal_stiffness, 6),
                &per("N/m"),
                source,
            ]));
            rows.push(row(&[
                "Shear stiffness",
                "k_s",
                &sig(shear_stiffness, 6),
                &per("N/m"),
                source,
            ]));
            rows.push(row(&[
                "Viscous damping, fraction of critical",
                r"\zeta",
                &sig(damping_ratio, 6),
                "",
                "chosen (see notes)",
            ]));
        }
    }
    rows.push(row(&[
        "Inclination",
        r"\beta",
        &sig(spec.angle_deg, 6),
        "deg",
        source,
    ]));
    let frictions: Vec<String> = spec.friction_deg.iter().map(|f| sig(*f, 6)).collect();
    rows.push(row(&[
        "Friction angles",
        r"\phi",
        &frictions.join(", "),
        "deg",
        source,
    ]));
    rows.push(row(&["Gravity", "g", &sig(spec.gravity, 6), "m/s²", "chosen"]));
    rows.push(row(&[
        "Duration",
        r"t_\mathrm{end}",
        &sig(spec.duration, 6),
        "s",
        source,
    ]));
    let parameters = Table {
        caption: format!("Physical parameters. Study: {source}."),
        header: row(&["Quantity", "Symbol", "Value", "Unit", "Source"]),
        rows: rows
            .into_iter()
            .map(|mut r| {
                if r[4] == *source {
                    r[4] = "study".into();
                }
                r
            })
            .collect(),
        math_columns: vec![1],
    };
    let ratio = |k: &str| {
        p.get(k)
            .and_then(Value::as_f64)
            .map(|v| sig(v, 3))
            .unwrap_or_else(|| "—".into())
    };
    let numerics = Table {
        caption: "Time integration and initial state".into(),
        header: row(&["Quantity", "Value", "Note"]),
        math_columns: vec![],
        rows: vec![
            row(&[
                "Time step Δt",
                &format!("{} s", sig(spec.timestep, 4)),
                &format!("given as {}", spec.timestep_given_as),
            ]),
            row(&[
                "Δt / Rayleigh step",
                &ratio("timestep_over_rayleigh"),
                &match spec.rayleigh_step {
                    Some(r) => format!("Δt_R = π r √(ρ/G)/(0.1631 ν + 0.8766) = {} s", sig(r, 4)),
                    None => "not defined for linear springs".into(),
                },
            ]),
            row(&[
                "Δt / Δt_crit",
                &ratio("timestep_over_limit"),
                &format!(
                    "Δt_crit = {} s, of the {} mode at twice the static overlap: 2/ω (√(1+4ζ²) − 2ζ) normal, (√(2+4ζ²) − 2ζ)/ω tangential when damped (the prediction counts damping and tangential spring twice), 2/ω undamped",
                    sig(spec.step_limit.dt, 4),
                    spec.step_limit.mode
                ),
            ]),
            row(&["Steps per run", &format!("{}", spec.steps()), ""]),
            row(&[
                "Integrator",
                "velocity Verlet",
                "viscous terms at the predicted velocity; θ by the midpoint rule",
            ]),
            row(&[
                "Initial state",
                spec.initial_state.name(),
                &format!("overlap {} m at rest", sig(num(p, "initial_overlap_m"), 4)),
            ]),
            row(&["Sample size", "1 body, 1 plane", ""]),
            row(&[
                "Output interval",
                &format!("{} s", sig(spec.output_interval, 4)),
                "",
            ]),
            row(&[
                "Torque plateau window",
                &format!("{} s to the end", sig(spec.plateau_start, 4)),
                "after the start-up",
            ]),
            row(&[
                "Regime threshold",
                &sci(spec.tolerances.regime_threshold),
                "rolling when |v − ω r| / v at the end is below",
            ]),
            row(&[
                "Damping",
                match spec.contact {
                    ContactSpec::HertzMindlin { .. } => "contact viscous, from e",
                    ContactSpec::Linear { .. } => "contact viscous, fraction of critical",
                },
                "no global or local damping",
            ]),
        ],
    };
    BTreeMap::from([
        ("parameters".to_string(), parameters),
        ("numerics".to_string(), numerics),
    ])
}

/// A number for LaTeX: 1.73\times10^{6} rather than 1.73e6.
fn latex_number(v: f64) -> String {
    let s = sig(v, 4);
    match s.split_once('e') {
        Some((m, e)) => format!(r"{m}\times10^{{{}}}", e.trim_start_matches('+')),
        None => s,
    }
}

fn lag_range(spec: &InclineSpec) -> String {
    let lags: Vec<f64> = spec
        .friction_deg
        .iter()
        .filter(|&&phi| spec.analytic(phi).regime() == Regime::Sliding)
        .filter_map(|&phi| spec.compliant_release(phi).map(|m| m.lag(spec.duration)))
        .collect();
    if lags.is_empty() {
        return "(no sliding run)".into();
    }
    let lo = lags.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = lags.iter().copied().fold(0.0, f64::max);
    format!("of {} s to {} s", sig(lo, 2), sig(hi, 2))
}

/// Builds the case's presentation from its outcome and checks.
pub fn present(spec: &InclineSpec, outcome: &Outcome, checks: &[Check]) -> Presentation {
    let mg = spec.mass_inertia().0 * spec.gravity;
    let per = |unit: &str| per_thickness(spec.shape, unit);
    let latex_per = |unit: &str| match spec.shape {
        Shape::Disk => format!("({unit})/m"),
        Shape::Sphere => unit.to_string(),
    };
    let mut figures = vec![
        time_figure(
            spec,
            outcome,
            [
                "torque",
                "Torque of the contact force about the centre",
                &torque_caption(spec, outcome),
            ],
            Axis::linear("torque", &per("N m")),
            "torque",
            |a, _| a.torque(),
        ),
        time_figure(
            spec,
            outcome,
            [
                "angular-velocity",
                "Angular velocity",
                "The seed's Figure 2.2(b).",
            ],
            Axis::linear("angular velocity θ̇", "rad/s"),
            "angular_velocity",
            |a, t| a.angular_velocity(t),
        ),
        time_figure(
            spec,
            outcome,
            [
                "rotation",
                "Accumulated rotation",
                "The seed's Figure 2.2(c): θ integrated from the angular velocity.",
            ],
            Axis::linear("rotation θ", "rad"),
            "rotation",
            |a, t| a.rotation(t),
        ),
        rotation_vs_friction(spec, outcome),
        time_figure(
            spec,
            outcome,
            [
                "slip-velocity",
                "Slip velocity of the contact point",
                "v − θ̇ r: zero when rolling, growing linearly when sliding.",
            ],
            Axis::linear("slip velocity", "m/s"),
            "slip_velocity",
            |a, t| a.slip_velocity(t),
        ),
        time_figure(
            spec,
            outcome,
            [
                "normal-force",
                "Normal contact force",
                &format!(
                    "Analytic: M g cos β = {} {}, the same for every run. {} {}",
                    sig(mg * spec.angle().cos(), 5),
                    per("N"),
                    match spec.initial_state {
                        super::InitialState::StaticOverlap => {
                            "Starting at the static overlap, the normal contact is in equilibrium from the first step."
                                .to_string()
                        }
                        super::InitialState::Touching => {
                            let period = super::with_law(spec, spec.friction_deg[0], super::NormalPeriod);
                            let ratio = period / spec.output_interval;
                            // The impulse is M g cos β t once the normal momentum has settled: said
                            // where it has (its swing under 1e-3 of itself at the end), and otherwise
                            // how long it takes.
                            let phi = spec.friction_deg[0];
                            let ringing = spec
                                .ringing_release(phi)
                                .or_else(|| spec.undamped_release(phi).map(|u| u.ringing()));
                            let settles = match ringing {
                                Some(r) if r.decay * spec.duration < 1e-3f64.ln().abs() => {
                                    if r.decay > 0.0 {
                                        format!(
                                            "its normal momentum still swings at the end (it decays over {} s), so its impulse is M g cos β t only to within that momentum.",
                                            sig(1.0 / r.decay, 2)
                                        )
                                    } else {
                                        "its normal momentum swings for the whole run (an undamped contact), so its impulse is M g cos β t only to within that momentum.".to_string()
                                    }
                                }
                                _ => "its impulse then equals M g cos β t, since the normal momentum returns to zero.".to_string(),
                            };
                            format!(
                                "Released just touching, the normal force builds up over the contact's normal period, \
                                 {} s, {} the output interval ({} s); {settles}",
                                sig(period, 2),
                                if ratio < 0.8 {
                                    "shorter than"
                                } else if ratio > 1.25 {
                                    "longer than"
                                } else {
                                    "about as long as"
                                },
                                sig(spec.output_interval, 2)
                            )
                        }
                    },
                    agreement(
                        "normal_force",
                        mg * spec.angle().cos(),
                        outcome.runs.iter().collect(),
                        0.0
                    ),
                ),
            ],
            Axis::linear("normal force", &per("N")),
            "normal_force",
            |a, _| a.normal_force(),
        ),
        error_figure(spec, outcome, false),
    ];
    // Right after the torque: the runs whose torques lie on each other, told apart.
    figures.insert(1, torque_deviation(spec, outcome, &per("N m")));
    // Against the compliant start-up only where that solution applies (a static-overlap release,
    // or an undamped release from touching).
    let compliant = error_figure(spec, outcome, true);
    if !compliant.curves.is_empty() {
        figures.push(compliant);
    }
    let phi_l = spec.analytic(0.0).limiting_friction_angle().to_degrees();
    let k = spec.shape.inertia_factor();
    let (k_frac, limit_frac) = match spec.shape {
        Shape::Sphere => ("2/5", r"\frac{2}{7}"),
        Shape::Disk => ("1/2", r"\frac{1}{3}"),
    };
    let found = outcome.scalar("transition_friction_deg");
    let tangential = spec.compliant_release(spec.friction_deg[0]).map(|m| m.contact);
    let regimes: Vec<String> = outcome
        .runs
        .iter()
        .map(|r| {
            let regime = r.summary.get("regime").and_then(Value::as_str).unwrap_or("?");
            let sticking = r.summary.get("sticking_fraction").and_then(Value::as_f64);
            let how = match sticking {
                Some(f) if regime == "rolling" && f < 1.0 => {
                    format!(
                        "rolling, with intermittent slip (sticks at {} of the samples)",
                        percent(f)
                    )
                }
                _ => regime.to_string(),
            };
            format!("φ = {}°: {how}", sig(friction_of(r), 4))
        })
        .collect();
    let mismatched = outcome
        .runs
        .iter()
        .filter(|r| r.summary.get("regime") != r.summary.get("regime_analytic"))
        .count();
    let from_contact = outcome.runs.iter().all(|r| {
        r.summary
            .get("sticking_fraction")
            .and_then(Value::as_f64)
            .is_some()
    });
    let regime_sentence = format!(
        "Regimes {}: {}. {}",
        if from_contact {
            format!(
                "from the contact over the last {} of each run (sliding when the Coulomb cap μN holds at every sample, \
                 rolling when the contact sticks at some; the slip ratio |v − ω r| / v is reported beside it)",
                percent(super::simulate::REGIME_WINDOW)
            )
        } else {
            format!(
                "at the end of each run, from the slip ratio |v − ω r| / v against {} (the series gives no contact forces)",
                sci(spec.tolerances.regime_threshold)
            )
        },
        regimes.join("; "),
        if mismatched == 0 {
            "Each agrees with the analytic regime.".to_string()
        } else {
            format!("{mismatched} disagree with the analytic regime.")
        }
    );
    let mut errata = vec![json!({
        "title": "Seed section 2 title: “horizontal plane”",
        "text": format!("The plane is inclined (here at β = {}°); “horizontal” is a slip of the pen.", sig(spec.angle_deg, 4)),
    })];
    let rolling_phi = spec
        .friction_deg
        .iter()
        .copied()
        .find(|&phi| spec.analytic(phi).regime() == Regime::Rolling);
    if let Some(phi) = rolling_phi {
        let a = spec.analytic(phi);
        let t = spec.duration;
        let printed = spec.gravity * (spec.angle().sin() - spec.angle().cos() * phi.to_radians().tan()) * t;
        let sim = checks
            .iter()
            .find(|c| {
                c.quantity == "velocity_at_end"
                    && c.params.get("friction_deg").and_then(Value::as_f64) == Some(phi)
            })
            .map(|c| c.simulated);
        errata.push(json!({
            "title": "Seed eq. (2.9): rolling velocity",
            "text": format!(
                "Eq. (2.9) gives v = g (sin β − cos β tan φ) t, the sliding law, for the rolling case. Rolling needs \
                 v = g sin β t/(1 + k) = {} g sin β t. At φ = {}° and t = {} s the printed form gives {} m/s, the \
                 corrected one {} m/s; the simulation gives {} m/s.",
                if spec.shape == Shape::Sphere { "5/7" } else { "2/3" },
                sig(phi, 4), sig(t, 4), sig(printed, 6), sig(a.velocity(t), 6),
                sim.map(|v| sig(v, 6)).unwrap_or_else(|| "—".into()),
            ),
        }));
    }
    if spec.shape == Shape::Disk {
        let seed = seed_eq_2_1_disk_limit(spec.angle()).to_degrees();
        errata.push(json!({
            "title": "Seed eq. (2.1): the disk's limiting angle",
            "text": format!(
                "Eq. (2.1) prints φ_L = atan(sin(β/3)) = {}° at β = {}°. With I = ½ M r² the rolling friction is \
                 M g sin β / 3, so tan φ_L = tan β / 3 and φ_L = {}°. The simulation finds the transition at {}, \
                 {} from the corrected value and {} from the printed one.",
                sig(seed, 4), sig(spec.angle_deg, 4), sig(phi_l, 5),
                found.map(|s| format!("{}° ± {}°", sig(s.value, 5), sig(s.uncertainty.unwrap_or(0.0), 1))).unwrap_or_else(|| "—".into()),
                found.map(|s| format!("{}°", sig((s.value - phi_l).abs(), 2))).unwrap_or_default(),
                found.map(|s| format!("{}°", sig((s.value - seed).abs(), 3))).unwrap_or_default(),
            ),
        }));
    }
    let mut bases = crate::report::bases(checks);
    crate::cases::common::unlisted_reasons(&spec.tolerances, &mut bases);
    let against = if spec.undamped_release(0.0).is_some() {
        "against the undamped contact's exact motion,"
    } else {
        "against the compliant start-up solution,"
    };
    let mut quantities = BTreeMap::from(
        [
            (
                "rotation_at_end",
                "the accumulated rotation at the end of the run",
            ),
            (
                "angular_velocity_at_end",
                "the angular velocity at the end of the run",
            ),
            (
                "velocity_at_end",
                "the velocity of the centre at the end of the run",
            ),
            (
                "torque_plateau",
                "the torque over the plateau window (I times the least-squares slope of θ̇)",
            ),
            (
                "slip_ratio_at_end",
                "the slip ratio (v − θ̇ r)/v at the end of the run",
            ),
            ("rotation_at_end_compliant", "the accumulated rotation"),
            ("angular_velocity_at_end_compliant", "the angular velocity"),
            ("velocity_at_end_compliant", "the velocity"),
            (
                "transition_friction_deg",
                "the sliding–rolling transition angle found by bisection",
            ),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string())),
    );
    for (quantity, text) in quantities.iter_mut() {
        if quantity.ends_with("_compliant") {
            *text = format!("{text}, {against}");
        }
    }
    let context = json!({
        "shape": spec.shape.name(),
        "initial_state": spec.initial_state.name(),
        "angle_deg": sig(spec.angle_deg, 4),
        "beta_latex": format!(r"\beta = {}^\circ", sig(spec.angle_deg, 4)),
        "k_latex": format!("k = {k_frac}"),
        "limit_latex": format!(r"\tan\phi_L = \frac{{k}}{{1+k}}\tan\beta = {limit_frac}\tan\beta \;\Rightarrow\; \phi_L = {}^\circ", sig(phi_l, 5)),
        "k": k,
        "n_runs": spec.friction_deg.len(),
        "friction_list": spec.friction_deg.iter().map(|f| format!("{}°", sig(*f, 4))).collect::<Vec<_>>().join(", "),
        "duration": format!("{} s", sig(spec.duration, 4)),
        "phi_l": sig(phi_l, 5),
        "kt": tangential.map(|c| format!(r"k_t = {}\,\mathrm{{{}}}", latex_number(c.stiffness), latex_per(r"N/m"))).unwrap_or_else(|| "—".into()),
        "gamma_t": tangential.map(|c| format!(r"\gamma_t = {}\,\mathrm{{{}}}", latex_number(c.damping), latex_per(r"N\,s/m"))).unwrap_or_else(|| "—".into()),
        "lag_range": lag_range(spec),
        "normal_period": format!("{} s", sig(super::with_law(spec, spec.friction_deg[0], super::NormalPeriod), 2)),
        "undamped": spec.undamped_tolerance().map(|(tolerance, normal, slip)| json!({
            "omega_n": format!(r"\omega_n = \sqrt{{k_n/M}} = {}\,\mathrm{{rad/s}}", latex_number(normal)),
            "omega_t": format!(r"\Omega = \sqrt{{k_t/m_r}} = {}\,\mathrm{{rad/s}}", latex_number(slip)),
            "tolerance": latex_number(tolerance),
        })),
        "regime_sentence": regime_sentence,
        "bases": bases,
        "errata": errata,
        "notes": spec.notes.iter().map(|(k, v)| json!({"key": k, "text": v})).collect::<Vec<_>>(),
    });
    Presentation {
        template: super::TEMPLATE,
        symbols: [("friction_deg", ("φ", "°"))].into_iter().collect(),
        schematic: schematic(spec),
        figures,
        tables: tables(spec, outcome),
        quantities,
        context,
    }
}
