//! Judging an impact from its series alone (ours or another code's): the contact's start and end,
//! its peak, the velocities before and after, and the slip's end.

use crate::analytic::impact::{hertz_mindlin_restitution, ObliqueImpact};
use crate::check::Tolerance;
use crate::outcome::Run;

use super::*;
use crate::report::format::tol;

/// What a series shows of one impact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Measured {
    pub start: f64,
    pub end: f64,
    pub peak_force: f64,
    pub max_overlap: f64,
    /// (v_x, v_z, spin) of the first and the last sample.
    pub before: [f64; 3],
    pub after: [f64; 3],
}

impl Measured {
    pub fn duration(&self) -> f64 {
        self.end - self.start
    }

    /// −v_z after over v_z before.
    pub fn restitution(&self) -> f64 {
        -self.after[1] / self.before[1]
    }
}

struct Columns {
    t: Vec<f64>,
    overlap: Vec<f64>,
    force: Vec<f64>,
    vx: Vec<f64>,
    vz: Vec<f64>,
    spin: Vec<f64>,
}

fn columns_of(series: &Series) -> Result<Columns, String> {
    let get = |name: &str| {
        series
            .column(name)
            .ok_or_else(|| format!("the series has no `{name}` column"))
    };
    let c = Columns {
        t: get("time")?,
        overlap: get("overlap")?,
        force: get("normal_force")?,
        vx: get("velocity_x")?,
        vz: get("velocity_z")?,
        spin: get("spin")?,
    };
    if c.t.len() < 3 {
        return Err(format!(
            "the series has {} samples: an impact needs at least 3",
            c.t.len()
        ));
    }
    if [&c.t, &c.overlap, &c.force, &c.vx, &c.vz, &c.spin]
        .iter()
        .any(|col| col.iter().any(|v| !v.is_finite()))
    {
        return Err("the series holds a non-finite value".into());
    }
    Ok(c)
}

/// The vertex of the parabola through three samples around the largest, and its value.
fn refined_peak(t: &[f64], y: &[f64], i: usize) -> f64 {
    if i == 0 || i + 1 >= y.len() {
        return y[i];
    }
    let (y0, y1, y2) = (y[i - 1], y[i], y[i + 1]);
    let (h0, h1) = (t[i] - t[i - 1], t[i + 1] - t[i]);
    // The parabola through the three points, in t − t_i.
    let d0 = (y1 - y0) / h0;
    let d1 = (y2 - y1) / h1;
    let a = (d1 - d0) / (h0 + h1);
    let b = d0 + a * h0;
    if a >= 0.0 {
        return y1;
    }
    y1 - b * b / (4.0 * a)
}

/// Reads one impact from its series: the contact starts where the interpolated overlap turns
/// positive and ends where it returns to zero, or, where the force vanishes first (a dashpot whose
/// force is clamped at zero), where the force extrapolated from its last two positive samples does.
pub fn measure(series: &Series) -> Result<Measured, String> {
    measure_clamped(series, &|_| 0.0)
}

/// `measure` for a damped contact, whose force vanishes before its overlap does: `level(v)` is
/// the overlap at which the dashpot's pull at the separation speed v equals the spring's push (the
/// contact's end, when its force would turn tensile), zero for an elastic contact.
pub fn measure_clamped(series: &Series, level: &dyn Fn(f64) -> f64) -> Result<Measured, String> {
    let c = columns_of(series)?;
    let first = c
        .force
        .iter()
        .position(|&f| f > 0.0)
        .ok_or("the series never shows a positive normal force: no contact")?;
    let last = c.force.iter().rposition(|&f| f > 0.0).unwrap_or(first);
    if first == 0 {
        return Err("the series starts in contact: it must start before the sphere touches".into());
    }
    if last + 1 >= c.t.len() {
        return Err("the series ends in contact: it must go on until the sphere has left".into());
    }
    let crossing = |i: usize, j: usize, y: &[f64]| c.t[i] + (c.t[j] - c.t[i]) * (0.0 - y[i]) / (y[j] - y[i]);
    let start = if c.overlap[first - 1] <= 0.0 && c.overlap[first] > c.overlap[first - 1] {
        crossing(first - 1, first, &c.overlap)
    } else {
        c.t[first]
    };
    // The overlap's crossing of where the force vanishes: the overlap is smooth through it, where
    // the force of an elastic contact, ∝ δ^(3/2), is not.
    let end_level = level(c.vz[last + 1].abs());
    let above: Vec<f64> = c.overlap.iter().map(|d| d - end_level).collect();
    let end = if above[last + 1] <= 0.0 && above[last] > above[last + 1] {
        crossing(last, last + 1, &above)
    } else if last > first && c.force[last - 1] > c.force[last] {
        crossing(last - 1, last, &c.force).clamp(c.t[last], c.t[last + 1])
    } else {
        c.t[last + 1]
    };
    let argmax = |y: &[f64]| {
        (first..=last)
            .max_by(|&a, &b| y[a].total_cmp(&y[b]))
            .unwrap_or(first)
    };
    let n = c.t.len() - 1;
    Ok(Measured {
        start,
        end,
        peak_force: refined_peak(&c.t, &c.force, argmax(&c.force)),
        max_overlap: refined_peak(&c.t, &c.overlap, argmax(&c.overlap)),
        before: [c.vx[0], c.vz[0], c.spin[0]],
        after: [c.vx[n], c.vz[n], c.spin[n]],
    })
}

/// What a rolling series shows: when the slip v_x − r ω_y reaches zero, extrapolated from the last
/// two samples before it does (while it slides the slip falls linearly, and once it rolls the stuck
/// spring makes it ring about zero), and the last sample's speed and spin.
pub fn measure_rolling(series: &Series, radius: f64) -> Result<(f64, f64, f64), String> {
    let c = columns_of(series)?;
    let slip: Vec<f64> = c.vx.iter().zip(&c.spin).map(|(v, w)| v - radius * w).collect();
    if slip[0] <= 0.0 {
        return Err("the series starts without forward slip: the sphere must be launched sliding".into());
    }
    // Rolling: the slip within round-off of zero against the launch slip.
    let k = slip
        .iter()
        .position(|&s| s <= 1e-9 * slip[0])
        .ok_or("the slip never reaches zero: the sphere is still sliding at the series' end")?;
    if k < 2 {
        return Err(
            "the slip vanishes within two samples: the series is too coarse to see the sphere slide".into(),
        );
    }
    let (t0, t1, s0, s1) = (c.t[k - 2], c.t[k - 1], slip[k - 2], slip[k - 1]);
    let t = if s0 > s1 {
        (t1 + s1 * (t1 - t0) / (s0 - s1)).min(c.t[k])
    } else {
        c.t[k]
    };
    let n = c.t.len() - 1;
    Ok((t, c.vx[n], c.spin[n]))
}

/// The rows of a series up to `time` (all of them without a time column, which `measure` then
/// names).
fn until(series: &Series, time: f64) -> Series {
    let Some(t) = series.index("time") else {
        return series.clone();
    };
    Series {
        columns: series.columns.clone(),
        rows: series.rows.iter().take_while(|r| r[t] <= time).cloned().collect(),
    }
}

/// The apexes of a bouncing series after its first contact: each a local maximum of the height
/// z − r = −overlap in free flight, refined by the parabola through it and its neighbours (exact for
/// a flight under gravity alone).
pub fn measure_apexes(series: &Series) -> Result<Vec<(f64, f64)>, String> {
    let c = columns_of(series)?;
    let height: Vec<f64> = c.overlap.iter().map(|d| -d).collect();
    let first = c
        .force
        .iter()
        .position(|&f| f > 0.0)
        .ok_or("the series never shows a positive normal force: the sphere never lands")?;
    let mut apexes = Vec::new();
    for i in first.max(1)..c.t.len() - 1 {
        let free = c.force[i - 1] == 0.0 && c.force[i] == 0.0 && c.force[i + 1] == 0.0;
        if free && height[i] >= height[i - 1] && height[i] > height[i + 1] {
            apexes.push((c.t[i], refined_peak(&c.t, &height, i)));
        }
    }
    Ok(apexes)
}

/// The rigid-body rebound of an oblique run and whether the contact slides throughout it.
pub fn oblique_theory(spec: &ImpactSpec, run: &RunKind) -> Option<(ObliqueImpact, bool)> {
    let (vx, vz, spin, nominal) = match *run {
        RunKind::Oblique {
            incidence_deg,
            speed,
            nominal,
        } => {
            let (s, c) = incidence_deg.to_radians().sin_cos();
            (speed * s, speed * c, 0.0, nominal)
        }
        // The rebound's spin moves the contact point with +x; ω_y turns it the other way.
        RunKind::Spinning { spin, speed, nominal } => (0.0, speed, -spin, nominal),
        _ => return None,
    };
    let impact = ObliqueImpact {
        vx,
        vz,
        spin,
        radius: spec.radius(),
        restitution: hertz_mindlin_restitution(hertz::restitution_beta(nominal)),
        friction: spec.friction,
        inertia_factor: 0.4,
    };
    Some((impact, slides_throughout(spec, &impact)))
}

/// Margin on both conditions of gross sliding: a run this close to the transition may stick for a
/// few steps at its end.
pub const SLIDING_MARGIN: f64 = 1.05;

/// Whether a compliant contact slides for the whole impact: the rigid condition (the slip is not
/// used up, v_x > (1 + 1/k) μ (1 + e) v_z), and a spring that follows its rising cap from first
/// touch: the cap μ N grows at μ S_n δ̇ and an incremental spring at k_t v_x, so v_x > μ (S_n/k_t)
/// v_z = μ E*/(4 G*) v_z (a spring holding k_t ξ needs 2/3 of it).
pub fn slides_throughout(spec: &ImpactSpec, impact: &ObliqueImpact) -> bool {
    let (e, g) = spec.wall_moduli();
    let slip = (impact.vx + impact.spin * impact.radius).abs();
    let rigid =
        (1.0 + 1.0 / impact.inertia_factor) * impact.friction * (1.0 + impact.restitution) * impact.vz;
    let start_up = impact.friction * e / (4.0 * g) * impact.vz;
    slip > SLIDING_MARGIN * rigid && slip > SLIDING_MARGIN * start_up
}

/// What a dashpot whose force jumps to c v at first touch can cost the restitution: velocity Verlet
/// spreads the force over the half steps either side of the sample, an impulse error of up to
/// c v Δt/2, which moves the rebound by ζ ω Δt = π ζ Δt/T relative (T the undamped duration). The
/// Hertz–Mindlin dashpot rises as δ^{1/4} instead and stays below it. Zero for an undamped run.
pub fn dashpot_jump(spec: &ImpactSpec, run: &RunKind) -> f64 {
    let nominal = match *run {
        RunKind::Restitution { nominal, .. }
        | RunKind::Oblique { nominal, .. }
        | RunKind::Spinning { nominal, .. }
        | RunKind::Bounce { nominal }
        | RunKind::Rolling { nominal, .. } => nominal,
        RunKind::Normal { .. } => return 0.0,
    };
    std::f64::consts::PI * LinearImpact::damping_for(nominal) / spec.contact_steps
}

/// The analytic restitution of a run.
pub fn restitution_theory(spec: &ImpactSpec, run: &RunKind) -> f64 {
    match *run {
        RunKind::Normal { .. } => 1.0,
        RunKind::Restitution {
            law: DampingLaw::HertzMindlin,
            nominal,
            ..
        }
        | RunKind::Oblique { nominal, .. }
        | RunKind::Spinning { nominal, .. }
        | RunKind::Rolling { nominal, .. } => hertz_mindlin_restitution(hertz::restitution_beta(nominal)),
        RunKind::Restitution {
            law: DampingLaw::Linear,
            nominal,
            ..
        } => spec.linear_impact(nominal).clamped_restitution(),
        RunKind::Bounce { nominal } => {
            let l = LinearImpact {
                mass: 1.0,
                stiffness: 1.0,
                damping_ratio: LinearImpact::damping_for(nominal),
            };
            l.clamped_restitution()
        }
    }
}

/// The analytic contact duration of a normal or restitution run.
pub fn duration_theory(spec: &ImpactSpec, run: &RunKind) -> Option<f64> {
    match *run {
        RunKind::Normal { partner, speed } => Some(spec.hertz_impact(partner, speed).duration()),
        RunKind::Restitution {
            law: DampingLaw::HertzMindlin,
            nominal,
            speed,
        } => Some(spec.damped_hertz_duration(speed, nominal)),
        RunKind::Restitution {
            law: DampingLaw::Linear,
            nominal,
            ..
        } => Some(spec.linear_impact(nominal).clamped_duration()),
        _ => None,
    }
}

/// Every check of the case, run by run, from the series alone.
pub fn judge(spec: &ImpactSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let t = &spec.tolerances;
    let steps = spec.contact_steps;
    let mut checks = Vec::new();
    for run in &outcome.runs {
        let kind = RunKind::of(spec, &run.params)
            .ok_or_else(|| format!("run `{}` is not a run of this case", run.label))?;
        let params = run.params.clone();
        let compare = |q: &str, unit: &str, sim: f64, analytic: f64, value: f64, rule: String| {
            Check::compare(
                q,
                unit,
                params.clone(),
                sim,
                analytic,
                Tolerance::relative(value),
                rule,
            )
        };
        let why = |field: &str, value: f64, rule: &dyn Fn(f64) -> String| t.stated(field, value, rule);
        if let RunKind::Bounce { nominal } = kind {
            let bounce = spec
                .linear_bounce(nominal)
                .ok_or_else(|| at(run, "the case has no [bounce]".into()))?;
            let n = spec.bounce.as_ref().map_or(0, |b| b.bounces);
            let found = measure_apexes(&run.series).map_err(|e| at(run, e))?;
            if found.len() < n {
                return Err(at(
                    run,
                    format!(
                        "the series shows {} apexes after landing; the case judges {n}",
                        found.len()
                    ),
                ));
            }
            let jump = dashpot_jump(spec, &kind);
            // The first landing (DEM01): the deepest overlap of the first contact, read from the
            // series up to the first apex (a series may end in a later contact).
            let first = measure(&until(&run.series, found.first().map_or(f64::INFINITY, |a| a.0)))
                .map_err(|e| at(run, e))?;
            let value = t.peak + jump;
            checks.push(
                compare(
                    "max_overlap",
                    "m",
                    first.max_overlap,
                    bounce.first_max_overlap(),
                    value,
                    why("peak", t.peak, &|v| basis_peak(v, steps)),
                )
                .composed(&format!(
                    "{} plus π ζ Δt/T = {} = {}",
                    tol(t.peak),
                    tol(jump),
                    tol(value)
                )),
            );
            let rule = why("bounce", t.bounce, &basis_bounce);
            for (k, (apex, (_, height))) in bounce.apexes(n).iter().zip(found).enumerate() {
                let mut p = params.clone();
                p.insert("apex".into(), json!(k + 1));
                // Each contact's first-touch error on e, twice per apex (h ∝ e²), compounding.
                let term = 2.0 * (k + 1) as f64 * jump;
                let value = t.bounce + term;
                checks.push(
                    Check::compare(
                        "apex_height",
                        "m",
                        p,
                        height,
                        apex.height,
                        Tolerance::relative(value),
                        rule.clone(),
                    )
                    .composed(&format!(
                        "{} plus 2k π ζ Δt/T = {} at k = {} = {}",
                        tol(t.bounce),
                        tol(term),
                        k + 1,
                        tol(value)
                    )),
                );
            }
            continue;
        }
        if let Some(theory) = spec.slip_to_roll(&kind) {
            let (slip_time, v, w) = measure_rolling(&run.series, spec.radius()).map_err(|e| at(run, e))?;
            let rule = why("rolling", t.rolling, &basis_rolling);
            let rolling = theory.rolling_speed();
            checks.push(compare(
                "slip_time",
                "s",
                slip_time,
                theory.slip_time(),
                t.rolling,
                rule.clone(),
            ));
            checks.push(compare(
                "rolling_speed",
                "m/s",
                v,
                rolling,
                t.rolling,
                rule.clone(),
            ));
            checks.push(compare(
                "rolling_spin",
                "rad/s",
                w,
                rolling / spec.radius(),
                t.rolling,
                rule,
            ));
            continue;
        }
        let m = measure_clamped(&run.series, &|v| spec.end_overlap(&kind, v)).map_err(|e| at(run, e))?;
        let restitution_rule = why("restitution", t.restitution, &|v| basis_restitution(v, steps));
        let jump = dashpot_jump(spec, &kind);
        let check = compare(
            "restitution",
            "",
            m.restitution(),
            restitution_theory(spec, &kind),
            t.restitution + jump,
            restitution_rule,
        );
        checks.push(if jump > 0.0 {
            check.composed(&format!(
                "{} plus π ζ Δt/T = {} = {}",
                tol(t.restitution),
                tol(jump),
                tol(t.restitution + jump)
            ))
        } else {
            check
        });
        if let Some(duration) = duration_theory(spec, &kind) {
            let rule = why("duration", t.duration, &|v| basis_duration(v, steps));
            checks.push(compare(
                "contact_duration",
                "s",
                m.duration(),
                duration,
                t.duration,
                rule,
            ));
        }
        if let RunKind::Normal { partner, speed } = kind {
            let h = spec.hertz_impact(partner, speed);
            let rule = why("peak", t.peak, &|v| basis_peak(v, steps));
            checks.push(compare(
                "peak_force",
                "N",
                m.peak_force,
                h.peak_force(),
                t.peak,
                rule.clone(),
            ));
            checks.push(compare(
                "max_overlap",
                "m",
                m.max_overlap,
                h.max_overlap(),
                t.peak,
                rule,
            ));
        }
        if let Some((impact, true)) = oblique_theory(spec, &kind) {
            let rebound = impact.rebound();
            let lever = spec.oblique_lever();
            let rule = why("tangential", t.tangential, &|v| basis_tangential(v, lever));
            checks.push(compare(
                "tangential_velocity",
                "m/s",
                m.after[0],
                rebound.vx,
                t.tangential,
                rule.clone(),
            ));
            // The rebound's spin moves the contact point with +x; ω_y turns it the other way.
            checks.push(compare(
                "spin",
                "rad/s",
                m.after[2],
                -rebound.spin,
                t.tangential,
                rule,
            ));
        }
    }
    Ok(checks)
}

fn at(run: &Run, e: String) -> String {
    format!("run `{}`: {e}", run.label)
}
