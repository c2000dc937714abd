//! LIGGGHTS decks (`pair_style gran model hertz tangential history`, `fix wall/gran`), written for
//! LIGGGHTS-PUBLIC 3.8.0 (Debian's `liggghts`). Its Hertz–Mindlin is the case's law itself: Fn = 4/3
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
//! - `create_atoms single` takes lattice units unless `units box`.
//!
//! Not avoidable in a deck: LIGGGHTS tests the spring alone against μ Fn and, below the cap, adds
//! the tangential dashpot unbounded, so spring plus dashpot can exceed μ Fn in the first steps of a
//! contact, where this engine caps their sum.

use super::{num, CaseExport, Deck};
use crate::analytic::hertz;
use crate::analytic::incline::Shape;
use crate::cases::common::ContactSpec;
use crate::cases::fcc::{Boundary, FccSpec, Mode};
use crate::cases::incline::{InclineSpec, InitialState};
use crate::cases::CaseFile;

/// The release the decks are written for.
pub const VERSION: &str = "3.8.0";

/// LIGGGHTS refuses a `coefficientRestitution` at or below this (its sanity check).
pub const LOWEST_RESTITUTION: f64 = 0.05;

/// The decks of a case, or why LIGGGHTS cannot run it from this exporter.
pub fn export(file: &CaseFile) -> Result<CaseExport, String> {
    let any = file.spec.as_any();
    let id = file.spec.common().id.clone();
    let refuse = |why: String| format!("{}: case {id}: {why}", file.path.display());
    let (decks, submission) = if let Some(spec) = any.downcast_ref::<InclineSpec>() {
        incline(spec).map_err(refuse)?
    } else if let Some(spec) = any.downcast_ref::<FccSpec>() {
        fcc(spec).map_err(refuse)?
    } else {
        return Err(refuse(format!(
            "kind `{}` has no LIGGGHTS deck",
            file.spec.common().kind
        )));
    };
    Ok(CaseExport {
        id,
        case_file: file.path.clone(),
        decks,
        submission,
    })
}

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

/// The incline: one sphere per friction angle on the plane z = 0, gravity tilted by β.
fn incline(spec: &InclineSpec) -> Result<(Vec<Deck>, String), String> {
    if spec.shape == Shape::Disk {
        return Err(
            "a 2D disk: the LIGGGHTS decks are written for spheres only (no `dimension 2` deck yet)".into(),
        );
    }
    let ContactSpec::HertzMindlin {
        youngs_modulus: e,
        poisson_ratio: nu,
        restitution,
    } = spec.contact
    else {
        return Err("a linear contact law: the LIGGGHTS decks are written for Hertz–Mindlin only".into());
    };
    restitution_ok(restitution)?;
    let e_star = hertz::effective_modulus(e, nu, e, nu);
    let r = spec.radius();
    let (mass, _) = spec.mass_inertia();
    let beta_angle = spec.angle();
    let normal = mass * spec.gravity * beta_angle.cos();
    let downhill = mass * spec.gravity * beta_angle.sin();
    let z0 = match spec.initial_state {
        InitialState::Touching => r,
        InitialState::StaticOverlap => r - hertz::static_overlap(normal, e_star, r),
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
        let output = format!("{label}.txt");
        let mu = phi.to_radians().tan();
        let mut d = header(
            &spec.common.title,
            &spec.common.id,
            &label,
            &format!(
                "A sphere (d = {} m, rho = {} kg/m^3) released on a plane inclined by {} deg, friction angle {phi} deg.",
                num(spec.diameter),
                num(spec.density),
                spec.angle_deg
            ),
        );
        d.push_str(PREAMBLE);
        d.push_str(&format!(
            "# The plane is z = 0 and gravity is tilted by beta: downhill is +x and rolling downhill spins about +y.\n\
             # A box of a few diameters, periodic in x and y: the sphere leaves through +x and comes back through -x.\n\
             boundary p p f\n\
             region box block {lo} {hi} {lo} {hi} {zlo} {zhi} units box\n\
             create_box 1 box\n\
             # Released {state}. (Without `units box`, create_atoms reads lattice units.)\n\
             create_atoms 1 single 0 0 {z0} units box\n\
             set atom 1 diameter {d} density {rho}\n\
             {materials}\
             # limitForce on: the case's normal force never pulls (LIGGGHTS' dashpot otherwise makes it negative).\n\
             # One sphere has no pair contacts; the pair style gives the neighbour list its cutoff.\n\
             pair_style gran model hertz tangential history limitForce on\n\
             pair_coeff * *\n\
             neighbor {skin} bin\n\
             neigh_modify delay 0 every 1 check yes\n\
             timestep {dt}\n\
             fix move all nve/sphere\n\
             fix gravity all gravity {g} vector {sx} 0 {sz}\n\
             # The wall is atom type 1, so its E* and G* are the pair's. Its settings (limitForce) must follow the\n\
             # primitive's arguments: before them LIGGGHTS rejects `primitive`.\n\
             fix plane all wall/gran model hertz tangential history primitive type 1 zplane 0.0 limitForce on\n\
             # The series. LIGGGHTS' wall torque has the lever arm r - delta/2, not r: the friction force is\n\
             # what the plane adds to the weight's downhill part (exact), not the torque over r. The normal\n\
             # force is what the plane adds to the weight's normal part.\n\
             variable time equal time\n\
             compute spin all property/atom omegay tqy\n\
             variable angular_velocity equal c_spin[1][1]\n\
             variable velocity equal vx[1]\n\
             variable torque equal c_spin[1][2]\n\
             variable normal_force equal fz[1]+{mgc}\n\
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
            lo = num(-2.0 * spec.diameter),
            hi = num(2.0 * spec.diameter),
            zlo = num(-spec.diameter),
            zhi = num(4.0 * spec.diameter),
            state = match spec.initial_state {
                InitialState::Touching => "touching the plane (zero overlap), at rest",
                InitialState::StaticOverlap => "at rest at the static overlap of m g cos(beta)",
            },
            z0 = num(z0),
            d = num(spec.diameter),
            rho = num(spec.density),
            materials = materials(e, nu, restitution, mu),
            skin = num(0.1 * spec.diameter),
            dt = num(spec.timestep),
            g = num(spec.gravity),
            sx = num(beta_angle.sin()),
            sz = num(-beta_angle.cos()),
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
    }
    let runs: Vec<(String, String)> = decks
        .iter()
        .map(|d| (d.label.clone(), d.output.clone()))
        .collect();
    let columns = [
        ("time", "s"),
        ("angular_velocity", "rad/s"),
        ("velocity", "m/s"),
        ("torque", "N m"),
        ("normal_force", "N"),
        ("friction_force", "N"),
    ];
    let settings = [
        (
            "contact_model",
            format!(
                "fix wall/gran model hertz tangential history limitForce on, wall atom type 1 (E = {}, ν = {}, e = {restitution}: E* = {} Pa)",
                num(e),
                num(nu),
                num(e_star)
            ),
        ),
        ("integrator", "velocity Verlet (fix nve/sphere)".into()),
        ("incline_setup", "tilted gravity, plane z = 0, box periodic in x and y".into()),
    ];
    Ok((decks, submission(&runs, &columns, &settings, spec.timestep)))
}

/// The periodic FCC cell: what the decks cannot run is refused first.
fn fcc(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    if spec.boundary != Boundary::Periodic {
        let name = match spec.boundary {
            Boundary::WallsZ => "walls-z",
            _ => "bounded",
        };
        return Err(format!(
            "boundary = \"{name}\": the LIGGGHTS decks are written for the periodic cell only"
        ));
    }
    if let Some(m) = spec.modes.iter().find(|m| **m == Mode::TrueTriaxial) {
        return Err(format!(
            "mode {}: the decks' servo holds σxx and σyy at p0; a servo on b is not written",
            m.name()
        ));
    }
    if spec.modes.contains(&Mode::PlaneStrain) {
        return Err("mode plane_strain: the decks write no kinetic and elastic energies, which the judge needs to stop where the lattice leaves the homogeneous path after a plane-strain peak".into());
    }
    Err("the periodic FCC cell: no LIGGGHTS deck yet (its servo needs `fix halt`, which LIGGGHTS 3.8 lacks, replaced)".into())
}

fn submission(
    runs: &[(String, String)],
    columns: &[(&str, &str)],
    settings: &[(&str, String)],
    timestep: f64,
) -> String {
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut s = format!(
        "# Written by `demverify export --engine liggghts`: maps the decks' series onto the case's.\n\
         [code]\nname = \"LIGGGHTS\"\nversion = {}\ntimestep_s = {}\n",
        quote(&format!("the installed liggghts (decks written for {VERSION})")),
        num(timestep)
    );
    for (k, v) in settings {
        s.push_str(&format!("{k} = {}\n", quote(v)));
    }
    // LIGGGHTS' fix print writes the title line alone, which the lammps-print reader takes.
    s.push_str("\n[files]\nformat = \"lammps-print\"\n\n[files.runs]\n");
    for (label, file) in runs {
        s.push_str(&format!("{label} = {}\n", quote(file)));
    }
    for (name, unit) in columns {
        s.push_str(&format!("\n[columns.{name}]\nunit = {}\n", quote(unit)));
    }
    s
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
}
