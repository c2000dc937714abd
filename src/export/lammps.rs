//! LAMMPS decks (`pair_style granular`, `fix wall/gran granular`), written for the 29 Sep 2021
//! release (Debian's `lammps`). The traps of that input, each avoided where it applies and said
//! in the deck:
//! - `fix wall/gran granular hertz/material E e ν` forms the wall's E* with (1 − ν) where (1 − ν²)
//!   belongs (20 % too stiff at ν = 0.2): the deck gives the wall E/(1 + ν), which makes it the
//!   case's E* for a wall of the sphere's material;
//! - with that E the wall's `tangential mindlin NULL` stiffness is not 8 G* either: k_t = 8 G* is
//!   given explicitly (for the pairs too, so that the deck states it);
//! - `damping tsuji` reads its argument as a restitution but maps it through a polynomial fit that
//!   is not the case's Hertz–Mindlin dashpot (0.051 damps as e ≈ 0.18): the argument is solved for
//!   so that the damping coefficient is the case's;
//! - `fix deform ... remap x` moves the spheres with the cell, so the tangential springs, which
//!   integrate the relative velocity, never see the deformation: `remap v`, with the affine
//!   velocity field given to the spheres and kept up as the servo changes the rates;
//! - there is no stress servo for a periodic cell: a hand-written one (a `fix ave/time` snapshot as
//!   its memory, `fix deform` driven by variables) holds σxx (and σyy) at p0;
//! - `fix nve` integrates translations only: rotations stay blocked where the case blocks them;
//! - in 2D, `set density` gives a sphere's mass and `fix nve/sphere` a sphere's inertia, 2/5 m r²:
//!   the disk deck sets `density/disc` (ρ π r², checked in the deck) and `fix nve/sphere disc`
//!   (½ m r²);
//! - the linear law's dashpots 2ζ √(k m*) are `damping tsuji` with its argument solved for α = 2ζ
//!   and the tangential one scaled by √(k_t/k_n).

use std::f64::consts::SQRT_2;

use super::{num, Deck};
use crate::analytic::hertz;
use crate::analytic::incline::Shape;
use crate::cases::common::ContactSpec;
use crate::cases::fcc::{FccSpec, Mode, RunSpec};
use crate::cases::incline::{InclineSpec, InitialState};

/// The release the decks are written for.
pub const VERSION: &str = "29 Sep 2021";

/// E* and G* of two bodies of one material.
pub fn moduli(e: f64, nu: f64) -> (f64, f64) {
    (
        hertz::effective_modulus(e, nu, e, nu),
        hertz::effective_shear_modulus(e, nu, e, nu),
    )
}

/// The Young's modulus to give `fix wall/gran granular hertz/material` so that it forms the E* of
/// a wall of the sphere's material: it takes (1 − ν) where (1 − ν²) belongs, so E/(1 + ν).
pub fn wall_modulus(e: f64, nu: f64) -> f64 {
    e / (1.0 + nu)
}

/// The polynomial `damping tsuji` maps its argument through (Tsuji 1992): the damping coefficient
/// is α(x) √(m* k_n) with k_n = 4/3 E* a.
pub fn tsuji_alpha(x: f64) -> f64 {
    1.2728 - 4.2783 * x + 11.087 * x * x - 22.348 * x.powi(3) + 27.467 * x.powi(4) - 18.022 * x.powi(5)
        + 4.8218 * x.powi(6)
}

/// The coefficient α the case's dashpot needs: 2√(5/6) |β| √(S_n m*) with S_n = 2 E* a is
/// α √(m* 4/3 E* a) with α = √5 |β|.
pub fn needed_alpha(restitution: f64) -> f64 {
    5f64.sqrt() * hertz::restitution_beta(restitution).abs()
}

/// The `damping tsuji` argument whose coefficient is the case's dashpot at restitution `e`
/// (bisection on [−1, 1], where the fit decreases); `None` where the fit cannot reach it.
pub fn tsuji_argument(restitution: f64) -> Option<f64> {
    tsuji_solve(needed_alpha(restitution))
}

/// The `damping` part of a Hertz–Mindlin `pair_coeff` or wall, with its tangential damping factor
/// (x_γt: the tangential dashpot over the normal one, √(S_t/S_n) = √(4 G*/E*) in the case's law)
/// and the lines of comment that explain them.
struct Damping {
    normal_argument: f64,
    tangential_factor: f64,
    keyword: &'static str,
    comment: String,
}

fn damping(restitution: Option<f64>, e_star: f64, g_star: f64) -> Result<Damping, String> {
    let Some(e) = restitution.filter(|e| *e < 1.0) else {
        return Ok(Damping {
            normal_argument: 0.0,
            tangential_factor: 0.0,
            keyword: "damping viscoelastic",
            comment: "# No contact damping in the case: viscoelastic damping with a zero coefficient.\n"
                .into(),
        });
    };
    let x = tsuji_argument(e).ok_or_else(|| {
        format!("restitution {e}: LAMMPS' tsuji fit cannot give its damping coefficient √5 |β| = {:.4} with an argument in [−1, 1]", needed_alpha(e))
    })?;
    let factor = (4.0 * g_star / e_star).sqrt();
    Ok(Damping {
        normal_argument: x,
        tangential_factor: factor,
        keyword: "damping tsuji limit_damping",
        comment: format!(
            "# Damping: the case's dashpot is 2 sqrt(5/6) |beta| sqrt(S_n m*) v_n, beta = ln e / sqrt(ln^2 e + pi^2),\n\
             # S_n = 2 E* a (LIGGGHTS' Hertz-Mindlin). LAMMPS' tsuji damping is alpha(x) sqrt(m* 4/3 E* a) v_n,\n\
             # alpha a polynomial fit of x read as a restitution: given e = {e} itself it gives alpha = {:.4}\n\
             # and damps far less than the case. alpha = sqrt(5) |beta| = {:.6} is needed, which the fit gives at\n\
             # x = {} (solved, not the restitution). The tangential dashpot is the normal one times\n\
             # sqrt(S_t/S_n) = sqrt(4 G*/E*) = {}. limit_damping: the case's normal force never pulls.\n",
            tsuji_alpha(e),
            needed_alpha(e),
            num(x),
            num(factor)
        ),
    })
}

fn header(title: &str, id: &str, label: &str, what: &str) -> String {
    format!(
        "# demverify export for LAMMPS ({VERSION}): case {id}, run {label}.\n# {title}\n# {what}\n\
         # Written by `demverify export`; every departure from the obvious input says why.\n"
    )
}

/// `damping tsuji`'s argument whose coefficient α(x) is `target` (bisection on [−1, 1], where
/// the fit decreases); `None` where the fit cannot reach it.
pub fn tsuji_solve(target: f64) -> Option<f64> {
    let (mut lo, mut hi) = (-1.0f64, 1.0f64);
    if !(tsuji_alpha(lo) >= target && tsuji_alpha(hi) <= target) {
        return None;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if tsuji_alpha(mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The damping of the case's linear law in `hooke` + `linear_history`: its dashpots are
/// 2ζ √(k m*) on each spring. `damping tsuji` gives α(x) √(m* k_n) (k_n itself for `hooke`), so
/// α = 2ζ; the tangential one is x_γt times the normal one, so x_γt = √(k_t/k_n). Returns
/// (x, x_γt), `None` where the fit cannot give 2ζ.
pub fn linear_damping(damping_ratio: f64, kn: f64, kt: f64) -> Option<(f64, f64)> {
    Some((tsuji_solve(2.0 * damping_ratio)?, (kt / kn).sqrt()))
}

/// The plane's contact: `fix wall/gran granular {model} μ {tail}`, the comment that explains it,
/// the submission's `contact_model`, and the static overlap under the weight's normal part.
struct WallContact {
    model: String,
    tail: &'static str,
    comment: String,
    setting: String,
    static_overlap: f64,
}

fn wall_contact(spec: &InclineSpec, normal: f64) -> Result<WallContact, String> {
    match spec.contact {
        ContactSpec::HertzMindlin {
            youngs_modulus: e,
            poisson_ratio: nu,
            restitution,
        } => {
            let (e_star, g_star) = moduli(e, nu);
            let kt = 8.0 * g_star;
            let damp = damping(Some(restitution), e_star, g_star)?;
            Ok(WallContact {
                model: format!(
                    "hertz/material {} {} {} tangential mindlin {} {}",
                    num(wall_modulus(e, nu)),
                    num(damp.normal_argument),
                    num(nu),
                    num(kt),
                    num(damp.tangential_factor)
                ),
                tail: damp.keyword,
                comment: format!(
                    "# The plane is of the sphere's material: E* = E/(2(1-nu^2)) = {es} Pa, G* = E/(4(2-nu)(1+nu)) = {gs} Pa.\n\
                     # fix wall/gran granular forms the wall's E* with (1-nu) where (1-nu^2) belongs (20 % too stiff at\n\
                     # nu = 0.2): it is given E/(1+nu) = {ew} Pa, which makes its E* the case's. Its tangential stiffness\n\
                     # from NULL is not 8 G* then (58 % of it): k_t = 8 G* = {kt} Pa is given explicitly.\n\
                     {comment}",
                    es = num(e_star),
                    gs = num(g_star),
                    ew = num(wall_modulus(e, nu)),
                    kt = num(kt),
                    comment = damp.comment,
                ),
                setting: format!(
                    "fix wall/gran granular hertz/material {} (E/(1+ν), for E* = {} Pa) {} {} tangential mindlin {} (8 G*) {} μ, damping tsuji {} (for e = {restitution}) limit_damping",
                    num(wall_modulus(e, nu)),
                    num(e_star),
                    num(damp.normal_argument),
                    num(nu),
                    num(kt),
                    num(damp.tangential_factor),
                    num(damp.normal_argument)
                ),
                static_overlap: hertz::static_overlap(normal, e_star, spec.radius()),
            })
        }
        ContactSpec::Linear {
            normal_stiffness: kn,
            shear_stiffness: kt,
            damping_ratio: zeta,
        } => {
            let springs = "# Linear springs, as the case: hooke k_n is F_n = k_n delta, linear_history k_t the tangential spring\n\
                 # (its displacement integrated from the slip velocity, capped at mu F_n). Rolling and twisting: none.\n";
            let held = "# LAMMPS holds spring and dashpot together at the cap, the case the spring alone: alike while the\n\
                 # slip grows; when it slows LAMMPS sticks before it reverses, the case as it reverses.\n";
            if zeta == 0.0 {
                return Ok(WallContact {
                    model: format!("hooke {} 0 tangential linear_history {} 0", num(kn), num(kt)),
                    tail: "damping viscoelastic limit_damping",
                    comment: format!("{springs}# No contact damping in the case: viscoelastic damping with a zero coefficient.\n"),
                    setting: format!(
                        "fix wall/gran granular hooke {} 0 tangential linear_history {} 0 μ, damping viscoelastic (zero) limit_damping",
                        num(kn),
                        num(kt)
                    ),
                    static_overlap: normal / kn,
                });
            }
            let (x, xt) = linear_damping(zeta, kn, kt).ok_or_else(|| {
                format!("damping ratio {zeta}: LAMMPS' tsuji fit cannot give the coefficient 2 zeta = {} with an argument in [−1, 1]", 2.0 * zeta)
            })?;
            Ok(WallContact {
                model: format!(
                    "hooke {} {} tangential linear_history {} {}",
                    num(kn),
                    num(x),
                    num(kt),
                    num(xt)
                ),
                tail: "damping tsuji limit_damping",
                comment: format!(
                    "{springs}\
                     # Damping: the case's dashpots are 2 zeta sqrt(k m*) v on each spring, zeta = {zeta} of critical, m* the\n\
                     # body's mass (the plane's is infinite; fix wall/gran takes the atom's mass as m*). tsuji damping is\n\
                     # alpha(x) sqrt(m* k_n) v_n with alpha a fit of x read as a restitution: alpha = 2 zeta = {alpha} is\n\
                     # needed, which the fit gives at x = {x} (solved). The tangential dashpot is the normal one times\n\
                     # x_gammat = sqrt(k_t/k_n) = {xt}, so 2 zeta sqrt(k_t m*). limit_damping: the normal force never\n\
                     # pulls, and the cap is mu times the force so limited, as in the case.\n\
                     {held}",
                    alpha = num(2.0 * zeta),
                    x = num(x),
                    xt = num(xt),
                ),
                setting: format!(
                    "fix wall/gran granular hooke {} {} tangential linear_history {} {} μ, damping tsuji {} (alpha = 2ζ = {}) limit_damping",
                    num(kn),
                    num(x),
                    num(kt),
                    num(xt),
                    num(x),
                    num(2.0 * zeta)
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
    let beta = spec.angle();
    let normal = mass * spec.gravity * beta.cos();
    let contact = wall_contact(spec, normal)?;
    let up = match spec.initial_state {
        InitialState::Touching => r,
        InitialState::StaticOverlap => r - contact.static_overlap,
    };
    let steps = spec.steps();
    let every = spec.steps_per_sample();
    if !steps.is_multiple_of(every) {
        return Err(format!(
            "{} steps are not a whole number of output intervals ({every} steps): the last sample would miss the end",
            steps
        ));
    }
    let disk = spec.shape == Shape::Disk;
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
                "A {} (d = {} m, rho = {} kg/m^3) released on a plane inclined by {} deg, friction angle {phi} deg.",
                if disk { "2D disk" } else { "sphere" },
                num(spec.diameter),
                num(spec.density),
                spec.angle_deg
            ),
        );
        let state = super::initial_state_words(spec.initial_state);
        let (lo, hi) = (num(-2.0 * spec.diameter), num(2.0 * spec.diameter));
        let (flo, fhi) = (num(-spec.diameter), num(4.0 * spec.diameter));
        if disk {
            d.push_str(&format!(
                "# A 2D disk, per metre of thickness: its mass is rho pi r^2 = {m} kg/m, its forces N/m, its torque N m/m.\n\
                 # The plane is y = 0 and gravity is tilted by beta: downhill is +x and rolling downhill spins about -z,\n\
                 # so the series negate omega_z and the torque. (A tilted gravity keeps the overlap a coordinate of order r.)\n\
                 units si\n\
                 dimension 2\n\
                 atom_style sphere\n\
                 atom_modify map array\n\
                 comm_modify vel yes\n\
                 # A box of a few diameters, periodic in x (the disk leaves through +x and comes back through -x); z is\n\
                 # the 2D box's thin periodic dimension.\n\
                 boundary p f p\n\
                 region box block {lo} {hi} {flo} {fhi} {zlo} {zhi}\n\
                 create_box 1 box\n\
                 # Released {state}.\n\
                 create_atoms 1 single 0 {up} 0\n\
                 # In 2D `set density` still gives a sphere's mass, 4/3 pi r^3 rho ({sphere} kg here): density/disc\n\
                 # gives the disk's pi r^2 rho. The deck stops if the mass is not the case's.\n\
                 set type 1 diameter {dia} density/disc {rho}\n\
                 if \"$(abs(mass[1]/{m}-1) > 1e-12)\" then \"print 'mass $(mass[1]), the case has {m}'\" \"quit 1\"\n\
                 # One disk has no pair contacts; the pair style gives the neighbour list its cutoff.\n\
                 pair_style granular\n\
                 pair_coeff * * hooke 0 0 tangential linear_nohistory 0 0\n\
                 neighbor {skin} bin\n\
                 neigh_modify delay 0 every 1 check yes\n\
                 # fix nve/sphere integrates a 2D sphere with I = 2/5 m r^2 (a fifth under the disk's: omega 25 % high); disc\n\
                 # makes it 1/2 m r^2, the case's disk.\n\
                 fix move all nve/sphere disc\n\
                 fix gravity all gravity {g} vector {sx} {sy} 0\n",
                m = num(mass),
                sphere = num(4.0 / 3.0 * std::f64::consts::PI * r.powi(3) * spec.density),
                zlo = num(-0.5 * spec.diameter),
                zhi = num(0.5 * spec.diameter),
                up = num(up),
                dia = num(spec.diameter),
                rho = num(spec.density),
                skin = num(0.1 * spec.diameter),
                g = num(spec.gravity),
                sx = num(beta.sin()),
                sy = num(-beta.cos()),
            ));
        } else {
            d.push_str(&format!(
                "# The plane is z = 0 and gravity is tilted by beta: downhill is +x and rolling downhill spins about +y.\n\
                 # (The case allows either form; a tilted gravity keeps the overlap a coordinate of order r.)\n\
                 units si\n\
                 atom_style sphere\n\
                 atom_modify map array\n\
                 comm_modify vel yes\n\
                 # A box of a few diameters, periodic in x and y: the sphere leaves through +x and comes back through\n\
                 # -x. A box as long as its travel, binned at the neighbour cutoff, makes LAMMPS several times slower.\n\
                 boundary p p f\n\
                 region box block {lo} {hi} {lo} {hi} {flo} {fhi}\n\
                 create_box 1 box\n\
                 # Released {state}.\n\
                 create_atoms 1 single 0 0 {up}\n\
                 set type 1 diameter {dia} density {rho}\n\
                 # One sphere has no pair contacts; the pair style gives the neighbour list its cutoff.\n\
                 pair_style granular\n\
                 pair_coeff * * {pair} tangential linear_nohistory 0 0\n\
                 neighbor {skin} bin\n\
                 neigh_modify delay 0 every 1 check yes\n\
                 fix move all nve/sphere\n\
                 fix gravity all gravity {g} vector {sx} 0 {sz}\n",
                up = num(up),
                dia = num(spec.diameter),
                rho = num(spec.density),
                pair = match spec.contact {
                    ContactSpec::HertzMindlin {
                        youngs_modulus,
                        poisson_ratio,
                        ..
                    } => format!("hertz/material {} 0 {}", num(youngs_modulus), num(poisson_ratio)),
                    ContactSpec::Linear { .. } => "hooke 0 0".into(),
                },
                skin = num(0.1 * spec.diameter),
                g = num(spec.gravity),
                sx = num(beta.sin()),
                sz = num(-beta.cos()),
            ));
        }
        d.push_str(&contact.comment);
        let wall = if disk { "yplane 0 NULL" } else { "zplane 0 NULL" };
        d.push_str(&format!(
            "fix plane all wall/gran granular {} {} {} {wall}\n",
            contact.model,
            num(mu),
            contact.tail
        ));
        if disk {
            d.push_str(
                "# Last, after every fix that adds forces: zeroes f_z and the in-plane torques, so the disk stays in the plane.\n\
                 fix flat all enforce2d\n",
            );
        }
        let (axis, sign, fnormal) = if disk { ("z", "-", "fy") } else { ("y", "", "fz") };
        d.push_str(&format!(
            "# The series: the torque is the plane's friction times r (the only torque on the body), so the\n\
             # friction force is the torque over r; the normal force is what the plane adds to the weight's normal part.\n\
             variable time equal time\n\
             compute spin all property/atom omega{axis} tq{axis}\n\
             variable angular_velocity equal {sign}c_spin[1][1]\n\
             variable velocity equal vx[1]\n\
             variable torque equal {sign}c_spin[1][2]\n\
             variable normal_force equal {fnormal}[1]+{mgc}\n\
             variable friction_force equal {sign}c_spin[1][2]/{r}\n\
             fix out all print {every} \"${{time}} ${{angular_velocity}} ${{velocity}} ${{torque}} ${{normal_force}} ${{friction_force}}\" file {output} screen no title \"# time angular_velocity velocity torque normal_force friction_force\"\n\
             timestep {dt}\n\
             thermo {thermo}\n\
             run {steps}\n",
            mgc = num(normal),
            r = num(r),
            dt = num(spec.timestep),
            thermo = steps.max(1),
        ));
        decks.push(Deck {
            label: label.clone(),
            file: format!("{label}.in"),
            output,
            text: d,
        });
    }
    let runs = super::series_files(&decks);
    let columns = super::incline_columns(spec.shape);
    let columns: Vec<(&str, &str)> = columns.iter().map(|(n, u)| (*n, u.as_str())).collect();
    let setup = if disk {
        "dimension 2 (mass and inertia of the disk: set density/disc, fix nve/sphere disc), tilted gravity, plane y = 0, box periodic in x"
    } else {
        "tilted gravity, plane z = 0, box periodic in x and y"
    };
    let settings = [
        ("contact_model", contact.setting),
        (
            "integrator",
            if disk {
                "velocity Verlet (fix nve/sphere disc, fix enforce2d)".into()
            } else {
                "velocity Verlet (fix nve/sphere)".into()
            },
        ),
        ("incline_setup", setup.into()),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Lammps,
            VERSION,
            &runs,
            &columns,
            &settings,
            spec.timestep,
        ),
    ))
}

/// Steps the lattice is held at rest before the shear, every stress within 1e-9 of p0 (the case's
/// consolidation asks 50).
pub const SETTLE_STEPS: u64 = 100;

/// The servo's gain: the fraction of the lattice's lateral stiffness its steps assume. The
/// stiffness falls to about half when the in-layer contacts open and rises with the axial forces
/// (k_n ∝ f^(1/3)); the loop is stable while gain × (actual/assumed stiffness) stays under 4/3.
pub const SERVO_GAIN: f64 = 0.8;

/// The body of the deck's `python sliding` function: the fraction of touching contacts at the
/// friction cap, from `compute pairs` (dist, force, p4 = |f_t|), summed over the ranks. A contact at
/// the cap has |f_t| = μ |F_n,tot| to round-off (pair granular rescales it to that; its F_ncrit is
/// the total normal force for Hertz).
const SLIDING_FUNCTION: &str = r#"def sliding(ptr):
    try:
        from lammps import lammps, LMP_STYLE_LOCAL, LMP_TYPE_ARRAY
    except ImportError:
        raise ImportError('the sliding fraction needs LAMMPS Python module (Debian, Ubuntu: apt-get install python3-lammps)')
    lmp = lammps(ptr=ptr)
    a = lmp.numpy.extract_compute('pairs', LMP_STYLE_LOCAL, LMP_TYPE_ARRAY)
    counts = [0, 0]
    if a is not None and len(a.shape) == 2 and a.shape[0] > 0:
        touching = a[:, 0] < D
        counts = [int(touching.sum()), int((touching & (a[:, 2] >= MU * abs(a[:, 1]) * (1.0 - 1e-9))).sum())]
    if lmp.extract_setting('world_size') > 1:
        try:
            from mpi4py import MPI
        except ImportError:
            raise ImportError('the sliding fraction on several ranks needs mpi4py (Debian, Ubuntu: apt-get install python3-mpi4py)')
        counts = [MPI.COMM_WORLD.allreduce(c, op=MPI.SUM) for c in counts]
    return counts[1] / counts[0] if counts[0] else 0.0
"#;

/// The periodic FCC cell in each of the case's modes, one deck per run.
pub(super) fn fcc(spec: &FccSpec) -> Result<(Vec<Deck>, String), String> {
    super::periodic_only(spec, "LAMMPS")?;
    let decks = super::fcc_decks(spec, fcc_deck)?;
    let runs = super::series_files(&decks);
    let columns: Vec<(&str, &str)> = super::FCC_COLUMNS
        .into_iter()
        .chain(super::FCC_ENERGY_COLUMNS)
        .chain([("sliding_fraction", "1")])
        .collect();
    let (e_star, g_star) = moduli(spec.youngs_modulus, spec.poisson_ratio);
    let settings = [
        (
            "contact_model",
            format!(
                "pair granular hertz/material {} (E* = {} Pa) tangential mindlin {} (8 G* = 8 × {} Pa), rotations blocked (fix nve)",
                num(spec.youngs_modulus),
                num(e_star),
                num(8.0 * g_star),
                num(g_star)
            ),
        ),
        ("integrator", "velocity Verlet (fix nve: translations only)".into()),
        (
            "cell",
            "fix deform remap v, the spheres given the affine velocity field and kicked with its changes".into(),
        ),
        (
            "servo",
            format!("hand-written: lateral strain per step += g/K' (e + Δe), g = {SERVO_GAIN}, K' the isotropic lattice's lateral stiffness over p0 (x and y together axisymmetric, x alone in plane strain, y fixed; in true triaxial y has the same loop on σyy − p0 − b (σzz − p0))"),
        ),
        (
            "energies",
            "kinetic_energy: about the affine field (the spheres' velocities less the cell's rates times x − c); elastic_energy: Σ 0.4 f_n δ = 0.4 (d Σ f_n − V tr σ), Σ f_n from compute pair/local force (pair granular reports no energy); sliding_fraction: the touching contacts with |f_t| (pair/local p4) at μ |F_n| to 1e-9, counted by a python function (python3-lammps; mpi4py on several ranks)".into(),
        ),
        (
            "servo_error_max",
            "an upper bound of the largest |σ/p0 − 1| between samples: (Σ over the interval's steps of e^32)^(1/32), at most (steps per sample)^(1/32) times the largest".into(),
        ),
        (
            "local_damping",
            format!("not in LAMMPS: the case's {} is left out (on the affine lattice the out-of-balance forces it acts on are round-off)", spec.local_damping),
        ),
    ];
    Ok((
        decks,
        super::submission(
            super::Engine::Lammps,
            VERSION,
            &runs,
            &columns,
            &settings,
            spec.timestep,
        ),
    ))
}

/// The steps of a run and its sample interval: a whole number of intervals, so that every sample,
/// the last one included, closes an interval of the servo's bound. The run is lengthened to the
/// next count that has a divisor between half and all of `steps / points`; by at most a thousandth
/// of its steps plus one (the exact reference extends that far beyond the case's strain).
pub fn sampling(steps: u64, points: u64) -> Result<(u64, u64), String> {
    let every = (steps / points.max(1)).max(1);
    let most = steps + steps / 1000 + 1;
    for total in steps..=most {
        if let Some(n) = (every.div_ceil(2)..=every)
            .rev()
            .find(|n| total.is_multiple_of(*n))
        {
            return Ok((total, n));
        }
    }
    Err(format!(
        "no run of {steps} to {most} steps divides into intervals of {} to {every} steps",
        every.div_ceil(2)
    ))
}

/// The isotropic lattice's lateral stiffness dσ/dε (Pa) of the strain the servo applies: x and y
/// together (axisymmetric) or x alone (plane strain), from the contacts' normal and tangential
/// stiffnesses at the isotropic overlap.
pub fn lateral_stiffness(spec: &FccSpec, mode: Mode) -> f64 {
    let (_, delta) = spec.isotropic_contact();
    let (e_star, g_star) = moduli(spec.youngs_modulus, spec.poisson_ratio);
    let a = (spec.diameter / 4.0 * delta).sqrt();
    let (kn, kt) = (2.0 * e_star * a, 8.0 * g_star * a);
    let l = spec.diameter - delta;
    match mode {
        Mode::PlaneStrain | Mode::TrueTriaxial => SQRT_2 / l * (1.25 * kn + 0.75 * kt),
        Mode::Axisymmetric => SQRT_2 / l * (1.5 * kn + 0.5 * kt),
    }
}

/// The isotropic lattice's cross stiffness dσxx/dεyy over dσxx/dεxx: what straining y alone does
/// to σxx, from the inter-layer contacts (the in-layer ones do not couple x and y).
pub fn cross_stiffness_ratio(spec: &FccSpec) -> f64 {
    let (e_star, g_star) = moduli(spec.youngs_modulus, spec.poisson_ratio);
    let (kn, kt) = (2.0 * e_star, 8.0 * g_star);
    (kn - kt) / (5.0 * kn + 3.0 * kt)
}

/// The servo's lines: the lateral error(s), the rate(s) they decide and the axial ramp. x is held
/// at p0 (with y, axisymmetric); in true triaxial y has its own loop on σyy = p0 + b (σzz − p0).
pub(super) fn servo_lines(spec: &FccSpec, run: &RunSpec, gain: f64, stiffness: f64, error: &str) -> String {
    let p0 = spec.confining_stress;
    let mut s = format!(
        "# The servo. Its error e = sigma/p0 - 1 ({what}); the lateral strain per step u follows\n\
         # u_n = u_(n-1) + g/K' (e_n + (e_n - e_(n-1))), K' = {kp} the isotropic lattice's lateral stiffness\n\
         # over p0 and g = {g} (a step of a linear lattice's Newton correction, stable while the true stiffness\n\
         # stays under 4/(3g) of K'). Its memory, u and e of the last step, is a fix ave/time of one step.\n\
         variable e equal {error}\n\
         variable r equal (elapsed>0)*(f_snap[1]+{gain}*(2*v_e-f_snap[2])/dt)\n\
         # The axial true strain rate ramps up over the first {ramp} steps, as in the case's own runs.\n\
         variable rz equal -${{rate}}*((elapsed<${{ramp}})*elapsed/${{ramp}}+(elapsed>=${{ramp}}))\n\
         variable rzp equal -${{rate}}*((elapsed-1<${{ramp}})*(elapsed>0)*(elapsed-1)/${{ramp}}+(elapsed-1>=${{ramp}}))\n",
        what = match run.mode {
            Mode::Axisymmetric => "the mean of sxx and syy; x and y strain alike",
            Mode::PlaneStrain => "sxx; y is held fixed",
            Mode::TrueTriaxial => "sxx; y has its own loop below",
        },
        kp = num(stiffness / p0),
        g = SERVO_GAIN,
        gain = num(gain),
        ramp = run.ramp_steps(spec),
    );
    if run.mode == Mode::TrueTriaxial {
        let b = run.b.unwrap_or(0.0);
        let c = cross_stiffness_ratio(spec);
        s.push_str(&format!(
            "# True triaxial: sigma3 = sxx = p0 (above) and syy servoed to p0 + b (szz - p0), b = {b}, so that\n\
             # b = (syy - sxx)/(szz - sxx) holds while z is compressed (the case's own servo targets the same).\n\
             # Its error ey = (syy - target)/p0 and the same loop and gain: y alone is as stiff as x alone (K' above,\n\
             # the in-layer y contacts and the inter-layer ones), and straining y moves sxx by c = {c:.4} of that\n\
             # ((k_n - k_t)/(5 k_n + 3 k_t), and x moves syy alike), so the two loops' modes see g (1 +/- c), inside\n\
             # the 4/3 bound; the target's drift with szz is a steady ramp, which the loop's integral follows\n\
             # without lag.\n\
             variable ty equal ${{p0}}+{b}*(c_p[3]-${{p0}})\n\
             variable ey equal (c_p[2]-v_ty)/${{p0}}\n\
             variable s equal (elapsed>0)*(f_snap[3]+{gain}*(2*v_ey-f_snap[4])/dt)\n\
             variable dsy equal (elapsed>0)*(v_s-f_snap[3])\n",
            b = num(b),
            gain = num(gain),
        ));
    }
    s
}

/// The lines of the energies the judge needs to stop where the lattice leaves the homogeneous
/// path: `ke`, the kinetic energy about the affine field, and `ue`, the contacts' Hertz energy.
/// `ay` is the y rate of the spheres' field at the output (the field's x and z alike).
fn energy_lines(spec: &FccSpec, ay: &str) -> String {
    format!(
        "# The energies the judge reads to stop where the lattice leaves the homogeneous path (its kinetic\n\
         # energy above 1e-9 of the elastic): kinetic_energy is that of the motion about the affine field, as\n\
         # the case's own runs give it. The velocities carry the field (remap v); at the output they have\n\
         # taken half of this step's kick, so the field's rate is the mean of the last step's and this one's.\n\
         variable wx equal 0.5*(f_snap[1]+v_r)\n\
         variable wy equal {ay}\n\
         variable wz equal 0.5*(v_rz+v_rzp)\n\
         variable kin atom 0.5*mass*((vx-v_wx*(x-v_cx))^2+(vy-v_wy*(y-v_cy))^2+(vz-v_wz*(z-v_cz))^2)\n\
         compute kin all reduce sum v_kin\n\
         variable ke equal c_kin\n\
         # elastic_energy: the sum over the contacts of 0.4 f_n delta, as the case's own runs give it (Hertz,\n\
         # no tangential part). pair granular reports no energy and a variable cannot multiply compute\n\
         # pair/local's columns, but delta = d - r: the sum is 0.4 (d sum f_n - sum f_n r), sum f_n from\n\
         # pair/local's force (the normal force, zero apart; with the dashpot where the case has one, as\n\
         # in the case's own runs) and sum f_n r = V (sxx + syy + szz), the virial's trace (the tangential\n\
         # forces are normal to the branch and add nothing to it).\n\
         compute fsum all reduce sum c_pairs[2]\n\
         variable ue equal 0.4*({d}*c_fsum-vol*(f_p[1]+f_p[2]+f_p[3]))\n",
        d = num(spec.diameter),
    )
}

/// The lines of the sliding fraction, which finds the plateau the judge reads (every contact that
/// can slide at the cap): a Python function of the local pairs, since a variable cannot compare
/// compute pair/local's columns contact by contact.
fn sliding_lines(spec: &FccSpec, mu: f64) -> String {
    let body = SLIDING_FUNCTION
        .replace("D\n", &format!("{}\n", num(spec.diameter)))
        .replace("MU *", &format!("{} *", num(mu)));
    format!(
        "# sliding_fraction: the touching contacts (dist < d) whose |f_t| (pair granular's p4) is at the cap\n\
         # mu |F_n| over all touching ones, in Python (the PYTHON package, Debian's python3-lammps, and on\n\
         # several ranks python3-mpi4py): a variable cannot compare pair/local's columns contact by contact.\n\
         python sliding input 1 SELF return v_sf format pf here \"\"\"\n{body}\"\"\"\n\
         variable sf python sliding\n"
    )
}

fn fcc_deck(case: &FccSpec, run: &RunSpec, label: &str) -> Result<Deck, String> {
    let spec = run.spec(case);
    let (k, layers) = run.size;
    let n = k * k * layers;
    let (_, delta) = spec.isotropic_contact();
    let spacing = spec.diameter - delta;
    let dt = run.timestep(&spec);
    let rate = run.strain_rate(&spec);
    let (steps, every) = sampling(
        (spec.axial_strain / (rate * dt)).ceil() as u64,
        spec.output_points as u64,
    )?;
    let ramp = run.ramp_steps(&spec);
    let p0 = spec.confining_stress;
    let (e_star, g_star) = moduli(spec.youngs_modulus, spec.poisson_ratio);
    let damp = damping(
        (spec.restitution < 1.0).then_some(spec.restitution),
        e_star,
        g_star,
    )?;
    let stiffness = lateral_stiffness(&spec, run.mode);
    let gain = SERVO_GAIN * p0 / stiffness;
    // Runs of the time-step study above the critical step must be caught: check every step.
    let halt_every = if run.timestep_fraction.is_some_and(|f| f >= 1.0) {
        1
    } else {
        10
    };
    let output = format!("{label}.txt");
    let axisymmetric = run.mode == Mode::Axisymmetric;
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
    let title = "# axial_strain sxx syy szz lx ly layer_spacing strain_rate_x strain_rate_y strain_rate_z servo_error_max kinetic_energy elastic_energy sliding_fraction";
    let row = "${eps} ${sxx} ${syy} ${szz} ${lx} ${ly} ${h} ${rx} ${ry} ${rzp} ${emax} ${ke} ${ue} ${sf}";
    d.push_str(&format!(
        "variable p0 equal {p0}\n\
         variable rate equal {rate}\n\
         variable ramp equal {ramp}\n\
         variable nsteps equal {steps}\n\
         units si\n\
         atom_style sphere\n\
         atom_modify map array\n\
         boundary p p p\n\
         newton on\n\
         comm_modify vel yes\n\
         # Square layers normal to z, layers a/sqrt(2) apart and every other one shifted by (a/2, a/2): all 12\n\
         # contacts at the spacing a = d - delta0 = {a} m of the isotropic state at p0 (delta0 = {delta} m),\n\
         # so the lattice starts in equilibrium at sigma = p0 and needs no consolidation.\n\
         lattice custom {a} a1 1 0 0 a2 0 1 0 a3 0 0 {c} basis 0.25 0.25 0.25 basis 0.75 0.75 0.75\n\
         region box block 0 {k} 0 {k} 0 {half}\n\
         create_box 1 box\n\
         create_atoms 1 box\n\
         variable made equal count(all)\n\
         if \"${{made}} != {n}\" then \"print 'expected {n} spheres, the lattice made ${{made}}'\" \"quit 1\"\n\
         set type 1 diameter {d} density {rho}\n\
         # Hertz-Mindlin between spheres of one material: E* = E/(2(1-nu^2)) = {es} Pa; k_t = 8 G* = {kt} Pa\n\
         # (G* = E/(4(2-nu)(1+nu))) is given explicitly rather than derived by NULL, so the deck states it.\n\
         {comment}\
         pair_style granular\n\
         pair_coeff * * hertz/material {e} {x} {nu} tangential mindlin {kt} {xt} {mu} {damping}\n\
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
         # (The case's local damping {local} is not in LAMMPS; on the affine lattice the out-of-balance\n\
         # forces it acts on are round-off.)\n\
         fix move all nve\n\
         # The stress: the virial alone, compression positive (the kinetic part of the affine motion is not stress).\n\
         compute p all pressure NULL virial\n\
         # The case's own runs consolidate until every |sigma_ii/p0 - 1| stays under 1e-9 for 50 steps. This\n\
         # lattice starts in equilibrium; it is held at rest for {settle} steps and must stay within 1e-9 (above\n\
         # the critical step velocity Verlet amplifies the round-off and it does not: caught, as the case's).\n\
         fix rest all ave/time 1 1 1 c_p[1] c_p[2] c_p[3]\n\
         variable unsettled equal (abs(f_rest[1]/${{p0}}-1)>1e-9)||(abs(f_rest[2]/${{p0}}-1)>1e-9)||(abs(f_rest[3]/${{p0}}-1)>1e-9)\n\
         fix settle all halt 1 v_unsettled > 0.5 error continue\n\
         run {settle}\n\
         unfix settle\n\
         unfix rest\n\
         if \"$(step) < {settle}\" then \"jump SELF stopped\"\n\
         reset_timestep 0\n\
         fix p all ave/time 1 1 1 c_p[1] c_p[2] c_p[3]\n",
        settle = SETTLE_STEPS,
        a = num(spacing),
        delta = num(delta),
        c = num(SQRT_2),
        half = layers / 2,
        d = num(spec.diameter),
        rho = num(spec.density),
        es = num(e_star),
        kt = num(8.0 * g_star),
        comment = damp.comment,
        e = num(spec.youngs_modulus),
        x = num(damp.normal_argument),
        nu = num(spec.poisson_ratio),
        xt = num(damp.tangential_factor),
        mu = num(run.mu),
        damping = damp.keyword,
        skin = num(0.1 * spec.diameter),
        dt = num(dt),
        local = spec.local_damping,
    ));
    let mode = run.mode;
    let (error, bound) = if axisymmetric {
        (
            "(c_p[1]+c_p[2])/(2*${p0})-1",
            "(abs(c_p[1]/${p0}-1)/1e-3)^32+(abs(c_p[2]/${p0}-1)/1e-3)^32",
        )
    } else {
        ("c_p[1]/${p0}-1", "(abs(c_p[1]/${p0}-1)/1e-3)^32")
    };
    d.push_str(&servo_lines(&spec, run, gain, stiffness, error));
    // The y axis: with x (axisymmetric), fixed (plane strain), or its own servo on b.
    let (ky, ry, ydeform, ay) = match mode {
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
    let snap = if mode == Mode::TrueTriaxial {
        "v_r v_e v_s v_ey"
    } else {
        "v_r v_e"
    };
    d.push_str(&format!(
        "# remap v keeps the spheres' velocities about the affine field, which they must carry: they start\n\
         # at rest and every change of a rate is given to them as a kick m (r_n - r_(n-1)) (x - c)/dt at the\n\
         # step that decides it (post_force, before the drift it governs). remap x, the obvious choice,\n\
         # moves them with the cell instead, so their tangential springs never see the deformation and the\n\
         # friction drops out (the stress ratio stalls near 2 for every mu).\n\
         variable dr equal (elapsed>0)*(v_r-f_snap[1])\n\
         variable drz equal v_rz-v_rzp\n\
         variable kx atom mass*v_dr/dt*(x-v_cx)\n\
         variable ky atom {ky}\n\
         variable kz atom mass*v_drz/dt*(z-v_cz)\n\
         fix kick all addforce v_kx v_ky v_kz\n\
         # An upper bound of the largest |sigma/p0 - 1| since the last sample: the 32-norm over the interval's\n\
         # steps (at most ({every} steps)^(1/32) = {over:.3} times the largest).\n\
         variable e32 equal {bound}\n\
         fix emax all ave/time 1 {every} {every} v_e32\n\
         variable eps equal 1-lz/${{lz0}}\n\
         variable lx equal lx\n\
         variable ly equal ly\n\
         variable h equal lz/{layers}\n\
         variable sxx equal f_p[1]\n\
         variable syy equal f_p[2]\n\
         variable szz equal f_p[3]\n\
         variable rx equal f_snap[1]\n\
         variable ry equal {ry}\n\
         variable emax equal 1e-3*({every}*f_emax)^(1/32)\n\
         compute pairs all pair/local dist force p4\n\
         {energies}\
         {sliding}\
         fix out all print {every} \"{row}\" file {output} screen no title \"{title}\"\n\
         fix snap all ave/time 1 1 1 {snap}\n\
         # The cell for the next step, from the rates just decided: the spheres drift by u (x - c) in it.\n\
         variable dlx equal lx*(1+f_snap[1]*dt)-${{lx0}}\n\
         variable vlx equal f_snap[1]*lx\n\
         variable dly equal ly*(1+{ry}*dt)-${{ly0}}\n\
         variable vly equal {ry}*ly\n\
         variable dlz equal lz*(1+v_rz*dt)-${{lz0}}\n\
         variable vlz equal v_rz*lz\n\
         fix cell all deform 1 x variable v_dlx v_vlx {ydeform}z variable v_dlz v_vlz remap v\n\
         # Caught unstable, as the case's own runs: an overlap beyond 5 % of the radius or a cell length off by half.\n\
         compute closest all reduce min c_pairs[1]\n\
         variable lost equal ({d}-c_closest>{limit})||(abs(lx/${{lx0}}-1)>0.5)||(abs(ly/${{ly0}}-1)>0.5)||(abs(lz/${{lz0}}-1)>0.5)\n\
         fix stop all halt {halt_every} v_lost > 0.5 error continue\n\
         thermo {thermo}\n\
         thermo_style custom step v_eps v_e f_p[3]\n\
         run ${{nsteps}}\n\
         unfix out\n\
         if \"$(step) < ${{nsteps}}\" then \"jump SELF stopped\"\n",
        energies = energy_lines(&spec, ay),
        sliding = sliding_lines(&spec, run.mu),
        over = (every as f64 * if axisymmetric { 2.0 } else { 1.0 }).powf(1.0 / 32.0),
        d = num(spec.diameter),
        limit = num(0.05 * spec.radius()),
        thermo = (steps / 10).max(1),
    ));
    d.push_str(&format!(
        "jump SELF done\n\
         label stopped\n\
         # A run that stopped is a header without rows, which the grader reads as caught.\n\
         print \"{title}\" file {output} screen no\n\
         print \"stopped at step $(step) of ${{nsteps}}: caught unstable\"\n\
         label done\n"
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
    fn the_wall_modulus_gives_the_identical_material_e_star() {
        let (e, nu) = (6e10, 0.2);
        let (e_star, g_star) = moduli(e, nu);
        assert!((e_star - 3.125e10).abs() < 1.0);
        assert!((8.0 * g_star - 5.5556e10).abs() < 1e6);
        // LAMMPS' wall: E_w / (2 (1 − ν)) with the E it is given.
        let lammps_wall = |given: f64| given / (2.0 * (1.0 - nu));
        assert!((lammps_wall(e) / e_star - 1.2).abs() < 1e-12, "20 % too stiff");
        assert!((lammps_wall(wall_modulus(e, nu)) / e_star - 1.0).abs() < 1e-12);
    }

    #[test]
    fn the_tsuji_argument_for_table_1_is_about_minus_0_053() {
        let x = tsuji_argument(0.051).unwrap();
        assert!((-0.0545..-0.053).contains(&x), "{x}");
        assert!((tsuji_alpha(x) / needed_alpha(0.051) - 1.0).abs() < 1e-12);
        // The restitution itself damps as a much weaker dashpot (e ≈ 0.18 in a bounce).
        assert!(tsuji_alpha(0.051) < 0.71 * needed_alpha(0.051));
        // An elastic contact needs no damping: α → 0 near x = 1.
        let x = tsuji_argument(0.999).unwrap();
        assert!(x > 0.9, "{x}");
    }

    #[test]
    fn the_linear_law_s_dashpots_are_2_zeta_sqrt_k_m_against_the_plane() {
        let (kn, kt, zeta) = (1e10, 1e9, 0.3);
        let (x, xt) = linear_damping(zeta, kn, kt).unwrap();
        // The fit gives α = 2ζ = 0.6 at x = 0.27554514511519923 (bisected by hand).
        assert!((x - 0.275_545_145_115_199_23).abs() < 1e-12, "{x}");
        assert!((tsuji_alpha(x) - 0.6).abs() < 1e-14);
        assert_eq!(xt, 0.1f64.sqrt());
        // LAMMPS' coefficients with m* = m = 2650 π kg/m (the wall's): α √(m k_n) and x_γt times it,
        // against 0.6 √(m k) by hand and the engine's own law.
        let m = 2650.0 * std::f64::consts::PI;
        let (gn, gt) = (
            tsuji_alpha(x) * (m * kn).sqrt(),
            xt * tsuji_alpha(x) * (m * kn).sqrt(),
        );
        assert!((gn / 5_474_558.787_267_393 - 1.0).abs() < 1e-13, "{gn}");
        assert!((gt / 1_731_207.495_225_417 - 1.0).abs() < 1e-13, "{gt}");
        let law = crate::engine::contact::LinearSpring {
            normal_stiffness: kn,
            shear_stiffness: kt,
            damping_ratio: zeta,
            friction: 0.1,
        };
        use crate::engine::contact::ContactLaw;
        let c = law.coefficients(1e-6, 1.0, m);
        assert!((gn / c.normal_damping - 1.0).abs() < 1e-13);
        assert!((gt / c.tangential_damping - 1.0).abs() < 1e-13);
        // Under 1.5e-4 of critical the fit (α(1) = 3e-4) cannot reach it: refused, not rounded.
        assert!(linear_damping(1e-4, kn, kt).is_none());
    }

    #[test]
    fn the_disk_deck_is_2d_with_the_disk_s_mass_and_inertia() {
        let spec = crate::export::disk_case();
        let (decks, submission) = incline(&spec).unwrap();
        assert_eq!(decks.len(), spec.friction_deg.len());
        let d = &decks[0].text;
        assert_eq!(decks[0].label, "friction_5deg");
        for line in [
            "dimension 2\n",
            "boundary p f p\n",
            // r = 1 m touching the plane y = 0.
            "create_atoms 1 single 0 1e0 0\n",
            // ρ π r² = 2650 π kg/m, not the sphere's 4/3 π r³ ρ (11100 kg).
            "set type 1 diameter 2e0 density/disc 2.65e3\n",
            "mass[1]/8.325220532012952e3-1",
            // I = ½ m r².
            "fix move all nve/sphere disc\n",
            "fix gravity all gravity 9.81e0 vector 7.071067811865475e-1 -7.071067811865476e-1 0\n",
            "fix plane all wall/gran granular hooke 1e10 2.7554514511519923e-1 tangential linear_history 1e9 3.1622776601683794e-1 8.748866352592401e-2 damping tsuji limit_damping yplane 0 NULL\n",
            "variable angular_velocity equal -c_spin[1][1]\n",
            "variable normal_force equal fy[1]+5.774970315091699e4\n",
        ] {
            assert!(d.contains(line), "{line}\n{d}");
        }
        // enforce2d after every fix that adds forces.
        assert!(d.find("fix flat all enforce2d").unwrap() > d.find("fix plane").unwrap());
        // Per metre of thickness, as the grader requires of a 2D code.
        assert!(
            submission.contains("[columns.torque]\nunit = \"N m/m\""),
            "{submission}"
        );
        assert!(submission.contains("[columns.normal_force]\nunit = \"N/m\""));
    }

    #[test]
    fn a_static_overlap_release_of_a_linear_spring_starts_at_m_g_cos_beta_over_k_n() {
        let mut spec = crate::export::disk_case();
        spec.initial_state = InitialState::StaticOverlap;
        let (decks, _) = incline(&spec).unwrap();
        // δ0 = 2650 π × 9.81 × cos 45° / 1e10 = 5.77497e-6 m.
        let y = crate::export::number_after(&decks[0].text, "create_atoms 1 single 0 ");
        assert!(((1.0 - y) / 5.774_970_315_091_7e-6 - 1.0).abs() < 1e-9, "{y}");
    }

    #[test]
    fn sampling_closes_every_interval_at_a_sample() {
        let (total, every) = sampling(29_674, 200).unwrap();
        assert!((29_674..=29_674 + 30).contains(&total));
        assert_eq!(total % every, 0);
        assert!((74..=148).contains(&every), "{every}");
    }

    #[test]
    fn lateral_stiffness_is_of_the_lattice_s_contacts() {
        let text = include_str!("../../cases/fcc-triaxial-knight2014.toml");
        let case = crate::cases::parse(std::path::Path::new("k.toml"), text).unwrap();
        let spec = case.as_any().downcast_ref::<FccSpec>().unwrap();
        let k = lateral_stiffness(spec, Mode::Axisymmetric);
        // √2/a (1.5 k_n + 0.5 k_t) at δ0 ≈ 2.56e-4 m: about 1.1e9 Pa, 1e4 times p0.
        assert!((0.9e9..1.3e9).contains(&k), "{k}");
        assert!(lateral_stiffness(spec, Mode::PlaneStrain) < k);
    }

    fn barreto() -> FccSpec {
        let text = include_str!("../../cases/fcc-truetriaxial-barreto2009.toml");
        let case = crate::cases::parse(std::path::Path::new("b.toml"), text).unwrap();
        case.as_any().downcast_ref::<FccSpec>().unwrap().clone()
    }

    #[test]
    fn the_two_lateral_loops_are_stable_together() {
        let spec = barreto();
        let c = cross_stiffness_ratio(&spec);
        // (k_n − k_t)/(5 k_n + 3 k_t), k_t = 8 G* ≈ 0.89 of k_n = 2 E* at ν = 0.2: about 0.0145.
        assert!((0.013..0.016).contains(&c), "{c}");
        // x and y strained together are (1 + c) as stiff as x alone: the axisymmetric stiffness.
        let (ax, x) = (
            lateral_stiffness(&spec, Mode::Axisymmetric),
            lateral_stiffness(&spec, Mode::PlaneStrain),
        );
        assert!((ax / x / (1.0 + c) - 1.0).abs() < 1e-12, "{ax} {x} {c}");
        // Each mode of the coupled loops sees g (1 ± c), inside the 4/3 bound.
        assert!(SERVO_GAIN * (1.0 + c) < 4.0 / 3.0);
        assert_eq!(
            lateral_stiffness(&spec, Mode::TrueTriaxial),
            lateral_stiffness(&spec, Mode::PlaneStrain)
        );
    }

    #[test]
    fn plane_strain_holds_y_and_true_triaxial_servos_it_on_b() {
        let spec = barreto();
        let (decks, submission) = fcc(&spec).unwrap();
        // 2 frictions × (plane strain + 6 b-values).
        assert_eq!(decks.len(), 14);
        let plane = decks.iter().find(|d| d.label == "plane_strain_mu0p1").unwrap();
        let p = &plane.text;
        // y is left out of fix deform, its rate and kick are zero.
        assert!(
            p.contains("fix cell all deform 1 x variable v_dlx v_vlx z variable v_dlz v_vlz remap v\n"),
            "{p}"
        );
        assert!(p.contains("variable ky atom 0.0\n") && p.contains("variable ry equal 0.0\n"));
        assert!(p.contains("variable e equal c_p[1]/${p0}-1\n"));
        assert!(p.contains("fix snap all ave/time 1 1 1 v_r v_e\n"));
        assert!(!p.contains("variable ty "));
        let labels: Vec<&str> = decks.iter().map(|d| d.label.as_str()).collect();
        let tt = decks
            .iter()
            .find(|d| d.label.starts_with("true_triaxial") && d.label.contains("b0p3"))
            .unwrap_or_else(|| panic!("{labels:?}"));
        let t = &tt.text;
        // σyy's target follows σzz: p0 + b (σzz − p0), its own loop and memory, its own kick and cell rate.
        assert!(t.contains("variable ty equal ${p0}+3e-1*(c_p[3]-${p0})\n"), "{t}");
        assert!(t.contains("variable ey equal (c_p[2]-v_ty)/${p0}\n"));
        assert!(t.contains("fix snap all ave/time 1 1 1 v_r v_e v_s v_ey\n"));
        assert!(t.contains("variable ky atom mass*v_dsy/dt*(y-v_cy)\n"));
        assert!(t.contains("variable vly equal f_snap[3]*ly\n"));
        assert!(t.contains("x variable v_dlx v_vlx y variable v_dly v_vly z variable v_dlz v_vlz remap v"));
        // The servo error the judge bounds is σxx's alone, as in the case's own runs.
        assert!(t.contains("variable e32 equal (abs(c_p[1]/${p0}-1)/1e-3)^32\n"));
        for d in [p, t] {
            // The energies: about the affine field, and 0.4 (d Σ f_n − V tr σ).
            assert!(d.contains("compute pairs all pair/local dist force p4\n"));
            assert!(d.contains("variable ue equal 0.4*(7.5e-4*c_fsum-vol*(f_p[1]+f_p[2]+f_p[3]))\n"));
            assert!(d.contains("${ke} ${ue} ${sf}\" file"));
            // The sliding fraction: μ and d of the run, in the python function.
            assert!(
                d.contains("counts = [int(touching.sum()), int((touching & (a[:, 2] >= 1e-1 * abs(a[:, 1])"),
                "{d}"
            );
            assert!(d.contains("        touching = a[:, 0] < 7.5e-4\n"));
            assert!(d.find("compute pairs").unwrap() < d.find("compute fsum").unwrap());
        }
        for column in ["kinetic_energy", "elastic_energy"] {
            assert!(
                submission.contains(&format!("[columns.{column}]\nunit = \"J\"")),
                "{submission}"
            );
        }
        assert!(submission.contains("[columns.sliding_fraction]\nunit = \"1\""));
    }

    #[test]
    fn the_axisymmetric_deck_still_moves_x_and_y_together() {
        let text = include_str!("../../tests/fixtures/lammps-fcc-small.toml");
        let case = crate::cases::parse(std::path::Path::new("s.toml"), text).unwrap();
        let spec = case.as_any().downcast_ref::<FccSpec>().unwrap();
        let (decks, _) = fcc(spec).unwrap();
        let d = &decks[0].text;
        assert!(
            d.contains("variable e equal (c_p[1]+c_p[2])/(2*${p0})-1\n"),
            "{d}"
        );
        assert!(d.contains("variable ky atom mass*v_dr/dt*(y-v_cy)\n"));
        assert!(d.contains("variable vly equal f_snap[1]*ly\n"));
        assert!(d.contains("variable wy equal 0.5*(f_snap[1]+v_r)\n"));
    }
}
