//! Outputs written under a temporary name beside their destination and renamed into place
//! when complete.
//!
//! A command that fails, is interrupted before it finishes a file, or is killed never leaves a
//! half-written file under the final name and never destroys the previous output of the same
//! name: the rename is atomic on one file system. The temporary name keeps the extension
//! (`run.mcap` → `run.partial-<pid>-<n>.mcap`) so that a killed run's log can still be opened,
//! e.g. by `render --allow-truncated`; the process id and a per-process number make it unique,
//! so two writers of the same destination (two processes teaching to one path) never write
//! into one file: each completes its own and the last rename wins.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Numbers the staged files of this process.
static NEXT: AtomicU64 = AtomicU64::new(0);

use crate::{LogError, LogResult};

/// A destination path and the temporary path its content is written to first.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Staged {
    dest: PathBuf,
    partial: PathBuf,
}

impl Staged {
    /// Stages `dest`: the content goes to `<stem>.partial-<pid>-<n>.<ext>` in the same directory.
    pub fn new(dest: &Path) -> Self {
        let tag = format!(
            "partial-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        );
        let stem = dest.file_stem().map(|s| s.to_string_lossy().into_owned());
        let name = match (stem, dest.extension()) {
            (Some(s), Some(e)) => format!("{s}.{tag}.{}", e.to_string_lossy()),
            (Some(s), None) => format!("{s}.{tag}"),
            _ => format!(".{tag}"),
        };
        Self {
            dest: dest.to_path_buf(),
            partial: dest.with_file_name(name),
        }
    }

    /// Where the content is written until [`Staged::commit`].
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// The final path.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    /// Removes the temporary file (an output with nothing in it: a run interrupted before
    /// its first tick), leaving any previous file of the destination as it was.
    pub fn discard(self) {
        let _ = std::fs::remove_file(&self.partial);
    }

    /// Renames the complete file into place, replacing a previous one, and returns its path.
    pub fn commit(self) -> LogResult<PathBuf> {
        std::fs::rename(&self.partial, &self.dest).map_err(|e| LogError::File {
            path: self.dest.display().to_string(),
            message: format!("cannot move {} into place: {e}", self.partial.display()),
        })?;
        Ok(self.dest)
    }
}

/// Writes `bytes` to `dest` through a staged temporary file.
pub fn write_file(dest: &Path, bytes: &[u8]) -> LogResult<()> {
    let staged = Staged::new(dest);
    std::fs::write(staged.path(), bytes).map_err(|e| LogError::File {
        path: dest.display().to_string(),
        message: format!("cannot write: {}", crate::write::with_causes(&e)),
    })?;
    staged.commit().map(|_| ())
}

/// Refuses an output that cannot be written or would destroy an input, before any work: `out`
/// must end in `.ext`, must not be an existing directory, and must be none of `inputs` (the
/// same file by any path, symlinks included).
pub fn check_destination(out: &Path, ext: &str, inputs: &[&Path]) -> LogResult<()> {
    let has_ext = out
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext));
    let stem_ok = out.file_stem().is_some_and(|s| !s.is_empty() && s != ".");
    if !has_ext || !stem_ok {
        return Err(LogError::Content(format!(
            "output {}: must end in .{ext} (a file name)",
            out.display()
        )));
    }
    if out.is_dir() {
        return Err(LogError::Content(format!(
            "output {} is an existing directory",
            out.display()
        )));
    }
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    };
    if let Some(i) = inputs.iter().find(|i| same(out, i)) {
        return Err(LogError::Content(format!(
            "output {} is the input {}: refusing to overwrite an input",
            out.display(),
            i.display()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_name_keeps_the_extension() {
        let pid = std::process::id();
        let s = Staged::new(Path::new("out/run.mcap"));
        let name = s.path().file_name().unwrap().to_str().unwrap().to_string();
        assert!(
            name.starts_with(&format!("run.partial-{pid}-")) && name.ends_with(".mcap"),
            "{name}"
        );
        assert_eq!(s.path().parent(), Some(Path::new("out")));
        assert_eq!(s.dest(), Path::new("out/run.mcap"));
        assert_ne!(Staged::new(Path::new("out/run.mcap")).path(), s.path());
        let s = Staged::new(Path::new("README"));
        assert!(s
            .path()
            .to_str()
            .unwrap()
            .starts_with(&format!("README.partial-{pid}-")));
    }

    #[test]
    fn commit_replaces_the_previous_file_only_when_complete() {
        let dir = std::env::temp_dir().join(format!("fgil-staged-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let dest = dir.join("summary.json");
        std::fs::write(&dest, "old").unwrap();
        let s = Staged::new(&dest);
        std::fs::write(s.path(), "new").unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "old");
        let partial = s.path().to_path_buf();
        s.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "new");
        assert!(!partial.exists());
        write_file(&dest, b"newer").unwrap();
        assert_eq!(std::fs::read_to_string(&dest).unwrap(), "newer");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
