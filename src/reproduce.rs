//! The command a report gives for repeating its run: `cargo run --release -- ...` from the root of
//! a checkout, with paths inside the checkout relative to it and every word quoted for a POSIX shell.

use std::path::{Component, Path, PathBuf};

/// The checkout the binary was built from, if it is still there.
pub fn checkout() -> Option<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    root.join("Cargo.toml").is_file().then(|| root.to_path_buf())
}

/// `..` and `.` resolved without touching the file system (the output folder may not exist yet).
fn lexical(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

/// Canonical form of the longest existing ancestor, with the rest appended: symlinks (`/tmp` on some
/// systems) compare equal to their targets.
fn resolved(path: &Path) -> PathBuf {
    let mut head = path.to_path_buf();
    let mut tail = Vec::new();
    loop {
        if let Ok(real) = head.canonicalize() {
            return tail.iter().rev().fold(real, |p, t| p.join(t));
        }
        match (head.file_name().map(|n| n.to_os_string()), head.parent()) {
            (Some(name), Some(parent)) => {
                tail.push(name);
                head = parent.to_path_buf();
            }
            _ => return path.to_path_buf(),
        }
    }
}

/// A path argument as the command gives it: relative to `root` when inside it, else absolute.
pub fn path_in(path: &Path, cwd: &Path, root: Option<&Path>) -> String {
    let absolute = lexical(&cwd.join(path));
    if let Some(root) = root {
        if let Ok(rel) = resolved(&absolute).strip_prefix(resolved(root)) {
            return if rel.as_os_str().is_empty() {
                ".".into()
            } else {
                rel.display().to_string()
            };
        }
    }
    if path.is_absolute() {
        path.display().to_string()
    } else {
        absolute.display().to_string()
    }
}

/// A path argument of this process's command line.
pub fn path(path: &Path) -> String {
    let cwd = std::env::current_dir().unwrap_or_default();
    path_in(path, &cwd, checkout().as_deref())
}

/// One word for a POSIX shell: as it is when it needs no quoting, else in single quotes.
pub fn quote(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// `cargo run --release -- <args>`, each argument quoted.
pub fn command(args: &[String]) -> String {
    let mut words = vec!["cargo".to_string(), "run".into(), "--release".into(), "--".into()];
    words.extend(args.iter().map(|a| quote(a)));
    words.join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_inside_the_checkout_become_relative() {
        let root = Path::new("/nonexistent/src/demverify");
        let cwd = Path::new("/nonexistent/src/demverify/cases");
        assert_eq!(path_in(Path::new("../report"), cwd, Some(root)), "report");
        assert_eq!(path_in(Path::new("."), cwd, Some(root)), "cases");
        assert_eq!(path_in(Path::new(".."), cwd, Some(root)), ".");
        assert_eq!(path_in(Path::new("/tmp/out"), cwd, Some(root)), "/tmp/out");
        assert_eq!(
            path_in(Path::new("../../x"), cwd, Some(root)),
            "/nonexistent/src/x"
        );
        assert_eq!(path_in(Path::new("x"), Path::new("/a"), None), "/a/x");
    }

    #[test]
    fn words_are_quoted_for_a_shell() {
        assert_eq!(quote("cases/a-b_c.toml"), "cases/a-b_c.toml");
        assert_eq!(quote("my report"), "'my report'");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(quote(""), "''");
        assert_eq!(quote("$HOME"), "'$HOME'");
        assert_eq!(
            command(&["run".into(), "cases".into(), "--out".into(), "a b".into()]),
            "cargo run --release -- run cases --out 'a b'"
        );
    }
}
