//! Where the shipped models are: found at run time relative to the executable or through an
//! environment variable, never a source path compiled into the binary.

use anyhow::{bail, Context, Result};
use fgil_core::robot::{Profile, DEFAULT_ROBOT};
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

/// The weight file of `which` for `profile`'s arm: under `$FGIL_MODELS_DIR` when it is set;
/// otherwise under `assets/models` (a source checkout: `target/release/fgil-sim`) or
/// `share/fgil/models` (an install prefix) of the nearest directory above the executable that
/// has it. The default arm's models are at the top (`mlp/mlp.safetensors`), another arm's in
/// a folder of its name (`open_manipulator_x/mlp/mlp.safetensors`). `flag` is the command's
/// option that names a weight file instead (for the hint).
pub fn shipped_model(profile: &Profile, which: Shipped, flag: &str) -> Result<PathBuf> {
    let rel = match profile.name == DEFAULT_ROBOT {
        true => which.relative().to_string(),
        false => format!("{}/{}", profile.name, which.relative()),
    };
    let rel = rel.as_str();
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

/// Where robot profiles are looked for by name before the built-in ones.
pub const ROBOTS_DIR_ENV: &str = "FGIL_ROBOTS_DIR";

/// The robot profile `--robot` names: a folder holding a `profile.toml`; else
/// `$FGIL_ROBOTS_DIR/NAME`, or `assets/robots/NAME` (a source checkout) or
/// `share/fgil/robots/NAME` (an install prefix) of the nearest directory above the
/// executable that has it; else a built-in profile. A newcomer's arm is a folder there.
pub fn robot_profile(name_or_dir: &str) -> Result<Profile> {
    let dir = Path::new(name_or_dir);
    if dir.join("profile.toml").is_file() {
        return Ok(Profile::load(dir)?);
    }
    let named = !name_or_dir.is_empty()
        && !name_or_dir.contains(['/', '\\'])
        && !name_or_dir.starts_with('.');
    if named {
        let mut roots: Vec<PathBuf> = std::env::var_os(ROBOTS_DIR_ENV)
            .map(PathBuf::from)
            .into_iter()
            .collect();
        if let Ok(exe) = std::env::current_exe() {
            let exe = exe.canonicalize().unwrap_or(exe);
            for d in exe.ancestors().skip(1) {
                roots.push(d.join("assets/robots"));
                roots.push(d.join("share/fgil/robots"));
            }
        }
        if let Some(found) = roots
            .iter()
            .map(|r| r.join(name_or_dir))
            .find(|d| d.join("profile.toml").is_file())
        {
            return Ok(Profile::load(&found)?);
        }
    }
    Profile::builtin(name_or_dir).with_context(|| {
        format!("--robot {name_or_dir}: not a folder with a profile.toml, not under assets/robots or ${ROBOTS_DIR_ENV}")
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
        let found = shipped_model(Profile::default_ref(), Shipped::Mlp, "--mlp");
        let missing = shipped_model(Profile::default_ref(), Shipped::Lstm, "--lstm");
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
        let checkout = shipped_model(Profile::default_ref(), Shipped::Mlp, "--mlp")
            .expect("the shipped MLP of this checkout");
        assert!(
            checkout.ends_with("assets/models/mlp/mlp.safetensors"),
            "{checkout:?}"
        );
    }
}
