//! Output files that are either complete or absent: every writer of pfclab (`--csv`,
//! `--json` files, `atlas --out`, the app's exports, Rerun `--save`) writes to a temporary
//! name in the target's folder and renames it onto the target only after everything was
//! written and synced. A failed write (disk full, folder removed) removes the temporary
//! file and reports the operation and the path.

use crate::error::{Error, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The temporary name used while `path` is written: `.NAME.tmp-PID` in the same folder,
/// so the final rename does not cross file systems.
pub(crate) fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// The error of a failed write of `what` to `path`.
pub fn write_error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::Write { what: what.to_string(), path: path.to_path_buf(), source: Arc::new(e) }
}

/// The error of a folder `path` for `what` that could not be created.
pub fn create_folder_error(what: &str, path: &Path, e: std::io::Error) -> Error {
    Error::CreateFolder { what: what.to_string(), path: path.to_path_buf(), source: Arc::new(e) }
}

/// Writes `bytes` to `path` atomically (temporary file, sync, rename); `what` names the
/// file in errors ("CSV file", "atlas file", …). On failure nothing is left at `path` that
/// was not there before, and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8], what: &str) -> Result<()> {
    let tmp = temp_path(path);
    let res = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    res.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        write_error(what, path, e)
    })
}

/// Refuses to write `what` to `path` when its folder does not exist ("the folder … does not
/// exist", then `hint` if it is not empty), before any work that would be lost at the write.
pub fn require_folder(what: &str, path: &Path, hint: &str) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if dir.is_dir() {
        return Ok(());
    }
    Err(Error::MissingFolder {
        what: what.to_string(),
        path: path.to_path_buf(),
        folder: dir.to_path_buf(),
        hint: hint.to_string(),
    })
}

/// Moves a finished temporary file onto `path`, or removes it and reports `what`.
pub fn commit(tmp: &Path, path: &Path, what: &str) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(tmp);
        write_error(what, path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_leaves_no_temp() {
        let d = std::env::temp_dir().join(format!("pfclab-fsio-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("a.csv");
        write_atomic(&p, b"x,y\n", "CSV file").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"x,y\n");
        assert!(!temp_path(&p).exists());
        // a folder that does not exist: an error naming the operation and the path
        let q = d.join("missing").join("b.csv");
        let e = write_atomic(&q, b"1", "CSV file").unwrap_err().to_string();
        assert!(e.starts_with("cannot write CSV file ") && e.contains("missing/b.csv"), "{e}");
        assert!(!q.exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
