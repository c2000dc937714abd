//! The commands behind the CLI.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use serde_json::json;

use crate::cases;
use crate::cases::{CaseFile, Registry, RunOptions};
use crate::results::{CaseHead, CaseResult, Machine, Results, Status, Tool, SCHEMA};

/// A line on stdout; a closed stdout (`demverify run | head`) must not stop a run before its
/// report is written.
macro_rules! say {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Exit codes: every check passed, some check failed, bad input or usage.
pub const EXIT_PASS: u8 = 0;
pub const EXIT_FAIL: u8 = 1;
pub const EXIT_INPUT: u8 = 2;
/// The cases ran but their report could not be put in place (a full disk, a folder that changed).
pub const EXIT_OUTPUT: u8 = 3;

fn progress_bar(total: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template("{spinner} [{elapsed_precise}] {bar:40} {percent:>3}% {eta} left {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// `demverify run`: loads every case first (bad input writes nothing), runs them, writes the
/// output folder whole.
pub fn run(
    registry: &Registry,
    paths: &[PathBuf],
    out: &Path,
    full: bool,
    allow_long: bool,
    command: String,
) -> u8 {
    let mut files = match registry.load_all(paths) {
        Ok(files) => files,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    apply(&mut files, full);
    if !admit(&files, allow_long) {
        return EXIT_INPUT;
    }
    let mut inputs: Vec<PathBuf> = paths.to_vec();
    inputs.extend(files.iter().map(|f| f.path.clone()));
    let claim = match crate::output::claim(out, &inputs) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    // The bar counts planned particle-steps (the incline's transition search at its longest); each
    // case moves it to the end of its share when it ends, whatever it did.
    let threads = rayon::current_num_threads();
    let shares: Vec<u64> = files
        .iter()
        .map(|f| f.spec.plan(threads).particle_steps.max(1.0) as u64)
        .collect();
    let bar = progress_bar(shares.iter().fold(0u64, |a, b| a.saturating_add(*b)));
    // The cases run side by side (each also runs its own runs side by side), so that one case's
    // judging and figures overlap another's simulations. Verdicts print in the cases' order.
    let planned_so_far = std::sync::atomic::AtomicU64::new(0);
    let lines = std::sync::Mutex::new((0usize, vec![None; files.len()]));
    let produced: Vec<Produced> = files
        .par_iter()
        .zip(&shares)
        .enumerate()
        .map(|(index, (file, share))| {
            bar.set_message(file.spec.common().id.clone());
            let started = Instant::now();
            let (result, outcome) = run_case(file, &bar);
            let so_far = planned_so_far.fetch_add(*share, std::sync::atomic::Ordering::Relaxed) + share;
            bar.set_position(bar.position().max(so_far));
            let case = Produced::new(file, result, outcome, started.elapsed().as_secs_f64());
            let mut lines = lines.lock().unwrap_or_else(|e| e.into_inner());
            let (next, ready) = &mut *lines;
            ready[index] = Some(case.line());
            while let Some(Some(line)) = ready.get(*next) {
                // Verdicts go to stdout, above the bar where there is one.
                bar.suspend(|| say!("{line}"));
                *next += 1;
            }
            case
        })
        .collect();
    bar.finish_and_clear();
    finish(claim, out, produced, command, None, Vec::new())
}

/// One case's result, its outcome (when it has one) and what the report shows of it.
struct Produced {
    result: CaseResult,
    outcome: Option<crate::outcome::Outcome>,
    presentation: Option<crate::report::Presentation>,
    seconds: f64,
}

impl Produced {
    fn new(
        file: &CaseFile,
        result: CaseResult,
        outcome: Option<crate::outcome::Outcome>,
        seconds: f64,
    ) -> Produced {
        let presentation = outcome.as_ref().map(|o| file.spec.present(o, &result.checks));
        Produced {
            result,
            outcome,
            presentation,
            seconds,
        }
    }

    fn line(&self) -> String {
        format!(
            "{:<40} {:<5} {}  ({:.1} s)",
            self.result.id,
            match self.result.status {
                Status::Pass => "pass",
                Status::Fail => "FAIL",
                Status::Error => "ERROR",
            },
            summary_line(&self.result),
            self.seconds
        )
    }
}

/// Writes the output folder whole: the series (with our own `submission.toml` beside each case's,
/// when the engine produced them), results.json, junit.xml and the report. Exit code as for `run`.
fn finish(
    claim: crate::output::Claim,
    out: &Path,
    produced: Vec<Produced>,
    command: String,
    code: Option<crate::grade::CodeInfo>,
    extra: Vec<(PathBuf, Vec<u8>)>,
) -> u8 {
    let mut artifacts: Vec<(PathBuf, Vec<u8>)> = extra;
    let mut seconds = std::collections::BTreeMap::new();
    for case in &produced {
        seconds.insert(case.result.id.clone(), case.seconds);
        let Some(outcome) = &case.outcome else {
            continue;
        };
        for r in &outcome.runs {
            let path = CaseResult::series_path(&case.result.id, &r.label);
            artifacts.push((path.into(), r.series.to_csv().into_bytes()));
        }
        let written = code.clone().unwrap_or_else(|| {
            let mut settings = std::collections::BTreeMap::new();
            settings.insert(
                "source".to_string(),
                toml::Value::String("demverify run (its own engine)".into()),
            );
            crate::grade::own_code(settings)
        });
        let text = crate::grade::submission_text(&written, &outcome.scalars);
        let path = format!("data/{}/{}", case.result.id, crate::grade::SUBMISSION);
        artifacts.push((path.into(), text.into_bytes()));
    }
    let (results, presentations): (Vec<CaseResult>, Vec<_>) =
        produced.into_iter().map(|c| (c.result, c.presentation)).unzip();
    let results = Results {
        schema: SCHEMA,
        tool: Tool::this(),
        generated_utc: crate::results::utc_now(),
        command,
        machine: Machine::this(rayon::current_num_threads()),
        verdict: crate::results::Verdict::of(&results),
        code,
        cases: results,
    };
    let json = match serde_json::to_vec_pretty(&results) {
        Ok(j) => j,
        Err(e) => {
            eprintln!("error: cannot encode results: {e}");
            return EXIT_OUTPUT;
        }
    };
    artifacts.push(("results.json".into(), json));
    match crate::junit::render(&results, &seconds) {
        Ok(xml) => artifacts.push(("junit.xml".into(), xml.into_bytes())),
        Err(e) => {
            eprintln!("error: cannot encode junit.xml: {e}");
            return EXIT_OUTPUT;
        }
    }
    match crate::report::render(&results, &presentations) {
        Ok(files) => artifacts.extend(files),
        Err(e) => {
            eprintln!("error: cannot render the report: {e}");
            return EXIT_OUTPUT;
        }
    }
    if let Err(e) = claim.write(&artifacts) {
        if crate::output::interrupted() {
            // The signal handler cleans up and exits with the signal's code.
            loop {
                std::thread::park();
            }
        }
        eprintln!("error: {}: cannot write the output folder: {e}", out.display());
        return EXIT_OUTPUT;
    }
    say!(
        "wrote {}, {} and {}",
        out.join("index.html").display(),
        out.join("results.json").display(),
        out.join("junit.xml").display()
    );
    if results.cases.iter().all(|c| c.status == Status::Pass) {
        EXIT_PASS
    } else {
        EXIT_FAIL
    }
}

/// `demverify grade`: judges another code's results for one case with the case's own checks.
/// Reads everything first (bad input writes nothing).
pub fn grade(
    registry: &Registry,
    case_path: &Path,
    results_dir: &Path,
    code_name: Option<String>,
    out: &Path,
    command: String,
) -> u8 {
    let file = match registry.load(case_path) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let started = Instant::now();
    let (submission, outcome) = match crate::grade::outcome(file.spec.as_ref(), &file.path, results_dir) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let mut code = submission.code.clone();
    if let Some(name) = code_name {
        if name.trim().is_empty() || name.chars().any(char::is_control) {
            eprintln!("error: --code: a code's name, not empty and without control characters");
            return EXIT_INPUT;
        }
        code.name = name;
    }
    let inputs = vec![case_path.to_path_buf(), results_dir.to_path_buf()];
    let claim = match crate::output::claim(out, &inputs) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let head = case_head(&file);
    let (result, outcome) = match crate::grade::judge(file.spec.as_ref(), &submission, &outcome) {
        Ok(checks) => (CaseResult::from_outcome(head, &outcome, checks), Some(outcome)),
        Err(e) => (CaseResult::from_error(head, e), None),
    };
    let mut case = Produced::new(&file, result, outcome, started.elapsed().as_secs_f64());
    case.result.graded = Some(format!("{} ({})", code.label(), results_dir.display()));
    if let Some(p) = case.presentation.as_mut() {
        p.tables.insert("numerics".into(), code.numerics_table());
    }
    say!("{}", case.line());
    finish(claim, out, vec![case], command, Some(code), Vec::new())
}

fn apply(files: &mut [CaseFile], full: bool) {
    for file in files.iter_mut() {
        file.spec.apply(&RunOptions { full });
    }
}

/// States each case's planned work; refuses (false) a case beyond the bounds unless `allow_long`,
/// warns of a long one with its estimated time.
fn admit(files: &[CaseFile], allow_long: bool) -> bool {
    let threads = rayon::current_num_threads();
    let machine = crate::plan::machine_memory();
    let mut total = 0.0;
    for file in files {
        let plan = file.spec.plan(threads);
        if let Some(why) = crate::plan::refusal(&plan, threads, machine) {
            if !allow_long {
                eprintln!("error: {}: {why}", file.path.display());
                return false;
            }
            eprintln!(
                "warning: {}: {why} (--allow-long: running anyway)",
                file.path.display()
            );
        }
        let seconds = plan.seconds(threads);
        if seconds > crate::plan::WARN_SECONDS {
            eprintln!(
                "warning: {}: about {} on {threads} thread{} ({plan})",
                file.path.display(),
                crate::plan::duration(seconds),
                if threads == 1 { "" } else { "s" }
            );
        }
        total += seconds;
    }
    if total > crate::plan::WARN_SECONDS && files.len() > 1 {
        eprintln!("warning: about {} in all", crate::plan::duration(total));
    }
    true
}

fn case_head(file: &CaseFile) -> CaseHead {
    let common = file.spec.common();
    CaseHead {
        id: common.id.clone(),
        kind: common.kind.clone(),
        title: common.title.clone(),
        reference: common.reference.clone(),
        file: file.path.display().to_string(),
        sha256: file.sha256.clone(),
    }
}

fn run_case(file: &CaseFile, bar: &ProgressBar) -> (CaseResult, Option<crate::outcome::Outcome>) {
    let head = case_head(file);
    match file.spec.run(bar) {
        Ok(outcome) => match file.spec.judge(&outcome) {
            Ok(checks) => (CaseResult::from_outcome(head, &outcome, checks), Some(outcome)),
            Err(e) => (CaseResult::from_error(head, e), None),
        },
        Err(e) => (CaseResult::from_error(head, e.to_string()), None),
    }
}

fn summary_line(result: &CaseResult) -> String {
    if let Some(e) = &result.error {
        return e.clone();
    }
    let passed = result.checks.iter().filter(|c| c.passed).count();
    let worst = result
        .checks
        .iter()
        .map(|c| c.error() / c.tolerance)
        .fold(0.0f64, f64::max);
    format!(
        "{passed}/{} checks, worst error {:.2e} of its tolerance",
        result.checks.len(),
        worst
    )
}

/// `demverify package`: the archive is written beside its name and moved into place whole; an
/// existing file is replaced only if it is a package itself.
pub fn package(report: &Path, meta: &Path, out: &Path, inputs: Option<&Path>) -> u8 {
    let absolute = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let out_dir = absolute(
        out.parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new(".")),
    );
    let inside = [Some(report), inputs]
        .into_iter()
        .flatten()
        .any(|d| out_dir.starts_with(absolute(d)));
    if inside {
        eprintln!(
            "error: {}: inside the folder being packaged: give --out a place outside it",
            out.display()
        );
        return EXIT_INPUT;
    }
    if out.exists() {
        let is_package = std::fs::File::open(out)
            .ok()
            .and_then(|f| zip::ZipArchive::new(f).ok())
            .is_some_and(|mut a| a.by_name(crate::package::MANIFEST).is_ok());
        if !is_package {
            eprintln!(
                "error: {}: exists and is not a demverify package: refusing to replace it",
                out.display()
            );
            return EXIT_INPUT;
        }
    }
    let bytes = match crate::package::build(report, meta, inputs) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let dir = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let written = tempfile::NamedTempFile::new_in(dir).and_then(|mut tmp| {
        use std::io::Write;
        tmp.write_all(&bytes)?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            tmp.as_file()
                .set_permissions(std::fs::Permissions::from_mode(0o644))?;
        }
        tmp.as_file().sync_all()?;
        tmp.persist(out).map_err(|e| e.error)?;
        Ok(())
    });
    match written {
        Ok(()) => {
            say!("wrote {} ({} bytes)", out.display(), bytes.len());
            EXIT_PASS
        }
        Err(e) => {
            eprintln!("error: {}: {e}", out.display());
            EXIT_OUTPUT
        }
    }
}

/// `demverify verify-package`: exit 0 only when every checksum, schema and required field holds
/// and the series re-judged from the case files give the recorded checks.
pub fn verify_package(registry: &Registry, package: &Path) -> u8 {
    let problems = crate::package::verify(registry, package);
    if problems.is_empty() {
        say!("{}: verified", package.display());
        return EXIT_PASS;
    }
    for p in &problems {
        eprintln!("error: {}: {p}", package.display());
    }
    EXIT_FAIL
}

/// `demverify compare`.
pub fn compare(registry: &Registry, reports: &[PathBuf], out: &Path) -> u8 {
    let files = match crate::compare::build(registry, reports) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let claim = match crate::output::claim(out, reports) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    if let Err(e) = claim.write(&files) {
        eprintln!("error: {}: cannot write the output folder: {e}", out.display());
        return EXIT_OUTPUT;
    }
    say!("wrote {}", out.join("index.html").display());
    EXIT_PASS
}

/// `demverify list`.
pub fn list(paths: &[PathBuf], full: bool) -> u8 {
    match Registry::builtin().load_all(paths) {
        Ok(mut files) => {
            apply(&mut files, full);
            let threads = rayon::current_num_threads();
            for f in files {
                let c = f.spec.common();
                let plan = f.spec.plan(threads);
                let refused = crate::plan::refusal(&plan, threads, crate::plan::machine_memory()).is_some();
                say!(
                    "{:<40} {:<14} {:>8}{}  {}",
                    c.id,
                    c.kind,
                    crate::plan::duration(plan.seconds(threads)),
                    if refused {
                        " (beyond the bounds: needs --allow-long)"
                    } else {
                        ""
                    },
                    c.title
                );
            }
            EXIT_PASS
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_INPUT
        }
    }
}

/// Most repeats of a benchmark (`--repeats`); the fastest is reported.
const MAX_BENCH_REPEATS: usize = 100;

fn check_repeats(bench: &str, repeats: usize) -> bool {
    let ok = (1..=MAX_BENCH_REPEATS).contains(&repeats);
    if !ok {
        eprintln!("error: bench {bench}: --repeats {repeats}: allowed 1 to {MAX_BENCH_REPEATS}");
    }
    ok
}

/// A benchmark's case, read from the text built into the binary, as its concrete spec.
fn bench_spec<T: Clone + 'static>(name: &str, text: &str) -> Option<T> {
    match cases::parse(Path::new(name), text) {
        Ok(case) => case.as_any().downcast_ref::<T>().cloned(),
        Err(e) => {
            eprintln!("error: {e}");
            None
        }
    }
}

/// The Table 1 sphere of the seed, rolling at φ = 20°, for the incline benchmark.
const BENCH_INCLINE: &str = include_str!("../cases/incline-sphere-artigaut2019.toml");

/// `demverify bench incline`: steps of one sphere on one wall, one thread, with Table 1's
/// restitution or `restitution`.
pub fn bench_incline(steps: u64, restitution: Option<f64>, repeats: usize) -> u8 {
    if !check_repeats("incline", repeats) {
        return EXIT_INPUT;
    }
    let mut spec = match bench_spec::<cases::incline::InclineSpec>(
        "cases/incline-sphere-artigaut2019.toml",
        BENCH_INCLINE,
    ) {
        Some(s) => s,
        None => return EXIT_INPUT,
    };
    let cases::common::ContactSpec::HertzMindlin {
        restitution: ref mut e,
        ..
    } = spec.contact
    else {
        unreachable!("Table 1 is Hertz–Mindlin")
    };
    if let Some(wanted) = restitution {
        let allowed = cases::common::RESTITUTION;
        if !allowed.contains(wanted) {
            eprintln!(
                "error: bench incline: --restitution {wanted}: allowed {}",
                allowed.describe()
            );
            return EXIT_INPUT;
        }
        *e = wanted;
    }
    let restitution = *e;
    let wall = cases::incline::time_steps(&spec, 20.0, steps, repeats);
    say!(
        "{}",
        json!({
            "bench": "incline",
            "particles": 1,
            "restitution": restitution,
            "damped": restitution < 1.0,
            "steps": steps,
            "threads": 1,
            "wall_s": wall,
            "repeats": repeats,
            "particle_steps_per_s": steps as f64 / wall,
        })
    );
    EXIT_PASS
}

const BENCH_FCC: &str = include_str!("../cases/fcc-triaxial-knight2014.toml");

/// Times the threads of this process have gone to sleep (voluntary context switches, summed over
/// `/proc/self/task`); `None` where there is no such file (not Linux).
fn thread_sleeps() -> Option<u64> {
    let mut total = 0;
    // A thread that exits between the listing and the read is skipped.
    for task in std::fs::read_dir("/proc/self/task").ok()?.flatten() {
        let Ok(status) = std::fs::read_to_string(task.path().join("status")) else {
            continue;
        };
        total += status
            .lines()
            .find_map(|l| l.strip_prefix("voluntary_ctxt_switches:"))
            .and_then(|v| v.trim().parse::<u64>().ok())
            .unwrap_or(0);
    }
    Some(total)
}

/// The process's peak resident set (bytes), where the kernel reports it.
fn peak_rss() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kb = status.lines().find_map(|l| l.strip_prefix("VmHWM:"))?;
    kb.trim()
        .trim_end_matches("kB")
        .trim()
        .parse::<u64>()
        .ok()
        .map(|k| k * 1024)
}

/// `demverify bench fcc`: one axisymmetric test of Knight's material at μ = 0.3; the shear phase
/// (the stress and the servo every step, sampling every 1/10 of it) is timed, and the whole run
/// (lattice, neighbour list, consolidation) is reported beside it.
pub fn bench_fcc(per_layer: usize, layers: usize, steps: u64, threads: Option<usize>, repeats: usize) -> u8 {
    if !check_repeats("fcc", repeats) {
        return EXIT_INPUT;
    }
    let mut spec = match bench_spec::<cases::fcc::FccSpec>("cases/fcc-triaxial-knight2014.toml", BENCH_FCC) {
        Some(s) => s,
        None => return EXIT_INPUT,
    };
    use cases::fcc::{MAX_LAYERS, MAX_PER_LAYER};
    if !(3..=MAX_PER_LAYER).contains(&per_layer)
        || !(4..=MAX_LAYERS).contains(&layers)
        || !layers.is_multiple_of(2)
        || steps == 0
    {
        eprintln!(
            "error: bench fcc: needs --per-layer in [3, {MAX_PER_LAYER}], an even --layers in [4, {MAX_LAYERS}] and --steps ≥ 1"
        );
        return EXIT_INPUT;
    }
    let needed =
        crate::plan::BASE_BYTES + (per_layer * per_layer * layers) as f64 * crate::plan::BYTES_PER_PARTICLE;
    if let Some(total) = crate::plan::machine_memory().filter(|&t| needed > t) {
        eprintln!(
            "error: bench fcc: {} spheres need about {} of memory and this machine has {}",
            per_layer * per_layer * layers,
            crate::plan::bytes(needed),
            crate::plan::bytes(total)
        );
        return EXIT_INPUT;
    }
    spec.output_points = 10;
    spec.axial_strain = steps as f64 * spec.rate() * spec.timestep;
    let pool = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads.unwrap_or(0))
        .build()
    {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: --threads: {e}");
            return EXIT_INPUT;
        }
    };
    let run = cases::fcc::RunSpec {
        mu: 0.3,
        mode: cases::fcc::Mode::Axisymmetric,
        b: None,
        size: (per_layer, layers),
        timestep_fraction: None,
        confining_stress: None,
    };
    // The best of the repeats: the machine's other load only ever slows a run down.
    let (mut wall, mut whole) = (f64::INFINITY, f64::INFINITY);
    let mut phases = None;
    let mut fastest = None;
    let mut first_peak = None;
    let mut sleeps = None;
    let mut result = None;
    for _ in 0..repeats {
        let start = Instant::now();
        let before = thread_sleeps();
        let r = pool.install(|| cases::fcc::simulate_timed(&spec, &run, &ProgressBar::hidden(), true));
        let slept = thread_sleeps().zip(before).map(|(a, b)| a.saturating_sub(b));
        // One test's footprint, as a single run of another code has it: later repeats reuse
        // memory the allocator kept.
        first_peak = first_peak.or_else(peak_rss);
        whole = whole.min(start.elapsed().as_secs_f64());
        let failed = match &r {
            Ok((run, shear)) => {
                // The phases of the fastest repeat.
                if shear.wall.as_secs_f64() < wall {
                    wall = shear.wall.as_secs_f64();
                    phases = shear.phases;
                    fastest = Some(*shear);
                    let steps = ["consolidation_steps", "shear_steps"]
                        .iter()
                        .filter_map(|k| run.summary.get(*k).and_then(serde_json::Value::as_u64))
                        .sum::<u64>()
                        .max(1);
                    sleeps = slept.map(|s| s as f64 / steps as f64);
                }
                false
            }
            Err(_) => true,
        };
        result = Some(r);
        if failed {
            break;
        }
    }
    let result = result.expect("at least one repeat");
    match result {
        Ok((r, _)) => {
            let particles = r.summary["particles"].as_u64().unwrap_or(0);
            // The shear loop runs steps + 1 force evaluations.
            let steps = r.summary["shear_steps"].as_u64().unwrap_or(0) + 1;
            say!(
                "{}",
                json!({
                    "bench": "fcc",
                    "phase": "shear",
                    "particles": particles,
                    "steps": steps,
                    "threads": pool.current_num_threads(),
                    "wall_s": wall,
                    "repeats": repeats,
                    "particle_steps_per_s": (particles * steps) as f64 / wall,
                    "whole_run_s": whole,
                    // Seconds per phase of the fastest repeat; `other` is the stress, the servo, the health checks
                    // and the sampling around the engine's steps.
                    "phases_s": phases.map(|p| json!({
                        "first_half": p.first_half,
                        "neighbors": p.neighbors,
                        "pairs": p.pairs,
                        "second_half": p.second_half,
                        "walls": p.walls,
                        "other": wall - p.total(),
                        "rebuilds": p.rebuilds,
                    })),
                    // Per pass of the step (first half; forces: the list's check and the pairs,
                    // the walls and rebuilds being the leader's outside any piece; second half),
                    // seconds of the fastest repeat: the leader waiting at the passes' ends for a
                    // helper's last piece, and the time in pieces of the leader and the helpers.
                    // Equal shares and little waiting: the passes split; unequal shares: one
                    // thread ran slower than the other. `open`: the passes' time from publication
                    // to their last piece's end, of which a helper spent `late` before its first
                    // claim and the rest less its pieces idle at the end (its pieces left none it
                    // could claim while the leader ran a long one).
                    "threads_s": phases.filter(|_| pool.current_num_threads() > 1).map(|p| {
                        let pass = |s: &crate::engine::Sharing| json!({
                            "waited": s.waited,
                            "leader": s.leader,
                            "helpers": s.helpers,
                            "open": s.open,
                            "late": s.late,
                        });
                        json!({
                            "first_half": pass(&p.sharing[0]),
                            "forces": pass(&p.sharing[1]),
                            "second_half": pass(&p.sharing[2]),
                        })
                    }),
                    // How often a thread ran out of work and slept, per step of the whole run
                    // (consolidation and shear): each is a wake-up the next parallel pass waits for.
                    "thread_sleeps_per_step": sleeps,
                    // The rest of the fastest repeat: the lattice and its first list, the
                    // consolidation, and every list build of the test (within both phases).
                    "setup_s": fastest.map(|s| s.setup.as_secs_f64()),
                    "consolidation_s": fastest.map(|s| s.consolidation.as_secs_f64()),
                    "list_builds": fastest.map(|s| s.list_builds),
                    "list_build_s": fastest.map(|s| s.list_build.as_secs_f64()),
                    // The process's peak resident memory (VmHWM) at the end of the first repeat.
                    "peak_rss_bytes": first_peak,
                    "bytes_per_particle": first_peak.map(|b| b as f64 / particles.max(1) as f64),
                })
            );
            EXIT_PASS
        }
        Err(e) => {
            eprintln!("error: {e}");
            EXIT_FAIL
        }
    }
}

/// Loads the cases and writes each one's decks for `engine_name`; every case is read and exported
/// before anything is written, so a case the code cannot run writes nothing.
fn exports(
    registry: &Registry,
    paths: &[PathBuf],
    engine_name: &str,
    full: bool,
) -> Result<
    (
        Vec<CaseFile>,
        crate::export::Engine,
        Vec<crate::export::CaseExport>,
    ),
    String,
> {
    let engine = crate::export::Engine::parse(engine_name)?;
    let mut files = registry.load_all(paths).map_err(|e| e.to_string())?;
    apply(&mut files, full);
    let exported = files
        .iter()
        .map(|f| crate::export::export_case(f, engine))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((files, engine, exported))
}

/// `demverify export`: the decks, submission.toml files and run-all.sh, written as `run` writes
/// its folder (the same rules for --out).
pub fn export(registry: &Registry, paths: &[PathBuf], engine_name: &str, out: &Path, full: bool) -> u8 {
    let (files, engine, exported) = match exports(registry, paths, engine_name, full) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let mut inputs: Vec<PathBuf> = paths.to_vec();
    inputs.extend(files.iter().map(|f| f.path.clone()));
    let claim = match crate::output::claim(out, &inputs) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    if let Err(e) = claim.write(&crate::export::files(&exported, engine)) {
        eprintln!("error: {}: cannot write the output folder: {e}", out.display());
        return EXIT_OUTPUT;
    }
    let decks: usize = exported.iter().map(|c| c.decks.len()).sum();
    say!(
        "wrote {decks} {} decks for {} case{} and {}",
        engine.name(),
        exported.len(),
        if exported.len() == 1 { "" } else { "s" },
        out.join(crate::export::RUN_ALL).display()
    );
    EXIT_PASS
}

/// `demverify run --engine`: exports the cases, runs every deck in the code (on `ranks` MPI ranks),
/// grades each case's series with its judge and writes the report as `run` does, the decks, logs
/// and series under `<engine>/` in it. Exit codes as for `run`.
pub fn run_engine(
    registry: &Registry,
    paths: &[PathBuf],
    out: &Path,
    full: bool,
    engine_name: &str,
    ranks: usize,
    command: String,
) -> u8 {
    let (files, engine, exported) = match exports(registry, paths, engine_name, full) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if ranks == 0 || ranks > 1024 * cores {
        eprintln!("error: --np {ranks}: allowed 1 to {}", 1024 * cores);
        return EXIT_INPUT;
    }
    let launcher = match crate::export::run::Launcher::find(engine, ranks) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let counts_sliding = exported
        .iter()
        .any(|c| c.decks.iter().any(|d| d.text.contains("\npython sliding ")));
    if engine == crate::export::Engine::Lammps && counts_sliding {
        if let Err(e) = launcher.check_python() {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    }
    let version = launcher.version();
    let mut inputs: Vec<PathBuf> = paths.to_vec();
    inputs.extend(files.iter().map(|f| f.path.clone()));
    let claim = match crate::output::claim(out, &inputs) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_INPUT;
        }
    };
    let work = match tempfile::Builder::new().prefix("demverify-engine-").tempdir() {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: cannot make a working folder: {e}");
            return EXIT_OUTPUT;
        }
    };
    let mut written = crate::export::files(&exported, engine);
    for case in &exported {
        let stamped = crate::export::run::stamped_submission(case, &version, &launcher);
        let path = PathBuf::from(&case.id).join(crate::grade::SUBMISSION);
        if let Some(entry) = written.iter_mut().find(|(p, _)| *p == path) {
            entry.1 = stamped.into_bytes();
        }
    }
    for (path, bytes) in &written {
        let target = work.path().join(path);
        let made = target
            .parent()
            .map_or(Ok(()), std::fs::create_dir_all)
            .and_then(|_| std::fs::write(&target, bytes));
        if let Err(e) = made {
            eprintln!("error: {}: {e}", target.display());
            return EXIT_OUTPUT;
        }
    }
    let total: u64 = exported.iter().map(|c| c.decks.len() as u64).sum();
    let bar = progress_bar(total);
    let mut produced = Vec::new();
    let mut code = None;
    for (case, file) in exported.iter().zip(&files) {
        bar.set_message(case.id.clone());
        let started = Instant::now();
        let dir = work.path().join(&case.id);
        let mut failure = None;
        for deck in &case.decks {
            if let Err(e) = launcher.run(&dir, &deck.file) {
                failure.get_or_insert(e);
            }
            bar.inc(1);
        }
        let head = case_head(file);
        let graded = match failure {
            Some(e) => Err(e),
            None => crate::grade::outcome(file.spec.as_ref(), &file.path, &dir).map_err(|e| e.to_string()),
        };
        let (result, outcome) = match graded {
            Ok((submission, outcome)) => {
                let judged = crate::grade::judge(file.spec.as_ref(), &submission, &outcome);
                code.get_or_insert(submission.code);
                match judged {
                    Ok(checks) => (CaseResult::from_outcome(head, &outcome, checks), Some(outcome)),
                    Err(e) => (CaseResult::from_error(head, e), None),
                }
            }
            Err(e) => (CaseResult::from_error(head, e), None),
        };
        let mut case_done = Produced::new(file, result, outcome, started.elapsed().as_secs_f64());
        case_done.result.graded = Some(format!(
            "{} {version} ({}, decks under {}/{})",
            engine.code_name(),
            launcher.describe(),
            engine.name(),
            case.id
        ));
        if let (Some(p), Some(c)) = (case_done.presentation.as_mut(), code.as_ref()) {
            p.tables.insert("numerics".into(), c.numerics_table());
        }
        let line = case_done.line();
        bar.suspend(|| say!("{line}"));
        produced.push(case_done);
    }
    bar.finish_and_clear();
    // Everything the code read and wrote, kept in the report.
    let mut extra = Vec::new();
    let mut stack = vec![work.path().to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            if path.is_dir() {
                stack.push(path);
            } else if let (Ok(bytes), Ok(rel)) = (std::fs::read(&path), path.strip_prefix(work.path())) {
                extra.push((PathBuf::from(engine.name()).join(rel), bytes));
            }
        }
    }
    extra.sort();
    let code = code.unwrap_or_else(|| crate::grade::CodeInfo {
        name: engine.code_name().into(),
        version: version.clone(),
        settings: Default::default(),
        law: None,
    });
    finish(claim, out, produced, command, Some(code), extra)
}
