//! The files of `exosynth topology`: the mechanism drawn at its example design with its joint
//! names, and its dimensions in one table.

use super::{Provenance, ResultFile, plots};
use crate::Error;
use crate::linkage::{CrankGrid, DimensionKind, Example, Linkage, Topology};
use std::fmt::Write as _;

/// dimensions.csv (every dimension of the example, angles in degrees) and mechanism.svg (the
/// linkage at 8 crank angles over the ankle's path, joints named), for `linkage`, the
/// topology's example built.
///
/// ```
/// # let text = std::fs::read_to_string("problems/topologies/four-bar-leg.toml").unwrap();
/// let t = exosynth::problem::parse_topology("four-bar-leg.toml", &text).unwrap();
/// let ex = t.example.as_ref().unwrap();
/// let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
/// let l = exosynth::linkage::Linkage::from_steps(&names, &t.steps(&ex.values, &ex.modes)).unwrap();
/// let files = exosynth::report::topology_files(&t, ex, &l, &exosynth::report::Provenance::new("cmd", b"")).unwrap();
/// assert_eq!(files[0].name, "dimensions.csv");
/// assert!(String::from_utf8_lossy(&files[0].bytes).contains("\nDE,length,"));
/// ```
pub fn topology_files(
    t: &Topology,
    example: &Example,
    linkage: &Linkage,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut csv = String::new();
    let _ = writeln!(csv, "# {}", provenance.line());
    let _ = writeln!(csv, "name,kind,value");
    for ((name, kind), v) in t.dimensions.iter().zip(&example.values) {
        let (kind, v) = match kind {
            DimensionKind::Length => ("length", *v),
            DimensionKind::PointX | DimensionKind::PointY => ("point", *v),
            DimensionKind::AngleDeg => ("angle_deg", *v),
            DimensionKind::Ratio => ("ratio", *v),
            DimensionKind::Coordinate => ("coordinate", *v),
        };
        let _ = writeln!(csv, "{name},{kind},{v}");
    }
    for (m, mode) in t.modes.iter().zip(&example.modes) {
        let _ = writeln!(csv, "{m},mode,{}", mode.as_int());
    }
    let caption = format!(
        "{}: the example design at 8 crank angles, ankle {} traced",
        t.name, t.joints[t.trace]
    );
    let svg = mechanism_svg(&caption, linkage, t, "mechanism.svg", provenance)?;
    Ok(vec![
        ResultFile::new("dimensions.csv", csv),
        ResultFile::new("mechanism.svg", svg),
    ])
}

/// A linkage of a topology drawn at 8 crank angles, its joints named, over the path of its
/// traced point: the one mechanism figure (`name` is the file it goes to, for errors).
pub(crate) fn mechanism_svg(
    caption: &str,
    linkage: &Linkage,
    t: &Topology,
    name: &str,
    provenance: &Provenance,
) -> Result<String, Error> {
    let cycle = linkage.simulate(&CrankGrid::uniform(360));
    let links: Vec<&[usize]> = linkage.links().iter().map(Vec::as_slice).collect();
    let names: Vec<&str> = t.joints.iter().map(String::as_str).collect();
    plots::linkage_poses(caption, &cycle, &links, &names, t.trace, 8, provenance).map_err(
        |reason| Error::Plot {
            name: name.into(),
            reason,
        },
    )
}
