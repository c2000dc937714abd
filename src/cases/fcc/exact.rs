//! The exact reference of a periodic FCC run: the affine lattice's stress path
//! (`analytic::affine`), integrated in the run's own strain per step, and the run's series judged
//! against it stress-driven (the ideal test under the mode's conditions) and strain-driven (the
//! run's recorded cell fed through the contact law).

use super::*;
use crate::analytic::affine::{self, Conditions, Lattice, PathPoint};

/// The lattice of a run: the case's material, from the closed forms (not the engine's law).
pub fn lattice(spec: &FccSpec, mu: f64) -> Lattice {
    let (e, nu) = (spec.youngs_modulus, spec.poisson_ratio);
    Lattice {
        diameter: spec.diameter,
        e_star: hertz::effective_modulus(e, nu, e, nu),
        g_star: hertz::effective_shear_modulus(e, nu, e, nu),
        beta: if spec.restitution < 1.0 {
            hertz::restitution_beta(spec.restitution)
        } else {
            0.0
        },
        mass: spec.mass(),
        friction: mu,
        spring: spec.tangential_spring,
    }
}

/// A run's mode as the reference's stress conditions.
pub fn conditions(run: &RunSpec) -> Conditions {
    match run.mode {
        Mode::Axisymmetric => Conditions::Axisymmetric,
        Mode::PlaneStrain => Conditions::PlaneStrain,
        Mode::TrueTriaxial => Conditions::TrueTriaxial(run.b.unwrap_or(0.0)),
    }
}

/// The ideal test of one run.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Strain per increment: the run's strain per step.
    pub increment: f64,
    pub path: Vec<PathPoint>,
    /// Largest |R(h) − R(h→0)| / R along the path up to the peak, with R(h→0) = 2 R(h/2) − R(h)
    /// (the error is first order): what integrating the incremental law at the run's step costs
    /// against the continuous law.
    pub step_error: f64,
    /// The continuous law's peak σzz/σxx (Richardson).
    pub continuum_peak: f64,
}

impl Reference {
    /// The increment holding axial strain `eps` (the last one beyond the path), and how far
    /// along it `eps` lies.
    fn segment(&self, eps: f64) -> (&PathPoint, &PathPoint, f64) {
        let i = self
            .path
            .partition_point(|p| p.axial_strain <= eps)
            .saturating_sub(1)
            .min(self.path.len() - 2);
        let (a, b) = (&self.path[i], &self.path[i + 1]);
        let f = ((eps - a.axial_strain) / (b.axial_strain - a.axial_strain)).clamp(0.0, 1.0);
        (a, b, f)
    }

    /// σxx, σyy, σzz at axial strain `eps`, linear between increments.
    pub fn stress_at(&self, eps: f64) -> [f64; 3] {
        let (a, b, f) = self.segment(eps);
        [0, 1, 2].map(|k| a.response.stress[k] + (b.response.stress[k] - a.response.stress[k]) * f)
    }

    /// In-layer and layer spacings at axial strain `eps`, and the stretching rates there (1/s).
    pub fn geometry_at(&self, eps: f64, rate: f64) -> ([f64; 3], [f64; 3]) {
        let (a, b, f) = self.segment(eps);
        let dt = (b.axial_strain - a.axial_strain) / rate;
        let (sa, sb) = (a.state.spacing, b.state.spacing);
        (
            [0, 1, 2].map(|k| sa[k] + (sb[k] - sa[k]) * f),
            [0, 1, 2].map(|k| (sb[k] / sa[k]).ln() / dt),
        )
    }

    /// The friction's largest angle to the sliding direction (rad) in the increment at `eps`.
    pub fn misalignment_at(&self, eps: f64) -> f64 {
        self.segment(eps).1.response.misalignment
    }

    /// Axial strain at which the ideal test first reaches its peak σzz/σxx (within 1e-6 of it:
    /// past the kink where the inter-layer contacts slide the ratio holds to round-off), or
    /// infinity when the path is still rising at its end (a run too short for its peak).
    pub fn peak_strain(&self) -> f64 {
        let ratio = |p: &PathPoint| p.response.stress[2] / p.response.stress[0];
        let top = self.path.iter().map(ratio).fold(f64::NEG_INFINITY, f64::max);
        match self.path.iter().position(|p| ratio(p) >= top * (1.0 - 1e-6)) {
            Some(i) if i + 2 < self.path.len() => self.path[i].axial_strain,
            _ => f64::INFINITY,
        }
    }

    pub fn ratio_at(&self, eps: f64) -> f64 {
        let s = self.stress_at(eps);
        s[2] / s[0]
    }
}

/// The reference of a periodic run (`None` between walls: the column is not one lattice cell).
pub fn reference(spec: &FccSpec, run: &RunSpec) -> Option<Result<Reference, String>> {
    if spec.boundary != Boundary::Periodic {
        return None;
    }
    let loading = Loading::of(spec, run);
    let (increment, ramp) = (loading.increment, loading.ramp);
    let path = |inc: f64, ramp: usize, until: f64| loading.path(run, loading.p0, inc, ramp, until);
    Some((|| {
        let coarse = path(increment, ramp, f64::INFINITY)?;
        let top = affine::peak(&coarse).expect("a path has its start").axial_strain;
        // The half-step path serves the peak and the step error up to it: a few steps past the
        // coarse peak hold the fine one.
        // Its strains are not the coarse path's (the ramps differ): read it between its points.
        let fine = Reference {
            increment: 0.5 * increment,
            path: path(0.5 * increment, 2 * ramp, top + 8.0 * increment)?,
            step_error: 0.0,
            continuum_peak: 0.0,
        };
        let peak = |p: &[PathPoint]| affine::peak(p).expect("a path has its start").ratio();
        let step_error = coarse
            .iter()
            .take_while(|c| c.axial_strain <= top)
            .map(|c| 2.0 * (fine.ratio_at(c.axial_strain) - c.ratio()).abs() / c.ratio())
            .fold(0.0, f64::max);
        let continuum_peak = 2.0 * peak(&fine.path) - peak(&coarse);
        Ok(Reference {
            increment,
            path: coarse,
            step_error,
            continuum_peak,
        })
    })())
}

/// The peak σzz/σxx of the periodic lattice under a run's loading (its material, mode, rate and
/// step) at the lateral stress `confining`, whatever the run's boundary: between walls the column's
/// interior is that lattice, and its departure from the rigid peak is what the compliance of the
/// contacts costs there too.
pub fn lattice_peak(spec: &FccSpec, run: &RunSpec, confining: f64) -> Result<f64, String> {
    let loading = Loading::of(spec, run);
    let path = loading.path(run, confining, loading.increment, loading.ramp, f64::INFINITY)?;
    Ok(affine::peak(&path).expect("a path has its start").ratio())
}

/// A run's loading as the reference integrates it.
struct Loading {
    lattice: Lattice,
    p0: f64,
    rate: f64,
    /// The run's strain per step.
    increment: f64,
    /// How far the path goes.
    strain: f64,
    /// The steps of the run's loading ramp.
    ramp: usize,
}

impl Loading {
    fn of(spec: &FccSpec, run: &RunSpec) -> Loading {
        let seen = run.spec(spec);
        // The run's own rate and step at its p0 (a confining-stress study's lower p0 strains
        // slower).
        let rate = run.strain_rate(&seen);
        let increment = rate * run.timestep(&seen);
        Loading {
            lattice: lattice(&seen, run.mu),
            p0: seen.confining_stress,
            rate,
            increment,
            // A little beyond the run's strain: its last sample is at most a step past it.
            strain: seen.axial_strain * (1.0 + 1e-3) + 2.0 * increment,
            // The run's own steps: its loading ramp, then the run's strain per step (a finer
            // path ramps over the same strain in more steps).
            ramp: run.ramp_steps(&seen) as usize,
        }
    }

    fn path(
        &self,
        run: &RunSpec,
        p0: f64,
        increment: f64,
        ramp: usize,
        until: f64,
    ) -> Result<Vec<PathPoint>, String> {
        affine::stress_path_until(
            &self.lattice,
            p0,
            conditions(run),
            self.rate,
            self.strain,
            increment,
            ramp,
            until,
        )
    }
}

/// The run's recorded cell through the contact law: σxx, σyy, σzz at every sample (or every
/// other one, `stride` 2), from the first sample's cell with no tangential displacement
/// (isotropic consolidation leaves none). `None` when the series has no cell lengths.
fn strain_driven(
    spec: &FccSpec,
    run: &RunSpec,
    series: &Series,
    stride: usize,
    corners: bool,
) -> Option<Vec<[f64; 3]>> {
    let k = run.size.0 as f64;
    let (lx, ly, h) = (
        series.column("lx")?,
        series.column("ly")?,
        series.column("layer_spacing")?,
    );
    let rate = |axis: &str| series.column(&format!("strain_rate_{axis}"));
    let rates: Vec<[f64; 3]> = match (rate("x"), rate("y"), rate("z")) {
        (Some(x), Some(y), Some(z)) => (0..x.len()).map(|i| [x[i], y[i], z[i]]).collect(),
        _ => vec![[0.0; 3]; lx.len()],
    };
    let picked: Vec<usize> = (0..lx.len()).step_by(stride).collect();
    let spacings: Vec<[f64; 3]> = picked.iter().map(|&i| [lx[i] / k, ly[i] / k, h[i]]).collect();
    let rates: Vec<[f64; 3]> = picked.iter().map(|&i| rates[i]).collect();
    // Intervals over which the share of sliding contacts changed (none for a record without it).
    let kinked: Vec<bool> = match series.column("sliding_fraction") {
        Some(sliding) if corners && !sliding.iter().any(|s| s.is_nan()) => {
            let mut kinked = vec![false];
            kinked.extend(
                picked
                    .windows(2)
                    .map(|w| sliding[w[0]..=w[1]].windows(2).any(|p| p[0] != p[1])),
            );
            kinked
        }
        _ => Vec::new(),
    };
    let start = affine::State {
        spacing: *spacings.first()?,
        history: [[0.0; 3]; 6],
    };
    // Sub-steps of about the run's strain per step between samples (a record may hold extra
    // samples between its regular ones, where the contacts' state changes).
    let strain = series.column("axial_strain")?;
    let seen = run.spec(spec);
    let (steps, total) = (seen.steps() as f64, seen.axial_strain);
    let uniform = (steps as usize * stride / lx.len().max(1)).max(1);
    let substeps: Vec<usize> = std::iter::once(0)
        .chain(picked.windows(2).map(|w| {
            let n = (steps * (strain[w[1]] - strain[w[0]]).abs() / total).round();
            if n.is_finite() {
                n.max(1.0) as usize
            } else {
                uniform
            }
        }))
        .collect();
    let responses = affine::strain_path(
        &lattice(&run.spec(spec), run.mu),
        &start,
        &spacings,
        &rates,
        &kinked,
        &substeps,
    );
    Some(responses.iter().map(|r| r.stress).collect())
}

/// The strain-driven comparison of a run over its first `homogeneous` samples.
pub struct Driven {
    /// max over samples and components of |σ_run − σ_law| / p0.
    pub deviation: f64,
    /// The same reference at half the sample density, against the full one: a bound on what
    /// interpolating between samples costs, / p0.
    pub interpolation: f64,
    /// The same reference with the intervals where contacts start or stop sliding followed
    /// smoothly instead of along their corners, against the full one, / p0.
    pub spread: f64,
    pub sample: usize,
    pub component: &'static str,
    /// How many samples were compared.
    pub compared: usize,
    /// With contact dashpots, the first sample at which a contact slides, where the comparison
    /// stops (see `strain_driven_deviation`).
    pub sliding_from: Option<usize>,
}

/// Where a viscous law's comparison stops: the first sample at which a contact slides. A sliding
/// contact's spring takes up its dashpot's share of the capped force at the step it slides, so
/// once contacts slide (and later stick again, or a family joins them) the stress depends on the
/// strain rates of steps between samples, which the record does not hold: at 200 samples,
/// Barreto's lattice with e = 0.1 departed from its recorded cell by up to 1.5e-3 of p0 there,
/// in 7 of 14 runs beyond the interpolation bound, which does not converge with the sample
/// density. Before any contact slides the springs follow the path's shape and the dashpots the
/// sample's own rate, both in the record. `None` for no limit; `Err(())` for a viscous series
/// with no sliding fraction to find it by (a graded code that gave none has NaN there).
fn viscous_limit(spec: &FccSpec, run: &RunSpec, series: &Series) -> Result<Option<usize>, ()> {
    if run.spec(spec).restitution >= 1.0 {
        return Ok(None);
    }
    let sliding = series.column("sliding_fraction").ok_or(())?;
    if sliding.iter().any(|s| s.is_nan()) {
        return Err(());
    }
    Ok(sliding.iter().position(|&s| s > 0.0))
}

pub fn strain_driven_deviation(
    spec: &FccSpec,
    run: &RunSpec,
    series: &Series,
    homogeneous: usize,
) -> Option<Driven> {
    if spec.boundary != Boundary::Periodic {
        return None;
    }
    let sliding_from = viscous_limit(spec, run, series).ok()?;
    let full = strain_driven(spec, run, series, 1, true)?;
    let half = strain_driven(spec, run, series, 2, true)?;
    let smooth = strain_driven(spec, run, series, 1, false)?;
    let p0 = run.spec(spec).confining_stress;
    let simulated = [
        series.column("sxx")?,
        series.column("syy")?,
        series.column("szz")?,
    ];
    let judged = homogeneous.min(full.len());
    let sliding_from = sliding_from.filter(|&s| s < judged);
    let n = sliding_from.unwrap_or(judged);
    // Cut by sliding before any sample past the start: no path left to compare.
    if sliding_from.is_some() && n < 2 {
        return None;
    }
    let mut out = Driven {
        deviation: 0.0,
        interpolation: 0.0,
        spread: 0.0,
        sample: 0,
        component: "sxx",
        compared: n,
        sliding_from,
    };
    for i in 0..n {
        for (c, name) in ["sxx", "syy", "szz"].into_iter().enumerate() {
            let d = (simulated[c][i] - full[i][c]).abs() / p0;
            if d > out.deviation {
                (out.deviation, out.sample, out.component) = (d, i, name);
            }
            if i % 2 == 0 {
                let e = (half[i / 2][c] - full[i][c]).abs() / p0;
                out.interpolation = out.interpolation.max(e);
            }
            out.spread = out.spread.max((smooth[i][c] - full[i][c]).abs() / p0);
        }
    }
    Some(out)
}
