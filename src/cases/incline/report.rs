//! What the incline case shows in the report: its figures, tables and narrative values.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::{InclineSpec, BASIS_COMPLIANT, BASIS_KINEMATICS, BASIS_SLIP, BASIS_TORQUE, BASIS_TRANSITION};
use crate::analytic::incline::{seed_eq_2_1_disk_limit, Regime, Shape};
use crate::cases::common::ContactSpec;
use crate::check::Check;
use crate::outcome::{Outcome, Run};
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::{sci, sig};
use crate::report::{Presentation, Table};

/// At most this many markers per simulated curve: enough to read, few enough to see the line.
const MARKERS: usize = 21;

fn friction_of(run: &Run) -> f64 {
    run.params
        .get("friction_deg")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

fn subsample(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    crate::report::figure::subsample(points, MARKERS)
}

fn column_points(run: &Run, y: &str) -> Vec<(f64, f64)> {
    match (run.series.column("time"), run.series.column(y)) {
        (Some(t), Some(v)) => t.into_iter().zip(v).collect(),
        _ => Vec::new(),
    }
}

fn run_label(spec: &InclineSpec, phi: f64) -> String {
    format!("φ = {}° ({})", sig(phi, 4), spec.analytic(phi).regime().name())
}

/// Simulation (markers) against the analytic curve (line) of one series quantity, every run.
/// `text` is the figure's id, title and caption.
fn time_figure(
    spec: &InclineSpec,
    outcome: &Outcome,
    text: [&str; 3],
    y: Axis,
    column: &str,
    analytic: impl Fn(&crate::analytic::incline::Incline, f64) -> f64,
) -> Figure {
    let mut curves = Vec::new();
    for (k, run) in outcome.runs.iter().enumerate() {
        let phi = friction_of(run);
        let a = spec.analytic(phi);
        let sim = column_points(run, column);
        let line: Vec<(f64, f64)> = sim.iter().map(|&(t, _)| (t, analytic(&a, t))).collect();
        curves.push(Curve {
            label: run_label(spec, phi),
            colour: k,
            style: Style::Line,
            points: line,
            legend: true,
        });
        curves.push(Curve {
            label: String::new(),
            colour: k,
            style: Style::Markers,
            points: subsample(sim),
            legend: false,
        });
    }
    let [id, title, caption] = text;
    Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        x: Axis::linear("time", "s"),
        y,
        curves,
        markers: Vec::new(),
        key: vec!["lines: analytic, circles: simulation".into()],
    }
}

/// |θ_sim / θ_ref − 1| against time, on a log axis.
fn error_figure(spec: &InclineSpec, outcome: &Outcome, compliant: bool) -> Figure {
    let mut curves = Vec::new();
    for (k, run) in outcome.runs.iter().enumerate() {
        let phi = friction_of(run);
        let reference: Box<dyn Fn(f64) -> f64> = if compliant {
            match spec.compliant_release(phi) {
                Some(model) => Box::new(move |t| model.state(t).0),
                None => continue,
            }
        } else {
            let a = spec.analytic(phi);
            Box::new(move |t| a.rotation(t))
        };
        let points: Vec<(f64, f64)> = column_points(run, "rotation")
            .into_iter()
            .filter(|&(t, _)| t > 0.0)
            .map(|(t, theta)| (t, (theta / reference(t) - 1.0).abs()))
            .collect();
        curves.push(Curve {
            label: run_label(spec, phi),
            colour: k,
            style: Style::Line,
            points,
            legend: true,
        });
    }
    let (id, title, caption) = if compliant {
        (
            "rotation-error-compliant",
            "Relative error of the accumulated rotation against the compliant start-up solution",
            "What is left once the friction's rise time of the case's own contact law is accounted for: \
             the integrator's error. Rolling runs whose underdamped spring slips briefly at the start are \
             outside the closed form and not drawn. Values of exactly zero are not drawn on the log axis.",
        )
    } else {
        (
            "rotation-error",
            "Relative error of the accumulated rotation against the rigid-body solution",
            match spec.initial_state {
                super::InitialState::StaticOverlap => {
                    "Sliding runs lag the rigid body by the rise time of the friction force (a property of \
                     the compliant contact, see the start-up solution); rolling runs differ only by the \
                     contact's tangential compliance. Values of exactly zero are not drawn on the log axis."
                }
                super::InitialState::Touching => {
                    "Released just touching, the body gets the rigid body's normal and (sliding) friction \
                     impulses once its normal motion has settled; what is left is the short fall through \
                     the static overlap, the tangential compliance and the time step. Values of exactly \
                     zero are not drawn on the log axis."
                }
            },
        )
    };
    Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        x: Axis::linear("time", "s"),
        y: Axis::log("|θ / θ_ref − 1|", "1"),
        curves,
        markers: Vec::new(),
        key: Vec::new(),
    }
}

/// The seed's Figure 2.3: θ(t_end) against φ, with the limiting angle and the transition found.
fn rotation_vs_friction(spec: &InclineSpec, outcome: &Outcome) -> Figure {
    let t_end = outcome
        .runs
        .first()
        .and_then(|r| r.series.column("time"))
        .and_then(|t| t.last().copied())
        .unwrap_or(spec.duration);
    let top = spec.friction_deg.iter().copied().fold(0.0, f64::max) + 5.0;
    let curve: Vec<(f64, f64)> = (0..=400)
        .map(|k| {
            let phi = top * k as f64 / 400.0;
            (phi, spec.analytic(phi).rotation(t_end))
        })
        .collect();
    let mut curves = vec![Curve {
        label: "analytic, rigid body".into(),
        colour: BLACK_INDEX,
        style: Style::Line,
        points: curve,
        legend: true,
    }];
    for (k, run) in outcome.runs.iter().enumerate() {
        if let Some(theta) = run.series.column("rotation").and_then(|c| c.last().copied()) {
            curves.push(Curve {
                label: String::new(),
                colour: k,
                style: Style::Markers,
                points: vec![(friction_of(run), theta)],
                legend: false,
            });
        }
    }
    let phi_l = spec.analytic(0.0).limiting_friction_angle().to_degrees();
    let found = outcome.scalar("transition_friction_deg");
    let mut markers = vec![Marker {
        x: phi_l,
        label: match found {
            Some(s) => format!(
                "φ_L = {}°, found {} ± {}°",
                sig(phi_l, 5),
                sig(s.value, 5),
                sig(s.uncertainty.unwrap_or(0.0), 1)
            ),
            None => format!("φ_L = {}°", sig(phi_l, 5)),
        },
    }];
    if spec.shape == Shape::Disk {
        let seed = seed_eq_2_1_disk_limit(spec.angle()).to_degrees();
        markers.push(Marker {
            x: seed,
            label: format!("seed eq. (2.1): {}°", sig(seed, 4)),
        });
    }
    Figure {
        id: "rotation-vs-friction".into(),
        title: format!("Accumulated rotation after {} s against friction angle", sig(t_end, 4)),
        caption: "The seed's Figure 2.3. θ grows with tan φ while the body slides and is independent of φ once \
                  it rolls; the kink is at φ_L. Circles: the simulated runs, coloured as in the other figures."
            .into(),
        x: Axis::linear("friction angle φ", "deg"),
        y: Axis::linear("θ(t_end)", "rad"),
        curves,
        markers,
        key: vec!["circles: simulation".into()],
    }
}

fn row(cells: &[&str]) -> Vec<String> {
    cells.iter().map(|c| c.to_string()).collect()
}

fn num(params: &crate::outcome::Params, key: &str) -> f64 {
    params.get(key).and_then(Value::as_f64).unwrap_or(f64::NAN)
}

fn tables(spec: &InclineSpec, outcome: &Outcome) -> BTreeMap<String, Table> {
    let p = &outcome.parameters;
    let source = &spec.common.reference;
    let mut rows = vec![
        row(&["Shape", "", spec.shape.name(), "", source]),
        row(&["Diameter", "2r", &sig(spec.diameter, 6), "m", source]),
        row(&["Density", r"\rho", &sig(spec.density, 6), "kg/m³", source]),
        row(&[
            "Mass",
            "M",
            &sig(num(p, "mass_kg"), 6),
            if spec.shape == Shape::Disk {
                "kg per m"
            } else {
                "kg"
            },
            "derived",
        ]),
        row(&[
            "Moment of inertia",
            "I",
            &sig(num(p, "inertia_kg_m2"), 6),
            "kg m²",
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
                "N/m",
                source,
            ]));
            rows.push(row(&[
                "Shear stiffness",
                "k_s",
                &sig(shear_stiffness, 6),
                "N/m",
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
                    "Δt_crit = {} s, 2/ω (√(1+ζ²) − ζ) of the {} mode at twice the static overlap",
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

/// A triangle-and-ball drawing of the problem with β, g and the contact forces.
fn schematic(spec: &InclineSpec) -> String {
    let beta = spec.angle();
    let (w, h) = (440.0, 300.0);
    let (x0, y0) = (40.0, 260.0);
    let run = 340.0;
    let (x1, y1) = (x0 + run, y0);
    let (x2, y2) = (x0, y0 - run * beta.tan().min(0.62));
    // The plane's line is from (x0,y2) to (x1,y1); put the ball midway.
    let (dx, dy) = (x1 - x0, y1 - y2);
    let len = (dx * dx + dy * dy).sqrt();
    let (ux, uy) = (dx / len, dy / len); // downhill
    let (nx, ny) = (uy, -ux); // outward normal (up and right)
    let r = 34.0;
    let (cx, cy) = (x0 + 0.45 * dx + nx * r, y2 + 0.45 * dy + ny * r);
    let (px, py) = (cx - nx * r, cy - ny * r);
    let drawn_beta = (dy / dx).atan();
    let arrow = |x: f64, y: f64, ex: f64, ey: f64, colour: &str, label: &str, lx: f64, ly: f64| {
        let label = match label.split_once('_') {
            Some((a, b)) => format!(r#"{a}<tspan font-size="11" dy="4">{b}</tspan>"#),
            None => label.to_string(),
        };
        format!(
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{ex:.1}" y2="{ey:.1}" stroke="{colour}" stroke-width="2.2" marker-end="url(#head-{colour_id})"/><text x="{lx:.1}" y="{ly:.1}" fill="{colour}" font-size="15" font-style="italic">{label}</text>"#,
            colour_id = colour.trim_start_matches('#')
        )
    };
    let arc_r = 58.0;
    let (ax, ay) = (x1 - arc_r, y1);
    let (bx, by) = (x1 - arc_r * drawn_beta.cos(), y1 - arc_r * drawn_beta.sin());
    let mut svg = format!(
        r##"<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {w} {h}" role="img" aria-label="A {shape} on a plane inclined at β">
<defs>{heads}</defs>
<polygon points="{x0},{y0} {x1},{y1} {x2:.1},{y2:.1}" fill="#eef1f5" stroke="#333" stroke-width="1.5"/>
<path d="M {ax:.1} {ay:.1} A {arc_r} {arc_r} 0 0 1 {bx:.1} {by:.1}" fill="none" stroke="#333"/>
<text x="{tx:.1}" y="{ty:.1}" font-size="15" font-style="italic">β = {beta_deg}°</text>
<circle cx="{cx:.1}" cy="{cy:.1}" r="{r}" fill="#dfe8f3" stroke="#1d3b5a" stroke-width="1.8"/>
<line x1="{cx:.1}" y1="{cy:.1}" x2="{rx:.1}" y2="{ry:.1}" stroke="#1d3b5a" stroke-dasharray="3 3"/>
<text x="{rlx:.1}" y="{rly:.1}" font-size="13" font-style="italic" fill="#1d3b5a">r</text>
<circle cx="{cx:.1}" cy="{cy:.1}" r="2.5" fill="#1d3b5a"/>
"##,
        shape = spec.shape.name(),
        heads = ["333333", "b3261e", "0b5fa5", "1f7a3a"]
            .iter()
            .map(|c| format!(
                r##"<marker id="head-{c}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" orient="auto-start-reverse"><path d="M 0 0 L 10 5 L 0 10 z" fill="#{c}"/></marker>"##
            ))
            .collect::<String>(),
        tx = x1 - arc_r - 78.0,
        ty = y1 - 10.0,
        beta_deg = sig(spec.angle_deg, 4),
        rx = cx - r * 0.94,
        ry = cy - r * 0.34,
        rlx = cx - r * 0.55,
        rly = cy - r * 0.3,
    );
    // Gravity, straight down from the centre.
    svg.push_str(&arrow(
        cx,
        cy,
        cx,
        cy + 70.0,
        "#333333",
        "Mg",
        cx + 6.0,
        cy + 66.0,
    ));
    // Normal force at the contact, along the outward normal.
    svg.push_str(&arrow(
        px,
        py,
        px + nx * 62.0,
        py + ny * 62.0,
        "#0b5fa5",
        "f_n",
        px + nx * 62.0 + 8.0,
        py + ny * 62.0 + 4.0,
    ));
    // Friction at the contact, up the slope.
    svg.push_str(&arrow(
        px,
        py,
        px - ux * 60.0,
        py - uy * 60.0,
        "#b3261e",
        "f_s",
        px - ux * 60.0 - 24.0,
        py - uy * 60.0 - 6.0,
    ));
    // Rolling sense and downhill direction.
    svg.push_str(&arrow(
        cx + ux * (r + 18.0) + nx * 10.0,
        cy + uy * (r + 18.0) + ny * 10.0,
        cx + ux * (r + 70.0) + nx * 10.0,
        cy + uy * (r + 70.0) + ny * 10.0,
        "#1f7a3a",
        "v",
        cx + ux * (r + 74.0) + nx * 10.0,
        cy + uy * (r + 74.0) + ny * 10.0 + 4.0,
    ));
    svg.push_str(&format!(
        r##"<path d="M {a1x:.1} {a1y:.1} A {rr:.1} {rr:.1} 0 0 1 {a2x:.1} {a2y:.1}" fill="none" stroke="#1f7a3a" stroke-width="1.8" marker-end="url(#head-1f7a3a)"/><text x="{tlx:.1}" y="{tly:.1}" fill="#1f7a3a" font-size="15" font-style="italic">θ̇</text>"##,
        rr = r + 9.0,
        a1x = cx - (r + 9.0) * 0.5,
        a1y = cy - (r + 9.0) * 0.866,
        a2x = cx + (r + 9.0) * 0.5,
        a2y = cy - (r + 9.0) * 0.866,
        tlx = cx - 6.0,
        tly = cy - r - 16.0,
    ));
    svg.push_str("</svg>");
    svg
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
    let mut figures = vec![
        time_figure(
            spec,
            outcome,
            [
                "torque",
                "Torque of the contact force about the centre",
                "The seed's Figure 2.2(a). Positive in the sense of rolling downhill; it steps to f_s r within \
                 microseconds of the release and stays there.",
            ],
            Axis::linear("torque", "N m"),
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
                    "Analytic: M g cos β = {} N, the same for every run. {}",
                    sig(mg * spec.angle().cos(), 5),
                    match spec.initial_state {
                        super::InitialState::StaticOverlap => {
                            "Starting at the static overlap, the normal contact is in equilibrium from the first step."
                        }
                        super::InitialState::Touching => {
                            "Released just touching, the normal force builds up within microseconds; its impulse \
                             then equals M g cos β t, since the normal momentum returns to zero."
                        }
                    }
                ),
            ],
            Axis::linear("normal force", "N"),
            "normal_force",
            |a, _| a.normal_force(),
        ),
        error_figure(spec, outcome, false),
    ];
    // Against the compliant start-up only where that solution applies (a static-overlap release).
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
            format!(
                "φ = {}°: {}",
                sig(friction_of(r), 4),
                r.summary.get("regime").and_then(Value::as_str).unwrap_or("?")
            )
        })
        .collect();
    let mismatched = outcome
        .runs
        .iter()
        .filter(|r| r.summary.get("regime") != r.summary.get("regime_analytic"))
        .count();
    let regime_sentence = format!(
        "Regimes found by the simulation (end slip ratio against {}): {}. {}",
        sci(spec.tolerances.regime_threshold),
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
    let bases = [
        (
            "rotation_at_end, angular_velocity_at_end, velocity_at_end",
            BASIS_KINEMATICS,
        ),
        ("torque_plateau", BASIS_TORQUE),
        ("slip_ratio_at_end", BASIS_SLIP),
        ("*_compliant", BASIS_COMPLIANT),
        ("transition_friction_deg", BASIS_TRANSITION),
    ]
    .iter()
    .map(|(q, b)| json!({"quantity": q, "basis": b}))
    .collect::<Vec<_>>();
    let quantities = BTreeMap::from(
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
            ("torque_plateau", "the mean torque over the plateau window"),
            (
                "slip_ratio_at_end",
                "the slip ratio (v − θ̇ r)/v at the end of the run",
            ),
            (
                "rotation_at_end_compliant",
                "the accumulated rotation, against the compliant start-up solution,",
            ),
            (
                "angular_velocity_at_end_compliant",
                "the angular velocity, against the compliant start-up solution,",
            ),
            (
                "velocity_at_end_compliant",
                "the velocity, against the compliant start-up solution,",
            ),
            (
                "transition_friction_deg",
                "the sliding–rolling transition angle found by bisection",
            ),
        ]
        .map(|(a, b)| (a.to_string(), b.to_string())),
    );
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
        "kt": tangential.map(|c| format!(r"k_t = {}\,\mathrm{{N/m}}", latex_number(c.stiffness))).unwrap_or_else(|| "—".into()),
        "gamma_t": tangential.map(|c| format!(r"\gamma_t = {}\,\mathrm{{N\,s/m}}", latex_number(c.damping))).unwrap_or_else(|| "—".into()),
        "lag_range": lag_range(spec),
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
