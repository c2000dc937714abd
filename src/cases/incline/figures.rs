//! The incline's figures: series against time, errors, and θ(t_end) against φ.

use serde_json::Value;

use super::InclineSpec;
use crate::analytic::incline::{seed_eq_2_1_disk_limit, Regime, Shape};
use crate::outcome::{Outcome, Run};
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::{percent, sci, sig};

/// At most this many markers per simulated curve: enough to read, few enough to see the line.
pub(super) const MARKERS: usize = 21;

pub(super) fn friction_of(run: &Run) -> f64 {
    run.params
        .get("friction_deg")
        .and_then(Value::as_f64)
        .unwrap_or(f64::NAN)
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
    let n = outcome.runs.len();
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
            points: crate::report::figure::stagger(&sim, MARKERS, k, n),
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
        key: vec!["lines: analytic, markers: simulation".into()],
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
        // Markers too: runs whose errors agree lie on each other, and their symbols still show.
        let markers = crate::report::figure::stagger(&points, 15, k, outcome.runs.len());
        curves.push(Curve {
            label: run_label(spec, phi),
            colour: k,
            style: Style::Line,
            points,
            legend: true,
        });
        curves.push(Curve {
            label: String::new(),
            colour: k,
            style: Style::Markers,
            points: markers,
            legend: false,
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
                  it rolls; the kink is at φ_L. Markers: the simulated runs, coloured and shaped as in the other figures."
            .into(),
        x: Axis::linear("friction angle φ", "deg"),
        y: Axis::linear("θ(t_end)", "rad"),
        curves,
        markers,
        key: vec!["markers: simulation".into()],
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

/// How far apart the curves of `runs` lie in `column`, relative to `scale`, over the samples from
/// `from` on (after the release itself): a sentence, empty for fewer than two runs.
pub(super) fn agreement(column: &str, scale: f64, runs: Vec<&Run>, from: f64) -> String {
    if runs.len() < 2 {
        return String::new();
    }
    let series: Vec<Vec<(f64, f64)>> = runs.iter().map(|r| column_points(r, column)).collect();
    let rows = series.iter().map(Vec::len).min().unwrap_or(0);
    let spread = (0..rows)
        .filter(|&k| series[0][k].0 >= from && series[0][k].0 > 0.0)
        .map(|k| {
            let (lo, hi) = series
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                    (lo.min(s[k].1), hi.max(s[k].1))
                });
            (hi - lo) / scale.abs()
        })
        .fold(0.0, f64::max);
    let after = if from > 0.0 {
        format!("from {} s on", sig(from, 3))
    } else {
        "after the release".to_string()
    };
    // Under a pixel of a figure some 400 px tall.
    let lie = if spread < 2e-3 { " lie on each other:" } else { "" };
    if spread == 0.0 {
        format!("The {} runs' curves{lie} {after} they are identical.", runs.len())
    } else {
        format!(
            "The {} runs' curves{lie} {after} they differ by at most {} of the value.",
            runs.len(),
            sci(spread)
        )
    }
}

/// The torque's caption, from the run: how soon each torque settles on its plateau and by how
/// much it overshoots on the way.
pub(super) fn torque_caption(spec: &InclineSpec, outcome: &Outcome) -> String {
    const BAND: f64 = 0.01;
    let mut settle: Vec<f64> = Vec::new();
    let mut overshoot: Option<(f64, f64)> = None;
    for run in &outcome.runs {
        let pts = column_points(run, "torque");
        let window: Vec<f64> = pts
            .iter()
            .filter(|p| p.0 >= spec.plateau_start)
            .map(|p| p.1)
            .collect();
        if window.is_empty() {
            continue;
        }
        let plateau = window.iter().sum::<f64>() / window.len() as f64;
        let outside = pts.iter().rposition(|p| (p.1 / plateau - 1.0).abs() > BAND);
        if let Some(t) = outside.and_then(|k| pts.get(k + 1)).map(|p| p.0) {
            settle.push(t);
        }
        let over = pts
            .iter()
            .map(|p| p.1 / plateau - 1.0)
            .fold(f64::NEG_INFINITY, f64::max);
        if overshoot.is_none_or(|(o, _)| over > o) {
            overshoot = Some((over, friction_of(run)));
        }
    }
    let lo = settle.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = settle.iter().copied().fold(0.0, f64::max);
    let overshoots = match overshoot {
        Some((o, phi)) if o > BAND => format!(
            ", after overshooting it by up to {} (φ = {}°)",
            percent(o),
            sig(phi, 4)
        ),
        _ => String::new(),
    };
    let settles = if settle.is_empty() {
        String::new()
    } else if lo == hi {
        format!(
            " Sampled every {} s, each stays within {} of its plateau from t = {} s on{overshoots}.",
            sig(spec.output_interval, 3),
            percent(BAND),
            sig(lo, 3)
        )
    } else {
        format!(
            " Sampled every {} s, each stays within {} of its plateau from t = {} s to {} s on, depending on the \
             run{overshoots}.",
            sig(spec.output_interval, 3),
            percent(BAND),
            sig(lo, 3),
            sig(hi, 3)
        )
    };
    format!(
        "The seed's Figure 2.2(a), positive in the sense of rolling downhill. From zero at the release each \
         torque rises to its plateau, its mean from {} s on.{settles} The next figure separates the runs whose \
         torques lie on each other.",
        sig(spec.plateau_start, 3),
    )
}

/// |τ / τ_analytic − 1| of every run against time on log axes: the start-up, squeezed into the
/// first samples of the torque figure, and the rolling runs, which share one analytic torque.
pub(super) fn torque_deviation(spec: &InclineSpec, outcome: &Outcome, unit: &str) -> Figure {
    const FLOOR: f64 = 1e-16;
    let mut curves = Vec::new();
    for (k, run) in outcome.runs.iter().enumerate() {
        let phi = friction_of(run);
        let a = spec.analytic(phi);
        let pts: Vec<(f64, f64)> = column_points(run, "torque")
            .into_iter()
            .filter(|p| p.0 > 0.0)
            .map(|(t, q)| (t, (q / a.torque() - 1.0).abs().max(FLOOR)))
            .collect();
        // Markers at log-spaced samples, so that runs drawn on each other still show their symbols.
        let n = pts.len();
        let shift = k as f64 / outcome.runs.len() as f64;
        let mut picks: Vec<usize> = (0..=12)
            .map(|j| ((n as f64).powf((j as f64 + shift) / 13.0) - 1.0).round() as usize)
            .filter(|&i| i < n)
            .collect();
        picks.dedup();
        curves.push(Curve {
            label: run_label(spec, phi),
            colour: k,
            style: Style::Line,
            points: pts.clone(),
            legend: true,
        });
        curves.push(Curve {
            label: String::new(),
            colour: k,
            style: Style::Markers,
            points: picks.iter().map(|&i| pts[i]).collect(),
            legend: false,
        });
    }
    let rolling: Vec<&Run> = outcome
        .runs
        .iter()
        .filter(|r| spec.analytic(friction_of(r)).regime() == Regime::Rolling)
        .collect();
    let rolling_torque = rolling
        .first()
        .map(|r| spec.analytic(friction_of(r)).torque())
        .unwrap_or(1.0);
    let shared = if rolling.len() > 1 {
        format!(
            " The rolling runs share one analytic torque. {}",
            agreement("torque", rolling_torque, rolling, spec.plateau_start)
                .replace("The ", "Their ")
                .replace("runs' curves", "curves")
        )
    } else {
        String::new()
    };
    Figure {
        id: "torque-deviation".into(),
        title: "Relative deviation of the torque from the analytic value".into(),
        caption: format!(
            "|τ / τ_analytic − 1| of each run (τ in {unit}) against time, log axes; values under {FLOOR:e} are drawn at \
             {FLOOR:e}.{shared}"
        ),
        x: Axis::log("time", "s"),
        y: Axis::log("|τ / τ_analytic − 1|", "1"),
        curves,
        markers: Vec::new(),
        key: vec!["markers: every run's samples, log-spaced".into()],
    }
}
