//! Which source a benchmark measured: the git commit of the checkout the crate was built
//! from, and whether that tree had uncommitted changes. Read at run time from
//! `CARGO_MANIFEST_DIR` with the `git` command; it does not embed anything at build time,
//! so a binary moved away from its checkout reports "unknown".

use std::path::Path;
use std::process::Command;

/// The commit a record was measured on.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// `git rev-parse HEAD` of the checkout, or "unknown" outside a git checkout.
    pub commit: String,
    /// Whether `git status --porcelain` listed any change; `None` outside a git checkout.
    pub dirty: Option<bool>,
}

/// The commit field of records that predate it (and of measurements outside git).
pub fn unknown_commit() -> String {
    "unknown".into()
}

fn git(dir: &Path, args: &[&str]) -> Option<String> {
    let out = Command::new("git")
        .arg("-C")
        .arg(dir)
        .args(args)
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The commit and dirtiness of the git checkout at `dir`; "unknown" where `dir` is not in
/// one (or git is not installed).
pub fn of_checkout(dir: &Path) -> Provenance {
    let commit = git(dir, &["rev-parse", "HEAD"])
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty());
    match commit {
        Some(commit) => Provenance {
            dirty: git(dir, &["status", "--porcelain"]).map(|s| !s.trim().is_empty()),
            commit,
        },
        None => Provenance {
            commit: unknown_commit(),
            dirty: None,
        },
    }
}

/// The checkout this crate was built from.
pub fn current() -> Provenance {
    of_checkout(Path::new(env!("CARGO_MANIFEST_DIR")))
}
