//! The robot as data: a profile file beside the URDF (`assets/robots/<name>/profile.toml`)
//! holds every number of an arm and of the writing set-up on it — axes and their roles, gains,
//! observer cutoffs, friction, limits, the servo map, the safety thresholds, the board's
//! placement. It is read and validated at run time; a bad file is refused with the key named.
//!
//! The profiles shipped in `assets/robots/` are built in ([`Profile::builtin`]); any other
//! folder with a `profile.toml` and its URDF loads with [`Profile::load`]. The control rates
//! and the PID around the network are the method's, not an arm's (`fgil_core::schedule`,
//! `fgil_core::blocks::pid`), so a profile does not hold them.

mod axis;
mod check;
mod derived;
mod sections;

pub use axis::{AxisProfile, AxisRole, ExcitationSpec, ServoSpec};
pub use check::MAX_AXES;
pub use sections::{BoardPlacement, PenHold, SafetyProfile};

use crate::error::{CoreError, Result};
use serde::Deserialize;
use std::path::Path;

/// The profile the runtime uses when none is named.
pub const DEFAULT_ROBOT: &str = "crane_x7";

/// The profiles built into the binaries: (name, profile.toml, URDF).
const BUILTIN: [(&str, &str, &str); 2] = [
    (
        "crane_x7",
        include_str!("../../../../assets/robots/crane_x7/profile.toml"),
        include_str!("../../../../assets/robots/crane_x7/crane_x7_pen.urdf"),
    ),
    (
        "open_manipulator_x",
        include_str!("../../../../assets/robots/open_manipulator_x/profile.toml"),
        include_str!("../../../../assets/robots/open_manipulator_x/open_manipulator_x_pen.urdf"),
    ),
];

/// An arm and its writing set-up, validated.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Profile {
    /// Short name (the folder's), recorded in weight files and datasets.
    pub name: String,
    /// One line for people.
    pub description: String,
    /// The URDF's file name, beside the profile.
    pub urdf: String,
    /// The URDF's text (read from [`Profile::urdf`]).
    #[serde(skip)]
    pub urdf_text: String,
    /// The tool link: the pen's nib.
    pub tool_link: String,
    /// The pen's mass in the URDF [kg] (checked against the file).
    pub pen_mass_kg: f64,
    /// Network commands stay this far inside the URDF's joint limits [rad of the servo; a
    /// linkage's axis converts it, [`Profile::command_limit_margins`]].
    pub command_limit_margin_rad: f64,
    /// The factor the controller applies to the datasheet torque constant [–].
    pub torque_constant_scale: f64,
    /// What of the pen-down orientation the arm holds.
    pub pen_hold: PenHold,
    /// The safety supervisor's thresholds.
    pub safety: SafetyProfile,
    /// The board's placement.
    pub board: BoardPlacement,
    /// The controlled axes, in order.
    pub axes: Vec<AxisProfile>,
}

impl Profile {
    /// A built-in profile by name (parsed once per process, then cloned).
    pub fn builtin(name: &str) -> Result<Self> {
        static PARSED: std::sync::OnceLock<Vec<Profile>> = std::sync::OnceLock::new();
        if PARSED.get().is_none() {
            let all = BUILTIN
                .iter()
                .map(|(n, toml, urdf)| Self::parse(&format!("<built-in {n}>"), toml, urdf))
                .collect::<Result<Vec<_>>>()?;
            let _ = PARSED.set(all);
        }
        let all = PARSED.get().map(Vec::as_slice).unwrap_or_default();
        all.iter().find(|p| p.name == name).cloned().ok_or_else(|| {
            let names: Vec<&str> = BUILTIN.iter().map(|b| b.0).collect();
            Self::error(
                name,
                "name",
                format!("no built-in robot profile (built in: {})", names.join(", ")),
            )
        })
    }

    /// The default arm's profile ([`DEFAULT_ROBOT`]).
    pub fn default_robot() -> Self {
        #[allow(clippy::expect_used)] // the built-in file is checked by the crate's tests
        Self::builtin(DEFAULT_ROBOT).expect("the built-in default profile is valid")
    }

    /// The default arm's profile, parsed once per process: for tests, examples and the
    /// defaults of entry points that take `--robot`.
    pub fn default_ref() -> &'static Self {
        static DEFAULT: std::sync::OnceLock<Profile> = std::sync::OnceLock::new();
        DEFAULT.get_or_init(Self::default_robot)
    }

    /// A profile folder: its `profile.toml` and the URDF it names.
    pub fn load(dir: &Path) -> Result<Self> {
        let file = dir.join("profile.toml");
        let source = file.display().to_string();
        let read = |p: &Path| {
            std::fs::read_to_string(p)
                .map_err(|e| Self::error(&source, "file", format!("{}: {e}", p.display())))
        };
        let mut p = Self::deserialize(&source, &read(&file)?)?;
        let name = &p.urdf;
        if name.contains('/') || name.contains('\\') || name.starts_with('.') {
            return Err(Self::error(
                &source,
                "urdf",
                "must be a file name beside the profile".into(),
            ));
        }
        p.urdf_text = read(&dir.join(name))?;
        p.checked(&source)
    }

    /// A built-in name, or a folder holding a `profile.toml`.
    pub fn resolve(name_or_dir: &str) -> Result<Self> {
        let dir = Path::new(name_or_dir);
        match dir.join("profile.toml").is_file() {
            true => Self::load(dir),
            false => Self::builtin(name_or_dir),
        }
    }

    /// Parses and validates profile text with its URDF text; `source` names it in errors.
    pub fn parse(source: &str, toml_text: &str, urdf_text: &str) -> Result<Self> {
        let mut p = Self::deserialize(source, toml_text)?;
        p.urdf_text = urdf_text.to_string();
        p.checked(source)
    }

    /// The profile text's keys, not yet validated (no URDF text).
    fn deserialize(source: &str, toml_text: &str) -> Result<Self> {
        toml::from_str(toml_text).map_err(|e| Self::toml_error(source, toml_text, &e))
    }

    /// `self`, once every check passes.
    fn checked(self, source: &str) -> Result<Self> {
        check::validate(&self).map_err(|(key, why)| Self::error(source, &key, why))?;
        Ok(self)
    }

    /// A TOML error as a refusal naming its key and line: the field an unknown or missing
    /// field names, else the key of the line the error is on.
    fn toml_error(source: &str, toml_text: &str, e: &toml::de::Error) -> CoreError {
        let start = e.span().map(|r| r.start.min(toml_text.len()));
        let line_no = start.map(|s| toml_text[..s].matches('\n').count() + 1);
        let line = start.map(|s| {
            let from = toml_text[..s].rfind('\n').map_or(0, |i| i + 1);
            toml_text[from..].lines().next().unwrap_or_default()
        });
        let message = e.message().trim();
        let named = message.starts_with("unknown field") || message.starts_with("missing field");
        let key = match (named, line) {
            (true, _) => message.split('`').nth(1).unwrap_or("syntax").to_string(),
            (false, Some(l)) if l.contains('=') => {
                l.split('=').next().unwrap_or_default().trim().to_string()
            }
            _ => "syntax".to_string(),
        };
        let at = line_no.map_or(String::new(), |l| format!("line {l}: "));
        Self::error(source, &key, format!("{at}{message}"))
    }

    pub(crate) fn error(source: &str, key: &str, message: String) -> CoreError {
        CoreError::Profile {
            source_name: source.to_string(),
            key: key.to_string(),
            message,
        }
    }
}

#[cfg(test)]
mod tests;
