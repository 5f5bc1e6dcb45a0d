//! The output directory of an analysis, replaced whole: the analysis writes into a sibling
//! `.NAME.partial-PID` and only a complete one is renamed into place (a previous analysis
//! there is moved aside first, then removed), so a failed or interrupted analysis leaves the
//! previous one intact and never a mix of two.

use crate::error::{StabilityError, StabilityResult};
use std::path::{Path, PathBuf};

/// The file that marks a directory as an analysis (which a new one may replace).
pub const MARKER: &str = "stability.json";

/// A directory being written, to become `out` on [`WorkDir::commit`].
#[derive(Debug)]
pub struct WorkDir {
    out: PathBuf,
    work: PathBuf,
    committed: bool,
}

fn sibling(out: &Path, tag: &str) -> StabilityResult<PathBuf> {
    let name = out.file_name().ok_or_else(|| {
        StabilityError::Config(format!("--out {}: not a directory name", out.display()))
    })?;
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    Ok(parent.join(format!(
        ".{}.{tag}-{}",
        name.to_string_lossy(),
        std::process::id()
    )))
}

fn io<'a>(path: &'a Path, what: &str) -> impl Fn(std::io::Error) -> StabilityError + 'a {
    let what = what.to_string();
    move |e| StabilityError::File {
        path: path.display().to_string(),
        message: format!("{what}: {e}"),
    }
}

/// Refuses `out` before any work: a file, a directory holding something other than an
/// analysis, or a directory that holds one of `inputs` (it would be replaced with it).
pub fn check(out: &Path, inputs: &[&Path]) -> StabilityResult<()> {
    let bad = |why: &str| {
        Err(StabilityError::Config(format!(
            "--out {}: {why}",
            out.display()
        )))
    };
    if out.exists() && !out.is_dir() {
        return bad("is a file, not a directory");
    }
    if out.is_dir() {
        let empty = std::fs::read_dir(out)
            .map_err(io(out, "cannot list"))?
            .next()
            .is_none();
        if !empty && !out.join(MARKER).is_file() {
            return bad(
                "exists and holds something other than an analysis; give a new or empty directory",
            );
        }
        let root = out.canonicalize().map_err(io(out, "cannot resolve"))?;
        for input in inputs {
            if input.canonicalize().is_ok_and(|p| p.starts_with(&root)) {
                return bad(&format!(
                    "holds {}, an input; the analysis replaces the whole directory",
                    input.display()
                ));
            }
        }
    }
    sibling(out, "partial").map(|_| ())
}

impl WorkDir {
    /// A fresh working directory beside `out`.
    pub fn create(out: &Path) -> StabilityResult<Self> {
        let work = sibling(out, "partial")?;
        if work.exists() {
            std::fs::remove_dir_all(&work).map_err(io(&work, "cannot clear"))?;
        }
        std::fs::create_dir_all(&work).map_err(io(&work, "cannot create"))?;
        Ok(Self {
            out: out.to_path_buf(),
            work,
            committed: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.work
    }

    /// Puts the complete analysis in place of `out`.
    pub fn commit(mut self) -> StabilityResult<()> {
        let old = sibling(&self.out, "old")?;
        let had = self.out.exists();
        if had {
            std::fs::rename(&self.out, &old)
                .map_err(io(&self.out, "cannot move the previous analysis aside"))?;
        }
        std::fs::rename(&self.work, &self.out)
            .map_err(io(&self.out, "cannot put the analysis in place"))?;
        self.committed = true;
        if had {
            std::fs::remove_dir_all(&old)
                .map_err(io(&old, "cannot remove the previous analysis"))?;
        }
        Ok(())
    }
}

impl Drop for WorkDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.work); // a failed analysis leaves nothing
        }
    }
}
