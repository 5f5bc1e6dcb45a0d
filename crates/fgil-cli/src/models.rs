//! Where the shipped models are: found at run time relative to the executable or through an
//! environment variable, never a source path compiled into the binary.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Overrides where the shipped models are: a directory holding `mlp/mlp.safetensors` and
/// `lstm/lstm.safetensors` (the layout of `assets/models`).
pub const MODELS_DIR_ENV: &str = "FGIL_MODELS_DIR";

/// A model shipped with FGIL.
#[derive(Debug, Clone, Copy)]
pub enum Shipped {
    /// The paper's MLP (`assets/models/mlp`).
    Mlp,
    /// The LSTM baseline (`assets/models/lstm`).
    Lstm,
}

impl Shipped {
    fn relative(self) -> &'static str {
        match self {
            Shipped::Mlp => "mlp/mlp.safetensors",
            Shipped::Lstm => "lstm/lstm.safetensors",
        }
    }
}

/// The weight file of `which`: under `$FGIL_MODELS_DIR` when it is set; otherwise under
/// `assets/models` (a source checkout: `target/release/fgil-sim`) or `share/fgil/models` (an
/// install prefix) of the nearest directory above the executable that has it.
/// `flag` is the command's option that names a weight file instead (for the hint).
pub fn shipped_model(which: Shipped, flag: &str) -> Result<PathBuf> {
    let rel = which.relative();
    if let Some(dir) = std::env::var_os(MODELS_DIR_ENV) {
        let path = Path::new(&dir).join(rel);
        if !path.is_file() {
            bail!(
                "{MODELS_DIR_ENV}={}: no {rel} there",
                Path::new(&dir).display()
            );
        }
        return Ok(path);
    }
    let exe = std::env::current_exe().context("locating the executable")?;
    let exe = exe.canonicalize().unwrap_or(exe); // through a symlink to the real install
    let found = exe.ancestors().skip(1).find_map(|dir| {
        [dir.join("assets/models"), dir.join("share/fgil/models")]
            .into_iter()
            .map(|models| models.join(rel))
            .find(|p| p.is_file())
    });
    found.with_context(|| {
        format!(
            "no shipped {rel} above {} (in assets/models or share/fgil/models); \
             pass the weight file ({flag} FILE) or set {MODELS_DIR_ENV}",
            exe.display()
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One test, so that no other test of this crate sees the variable set (tests run on
    /// threads of one process).
    #[test]
    fn the_variable_names_a_models_directory_and_a_wrong_one_is_named() {
        let dir = tempfile::tempdir().expect("a temporary directory");
        std::fs::create_dir_all(dir.path().join("mlp")).expect("a models directory");
        std::fs::write(dir.path().join("mlp/mlp.safetensors"), b"weights").expect("a file");
        std::env::set_var(MODELS_DIR_ENV, dir.path());
        let found = shipped_model(Shipped::Mlp, "--mlp");
        let missing = shipped_model(Shipped::Lstm, "--lstm");
        std::env::remove_var(MODELS_DIR_ENV);
        assert_eq!(
            found.expect("the MLP under the variable"),
            dir.path().join("mlp/mlp.safetensors")
        );
        let e = format!("{:#}", missing.expect_err("no LSTM there"));
        assert!(
            e.contains(MODELS_DIR_ENV) && e.contains("lstm/lstm.safetensors"),
            "{e}"
        );
        // Unset, the checkout's assets are found above target/…/deps/ (where the test runs).
        let checkout =
            shipped_model(Shipped::Mlp, "--mlp").expect("the shipped MLP of this checkout");
        assert!(
            checkout.ends_with("assets/models/mlp/mlp.safetensors"),
            "{checkout:?}"
        );
    }
}
