//! YADE scripts (`Ip2_FrictMat_FrictMat_MindlinPhys`, `Law2_ScGeom_MindlinPhys_Mindlin`), written
//! for 2023.02a (Debian's `yade`), run as `yade -n -x <script>.py`. The traps of that law, each
//! avoided where it applies and said in the script:
//! - a wall's contact takes R = r/2 (a wall's refR1 is 0, replaced by the sphere's radius) where a
//!   plane is R* = r: both stiffnesses come out √(1/2) of the case's, so the materials are given
//!   √2 E, which makes E_pair √(r/2) the case's E* √r;
//! - the `en`/`es` damping lets the normal force pull (a bounce at e = 0.051 comes back at 0.051,
//!   the case's law, which never pulls, at 0.215) and damps tangentially with the normal
//!   coefficient: the `betan`/`betas` path is the case's dashpots and cut, at betan = betas =
//!   √(5/6) |β|;
//! - not avoidable: the law caps the tangential spring alone and adds the tangential dashpot
//!   beyond the cap while the spring is under it (the case caps the two together), so a sphere
//!   released sliding gains a fixed extra friction impulse in its first contact periods;
//! - NewtonIntegrator's default local damping of 0.2 is set to 0;
//! - leapfrog keeps velocities half a step behind the positions: the series bring them to the
//!   sample's step, and the run starts from v(−dt/2) so that it is velocity Verlet's trajectory.
//!
//! - `utils.sphere` takes no `blockedDOFs`: it is set on the state; a periodic cell refuses a body
//!   whose box exceeds half the cell, which a 4-layer cell's spheres do with the collider's default
//!   sweep margin (half a radius): 5 % of the radius;
//! - not avoidable: the law's tangential spring is incremental (ΔF = −k_s(δ) Δu), the case's the
//!   current stiffness times the whole displacement (F = −k_t(δ) ξ): where the overlaps change
//!   under a stuck contact, as in the FCC cell before its peak, the two part (the peak, all contacts
//!   sliding, is the same).
//!
//! The linear springs (a sphere's or the 2D disk's) are `ViscElMat` given kn, ks, cn, cs with
//! `Law2_ScGeom_ViscElPhys_Basic`: the contact takes each from the two materials in series, so the
//! material holds twice the case's values; that law caps the spring alone too (a sliding disk's
//! ω(1 s) ends 1.9e-3 high at 5°, the contact integrated alone with that rule gives it to 1e-11).
//! The disk is a sphere held in the xz plane (`blockedDOFs = 'yXZ'`) with its mass and inertia set
//! by hand to ρ π r² and ½ m r² per metre of thickness (`utils.sphere` gives a sphere's).
//!
//! The law's own expressions, which the rest relies on (`kno` = 4/3 E_pair √R with E_pair =
//! E_a E_b/((1 − ν_a²) E_b + (1 − ν_b²) E_a); `kso` = 2 √(4R) G/(2 − ν) with G and ν averaged;
//! k_n = 3/2 kno √δ = 2 E* a, k_s = kso √δ = 8 G* a for one material), are checked in the tests.

use super::{num, CaseExport, Deck};
use crate::analytic::hertz;
use crate::analytic::incline::Shape;
use crate::cases::common::ContactSpec;
use crate::cases::fcc::{FccSpec, Mode, RunSpec};
use crate::cases::incline::{InclineSpec, InitialState};

/// The release the scripts are written for.
pub const VERSION: &str = "2023.02a";

const INCLINE_BODY: &str = include_str!("yade/incline.py");
const INCLINE_LINEAR_BODY: &str = include_str!("yade/incline_linear.py");
const FCC_BODY: &str = include_str!("yade/fcc.py");

/// The factor on E that makes a sphere-on-wall contact's stiffnesses the case's: YADE takes R =
/// r/2 for it, the case R* = r, and both stiffnesses go as E √R.
pub const WALL_MODULUS_FACTOR: f64 = std::f64::consts::SQRT_2;

/// YADE's `kno` for two materials (E, ν) at R: 4/3 E_pair √R.
pub fn yade_kno(a: (f64, f64), b: (f64, f64), r: f64) -> f64 {
    let e = a.0 * b.0 / ((1.0 - a.1 * a.1) * b.0 + (1.0 - b.1 * b.1) * a.0);
    4.0 / 3.0 * e * r.sqrt()
}

/// YADE's `kso` for two materials (E, ν) at R: 2 √(4R) G/(2 − ν), G and ν the two's means.
pub fn yade_kso(a: (f64, f64), b: (f64, f64), r: f64) -> f64 {
    let g = 0.5 * (a.0 / (2.0 * (1.0 + a.1)) + b.0 / (2.0 * (1.0 + b.1)));
    let nu = 0.5 * (a.1 + b.1);
    2.0 * (4.0 * r).sqrt() * g / (2.0 - nu)
}

/// `betan` (and `betas`) for the case's dashpot at restitution `e`: YADE's damping is
/// 2 √(m k) betan with k = 2 E* a (normal) or 8 G* a (tangential), the case's 2 √(5/6) |β| √(S m*).
pub fn betan(restitution: f64) -> Result<f64, String> {
    if !(restitution > 0.0 && restitution <= 1.0) {
        return Err(format!(
            "restitution {restitution}: the dashpot is written for 0 < e ≤ 1"
        ));
    }
    Ok((5.0f64 / 6.0).sqrt() * hertz::restitution_beta(restitution).abs())
}

/// `run-all.sh`: each script in its case's folder, one after the other, its output in
/// `<run>.log`; a script that fails is named and the others still run.
pub fn run_all(exports: &[CaseExport]) -> String {
    let mut s = String::from(
        "#!/bin/sh\n\
         # Runs every script of this export with YADE, each in its case's folder, and says which failed.\n\
         # YADE is the command: YADE=\"yade -j 4\" sh run-all.sh runs each script on 4 OpenMP threads.\n\
         # Grade a case afterwards with the command printed for it.\n\
         cd \"$(dirname \"$0\")\" || exit 2\n\
         YADE=${YADE:-yade}\n\
         failed=0\n\
         run() { # case folder, script\n  \
           (cd \"$1\" && $YADE -n -x \"$2\" >\"${2%.py}.log\" 2>&1 </dev/null) || { echo \"failed: $1/$2 (see $1/${2%.py}.log)\" >&2; failed=1; }\n\
         }\n",
    );
    for case in exports {
        for deck in &case.decks {
            s.push_str(&format!("run {} {}\n", case.id, deck.file));
        }
        s.push_str(&format!(
            "echo \"grade: demverify grade {} {}\"\n",
            super::shell_word(&case.case_file.display().to_string()),
            case.id
        ));
    }
    s.push_str("exit $failed\n");
    s
}

fn header(title: &str, id: &str, label: &str, what: &str) -> String {
    format!(
        "# demverify export for YADE ({VERSION}): case {id}, run {label}.\n# {title}\n# {what}\n\
         # Written by `demverify export`; every departure from the obvious script says why.\n\
         # Run: yade -n -x <this file>\n"
    )
}

fn py_str(s: &str) -> String {
    format!("'{}'", s.replace('\\', "\\\\").replace('\'', "\\'"))
}

/// The incline: one body per friction angle on the wall z = 0, gravity tilted by β. A 2D disk is a
/// sphere held in the xz plane with the disk's mass and inertia per metre of thickness.
pub(super) fn incline(spec: &InclineSpec) -> Result<(Vec<Deck>, String), String> {
    let disk = spec.shape == Shape::Disk;
    let r = spec.radius();
    let (mass, inertia) = spec.mass_inertia();
    let beta = spec.angle();
    let g = spec.gravity;
    let normal = mass * g * beta.cos();
    let contact = incline_contact(spec, mass, normal)?;
    let (z0, a0z) = match spec.initial_state {
        InitialState::Touching => (r, -g * beta.cos()),
        InitialState::StaticOverlap => (r - contact.static_overlap, 0.0),
    };
    let steps = spec.steps();
    let every = spec.steps_per_sample();
    if !steps.is_multiple_of(every) {
        return Err(format!(
            "{steps} steps are not a whole number of output intervals ({every} steps): the last sample would miss the end"
        ));
    }
    let mut decks = Vec::new();
    for &phi in &spec.friction_deg {
        let label = crate::cases::incline::run_label(phi);
        let output = format!("{label}.csv");
        let mut d = header(
            &spec.common.title,
            &spec.common.id,
            &label,
            &format!(
                "A {} (d = {} m, rho = {} kg/m^3) released on a plane inclined by {} deg, friction angle {phi} deg.",
                if disk { "2D disk" } else { "sphere" },
                num(spec.diameter),
                num(spec.density),
                spec.angle_deg
            ),
        );
        d.push_str(&format!(
            "# The plane is the wall z = 0 and gravity is tilted by beta: downhill is +x and rolling downhill\n\
             # spins about +y. Released {state}.\n\
             {what}\
             {materials}\
             RHO = {rho}{rho_why}\n\
             MU = {mu}  # tan of the friction angle\n\
             R = {r}\n\
             Z0 = {z0}\n\
             MASS = {mass}{per}\n\
             INERTIA = {inertia}{inertia_why}\n\
             GX = {gx}\n\
             GZ = {gz}\n\
             A0Z = {a0z}  # the body's acceleration normal to the plane at t = 0\n\
             DT = {dt}\n\
             STEPS = {steps}\n\
             EVERY = {every}\n\
             OUTPUT = {output}\n",
            state = super::initial_state_words(spec.initial_state),
            what = if disk {
                "# A 2D disk, per metre of thickness: its mass is kg/m, its forces N/m, its torque N m/m; YADE\n\
                 # has no disk, and the script holds a sphere in the xz plane with the disk's mass and inertia.\n\
                 DISK = True\n"
            } else if matches!(spec.contact, ContactSpec::Linear { .. }) {
                "DISK = False\n"
            } else {
                ""
            },
            materials = contact.variables,
            rho = num(spec.density),
            rho_why = if disk {
                "  # the material's; the body's mass is MASS, set by hand"
            } else {
                ""
            },
            mu = num(phi.to_radians().tan()),
            r = num(r),
            z0 = num(z0),
            mass = num(mass),
            per = if disk { "  # rho pi r^2, per metre of thickness" } else { "" },
            inertia = num(inertia),
            inertia_why = if disk { "  # 1/2 m r^2, the disk's" } else { "" },
            gx = num(g * beta.sin()),
            gz = num(-g * beta.cos()),
            a0z = num(a0z),
            dt = num(spec.timestep),
            output = py_str(&output),
        ));
        d.push_str(contact.body);
        decks.push(Deck {
            label: label.clone(),
            file: format!("{label}.py"),
            output,
            text: d,
        });
    }
    let runs = super::series_files(&decks);
    let columns = super::incline_columns(spec.shape);
    let columns: Vec<(&str, &str)> = columns.iter().map(|(n, u)| (*n, u.as_str())).collect();
    let setup = if disk {
        "tilted gravity, wall z = 0; the 2D disk a sphere held in the xz plane (blockedDOFs 'yXZ') with the disk's mass ρ π r² and inertia ½ m r² set by hand"
    } else {
        "tilted gravity, wall z = 0"
    };
    let settings = [
        ("contact_model", contact.setting),
        (
            "integrator",
            "leapfrog (NewtonIntegrator, damping 0) from v(−dt/2), velocities brought to the sample's step"
                .into(),
        ),
        ("incline_setup", setup.into()),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Yade,
            VERSION,
            &runs,
            &columns,
            &settings,
            spec.timestep,
        ),
    ))
}

/// The plane's contact in an incline script: the variables the body reads, the body itself, the
/// submission's description and the static overlap under the weight's normal part.
struct InclineContact {
    variables: String,
    body: &'static str,
    setting: String,
    static_overlap: f64,
}

/// The linear law's dashpot coefficients against the plane, 2ζ √(k m) for k = k_n, k_t (m* is
/// the body's mass, the plane's being infinite): ViscElPhys' `cn` and `cs`.
pub fn linear_damping(damping_ratio: f64, kn: f64, kt: f64, mass: f64) -> (f64, f64) {
    let c = 2.0 * damping_ratio;
    (c * (kn * mass).sqrt(), c * (kt * mass).sqrt())
}

fn incline_contact(spec: &InclineSpec, mass: f64, normal: f64) -> Result<InclineContact, String> {
    let r = spec.radius();
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus: e,
            poisson_ratio: nu,
            restitution,
        } => {
            if spec.shape == Shape::Disk {
                return Err(
                    "a 2D disk with Hertz–Mindlin: the YADE scripts give the disk linear springs only".into(),
                );
            }
            let b = betan(restitution)?;
            let e_star = hertz::effective_modulus(e, nu, e, nu);
            Ok(InclineContact {
                variables: format!(
                    "E = {e}  # Pa, the sphere's and the plane's (E* = E/(2(1-nu^2)) = {es} Pa)\n\
                     NU = {nu}\n\
                     BETAN = {b}  # sqrt(5/6) |ln e| / sqrt(ln^2 e + pi^2), e = {restitution}\n",
                    e = num(e),
                    es = num(e_star),
                    nu = num(nu),
                    b = num(b),
                ),
                body: INCLINE_BODY,
                setting: format!(
                    "Ip2_FrictMat_FrictMat_MindlinPhys(betan = betas = {} for e = {restitution}), Law2_ScGeom_MindlinPhys_Mindlin; FrictMat young {} (√2 E: a wall's contact takes R = r/2) for E* = {} Pa",
                    num(b),
                    num(WALL_MODULUS_FACTOR * e),
                    num(e_star)
                ),
                static_overlap: hertz::static_overlap(normal, e_star, r),
            })
        }
        ContactSpec::Linear {
            normal_stiffness: kn,
            shear_stiffness: kt,
            damping_ratio: zeta,
        } => {
            let (cn, cs) = linear_damping(zeta, kn, kt, mass);
            Ok(InclineContact {
                variables: format!(
                    "KN = {kn}  # N/m, the contact's normal spring\n\
                     KS = {kt}  # N/m, its tangential spring\n\
                     # The dashpots 2 zeta sqrt(k m*), zeta = {zeta} of critical, m* the body's mass (the plane's is infinite).\n\
                     CN = {cn}  # N s/m\n\
                     CS = {cs}  # N s/m\n",
                    kn = num(kn),
                    kt = num(kt),
                    cn = num(cn),
                    cs = num(cs),
                ),
                body: INCLINE_LINEAR_BODY,
                setting: format!(
                    "Ip2_ViscElMat_ViscElMat_ViscElPhys, Law2_ScGeom_ViscElPhys_Basic; ViscElMat kn, ks, cn, cs twice the case's (the contact takes the two materials in series) for kn = {} N/m, ks = {} N/m, cn = {}, cs = {} N s/m (2ζ √(k m), ζ = {zeta})",
                    num(kn),
                    num(kt),
                    num(cn),
                    num(cs)
                ),
                static_overlap: normal / kn,
            })
        }
    }
}

/// The periodic FCC cell in each of the case's modes, one script per run.
pub(super) fn fcc(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    super::periodic_only(spec, "YADE")?;
    let decks = super::fcc_decks(spec, fcc_script)?;
    let runs = super::series_files(&decks);
    let columns: Vec<(&str, &str)> = super::FCC_COLUMNS
        .into_iter()
        .chain(super::FCC_ENERGY_COLUMNS)
        .chain([("sliding_fraction", "1")])
        .collect();
    let settings = [
        (
            "contact_model",
            "Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin (kno = 4/3 E* √R*, ks = 8 G* a for one material), rotations blocked (blockedDOFs XYZ)".to_string(),
        ),
        ("integrator", "leapfrog (NewtonIntegrator, damping 0)".into()),
        ("cell", "O.periodic, O.cell.velGrad with homoDeform 2 (the affine field in the velocities)".into()),
        (
            "servo",
            format!("hand-written (PyRunner each step): lateral strain rate += g/K' (e + Δe)/dt, g = {}, K' the isotropic lattice's lateral stiffness over p0 (x and y together axisymmetric, x alone in plane strain, y fixed; in true triaxial y has the same loop on σyy − p0 − b (σzz − p0))", super::lammps::SERVO_GAIN),
        ),
        (
            "energies",
            "kinetic_energy: about the affine field (state.vel − velGrad · state.pos, the field the cell gave the velocities); elastic_energy: Σ 0.4 |phys.normalForce| penetrationDepth (the Hertz spring's force, the dashpot apart); sliding_fraction: the real contacts with phys.isSliding over all real contacts".into(),
        ),
        (
            "servo_error_max",
            "an upper bound of the largest |σ/p0 − 1| between samples (σxx and σyy axisymmetric, σxx otherwise): (Σ over the interval's steps of e^32)^(1/32)".into(),
        ),
        (
            "local_damping",
            format!("left out (0): the case's {} acts on round-off on the affine lattice", spec.local_damping),
        ),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Yade,
            VERSION,
            &runs,
            &columns,
            &settings,
            spec.timestep,
        ),
    ))
}

fn fcc_script(case: &FccSpec, run: &RunSpec, label: &str) -> Result<Deck, String> {
    use super::lammps::{lateral_stiffness, sampling, SERVO_GAIN, SETTLE_STEPS};
    let spec = run.spec(case);
    let (k, layers) = run.size;
    if !layers.is_multiple_of(2) {
        return Err(format!(
            "{layers} layers: the lattice is built two layers at a time"
        ));
    }
    let n = k * k * layers;
    let (_, delta) = spec.isotropic_contact();
    let dt = run.timestep(&spec);
    let rate = run.strain_rate(&spec);
    let (steps, every) = sampling(
        (spec.axial_strain / (rate * dt)).ceil() as u64,
        spec.output_points as u64,
    )?;
    let p0 = spec.confining_stress;
    let b = if spec.restitution < 1.0 {
        betan(spec.restitution)?
    } else {
        0.0
    };
    let stiffness = lateral_stiffness(&spec, run.mode);
    let gain = SERVO_GAIN * p0 / stiffness;
    // Runs of the time-step study above the critical step must be caught: check every step.
    let halt_every = if run.timestep_fraction.is_some_and(|f| f >= 1.0) {
        1
    } else {
        10
    };
    let output = format!("{label}.csv");
    let mut d = header(
        &case.common.title,
        &case.common.id,
        label,
        &format!(
            "FCC lattice of {k} x {k} x {layers} = {n} spheres (d = {} m, rho = {} kg/m^3), periodic cell, mu = {}, {} loading at p0 = {} Pa.",
            num(spec.diameter),
            num(spec.density),
            run.mu,
            run.mode.name(),
            num(p0)
        ),
    );
    d.push_str(&format!(
        "E = {e}\n\
         NU = {nu}\n\
         RHO = {rho}\n\
         MU = {mu}\n\
         D = {dd}\n\
         MASS = {mass}\n\
         K = {k}  # spheres along x and y in a layer\n\
         LAYERS = {layers}\n\
         HALF = {half}  # pairs of layers\n\
         N = {n}\n\
         SPACING = {a}  # d - delta0, delta0 = {delta} m the overlap at p0\n\
         BETAN = {b}\n\
         DT = {dt}\n\
         P0 = {p0}\n\
         RATE = {rate}\n\
         RAMP = {ramp}\n\
         STEPS = {steps}\n\
         EVERY = {every}\n\
         MODE = {mode}  # {what}\n\
         B = {b_value}  # true triaxial: sigma_yy = p0 + B (sigma_zz - p0)\n\
         GAIN = {gain}  # g/K', g = {g}, K' = {kp} the isotropic lattice's lateral stiffness over p0 (this mode's strain)\n\
         SETTLE = {settle}\n\
         HALT_EVERY = {halt_every}\n\
         OUTPUT = {output}\n",
        e = num(spec.youngs_modulus),
        nu = num(spec.poisson_ratio),
        rho = num(spec.density),
        mu = num(run.mu),
        dd = num(spec.diameter),
        mass = num(spec.mass()),
        half = layers / 2,
        a = num(spec.diameter - delta),
        delta = num(delta),
        b = num(b),
        dt = num(dt),
        p0 = num(p0),
        rate = num(rate),
        ramp = run.ramp_steps(&spec),
        gain = num(gain),
        g = SERVO_GAIN,
        kp = num(stiffness / p0),
        mode = py_str(run.mode.name()),
        what = match run.mode {
            Mode::Axisymmetric => "x and y strain alike, their mean stress held at p0",
            Mode::PlaneStrain => "sigma_xx held at p0, y fixed",
            Mode::TrueTriaxial => "sigma_xx held at p0, sigma_yy on b, each with its own loop",
        },
        b_value = num(run.b.unwrap_or(0.0)),
        settle = SETTLE_STEPS,
        output = py_str(&output),
    ));
    d.push_str(FCC_BODY);
    Ok(Deck {
        label: label.to_string(),
        file: format!("{label}.py"),
        output,
        text: d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wall_factor_makes_yade_s_stiffnesses_the_case_s() {
        let (e, nu, r) = (6e10, 0.2, 5e-4);
        let e_star = hertz::effective_modulus(e, nu, e, nu);
        let g_star = hertz::effective_shear_modulus(e, nu, e, nu);
        let m = (WALL_MODULUS_FACTOR * e, nu);
        // Sphere on a wall: YADE's R is r/2; the case's plane R* = r.
        let kno = yade_kno(m, m, r / 2.0);
        let kso = yade_kso(m, m, r / 2.0);
        assert!((kno / (4.0 / 3.0 * e_star * r.sqrt()) - 1.0).abs() < 1e-14);
        assert!((kso / (8.0 * g_star * r.sqrt()) - 1.0).abs() < 1e-14);
        // Without the factor, √(1/2) of it (as YADE measured: 0.7071).
        let plain = yade_kno((e, nu), (e, nu), r / 2.0);
        assert!((plain / (4.0 / 3.0 * e_star * r.sqrt()) - 0.5f64.sqrt()).abs() < 1e-14);
        // Two spheres (R = R* = r/2) need no factor: k_n = 3/2 kno √δ = 2 E* a, k_s = 8 G* a.
        let rs = r / 2.0;
        let d: f64 = 1e-7;
        let a = (rs * d).sqrt();
        assert!((1.5 * yade_kno((e, nu), (e, nu), rs) * d.sqrt() / (2.0 * e_star * a) - 1.0).abs() < 1e-14);
        assert!((yade_kso((e, nu), (e, nu), rs) * d.sqrt() / (8.0 * g_star * a) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn betan_is_the_case_s_dashpot() {
        // 2 √(m k) betan = 2 √(5/6) |β| √(k m).
        let b = betan(0.051).unwrap();
        assert!((b / ((5.0f64 / 6.0).sqrt() * 0.6873) - 1.0).abs() < 1e-3, "{b}");
        assert_eq!(betan(1.0).unwrap(), 0.0);
        assert!(betan(0.0).is_err() && betan(1.5).is_err());
    }

    #[test]
    fn the_disk_script_is_a_held_sphere_with_the_disk_s_mass_and_inertia() {
        let spec = crate::export::disk_case();
        let (decks, submission) = incline(&spec).unwrap();
        assert_eq!(decks.len(), spec.friction_deg.len());
        assert_eq!(decks[1].label, "friction_10deg");
        let d = &decks[1].text;
        let m = 2650.0 * std::f64::consts::PI;
        for line in [
            "DISK = True\n".to_string(),
            // ρ π r² and ½ m r² (r = 1 m), not utils.sphere's 4/3 π r³ ρ and 2/5 m r².
            format!("MASS = {}  #", num(m)),
            format!("INERTIA = {}  #", num(0.5 * m)),
            "KN = 1e10  #".into(),
            "KS = 1e9  #".into(),
            // 2ζ √(k m), the engine's dashpots against the plane.
            "CN = 5.474558787267393e6  #".into(),
            "CS = 1.7312074952254172e6  #".into(),
            format!("MU = {}  #", num(10f64.to_radians().tan())),
            "Z0 = 1e0\n".into(),
            "b.state.blockedDOFs = 'yXZ'".into(),
            "ViscElMat(kn=2.0 * KN, ks=2.0 * KS, cn=2.0 * CN, cs=2.0 * CS".into(),
            "[Law2_ScGeom_ViscElPhys_Basic()]".into(),
            "NewtonIntegrator(damping=0.0".into(),
        ] {
            assert!(d.contains(&line), "{line}\n{d}");
        }
        assert!(
            submission.contains("[columns.torque]\nunit = \"N m/m\""),
            "{submission}"
        );
        assert!(submission.contains("[columns.friction_force]\nunit = \"N/m\""));
        assert!(submission.contains("ViscElPhys"));
    }

    #[test]
    fn a_static_overlap_release_of_the_disk_starts_at_m_g_cos_beta_over_k_n() {
        let mut spec = crate::export::disk_case();
        spec.initial_state = InitialState::StaticOverlap;
        let (decks, _) = incline(&spec).unwrap();
        let z = crate::export::number_after(&decks[0].text, "Z0 = ");
        assert!(((1.0 - z) / 5.774_970_315_091_7e-6 - 1.0).abs() < 1e-9, "{z}");
        assert!(decks[0].text.contains("A0Z = 0e0"));
    }

    #[test]
    fn the_modes_set_their_own_servo_and_the_submission_maps_the_energies() {
        use crate::export::lammps::{lateral_stiffness, SERVO_GAIN};
        let text = include_str!("../../cases/fcc-truetriaxial-barreto2009.toml");
        let case = crate::cases::parse(std::path::Path::new("b.toml"), text).unwrap();
        let spec = case.as_any().downcast_ref::<FccSpec>().unwrap();
        let (decks, submission) = fcc(spec).unwrap();
        assert_eq!(decks.len(), 14, "2 frictions × (plane strain + 6 b-values)");
        let plane = decks.iter().find(|d| d.label == "plane_strain_mu0p1").unwrap();
        assert!(plane.text.contains("MODE = 'plane_strain'"), "{}", plane.text);
        let tt = decks
            .iter()
            .find(|d| d.label.starts_with("true_triaxial") && d.label.contains("b0p3"))
            .unwrap();
        assert!(tt.text.contains("MODE = 'true_triaxial'") && tt.text.contains("B = 3e-1 "));
        // Each mode's gain is of the strain its servo applies: x alone is softer than x and y.
        let gain = |d: &Deck| -> f64 { crate::export::number_after(&d.text, "GAIN = ") };
        let expected = |s: &FccSpec, m| SERVO_GAIN * s.confining_stress / lateral_stiffness(s, m);
        for d in [plane, tt] {
            assert!((gain(d) / expected(spec, Mode::PlaneStrain) - 1.0).abs() < 1e-12);
        }
        let axi = crate::cases::parse(
            std::path::Path::new("k.toml"),
            include_str!("../../tests/fixtures/yade-fcc-small.toml"),
        )
        .unwrap();
        let axi = axi.as_any().downcast_ref::<FccSpec>().unwrap();
        let (a, _) = fcc(axi).unwrap();
        assert!(a[0].text.contains("MODE = 'axisymmetric'"));
        assert!((gain(&a[0]) / expected(axi, Mode::Axisymmetric) - 1.0).abs() < 1e-12);
        assert!(expected(axi, Mode::Axisymmetric) < expected(axi, Mode::PlaneStrain));
        for column in ["kinetic_energy", "elastic_energy"] {
            assert!(
                submission.contains(&format!("[columns.{column}]\nunit = \"J\"")),
                "{submission}"
            );
        }
        assert!(submission.contains("[columns.sliding_fraction]"));
    }
}
