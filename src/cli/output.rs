//! Output files: never overwrite without --force, and write through a temporary file
//! renamed into place, so a failure or an interrupt leaves nothing half-written.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};

/// Whether a command may overwrite existing output files.
#[derive(Clone, Copy, Debug)]
pub struct OutputPolicy {
    /// Overwrite existing outputs (--force).
    pub force: bool,
}

impl OutputPolicy {
    /// Fails before any work when an output exists and --force was not given.
    pub fn check(&self, paths: &[PathBuf]) -> Result<()> {
        if self.force {
            return Ok(());
        }
        for path in paths {
            if path.exists() {
                bail!("{} exists; pass --force to overwrite it", path.display());
            }
        }
        Ok(())
    }
}

/// Calls `write` on a temporary path beside `path`, then renames it over `path`.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .context("output path has no file name")?;
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    // Keep the extension last: the image crate picks the encoder from it.
    let temp = path.with_file_name(format!(
        ".{name}.{}.partial.{extension}",
        std::process::id()
    ));
    let interrupted = interrupt_flag();
    let result = write(&temp).and_then(|()| {
        if interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            bail!("interrupted: {} was not written", path.display());
        }
        std::fs::rename(&temp, path)
            .with_context(|| format!("moving {} into place", path.display()))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

/// A flag set by SIGINT/SIGTERM. The first call installs the handler; long commands check
/// the flag between frames, so an interrupt never leaves a half-written file.
pub fn interrupt_flag() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::{Arc, OnceLock};
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let handler_flag = flag.clone();
        if let Err(e) = ctrlc::set_handler(move || handler_flag.store(true, Ordering::SeqCst)) {
            log::warn!("cannot install the interrupt handler: {e}");
        }
        flag
    })
    .clone()
}
