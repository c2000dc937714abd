//! LIGGGHTS decks (`pair_style gran model hertz tangential history`, `fix wall/gran`), written for
//! LIGGGHTS-PUBLIC 3.8.0 (Debian's `liggghts`). The linear springs are `model hooke/stiffness` with
//! the case's k_n, k_t and dashpots 2ζ √(k m) as `absolute_damping on` coefficients (`model hooke`
//! derives its stiffness from E, ν, e and a characteristic velocity); the 2D disk is `dimension 2`,
//! where LIGGGHTS' `set density` gives ρ π r² and `fix nve/sphere` I = ½ m r² (both the disk's,
//! unlike LAMMPS'), and `fix enforce2d`. Its Hertz–Mindlin is the case's law itself: Fn = 4/3
//! E* √(R* δ) δ, S_n = 2 E* √(R* δ), k_t = 8 G* √(R* δ), the dashpots −2√(5/6) β √(S m*) v with
//! β = ln e/√(ln² e + π²), E* and G* formed per type pair from `youngsModulus` and `poissonsRatio`
//! (the wall with its own type's), so nothing needs solving for. The traps of its input, each
//! handled where it applies and said in the deck:
//! - a Young's modulus above 1e9 Pa in SI units is refused unless `hard_particles yes`;
//! - a `coefficientRestitution` at or below 0.05 is refused: such a case is refused here first;
//! - the normal force pulls (negative, from the dashpot) unless `limitForce on`, and the wall's
//!   settings come after its `primitive` arguments (before them, `primitive` is an error);
//! - the torque's lever arm is r − δ/2, not r: the friction force is written from the sphere's
//!   force (exact), not from its torque;
//! - `fix wall/gran` must be given the wall's atom type (`primitive type 1`), which is what makes the
//!   wall's E* the case's for a wall of the sphere's material;
//! - `create_atoms single` takes lattice units unless `units box`, and regions default to box units
//!   (a lattice region must say `units lattice`);
//! - `fix print` writes no row at step 0, which the incline's integrated rotation and the FCC's
//!   strain-driven replay start from: a `run 0` and a `print` write it, and the fix appends;
//! - `compute pressure` takes no NULL temperature: a `compute temp` is named, `virial` leaves it out;
//! - `fix deform ... remap x` moves the spheres with the cell, so the tangential springs never see
//!   the deformation: `remap v` with the affine velocity field, as the LAMMPS decks;
//! - there is no stress servo and no `fix halt`: the LAMMPS decks' servo is ported, and the runs are
//!   cut into runs of one step (the settling) or one sample (the shear), each followed by the
//!   check; the later ones `pre no`, since a setup would make `fix deform`'s variable lengths
//!   changes from that run's cell, and the servo counts `step`, since `elapsed` restarts per run.
//! - no variable can combine `compute pair/gran/local`'s columns contact by contact (and Debian's
//!   LIGGGHTS has no Python), so the FCC decks dump the touching contacts' forces and overlaps at
//!   every sample (`dump local`, step 0 included) and the grader derives the elastic energy and the
//!   sliding fraction from them; the compute's columns come in its own order (force_normal,
//!   force_tangential, delta) whatever the keywords' order, and `dump local` writes six digits
//!   (`%g`) unless given a format.
//!
//! Not avoidable in a deck: LIGGGHTS tests the spring alone against μ Fn and, below the cap, adds
//! the tangential dashpot unbounded, so spring plus dashpot can exceed μ Fn in the first steps of a
//! contact, where this engine caps their sum. The disk's dashpot (ζ = 0.3) makes that a friction
//! impulse in its start-up which puts a sliding disk's ω(1 s) 1.9e-3 high at 5° (the contact
//! integrated alone with LIGGGHTS' rule gives its ω to the printed digits).

use super::{lammps, num, Deck};
use crate::analytic::hertz;
use crate::analytic::incline::Shape;
use crate::cases::common::ContactSpec;
use crate::cases::fcc::{FccSpec, Mode, RunSpec};
use crate::cases::incline::{InclineSpec, InitialState};

/// The release the decks are written for.
pub const VERSION: &str = "3.8.0";

/// LIGGGHTS refuses a `coefficientRestitution` at or below this (its sanity check).
pub const LOWEST_RESTITUTION: f64 = 0.05;

/// The damping coefficient LIGGGHTS forms from a restitution: β = ln e/√(ln² e + π²), as the
/// case's law.
pub fn beta(restitution: f64) -> f64 {
    let l = restitution.ln();
    l / (l * l + std::f64::consts::PI.powi(2)).sqrt()
}

fn restitution_ok(e: f64) -> Result<(), String> {
    if e <= LOWEST_RESTITUTION {
        return Err(format!(
            "restitution {e}: LIGGGHTS refuses a coefficientRestitution at or below {LOWEST_RESTITUTION}"
        ));
    }
    Ok(())
}

fn header(title: &str, id: &str, label: &str, what: &str) -> String {
    format!(
        "# demverify export for LIGGGHTS ({VERSION}): case {id}, run {label}.\n# {title}\n# {what}\n\
         # Written by `demverify export`; every departure from the obvious input says why.\n"
    )
}

/// The materials, one atom type: E, ν, e and μ as LIGGGHTS reads them, with why the moduli need
/// `hard_particles`.
fn materials(e: f64, nu: f64, restitution: f64, mu: f64) -> String {
    let (e_star, g_star) = (
        hertz::effective_modulus(e, nu, e, nu),
        hertz::effective_shear_modulus(e, nu, e, nu),
    );
    format!(
        "# One material (atom type 1, the wall's too): LIGGGHTS forms E* = E/(2(1-nu^2)) = {es} Pa and\n\
         # G* = E/(4(2-nu)(1+nu)) = {gs} Pa, and beta = ln e/sqrt(ln^2 e + pi^2) = {b} from e, as the case.\n\
         fix m1 all property/global youngsModulus peratomtype {e}\n\
         fix m2 all property/global poissonsRatio peratomtype {nu}\n\
         fix m3 all property/global coefficientRestitution peratomtypepair 1 {rest}\n\
         fix m4 all property/global coefficientFriction peratomtypepair 1 {mu}\n",
        es = num(e_star),
        gs = num(g_star),
        b = num(beta(restitution)),
        e = num(e),
        nu = num(nu),
        rest = num(restitution),
        mu = num(mu),
    )
}

const PREAMBLE: &str = "units si\n\
# LIGGGHTS refuses a Young's modulus above 1e9 Pa in SI units unless told the particles are hard.\n\
hard_particles yes\n\
atom_style granular\n\
atom_modify map array\n\
# The granular pair needs the ghosts' velocities.\n\
communicate single vel yes\n\
newton off\n";

/// The plane's contact in an incline deck: the model (the pair's and the wall's), its settings,
/// which the wall takes after its primitive's arguments, the material lines with their comment,
/// the submission's description and the static overlap under the weight's normal part.
struct InclineContact {
    model: &'static str,
    settings: &'static str,
    materials: String,
    setting: String,
    static_overlap: f64,
}

/// The linear law's dashpot coefficients against the plane, 2ζ √(k m) for k = k_n, k_t: what
/// `absolute_damping on` takes as `gamman_abs`, `gammat_abs` (m* is the body's mass, the plane's
/// being infinite).
pub fn linear_damping(damping_ratio: f64, kn: f64, kt: f64, mass: f64) -> (f64, f64) {
    let c = 2.0 * damping_ratio;
    (c * (kn * mass).sqrt(), c * (kt * mass).sqrt())
}

fn incline_contact(spec: &InclineSpec, mu: f64, mass: f64, normal: f64) -> Result<InclineContact, String> {
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus: e,
            poisson_ratio: nu,
            restitution,
        } => {
            restitution_ok(restitution)?;
            let e_star = hertz::effective_modulus(e, nu, e, nu);
            Ok(InclineContact {
                model: "hertz",
                settings: "limitForce on",
                materials: materials(e, nu, restitution, mu)
                    + "# limitForce on: the case's normal force never pulls (LIGGGHTS' dashpot otherwise makes it negative).\n",
                setting: format!(
                    "fix wall/gran model hertz tangential history limitForce on, wall atom type 1 (E = {}, ν = {}, e = {restitution}: E* = {} Pa)",
                    num(e),
                    num(nu),
                    num(e_star)
                ),
                static_overlap: hertz::static_overlap(normal, e_star, spec.radius()),
            })
        }
        ContactSpec::Linear {
            normal_stiffness: kn,
            shear_stiffness: kt,
            damping_ratio: zeta,
        } => {
            let (gn, gt) = linear_damping(zeta, kn, kt, mass);
            Ok(InclineContact {
                model: "hooke/stiffness",
                settings: "absolute_damping on limitForce on",
                materials: format!(
                    "# Linear springs, as the case: model hooke/stiffness takes k_n and k_t as they are (model hooke\n\
                     # derives them from E, nu, e and a characteristic velocity). F_n = k_n delta; tangential history\n\
                     # is the spring k_t on the slip integrated since the contact began, capped at mu F_n.\n\
                     fix m1 all property/global kn peratomtypepair 1 {kn}\n\
                     fix m2 all property/global kt peratomtypepair 1 {kt}\n\
                     # Damping: the case's dashpots are 2 zeta sqrt(k m*) v on each spring, zeta = {zeta} of critical, m* the\n\
                     # body's mass (the plane's is infinite). absolute_damping on takes the coefficients themselves:\n\
                     # 2 zeta sqrt(k_n m) = {gn} and 2 zeta sqrt(k_t m) = {gt} N s/m (without it gamman is per unit\n\
                     # effective mass; tangential_damping, on by default, applies gammat_abs). limitForce on: the normal\n\
                     # force never pulls, and the cap is mu times it. Not the case's law, and no setting makes it so:\n\
                     # LIGGGHTS tests the spring alone against the cap and, below it, adds the dashpot unbounded (the\n\
                     # case caps the two together), which gives a body released sliding a fixed extra friction impulse.\n\
                     fix m3 all property/global gamman_abs peratomtypepair 1 {gn}\n\
                     fix m4 all property/global gammat_abs peratomtypepair 1 {gt}\n\
                     fix m5 all property/global coefficientFriction peratomtypepair 1 {mu}\n",
                    kn = num(kn),
                    kt = num(kt),
                    gn = num(gn),
                    gt = num(gt),
                    mu = num(mu),
                ),
                setting: format!(
                    "fix wall/gran model hooke/stiffness tangential history absolute_damping on limitForce on (kn = {} N/m, kt = {} N/m, gamman_abs = {}, gammat_abs = {} N s/m: 2ζ √(k m), ζ = {zeta})",
                    num(kn),
                    num(kt),
                    num(gn),
                    num(gt)
                ),
                static_overlap: normal / kn,
            })
        }
    }
}

/// The incline: one body per friction angle, gravity tilted by β. A sphere on the plane z = 0
/// (rolling about +y); a 2D disk (`dimension 2`) on the plane y = 0 (rolling about −z), per metre
/// of thickness.
pub(super) fn incline(spec: &InclineSpec) -> Result<(Vec<Deck>, String), String> {
    let r = spec.radius();
    let (mass, _) = spec.mass_inertia();
    let beta_angle = spec.angle();
    let normal = mass * spec.gravity * beta_angle.cos();
    let downhill = mass * spec.gravity * beta_angle.sin();
    let disk = spec.shape == Shape::Disk;
    let steps = spec.steps();
    let every = spec.steps_per_sample();
    if !steps.is_multiple_of(every) {
        return Err(format!(
            "{steps} steps are not a whole number of output intervals ({every} steps): the last sample would miss the end"
        ));
    }
    let mut decks = Vec::new();
    let mut setting = String::new();
    for &phi in &spec.friction_deg {
        let label = crate::cases::incline::run_label(phi);
        let output = format!("{label}.txt");
        let mu = phi.to_radians().tan();
        let contact = incline_contact(spec, mu, mass, normal)?;
        let up = match spec.initial_state {
            InitialState::Touching => r,
            InitialState::StaticOverlap => r - contact.static_overlap,
        };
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
        d.push_str(PREAMBLE);
        let state = super::initial_state_words(spec.initial_state);
        let (lo, hi) = (num(-2.0 * spec.diameter), num(2.0 * spec.diameter));
        let (flo, fhi) = (num(-spec.diameter), num(4.0 * spec.diameter));
        if disk {
            d.push_str(&format!(
                "# A 2D disk, per metre of thickness: its mass is rho pi r^2 = {m} kg/m, its forces N/m, its torque N m/m.\n\
                 # The plane is y = 0 and gravity is tilted by beta: downhill is +x and rolling downhill spins about -z,\n\
                 # so the series negate omega_z and the torque.\n\
                 dimension 2\n\
                 # A box of a few diameters, periodic in x (the disk leaves through +x and comes back through -x); z is\n\
                 # the 2D box's thin periodic dimension.\n\
                 boundary p f p\n\
                 region box block {lo} {hi} {flo} {fhi} {zlo} {zhi} units box\n\
                 create_box 1 box\n\
                 # Released {state}. (Without `units box`, create_atoms reads lattice units.)\n\
                 create_atoms 1 single 0 {up} 0 units box\n\
                 # In 2D LIGGGHTS' `set density` gives the disk's mass pi r^2 rho, so the case's density is given as it\n\
                 # is (LAMMPS gives a sphere's mass there and needs density/disc, which LIGGGHTS does not have). The\n\
                 # deck stops if the mass is not the case's.\n\
                 set atom 1 diameter {dia} density {rho}\n\
                 if \"$(abs(mass[1]/{m}-1) > 1e-12)\" then \"print 'mass $(mass[1]), the case has {m}'\" \"quit\"\n",
                m = num(mass),
                zlo = num(-0.5 * spec.diameter),
                zhi = num(0.5 * spec.diameter),
                up = num(up),
                dia = num(spec.diameter),
                rho = num(spec.density),
            ));
        } else {
            d.push_str(&format!(
                "# The plane is z = 0 and gravity is tilted by beta: downhill is +x and rolling downhill spins about +y.\n\
                 # A box of a few diameters, periodic in x and y: the sphere leaves through +x and comes back through -x.\n\
                 boundary p p f\n\
                 region box block {lo} {hi} {lo} {hi} {flo} {fhi} units box\n\
                 create_box 1 box\n\
                 # Released {state}. (Without `units box`, create_atoms reads lattice units.)\n\
                 create_atoms 1 single 0 0 {up} units box\n\
                 set atom 1 diameter {dia} density {rho}\n",
                up = num(up),
                dia = num(spec.diameter),
                rho = num(spec.density),
            ));
        }
        d.push_str(&contact.materials);
        let (integrator, gravity, plane) = if disk {
            (
                "# fix nve/sphere in 2D integrates I = 1/2 m r^2, the disk's (LIGGGHTS' own rule, which has no `disc`\n\
                 # keyword; LAMMPS integrates 2/5 m r^2 there unless given `disc`).\n\
                 fix move all nve/sphere\n",
                format!("{} {} 0", num(beta_angle.sin()), num(-beta_angle.cos())),
                "yplane",
            )
        } else {
            (
                "fix move all nve/sphere\n",
                format!("{} 0 {}", num(beta_angle.sin()), num(-beta_angle.cos())),
                "zplane",
            )
        };
        d.push_str(&format!(
            "# One body has no pair contacts; the pair style gives the neighbour list its cutoff.\n\
             pair_style gran model {model} tangential history {settings}\n\
             pair_coeff * *\n\
             neighbor {skin} bin\n\
             neigh_modify delay 0 every 1 check yes\n\
             timestep {dt}\n\
             {integrator}\
             fix gravity all gravity {g} vector {gravity}\n\
             # The wall is atom type 1, so its properties are the pair's. Its settings must follow the\n\
             # primitive's arguments: before them LIGGGHTS rejects `primitive`.\n\
             fix plane all wall/gran model {model} tangential history primitive type 1 {plane} 0.0 {settings}\n",
            model = contact.model,
            settings = contact.settings,
            skin = num(0.1 * spec.diameter),
            dt = num(spec.timestep),
            g = num(spec.gravity),
        ));
        if disk {
            d.push_str(
                "# Last, after every fix that adds forces: zeroes f_z and the in-plane torques, so the disk stays in the plane.\n\
                 fix flat all enforce2d\n",
            );
        }
        let (axis, sign, fnormal) = if disk { ("z", "-", "fy") } else { ("y", "", "fz") };
        d.push_str(&format!(
            "# The series. LIGGGHTS' wall torque has the lever arm r - delta/2, not r: the friction force is\n\
             # what the plane adds to the weight's downhill part (exact), not the torque over r. The normal\n\
             # force is what the plane adds to the weight's normal part.\n\
             variable time equal time\n\
             compute spin all property/atom omega{axis} tq{axis}\n\
             variable angular_velocity equal {sign}c_spin[1][1]\n\
             variable velocity equal vx[1]\n\
             variable torque equal {sign}c_spin[1][2]\n\
             variable normal_force equal {fnormal}[1]+{mgc}\n\
             variable friction_force equal {mgs}-fx[1]\n\
             # LIGGGHTS' fix print writes no row at step 0, and the grader integrates the angular velocity\n\
             # from the first row: a run of no steps makes the compute current (thermo invokes it), the\n\
             # title and the step-0 row are printed, and the fix appends (a fix print with `file` would\n\
             # truncate the file, and one opened before a print command writes over the print's row).\n\
             thermo_style custom step v_angular_velocity v_torque\n\
             thermo {thermo}\n\
             run 0\n\
             print \"{title}\" file {output} screen no\n\
             print \"{row}\" append {output} screen no\n\
             fix out all print {every} \"{row}\" append {output} screen no\n\
             run {steps}\n",
            title = "# time angular_velocity velocity torque normal_force friction_force",
            row = "${time} ${angular_velocity} ${velocity} ${torque} ${normal_force} ${friction_force}",
            mgc = num(normal),
            mgs = num(downhill),
            thermo = steps.max(1),
        ));
        decks.push(Deck {
            label: label.clone(),
            file: format!("{label}.in"),
            output,
            text: d,
        });
        setting = contact.setting;
    }
    let runs = super::series_files(&decks);
    let columns = super::incline_columns(spec.shape);
    let columns: Vec<(&str, &str)> = columns.iter().map(|(n, u)| (*n, u.as_str())).collect();
    let (integrator, setup) = if disk {
        (
            "velocity Verlet (fix nve/sphere, which in 2D takes I = ½ m r²; fix enforce2d)",
            "dimension 2 (set density gives ρ π r² there), tilted gravity, plane y = 0, box periodic in x",
        )
    } else {
        (
            "velocity Verlet (fix nve/sphere)",
            "tilted gravity, plane z = 0, box periodic in x and y",
        )
    };
    let settings = [
        ("contact_model", setting),
        ("integrator", integrator.into()),
        ("incline_setup", setup.into()),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Liggghts,
            VERSION,
            &runs,
            &columns,
            &settings,
            spec.timestep,
        ),
    ))
}

/// The file of a run's contacts, dumped at every sample.
pub fn contacts_file(label: &str) -> String {
    format!("{label}.contacts")
}

/// `[files.contacts]`: the dump's columns (compute pair/gran/local's force_normal,
/// force_tangential and delta, in that order) and each run's file.
fn contacts_table(decks: &[Deck]) -> String {
    let mut s = String::from(
        "\n# Each run's touching contacts at every sample (dump local): the grader derives elastic_energy and\n\
         # sliding_fraction from them.\n\
         [files.contacts]\n\
         overlap = \"c_pairs[7]\"\n\
         normal_force = [\"c_pairs[1]\", \"c_pairs[2]\", \"c_pairs[3]\"]\n\
         tangential_force = [\"c_pairs[4]\", \"c_pairs[5]\", \"c_pairs[6]\"]\n\n\
         [files.contacts.runs]\n",
    );
    for deck in decks {
        s.push_str(&format!("{} = \"{}\"\n", deck.label, contacts_file(&deck.label)));
    }
    s
}

/// The periodic FCC cell in each of the case's modes, one deck per run; what the decks cannot run
/// is refused first.
pub(super) fn fcc(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    super::periodic_only(spec, "LIGGGHTS")?;
    if spec.restitution < 1.0 {
        restitution_ok(spec.restitution)?;
    }
    let decks = super::fcc_decks(spec, fcc_deck)?;
    let runs = super::series_files(&decks);
    let columns: Vec<(&str, &str)> = super::FCC_COLUMNS
        .into_iter()
        .chain([super::FCC_ENERGY_COLUMNS[0]])
        .collect();
    let (e_star, g_star) = lammps::moduli(spec.youngs_modulus, spec.poisson_ratio);
    let settings = [
        (
            "contact_model",
            format!(
                "pair gran model hertz tangential history limitForce on (E = {}, ν = {}: E* = {} Pa, 8 G* = {} Pa), rotations blocked (fix nve)",
                num(spec.youngs_modulus),
                num(spec.poisson_ratio),
                num(e_star),
                num(8.0 * g_star)
            ),
        ),
        ("integrator", "velocity Verlet (fix nve: translations only)".into()),
        (
            "cell",
            "fix deform remap v, the spheres given the affine velocity field and kicked with its changes".into(),
        ),
        (
            "servo",
            format!("hand-written: lateral strain per step += g/K' (e + Δe), g = {}, K' the isotropic lattice's lateral stiffness over p0", lammps::SERVO_GAIN),
        ),
        (
            "servo_error_max",
            "an upper bound of the largest |σ/p0 − 1| between samples: (Σ over the interval's steps of e^32)^(1/32), at most (steps per sample)^(1/32) times the largest".into(),
        ),
        (
            "local_damping",
            format!("not in LIGGGHTS: the case's {} is left out (on the affine lattice the out-of-balance forces it acts on are round-off)", spec.local_damping),
        ),
    ];
    let mut submission = super::submission(
        super::Engine::Liggghts,
        VERSION,
        &runs,
        &columns,
        &settings,
        spec.timestep,
    );
    // After [files.runs], before the columns.
    let at = submission.find("\n[columns.").unwrap_or(submission.len());
    submission.insert_str(at, &contacts_table(&decks));
    Ok((decks, submission))
}

fn fcc_deck(case: &FccSpec, run: &RunSpec, label: &str) -> Result<Deck, String> {
    let spec = run.spec(case);
    let (k, layers) = run.size;
    let n = k * k * layers;
    let (_, delta) = spec.isotropic_contact();
    let spacing = spec.diameter - delta;
    let dt = run.timestep(&spec);
    let rate = run.strain_rate(&spec);
    let (steps, every) = lammps::sampling(
        (spec.axial_strain / (rate * dt)).ceil() as u64,
        spec.output_points as u64,
    )?;
    let ramp = run.ramp_steps(&spec);
    let p0 = spec.confining_stress;
    let restitution = spec.restitution.min(1.0);
    let stiffness = lammps::lateral_stiffness(&spec, run.mode);
    let gain = lammps::SERVO_GAIN * p0 / stiffness;
    let settle = lammps::SETTLE_STEPS;
    let output = format!("{label}.txt");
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
    let title = "# axial_strain sxx syy szz lx ly layer_spacing strain_rate_x strain_rate_y strain_rate_z servo_error_max kinetic_energy";
    let row = "${eps} ${sxx} ${syy} ${szz} ${lx} ${ly} ${h} ${rx} ${ry} ${rzp} ${emax} ${ke}";
    d.push_str(PREAMBLE);
    d.push_str(&format!(
        "variable p0 equal {p0}\n\
         variable rate equal {rate}\n\
         variable ramp equal {ramp}\n\
         variable nsteps equal {steps}\n\
         boundary p p p\n\
         # Square layers normal to z, layers a/sqrt(2) apart and every other one shifted by (a/2, a/2): all 12\n\
         # contacts at the spacing a = d - delta0 = {a} m of the isotropic state at p0 (delta0 = {delta} m),\n\
         # so the lattice starts in equilibrium at sigma = p0 and needs no consolidation.\n\
         lattice custom {a} a1 1 0 0 a2 0 1 0 a3 0 0 {c} basis 0.25 0.25 0.25 basis 0.75 0.75 0.75\n\
         # LIGGGHTS' regions default to box units: the lattice's are said.\n\
         region box block 0 {k} 0 {k} 0 {half} units lattice\n\
         create_box 1 box\n\
         create_atoms 1 box\n\
         variable made equal count(all)\n\
         if \"${{made}} != {n}\" then \"print 'expected {n} spheres, the lattice made ${{made}}'\" \"quit\"\n\
         set group all diameter {d} density {rho}\n\
         {materials}\
         # limitForce on: the case's normal force never pulls.\n\
         pair_style gran model hertz tangential history limitForce on\n\
         pair_coeff * *\n\
         neighbor {skin} bin\n\
         neigh_modify delay 0 every 1 check yes\n\
         timestep {dt}\n\
         variable lx0 equal $(lx)\n\
         variable ly0 equal $(ly)\n\
         variable lz0 equal $(lz)\n\
         variable cx equal $(0.5*(xlo+xhi))\n\
         variable cy equal $(0.5*(ylo+yhi))\n\
         variable cz equal $(0.5*(zlo+zhi))\n\
         # Rotations blocked, as the case: fix nve integrates translations only, so omega stays 0.\n\
         # (The case's local damping {local} is not in LIGGGHTS; on the affine lattice the out-of-balance\n\
         # forces it acts on are round-off.)\n\
         fix move all nve\n\
         # The stress: the virial alone, compression positive. LIGGGHTS' compute pressure needs a\n\
         # temperature compute (it takes no NULL); `virial` leaves the kinetic part, which is not stress, out.\n\
         compute temp all temp\n\
         compute p all pressure temp virial\n\
         # The touching contacts: normal and tangential force on the first sphere (columns 1-3, 4-6) and the\n\
         # overlap (7), in that order whatever the order of the keywords. The overlaps catch an unstable run;\n\
         # the dump below writes all three for the grader.\n\
         compute pairs all pair/gran/local force_normal force_tangential delta\n\
         compute deepest all reduce max c_pairs[7]\n\
         # The case's own runs consolidate until every |sigma_ii/p0 - 1| stays under 1e-9 for 50 steps. This\n\
         # lattice starts in equilibrium; it is held at rest for {settle} steps and must stay within 1e-9 (above\n\
         # the critical step velocity Verlet amplifies the round-off and it does not: caught, as the case's).\n\
         # LIGGGHTS has no fix halt: the steps are runs of one step, each checked.\n\
         fix rest all ave/time 1 1 1 c_p[1] c_p[2] c_p[3]\n\
         variable unsettled equal (abs(f_rest[1]/${{p0}}-1)>1e-9)||(abs(f_rest[2]/${{p0}}-1)>1e-9)||(abs(f_rest[3]/${{p0}}-1)>1e-9)\n\
         thermo_style custom step c_p[1] c_p[2] c_p[3]\n\
         thermo {settle}\n\
         run 1\n\
         if \"${{unsettled}} > 0.5\" then \"jump SELF stopped\"\n\
         variable s loop {rest}\n\
         label settle\n\
         run 1 pre no post no\n\
         if \"${{unsettled}} > 0.5\" then \"jump SELF stopped\"\n\
         next s\n\
         jump SELF settle\n\
         unfix rest\n\
         reset_timestep 0\n\
         fix p all ave/time 1 1 1 c_p[1] c_p[2] c_p[3]\n\
         variable eps equal 1-lz/${{lz0}}\n\
         variable lx equal lx\n\
         variable ly equal ly\n\
         variable h equal lz/{layers}\n\
         variable sxx equal f_p[1]\n\
         variable syy equal f_p[2]\n\
         variable szz equal f_p[3]\n\
         # LIGGGHTS' fix print writes no row at step 0, which the strain-driven replay starts from: a run\n\
         # of no steps computes the stresses, and the row is printed with the rates that are zero before\n\
         # the shear (the fix defined after it appends; one opened before would write over the row).\n\
         # The contacts at every sample, step 0 included, so that snapshot k is the series' row k (a dump\n\
         # writes once per step, however many runs start there). The grader derives the elastic energy\n\
         # (sum of 0.4 |f_n| delta) and the sliding fraction from them; every digit, since the cap test is\n\
         # to 1e-9 (dump local writes %g, six digits, unless told).\n\
         dump contacts all local {every} {contacts} c_pairs[1] c_pairs[2] c_pairs[3] c_pairs[4] c_pairs[5] c_pairs[6] c_pairs[7]\n\
         dump_modify contacts format \"%.17g %.17g %.17g %.17g %.17g %.17g %.17g\"\n\
         run 0\n\
         print \"{title}\" file {output} screen no\n\
         print \"${{eps}} ${{sxx}} ${{syy}} ${{szz}} ${{lx}} ${{ly}} ${{h}} 0 0 0 0 0\" append {output} screen no\n",
        contacts = contacts_file(label),
        a = num(spacing),
        delta = num(delta),
        c = num(std::f64::consts::SQRT_2),
        half = layers / 2,
        d = num(spec.diameter),
        rho = num(spec.density),
        materials = materials(spec.youngs_modulus, spec.poisson_ratio, restitution, run.mu),
        skin = num(0.1 * spec.diameter),
        dt = num(dt),
        local = spec.local_damping,
        rest = settle - 1,
        title = title,
        output = output,
    ));
    let axisymmetric = run.mode == Mode::Axisymmetric;
    let (error, bound) = if axisymmetric {
        (
            "(c_p[1]+c_p[2])/(2*${p0})-1",
            "(abs(c_p[1]/${p0}-1)/1e-3)^32+(abs(c_p[2]/${p0}-1)/1e-3)^32",
        )
    } else {
        ("c_p[1]/${p0}-1", "(abs(c_p[1]/${p0}-1)/1e-3)^32")
    };
    // The LAMMPS deck's servo, counting `step` (reset to 0 above) where LAMMPS counts `elapsed`,
    // which restarts with every one of these runs of one sample.
    d.push_str(
        &lammps::servo_lines(&spec, run, gain, stiffness, error)
            .replace("elapsed", "step")
            .replace(
                "fix ave/time of one step.\n",
                "fix ave/time of one step.\n\
                 # `step` counts the shear's steps (reset to 0 above): the run is cut into runs of one sample\n\
                 # each, and `elapsed` would restart with every one.\n",
            ),
    );
    // The y axis: with x (axisymmetric), fixed (plane strain), or its own servo on b.
    let (ky, ry, ydeform, ay) = match run.mode {
        Mode::Axisymmetric => (
            "mass*v_dr/dt*(y-v_cy)",
            "f_snap[1]",
            "y variable v_dly v_vly ",
            "0.5*(f_snap[1]+v_r)",
        ),
        Mode::PlaneStrain => ("0.0", "0.0", "", "0.0"),
        Mode::TrueTriaxial => (
            "mass*v_dsy/dt*(y-v_cy)",
            "f_snap[3]",
            "y variable v_dly v_vly ",
            "0.5*(f_snap[3]+v_s)",
        ),
    };
    let snap = if run.mode == Mode::TrueTriaxial {
        "v_r v_e v_s v_ey"
    } else {
        "v_r v_e"
    };
    d.push_str(&format!(
        "# remap v keeps the spheres' velocities about the affine field, which they must carry: they start\n\
         # at rest and every change of a rate is given to them as a kick m (r_n - r_(n-1)) (x - c)/dt at the\n\
         # step that decides it (post_force, before the drift it governs). remap x, the obvious choice,\n\
         # moves them with the cell instead, so their tangential springs never see the deformation and the\n\
         # friction drops out.\n\
         variable dr equal (step>0)*(v_r-f_snap[1])\n\
         variable drz equal v_rz-v_rzp\n\
         variable kx atom mass*v_dr/dt*(x-v_cx)\n\
         variable ky atom {ky}\n\
         variable kz atom mass*v_drz/dt*(z-v_cz)\n\
         fix kick all addforce v_kx v_ky v_kz\n\
         # An upper bound of the largest |sigma/p0 - 1| since the last sample: the 32-norm over the interval's\n\
         # steps (at most ({every} steps)^(1/32) = {over:.3} times the largest).\n\
         variable e32 equal {bound}\n\
         fix emax all ave/time 1 {every} {every} v_e32\n\
         variable rx equal f_snap[1]\n\
         variable ry equal {ry}\n\
         variable emax equal 1e-3*({every}*f_emax)^(1/32)\n\
         # The kinetic energy the judge reads to stop where the lattice leaves the homogeneous path (above\n\
         # 1e-9 of the elastic): that of the motion about the affine field, as the case's own runs give it.\n\
         # At the output the velocities have taken half of this step's kick, so the field's rate is the mean\n\
         # of the last step's and this one's. The elastic energy and the sliding fraction need the contacts\n\
         # one by one, which no LIGGGHTS variable can combine: the contacts are dumped below and the grader\n\
         # derives both from them.\n\
         variable wx equal 0.5*(f_snap[1]+v_r)\n\
         variable wy equal {ay}\n\
         variable wz equal 0.5*(v_rz+v_rzp)\n\
         variable kin atom 0.5*mass*((vx-v_wx*(x-v_cx))^2+(vy-v_wy*(y-v_cy))^2+(vz-v_wz*(z-v_cz))^2)\n\
         compute kin all reduce sum v_kin\n\
         variable ke equal c_kin\n\
         fix out all print {every} \"{row}\" append {output} screen no\n\
         fix snap all ave/time 1 1 1 {snap}\n\
         # The cell for the next step, from the rates just decided: the spheres drift by u (x - c) in it.\n\
         # fix deform's variable lengths are changes from the cell it had when it was defined: every run\n\
         # after the first is `pre no`, so that it is not set up anew (a setup would take the cell of that\n\
         # run's start).\n\
         variable dlx equal lx*(1+f_snap[1]*dt)-${{lx0}}\n\
         variable vlx equal f_snap[1]*lx\n\
         variable dly equal ly*(1+{ry}*dt)-${{ly0}}\n\
         variable vly equal {ry}*ly\n\
         variable dlz equal lz*(1+v_rz*dt)-${{lz0}}\n\
         variable vlz equal v_rz*lz\n\
         fix cell all deform 1 x variable v_dlx v_vlx {ydeform}z variable v_dlz v_vlz remap v\n\
         # Caught unstable, as the case's own runs: an overlap beyond 5 % of the radius or a cell length off\n\
         # by half, checked at every sample (LIGGGHTS has no fix halt).\n\
         variable lost equal (c_deepest>{limit})||(abs(lx/${{lx0}}-1)>0.5)||(abs(ly/${{ly0}}-1)>0.5)||(abs(lz/${{lz0}}-1)>0.5)\n\
         thermo_style custom step v_eps v_e f_p[3] v_lost\n\
         thermo {every}\n\
         run {every}\n\
         if \"${{lost}} > 0.5\" then \"jump SELF stopped\"\n\
         variable chunk loop {chunks}\n\
         label shear\n\
         run {every} pre no post no\n\
         if \"${{lost}} > 0.5\" then \"jump SELF stopped\"\n\
         next chunk\n\
         jump SELF shear\n\
         jump SELF done\n\
         label stopped\n\
         # A run that stopped is a header without rows, which the grader reads as caught.\n\
         print \"{title}\" file {output} screen no\n\
         print \"stopped at step $(step): caught unstable\"\n\
         label done\n",
        over = (every as f64 * if axisymmetric { 2.0 } else { 1.0 }).powf(1.0 / 32.0),
        limit = num(0.05 * spec.radius()),
        chunks = steps / every - 1,
    ));
    Ok(Deck {
        label: label.to_string(),
        file: format!("{label}.in"),
        output,
        text: d,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn beta_is_the_case_s_damping_coefficient() {
        for e in [0.051, 0.5, 0.9] {
            assert!((beta(e) - hertz::restitution_beta(e)).abs() < 1e-15, "{e}");
        }
        assert_eq!(beta(1.0), 0.0);
    }

    #[test]
    fn a_restitution_liggghts_refuses_is_refused_first() {
        assert!(restitution_ok(0.051).is_ok());
        let why = restitution_ok(0.05).unwrap_err();
        assert!(why.contains("0.05"), "{why}");
    }

    #[test]
    fn the_one_type_material_gives_the_case_s_moduli() {
        let text = materials(6e10, 0.2, 0.051, 0.2);
        // E* = E/(2(1 − ν²)) = 3.125e10 Pa for a sphere on a wall of its own material.
        assert!(text.contains("E* = E/(2(1-nu^2)) = 3.125e10 Pa"), "{text}");
        assert!(text.contains("youngsModulus peratomtype 6e10\n"));
        assert!(text.contains("coefficientRestitution peratomtypepair 1 5.1e-2\n"));
    }

    #[test]
    fn the_incline_deck_writes_friction_from_the_force_and_the_weight() {
        let text = include_str!("../../tests/fixtures/lammps-incline-short.toml");
        let case = crate::cases::parse(std::path::Path::new("i.toml"), text).unwrap();
        let spec = case.as_any().downcast_ref::<InclineSpec>().unwrap();
        let (decks, submission) = incline(spec).unwrap();
        let (m, _) = spec.mass_inertia();
        let (g, b) = (spec.gravity, spec.angle());
        let deck = &decks[0].text;
        // m g sin β − f_x: the plane's friction, exact whatever the lever arm.
        let line = format!("variable friction_force equal {}-fx[1]\n", num(m * g * b.sin()));
        assert!(deck.contains(&line), "{deck}");
        let line = format!("variable normal_force equal fz[1]+{}\n", num(m * g * b.cos()));
        assert!(deck.contains(&line), "{deck}");
        // tan 10° for the first run, and the box of four diameters, periodic in x and y.
        assert!(deck.contains(&format!("peratomtypepair 1 {}\n", num(10f64.to_radians().tan()))));
        assert!(deck.contains("region box block -2e-3 2e-3 -2e-3 2e-3 -1e-3 4e-3 units box\n"));
        assert!(submission.contains("name = \"LIGGGHTS\""));
    }

    #[test]
    fn the_linear_law_s_dashpots_are_2_zeta_sqrt_k_m_as_absolute_coefficients() {
        let m = 2650.0 * std::f64::consts::PI;
        let (gn, gt) = linear_damping(0.3, 1e10, 1e9, m);
        // The engine's own law against the plane (m* = m), and the LAMMPS deck's coefficients.
        let law = crate::engine::contact::LinearSpring {
            normal_stiffness: 1e10,
            shear_stiffness: 1e9,
            damping_ratio: 0.3,
            friction: 0.1,
        };
        use crate::engine::contact::ContactLaw;
        let c = law.coefficients(1e-6, 1.0, m);
        assert!((gn / c.normal_damping - 1.0).abs() < 1e-14, "{gn}");
        assert!((gt / c.tangential_damping - 1.0).abs() < 1e-14, "{gt}");
        assert!((gn / 5_474_558.787_267_393 - 1.0).abs() < 1e-13, "{gn}");
        assert!((gt / 1_731_207.495_225_417_2 - 1.0).abs() < 1e-13, "{gt}");
    }

    #[test]
    fn the_disk_deck_is_2d_with_the_disk_s_mass_and_the_linear_springs() {
        let spec = crate::export::disk_case();
        let (decks, submission) = incline(&spec).unwrap();
        assert_eq!(decks.len(), spec.friction_deg.len());
        assert_eq!(decks[0].label, "friction_5deg");
        let d = &decks[0].text;
        for line in [
            "dimension 2\n",
            "boundary p f p\n",
            // r = 1 m touching the plane y = 0.
            "create_atoms 1 single 0 1e0 0 units box\n",
            // In 2D LIGGGHTS' own `set density` is ρ π r² (checked in the deck against 2650 π).
            "set atom 1 diameter 2e0 density 2.65e3\n",
            "mass[1]/8.325220532012952e3-1",
            "fix m1 all property/global kn peratomtypepair 1 1e10\n",
            "fix m2 all property/global kt peratomtypepair 1 1e9\n",
            "fix m3 all property/global gamman_abs peratomtypepair 1 5.474558787267393e6\n",
            "fix m4 all property/global gammat_abs peratomtypepair 1 1.7312074952254172e6\n",
            "pair_style gran model hooke/stiffness tangential history absolute_damping on limitForce on\n",
            "fix move all nve/sphere\n",
            "fix gravity all gravity 9.81e0 vector 7.071067811865475e-1 -7.071067811865476e-1 0\n",
            "fix plane all wall/gran model hooke/stiffness tangential history primitive type 1 yplane 0.0 absolute_damping on limitForce on\n",
            "variable angular_velocity equal -c_spin[1][1]\n",
            "variable torque equal -c_spin[1][2]\n",
            "variable normal_force equal fy[1]+5.774970315091699e4\n",
        ] {
            assert!(d.contains(line), "{line}\n{d}");
        }
        // tan 5° for the first run; no Young's modulus (hooke/stiffness takes none).
        assert!(d.contains(&format!(
            "coefficientFriction peratomtypepair 1 {}\n",
            num(5f64.to_radians().tan())
        )));
        assert!(!d.contains("youngsModulus"));
        // enforce2d after every fix that adds forces.
        assert!(d.find("fix flat all enforce2d").unwrap() > d.find("fix plane").unwrap());
        // Per metre of thickness, as the grader requires of a 2D code.
        assert!(
            submission.contains("[columns.torque]\nunit = \"N m/m\""),
            "{submission}"
        );
        assert!(submission.contains("[columns.normal_force]\nunit = \"N/m\""));
        assert!(submission.contains("hooke/stiffness"));
    }

    #[test]
    fn a_static_overlap_release_of_the_disk_starts_at_m_g_cos_beta_over_k_n() {
        let mut spec = crate::export::disk_case();
        spec.initial_state = InitialState::StaticOverlap;
        let (decks, _) = incline(&spec).unwrap();
        let y = crate::export::number_after(&decks[0].text, "create_atoms 1 single 0 ");
        assert!(((1.0 - y) / 5.774_970_315_091_7e-6 - 1.0).abs() < 1e-9, "{y}");
    }
}
