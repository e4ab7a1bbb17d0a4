//! Result files written whole: each through a temporary file beside it, renamed into
//! place, so a failure or an interrupt leaves the previous file (or none), never half of one.
//! Whether a file may be overwritten at all is the caller's decision.

use std::path::Path;

use crate::error::Error;

/// Calls `write` on a temporary path beside `path`, then renames it over `path`; on any
/// failure the temporary file is removed. The temporary name keeps `path`'s extension
/// last, as the image and plot encoders pick the format from it.
pub fn write_atomically<E: From<Error>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let name = path
        .file_name()
        .and_then(|n| n.to_str())
        .ok_or_else(|| Error::Io {
            context: format!("writing {}", path.display()),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "output path has no file name",
            ),
        })?;
    let extension = path.extension().and_then(|e| e.to_str()).unwrap_or("tmp");
    let temp = path.with_file_name(format!(
        ".{name}.{}.partial.{extension}",
        std::process::id()
    ));
    let result = write(&temp).and_then(|()| {
        std::fs::rename(&temp, path).map_err(|source| {
            E::from(Error::Io {
                context: format!("moving {} into place", path.display()),
                source,
            })
        })
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let dir = std::env::temp_dir().join(format!("isocast-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.txt");
        std::fs::write(&path, "old").unwrap();
        let failed = write_atomically(&path, |p| {
            std::fs::write(p, "half").unwrap();
            Err(crate::error::invalid("test", "fails"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        write_atomically::<Error>(&path, |p| {
            std::fs::write(p, "new").unwrap();
            Ok(())
        })
        .unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
        std::fs::remove_dir_all(&dir).ok();
    }
}
