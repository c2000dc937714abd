//! Judging an incline outcome against the rigid-body solution, from its series and scalars alone.

use super::*;
use crate::report::format::{percent, sci, sig};

/// The parameters and numerics the report states, with units in the names' documentation.
pub fn parameters(spec: &InclineSpec) -> Params {
    let (mass, inertia) = spec.mass_inertia();
    let overlap = with_law(spec, 0.0, InitialOverlap);
    let mut p = Params::new();
    let mut put = |k: &str, v: Value| {
        p.insert(k.into(), v);
    };
    put("shape", json!(spec.shape.name()));
    put("radius_m", json!(spec.radius()));
    put("density_kg_m3", json!(spec.density));
    put("mass_kg", json!(mass));
    put("inertia_kg_m2", json!(inertia));
    put("angle_deg", json!(spec.angle_deg));
    put("friction_deg", json!(spec.friction_deg));
    put("duration_s", json!(spec.duration));
    put("gravity_m_s2", json!(spec.gravity));
    put(
        "contact",
        serde_json::to_value(contact_json(&spec.contact)).unwrap_or(Value::Null),
    );
    put("initial_state", json!(spec.initial_state.name()));
    put("initial_overlap_m", json!(overlap));
    put("timestep_s", json!(spec.timestep));
    put("timestep_given_as", json!(spec.timestep_given_as));
    put("rayleigh_step_s", json!(spec.rayleigh_step));
    put(
        "timestep_over_rayleigh",
        json!(spec.rayleigh_step.map(|r| spec.timestep / r)),
    );
    put("stability_limit_s", json!(spec.step_limit.dt));
    put("stability_limit_mode", json!(spec.step_limit.mode));
    put("timestep_over_limit", json!(spec.timestep / spec.step_limit.dt));
    put("steps_per_run", json!(spec.steps()));
    put("output_interval_s", json!(spec.output_interval));
    put("plateau_start_s", json!(spec.plateau_start));
    put(
        "integrator",
        json!("velocity Verlet; rotation accumulated by the midpoint rule"),
    );
    put(
        "limiting_friction_deg",
        json!(limiting_friction_angle(spec.shape, spec.angle()).to_degrees()),
    );
    if spec.shape == Shape::Disk {
        put(
            "seed_eq_2_1_limit_deg",
            json!(seed_eq_2_1_disk_limit(spec.angle()).to_degrees()),
        );
    }
    put("notes", json!(spec.notes));
    p
}

fn contact_json(contact: &ContactSpec) -> Value {
    match *contact {
        ContactSpec::HertzMindlin {
            youngs_modulus,
            poisson_ratio,
            restitution,
        } => {
            let (e, nu) = (youngs_modulus, poisson_ratio);
            json!({
                "model": "hertz-mindlin",
                "youngs_modulus_pa": e,
                "poisson_ratio": nu,
                "restitution": restitution,
                "e_star_pa": hertz::effective_modulus(e, nu, e, nu),
                "g_star_pa": hertz::effective_shear_modulus(e, nu, e, nu),
                "beta": hertz::restitution_beta(restitution),
            })
        }
        ContactSpec::Linear {
            normal_stiffness,
            shear_stiffness,
            damping_ratio,
        } => json!({
            "model": "linear",
            "normal_stiffness_n_m": normal_stiffness,
            "shear_stiffness_n_m": shear_stiffness,
            "damping_ratio": damping_ratio,
        }),
    }
}

/// Judges an outcome (from our engine or read from another code's CSV) against the rigid-body
/// solution. Needs only the series' `time`, `torque`, `angular_velocity`, `rotation`, `velocity`
/// and `slip_velocity` columns and the runs' `friction_deg`.
pub fn judge(spec: &InclineSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let tol = &spec.tolerances;
    let mut checks = Vec::new();
    for run in &outcome.runs {
        let phi = run
            .params
            .get("friction_deg")
            .and_then(Value::as_f64)
            .ok_or_else(|| format!("run `{}` has no friction_deg", run.label))?;
        let col = |name: &str| {
            run.series
                .column(name)
                .ok_or_else(|| format!("run `{}` has no `{name}` column", run.label))
        };
        // The torque samples are drawn, not judged: the plateau comes from the slope of ω.
        col("torque")?;
        let (time, omega, theta, velocity, slip) = (
            col("time")?,
            col("angular_velocity")?,
            col("rotation")?,
            col("velocity")?,
            col("slip_velocity")?,
        );
        let last = time
            .len()
            .checked_sub(1)
            .ok_or_else(|| format!("run `{}` has no samples", run.label))?;
        let t_end = time[last];
        let a = spec.analytic(phi);
        let params = friction_params(phi);
        let rel = Tolerance::relative;
        // What an undamped normal contact leaves of the rigid body, estimated from the case
        // before any run: said beside each rigid check, and in its verdict where it exceeds the
        // tolerance.
        let undamped = spec.undamped_release(phi);
        let elastic = |cost: Option<f64>, tolerance: f64| -> Option<Value> {
            let model = undamped.as_ref()?;
            let note = match cost {
                Some(c) if c > tolerance => format!(
                    "undamped contact: the normal force oscillates by ±100 % at {} rad/s for the whole run and the friction lags its rising cap for the first {} s, which leaves up to {} of the rigid body here (estimated from the case); add contact damping",
                    sig(model.normal_frequency, 3),
                    sig(model.catch_up_time().min(t_end), 2),
                    sci(c)
                ),
                Some(_) => return Some(json!({"elastic_cost": cost})),
                None => "undamped contact: the normal force passes through zero every normal period and the contact slips while it does, so rigid rolling is out of reach; add contact damping".into(),
            };
            Some(json!({"elastic_cost": cost, "note": note}))
        };
        // The same for a release from touching whose normal force rings as it settles (damped,
        // or undamped Hertz–Mindlin), said only where a check failed: the estimates are upper
        // ones (the shipped disk's rigid checks pass at 1.7e-6 where the catch-up alone gives
        // 1.2e-2).
        let ringing = spec.ringing_release(phi);
        let ringing_costs = ringing.and_then(|m| m.elastic_cost(t_end));
        // Rolling has no estimate of the cost: its slip is said where the contact slipped past
        // `beyond` (s).
        let ringing_note = |k: Option<usize>, tolerance: f64, failed: bool, beyond: f64| -> Option<Value> {
            let model = ringing.as_ref()?;
            let advice = "release at the static overlap (its start-up is then in closed form) or damp the contact more";
            match (
                k.and_then(|k| ringing_costs.map(|c| [c.0, c.1, c.2][k])),
                model.slip_time(),
            ) {
                (Some(c), _) if failed && c > tolerance => Some(json!({"elastic_cost": c, "note": format!(
                    "ringing contact: released touching, the body's normal momentum swings by ±{} kg m/s and {}, and the friction lags its rising cap for the first {} s, which leaves up to {} of the rigid body here (estimated from the case); {advice}",
                    sig(model.rigid.mass * model.velocity_amplitude(), 2),
                    if model.decay > 0.0 {
                        format!("decays over {} s", sig(1.0 / model.decay, 2))
                    } else {
                        "never decays (an undamped contact)".into()
                    },
                    sig(model.catch_up_time().min(t_end), 2),
                    sci(c)
                )})),
                (None, Some(slip)) if failed && slip > beyond => {
                    let until = if slip < t_end {
                        format!(
                            "until about {} s of the {} s run (estimated from the case)",
                            sig(slip, 2),
                            sig(t_end, 3)
                        )
                    } else {
                        "for the whole run (estimated from the case)".into()
                    };
                    Some(json!({"slip_time_s": slip, "note": format!(
                        "ringing contact: released touching, the normal force dips under the rolling friction's need, {} of m g cos β, {until}, and the contact slips while it does: what the body lost then stays lost, so rigid rolling is out of reach; {advice}",
                        sig(model.rolling_need(), 3)
                    )}))
                }
                _ => None,
            }
        };
        let costs = undamped.and_then(|m| m.elastic_cost(t_end));
        let with = |check: Check, cost: Option<f64>, tolerance: f64, k: Option<usize>| {
            let failed = !check.passed;
            // A slip of a tolerance's share of the run (or into the plateau window).
            let beyond = spec.plateau_start.min(tolerance * t_end);
            noted(
                check,
                elastic(cost, tolerance).or_else(|| ringing_note(k, tolerance, failed, beyond)),
            )
        };
        // Released at the static overlap, a correct code carries its compliant start-up's lag,
        // which the closed form gives: the rigid checks admit that departure on top of their
        // field (the `*_compliant` checks hold the run to the start-up itself).
        let compliant = spec.compliant_release(phi).map(|m| m.state(t_end));
        let departure = |simulated: f64, rigid: f64| {
            if rigid == 0.0 {
                0.0
            } else {
                (simulated / rigid - 1.0).abs()
            }
        };
        let kinematics = [
            (
                "rotation_at_end",
                "rad",
                theta[last],
                a.rotation(t_end),
                tol.rotation_at_end,
            ),
            (
                "angular_velocity_at_end",
                "rad/s",
                omega[last],
                a.angular_velocity(t_end),
                tol.angular_velocity_at_end,
            ),
            (
                "velocity_at_end",
                "m/s",
                velocity[last],
                a.velocity(t_end),
                tol.velocity_at_end,
            ),
        ];
        for (k, (quantity, unit, simulated, rigid, field)) in kinematics.into_iter().enumerate() {
            let lag = compliant.map_or(0.0, |(th, om, v)| departure([th, om, v][k], rigid));
            let mut basis = tol.stated(quantity, field, basis_kinematics);
            if compliant.is_some() {
                basis.push_str(&lag_admitted(lag, field + lag));
            }
            let check = Check::compare(
                quantity,
                unit,
                params.clone(),
                simulated,
                rigid,
                rel(field + lag),
                basis,
            );
            checks.push(with(check, costs.map(|c| [c.0, c.1, c.2][k]), field, Some(k)));
        }
        // The window's torque as I times the slope of the least-squares line through ω: the
        // samples of a torque that rings with an undamped normal contact alias at the output
        // interval (their plain mean missed by 1 % on an undamped glass sphere), and a difference
        // quotient I Δω/Δt takes whole the normal momentum the ringing contact holds at the
        // window's two ends (μ r m Δv_n/Δt in sliding: 0.9 % on a soft, lightly damped sphere
        // released touching), where the slope averages it over the window.
        let first = time
            .iter()
            .position(|t| *t >= spec.plateau_start)
            .filter(|&i| i < last)
            .ok_or_else(|| {
                format!(
                    "run `{}` has fewer than two samples after the plateau start",
                    run.label
                )
            })?;
        let inertia = spec.mass_inertia().1;
        let plateau = inertia * least_squares_slope(&time[first..], &omega[first..]);
        let check = Check::compare(
            "torque_plateau",
            &per_thickness(spec.shape, "N m"),
            params.clone(),
            plateau,
            a.torque(),
            rel(tol.torque_plateau),
            tol.stated("torque_plateau", tol.torque_plateau, basis_torque),
        );
        // A rolling body still slipping in the window: the ringing's note, where it applies.
        let failed = !check.passed;
        checks.push(noted(check, ringing_note(None, 0.0, failed, spec.plateau_start)));
        let (_, ratio) = classify(velocity[last], slip[last], tol.regime_threshold);
        let analytic_ratio = a.slip_velocity(t_end) / a.velocity(t_end);
        let lag = compliant.map_or(0.0, |(_, om, v)| {
            ((v - om * spec.radius()) / v - analytic_ratio).abs()
        });
        let mut basis = tol.stated("slip_ratio", tol.slip_ratio, basis_slip);
        if compliant.is_some() {
            basis.push_str(&lag_admitted(lag, tol.slip_ratio + lag));
        }
        let check = Check::compare(
            "slip_ratio_at_end",
            "1",
            params,
            ratio,
            analytic_ratio,
            Tolerance::absolute(tol.slip_ratio + lag),
            basis,
        );
        let beyond = spec.plateau_start.min(tol.slip_ratio * t_end);
        let failed = !check.passed;
        checks.push(noted(check, ringing_note(None, 0.0, failed, beyond)));
        if let (Some(motion), Some((tolerance, normal, slip))) =
            (spec.undamped_motion(phi), spec.undamped_tolerance())
        {
            let exact = motion.samples(&[t_end]).ok_or_else(|| {
                format!(
                    "run `{}`: the undamped contact's exact motion did not resolve",
                    run.label
                )
            })?[0];
            let basis = basis_undamped(tolerance, normal, slip, spec.timestep, spec.duration);
            let mut p = friction_params(phi);
            p.insert("reference".into(), json!("undamped exact motion"));
            for (quantity, unit, simulated, reference) in [
                ("rotation_at_end_compliant", "rad", theta[last], exact.rotation),
                (
                    "angular_velocity_at_end_compliant",
                    "rad/s",
                    omega[last],
                    exact.angular_velocity,
                ),
                ("velocity_at_end_compliant", "m/s", velocity[last], exact.velocity),
            ] {
                checks.push(Check::compare(
                    quantity,
                    unit,
                    p.clone(),
                    simulated,
                    reference,
                    rel(tolerance),
                    &basis,
                ));
            }
        } else if let Some(model) = spec.compliant_release(phi) {
            let (theta_c, omega_c, v_c) = model.state(t_end);
            let integrator = COMPLIANT_SAFETY * model.integrator_error(spec.timestep, t_end);
            let tol_c = rel(tol.compliant + integrator);
            let basis_c = tol.stated("compliant", tol.compliant, |v| basis_compliant(v, integrator));
            let mut p = friction_params(phi);
            p.insert("startup_lag_s".into(), json!(model.lag(t_end)));
            checks.push(Check::compare(
                "rotation_at_end_compliant",
                "rad",
                p.clone(),
                theta[last],
                theta_c,
                tol_c,
                basis_c.clone(),
            ));
            checks.push(Check::compare(
                "angular_velocity_at_end_compliant",
                "rad/s",
                p.clone(),
                omega[last],
                omega_c,
                tol_c,
                basis_c.clone(),
            ));
            checks.push(Check::compare(
                "velocity_at_end_compliant",
                "m/s",
                p,
                velocity[last],
                v_c,
                tol_c,
                basis_c.clone(),
            ));
        }
    }
    if let Some(found) = outcome.scalar("transition_friction_deg") {
        let limit = limiting_friction_angle(spec.shape, spec.angle()).to_degrees();
        let check = Check::compare(
            "transition_friction_deg",
            "deg",
            Params::new(),
            found.value,
            limit,
            Tolerance::absolute(tol.transition_friction_deg),
            tol.stated(
                "transition_friction_deg",
                tol.transition_friction_deg,
                basis_transition,
            ),
        );
        // A search that never saw both regimes has no value to compare: it says so and fails.
        checks.push(match found.detail.get("finding") {
            Some(finding) => check.with_detail(json!({"finding": finding})),
            None if !check.passed => noted(check, late_sticking_note(&found.detail, limit)),
            None => check,
        });
    }
    Ok(checks)
}

/// The slope of the least-squares line through (t, y), from the centred sums (at least two
/// distinct times).
fn least_squares_slope(t: &[f64], y: &[f64]) -> f64 {
    let n = t.len() as f64;
    let (t_mean, y_mean) = (t.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let (mut ty, mut tt) = (0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let dt = ti - t_mean;
        ty += dt * (yi - y_mean);
        tt += dt * dt;
    }
    ty / tt
}

/// What a rigid check of a release at the static overlap adds for the start-up's lag.
fn lag_admitted(lag: f64, total: f64) -> String {
    format!(
        " Released at the static overlap, a correct code also carries its compliant start-up's lag: \
         the closed form puts this value {} from the rigid body, admitted on top: {} in all.",
        sci(lag),
        tol(total)
    )
}

/// Why a search can find the transition above φ_L: runs between the two that slid to the end with
/// almost no slip left. A release's start-up slip is used up at a rate ∝ μN − F_need, which
/// vanishes at φ_L, so a run of finite length sticks only some way above it. `None` when no run
/// above φ_L slid.
fn late_sticking_note(detail: &Value, limit: f64) -> Option<Value> {
    let evaluations = detail.get("evaluations")?.as_array()?;
    let slid_above = evaluations.iter().filter_map(|e| {
        let phi = e.get("friction_deg")?.as_f64()?;
        let ratio = e.get("slip_ratio")?.as_f64()?;
        (e.get("regime")?.as_str()? == "sliding" && phi > limit).then_some((phi, ratio))
    });
    let (phi, ratio) = slid_above.min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))?;
    Some(json!({"note": format!(
        "runs above φ_L = {}° slid to the end (no sticking sample in the last {} of the run), at \
         {}° with a slip ratio of {} there: the release's start-up slip is used up at a rate \
         ∝ μN − F_need, which vanishes at φ_L, so a run of this length sticks only some way above \
         it, and the rigid φ_L is the limit of a long run",
        sig(limit, 5),
        percent(REGIME_WINDOW),
        sig(phi, 5),
        sci(ratio)
    )}))
}

/// The check with `detail`, where there is one.
fn noted(check: Check, detail: Option<Value>) -> Check {
    match detail {
        Some(d) => check.with_detail(d),
        None => check,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_late_transition_is_noted_with_the_run_that_slid_closest_to_rolling() {
        let detail = json!({"evaluations": [
            {"friction_deg": 15.0, "regime": "sliding", "slip_ratio": 0.2},
            {"friction_deg": 16.1, "regime": "sliding", "slip_ratio": 0.009},
            {"friction_deg": 16.2, "regime": "sliding", "slip_ratio": -2e-5},
            {"friction_deg": 16.3, "regime": "rolling", "slip_ratio": 1e-6},
        ]});
        let note = late_sticking_note(&detail, 15.945).expect("runs above φ_L slid");
        let text = note["note"].as_str().unwrap();
        assert!(text.contains("at 16.2° with a slip ratio of -2e-5"), "{text}");
        // Nothing slid above φ_L: the search's miss has another cause, and no note claims this one.
        assert!(late_sticking_note(&detail, 16.25).is_none());
    }
}
