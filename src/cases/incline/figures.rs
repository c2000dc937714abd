//! The incline's figures: series against time, errors, and θ(t_end) against φ.

use serde_json::Value;

use super::InclineSpec;
use crate::analytic::incline::{seed_eq_2_1_disk_limit, Shape};
use crate::outcome::{Outcome, Run};
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::sig;

/// At most this many markers per simulated curve: enough to read, few enough to see the line.
pub(super) const MARKERS: usize = 21;

pub(super) fn friction_of(run: &Run) -> f64 {
    run.params
        .get("friction_deg")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
}

pub(super) fn subsample(points: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    crate::report::figure::subsample(points, MARKERS)
}

pub(super) fn column_points(run: &Run, y: &str) -> Vec<(f64, f64)> {
    match (run.series.column("time"), run.series.column(y)) {
        (Some(t), Some(v)) => t.into_iter().zip(v).collect(),
        _ => Vec::new(),
    }
}

pub(super) fn run_label(spec: &InclineSpec, phi: f64) -> String {
    format!("φ = {}° ({})", sig(phi, 4), spec.analytic(phi).regime().name())
}

/// Simulation (markers) against the analytic curve (line) of one series quantity, every run.
/// `text` is the figure's id, title and caption.
pub(super) fn time_figure(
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
pub(super) fn error_figure(spec: &InclineSpec, outcome: &Outcome, compliant: bool) -> Figure {
    let mut curves = Vec::new();
    for (k, run) in outcome.runs.iter().enumerate() {
        let phi = friction_of(run);
        let simulated: Vec<(f64, f64)> = column_points(run, "rotation")
            .into_iter()
            .filter(|&(t, _)| t > 0.0)
            .collect();
        let times: Vec<f64> = simulated.iter().map(|p| p.0).collect();
        let reference: Vec<f64> = if compliant {
            if let Some(motion) = spec.undamped_motion(phi) {
                match motion.samples(&times) {
                    Some(samples) => samples.iter().map(|s| s.rotation).collect(),
                    None => continue,
                }
            } else if let Some(model) = spec.compliant_release(phi) {
                times.iter().map(|&t| model.state(t).0).collect()
            } else {
                continue;
            }
        } else {
            let a = spec.analytic(phi);
            times.iter().map(|&t| a.rotation(t)).collect()
        };
        let points: Vec<(f64, f64)> = simulated
            .iter()
            .zip(&reference)
            .map(|(&(t, theta), r)| (t, (theta / r - 1.0).abs()))
            .collect();
        curves.push(Curve {
            label: run_label(spec, phi),
            colour: k,
            style: Style::Line,
            points,
            legend: true,
        });
    }
    let (id, title, caption) = if compliant && spec.undamped_release(0.0).is_some() {
        (
            "rotation-error-compliant",
            "Relative error of the accumulated rotation against the undamped contact's exact motion",
            "What is left once the undamped contact's own motion is accounted for (the normal force \
             oscillating between 0 and 2 M g cos β, the friction lagging its rising cap and slipping \
             near every touch): the integrator's error. The dashed level is the tolerance, applied \
             at the end of the run; in the first tens of milliseconds θ is still small (it grows as \
             t⁴ while the friction builds up with the normal force), so the same second-order error \
             is a larger fraction of it. Values of exactly zero are not drawn on the log axis.",
        )
    } else if compliant {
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
    if let (true, false, Some((tolerance, _, _))) = (compliant, curves.is_empty(), spec.undamped_tolerance())
    {
        curves.push(Curve {
            label: "tolerance (at the end)".into(),
            colour: outcome.runs.len(),
            style: Style::Dashed,
            points: vec![(0.0, tolerance), (spec.duration, tolerance)],
            legend: true,
        });
    }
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
pub(super) fn rotation_vs_friction(spec: &InclineSpec, outcome: &Outcome) -> Figure {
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
    let mut markers = vec![Marker::new(
        phi_l,
        match found {
            Some(s) => format!(
                "φ_L = {}°, found {} ± {}°",
                sig(phi_l, 5),
                sig(s.value, 5),
                sig(s.uncertainty.unwrap_or(0.0), 1)
            ),
            None => format!("φ_L = {}°", sig(phi_l, 5)),
        },
    )];
    if spec.shape == Shape::Disk {
        let seed = seed_eq_2_1_disk_limit(spec.angle()).to_degrees();
        markers.push(Marker::new(seed, format!("seed eq. (2.1): {}°", sig(seed, 4))));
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

/// θ(t_end) against φ for several codes: the analytic curve and each code's runs in its colour.
pub(super) fn compare(spec: &InclineSpec, codes: &[(String, Outcome)]) -> Vec<Figure> {
    let Some((_, first)) = codes.first() else {
        return Vec::new();
    };
    let mut fig = rotation_vs_friction(spec, first);
    fig.curves.retain(|c| c.colour == BLACK_INDEX);
    for (k, (code, outcome)) in codes.iter().enumerate() {
        let points: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter_map(|run| Some((friction_of(run), *run.series.column("rotation")?.last()?)))
            .collect();
        fig.curves.push(Curve {
            label: code.clone(),
            colour: k,
            style: Style::Markers,
            points,
            legend: true,
        });
    }
    fig.markers.truncate(1);
    fig.markers[0].label = format!(
        "φ_L = {}°",
        sig(spec.analytic(0.0).limiting_friction_angle().to_degrees(), 5)
    );
    fig.caption = "The seed's Figure 2.3 with every code: θ grows with tan φ while the body slides and is \
                   independent of φ once it rolls. Markers: each code's runs, one colour per code; a code's \
                   marker hidden under another's agrees with it within the marker's size."
        .into();
    fig.key = Vec::new();
    vec![fig]
}
