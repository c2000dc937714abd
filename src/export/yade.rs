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
//! The walls-z column keeps the spheres' E and gives the walls their own material, E/(√2 − 1), so
//! that the pair's E_pair √(r/2) is the case's E* √r; the walls' infinite boxes need the collider's
//! `allowBiggerThanPeriod`, and the cell's z period is left several diameters beyond the top wall.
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
use crate::cases::fcc::{Boundary, FccSpec, Mode, RunSpec};
use crate::cases::incline::{InclineSpec, InitialState};

/// The release the scripts are written for.
pub const VERSION: &str = "2023.02a";

const INCLINE_BODY: &str = include_str!("yade/incline.py");
const INCLINE_LINEAR_BODY: &str = include_str!("yade/incline_linear.py");
const FCC_BODY: &str = include_str!("yade/fcc.py");
const WALLS_BODY: &str = include_str!("yade/walls.py");

/// The factor on E that makes a sphere-on-wall contact's stiffnesses the case's: YADE takes R =
/// r/2 for it, the case R* = r, and both stiffnesses go as E √R.
pub const WALL_MODULUS_FACTOR: f64 = std::f64::consts::SQRT_2;

/// The factor on E of the walls' own material in the wall-bounded column, whose spheres keep E:
/// at YADE's R = r/2 the pair's E_pair = E E_w/((1 − ν²)(E + E_w)) must be √2 E* = √2 E/(2(1 − ν²)),
/// so E_w/(E + E_w) = 1/√2 and E_w = E/(√2 − 1).
pub const WALL_MATERIAL_FACTOR: f64 = 1.0 / (std::f64::consts::SQRT_2 - 1.0);

/// Steps the walls-z script's consolidation may take to settle, as the case's own runs.
const CONSOLIDATION_MAX: u64 = 20_000;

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

/// The periodic FCC cell in each of the case's modes, one script per run; the walls-z column in
/// the axisymmetric mode.
pub(super) fn fcc(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    match spec.boundary {
        Boundary::WallsZ => return walls(spec),
        Boundary::Bounded => {
            return Err("boundary = \"bounded\": the YADE scripts are written for the periodic cell and the walls-z column only (a bounded block's faces carry p0 as forces, which no script applies)".into())
        }
        Boundary::Periodic => {}
    }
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

/// The columns the walls-z script writes, in its CSV's order.
const WALLS_COLUMNS: [(&str, &str); 16] = [
    ("axial_strain", "1"),
    ("sxx", "Pa"),
    ("syy", "Pa"),
    ("szz", "Pa"),
    ("servo_error", "1"),
    ("servo_error_max", "1"),
    ("lx", "m"),
    ("ly", "m"),
    ("layer_spacing", "m"),
    ("strain_rate_x", "1/s"),
    ("strain_rate_y", "1/s"),
    ("strain_rate_z", "1/s"),
    ("wall_szz", "Pa"),
    ("kinetic_energy", "J"),
    ("elastic_energy", "J"),
    ("sliding_fraction", "1"),
];

/// The column between frictionless walls at z = 0 and z = height, periodic in x and y: the
/// axisymmetric mode only, as the case's files have it.
fn walls(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    if let Some(m) = spec.modes.iter().find(|m| **m != Mode::Axisymmetric) {
        return Err(format!(
            "mode {} between walls: the YADE walls-z script is written for the axisymmetric mode only (the cases' files have no other)",
            m.name()
        ));
    }
    let decks = super::fcc_decks(spec, walls_script)?;
    let runs = super::series_files(&decks);
    let settings = [
        (
            "contact_model",
            format!("Ip2_FrictMat_FrictMat_MindlinPhys, Law2_ScGeom_MindlinPhys_Mindlin, rotations blocked (blockedDOFs XYZ); walls: utils.wall of a frictionless FrictMat of young E/(√2 − 1) = {} (a wall's contact takes R = r/2: with it the pair's kno is the case's 4/3 E* √r)", num(WALL_MATERIAL_FACTOR * spec.youngs_modulus)),
        ),
        (
            "integrator",
            format!("leapfrog (NewtonIntegrator, damping {}: Cundall's, on the velocity about the cell's lateral affine field)", spec.local_damping),
        ),
        (
            "cell",
            "O.periodic with a z period several diameters beyond the top wall (no image meets the column), velGrad lateral only (homoDeform 2), InsertionSortCollider(allowBiggerThanPeriod) for the walls; the walls' velocities set each step".into(),
        ),
        (
            "servo",
            format!("hand-written (PyRunner each step): lateral strain rate += g/K' (e + Δe)/dt on the whole column's (σxx + σyy)/(2 p0) − 1, g = {}; consolidation with the walls fixed until |σ/p0 − 1| < 1e-9 on x and y for 50 steps", super::lammps::SERVO_GAIN),
        ),
        (
            "interior",
            "sxx, syy, szz, layer_spacing: the lattice between the first and last layers' centres (in-layer contacts at (L − 1)/L), at the samples; strain_rate_z from the walls' speeds; wall_szz the mean of the walls' forces over lx ly; kinetic_energy about the walls' linear velocity field".into(),
        ),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Yade,
            VERSION,
            &runs,
            &WALLS_COLUMNS,
            &settings,
            spec.timestep,
        ),
    ))
}

fn walls_script(case: &FccSpec, run: &RunSpec, label: &str) -> Result<Deck, String> {
    use super::lammps::{lateral_stiffness, sampling, SERVO_GAIN};
    let spec = run.spec(case);
    let (k, layers) = run.size;
    if layers < 3 {
        return Err(format!(
            "{layers} layers: the column's interior needs at least three"
        ));
    }
    let n = k * k * layers;
    let (_, delta) = spec.isotropic_contact();
    let a = spec.diameter - delta;
    let h = a / std::f64::consts::SQRT_2;
    let gap = spec.radius() - spec.wall_overlap();
    let height = 2.0 * gap + (layers - 1) as f64 * h;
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
    let stiffness = lateral_stiffness(&spec, Mode::Axisymmetric);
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
            "FCC column of {k} x {k} x {layers} = {n} spheres (d = {} m, rho = {} kg/m^3) between frictionless walls, periodic in x and y, mu = {}, axisymmetric loading at p0 = {} Pa.",
            num(spec.diameter),
            num(spec.density),
            run.mu,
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
         N = {n}\n\
         SPACING = {a}  # d - delta0, delta0 = {delta} m the overlap at p0\n\
         H = {h}  # the layer spacing, SPACING/sqrt(2)\n\
         GAP = {gap}  # an end layer's centre from its wall: r less the overlap carrying 2 sqrt(2) f0\n\
         HEIGHT = {height}  # the walls' gap, 2 GAP + (LAYERS - 1) H\n\
         CELL_Z = {cell_z}  # the cell's z period: HEIGHT + 4 D\n\
         E_WALL = {e_wall}  # E/(sqrt(2) - 1): with R = r/2 the wall contact's kno is 4/3 E* sqrt(r)\n\
         BETAN = {b}\n\
         DAMPING = {damping}  # the case's local damping\n\
         DT = {dt}\n\
         P0 = {p0}\n\
         RATE = {rate}  # the axial strain rate the walls close at\n\
         RAMP = {ramp}  # steps over which their speed ramps up (50 wave transits)\n\
         STEPS = {steps}\n\
         EVERY = {every}\n\
         GAIN = {gain}  # g/K', g = {g}, K' = {kp} the isotropic lattice's lateral stiffness over p0\n\
         CONSOLIDATION_MAX = {cmax}\n\
         HALT_EVERY = {halt_every}\n\
         OUTPUT = {output}\n",
        e = num(spec.youngs_modulus),
        nu = num(spec.poisson_ratio),
        rho = num(spec.density),
        mu = num(run.mu),
        dd = num(spec.diameter),
        mass = num(spec.mass()),
        a = num(a),
        delta = num(delta),
        h = num(h),
        gap = num(gap),
        height = num(height),
        cell_z = num(height + 4.0 * spec.diameter),
        e_wall = num(WALL_MATERIAL_FACTOR * spec.youngs_modulus),
        b = num(b),
        damping = num(spec.local_damping),
        dt = num(dt),
        p0 = num(p0),
        rate = num(rate),
        ramp = run.ramp_steps(&spec),
        steps = steps,
        every = every,
        gain = num(SERVO_GAIN * p0 / stiffness),
        g = SERVO_GAIN,
        kp = num(stiffness / p0),
        cmax = CONSOLIDATION_MAX,
        output = py_str(&output),
    ));
    d.push_str(WALLS_BODY);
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
    fn the_wall_material_makes_the_column_s_wall_contact_the_case_s() {
        let (e, nu, r) = (6e10, 0.2, 2.54e-3);
        let e_star = hertz::effective_modulus(e, nu, e, nu);
        // Spheres of E on a wall of E/(√2 − 1): YADE's R = r/2, the case's plane R* = r.
        let kno = yade_kno((e, nu), (WALL_MATERIAL_FACTOR * e, nu), r / 2.0);
        assert!((kno / (4.0 / 3.0 * e_star * r.sqrt()) - 1.0).abs() < 1e-14);
        assert!((WALL_MATERIAL_FACTOR - (1.0 + std::f64::consts::SQRT_2)).abs() < 1e-14);
        // The spheres' own contacts keep E.
        let rs = r / 2.0;
        assert!((yade_kno((e, nu), (e, nu), rs) / (4.0 / 3.0 * e_star * rs.sqrt()) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn the_walls_script_has_the_case_s_column() {
        let text = include_str!("../../cases/fcc-walls-otsubo2016.toml");
        let case = crate::cases::parse(std::path::Path::new("o.toml"), text).unwrap();
        let spec = case.as_any().downcast_ref::<FccSpec>().unwrap();
        let (decks, submission) = fcc(spec).unwrap();
        assert_eq!(decks.len(), 3, "one run per friction");
        let d = &decks[0].text;
        let run = spec.runs()[0];
        let num_of = |key: &str| crate::export::number_after(d, key);
        let gap = spec.radius() - spec.wall_overlap();
        let (_, delta) = spec.isotropic_contact();
        let h = (spec.diameter - delta) / std::f64::consts::SQRT_2;
        assert!((num_of("GAP = ") / gap - 1.0).abs() < 1e-15);
        assert!((num_of("HEIGHT = ") / (2.0 * gap + 19.0 * h) - 1.0).abs() < 1e-15);
        assert!(num_of("CELL_Z = ") > num_of("HEIGHT = ") + 2.0 * spec.diameter);
        assert!((num_of("E_WALL = ") / (WALL_MATERIAL_FACTOR * spec.youngs_modulus) - 1.0).abs() < 1e-15);
        assert_eq!(num_of("DAMPING = "), 0.2);
        assert_eq!(num_of("RAMP = ") as u64, run.ramp_steps(spec));
        assert!(d.contains("allowBiggerThanPeriod=True"));
        assert!(d.contains("NewtonIntegrator(damping=DAMPING)"));
        assert!(d.contains("O.cell.velGrad = Matrix3(u, 0, 0, 0, u, 0, 0, 0, 0)"));
        for column in ["servo_error", "wall_szz", "layer_spacing", "sliding_fraction"] {
            assert!(
                submission.contains(&format!("[columns.{column}]")),
                "{submission}"
            );
        }
        // Another mode between walls is refused, naming it.
        let mut other = spec.clone();
        other.modes = vec![Mode::PlaneStrain];
        assert!(fcc(&other).unwrap_err().contains("plane_strain"));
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
