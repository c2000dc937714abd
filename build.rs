//! Records what the binary was built from, for the report: the git commit, whether the tracked
//! files differed from it, the compiler, the target and the profile.
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn main() {
    let commit = git(&["rev-parse", "--short=12", "HEAD"]);
    // "true"/"false", or "unknown" outside a git checkout.
    let dirty = match (&commit, git(&["status", "--porcelain", "--untracked-files=no"])) {
        (Some(_), Some(status)) => (!status.is_empty()).to_string(),
        _ => "unknown".into(),
    };
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let rustc_version = Command::new(rustc)
        .arg("--version")
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_else(|| "unknown".into());
    let env = |key: &str| std::env::var(key).unwrap_or_else(|_| "unknown".into());
    println!(
        "cargo:rustc-env=DEMVERIFY_COMMIT={}",
        commit.as_deref().unwrap_or("unknown")
    );
    println!("cargo:rustc-env=DEMVERIFY_DIRTY={dirty}");
    println!("cargo:rustc-env=DEMVERIFY_RUSTC={rustc_version}");
    println!("cargo:rustc-env=DEMVERIFY_TARGET={}", env("TARGET"));
    println!("cargo:rustc-env=DEMVERIFY_PROFILE={}", env("PROFILE"));
    // In a worktree `.git` is a file: watch the real HEAD and index, and the shared refs. The
    // sources are watched too, so that an edit after the last commit marks the build dirty.
    let git_dir = git(&["rev-parse", "--git-dir"]);
    let common_dir = git(&["rev-parse", "--git-common-dir"]);
    let mut watched: Vec<String> = [
        "src",
        "templates",
        "cases",
        "Cargo.toml",
        "Cargo.lock",
        "build.rs",
    ]
    .map(String::from)
    .to_vec();
    if let (Some(git_dir), Some(common_dir)) = (git_dir, common_dir) {
        watched.extend([
            format!("{git_dir}/HEAD"),
            format!("{git_dir}/index"),
            format!("{common_dir}/refs"),
            format!("{common_dir}/packed-refs"),
        ]);
    }
    // A path that does not exist would rerun this script on every build.
    for path in watched.iter().filter(|p| std::path::Path::new(p).exists()) {
        println!("cargo:rerun-if-changed={path}");
    }
}
