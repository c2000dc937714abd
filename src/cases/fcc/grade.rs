//! Another code's FCC series: the ratios and the deformed-cell reference derived from its
//! stresses and cell lengths.

use super::*;

/// The runs a result holds, each with its label and parameters.
pub fn expected_runs(spec: &FccSpec) -> Vec<(String, Params)> {
    spec.runs().iter().map(|r| simulate::identity(spec, r)).collect()
}

/// The columns a submission may give: our series', and the cell's height `lz` (the layer spacing
/// is then lz / layers).
pub fn series_columns(spec: &FccSpec) -> Vec<Column> {
    let mut columns = columns(spec.boundary);
    columns.push(Column::new("lz", "m"));
    columns
}

/// How far a submitted deformed-cell reference may differ from the one recomputed from its own
/// geometry: the recomputation takes the sliding direction from the lengths' differences between
/// samples, not from the instantaneous strain rates.
const REFERENCE_AGREEMENT: f64 = 1e-3;
/// Columns computed from the stresses agree to round-off.
const EXACT: f64 = 1e-12;

/// Completes a submitted series from its stresses and its geometry: the ratios, b and the servo's
/// error against p0 are computed from the stresses, the contact angle and the deformed-cell
/// ratios (Thornton's mechanism at the cell's actual spacings, the sliding direction from its
/// strain rates) from the lengths. A file that gives any of them too must agree with the
/// recomputation: the reference is never taken on trust. What cannot be derived (energies,
/// sliding fraction) is left NaN and said: the run is then taken as homogeneous throughout and
/// the plateau is not judged. A run must reach the case's axial strain (less what its loading
/// ramp leaves out); a run without samples is one that stopped.
pub fn complete(spec: &FccSpec, label: &str, series: &mut Series) -> Result<Vec<String>, String> {
    let run = spec
        .run_of(label)
        .ok_or_else(|| format!("`{label}` is not a run of this case"))?;
    let view = run.spec(spec);
    crate::grade::require(
        series,
        &["axial_strain", "sxx", "syy", "szz"],
        "an FCC series needs axial_strain, sxx, syy and szz, compression positive (and lx, ly and lz between walls)",
    )?;
    let col = |s: &Series, n: &str| s.column(n).unwrap_or_default();
    let (strain, sxx, syy, szz) = (
        col(series, "axial_strain"),
        col(series, "sxx"),
        col(series, "syy"),
        col(series, "szz"),
    );
    let n = sxx.len();
    if let Some(&last) = strain.last() {
        // The loading's true strain, less what the ramp leaves out, as a nominal strain 1 − L/L0.
        let true_strain = view.axial_strain
            - run.strain_rate(&view) * run.timestep(&view) * (run.ramp_steps(&view) as f64 / 2.0 + 1.0);
        let floor = -(-true_strain).exp_m1();
        if last < floor * (1.0 - 1e-9) {
            return Err(format!(
                "the run ends at axial strain {last:e}, short of the case's {:e} (a truncated run?)",
                view.axial_strain
            ));
        }
    }
    let p0 = view.confining_stress;
    let ratio: Vec<f64> = (0..n).map(|i| szz[i] / sxx[i]).collect();
    let top = ratio.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let near_peak: Vec<bool> = ratio.iter().map(|r| *r >= 0.9 * top).collect();
    let walls = view.boundary == Boundary::WallsZ;
    let bounded = view.boundary == Boundary::Bounded;
    if walls && series.index("servo_error").is_none() {
        return Err("a wall-bounded column needs `servo_error` (the whole column's σxx/p0 − 1: the servo holds the column, the series' σxx is its interior)".into());
    }
    let mut derived = Vec::new();
    let each = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    let mut put = |series: &mut Series,
                   name: &str,
                   unit: &str,
                   why: &str,
                   values: Vec<f64>,
                   agreement: f64|
     -> Result<(), String> {
        match series.index(name) {
            Some(c) => {
                for (i, (row, v)) in series.rows.iter().zip(&values).enumerate() {
                    // The reference is read at the peak and on the plateau; before them the
                    // sliding direction is still turning and its differences lag the rates.
                    if agreement > EXACT && !near_peak[i] {
                        continue;
                    }
                    let given = row[c];
                    if (given - v).abs() > agreement * v.abs().max(1e-300) && (given - v).abs() > 1e-15 {
                        return Err(format!(
                            "`{name}` at sample {} (axial strain {:e}) is {given:e}, but {why} gives {v:e}",
                            i + 1,
                            strain[i]
                        ));
                    }
                }
            }
            None => {
                series.columns.push(Column::new(name, unit));
                for (row, v) in series.rows.iter_mut().zip(values) {
                    row.push(v);
                }
                derived.push(format!("{name} ({why})"));
            }
        }
        Ok(())
    };
    put(
        series,
        "stress_ratio",
        "1",
        "szz/sxx",
        each(&|i| szz[i] / sxx[i]),
        EXACT,
    )?;
    put(
        series,
        "intermediate_ratio",
        "1",
        "syy/sxx",
        each(&|i| syy[i] / sxx[i]),
        EXACT,
    )?;
    put(
        series,
        "b",
        "1",
        "(syy − sxx)/(szz − sxx)",
        each(&|i| {
            if szz[i] != sxx[i] {
                (syy[i] - sxx[i]) / (szz[i] - sxx[i])
            } else {
                0.0
            }
        }),
        EXACT,
    )?;
    if !walls {
        put(
            series,
            "servo_error",
            "1",
            "sxx/p0 − 1",
            each(&|i| sxx[i] / p0 - 1.0),
            EXACT,
        )?;
    }
    let servo = col(series, "servo_error");
    if series.index("servo_error_max").is_none() {
        put(
            series,
            "servo_error_max",
            "1",
            "|servo_error| at the samples: the code gave no maximum between them",
            each(&|i| servo[i].abs()),
            EXACT,
        )?;
    }
    let (k, layers) = run.size;
    let lengths_given = series.index("lx").is_some() || series.index("ly").is_some();
    if !lengths_given
        && !walls
        && !bounded
        && series.index("layer_spacing").is_none()
        && series.index("lz").is_none()
    {
        // No geometry: the periodic cell's is that of the exact affine reference at each
        // sample's axial strain (from the case's material and p0 alone).
        let reference = super::exact::reference(spec, &run)
            .expect("a periodic cell has a reference")
            .map_err(|e| format!("the exact reference: {e}"))?;
        let rate = run.strain_rate(&view);
        let geometry: Vec<([f64; 3], [f64; 3])> =
            strain.iter().map(|&e| reference.geometry_at(e, rate)).collect();
        let why = "not given: the exact affine reference's cell at the sample's axial strain";
        put(
            series,
            "lx",
            "m",
            why,
            geometry.iter().map(|g| g.0[0] * k as f64).collect(),
            EXACT,
        )?;
        put(
            series,
            "ly",
            "m",
            why,
            geometry.iter().map(|g| g.0[1] * k as f64).collect(),
            EXACT,
        )?;
        put(
            series,
            "layer_spacing",
            "m",
            why,
            geometry.iter().map(|g| g.0[2]).collect(),
            EXACT,
        )?;
        for (axis, name) in ["strain_rate_x", "strain_rate_y", "strain_rate_z"]
            .iter()
            .enumerate()
        {
            if series.index(name).is_none() {
                put(
                    series,
                    name,
                    "1/s",
                    why,
                    geometry.iter().map(|g| g.1[axis]).collect(),
                    EXACT,
                )?;
            }
        }
    }
    let (lx, ly) = (col(series, "lx"), col(series, "ly"));
    let h = match (series.column("layer_spacing"), series.column("lz")) {
        (Some(h), _) => h,
        // A bounded block's lz is its inner part's height, L − 1 layer spacings.
        (None, Some(lz)) if bounded => lz.iter().map(|l| l / (layers - 1) as f64).collect(),
        (None, Some(lz)) => lz.iter().map(|l| l / layers as f64).collect(),
        _ => Vec::new(),
    };
    if lx.len() != n || ly.len() != n || h.len() != n {
        return Err(if bounded {
            "no lengths lx, ly and lz (or layer_spacing) of the inner part: the deformed-lattice reference is computed from them".into()
        } else if walls {
            "no cell lengths lx, ly and lz (or layer_spacing): between walls the deformed-cell reference is computed from them".into()
        } else {
            "the cell lengths lx, ly and lz (or layer_spacing) go together: give all three or none".into()
        });
    }
    if series.index("layer_spacing").is_none() && !bounded && !walls {
        // The strain-driven check reads the layer spacing: without it that check would vanish.
        put(series, "layer_spacing", "m", "lz / layers", h.clone(), EXACT)?;
    }
    if let Some(i) = (0..n).find(|&i| !(lx[i] > 0.0 && ly[i] > 0.0 && h[i] > 0.0)) {
        return Err(format!(
            "sample {}: the cell lengths must be positive (lx {:e}, ly {:e}, layer spacing {:e} m)",
            i + 1,
            lx[i],
            ly[i],
            h[i]
        ));
    }
    // A bounded block's lx and ly are its inner part's widths, k − 1 − 2 m grid steps of a/√2.
    let spacing = |i: usize| {
        if bounded {
            let steps = (k - 1 - 2 * super::bounded::INNER_INSET) as f64;
            [2f64.sqrt() * lx[i] / steps, 2f64.sqrt() * ly[i] / steps, h[i]]
        } else {
            [lx[i] / k as f64, ly[i] / k as f64, h[i]]
        }
    };
    // The strain rates where the code gives them; otherwise (axisymmetric runs only, where the
    // sliding direction is fixed by symmetry) their direction from the spacings' logarithms.
    let rates: Option<Vec<Vec<f64>>> = ["strain_rate_x", "strain_rate_y", "strain_rate_z"]
        .iter()
        .map(|c| series.column(c))
        .collect();
    if rates.is_none() && run.mode != Mode::Axisymmetric {
        // Measured on Barreto's runs: the differences put the reference up to 2.5e-3 off near
        // the peak, beyond the check's 1.5e-3.
        return Err(format!(
            "a {} run needs strain_rate_x, strain_rate_y and strain_rate_z: its sliding direction, and so its reference, depends on their ratios, which the differences of the cell lengths give only to about 2.5e-3",
            run.mode.name()
        ));
    }
    let given_rates = rates.is_some();
    let differenced = |i: usize| {
        let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
        let d = |x: f64, y: f64| if b > a { (y / x).ln() } else { 0.0 };
        let (sa, sb) = (spacing(a), spacing(b));
        [d(sa[0], sb[0]), d(sa[1], sb[1]), d(sa[2], sb[2])]
    };
    let rate = |i: usize| match &rates {
        Some(r) => [r[0][i], r[1][i], r[2][i]],
        None => differenced(i),
    };
    // With the code's rates the reference is recomputed to round-off; without them, to the lag of
    // the differences.
    let agreement = if given_rates { 1e-9 } else { REFERENCE_AGREEMENT };
    let mu = run.mu;
    let law = view.law(mu);
    put(
        series,
        "contact_angle",
        "deg",
        "the cell's spacings",
        each(&|i| {
            let [ax, ay, h] = spacing(i);
            thornton::interlayer_angle(ax, ay, h).to_degrees()
        }),
        EXACT,
    )?;
    let ratios: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            if bounded {
                // Axisymmetric by construction: the sliding direction is fixed by symmetry.
                let [ax, ay, h] = spacing(i);
                let theta = thornton::interlayer_angle(ax, ay, h);
                (thornton::axisymmetric_ratio_at_angle(mu, theta), 1.0)
            } else {
                thornton::sliding_ratios(mu, spacing(i), rate(i))
            }
        })
        .collect();
    put(
        series,
        "corrected_ratio",
        "1",
        "Thornton's mechanism at the cell's spacings",
        ratios.iter().map(|r| r.0).collect(),
        agreement,
    )?;
    let corrected_intermediate = (0..n)
        .map(|i| {
            if bounded {
                // σyy = σxx by symmetry.
                return 1.0;
            }
            let [ax, ay, h] = spacing(i);
            let y_overlap = view.diameter - ay;
            let y_force = if y_overlap > 0.0 {
                crate::engine::ContactLaw::coefficients(
                    &law,
                    y_overlap,
                    view.diameter / 4.0,
                    view.mass() / 2.0,
                )
                .normal_force
            } else {
                0.0
            };
            ratios[i].1 + y_force / (ax * h * sxx[i])
        })
        .collect();
    put(
        series,
        "corrected_intermediate",
        "1",
        "the mechanism with the in-layer y contacts' force",
        corrected_intermediate,
        agreement,
    )?;
    let nan = vec![f64::NAN; n];

    for (name, unit, why) in [
        ("sliding_fraction", "1", "not given: the plateau is not judged"),
        (
            "kinetic_energy",
            "J",
            "not given: the run is taken as homogeneous throughout",
        ),
        ("elastic_energy", "J", "not given"),
        (
            "friction_slip_angle",
            "deg",
            "not given: the friction's direction is not shown",
        ),
        ("contacts_per_sphere", "1", "not given"),
    ] {
        if series.index(name).is_none() {
            put(series, name, unit, why, nan.clone(), EXACT)?;
        }
    }
    Ok(derived)
}

/// The peak stress ratio against μ for several codes, each mode in its own figure, against the
/// rigid-lattice value (Thornton 1979; Barreto for the other modes).
pub fn compare(spec: &FccSpec, codes: &[(String, Outcome)]) -> Vec<crate::report::figure::Figure> {
    use crate::report::figure::{Axis, Curve, Figure, Style, BLACK_INDEX};
    let limit = kinetic_limit(spec);
    let mut figures = Vec::new();
    for &mode in &spec.modes {
        let bs: Vec<Option<f64>> = match mode {
            Mode::TrueTriaxial => spec.b.iter().map(|&b| Some(b)).collect(),
            _ => vec![None],
        };
        for b in bs {
            let top = spec.friction.iter().copied().fold(0.0, f64::max) * 1.1;
            let line: Vec<(f64, f64)> = (0..=200)
                .map(|k| {
                    let mu = top * k as f64 / 200.0;
                    (mu, mode.rigid_ratio(mu, b.unwrap_or(0.0)))
                })
                .filter(|p| p.1.is_finite())
                .collect();
            let mut curves = vec![Curve {
                label: "rigid lattice (analytic)".into(),
                colour: BLACK_INDEX,
                style: Style::Line,
                points: line,
                legend: true,
            }];
            for (k, (code, outcome)) in codes.iter().enumerate() {
                let points: Vec<(f64, f64)> = outcome
                    .runs
                    .iter()
                    .filter_map(|run| {
                        let this = spec.run_of(&run.label)?;
                        if this.mode != mode
                            || this.b != b
                            || this.timestep_fraction.is_some()
                            || this.confining_stress.is_some()
                        {
                            return None;
                        }
                        Some((this.mu, peak_sample(run, limit)?.1))
                    })
                    .collect();
                curves.push(Curve {
                    label: code.clone(),
                    colour: k,
                    style: Style::Markers,
                    points,
                    legend: true,
                });
            }
            let name = match b {
                Some(b) => format!("{}, b = {b}", mode.name()),
                None => mode.name().to_string(),
            };
            figures.push(Figure {
                id: format!("compare-peak-{}", name.replace([' ', ',', '=', '.'], "")),
                title: format!("Peak stress ratio against friction coefficient ({name})"),
                caption: "Every code's peak σzz/σxx (markers, one colour per code) against the rigid lattice's value."
                    .into(),
                x: Axis::linear("friction coefficient μ", "1"),
                y: Axis::linear("peak σzz/σxx", "1"),
                curves,
                markers: Vec::new(),
                key: Vec::new(),
            });
        }
    }
    figures
}

/// The elastic energy and the sliding fraction of run `label` from its contacts at each sample:
/// Σ 0.4 |f_n| δ over the touching contacts (δ > 0; the Hertz energy, as our runs give it) and the
/// fraction of them with |f_t| ≥ μ |f_n| (1 − 1e-9). That test is the cap as LIGGGHTS and LAMMPS
/// hold it: a sliding contact's spring is rescaled to μ |F_n| exactly (LIGGGHTS' `ratio`), so
/// |f_t| = μ |f_n| to round-off, while a stuck one of the undamped lattice (e = 1, no tangential
/// dashpot) stays below (LIGGGHTS' 64-sphere plane-strain run: sliding ones 1 to 1.3e-15, the
/// nearest stuck one 1.5e-4 below). Where the case has a dashpot LIGGGHTS adds it beyond the cap below the
/// cap (its rule, see the export's notes), and such a contact counts as sliding.
pub fn contact_columns(
    spec: &FccSpec,
    label: &str,
    contacts: &[crate::grade::contacts::ContactSet],
) -> Result<Vec<(Column, Vec<f64>, String)>, String> {
    let run = spec
        .run_of(label)
        .ok_or_else(|| format!("`{label}` is not a run of this case"))?;
    let mu = run.mu;
    let mut energy = Vec::with_capacity(contacts.len());
    let mut fraction = Vec::with_capacity(contacts.len());
    for set in contacts {
        let (mut e, mut touching, mut sliding) = (0.0, 0usize, 0usize);
        for ((&d, &n), &t) in set.overlap.iter().zip(&set.normal).zip(&set.tangential) {
            if d <= 0.0 {
                continue;
            }
            touching += 1;
            e += 0.4 * n * d;
            if t >= mu * n * (1.0 - 1e-9) {
                sliding += 1;
            }
        }
        energy.push(e);
        fraction.push(if touching > 0 {
            sliding as f64 / touching as f64
        } else {
            0.0
        });
    }
    Ok(vec![
        (
            Column::new("elastic_energy", "J"),
            energy,
            "Σ 0.4 |f_n| δ over the touching contacts".into(),
        ),
        (
            Column::new("sliding_fraction", "1"),
            fraction,
            format!("touching contacts with |f_t| ≥ μ |f_n| (1 − 1e-9), μ = {mu}, over all touching"),
        ),
    ])
}
