//! The `[ground]` table: the contact law, the feet, the masses and the time of a walk on the
//! ground (`exosynth simulate --ground FILE`), every key optional with the paper's value or a
//! stated assumption as its default.

use super::{ProblemError, toml_error};
use crate::dynamics::ground::GroundSpec;
use std::path::Path;

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGround {
    #[allow(dead_code)]
    description: Option<String>,
    ground: Option<GroundSpec>,
}

/// Parses a file holding a `[ground]` table; a bad value is refused naming its key.
///
/// ```
/// use exosynth::problem::parse_ground;
/// let g = parse_ground("g.toml", "[ground]\nfriction = 0.6\n").unwrap();
/// assert_eq!((g.friction, g.stiffness_n_per_mm), (0.6, 1200.0));
/// let e = parse_ground("g.toml", "[ground]\nstiffness_n_per_mm = 0\n").unwrap_err();
/// assert!(e.to_string().contains("g.toml:2: `ground.stiffness_n_per_mm`"), "{e}");
/// let e = parse_ground("g.toml", "[ground]\nstifness_n_per_mm = 10\n").unwrap_err();
/// assert!(e.to_string().contains("stifness_n_per_mm"), "{e}");
/// ```
pub fn parse_ground(file: impl AsRef<Path>, text: &str) -> Result<GroundSpec, ProblemError> {
    let file = file.as_ref();
    let raw: RawGround = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let spec = raw.ground.unwrap_or_default();
    check_ground(file, text, &spec)?;
    Ok(spec)
}

/// [`GroundSpec::check`] as a refusal of `file`, at the line that sets the key where one does.
pub fn check_ground(file: &Path, text: &str, spec: &GroundSpec) -> Result<(), ProblemError> {
    spec.check().map_err(|(key, reason)| {
        let line = text
            .lines()
            .position(|l| {
                l.trim_start()
                    .strip_prefix(key)
                    .is_some_and(|r| r.trim_start().starts_with('='))
            })
            .map(|i| i + 1);
        ProblemError::new(file, line, Some(&format!("ground.{key}")), reason)
    })
}
