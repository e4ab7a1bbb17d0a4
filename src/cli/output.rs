//! Output files: never overwrite without --force, and write through a temporary file
//! renamed into place, so a failure or an interrupt leaves nothing half-written.

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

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

/// [`bench::write_atomically`](crate::bench::write_atomically) that also refuses to
/// move the file into place once SIGINT/SIGTERM has arrived.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let interrupted = interrupt_flag();
    crate::bench::write_atomically(path, |temp| {
        write(temp)?;
        if interrupted.load(std::sync::atomic::Ordering::SeqCst) {
            bail!("interrupted: {} was not written", path.display());
        }
        Ok(())
    })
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
