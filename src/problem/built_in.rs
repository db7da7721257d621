//! The topologies built into the binary, the paper's leg among them, and how a file names a
//! topology: a built-in name or a `.toml` file beside it.

use super::ProblemError;
use super::topology_file::parse_topology;
use crate::linkage::Topology;
use std::path::{Path, PathBuf};

/// The topologies built into the binary (copies of problems/topologies/), by name: a problem,
/// design or family file may name one instead of giving a file, and a file that names none is
/// the paper's leg, `paper-second`.
///
/// ```
/// let names: Vec<&str> = exosynth::problem::BUILT_IN_TOPOLOGIES.iter().map(|(n, _)| *n).collect();
/// assert_eq!(names[0], "paper-second");
/// assert!(names.contains(&"stephenson-leg"));
/// ```
pub const BUILT_IN_TOPOLOGIES: [(&str, &str); 5] = [
    (
        "paper-second",
        include_str!("../../problems/topologies/paper-second.toml"),
    ),
    (
        "paper-first",
        include_str!("../../problems/topologies/paper-first.toml"),
    ),
    (
        "four-bar-leg",
        include_str!("../../problems/topologies/four-bar-leg.toml"),
    ),
    (
        "stephenson-leg",
        include_str!("../../problems/topologies/stephenson-leg.toml"),
    ),
    (
        "four-bar",
        include_str!("../../problems/topologies/four-bar.toml"),
    ),
];

/// The paper's leg, parsed once from its built-in topology (`paper-second`): what a file
/// means that names no topology.
///
/// ```
/// let t = exosynth::problem::built_in_leg();
/// assert_eq!((t.name.as_str(), t.dimensions.len(), t.modes.len()), ("paper-second", 13, 2));
/// ```
pub fn built_in_leg() -> std::sync::Arc<Topology> {
    static LEG: std::sync::OnceLock<std::sync::Arc<Topology>> = std::sync::OnceLock::new();
    LEG.get_or_init(|| {
        let text = BUILT_IN_TOPOLOGIES[0].1;
        // the binary's own text, parsed by a test of every built-in topology
        std::sync::Arc::new(
            parse_topology("built-in topology paper-second", text)
                .expect("the built-in paper-second topology parses"),
        )
    })
    .clone()
}

/// The paper's own design, as it publishes it (problems/paper-leg.toml): the built-in leg's
/// `[example]` in the wearable modes, in the paper's frame (forward is -x), at 3 rad/s.
///
/// ```
/// let m = exosynth::problem::paper_leg();
/// assert_eq!(m.named_values()[0], ("DE".to_string(), 12.5));
/// assert_eq!(m.forward, exosynth::linkage::human::Forward::MinusX);
/// ```
pub fn paper_leg() -> crate::linkage::Mechanism {
    let topology = built_in_leg();
    let example = topology.example.clone();
    let (values, modes) = example.map_or((Vec::new(), Vec::new()), |e| (e.values, e.modes));
    crate::linkage::Mechanism {
        topology,
        values,
        modes,
        forward: crate::linkage::human::Forward::MinusX,
        omega_rad_s: 3.0,
        schedule: Default::default(),
    }
}

/// The text of a built-in topology.
///
/// ```
/// assert!(exosynth::problem::built_in_topology("paper-second").unwrap().contains("[roles]"));
/// assert!(exosynth::problem::built_in_topology("paper-third").is_none());
/// ```
pub fn built_in_topology(name: &str) -> Option<&'static str> {
    BUILT_IN_TOPOLOGIES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
}

/// A topology as a file names it: the name of a built-in one, or a `.toml` file found from the
/// file's folder; `None` (no `topology` key) is the paper's leg. Returns the topology, its
/// text (which result folders copy) and where it came from.
pub(crate) fn named_topology(
    cx: &super::sections::Ctx,
    value: Option<&toml::Spanned<String>>,
) -> Result<(Topology, String, PathBuf), ProblemError> {
    let name = value.map_or(super::BUILT_IN_LEG, |v| v.get_ref().as_str());
    if let Some(text) = built_in_topology(name) {
        let source = PathBuf::from(format!("built-in topology {name}"));
        let t = parse_topology(&source, text)?;
        return Ok((t, text.to_string(), source));
    }
    let span = value.map_or(0..0, |v| v.span());
    if !name.ends_with(".toml") {
        let known: Vec<&str> = BUILT_IN_TOPOLOGIES.iter().map(|(n, _)| *n).collect();
        return Err(cx.err(
            span,
            "topology",
            format!(
                "{name:?} is neither a built-in topology ({}) nor a .toml file",
                known.join(", ")
            ),
        ));
    }
    let path = cx.file.parent().unwrap_or(Path::new("")).join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        cx.err(
            span,
            "topology",
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    Ok((parse_topology(&path, &text)?, text, path))
}
