//! Running the `isocast` binary from the tests that need it (features `cli`), and the
//! check that bad input fails cleanly: exit status 1, no panic, the expected words.
#![allow(dead_code)] // each test binary uses a different subset

use std::ops::RangeInclusive;
use std::process::Command;

pub struct Outcome {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `isocast` with `args`, validation off (the tests check messages, not layers).
pub fn isocast(args: &[&str]) -> Outcome {
    let out = Command::new(env!("CARGO_BIN_EXE_isocast"))
        .args(args)
        .env_remove("ISOCAST_VALIDATION")
        .output()
        .expect("running isocast");
    Outcome {
        code: out.status.code(),
        stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// `isocast args` exits 1 without a panic, its stderr holds every `expected` text and has
/// a number of lines in `lines`.
pub fn assert_error(args: &[&str], expected: &[&str], lines: RangeInclusive<usize>) {
    let o = isocast(args);
    assert!(
        !o.stderr.contains("panicked"),
        "{args:?} panicked: {}",
        o.stderr
    );
    assert_eq!(
        o.code,
        Some(1),
        "{args:?}: exit {:?}, stderr: {}",
        o.code,
        o.stderr
    );
    for e in expected {
        assert!(
            o.stderr.contains(e),
            "{args:?}: expected '{e}' in: {}",
            o.stderr
        );
    }
    let count = o.stderr.trim().lines().count();
    assert!(
        lines.contains(&count),
        "{args:?}: {count} lines of error, expected {lines:?}: {}",
        o.stderr
    );
}
