//! The output folder: claimed before anything runs, written so that it appears whole or not at all.
//!
//! `--out` may name a new folder, an empty one, or an earlier demverify report: one whose manifest
//! (`.demverify-report`) lists every file in it, or a report written before manifests existed
//! (its `results.json` carries the schema and every file lies in the report's layout). Anything else
//! is refused before a case runs, since replacing it would destroy what the user keeps there.
//!
//! One run at a time holds a folder: a lock file beside it (`.NAME.lock`) is locked for the run.
//! Holding it, a run removes the staging folders of runs that died (`.NAME.tmp-PID`, `.NAME.old-PID`).
//! SIGINT and SIGTERM stop the run: a write in progress is abandoned before its swap, its staging
//! folder and the lock file are removed, and the earlier report stays as it was.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// The manifest's name and its first line.
pub const MANIFEST: &str = ".demverify-report";
pub const MANIFEST_HEADER: &str = "demverify.report/1";

/// Why an output folder cannot be used; said before anything runs.
#[derive(Debug, thiserror::Error)]
#[error("--out {}: {message}", path.display())]
pub struct OutError {
    pub path: PathBuf,
    pub message: String,
}

fn refuse(path: &Path, message: impl Into<String>) -> OutError {
    OutError {
        path: path.to_path_buf(),
        message: message.into(),
    }
}

/// The claimed output folder: its lock is held until this is dropped.
#[derive(Debug)]
pub struct Claim {
    out: PathBuf,
    parent: PathBuf,
    name: String,
    lock_path: PathBuf,
    _lock: File,
}

/// What the interrupt handler needs to clean up: the claim in force, if any.
struct Active {
    parent: PathBuf,
    name: String,
    lock_path: PathBuf,
    /// The new report is in place: an interrupt now changes nothing, and the run ends as it would.
    written: bool,
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);
/// Held while a folder is written and swapped, and by the interrupt handler while it cleans up:
/// an interrupt never lands between the two renames of the swap.
static ACTIVE: Mutex<Option<Active>> = Mutex::new(None);

fn staging_name(name: &str, what: &str, pid: u32) -> String {
    format!(".{name}.{what}-{pid}")
}

/// `path` made absolute as the kernel resolves it (symbolic links and `..` in the order they
/// appear), without requiring it to exist: a missing tail is appended to the canonical form of its
/// nearest existing ancestor.
fn absolute(path: &Path) -> std::io::Result<PathBuf> {
    let joined = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    };
    let mut existing = joined.clone();
    let mut tail = Vec::new();
    while std::fs::symlink_metadata(&existing).is_err() {
        match existing.file_name() {
            Some(n) => tail.push(n.to_os_string()),
            None => break,
        }
        existing.pop();
    }
    let mut out = existing.canonicalize()?;
    for n in tail.into_iter().rev() {
        out.push(n);
    }
    Ok(out)
}

/// Claims `out` for a run that reads `inputs`: refuses what must not be replaced, takes the lock,
/// removes stale staging folders. Nothing of the user's is touched on refusal.
pub fn claim(out: &Path, inputs: &[PathBuf]) -> Result<Claim, OutError> {
    use std::os::unix::fs::MetadataExt;
    let given = out.to_string_lossy();
    let given = Path::new(given.trim_end_matches('/'));
    if let Ok(meta) = std::fs::symlink_metadata(given) {
        if meta.file_type().is_symlink() && std::fs::metadata(given).is_err() {
            return Err(refuse(
                out,
                "is a symbolic link to a missing target; give a folder, e.g. --out report",
            ));
        }
    }
    // A symbolic link is followed: the rules below apply to what it points to.
    let abs = absolute(out).map_err(|e| refuse(out, e.to_string()))?;
    let name = match abs.file_name() {
        Some(n) => n.to_string_lossy().into_owned(),
        None => {
            return Err(refuse(
                out,
                "is the root folder; give a folder of its own, e.g. --out report",
            ))
        }
    };
    // The staging folder's name must fit where the folder's does (255 bytes).
    if staging_name(&name, "tmp", u32::MAX).len() > 255 {
        return Err(refuse(
            out,
            "is a name too long to stage the report beside it; give a shorter one",
        ));
    }
    let parent = abs.parent().map(Path::to_path_buf).unwrap_or_default();
    if let Ok(cwd) = std::env::current_dir().and_then(|d| d.canonicalize()) {
        if cwd.starts_with(&abs) {
            return Err(refuse(
                out,
                "is the current folder or one of its parents, and replacing it would delete everything in it; give a folder of its own, e.g. --out report",
            ));
        }
    }
    if let Ok(meta) = std::fs::metadata(&abs) {
        if !meta.is_dir() {
            let what = if inputs.iter().any(|i| absolute(i).is_ok_and(|a| a == abs)) {
                "is a case file given to this run"
            } else {
                "is a file, not a folder"
            };
            return Err(refuse(
                out,
                format!("{what}; a report is a folder: give a new name, e.g. --out report"),
            ));
        }
        let parent_dev = std::fs::metadata(&parent).map(|m| m.dev());
        if parent_dev.is_ok_and(|d| d != meta.dev()) {
            return Err(refuse(
                out,
                "is a mount point: a report is written beside its folder and swapped into place, which a mount point does not allow; give a folder inside it, e.g. --out DIR/report",
            ));
        }
    }
    for input in inputs {
        let input_abs = absolute(input).map_err(|e| refuse(out, e.to_string()))?;
        if input_abs.starts_with(&abs) {
            return Err(refuse(
                out,
                format!(
                    "holds the case input {}, which replacing it would delete; give a folder of its own, e.g. --out report",
                    input.display()
                ),
            ));
        }
    }
    std::fs::create_dir_all(&parent)
        .map_err(|e| refuse(out, format!("cannot create {}: {e}", parent.display())))?;
    let lock_path = parent.join(format!(".{name}.lock"));
    let lock = lock_file(out, &lock_path)?;
    *active() = Some(Active {
        parent: parent.clone(),
        name: name.clone(),
        lock_path: lock_path.clone(),
        written: false,
    });
    // From here a refusal drops the claim, which removes the lock file.
    let claim = Claim {
        out: abs,
        parent,
        name,
        lock_path,
        _lock: lock,
    };
    // Holding the lock: no other run changes the folder or its staging folders.
    claim.recover();
    if claim.out.is_dir() {
        check_replaceable(out, &claim.out)?;
    }
    remove_stale(&claim.parent, &claim.name);
    // Whether the report can be staged beside the folder: found now, not after the run.
    let probe = claim
        .parent
        .join(staging_name(&claim.name, "tmp", std::process::id()));
    std::fs::create_dir(&probe)
        .and_then(|_| std::fs::remove_dir(&probe))
        .map_err(|e| {
            refuse(
                out,
                format!("cannot write beside it in {}: {e}", claim.parent.display()),
            )
        })?;
    Ok(claim)
}

fn active() -> std::sync::MutexGuard<'static, Option<Active>> {
    ACTIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Opens and locks `.NAME.lock`; a lock held by a live run is a refusal. The file may have been
/// removed by the run that held it between our open and our lock: then it is opened again, so that
/// the lock held is always the one on the file at that path.
fn lock_file(out: &Path, lock_path: &Path) -> Result<File, OutError> {
    use std::os::unix::fs::MetadataExt;
    for _ in 0..10 {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(lock_path)
            .map_err(|e| {
                refuse(
                    out,
                    format!("cannot create the lock file {}: {e}", lock_path.display()),
                )
            })?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(lock_path).unwrap_or_default();
                let holder = holder.trim();
                return Err(refuse(
                    out,
                    format!(
                        "another demverify run{} is writing this folder (it holds {}); wait for it to finish or give another --out",
                        if holder.is_empty() { String::new() } else { format!(" (pid {holder})") },
                        lock_path.display()
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(refuse(out, format!("cannot lock {}: {e}", lock_path.display())))
            }
        }
        let same = match (file.metadata(), std::fs::metadata(lock_path)) {
            (Ok(a), Ok(b)) => a.ino() == b.ino() && a.dev() == b.dev(),
            _ => false,
        };
        if same {
            let mut file = file;
            let _ = file.set_len(0);
            let _ = write!(file, "{}", std::process::id());
            return Ok(file);
        }
    }
    Err(refuse(
        out,
        format!("cannot hold the lock file {}", lock_path.display()),
    ))
}

/// Every file below `dir` and every empty folder (with a trailing `/`), relative to it, sorted.
fn files_below(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        let mut empty = true;
        for entry in std::fs::read_dir(dir.join(&rel))? {
            let entry = entry?;
            empty = false;
            let path = rel.join(entry.file_name());
            if entry.file_type()?.is_dir() {
                stack.push(path);
            } else {
                out.push(path);
            }
        }
        if empty && !rel.as_os_str().is_empty() {
            out.push(PathBuf::from(format!("{}/", rel.display())));
        }
    }
    out.sort();
    Ok(out)
}

/// Whether a file lies in the layout of a report: index.html, results.json, junit.xml,
/// data/<id>/<run>.csv and data/<id>/submission.toml,
/// figures/<id>/<figure>.svg, with <id> one of `ids` where they are known (a report written
/// before manifests names its cases in results.json), and the manifest where `manifest` allows it.
fn in_report_layout(rel: &Path, ids: Option<&[String]>, manifest: bool) -> bool {
    let parts: Vec<String> = rel.iter().map(|p| p.to_string_lossy().into_owned()).collect();
    let ext = |e: &str| rel.extension().is_some_and(|x| x == e);
    match parts.as_slice() {
        [f] => f == "index.html" || f == "results.json" || f == "junit.xml" || (manifest && f == MANIFEST),
        [top, id, name] if ids.is_none_or(|ids| ids.contains(id)) => {
            (top == "data" && (ext("csv") || name == "submission.toml")) || (top == "figures" && ext("svg"))
        }
        _ => false,
    }
}

/// A folder may be replaced when it is empty or holds an earlier report and nothing else.
fn check_replaceable(out: &Path, dir: &Path) -> Result<(), OutError> {
    let files = files_below(dir).map_err(|e| refuse(out, format!("cannot read the folder: {e}")))?;
    if files.is_empty() {
        return Ok(());
    }
    let listed = |names: &[PathBuf]| {
        let shown: Vec<String> = names.iter().take(3).map(|p| p.display().to_string()).collect();
        let more = names.len().saturating_sub(3);
        if more > 0 {
            format!("{} and {more} more", shown.join(", "))
        } else {
            shown.join(", ")
        }
    };
    let foreign: Vec<PathBuf> = match std::fs::read_to_string(dir.join(MANIFEST)) {
        Ok(text) => {
            let mut lines = text.lines();
            if lines.next() != Some(MANIFEST_HEADER) {
                return Err(refuse(
                    out,
                    format!("its {MANIFEST} is not a demverify manifest; remove the folder yourself or give another --out"),
                ));
            }
            let known: std::collections::BTreeSet<PathBuf> = lines.map(PathBuf::from).collect();
            files
                .iter()
                .filter(|f| f.as_os_str() != MANIFEST && !known.contains(*f))
                .cloned()
                .collect()
        }
        Err(_) => {
            let results = std::fs::read(dir.join("results.json"))
                .ok()
                .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
            let schema = results
                .as_ref()
                .and_then(|v| v.get("schema").and_then(|s| s.as_str()).map(str::to_string));
            let ids: Vec<String> = results
                .as_ref()
                .and_then(|v| v.get("cases").and_then(|c| c.as_array()).cloned())
                .unwrap_or_default()
                .iter()
                .filter_map(|c| c.get("id").and_then(|i| i.as_str()).map(str::to_string))
                .collect();
            if !schema.is_some_and(|s| s.starts_with("demverify.results/")) {
                return Err(refuse(
                    out,
                    format!(
                        "holds {} file{} ({}) and is not a demverify report, so it is not replaced; give a new folder name, e.g. --out report, or move the files away yourself",
                        files.len(),
                        if files.len() == 1 { "" } else { "s" },
                        listed(&files)
                    ),
                ));
            }
            files
                .iter()
                .filter(|f| !in_report_layout(f, Some(&ids), false))
                .cloned()
                .collect()
        }
    };
    if foreign.is_empty() {
        Ok(())
    } else {
        Err(refuse(
            out,
            format!(
                "is an earlier demverify report, but also holds {} that no run wrote ({}); move {} out first or give another --out",
                if foreign.len() == 1 { "a file" } else { "files" },
                listed(&foreign),
                if foreign.len() == 1 { "it" } else { "them" },
            ),
        ))
    }
}

/// Whether a folder holds nothing but what a run writes (a staging folder, or a report).
fn only_report_files(dir: &Path) -> bool {
    files_below(dir).is_ok_and(|files| files.iter().all(|f| in_report_layout(f, None, true)))
}

/// `.NAME.tmp-PID` and `.NAME.old-PID` beside the folder, with their pids.
fn staging_folders(parent: &Path, name: &str) -> Vec<(PathBuf, &'static str)> {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    for entry in entries.flatten() {
        let file_name = entry.file_name().to_string_lossy().into_owned();
        for what in ["tmp", "old"] {
            let prefix = format!(".{name}.{what}-");
            if file_name
                .strip_prefix(prefix.as_str())
                .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
                && entry.path().is_dir()
            {
                found.push((entry.path(), what));
            }
        }
    }
    found.sort();
    found
}

/// Removes the staging folders of runs that died: with the lock held, none is in use. A folder of
/// that name holding anything a run does not write is left alone, with a warning.
fn remove_stale(parent: &Path, name: &str) {
    for (path, _) in staging_folders(parent, name) {
        if only_report_files(&path) {
            if let Err(e) = std::fs::remove_dir_all(&path) {
                eprintln!(
                    "warning: cannot remove {}, left by an earlier run: {e}",
                    path.display()
                );
            }
        } else {
            eprintln!(
                "warning: {} is named like a staging folder but holds other files: left alone",
                path.display()
            );
        }
    }
}

impl Claim {
    /// A run that died between the two renames of its swap leaves no folder, its new report
    /// complete in `.NAME.tmp-PID` (the manifest is written last) and the earlier one in
    /// `.NAME.old-PID`: the newest complete one is put back in place.
    fn recover(&self) {
        if std::fs::symlink_metadata(&self.out).is_ok() {
            return;
        }
        let complete = |p: &Path| p.join(MANIFEST).is_file() && only_report_files(p);
        let written = |p: &Path| {
            std::fs::metadata(p.join(MANIFEST))
                .and_then(|m| m.modified())
                .unwrap_or(std::time::UNIX_EPOCH)
        };
        // A complete staging folder is newer than any retired one; among each, the last written.
        let newest = |what: &str| {
            staging_folders(&self.parent, &self.name)
                .into_iter()
                .filter(|(p, w)| *w == what && complete(p))
                .max_by_key(|(p, _)| written(p))
        };
        let pick = newest("tmp").or_else(|| newest("old"));
        if let Some((path, _)) = pick {
            if std::fs::rename(&path, &self.out).is_ok() {
                eprintln!(
                    "note: {} was missing after an interrupted run; its report was put back from {}",
                    self.out.display(),
                    path.display()
                );
            }
        }
    }
}

/// Whether SIGINT or SIGTERM has arrived.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Installs the SIGINT/SIGTERM handler: it waits for a write in progress to give up before its
/// swap, removes the staging folder and the lock file, and exits with 128 + the signal's number.
pub fn handle_interrupts() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            INTERRUPTED.store(true, Ordering::SeqCst);
            let guard = active();
            if guard.as_ref().is_some_and(|a| a.written) {
                // The new report is in place; the run ends with its own exit code.
                return;
            }
            if let Some(a) = guard.as_ref() {
                let pid = std::process::id();
                let _ = std::fs::remove_dir_all(a.parent.join(staging_name(&a.name, "tmp", pid)));
                let _ = std::fs::remove_file(&a.lock_path);
                eprintln!(
                    "\ninterrupted: nothing was written; {} is as it was",
                    a.parent.join(&a.name).display()
                );
            } else {
                eprintln!("\ninterrupted");
            }
            std::process::exit(128 + signal);
        }
    });
}

/// Why the report could not be put in place.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{0}")]
    Io(std::io::Error),
    #[error("{reason}; the new report was written to {} instead", aside.display())]
    Changed { reason: String, aside: PathBuf },
}

impl Claim {
    /// Writes `files` (paths relative to the folder) and a manifest listing them into a fresh
    /// folder beside it, then swaps that into place: a failure or an interrupt at any point leaves
    /// the previous folder as it was.
    pub fn write(&self, files: &[(PathBuf, Vec<u8>)]) -> Result<(), WriteError> {
        let mut guard = active();
        if interrupted() {
            return Err(WriteError::Io(std::io::Error::new(
                std::io::ErrorKind::Interrupted,
                "interrupted",
            )));
        }
        let pid = std::process::id();
        let staging = self.parent.join(staging_name(&self.name, "tmp", pid));
        let retired = self.parent.join(staging_name(&self.name, "old", pid));
        let _ = std::fs::remove_dir_all(&staging);
        let written = (|| {
            std::fs::create_dir_all(&staging)?;
            let mut manifest = format!("{MANIFEST_HEADER}\n");
            for (rel, bytes) in files {
                // Only plain relative paths: nothing a case names may land outside the folder.
                if !rel
                    .components()
                    .all(|c| matches!(c, std::path::Component::Normal(_)))
                {
                    return Err(std::io::Error::other(format!(
                        "{}: not a path inside the report",
                        rel.display()
                    )));
                }
                if interrupted() {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::Interrupted,
                        "interrupted",
                    ));
                }
                let path = staging.join(rel);
                if let Some(dir) = path.parent() {
                    std::fs::create_dir_all(dir)?;
                }
                std::fs::write(&path, bytes)?;
                manifest.push_str(&rel.to_string_lossy());
                manifest.push('\n');
            }
            std::fs::write(staging.join(MANIFEST), manifest)
        })();
        if let Err(e) = written {
            let _ = std::fs::remove_dir_all(&staging);
            return Err(WriteError::Io(e));
        }
        // The folder may have gained files while the cases ran (the lock keeps out other runs,
        // not the user): look again, and keep the new report beside it rather than replace them.
        let changed = match std::fs::symlink_metadata(&self.out) {
            Err(_) => None,
            Ok(m) if m.is_dir() => check_replaceable(&self.out, &self.out).err().map(|e| e.message),
            Ok(_) => Some("is now a file, not a folder".to_string()),
        };
        if let Some(reason) = changed {
            let aside = (0..100)
                .map(|n| match n {
                    0 => self.parent.join(format!("{}-{pid}", self.name)),
                    n => self.parent.join(format!("{}-{pid}-{n}", self.name)),
                })
                .find(|p| std::fs::symlink_metadata(p).is_err());
            let moved = aside
                .ok_or_else(|| std::io::Error::other("no free name beside it"))
                .and_then(|aside| {
                    std::fs::rename(&staging, &aside)?;
                    Ok(aside)
                });
            return match moved {
                Ok(aside) => Err(WriteError::Changed { reason, aside }),
                Err(e) => {
                    let _ = std::fs::remove_dir_all(&staging);
                    Err(WriteError::Io(e))
                }
            };
        }
        let had_previous = self.out.exists();
        if had_previous {
            let _ = std::fs::remove_dir_all(&retired);
            if let Err(e) = std::fs::rename(&self.out, &retired) {
                let _ = std::fs::remove_dir_all(&staging);
                return Err(WriteError::Io(e));
            }
        }
        if let Err(e) = std::fs::rename(&staging, &self.out) {
            if had_previous {
                let _ = std::fs::rename(&retired, &self.out);
            }
            let _ = std::fs::remove_dir_all(&staging);
            return Err(WriteError::Io(e));
        }
        if let Some(a) = guard.as_mut() {
            a.written = true;
        }
        if had_previous {
            if let Err(e) = std::fs::remove_dir_all(&retired) {
                eprintln!(
                    "warning: cannot remove the earlier report, moved to {}: {e}",
                    retired.display()
                );
            }
        }
        Ok(())
    }
}

impl Drop for Claim {
    fn drop(&mut self) {
        let mut guard = active();
        // Removed while still locked: a run that opened it meanwhile sees the inode change.
        let _ = std::fs::remove_file(&self.lock_path);
        *guard = None;
    }
}

#[cfg(test)]
#[path = "output_tests.rs"]
mod tests;
