//! Running exported decks: the code's binary found, its version read, each deck run in its case's
//! folder (on MPI ranks when asked), its log's tail kept for an error.

use std::path::Path;
use std::process::Command;

use super::{CaseExport, Engine};

/// How a deck is launched: the binary, and MPI ranks (`mpirun -np N` when N > 1; for YADE,
/// OpenMP threads, `yade -j N`).
#[derive(Clone, Debug)]
pub struct Launcher {
    pub program: String,
    pub ranks: usize,
    pub engine: Engine,
}

impl Launcher {
    /// The engine's binary on PATH, or how to install it.
    pub fn find(engine: Engine, ranks: usize) -> Result<Launcher, String> {
        let (program, _) = engine.program();
        let program = program.to_string();
        if !on_path(&program) {
            // Debian's packages are named as the engines are.
            return Err(format!(
                "{program} ({}) is not on PATH: install it (Debian, Ubuntu: apt-get install {}) or put its binary on PATH as {program}",
                engine.code_name(),
                engine.name()
            ));
        }
        if engine == Engine::Yade {
            // YADE's threads are OpenMP's (-j N): no MPI launcher.
            return Ok(Launcher {
                program,
                ranks,
                engine,
            });
        }
        if ranks > 1 && !on_path("mpirun") {
            return Err(format!(
                "--np {ranks}: mpirun is not on PATH (Debian, Ubuntu: apt-get install openmpi-bin)"
            ));
        }
        Ok(Launcher {
            program,
            ranks,
            engine,
        })
    }

    /// LAMMPS' embedded Python must import the `lammps` module (and `mpi4py` on several ranks):
    /// the FCC decks count the sliding contacts with it. Asked of `lmp` itself, since its Python
    /// need not be the one on PATH.
    pub fn check_python(&self) -> Result<(), String> {
        let mut modules = vec![("lammps", "python3-lammps")];
        if self.ranks > 1 {
            modules.push(("mpi4py", "python3-mpi4py"));
        }
        let imports: String = modules.iter().map(|(m, _)| format!("    import {m}\n")).collect();
        let input = format!("python check here \"\"\"\ndef check():\n{imports}\"\"\"\npython check invoke\n");
        let dir = tempfile::tempdir().map_err(|e| format!("cannot make a working folder: {e}"))?;
        let file = dir.path().join("check.in");
        std::fs::write(&file, input).map_err(|e| format!("cannot write {}: {e}", file.display()))?;
        let out = Command::new(&self.program)
            .args(["-log", "none", "-nocite", "-in"])
            .arg(&file)
            .current_dir(dir.path())
            .output()
            .map_err(|e| format!("cannot run {}: {e}", self.program))?;
        if out.status.success() {
            return Ok(());
        }
        let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
        // Python's own line (ModuleNotFoundError: ...) says more than LAMMPS' ERROR line.
        let why = ["Error:", "ERROR"]
            .iter()
            .find_map(|key| text.lines().find(|l| l.contains(key)))
            .unwrap_or("it failed")
            .trim()
            .to_string();
        let names = |package: bool, sep: &str| {
            modules
                .iter()
                .map(|m| if package { m.1 } else { m.0 })
                .collect::<Vec<_>>()
                .join(sep)
        };
        Err(format!(
            "the FCC decks count the sliding contacts in LAMMPS' Python, which cannot import {} ({why}): on Debian or Ubuntu apt-get install {}; elsewhere install LAMMPS' Python module{} for the Python {} embeds (a LAMMPS built with the PYTHON package)",
            names(false, " and "),
            names(true, " "),
            if self.ranks > 1 { " and mpi4py" } else { "" },
            self.program
        ))
    }

    /// The version `-h` prints: LAMMPS' date line ("29 Sep 2021 - Update 2"), LIGGGHTS' first
    /// line ("LIGGGHTS-PUBLIC 3.8.0, compiled ...").
    pub fn version(&self) -> String {
        if self.engine == Engine::Yade {
            // `yade --version` prints "Yade version: 2023.02a".
            let out = Command::new(&self.program).arg("--version").output();
            let text = out
                .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
                .unwrap_or_default();
            return text
                .lines()
                .find_map(|l| l.split_once("Yade version:").map(|(_, v)| v.trim().to_string()))
                .unwrap_or_else(|| "unknown (yade --version gave no version)".into());
        }
        // `liggghts -h` writes log.liggghts into the working folder unless told `-log none`.
        let mut command = Command::new(&self.program);
        if self.engine == Engine::Liggghts {
            command.args(["-log", "none"]);
        }
        let out = command.arg("-h").output();
        let text = out
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default();
        let found = match self.engine {
            Engine::Lammps => text
                .lines()
                .find_map(|l| l.split_once("Simulator - ").map(|(_, v)| v.trim().to_string())),
            Engine::Liggghts => liggghts_version(&text),
            Engine::Yade => None,
        };
        found.unwrap_or_else(|| format!("unknown ({} -h gave no version)", self.program))
    }

    fn command(&self) -> Command {
        if self.engine == Engine::Yade {
            let mut c = Command::new(&self.program);
            if self.ranks > 1 {
                c.arg("-j").arg(self.ranks.to_string());
            }
            return c;
        }
        if self.ranks > 1 {
            let mut c = Command::new("mpirun");
            // Open MPI refuses root without the first and more ranks than cores without the second.
            c.args(["--allow-run-as-root", "--oversubscribe", "-np"])
                .arg(self.ranks.to_string())
                .arg(&self.program);
            c
        } else {
            Command::new(&self.program)
        }
    }

    /// The command line as a user would type it.
    pub fn describe(&self) -> String {
        if self.engine == Engine::Yade && self.ranks > 1 {
            format!("{} -j {}", self.program, self.ranks)
        } else if self.engine == Engine::Yade {
            self.program.clone()
        } else if self.ranks > 1 {
            format!(
                "mpirun --allow-run-as-root --oversubscribe -np {} {}",
                self.ranks, self.program
            )
        } else {
            self.program.clone()
        }
    }

    /// Runs one deck in `dir`; an error gives the end of its log.
    pub fn run(&self, dir: &Path, deck: &str) -> Result<(), String> {
        if self.engine == Engine::Yade {
            return self.run_yade(dir, deck);
        }
        let log = format!("{}.log", deck.trim_end_matches(".in"));
        let status = self
            .command()
            .current_dir(dir)
            .args(["-in", deck, "-log", &log, "-screen", "none"])
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::piped())
            .output()
            .map_err(|e| format!("{}: cannot start {}: {e}", deck, self.describe()))?;
        if status.status.success() {
            return Ok(());
        }
        let text = std::fs::read_to_string(dir.join(&log)).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(6).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        Err(format!(
            "{deck}: {} exited with {}: {}{}",
            self.describe(),
            status.status,
            tail.join(" | "),
            String::from_utf8_lossy(&status.stderr)
                .lines()
                .last()
                .map(|l| format!(" ({l})"))
                .unwrap_or_default()
        ))
    }
}

impl Launcher {
    /// A YADE script run as `yade -n -x <script>` (no GUI, exit at its end), its output in
    /// `<run>.log`; an error gives the log's end, where Python's traceback is.
    fn run_yade(&self, dir: &Path, deck: &str) -> Result<(), String> {
        let log = format!("{}.log", deck.trim_end_matches(".py"));
        let file = std::fs::File::create(dir.join(&log)).map_err(|e| format!("{deck}: {log}: {e}"))?;
        let err = file.try_clone().map_err(|e| format!("{deck}: {log}: {e}"))?;
        let status = self
            .command()
            .current_dir(dir)
            .args(["-n", "-x", deck])
            .stdin(std::process::Stdio::null())
            .stdout(file)
            .stderr(err)
            .status()
            .map_err(|e| format!("{}: cannot start {}: {e}", deck, self.describe()))?;
        if status.success() {
            return Ok(());
        }
        let text = std::fs::read_to_string(dir.join(&log)).unwrap_or_default();
        let tail: Vec<&str> = text.lines().rev().take(4).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        Err(format!(
            "{deck}: {} -n -x exited with {status}: {}",
            self.describe(),
            tail.join(" | ")
        ))
    }
}

fn on_path(program: &str) -> bool {
    std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|p| {
            let f = p.join(program);
            f.is_file()
                && std::fs::metadata(&f).is_ok_and(|m| {
                    use std::os::unix::fs::PermissionsExt;
                    m.permissions().mode() & 0o111 != 0
                })
        })
    })
}

/// A case's `submission.toml` with the version the launcher reports and how it ran.
pub fn stamped_submission(case: &CaseExport, version: &str, launcher: &Launcher) -> String {
    let quote = |s: &str| toml::Value::String(s.to_string()).to_string();
    let mut out = String::new();
    for line in case.submission.lines() {
        if line.starts_with("version = ") {
            out.push_str(&format!("version = {}\n", quote(version)));
            out.push_str(&format!("command = {}\n", quote(&launcher.describe())));
            if launcher.engine == Engine::Yade {
                out.push_str(&format!("threads = {}\n", launcher.ranks));
            } else {
                out.push_str(&format!("mpi_ranks = {}\n", launcher.ranks));
            }
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

/// The version in LIGGGHTS' `-h` banner: "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled ...)".
pub fn liggghts_version(text: &str) -> Option<String> {
    text.lines().find_map(|l| {
        l.split_once("(Version ")
            .map(|(_, v)| v.trim_end().trim_end_matches(')').trim().to_string())
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn liggghts_banner_gives_its_version() {
        let v = super::liggghts_version(
            "LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26-19:42:32 by buildd, git commit unknown)\n\nCommand line options:\n",
        );
        assert_eq!(
            v.as_deref(),
            Some("LIGGGHTS-PUBLIC 3.8.0, compiled 2022-01-26-19:42:32 by buildd, git commit unknown")
        );
        assert_eq!(super::liggghts_version("nothing"), None);
    }
}
