//! What the impact case shows in the report: a figure per family, its tables and narrative values.

use std::collections::BTreeMap;

use serde_json::{json, Value};

use super::judge::{measure, oblique_theory, restitution_theory};
use super::*;
use crate::analytic::impact::{
    hertz_mindlin_restitution, scaled_hertz_impact, ObliqueImpact, HERTZ_DURATION_INTEGRAL,
};
use crate::outcome::Run;
use crate::report::figure::{Axis, Curve, Figure, Marker, Style, BLACK_INDEX};
use crate::report::format::{sci, sig};
use crate::report::{row, Table};

fn kind_of(spec: &ImpactSpec, run: &Run) -> Option<RunKind> {
    RunKind::of(spec, &run.params)
}

fn line(label: &str, colour: usize, style: Style, points: Vec<(f64, f64)>) -> Curve {
    Curve {
        label: label.into(),
        colour,
        style,
        points,
        legend: !label.is_empty(),
    }
}

/// F/F_max against t/T for the elastic runs, on Hertz's curve.
fn force_time(spec: &ImpactSpec, outcome: &Outcome) -> Option<Figure> {
    let elastic = scaled_hertz_impact(0.0, 1e-3);
    let total = 2.0 * HERTZ_DURATION_INTEGRAL;
    let mut curves = vec![line(
        "Hertz",
        BLACK_INDEX,
        Style::Line,
        elastic.curve.iter().map(|&(s, _, f)| (s / total, f)).collect(),
    )];
    for (k, run) in outcome.runs.iter().enumerate() {
        let Some(RunKind::Normal { partner, speed }) = kind_of(spec, run) else {
            continue;
        };
        let (Ok(m), Some(t), Some(f)) = (
            measure(&run.series),
            run.series.column("time"),
            run.series.column("normal_force"),
        ) else {
            continue;
        };
        let h = spec.hertz_impact(partner, speed);
        let points: Vec<(f64, f64)> = t
            .iter()
            .zip(&f)
            .filter(|(_, f)| **f > 0.0)
            .map(|(t, f)| ((t - m.start) / h.duration(), f / h.peak_force()))
            .collect();
        curves.push(line(
            &format!("{}, {} m/s", partner.name(), sig(speed, 3)),
            k,
            Style::Markers,
            crate::report::figure::stagger(&points, 25, curves.len(), outcome.runs.len()),
        ));
    }
    (curves.len() > 1).then(|| Figure {
        id: "force-time".into(),
        title: "Normal force of the elastic impacts, scaled".into(),
        caption: "Scaled by the Hertz contact duration T and peak force, every elastic impact lies on one curve: the sphere on the wall and the two spheres, at every speed. The simulated force is sampled at every step.".into(),
        x: Axis::linear("t / T", ""),
        y: Axis::linear("F / F_max", ""),
        curves,
        markers: Vec::new(),
        key: vec!["line: Hertz (1881), markers: simulation".into()],
    })
}

/// Contact duration against impact speed, log–log.
fn duration_speed(spec: &ImpactSpec, outcome: &Outcome) -> Option<Figure> {
    let n = spec.normal.as_ref()?;
    let (lo, hi) = n
        .speeds
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &v| (a.min(v), b.max(v)));
    let mut curves = Vec::new();
    for (k, &partner) in n.partners.iter().enumerate() {
        let points = (0..=40)
            .map(|i| {
                let v = lo * 0.8 * (hi * 1.25 / (lo * 0.8)).powf(i as f64 / 40.0);
                (v, spec.hertz_impact(partner, v).duration())
            })
            .collect();
        curves.push(line(
            &format!("Hertz, {}", partner.name()),
            k,
            Style::Line,
            points,
        ));
        let sim: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter_map(|run| match kind_of(spec, run) {
                Some(RunKind::Normal { partner: p, speed }) if p == partner => {
                    measure(&run.series).ok().map(|m| (speed, m.duration()))
                }
                _ => None,
            })
            .collect();
        curves.push(line("", k, Style::Markers, sim));
    }
    Some(Figure {
        id: "duration-speed".into(),
        title: "Contact duration against impact speed".into(),
        caption: "T = 2.94 δ_max/v ∝ v^(−1/5). Two spheres of one material meet with m* = m/2 and R* = r/2; against a rigid wall the sphere has m* = m, R* = r and the wall's E*.".into(),
        x: Axis::log("approach speed v", "m/s"),
        y: Axis::log("contact duration T", "s"),
        curves,
        markers: Vec::new(),
        key: vec!["lines: Hertz, markers: simulation".into()],
    })
}

/// Actual against nominal restitution, both laws.
fn restitution_map(spec: &ImpactSpec, outcome: &Outcome) -> Option<Figure> {
    let r = spec.restitution.as_ref()?;
    let grid: Vec<f64> = (0..=60).map(|i| 0.05 + 0.95 * i as f64 / 60.0).collect();
    let mut curves = vec![
        line(
            "clamped dashpot (both laws, exact)",
            BLACK_INDEX,
            Style::Line,
            grid.iter()
                .map(|&e| (e, hertz_mindlin_restitution(hertz::restitution_beta(e))))
                .collect(),
        ),
        line(
            "nominal (a force allowed to pull)",
            11,
            Style::Dashed,
            grid.iter().map(|&e| (e, e)).collect(),
        ),
    ];
    for (k, &law) in r.laws.iter().enumerate() {
        let sim: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter_map(|run| match kind_of(spec, run) {
                Some(RunKind::Restitution { law: l, nominal, .. }) if l == law => {
                    measure(&run.series).ok().map(|m| (nominal, m.restitution()))
                }
                _ => None,
            })
            .collect();
        curves.push(line(
            &format!("simulated, {}", law.name()),
            k,
            Style::Markers,
            sim,
        ));
    }
    Some(Figure {
        id: "restitution-map".into(),
        title: "Restitution against its nominal value".into(),
        caption: format!(
            "Each law's dashpot is set for a nominal e; the contact force is clamped at zero, so the sphere leaves while the spring is still compressed and rebounds faster than nominal: {} at a nominal 0.5, {} at 0.1. The Hertz–Mindlin dashpot gives exactly the linear one's value (see the derivation).",
            sig(hertz_mindlin_restitution(hertz::restitution_beta(0.5)), 4),
            sig(hertz_mindlin_restitution(hertz::restitution_beta(0.1)), 4),
        ),
        x: Axis::linear("nominal restitution", ""),
        y: Axis::linear("restitution", ""),
        curves,
        markers: Vec::new(),
        key: vec!["markers: simulation at the family's speed".into()],
    })
}

/// The rigid rebound of an oblique impact at `incidence_deg` (for the theory's curves).
fn rigid(spec: &ImpactSpec, o: &ObliqueFamily, incidence_deg: f64) -> (ObliqueImpact, bool) {
    let run = RunKind::Oblique {
        incidence_deg,
        speed: o.speed,
        nominal: o.restitution,
    };
    oblique_theory(spec, &run).unwrap_or_else(|| unreachable!())
}

/// One oblique quantity against incidence.
fn oblique_figure(
    spec: &ImpactSpec,
    outcome: &Outcome,
    text: [&str; 3],
    y: Axis,
    quantity: impl Fn(&ObliqueImpact, [f64; 3]) -> f64,
) -> Option<Figure> {
    let o = spec.oblique.as_ref()?;
    let theory = |a: f64| {
        let (impact, _) = rigid(spec, o, a);
        let r = impact.rebound();
        quantity(&impact, [r.vx, r.vz, -r.spin])
    };
    let grid: Vec<f64> = (1..=89).map(|a| a as f64).collect();
    let (sliding, sticking): (Vec<f64>, Vec<f64>) = grid
        .iter()
        .partition(|&&a| rigid(spec, o, a).0.slides_throughout());
    let mut curves = vec![
        line(
            "rigid body, sticking",
            0,
            Style::Dashed,
            sticking.iter().map(|&a| (a, theory(a))).collect(),
        ),
        line(
            "rigid body, gross sliding",
            0,
            Style::Line,
            sliding.iter().map(|&a| (a, theory(a))).collect(),
        ),
    ];
    let (mut checked, mut shown) = (Vec::new(), Vec::new());
    for run in &outcome.runs {
        let Some(kind @ RunKind::Oblique { incidence_deg, .. }) = kind_of(spec, run) else {
            continue;
        };
        let (Ok(m), Some((impact, slides))) = (measure(&run.series), oblique_theory(spec, &kind)) else {
            continue;
        };
        let point = (incidence_deg, quantity(&impact, m.after));
        if slides {
            checked.push(point);
        } else {
            shown.push(point);
        }
    }
    curves.push(line(
        "simulated, checked (gross sliding)",
        1,
        Style::Markers,
        checked,
    ));
    curves.push(line("simulated, not checked", 2, Style::Markers, shown));
    // Where the rigid theory's regimes meet.
    let threshold = grid
        .iter()
        .copied()
        .find(|&a| rigid(spec, o, a).0.slides_throughout())
        .map(|a| {
            let (impact, _) = rigid(spec, o, a);
            let ratio = 3.5 * impact.friction * (1.0 + impact.restitution);
            ratio.atan().to_degrees()
        });
    let [id, title, caption] = text;
    Some(Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        x: Axis::linear("incidence from the normal", "deg"),
        y,
        curves,
        markers: threshold
            .map(|t| vec![Marker::new(t, format!("gross sliding from {}°", sig(t, 3)))])
            .unwrap_or_default(),
        key: vec!["lines: rigid-body impulse theory".into()],
    })
}

/// One quantity of the spinning impacts against the spin before.
fn spinning_figure(
    spec: &ImpactSpec,
    outcome: &Outcome,
    text: [&str; 3],
    y: Axis,
    quantity: impl Fn([f64; 3]) -> f64,
) -> Option<Figure> {
    let f = spec.spinning.as_ref()?;
    let at = |spin: f64| {
        oblique_theory(
            spec,
            &RunKind::Spinning {
                spin,
                speed: f.speed,
                nominal: f.restitution,
            },
        )
        .unwrap_or_else(|| unreachable!())
    };
    let (lo, hi) = f
        .spins
        .iter()
        .fold((0.0f64, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
    let grid: Vec<f64> = (0..=200).map(|i| lo + (hi - lo) * i as f64 / 200.0).collect();
    let theory = |w: f64| {
        let r = at(w).0.rebound();
        quantity([r.vx, r.vz, -r.spin])
    };
    let (sliding, sticking): (Vec<f64>, Vec<f64>) = grid.iter().partition(|&&w| at(w).0.slides_throughout());
    // Gross sliding on either side of the sticking band: one line each.
    let (backward, forward): (Vec<f64>, Vec<f64>) = sliding.iter().partition(|&&w| w < 0.0);
    let mut curves = vec![
        line(
            "rigid body, sticking",
            0,
            Style::Dashed,
            sticking.iter().map(|&w| (w, theory(w))).collect(),
        ),
        line(
            "rigid body, gross sliding",
            0,
            Style::Line,
            forward.iter().map(|&w| (w, theory(w))).collect(),
        ),
        line(
            "",
            0,
            Style::Line,
            backward.iter().map(|&w| (w, theory(w))).collect(),
        ),
    ];
    let (mut checked, mut shown) = (Vec::new(), Vec::new());
    for run in &outcome.runs {
        let Some(kind @ RunKind::Spinning { spin, .. }) = kind_of(spec, run) else {
            continue;
        };
        let (Ok(m), Some((_, slides))) = (measure(&run.series), oblique_theory(spec, &kind)) else {
            continue;
        };
        if slides {
            checked.push((spin, quantity(m.after)));
        } else {
            shown.push((spin, quantity(m.after)));
        }
    }
    curves.push(line(
        "simulated, checked (gross sliding)",
        1,
        Style::Markers,
        checked,
    ));
    curves.push(line("simulated, not checked", 2, Style::Markers, shown));
    let [id, title, caption] = text;
    Some(Figure {
        id: id.into(),
        title: title.into(),
        caption: caption.into(),
        x: Axis::linear("spin before ω_y", "rad/s"),
        y,
        curves,
        markers: Vec::new(),
        key: vec!["lines: rigid-body impulse theory".into()],
    })
}

/// Apex heights against the bounce number, log scale.
fn bounce_figure(spec: &ImpactSpec, outcome: &Outcome) -> Option<Figure> {
    let b = spec.bounce.as_ref()?;
    let mut curves = Vec::new();
    for (k, &nominal) in b.nominal.iter().enumerate() {
        let bounce = spec.linear_bounce(nominal)?;
        let exact: Vec<(f64, f64)> = bounce
            .apexes(b.bounces)
            .iter()
            .enumerate()
            .map(|(i, a)| ((i + 1) as f64, a.height))
            .collect();
        let e = LinearImpact {
            mass: 1.0,
            stiffness: 1.0,
            damping_ratio: bounce.damping_ratio,
        }
        .clamped_restitution();
        let simple: Vec<(f64, f64)> = (0..=b.bounces)
            .map(|i| (i as f64, b.height * e.powi(2 * i as i32)))
            .collect();
        curves.push(line(
            &format!("exact, nominal e = {}", sig(nominal, 3)),
            k,
            Style::Line,
            exact,
        ));
        curves.push(line(
            &format!("h₀ e_c^(2k), e_c = {}", sig(e, 4)),
            k,
            Style::Dashed,
            simple,
        ));
        let sim: Vec<(f64, f64)> = outcome
            .runs
            .iter()
            .filter(|r| kind_of(spec, r) == Some(RunKind::Bounce { nominal }))
            .filter_map(|r| super::judge::measure_apexes(&r.series).ok())
            .flat_map(|apexes| {
                apexes
                    .into_iter()
                    .take(b.bounces)
                    .enumerate()
                    .map(|(i, (_, h))| ((i + 1) as f64, h))
                    .collect::<Vec<_>>()
            })
            .collect();
        curves.push(line("", k, Style::Markers, sim));
    }
    Some(Figure {
        id: "bounce".into(),
        title: "Apex heights of a sphere bouncing on a linear spring and dashpot".into(),
        caption: format!(
            "Dropped from {} m (lowest point above the wall). The clamped dashpot sets e_c above the nominal value; gravity during each contact lowers the apex a little further, which the exact solution keeps and h₀ e_c^(2k) does not.",
            sig(b.height, 3)
        ),
        x: Axis::linear("bounce k", ""),
        y: Axis::log("apex height above touching", "m"),
        curves,
        markers: Vec::new(),
        key: vec!["markers: simulation".into()],
    })
}

/// Slip velocity and speed against time for the rolling runs.
fn rolling_figure(spec: &ImpactSpec, outcome: &Outcome) -> Option<Figure> {
    let r = spec.rolling.as_ref()?;
    let mut curves = Vec::new();
    let radius = spec.radius();
    for (k, run) in outcome.runs.iter().enumerate() {
        let Some(kind @ RunKind::Rolling { speed, gravity, .. }) = kind_of(spec, run) else {
            continue;
        };
        let Some(theory) = spec.slip_to_roll(&kind) else {
            continue;
        };
        let (Some(t), Some(v), Some(w)) = (
            run.series.column("time"),
            run.series.column("velocity_x"),
            run.series.column("spin"),
        ) else {
            continue;
        };
        // Straight lines back from the end of the slip, exact once the spring has reached the
        // cap (its start-up, a small part of the slide, is left out of the drawing).
        let (ts, rolling, a) = (
            theory.slip_time(),
            theory.rolling_speed(),
            spec.friction * gravity,
        );
        let u = |t: f64| {
            if t < ts {
                (rolling + a * (ts - t)).min(speed)
            } else {
                rolling
            }
        };
        let rw = |t: f64| {
            if t < ts {
                (rolling - 2.5 * a * (ts - t)).max(0.0)
            } else {
                rolling
            }
        };
        // A soft sphere rolls on for 50 resting periods after a short slide (what settles its
        // spring): drawn to 3 t_s, the slide stays visible.
        let shown = t
            .iter()
            .take_while(|&&t| t <= 3.0 * ts)
            .count()
            .max(2)
            .min(t.len());
        let t = &t[..shown];
        curves.push(line(
            &format!("v, {} m/s", sig(speed, 3)),
            2 * k % 12,
            Style::Line,
            t.iter().map(|&t| (t, u(t))).collect(),
        ));
        curves.push(line(
            &format!("r ω, {} m/s", sig(speed, 3)),
            (2 * k + 1) % 12,
            Style::Dashed,
            t.iter().map(|&t| (t, rw(t))).collect(),
        ));
        let pv: Vec<(f64, f64)> = t.iter().copied().zip(v.iter().copied()).collect();
        let pw: Vec<(f64, f64)> = t.iter().copied().zip(w.iter().map(|w| w * radius)).collect();
        curves.push(line(
            "",
            2 * k % 12,
            Style::Markers,
            crate::report::figure::subsample(pv, 21),
        ));
        curves.push(line(
            "",
            (2 * k + 1) % 12,
            Style::Markers,
            crate::report::figure::subsample(pw, 21),
        ));
    }
    (!curves.is_empty()).then(|| Figure {
        id: "slip-to-roll".into(),
        title: "A sphere launched sliding: speed and spin until it rolls".into(),
        caption: format!(
            "Friction μ M g slows the centre at μ g and spins the sphere up at (5/2) μ g / r until v = r ω, after t_s (2 v₀ / (7 μ g) plus the tangential spring's start-up; the lines run back from the end of the slip), at 5/7 of the launch speed (g = {} m/s²); each run is drawn to 3 t_s at most.",
            sig(r.gravity, 4)
        ),
        x: Axis::linear("time", "s"),
        y: Axis::linear("speed", "m/s"),
        curves,
        markers: Vec::new(),
        key: vec!["lines: analytic, markers: simulation".into()],
    })
}

fn tables(spec: &ImpactSpec, outcome: &Outcome) -> BTreeMap<String, Table> {
    let p = &outcome.parameters;
    let num = |k: &str| p.get(k).and_then(Value::as_f64).unwrap_or(f64::NAN);
    let source = &spec.common.reference;
    let rows = vec![
        row(&["Diameter", "2r", &sig(spec.diameter, 6), "m", source]),
        row(&["Density", r"\rho", &sig(spec.density, 6), "kg/m³", source]),
        row(&["Mass", "M", &sig(num("mass_kg"), 6), "kg", "derived"]),
        row(&[
            "Moment of inertia",
            r"I = \tfrac25 M r^2",
            &sig(num("inertia_kg_m2"), 6),
            "kg m²",
            "derived",
        ]),
        row(&["Young's modulus", "E", &sig(spec.youngs_modulus, 6), "Pa", source]),
        row(&["Poisson's ratio", r"\nu", &sig(spec.poisson_ratio, 6), "", source]),
        row(&["Friction coefficient", r"\mu", &sig(spec.friction, 6), "", source]),
        row(&[
            &format!("Effective modulus, sphere on the wall ({})", spec.wall.name()),
            "E^*_w",
            &sig(num("wall_e_star_pa"), 6),
            "Pa",
            "derived",
        ]),
        row(&[
            "Effective shear modulus, sphere on the wall",
            "G^*_w",
            &sig(num("wall_g_star_pa"), 6),
            "Pa",
            "derived",
        ]),
        row(&[
            "Effective modulus, two spheres",
            "E^*",
            &sig(num("pair_e_star_pa"), 6),
            "Pa",
            "derived",
        ]),
        row(&[
            "Effective shear modulus, two spheres",
            "G^*",
            &sig(num("pair_g_star_pa"), 6),
            "Pa",
            "derived",
        ]),
    ];
    let mut numerics = vec![row(&[
        "Steps per contact duration",
        r"T/\Delta t",
        &sig(spec.contact_steps, 6),
        "",
        "case file",
    ])];
    let steps: Vec<f64> = outcome
        .runs
        .iter()
        .filter_map(|r| r.summary.get("timestep_s").and_then(Value::as_f64))
        .collect();
    if let (Some(lo), Some(hi)) = (
        steps.iter().copied().reduce(f64::min),
        steps.iter().copied().reduce(f64::max),
    ) {
        numerics.push(row(&[
            "Time steps of the runs",
            r"\Delta t",
            &format!("{} … {}", sci(lo), sci(hi)),
            "s",
            "derived",
        ]));
    }
    if spec.rolling.is_some() {
        numerics.push(row(&[
            "Rolling runs: steps per normal period at rest",
            r"2\pi\sqrt{M/S_n}/\Delta t",
            &sig(spec.contact_steps * super::simulate::ROLLING_STEP_FRACTION, 4),
            "",
            "derived",
        ]));
    }
    let header: Vec<String> = ["Quantity", "Symbol", "Value", "Unit", "Source"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    BTreeMap::from([
        (
            "parameters".to_string(),
            Table {
                caption: "Material and sphere".into(),
                header: header.clone(),
                rows,
                math_columns: vec![1],
            },
        ),
        (
            "numerics".to_string(),
            Table {
                caption: "Numerics".into(),
                header,
                rows: numerics,
                math_columns: vec![1],
            },
        ),
    ])
}

pub fn present(spec: &ImpactSpec, outcome: &Outcome, checks: &[Check]) -> Presentation {
    let mut bases = crate::report::bases(checks);
    crate::cases::common::unlisted_reasons(&spec.tolerances, &mut bases);
    let mut figures: Vec<Figure> = [
        force_time(spec, outcome),
        duration_speed(spec, outcome),
        restitution_map(spec, outcome),
    ]
    .into_iter()
    .flatten()
    .collect();
    figures.extend(oblique_figure(
        spec,
        outcome,
        [
            "oblique-angle",
            "Rebound angle of an oblique impact",
            "Chung & Ooi's test 4 as they draw it: the centre's rebound angle from the normal, tan θ' = v_x'/v_z', against the incidence. In gross sliding tan θ' = (tan θ − μ (1 + e))/e; where the rigid sphere leaves rolling, (5/7) tan θ / e. The marker is where the two meet.",
        ],
        Axis::linear("rebound angle θ'", "deg"),
        |_, after| (after[0] / after[1].abs()).atan().to_degrees(),
    ));
    figures.extend(oblique_figure(
        spec,
        outcome,
        [
            "oblique-spin",
            "Spin after an oblique impact",
            "Chung & Ooi's test 4: the spin the friction impulse leaves, μ (1 + e) M v_z r / I in gross sliding. At steeper incidence the rigid theory lets the contact point stop slipping and leave rolling; a compliant tangential spring instead stores and returns part of that impulse, so codes differ from the rigid line there (Maw, Barber & Fawcett 1976), and those runs are shown, not checked.",
        ],
        Axis::linear("spin after ω_y", "rad/s"),
        |_, after| after[2],
    ));
    figures.extend(oblique_figure(
        spec,
        outcome,
        [
            "oblique-tangential",
            "Tangential restitution of an oblique impact",
            "v_x after / v_x before: 1 − μ (1 + e) v_z / v_x in gross sliding, 5/7 where the rigid sphere leaves rolling.",
        ],
        Axis::linear("tangential restitution", ""),
        |impact, after| after[0] / impact.vx,
    ));
    figures.extend(spinning_figure(
        spec,
        outcome,
        [
            "spinning-velocity",
            "Tangential velocity after a spinning sphere's normal impact",
            "A sphere spinning about y hits the wall normally: in gross sliding the friction impulse μ (1 + e) M v_z throws it sideways at v_x' = ±μ (1 + e) v_z, whatever its spin; a slower spin stops slipping first and leaves rolling at v_x' = r ω₀ k/(1 + k) (rigid body).",
        ],
        Axis::linear("v_x after", "m/s"),
        |after| after[0],
    ));
    figures.extend(spinning_figure(
        spec,
        outcome,
        [
            "spinning-spin",
            "Spin after a spinning sphere's normal impact",
            "ω_y' = ω₀ ∓ (5/2) μ (1 + e) v_z / r in gross sliding.",
        ],
        Axis::linear("spin after ω_y", "rad/s"),
        |after| after[2],
    ));
    figures.extend(bounce_figure(spec, outcome));
    figures.extend(rolling_figure(spec, outcome));
    let sticking: Vec<String> = outcome
        .runs
        .iter()
        .filter_map(|run| {
            let kind = kind_of(spec, run)?;
            let (impact, slides) = oblique_theory(spec, &kind)?;
            (!slides && impact.vx > 0.0)
                .then(|| format!("{}°", sig(impact.vx.atan2(impact.vz).to_degrees(), 3)))
        })
        .collect();
    let (we, wg) = spec.wall_moduli();
    let e50 = hertz_mindlin_restitution(hertz::restitution_beta(0.5));
    let context = json!({
        "families": {
            "normal": spec.normal.is_some(),
            "restitution": spec.restitution.is_some(),
            "oblique": spec.oblique.is_some(),
            "spinning": spec.spinning.is_some(),
            "bounce": spec.bounce.is_some(),
            "rolling": spec.rolling.is_some(),
        },
        "wall": spec.wall.name(),
        "n_runs": outcome.runs.len(),
        "speeds": spec.normal.as_ref().map(|n| n.speeds.iter().map(|v| sig(*v, 3)).collect::<Vec<_>>().join(", ")).unwrap_or_default(),
        "nominal": spec.restitution.as_ref().map(|r| r.nominal.iter().map(|v| sig(*v, 3)).collect::<Vec<_>>().join(", ")).unwrap_or_default(),
        "restitution_speed": spec.restitution.as_ref().map(|r| sig(r.speed, 3)).unwrap_or_default(),
        "linear_stiffness": spec.restitution.as_ref().and_then(|r| r.linear_stiffness).map(|k| sig(k, 3)).unwrap_or_default(),
        "oblique_speed": spec.oblique.as_ref().map(|o| sig(o.speed, 3)).unwrap_or_default(),
        "oblique_e": spec.oblique.as_ref().map(|o| sig(o.restitution, 3)).unwrap_or_default(),
        "oblique_e_actual": spec.oblique.as_ref().map(|o| sig(restitution_theory(spec, &RunKind::Oblique { incidence_deg: 0.0, speed: o.speed, nominal: o.restitution }), 5)).unwrap_or_default(),
        "not_checked": sticking.join(", "),
        "start_up_ratio": sig(spec.friction * we / (4.0 * wg), 3),
        "margin": sig(super::judge::SLIDING_MARGIN, 3),
        "e50": sig(e50, 4),
        "spinning_speed": spec.spinning.as_ref().map(|f| sig(f.speed, 3)).unwrap_or_default(),
        "spinning_spins": spec.spinning.as_ref().map(|f| f.spins.iter().map(|w| sig(*w, 4)).collect::<Vec<_>>().join(", ")).unwrap_or_default(),
        "spinning_threshold": spec.spinning.as_ref().map(|f| {
            let e = restitution_theory(spec, &RunKind::Spinning { spin: 0.0, speed: f.speed, nominal: f.restitution });
            sig(3.5 * spec.friction * (1.0 + e) * f.speed / spec.radius(), 4)
        }).unwrap_or_default(),
        "bounce_height": spec.bounce.as_ref().map(|b| sig(b.height, 3)).unwrap_or_default(),
        "bounce_nominal": spec.bounce.as_ref().map(|b| b.nominal.iter().map(|v| sig(*v, 3)).collect::<Vec<_>>().join(", ")).unwrap_or_default(),
        "bounce_stiffness": spec.bounce.as_ref().map(|b| sig(b.linear_stiffness, 3)).unwrap_or_default(),
        "bounces": spec.bounce.as_ref().map_or(0, |b| b.bounces),
        "rolling_speeds": spec.rolling.as_ref().map(|r| r.speeds.iter().map(|v| sig(*v, 3)).collect::<Vec<_>>().join(", ")).unwrap_or_default(),
        "rolling_e": spec.rolling.as_ref().map(|r| sig(r.restitution, 3)).unwrap_or_default(),
        "bases": bases,
        "notes": spec.notes.iter().map(|(k, v)| json!({"key": k, "text": v})).collect::<Vec<_>>(),
    });
    Presentation {
        template: super::TEMPLATE,
        symbols: BTreeMap::from([
            ("speed_m_s", ("v", " m/s")),
            ("incidence_deg", ("θ", "°")),
            ("spin_rad_s", ("ω₀", " rad/s")),
            ("apex", ("k", "")),
            ("nominal_restitution", ("e_nominal", "")),
        ]),
        schematic: String::new(),
        figures,
        tables: tables(spec, outcome),
        quantities: BTreeMap::from([
            (
                "restitution".to_string(),
                "the rebound's normal restitution".to_string(),
            ),
            ("contact_duration".to_string(), "the contact duration".to_string()),
            ("peak_force".to_string(), "the peak normal force".to_string()),
            ("max_overlap".to_string(), "the largest overlap".to_string()),
            (
                "tangential_velocity".to_string(),
                "the tangential velocity after the impact".to_string(),
            ),
            ("spin".to_string(), "the spin after the impact".to_string()),
            ("slip_time".to_string(), "the time the sphere slides".to_string()),
            ("rolling_speed".to_string(), "the rolling speed".to_string()),
            ("rolling_spin".to_string(), "the rolling spin".to_string()),
            (
                "apex_height".to_string(),
                "the apex height of a bounce".to_string(),
            ),
        ]),
        context,
    }
}
