//! Atomic output files: everything invdyn writes for the user (`run --out` summaries,
//! tables and MCAP logs, `fit --save` models, `dynamics --output` tables) is written to
//! a temporary name in the destination's folder and renamed onto the destination only
//! once it is complete. A failure in between removes the temporary file, so a failing
//! command never leaves a partial (or a stale-looking new) file behind, and an existing
//! file at the destination is either replaced whole or left untouched.

use std::fs::File;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A file being written under a temporary name beside its destination. Dropping it
/// without [`TempFile::commit`] removes the temporary file.
#[derive(Debug)]
pub struct TempFile {
    tmp: PathBuf,
    dest: PathBuf,
    committed: bool,
}

impl TempFile {
    /// Reserves a temporary name for `dest`: `.<file name>.<pid>-<n>.tmp` in the same
    /// folder (so that the final rename does not cross file systems). Nothing is created
    /// yet; the caller creates the file at [`TempFile::path`].
    pub fn new(dest: &Path) -> Self {
        let dir = match dest.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let name = dest
            .file_name()
            .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.{}-{n}.tmp", std::process::id()));
        Self {
            tmp,
            dest: dest.to_path_buf(),
            committed: false,
        }
    }

    /// The temporary path to write to.
    pub fn path(&self) -> &Path {
        &self.tmp
    }

    /// The final destination.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Renames the temporary file onto the destination (replacing any file there).
    pub fn commit(mut self) -> io::Result<PathBuf> {
        std::fs::rename(&self.tmp, &self.dest)?;
        self.committed = true;
        Ok(self.dest.clone())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.committed {
            // Best effort: the file may never have been created.
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `dest` atomically: a temporary file in the same folder, flushed to
/// disk, then renamed onto `dest`. On any error no file is left at the temporary name and
/// `dest` is untouched.
pub fn write(dest: &Path, bytes: &[u8]) -> io::Result<()> {
    write_with(dest, |w| w.write_all(bytes))
}

/// Like [`write()`], with the content produced by `fill` into a buffered writer; an error
/// from `fill` abandons the file.
pub fn write_with(
    dest: &Path,
    fill: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let tmp = TempFile::new(dest);
    let file = File::create(tmp.path())?;
    let mut w = io::BufWriter::new(file);
    fill(&mut w)?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    drop(file);
    tmp.commit()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_renames_and_drop_removes() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.txt");
        write(&dest, b"hello").unwrap();
        assert_eq!(std::fs::read(&dest).unwrap(), b"hello");
        // A failing fill leaves the old file and no temporary file.
        let r = write_with(&dest, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read(&dest).unwrap(), b"hello");
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("a.txt")]);
        // A temporary file dropped uncommitted is removed.
        let t = TempFile::new(&dir.path().join("b.bin"));
        std::fs::write(t.path(), b"x").unwrap();
        let p = t.path().to_path_buf();
        drop(t);
        assert!(!p.exists());
        assert!(!dir.path().join("b.bin").exists());
    }
}
