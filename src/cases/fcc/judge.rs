//! Judging FCC runs against Thornton and the deformed-cell mechanism, from their series alone.

use super::*;
use crate::report::format::tol as fmt_tol;

pub fn parameters(spec: &FccSpec) -> Params {
    let (k, layers) = spec.largest();
    let (f0, delta0) = spec.isotropic_contact();
    let mut p = Params::new();
    let mut put = |key: &str, v: Value| {
        p.insert(key.into(), v);
    };
    put("diameter_m", json!(spec.diameter));
    put("density_kg_m3", json!(spec.density));
    put("youngs_modulus_pa", json!(spec.youngs_modulus));
    put("shear_modulus_pa", json!(spec.shear_modulus()));
    put("poisson_ratio", json!(spec.poisson_ratio));
    put("restitution", json!(spec.restitution));
    put("per_layer", json!(k));
    put("layers", json!(layers));
    put("particles", json!(spec.spheres((k, layers))));
    put(
        "sizes",
        json!(spec
            .sizes()
            .iter()
            .map(|&(k, l)| json!({"per_layer": k, "layers": l, "particles": spec.spheres((k, l))}))
            .collect::<Vec<_>>()),
    );
    put("full_size", json!(spec.full));
    put(
        "study_size",
        json!([
            spec.per_layer,
            spec.layers,
            spec.spheres((spec.per_layer, spec.layers))
        ]),
    );
    put("confining_stress_pa", json!(spec.confining_stress));
    put("isotropic_contact_force_n", json!(f0));
    put("isotropic_overlap_m", json!(delta0));
    put("strain_rate_per_s", json!(spec.rate()));
    put(
        "inertial_number",
        json!(spec.rate() * spec.diameter * (spec.density / spec.confining_stress).sqrt()),
    );
    put("axial_strain", json!(spec.axial_strain));
    put("timestep_s", json!(spec.timestep));
    put("rayleigh_step_s", json!(spec.rayleigh_step()));
    put(
        "timestep_over_rayleigh",
        json!(spec.timestep / spec.rayleigh_step()),
    );
    put("critical_step_s", json!(spec.critical_step()));
    put(
        "timestep_over_critical",
        json!(spec.timestep / spec.critical_step()),
    );
    put("engine_critical_step_s", json!(spec.engine_critical_step()));
    put("local_damping", json!(spec.local_damping));
    put("shear_steps", json!(spec.steps()));
    put("servo", {
        let servo = crate::engine::StressServo::default();
        json!({"proportional": servo.proportional, "integral": servo.integral_gain})
    });
    put("notes", json!(spec.notes));
    p
}

/// A perfect lattice under homogeneous strain has no fluctuating motion; once its kinetic energy
/// exceeds this fraction of the elastic energy stored in its contacts, the homogeneous solution has
/// been left (plane strain and high-b true triaxial tests bifurcate after the peak).
pub const HOMOGENEOUS: f64 = 1e-9;

/// A column driven by walls carries the waves of its loading. Kinetic energy (about the walls'
/// linear velocity field) a fraction q of the elastic energy goes with stress fluctuations of
/// about √q relative: 1e-6 keeps them at the 1e-3 the wall cases grade.
pub const QUASI_STATIC: f64 = 1e-6;

/// The kinetic energy, over the elastic, under which a run of this case counts as homogeneous:
/// from the case, not from the run, so that any code's series are judged alike.
pub fn kinetic_limit(spec: &FccSpec) -> f64 {
    match spec.boundary {
        Boundary::WallsZ | Boundary::Bounded => QUASI_STATIC,
        Boundary::Periodic => HOMOGENEOUS,
    }
}

/// Number of leading samples of a run during which the lattice stays homogeneous (its kinetic
/// energy under `limit` times the elastic energy).
pub fn homogeneous_until(run: &Run, limit: f64) -> usize {
    let kinetic = run.series.column("kinetic_energy").unwrap_or_default();
    let elastic = run.series.column("elastic_energy").unwrap_or_default();
    kinetic
        .iter()
        .zip(&elastic)
        .position(|(k, e)| *k > limit * e)
        .unwrap_or(kinetic.len())
}

/// The peak of σzz/σxx within the homogeneous part of a run: its sample and value (the last of
/// equal maxima).
pub fn peak_sample(run: &Run, limit: f64) -> Option<(usize, f64)> {
    let ratio = run.series.column("stress_ratio")?;
    (0..homogeneous_until(run, limit).max(1).min(ratio.len()))
        .map(|i| (i, ratio[i]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
}

/// A yes/no check the run fails: what it lacks, and why, in `basis`.
fn failed(quantity: &str, params: crate::outcome::Params, basis: String) -> Check {
    Check::compare(
        quantity,
        "1",
        params,
        0.0,
        1.0,
        Tolerance::absolute(YES_NO),
        basis,
    )
}

/// Judges the runs against Thornton.
pub fn judge(spec: &FccSpec, outcome: &Outcome) -> Result<Vec<Check>, String> {
    let tol = &spec.tolerances;
    // Each run's exact reference and strain-driven path cost about what its simulation did:
    // judged side by side, collected in the runs' order.
    let per_run: Vec<Result<Vec<Check>, String>> = outcome
        .runs
        .par_iter()
        .map(|run| -> Result<Vec<Check>, String> {
            let mut checks = Vec::new();
            let this = spec
                .run_of(&run.label)
                .ok_or_else(|| format!("`{}` is not a run of case `{}`", run.label, spec.common.id))?;
            let (mu, mode, b) = (this.mu, this.mode, this.b);
            // A run without samples stopped: its code caught it going unstable, or it failed.
            let stopped = run.series.rows.is_empty();
            let dt = this.timestep(spec);
            if this.timestep_fraction.is_some() && dt > spec.isotropic_critical_step() {
                // Above the critical step velocity Verlet diverges: the run must be caught, not judged.
                checks.push(Check::compare(
                    "instability_detected",
                    "1",
                    run.params.clone(),
                    if stopped { 1.0 } else { 0.0 },
                    1.0,
                    Tolerance::absolute(YES_NO),
                    basis_instability(),
                ));
                return Ok(checks);
            }
            if stopped && this.timestep_fraction.is_some() && dt > spec.engine_critical_step() {
                // Between the critical step of the code that ran (this engine's, with its local
                // damping, is the lowest) and the isotropic lattice's a caught run is physics, not
                // a failure (see basis_instability): nothing to judge.
                return Ok(checks);
            }
            if stopped {
                // Below the critical step a study run must finish: one that stopped fails here.
                checks.push(failed(
                    "run_completed",
                    run.params.clone(),
                    basis_stopped(),
                ));
                return Ok(checks);
            }
            let col = |name: &str| {
                run.series
                    .column(name)
                    .ok_or_else(|| format!("run `{}` has no `{name}`", run.label))
            };
            // The energies decide how far the run is homogeneous; a series without them is refused.
            col("kinetic_energy")?;
            col("elastic_energy")?;
            let (ratio, inter, servo, sliding, corrected, corrected_inter, b_col) = (
                col("stress_ratio")?,
                col("intermediate_ratio")?,
                col("servo_error_max")?,
                col("sliding_fraction")?,
                col("corrected_ratio")?,
                col("corrected_intermediate")?,
                col("b")?,
            );
            let limit = kinetic_limit(spec);
            let (peak, _) =
                peak_sample(run, limit).ok_or_else(|| format!("run `{}` has no samples", run.label))?;
            let params = run.params.clone();
            let rel = Tolerance::relative;
            let strain = col("axial_strain")?;
            // The peak is where the inter-layer contacts slide. A run that left its judged part
            // (quasi-static, or homogeneous) before any contact slid has no peak in it: the
            // largest ratio there is one on the way up, and judging it against Thornton would
            // call a loading too fast for the case an engine error.
            let judged = homogeneous_until(run, limit).min(sliding.len());
            if !sliding[..judged].iter().any(|&s| s > 0.0) {
                if let Some(slid) = sliding.iter().position(|&s| s > 0.0) {
                    checks.push(failed(
                        "slides_while_quasi_static",
                        params,
                        format!(
                            "The peak is the stress ratio at which the inter-layer contacts slide, judged while the \
                             kinetic energy stays under {limit:e} of the elastic energy. This run passed that at \
                             ε_zz = {:.3e}, before any contact slid (the first at ε_zz = {:.3e}): it has no peak to \
                             judge. A lower loading.strain_rate (or more damping) keeps it quasi-static.",
                            strain[judged.min(strain.len() - 1)],
                            strain[slid],
                        ),
                    ));
                    return Ok(checks);
                }
            }
            let reference = super::exact::reference(spec, &this)
                .transpose()
                .map_err(|e| format!("run `{}`: the exact reference: {e}", run.label))?;
            // A judged part that ends before the lattice's own peak (a run too short, or one that
            // left the homogeneous solution on the way up) holds a ratio on the rise: against
            // Thornton, and with the reference's departure at that strain admitted, it would pass
            // as a peak.
            if let Some(r) = &reference {
                let (end, reached) = (strain[judged.max(1) - 1], r.peak_strain());
                if end < reached {
                    checks.push(failed(
                        "peak_reached",
                        params,
                        format!(
                            "The exact reference of this test (the lattice under the run's loading) reaches its peak \
                             σzz/σxx {}; {}: there is no peak to judge.",
                            if reached.is_finite() {
                                format!("at ε_zz = {reached:.3e}")
                            } else {
                                "beyond the run's axial strain".to_string()
                            },
                            if judged < strain.len() {
                                format!(
                                    "the run left its homogeneous motion (kinetic energy above {limit:e} of the \
                                     elastic energy) at ε_zz = {end:.3e}, before it"
                                )
                            } else {
                                format!(
                                    "the run ends at ε_zz = {end:.3e}, before it (a larger loading.axial_strain \
                                     reaches it)"
                                )
                            }
                        ),
                    ));
                    return Ok(checks);
                }
            } else if peak + 1 >= judged.max(1) {
                // Between walls there is no reference: the run itself tells a peak from the rise.
                // At the peak the inter-layer contacts slide (all but round-off of them in every
                // shipped run); a ratio still at its largest at the end, with most contacts stuck,
                // is on its way up.
                // A judged part that ends at its largest ratio because the run left its
                // quasi-static motion (a frictionless block collapsing, every contact sliding from
                // the start) has no peak in it either.
                let most = sliding[..judged.max(1)].iter().copied().fold(0.0, f64::max);
                if most < 0.5 || judged < strain.len() {
                    let end = strain[judged.max(1) - 1];
                    checks.push(failed(
                        "peak_reached",
                        params,
                        format!(
                            "The peak is the stress ratio at which the inter-layer contacts slide. This run's ratio \
                             is still rising at ε_zz = {end:.3e}, {}, with at most {:.0} % of its contacts sliding: \
                             there is no peak to judge{}.",
                            if judged < strain.len() {
                                format!("where it left its quasi-static motion (kinetic energy above {limit:e} of the elastic energy)")
                            } else {
                                "where it ends".to_string()
                            },
                            100.0 * most,
                            if judged < strain.len() { "" } else { " (a larger loading.axial_strain reaches it)" }
                        ),
                    ));
                    return Ok(checks);
                }
            }
            // What the deformed-cell mechanism leaves out (the friction turning into a new sliding
            // direction, plane strain and true triaxial), measured on the exact reference at the
            // sample: the checks against that mechanism, and against Thornton, admit it besides
            // their own tolerance. Zero between walls, where there is no reference.
            let turning = |i: usize| {
                reference
                    .as_ref()
                    .map_or(0.0, |r| (r.ratio_at(strain[i]) / corrected[i] - 1.0).abs())
            };
            let rigid = mode.rigid_ratio(mu, b.unwrap_or(0.0));
            // Beyond b_max no rigid failure mode exists: the plane-strain value there is a reading the
            // report tests, not a value to grade against.
            if b.is_none_or(|b| b < thornton::b_max(mu)) {
                // The compliant lattice departs from the rigid one (its normals tilt, its friction
                // turns): by what the exact reference shows at the peak, the periodic lattice's
                // between walls.
                let (allowed, detail, rule, terms) = match &reference {
                    Some(r) => {
                        let compliance = (r.ratio_at(strain[peak]) / rigid - 1.0).abs();
                        let allowed = tol.peak_rigid + compliance;
                        (
                            allowed,
                            json!({"case_tolerance": tol.peak_rigid, "compliance": compliance}),
                            tol.stated("peak_rigid", tol.peak_rigid, basis_rigid),
                            format!(
                                "the departure {} plus {} = {}",
                                fmt_tol(compliance),
                                fmt_tol(tol.peak_rigid),
                                fmt_tol(allowed)
                            ),
                        )
                    }
                    None => {
                        // The servo holds the whole column's lateral stress; the interior, which
                        // the ratio is read on, carries more once its in-layer contacts open (the
                        // end layers touch a wall, not four spheres), and δ/d ∝ p^(2/3) with it.
                        let confining = run
                            .series
                            .column("sxx")
                            .and_then(|s| s.get(peak).copied())
                            .filter(|p| p.is_finite() && *p > 0.0)
                            .unwrap_or(this.spec(spec).confining_stress);
                        let lattice = super::exact::lattice_peak(spec, &this, confining)
                            .map_err(|e| format!("run `{}`: the lattice's peak: {e}", run.label))?;
                        let compliance = (lattice / rigid - 1.0).abs();
                        let allowed = tol.peak_rigid + compliance;
                        (
                            allowed,
                            json!({
                                "case_tolerance": tol.peak_rigid,
                                "compliance": compliance,
                                "lattice_peak": lattice,
                                "interior_sxx_pa": confining,
                            }),
                            tol.stated("peak_rigid", tol.peak_rigid, basis_rigid_walls),
                            format!(
                                "the periodic lattice's departure {} plus {} = {}",
                                fmt_tol(compliance),
                                fmt_tol(tol.peak_rigid),
                                fmt_tol(allowed)
                            ),
                        )
                    }
                };
                let check = Check::compare(
                    "peak_stress_ratio",
                    "1",
                    params.clone(),
                    ratio[peak],
                    rigid,
                    rel(allowed),
                    rule,
                )
                .with_detail(detail);
                checks.push(if fmt_tol(allowed) == fmt_tol(tol.peak_rigid) {
                    check
                } else {
                    check.composed(&terms)
                });
            }
            // A tolerance of the case's own plus what the sample's conditions add, each stated.
            let added = |check: Check, case: f64, extras: &[(f64, &str)]| {
                let total = case + extras.iter().map(|e| e.0).sum::<f64>();
                if fmt_tol(total) == fmt_tol(case) {
                    return check;
                }
                let terms: Vec<String> = extras
                    .iter()
                    .filter(|e| e.0 > 0.0)
                    .map(|(v, what)| format!("plus {} {what}", fmt_tol(*v)))
                    .collect();
                check.composed(&format!("{} {} = {}", fmt_tol(case), terms.join(" "), fmt_tol(total)))
            };
            // A σxx off by e moves σzz/σxx (and σyy/σxx) by at most 2e (see `basis_exact`): where
            // the contacts' state changes the peak sample can fall inside the servo's catching up.
            // Between walls the servo holds the whole column, not the interior the ratio is read on.
            let servo_now = run
                .series
                .column("servo_error")
                .filter(|_| spec.boundary == Boundary::Periodic);
            let servo_at = |i: usize| {
                2.0 * servo_now
                    .as_ref()
                    .and_then(|e| e.get(i).copied())
                    .filter(|e| e.is_finite())
                    .map_or(0.0, f64::abs)
            };
            let at_peak = (servo_at(peak), "for the servo's error at the peak sample");
            checks.push(added(
                Check::compare(
                    "peak_stress_ratio_corrected",
                    "1",
                    params.clone(),
                    ratio[peak],
                    corrected[peak],
                    rel(tol.peak_corrected + turning(peak) + at_peak.0),
                    tol.stated("peak_corrected", tol.peak_corrected, |v| {
                        basis_corrected(v, tol.servo)
                    }),
                )
                .with_detail(json!({
                    "case_tolerance": tol.peak_corrected,
                    "friction_turning": turning(peak),
                    "servo_at_peak": at_peak.0,
                })),
                tol.peak_corrected,
                &[(turning(peak), "for the friction's turn"), at_peak],
            ));
            // The sliding plateau: the samples after the peak with every inter-layer contact sliding,
            // while the lattice is still homogeneous (one that has bifurcated carries kinetic energy).
            let homogeneous = homogeneous_until(run, limit);
            let most = sliding[..homogeneous].iter().copied().fold(0.0, f64::max);
            let on_plateau: Vec<usize> = (peak..homogeneous)
                .filter(|&i| most > 0.0 && sliding[i] >= most - 1e-12)
                .collect();
            if !on_plateau.is_empty() {
                let rms = |d: &dyn Fn(usize) -> f64| {
                    (on_plateau.iter().map(|&i| d(i) * d(i)).sum::<f64>() / on_plateau.len() as f64).sqrt()
                };
                let deviation = rms(&|i| ratio[i] / corrected[i] - 1.0);
                let (turned, servoed) = (rms(&turning), rms(&servo_at));
                checks.push(added(
                    Check::compare(
                        "plateau_deviation",
                        "1",
                        params.clone(),
                        deviation,
                        0.0,
                        Tolerance::absolute(tol.plateau + turned + servoed),
                        tol.stated("plateau", tol.plateau, basis_plateau),
                    )
                    .with_detail(json!({
                        "case_tolerance": tol.plateau,
                        "friction_turning": turned,
                        "servo_error": servoed,
                    })),
                    tol.plateau,
                    &[
                        (turned, "for the friction's turn (rms)"),
                        (servoed, "for the samples' servo error (rms)"),
                    ],
                ));
            }
            if mode == Mode::PlaneStrain {
                let exact_inter = reference.as_ref().map(|r| {
                    let s = r.stress_at(strain[peak]);
                    s[1] / s[0]
                });
                let turned = exact_inter.map_or(0.0, |x| (x / corrected_inter[peak] - 1.0).abs());
                checks.push(added(
                    Check::compare(
                        "intermediate_stress_ratio",
                        "1",
                        params.clone(),
                        inter[peak],
                        corrected_inter[peak],
                        rel(tol.intermediate + turned + at_peak.0),
                        tol.stated("intermediate", tol.intermediate, basis_intermediate),
                    )
                    .with_detail(json!({
                        "case_tolerance": tol.intermediate,
                        "friction_turning": turned,
                        "servo_at_peak": at_peak.0,
                    })),
                    tol.intermediate,
                    &[(turned, "for the friction's turn"), at_peak],
                ));
                if let Some(x) = exact_inter {
                    checks.push(added(
                        Check::compare(
                            "intermediate_stress_ratio_exact",
                            "1",
                            params.clone(),
                            inter[peak],
                            x,
                            rel(tol.exact + at_peak.0),
                            tol.stated("exact", tol.exact, basis_exact),
                        )
                        .with_detail(json!({"servo_at_peak": at_peak.0})),
                        tol.exact,
                        &[at_peak],
                    ));
                }
            }
            if let Some(target) = b {
                checks.push(Check::compare(
                    "b_at_peak",
                    "1",
                    params.clone(),
                    b_col[peak],
                    target,
                    Tolerance::absolute(tol.servo * 2.0),
                    basis_b(tol.servo, tol.reasons().get("servo").map(String::as_str)),
                ));
            }
            if spec.boundary == Boundary::Bounded {
                // No servo: the faces carry p0 as forces. The first sample is the settled block under
                // isotropic p0, whose inner part must be at p0 on every axis.
                let (sxx, syy, szz) = (col("sxx")?, col("syy")?, col("szz")?);
                let p0 = this.spec(spec).confining_stress;
                let worst = [sxx[0], syy[0], szz[0]]
                    .iter()
                    .map(|s| (s / p0 - 1.0).abs())
                    .fold(0.0, f64::max);
                checks.push(Check::compare(
                    "isotropic_stress_inner",
                    "1",
                    params.clone(),
                    worst,
                    0.0,
                    Tolerance::absolute(tol.isotropic),
                    tol.stated("isotropic", tol.isotropic, basis_isotropic),
                ));
                return Ok(checks);
            }
            // While the lattice is homogeneous: a mode that grows after it (a frictionless
            // lattice's, past its peak) moves the stress faster than any servo of the cell.
            let held = homogeneous_until(run, limit).max(1).min(servo.len());
            let worst = servo[..held].iter().map(|e| e.abs()).fold(0.0, f64::max);
            let check = Check::compare(
                "servo_stress_error",
                "1",
                params.clone(),
                worst,
                0.0,
                Tolerance::absolute(tol.servo),
                tol.stated("servo", tol.servo, |v| basis_servo(v, tol.peak_rigid)),
            );
            checks.push(if check.passed {
                check
            } else {
                let at = servo[..held]
                    .iter()
                    .position(|e| e.abs() == worst)
                    .unwrap_or(0);
                // Where the contacts start or stop sliding the lattice's tangent changes within a
                // step and a servo catches up over several: the error there scales with the
                // strain per step (this engine's: 9.3e-4, 4.6e-4, 2.3e-4 at 1, 0.5, 0.25 /s).
                let changed = |i: usize| i > 0 && i < sliding.len() && sliding[i] != sliding[i - 1];
                let onset = changed(at) || changed(at + 1);
                let seen = this.spec(spec);
                let (rate, step) = (this.strain_rate(&seen), this.timestep(&seen));
                let finding = format!(
                    "σxx strays from p0 by {} of p0 at ε_zz = {:.3e}{}, beyond the {} allowed; a servo's error \
                     where the contacts' state changes grows with the strain per step, {:.2e} here ({} /s \
                     at Δt = {:.3e} s): a lower loading.strain_rate keeps it smaller",
                    fmt_tol(worst),
                    strain[at],
                    if onset {
                        ", where contacts begin or cease to slide"
                    } else {
                        ""
                    },
                    fmt_tol(tol.servo),
                    rate * step,
                    crate::report::format::sig(rate, 3),
                    step,
                );
                check.with_detail(json!({"finding": finding, "worst_strain": strain[at]}))
            });
            if let Some(reference) = &reference {
                let exact_detail = |extra: Value| {
                    json!({
                        "step_strain": reference.increment,
                        "step_error": reference.step_error,
                        "continuum_peak": reference.continuum_peak,
                        "extra": extra,
                    })
                };
                let exact_peak = reference.ratio_at(strain[peak]);
                let check = added(
                    Check::compare(
                        "peak_stress_ratio_exact",
                        "1",
                        params.clone(),
                        ratio[peak],
                        exact_peak,
                        rel(tol.exact + at_peak.0),
                        tol.stated("exact", tol.exact, basis_exact),
                    ),
                    tol.exact,
                    &[at_peak],
                );
                let servo_detail = at_peak.0;
                checks.push(
                    check
                    .with_detail(exact_detail(json!({
                        "axial_strain": strain[peak],
                        "servo_at_peak": servo_detail,
                        // What the deformed-cell value leaves out, from both sides.
                        "friction_slip_angle_deg": {
                            "reference": reference.misalignment_at(strain[peak]).to_degrees(),
                            "run": run
                                .series
                                .column("friction_slip_angle")
                                .map(|a| a[peak])
                                .filter(|a| a.is_finite()),
                        },
                    }))),
                );
                // Along the path, what the sample's own servo error does not explain.
                let servo_now = col("servo_error")?;
                // A fluctuating motion of kinetic energy q times the elastic moves the stress by
                // about √q of itself: each check against the homogeneous solution stops where that
                // reaches its own tolerance (past the bifurcation of a plane-strain lattice the
                // energy climbs through HOMOGENEOUS's 1e-9, √ = 3e-5, within a sample or two).
                let quiet = |t: f64| homogeneous_until(run, limit.min(t * t)).min(homogeneous);
                let (mut excess, mut at) = (0.0f64, 0usize);
                for i in 0..quiet(tol.exact).min(ratio.len()) {
                    let d = (ratio[i] / reference.ratio_at(strain[i]) - 1.0).abs() - 2.0 * servo_now[i].abs();
                    if d > excess {
                        (excess, at) = (d, i);
                    }
                }
                checks.push(
                    Check::compare(
                        "stress_ratio_path_exact",
                        "1",
                        params.clone(),
                        excess,
                        0.0,
                        Tolerance::absolute(tol.exact),
                        tol.stated("exact", tol.exact, basis_exact),
                    )
                    .with_detail(exact_detail(
                        json!({"worst_sample": at, "axial_strain": strain[at]}),
                    )),
                );
                // A cell the grader took from the reference itself drives nothing.
                let own_cell = !run
                    .summary
                    .get("derived")
                    .and_then(Value::as_array)
                    .is_some_and(|d| d.iter().any(|x| x.as_str().is_some_and(|x| x.starts_with("lx "))));
                let driven = own_cell
                    .then(|| {
                        super::exact::strain_driven_deviation(spec, &this, &run.series, quiet(tol.strain_driven))
                    })
                    .flatten();
                if let Some(driven) = driven {
                    let mut check = added(
                        Check::compare(
                            "stress_strain_driven",
                            "1",
                            params.clone(),
                            driven.deviation,
                            0.0,
                            Tolerance::absolute(tol.strain_driven + driven.interpolation + driven.spread),
                            tol.stated("strain_driven", tol.strain_driven, basis_strain_driven),
                        )
                        .with_detail(json!({
                            "interpolation_bound": driven.interpolation,
                            "corner_spread": driven.spread,
                            "worst_sample": driven.sample,
                            "worst_component": driven.component,
                            "samples_compared": driven.compared,
                            "dashpots_sliding_from_sample": driven.sliding_from,
                        })),
                        tol.strain_driven,
                        &[(
                            driven.interpolation + driven.spread,
                            "for the interpolation between samples (half the samples, and the corners \
                             where contacts start or stop sliding)",
                        )],
                    );
                    if let Some(first) = driven.sliding_from {
                        check.basis.push_str(&format!(
                            " Compared over samples 0–{}: contacts slide from sample {first} on.",
                            first - 1
                        ));
                    }
                    checks.push(check);
                }
            }
            if let Some(mismatch) = wall_stress_mismatch(&this.spec(spec), &this, &run.series) {
                checks.push(Check::compare(
                    "wall_stress_mismatch",
                    "1",
                    params,
                    mismatch,
                    0.0,
                    Tolerance::absolute(tol.walls),
                    tol.stated("walls", tol.walls, basis_walls),
                ));
            }
            Ok(checks)
        })
        .collect();
    let mut checks = Vec::new();
    for run in per_run {
        checks.extend(run?);
    }
    Ok(checks)
}

/// Wall-bounded columns: max |σzz(walls)/σzz(interior) − 1| over the samples after the walls'
/// ramp (`spec` as the run sees it). `None` for a periodic cell or a series without `wall_szz`.
pub fn wall_stress_mismatch(spec: &FccSpec, run: &RunSpec, series: &Series) -> Option<f64> {
    if spec.boundary != Boundary::WallsZ {
        return None;
    }
    let (strain, interior, walls) = (
        series.column("axial_strain")?,
        series.column("szz")?,
        series.column("wall_szz")?,
    );
    let after = run.after_ramp_strain(spec);
    Some(
        (0..strain.len())
            .filter(|&i| strain[i] > after)
            .map(|i| (walls[i] / interior[i] - 1.0).abs())
            .fold(0.0, f64::max),
    )
}
