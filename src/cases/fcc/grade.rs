//! Another code's FCC series: the ratios and the deformed-cell reference derived from its
//! stresses and cell lengths.

use super::*;

/// The runs a result holds, each with its label and parameters.
pub fn expected_runs(spec: &FccSpec) -> Vec<(String, Params)> {
    spec.runs().iter().map(|r| simulate::identity(spec, r)).collect()
}

/// The columns a submission may give: our series', and the cell's lengths (from which the
/// deformed-cell reference is computed).
pub fn series_columns(spec: &FccSpec) -> Vec<Column> {
    let mut columns = columns(spec.boundary);
    for name in ["lx", "ly", "lz"] {
        columns.push(Column::new(name, "m"));
    }
    columns
}

/// Completes a submitted series from its stresses: the ratios, b, the servo's error against p0,
/// and, from the cell lengths, the contact angle and the deformed-cell ratios (Thornton's
/// mechanism at the cell's actual spacings, the sliding direction from its strain rates). What
/// cannot be derived (energies, sliding fraction) is left NaN and said: the run is then taken as
/// homogeneous throughout and the plateau is not judged.
pub fn complete(spec: &FccSpec, label: &str, series: &mut Series) -> Result<Vec<String>, String> {
    let run = spec
        .run_of(label)
        .ok_or_else(|| format!("`{label}` is not a run of this case"))?;
    let view = run.spec(spec);
    let needed = ["axial_strain", "sxx", "syy", "szz"];
    let missing: Vec<&str> = needed
        .iter()
        .copied()
        .filter(|n| series.index(n).is_none())
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "no {} column (an FCC series needs axial_strain, sxx, syy and szz, compression positive)",
            missing.join(", ")
        ));
    }
    let col = |s: &Series, n: &str| s.column(n).unwrap_or_default();
    let (sxx, syy, szz) = (col(series, "sxx"), col(series, "syy"), col(series, "szz"));
    let p0 = view.confining_stress;
    let mut derived = Vec::new();
    let mut fill = |series: &mut Series, name: &str, unit: &str, why: &str, values: Vec<f64>| {
        if series.index(name).is_none() {
            series.columns.push(Column::new(name, unit));
            for (row, v) in series.rows.iter_mut().zip(values) {
                row.push(v);
            }
            derived.push(format!("{name} ({why})"));
        }
    };
    let n = sxx.len();
    let each = |f: &dyn Fn(usize) -> f64| (0..n).map(f).collect::<Vec<f64>>();
    fill(series, "stress_ratio", "1", "szz/sxx", each(&|i| szz[i] / sxx[i]));
    fill(
        series,
        "intermediate_ratio",
        "1",
        "syy/sxx",
        each(&|i| syy[i] / sxx[i]),
    );
    fill(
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
    );
    fill(
        series,
        "servo_error",
        "1",
        "sxx/p0 − 1",
        each(&|i| sxx[i] / p0 - 1.0),
    );
    let servo = col(series, "servo_error");
    fill(
        series,
        "servo_error_max",
        "1",
        "|servo_error| at the samples: the code gave no maximum between them",
        each(&|i| servo[i].abs()),
    );
    let have_lengths = ["lx", "ly", "lz"].iter().all(|c| series.index(c).is_some());
    if have_lengths {
        let (k, layers) = run.size;
        let (lx, ly, lz) = (col(series, "lx"), col(series, "ly"), col(series, "lz"));
        let spacing = |i: usize| [lx[i] / k as f64, ly[i] / k as f64, lz[i] / layers as f64];
        // The direction of the strain rate from the lengths' logarithms (central differences).
        let rate = |i: usize| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let d = |l: &[f64]| if b > a { (l[b] / l[a]).ln() } else { 0.0 };
            [d(&lx), d(&ly), d(&lz)]
        };
        let mu = run.mu;
        let law = view.law(mu);
        fill(
            series,
            "contact_angle",
            "deg",
            "from the cell lengths",
            each(&|i| {
                let [ax, ay, h] = spacing(i);
                thornton::interlayer_angle(ax, ay, h).to_degrees()
            }),
        );
        let ratios: Vec<(f64, f64)> = (0..n)
            .map(|i| thornton::sliding_ratios(mu, spacing(i), rate(i)))
            .collect();
        fill(
            series,
            "corrected_ratio",
            "1",
            "Thornton's mechanism at the cell's spacings",
            ratios.iter().map(|r| r.0).collect(),
        );
        let corrected_intermediate = (0..n)
            .map(|i| {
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
        fill(
            series,
            "corrected_intermediate",
            "1",
            "as corrected_ratio, with the in-layer y contacts' force",
            corrected_intermediate,
        );
    } else if series.index("corrected_ratio").is_none() {
        return Err(
            "no cell lengths lx, ly, lz (nor corrected_ratio): the deformed-cell reference is computed from them".into(),
        );
    }
    let nan = vec![f64::NAN; n];
    fill(
        series,
        "sliding_fraction",
        "1",
        "not given: the plateau is not judged",
        nan.clone(),
    );
    fill(
        series,
        "kinetic_energy",
        "J",
        "not given: the run is taken as homogeneous throughout",
        nan.clone(),
    );
    fill(series, "elastic_energy", "J", "not given", nan.clone());
    fill(series, "contacts_per_sphere", "1", "not given", nan);
    Ok(derived)
}
