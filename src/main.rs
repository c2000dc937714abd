use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use demverify::{app, reproduce};

/// Verification of DEM codes against closed-form solutions.
#[derive(Parser)]
#[command(name = "demverify", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run cases and write results.json and the CSV series (the default command).
    Run {
        /// Case files or folders of them.
        #[arg(default_value = "cases")]
        paths: Vec<PathBuf>,
        /// Output folder: a new or empty one, or an earlier report, replaced whole when the run has
        /// finished (anything else is refused).
        #[arg(long, default_value = "report")]
        out: PathBuf,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Run the FCC cases at the studies' full sample sizes (the default uses reduced samples of
        /// the same lattice).
        #[arg(long)]
        full: bool,
        /// Run cases beyond the work, sample and memory bounds (1e11 particle-steps or three hours
        /// estimated, 1e7 samples, the machine's memory).
        #[arg(long)]
        allow_long: bool,
        /// Run the cases in another code (`lammps`, `liggghts`, `yade`): its decks are exported, run and graded.
        #[arg(long)]
        engine: Option<String>,
        /// MPI ranks for --engine (mpirun -np N when N > 1); for yade, OpenMP threads (yade -j N).
        #[arg(long)]
        np: Option<usize>,
    },
    /// Write another code's input decks for cases: one per run, the submission.toml that maps
    /// their series for `grade`, and a run-all.sh.
    Export {
        /// Case files or folders of them.
        #[arg(required = true)]
        paths: Vec<PathBuf>,
        /// The code (`lammps`, `liggghts`, `yade`).
        #[arg(long)]
        engine: String,
        /// Output folder: new, empty, or an earlier export (anything else is refused).
        #[arg(long)]
        out: PathBuf,
        /// The studies' full sample sizes.
        #[arg(long)]
        full: bool,
    },
    /// Judge another code's results for a case with the same checks `run` applies: RESULTS is a
    /// folder with a submission.toml and one file per run (see the README).
    Grade {
        /// The case file the results are for.
        case: PathBuf,
        /// The folder of results.
        results: PathBuf,
        /// The code's name, over the one in submission.toml.
        #[arg(long)]
        code: Option<String>,
        /// Output folder, as for `run`.
        #[arg(long, default_value = "report")]
        out: PathBuf,
    },
    /// Pack a report folder, its case files and the participant's metadata into one zip for a
    /// round robin, with a manifest of every file's SHA-256.
    Package {
        /// A folder `run` or `grade` wrote.
        report: PathBuf,
        /// The participant's metadata (TOML; the README lists the required fields).
        #[arg(long)]
        meta: PathBuf,
        /// The archive to write (a new file, or an earlier package, replaced).
        #[arg(long)]
        out: PathBuf,
        /// A folder of the code's own inputs and outputs, kept under submitted/.
        #[arg(long)]
        inputs: Option<PathBuf>,
    },
    /// Check a package: checksums, schemas, metadata, and its series re-judged from its case files.
    VerifyPackage { package: PathBuf },
    /// Set several codes' results of the same cases side by side: one page with every code's
    /// curves against the analytic ones and every code's error per check.
    Compare {
        /// Folders `run` or `grade` wrote; the first one's cases are compared.
        #[arg(required = true)]
        reports: Vec<PathBuf>,
        /// Output folder, as for `run`.
        #[arg(long, default_value = "compare")]
        out: PathBuf,
    },
    /// List the cases found in case files or folders, with each one's estimated time.
    List {
        #[arg(default_value = "cases")]
        paths: Vec<PathBuf>,
        /// Estimate for the studies' full sample sizes.
        #[arg(long)]
        full: bool,
    },
    /// Measure engine throughput.
    Bench {
        #[command(subcommand)]
        which: Bench,
    },
}

#[derive(Subcommand)]
enum Bench {
    /// One sphere on one wall (Table 1, rolling).
    Incline {
        #[arg(long, default_value_t = 20_000_000)]
        steps: u64,
        /// The contact's coefficient of restitution, above 0 and at most 1 (default: Table 1's
        /// 0.051). 1 is the undamped law, what a peer deck without damping computes.
        #[arg(long, allow_negative_numbers = true)]
        restitution: Option<f64>,
        /// Runs timed, the fastest reported (1 to 100).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
    /// The shear phase of Knight's FCC material (servo, stress every step), k × k × L spheres.
    Fcc {
        #[arg(long, default_value_t = 8)]
        per_layer: usize,
        #[arg(long, default_value_t = 8)]
        layers: usize,
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Threads of the force loop (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Runs timed, the fastest reported (1 to 100).
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
}

/// 1 to 16 threads per core: more only costs start-up time.
fn check_threads(n: usize) -> Result<(), ExitCode> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    if n == 0 || n > 16 * cores {
        eprintln!(
            "error: --threads {n}: allowed 1 to {} (16 per core of this machine's {cores})",
            16 * cores
        );
        return Err(ExitCode::from(app::EXIT_INPUT));
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    demverify::output::handle_interrupts();
    let code = match cli.command.unwrap_or(Command::Run {
        paths: vec![PathBuf::from("cases")],
        out: PathBuf::from("report"),
        threads: None,
        full: false,
        allow_long: false,
        engine: None,
        np: None,
    }) {
        Command::Run {
            paths,
            out,
            threads,
            full,
            allow_long,
            engine,
            np,
        } => {
            if let Some(n) = threads {
                if let Err(code) = check_threads(n) {
                    return code;
                }
                if let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(n).build_global() {
                    eprintln!("error: --threads {n}: {e}");
                    return ExitCode::from(app::EXIT_INPUT);
                }
            }
            let mut args = vec!["run".to_string()];
            args.extend(paths.iter().map(|p| reproduce::path(p)));
            args.extend(["--out".into(), reproduce::path(&out)]);
            args.extend(
                threads
                    .map(|n| ["--threads".into(), n.to_string()])
                    .into_iter()
                    .flatten(),
            );
            args.extend(full.then(|| "--full".into()));
            args.extend(allow_long.then(|| "--allow-long".into()));
            let registry = demverify::cases::Registry::builtin();
            if let Some(engine) = engine {
                args.extend(["--engine".into(), engine.clone()]);
                args.extend(np.iter().flat_map(|n| ["--np".to_string(), n.to_string()]));
                return ExitCode::from(app::run_engine(
                    &registry,
                    &paths,
                    &out,
                    full,
                    &engine,
                    np.unwrap_or(1),
                    reproduce::command(&args),
                ));
            }
            if np.is_some() {
                eprintln!("error: --np is for --engine");
                return ExitCode::from(app::EXIT_INPUT);
            }
            app::run(
                &registry,
                &paths,
                &out,
                full,
                allow_long,
                reproduce::command(&args),
            )
        }
        Command::Grade {
            case,
            results,
            code,
            out,
        } => {
            let mut args = vec![
                "grade".to_string(),
                reproduce::path(&case),
                reproduce::path(&results),
            ];
            args.extend(code.iter().flat_map(|c| ["--code".to_string(), c.clone()]));
            args.extend(["--out".into(), reproduce::path(&out)]);
            let registry = demverify::cases::Registry::builtin();
            app::grade(&registry, &case, &results, code, &out, reproduce::command(&args))
        }
        Command::Export {
            paths,
            engine,
            out,
            full,
        } => app::export(
            &demverify::cases::Registry::builtin(),
            &paths,
            &engine,
            &out,
            full,
        ),
        Command::Package {
            report,
            meta,
            out,
            inputs,
        } => app::package(&report, &meta, &out, inputs.as_deref()),
        Command::VerifyPackage { package } => {
            app::verify_package(&demverify::cases::Registry::builtin(), &package)
        }
        Command::Compare { reports, out } => {
            app::compare(&demverify::cases::Registry::builtin(), &reports, &out)
        }
        Command::List { paths, full } => app::list(&paths, full),
        Command::Bench {
            which:
                Bench::Incline {
                    steps,
                    restitution,
                    repeats,
                },
        } => app::bench_incline(steps, restitution, repeats),
        Command::Bench {
            which:
                Bench::Fcc {
                    per_layer,
                    layers,
                    steps,
                    threads,
                    repeats,
                },
        } => {
            if let Err(code) = threads.map_or(Ok(()), check_threads) {
                return code;
            }
            app::bench_fcc(per_layer, layers, steps, threads, repeats)
        }
    };
    ExitCode::from(code)
}
