//! Input decks of other DEM codes for a case: every run set up as the case states it, with the
//! traps of each code's input avoided and commented, writing its series in a form `demverify
//! grade` reads (with the `submission.toml` that maps its columns), and a script that runs them.

pub mod lammps;
pub mod liggghts;
pub mod run;
pub mod yade;

use std::path::PathBuf;

use crate::analytic::affine::TangentialSpring;
use crate::cases::fcc::{Boundary, FccSpec, RunSpec};
use crate::cases::incline::InclineSpec;
use crate::cases::CaseFile;

/// The codes decks are written for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    Lammps,
    Liggghts,
    Yade,
}

impl Engine {
    pub const ALLOWED: &'static str = "lammps, liggghts, yade";

    pub fn parse(name: &str) -> Result<Engine, String> {
        match name {
            "lammps" => Ok(Engine::Lammps),
            "liggghts" => Ok(Engine::Liggghts),
            "yade" => Ok(Engine::Yade),
            other => Err(format!(
                "--engine {}: not a code demverify writes decks for (allowed: {})",
                crate::spec::clip(other),
                Engine::ALLOWED
            )),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Engine::Lammps => "lammps",
            Engine::Liggghts => "liggghts",
            Engine::Yade => "yade",
        }
    }

    /// How the engine's Hertz–Mindlin tangential spring carries its force: the exported
    /// submission declares it, so that the exact FCC reference integrates the engine's own law.
    pub fn tangential_spring(self) -> (TangentialSpring, &'static str) {
        match self {
            Engine::Lammps => (
                TangentialSpring::Total,
                "`tangential mindlin` keeps the displacement and multiplies it by the current stiffness",
            ),
            Engine::Liggghts => (
                TangentialSpring::Total,
                "`tangential history` keeps the displacement and multiplies it by the current stiffness",
            ),
            Engine::Yade => (
                TangentialSpring::Incremental,
                "Law2_ScGeom_MindlinPhys_Mindlin adds −ks(δ) Δu to the force it keeps (shearElastic)",
            ),
        }
    }

    /// The code's own name, as reports give it.
    pub fn code_name(self) -> &'static str {
        match self {
            Engine::Lammps => "LAMMPS",
            Engine::Liggghts => "LIGGGHTS",
            Engine::Yade => "YADE",
        }
    }

    /// The code's binary and the variable of `run-all.sh` that overrides it.
    pub fn program(self) -> (&'static str, &'static str) {
        match self {
            Engine::Lammps => ("lmp", "LMP"),
            Engine::Liggghts => ("liggghts", "LIGGGHTS"),
            Engine::Yade => ("yade", "YADE"),
        }
    }
}

/// One run's input deck.
#[derive(Clone, Debug)]
pub struct Deck {
    /// The run's label (the grader's name for it).
    pub label: String,
    /// The deck's file name, inside the case's folder.
    pub file: String,
    /// The series file the deck writes, inside the case's folder.
    pub output: String,
    pub text: String,
}

/// The decks of one case and the `submission.toml` that maps their series.
#[derive(Clone, Debug)]
pub struct CaseExport {
    pub id: String,
    /// The case file, as given (the grade command in the script names it).
    pub case_file: PathBuf,
    pub decks: Vec<Deck>,
    pub submission: String,
}

/// The decks of `file` for `engine`, or why the engine cannot run it.
pub fn export_case(file: &CaseFile, engine: Engine) -> Result<CaseExport, String> {
    let any = file.spec.as_any();
    let id = file.spec.common().id.clone();
    let refuse = |why: String| format!("{}: case {id}: {why}", file.path.display());
    let (decks, submission) = if let Some(spec) = any.downcast_ref::<InclineSpec>() {
        match engine {
            Engine::Lammps => lammps::incline(spec),
            Engine::Liggghts => liggghts::incline(spec),
            Engine::Yade => yade::incline(spec),
        }
        .map_err(refuse)?
    } else if let Some(spec) = any.downcast_ref::<FccSpec>() {
        match engine {
            Engine::Lammps => lammps::fcc(spec),
            Engine::Liggghts => liggghts::fcc(spec),
            Engine::Yade => yade::fcc(spec),
        }
        .map_err(refuse)?
    } else {
        let input = if engine == Engine::Yade { "script" } else { "deck" };
        return Err(refuse(format!(
            "kind `{}` has no {} {input}",
            file.spec.common().kind,
            engine.code_name()
        )));
    };
    Ok(CaseExport {
        id,
        case_file: file.path.clone(),
        decks,
        submission,
    })
}

/// The files of an export, relative to its folder: `<case-id>/<run>.in`, each case's
/// `submission.toml`, and `run-all.sh`.
pub fn files(exports: &[CaseExport], engine: Engine) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    for case in exports {
        for deck in &case.decks {
            out.push((
                PathBuf::from(&case.id).join(&deck.file),
                deck.text.clone().into_bytes(),
            ));
        }
        out.push((
            PathBuf::from(&case.id).join(crate::grade::SUBMISSION),
            case.submission.clone().into_bytes(),
        ));
    }
    out.push((RUN_ALL.into(), run_all(exports, engine).into_bytes()));
    out
}

/// The columns an incline deck writes, in the case's units.
pub const INCLINE_COLUMNS: [(&str, &str); 6] = [
    ("time", "s"),
    ("angular_velocity", "rad/s"),
    ("velocity", "m/s"),
    ("torque", "N m"),
    ("normal_force", "N"),
    ("friction_force", "N"),
];

/// `INCLINE_COLUMNS` with their units for `shape`: per metre of thickness for the 2D disk (N/m,
/// N m/m), as the grader requires of a 2D code's output.
pub fn incline_columns(shape: crate::analytic::incline::Shape) -> Vec<(&'static str, String)> {
    INCLINE_COLUMNS
        .iter()
        .map(|(n, u)| {
            let unit = if u.starts_with('N') {
                crate::cases::incline::per_thickness(shape, u)
            } else {
                u.to_string()
            };
            (*n, unit)
        })
        .collect()
}

/// The columns a periodic FCC deck writes, in the case's units.
pub const FCC_COLUMNS: [(&str, &str); 11] = [
    ("axial_strain", "1"),
    ("sxx", "Pa"),
    ("syy", "Pa"),
    ("szz", "Pa"),
    ("lx", "m"),
    ("ly", "m"),
    ("layer_spacing", "m"),
    ("strain_rate_x", "1/s"),
    ("strain_rate_y", "1/s"),
    ("strain_rate_z", "1/s"),
    ("servo_error_max", "1"),
];

/// The energies a LAMMPS or LIGGGHTS FCC deck writes after `FCC_COLUMNS`: the judge stops where
/// the kinetic energy (about the affine field) leaves the homogeneous path's round-off.
pub const FCC_ENERGY_COLUMNS: [(&str, &str); 2] = [("kinetic_energy", "J"), ("elastic_energy", "J")];

/// Each deck's run label and series file, as `submission.toml` lists them.
pub fn series_files(decks: &[Deck]) -> Vec<(String, String)> {
    decks
        .iter()
        .map(|d| (d.label.clone(), d.output.clone()))
        .collect()
}

/// `submission.toml`: the code, what its decks set, the series files and their columns. LAMMPS'
/// and LIGGGHTS' `fix print` files (LIGGGHTS writes the title line alone) are read as
/// `lammps-print`, YADE's scripts write CSV.
pub fn submission(
    engine: Engine,
    written_for: &str,
    runs: &[(String, String)],
    columns: &[(&str, &str)],
    settings: &[(&str, String)],
    timestep: f64,
) -> String {
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let (inputs, format) = match engine {
        Engine::Yade => ("scripts", "csv"),
        Engine::Lammps | Engine::Liggghts => ("decks", "lammps-print"),
    };
    let mut s = format!(
        "# Written by `demverify export --engine {}`: maps the {inputs}' series onto the case's.\n\
         [code]\nname = {}\nversion = {}\ntimestep_s = {}\n",
        engine.name(),
        quote(engine.code_name()),
        quote(&format!(
            "the installed {} ({inputs} written for {written_for})",
            engine.program().0
        )),
        num(timestep)
    );
    for (k, v) in settings {
        s.push_str(&format!("{k} = {}\n", quote(v)));
    }
    let (spring, why) = engine.tangential_spring();
    let spring = toml::Value::try_from(spring).expect("a string");
    s.push_str(&format!("\n[law]\n# {why}.\ntangential_spring = {spring}\n"));
    s.push_str(&format!(
        "\n[files]\nformat = {}\n\n[files.runs]\n",
        quote(format)
    ));
    for (label, file) in runs {
        s.push_str(&format!("{label} = {}\n", quote(file)));
    }
    for (name, unit) in columns {
        s.push_str(&format!("\n[columns.{name}]\nunit = {}\n", quote(unit)));
    }
    s
}

/// One deck per run of an FCC case, in the order and with the labels the grader expects.
pub fn fcc_decks(
    spec: &FccSpec,
    deck: impl Fn(&FccSpec, &RunSpec, &str) -> Result<Deck, String>,
) -> Result<Vec<Deck>, String> {
    let labels = crate::cases::Case::expected_runs(spec)
        .into_iter()
        .map(|(l, _)| l);
    spec.runs()
        .iter()
        .zip(labels)
        .map(|(run, label)| deck(spec, run, &label))
        .collect()
}

/// Why the LAMMPS and LIGGGHTS decks cannot run an FCC case: they are written for the periodic
/// cell.
pub fn periodic_only(spec: &FccSpec, code: &str) -> Result<(), String> {
    if spec.boundary != Boundary::Periodic {
        let name = match spec.boundary {
            Boundary::WallsZ => "walls-z",
            _ => "bounded",
        };
        return Err(format!(
            "boundary = \"{name}\": the {code} decks are written for the periodic cell only"
        ));
    }
    Ok(())
}

/// The script that runs every deck of an export.
pub const RUN_ALL: &str = "run-all.sh";

/// `run-all.sh`: each deck in its case's folder, one after the other; a deck that fails is named
/// and the others still run. `LMP` (LAMMPS) or `LIGGGHTS` overrides the command (an MPI launch,
/// another binary); both codes take the same `-in`, `-log` and `-screen` options.
pub fn run_all(exports: &[CaseExport], engine: Engine) -> String {
    if engine == Engine::Yade {
        return yade::run_all(exports);
    }
    let (program, var) = engine.program();
    let mut s = format!(
        "#!/bin/sh\n\
         # Runs every deck of this export with {name}, each in its case's folder, and says which failed.\n\
         # {var} is the command: {var}=\"mpirun -np 8 {program}\" sh run-all.sh runs each deck on 8 MPI ranks.\n\
         # Grade a case afterwards with the command printed for it.\n\
         cd \"$(dirname \"$0\")\" || exit 2\n\
         {var}=${{{var}:-{program}}}\n\
         failed=0\n\
         run() {{ # case folder, deck\n  \
           (cd \"$1\" && ${var} -in \"$2\" -log \"${{2%.in}}.log\" -screen none) || {{ echo \"failed: $1/$2 (see $1/${{2%.in}}.log)\" >&2; failed=1; }}\n\
         }}\n",
        name = engine.code_name(),
    );
    for case in exports {
        for deck in &case.decks {
            s.push_str(&format!("run {} {}\n", case.id, deck.file));
        }
        s.push_str(&format!(
            "echo \"grade: demverify grade {} {}\"\n",
            shell_word(&case.case_file.display().to_string()),
            case.id
        ));
    }
    s.push_str("exit $failed\n");
    s
}

pub(crate) fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./+".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// A number with every digit a double carries, as a deck writes it.
pub fn num(x: f64) -> String {
    format!("{x:e}")
}

/// How the incline's body starts, in the words of a deck's comment.
pub(crate) fn initial_state_words(state: crate::cases::incline::InitialState) -> &'static str {
    use crate::cases::incline::InitialState;
    match state {
        InitialState::Touching => "touching the plane (zero overlap), at rest",
        InitialState::StaticOverlap => "at rest at the static overlap of m g cos(beta)",
    }
}

/// The shipped disk case (for the decks' tests).
#[cfg(test)]
pub(crate) fn disk_case() -> InclineSpec {
    let text = include_str!("../../cases/incline-disk-kebray1995.toml");
    let case = crate::cases::parse(std::path::Path::new("d.toml"), text).unwrap();
    case.as_any().downcast_ref::<InclineSpec>().unwrap().clone()
}

/// The first number after `prefix` on a deck's line that starts with it (for the decks' tests).
#[cfg(test)]
pub(crate) fn number_after(deck: &str, prefix: &str) -> f64 {
    deck.lines()
        .find_map(|l| l.strip_prefix(prefix))
        .and_then(|l| l.split(' ').next())
        .unwrap_or_else(|| panic!("no line starts with {prefix:?}"))
        .parse()
        .unwrap()
}
