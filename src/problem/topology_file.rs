//! Topology files: a one-crank mechanism as TOML (see problems/topologies/paper-second.toml).
//! Every refusal names the file, the key and the line.

use super::topology_expr::parse_expr;
use super::{ProblemError, line_of, toml_error};
use crate::linkage::{
    AssemblyMode, DimensionKind, DyadLimit, Expr, JointId, LinkAngle, ModeRef, Roles, StepSpec,
    Topology,
};
use serde::Deserialize;
use std::collections::HashMap;
use std::path::Path;
use toml::Spanned;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTopology {
    name: Spanned<String>,
    #[allow(dead_code)]
    description: Option<String>,
    dimensions: RawDimensions,
    /// A leg's human-aligned joints and modules; absent for a plain mechanism.
    roles: Option<Spanned<RawRoles>>,
    /// A plain mechanism's output point (a leg's is its ankle).
    trace: Option<Spanned<String>>,
    joint: Vec<Spanned<RawJoint>>,
    /// A design to draw the mechanism with: every dimension (angles in degrees) and mode.
    example: Option<Spanned<toml::Table>>,
    /// Link directions to plot and tabulate (`analyse`), such as the paper's phi2..phi5.
    #[serde(default)]
    angle: Vec<Spanned<RawAngle>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAngle {
    name: Spanned<String>,
    from: Spanned<String>,
    to: Spanned<String>,
    about: Option<String>,
    panel: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDimensions {
    lengths: Option<Vec<String>>,
    points: Option<Vec<String>>,
    angles_deg: Option<Vec<String>>,
    ratios: Option<Vec<String>>,
    coordinates: Option<Vec<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRoles {
    hip: Option<Spanned<String>>,
    knee: Option<Spanned<String>>,
    ankle: Option<Spanned<String>>,
    femur: Option<Spanned<String>>,
    tibia: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    name: Spanned<String>,
    fixed: Option<Spanned<toml::Value>>,
    crank: Option<Spanned<String>>,
    length: Option<Spanned<toml::Value>>,
    phase: Option<Spanned<toml::Value>>,
    dyad: Option<Spanned<Vec<String>>>,
    lengths: Option<Spanned<Vec<toml::Value>>>,
    mode: Option<Spanned<toml::Value>>,
    on: Option<Spanned<Vec<String>>>,
    distance: Option<Spanned<toml::Value>>,
    angle: Option<Spanned<toml::Value>>,
    /// A point on a link at local coordinates [x, y] (instead of distance and angle).
    at: Option<Spanned<Vec<toml::Value>>>,
    /// "transmission" (the default) or "knee-band" (see `DyadLimit`).
    limit: Option<Spanned<String>>,
}

/// The index of the mode `name`, added to `modes` if new.
fn chosen(modes: &mut Vec<String>, name: &str) -> usize {
    match modes.iter().position(|m| m == name) {
        Some(m) => m,
        None => {
            modes.push(name.to_string());
            modes.len() - 1
        }
    }
}

/// Parses and validates a topology file: every joint placed before it is used, exactly one
/// crank, mobility 1, the hip, knee and ankle joints of the mechanism, and the femur and tibia
/// modules the hip-knee and knee-ankle lengths.
///
/// ```
/// use exosynth::problem::parse_topology;
/// let text = std::fs::read_to_string("problems/topologies/paper-second.toml").unwrap();
/// let t = parse_topology("paper-second.toml", &text).unwrap();
/// assert_eq!(t.joints, ["A", "D", "E", "B", "C", "F", "G", "M"]);
/// assert_eq!(t.mobility(), Some(1));
/// let bad = text.replace("femur = \"AF\"", "femur = \"AB\"");
/// let e = parse_topology("t.toml", &bad).unwrap_err();
/// assert!(e.to_string().contains("`roles.femur`"));
/// ```
pub fn parse_topology(file: impl AsRef<Path>, text: &str) -> Result<Topology, ProblemError> {
    let file = file.as_ref();
    let raw: RawTopology = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let err = |span: std::ops::Range<usize>, key: String, reason: String| {
        ProblemError::new(file, at(span), Some(&key), reason)
    };
    // Dimensions, in value order: lengths, each point's x and y, angles, ratios, coordinates.
    let mut dimensions = Vec::new();
    for n in raw.dimensions.lengths.iter().flatten() {
        dimensions.push((n.clone(), DimensionKind::Length));
    }
    for n in raw.dimensions.points.iter().flatten() {
        dimensions.push((format!("{n}.x"), DimensionKind::PointX));
        dimensions.push((format!("{n}.y"), DimensionKind::PointY));
    }
    for n in raw.dimensions.angles_deg.iter().flatten() {
        dimensions.push((n.clone(), DimensionKind::AngleDeg));
    }
    for n in raw.dimensions.ratios.iter().flatten() {
        dimensions.push((n.clone(), DimensionKind::Ratio));
    }
    for n in raw.dimensions.coordinates.iter().flatten() {
        dimensions.push((n.clone(), DimensionKind::Coordinate));
    }
    let angles: Vec<bool> = dimensions
        .iter()
        .map(|(_, k)| *k == DimensionKind::AngleDeg)
        .collect();
    let mut dims = HashMap::new();
    for (i, (n, _)) in dimensions.iter().enumerate() {
        if dims.insert(n.clone(), i).is_some() {
            return Err(ProblemError::new(
                file,
                None,
                Some("dimensions"),
                format!("dimension `{n}` is named twice"),
            ));
        }
    }
    let number = |v: &Spanned<toml::Value>, key: String| -> Result<Expr, ProblemError> {
        match v.get_ref() {
            toml::Value::Float(x) => Ok(Expr::Num(*x)),
            toml::Value::Integer(x) => Ok(Expr::Num(*x as f64)),
            toml::Value::String(s) => {
                parse_expr(s, &dims, &angles).map_err(|r| err(v.span(), key, format!("{s:?}: {r}")))
            }
            _ => Err(err(
                v.span(),
                key,
                "give a number or an expression of the dimensions".into(),
            )),
        }
    };
    let mut joints: Vec<String> = Vec::new();
    let mut steps = Vec::new();
    let mut modes: Vec<String> = Vec::new();
    let mut limits: Vec<DyadLimit> = Vec::new();
    let mut cranks: Vec<(String, usize)> = Vec::new();
    for (i, j) in raw.joint.iter().enumerate() {
        let span = j.span();
        let j = j.get_ref();
        let key = |k: &str| format!("joint[{i}].{k}");
        let name = j.name.get_ref().clone();
        if joints.contains(&name) {
            return Err(err(
                j.name.span(),
                key("name"),
                format!("joint `{name}` is placed twice"),
            ));
        }
        let placed =
            |n: &str, k: &str, s: std::ops::Range<usize>| -> Result<JointId, ProblemError> {
                joints.iter().position(|x| x == n).ok_or_else(|| {
                    err(
                        s,
                        key(k),
                        format!("joint `{n}` is used before any step places it"),
                    )
                })
            };
        let two = |v: &Spanned<Vec<String>>, k: &str| -> Result<(JointId, JointId), ProblemError> {
            match v.get_ref().as_slice() {
                [a, b] if a != b => Ok((placed(a, k, v.span())?, placed(b, k, v.span())?)),
                _ => Err(err(v.span(), key(k), "give two different joints".into())),
            }
        };
        let need = |v: &Option<Spanned<toml::Value>>, k: &str| -> Result<Expr, ProblemError> {
            match v {
                Some(v) => number(v, key(k)),
                None => Err(err(span.clone(), key(k), "missing".into())),
            }
        };
        let kinds = [
            j.fixed.is_some(),
            j.crank.is_some(),
            j.dyad.is_some(),
            j.on.is_some(),
        ];
        if kinds.iter().filter(|k| **k).count() != 1 {
            return Err(err(
                span.clone(),
                format!("joint[{i}]"),
                format!("joint `{name}` needs exactly one of fixed, crank, dyad or on"),
            ));
        }
        if let (Some(l), None) = (&j.limit, &j.dyad) {
            return Err(err(
                l.span(),
                key("limit"),
                "only a dyad has a limit".into(),
            ));
        }
        let step = if let Some(f) = &j.fixed {
            match f.get_ref() {
                toml::Value::String(p) if dims.contains_key(&format!("{p}.x")) => StepSpec::Fixed {
                    x: Expr::Dim(dims[&format!("{p}.x")]),
                    y: Expr::Dim(dims[&format!("{p}.y")]),
                },
                toml::Value::Array(a) if a.len() == 2 => {
                    // numbers, or expressions of the dimensions (a pivot placed from another)
                    let wrap = |v: &toml::Value| Spanned::new(f.span(), v.clone());
                    StepSpec::Fixed {
                        x: number(&wrap(&a[0]), key("fixed"))?,
                        y: number(&wrap(&a[1]), key("fixed"))?,
                    }
                }
                _ => {
                    return Err(err(
                        f.span(),
                        key("fixed"),
                        "give [x, y] in mm, or the name of a point dimension".into(),
                    ));
                }
            }
        } else if let Some(c) = &j.crank {
            cranks.push((name.clone(), line_of(text, span.start)));
            StepSpec::Crank {
                pivot: placed(c.get_ref(), "crank", c.span())?,
                length: need(&j.length, "length")?,
                phase: match &j.phase {
                    Some(p) => number(p, key("phase"))?,
                    None => Expr::Num(0.0),
                },
            }
        } else if let Some(d) = &j.dyad {
            let (p, q) = two(d, "dyad")?;
            let lengths = j
                .lengths
                .as_ref()
                .ok_or_else(|| err(span.clone(), key("lengths"), "missing".into()))?;
            let [r_p, r_q] = lengths.get_ref().as_slice() else {
                return Err(err(
                    lengths.span(),
                    key("lengths"),
                    "give two lengths".into(),
                ));
            };
            let wrap = |v: &toml::Value| Spanned::new(lengths.span(), v.clone());
            // a name (the design chooses it), "-name" (the opposite of that choice) or +1/-1
            let mode = match j.mode.as_ref().map(|m| (m.get_ref(), m.span())) {
                Some((toml::Value::Integer(v), sp)) => ModeRef::Fixed(
                    AssemblyMode::from_sign(*v)
                        .ok_or_else(|| err(sp, key("mode"), "a fixed mode is +1 or -1".into()))?,
                ),
                Some((toml::Value::String(m), sp)) if m.starts_with('-') => {
                    let base = &m[1..];
                    ModeRef::Opposite(modes.iter().position(|x| x == base).ok_or_else(|| {
                        err(
                            sp,
                            key("mode"),
                            format!("`{base}` is not the mode of an earlier dyad"),
                        )
                    })?)
                }
                Some((toml::Value::String(m), _)) => ModeRef::Chosen(chosen(&mut modes, m)),
                None => ModeRef::Chosen(chosen(&mut modes, &format!("mode_{name}"))),
                Some((_, sp)) => {
                    return Err(err(
                        sp,
                        key("mode"),
                        "give a mode name, -name, +1 or -1".into(),
                    ));
                }
            };
            limits.push(
                match j.limit.as_ref().map(|l| (l.get_ref().as_str(), l.span())) {
                    None | Some(("transmission", _)) => DyadLimit::Transmission,
                    Some(("knee-band", _)) => DyadLimit::KneeBand,
                    Some((other, sp)) => {
                        return Err(err(
                            sp,
                            key("limit"),
                            format!("\"transmission\" or \"knee-band\", got {other:?}"),
                        ));
                    }
                },
            );
            StepSpec::Dyad {
                p,
                q,
                r_p: number(&wrap(r_p), key("lengths"))?,
                r_q: number(&wrap(r_q), key("lengths"))?,
                mode,
            }
        } else if let (Some(o), Some(at)) = (&j.on, &j.at) {
            let (origin, toward) = two(o, "on")?;
            if j.distance.is_some() || j.angle.is_some() {
                return Err(err(
                    at.span(),
                    key("at"),
                    "give either at = [x, y] or distance and angle, not both".into(),
                ));
            }
            let [x, y] = at.get_ref().as_slice() else {
                return Err(err(at.span(), key("at"), "give [x, y]".into()));
            };
            let wrap = |v: &toml::Value| Spanned::new(at.span(), v.clone());
            StepSpec::OnLinkAt {
                origin,
                toward,
                x: number(&wrap(x), key("at"))?,
                y: number(&wrap(y), key("at"))?,
            }
        } else if let Some(o) = &j.on {
            let (origin, toward) = two(o, "on")?;
            StepSpec::OnLink {
                origin,
                toward,
                distance: need(&j.distance, "distance")?,
                angle: match &j.angle {
                    Some(a) => number(a, key("angle"))?,
                    None => Expr::Num(0.0),
                },
            }
        } else {
            unreachable!("exactly one kind was checked above")
        };
        joints.push(name);
        steps.push(step);
    }
    // Mobility by the Grubler count over the steps' links. Each dyad and each point on a
    // link adds no freedom, so the count is 1 exactly when one crank drives the chain; it is
    // checked on the chain itself all the same, and the message says where the cranks are.
    let probe = Topology {
        name: String::new(),
        joints: joints.clone(),
        dimensions: dimensions.clone(),
        steps: steps.clone(),
        modes: modes.clone(),
        roles: None,
        limits: limits.clone(),
        trace: 0,
        example: None,
        angles: Vec::new(),
    };
    let mobility = probe.mobility();
    if mobility != Some(1) || cranks.len() != 1 {
        let where_ = match cranks.as_slice() {
            [] => "no crank drives it".to_string(),
            [(a, la)] => format!("one crank (`{a}` at line {la})"),
            [(a, la), (b, lb), ..] => format!(
                "{} cranks (`{a}` at line {la}, `{b}` at line {lb}{})",
                match cranks.len() {
                    2 => "two".to_string(),
                    n => n.to_string(),
                },
                if cranks.len() > 2 { ", ..." } else { "" }
            ),
        };
        let reason = match mobility {
            Some(m) => format!(
                "mobility is {m}, not 1 (3 n - 2 j over its links and pins): {where_}; a one-actuator leg has exactly one crank"
            ),
            None => "an `on` step names two joints that share no link".into(),
        };
        return Err(ProblemError::new(
            file,
            cranks.get(1).map(|c| c.1),
            Some("joint"),
            reason,
        ));
    }
    let roles_of = |spanned: &Spanned<RawRoles>| -> Result<Roles, ProblemError> {
        let roles_span = spanned.span();
        let r = spanned.get_ref();
        let role_joint = |v: &Option<Spanned<String>>, k: &str| -> Result<JointId, ProblemError> {
            let v = v.as_ref().ok_or_else(|| {
                err(
                    roles_span.clone(),
                    format!("roles.{k}"),
                    format!("missing: which joint is the {k}?"),
                )
            })?;
            joints.iter().position(|j| j == v.get_ref()).ok_or_else(|| {
                err(
                    v.span(),
                    format!("roles.{k}"),
                    format!("`{}` is not a joint of this topology", v.get_ref()),
                )
            })
        };
        let (hip, knee, ankle) = (
            role_joint(&r.hip, "hip")?,
            role_joint(&r.knee, "knee")?,
            role_joint(&r.ankle, "ankle")?,
        );
        if !matches!(steps[hip], StepSpec::Fixed { .. }) {
            let v = r
                .hip
                .as_ref()
                .map(|h| h.span())
                .unwrap_or(roles_span.clone());
            return Err(err(
                v,
                "roles.hip".into(),
                format!(
                    "the hip `{}` must be a fixed joint (the wearer's hip is the frame's)",
                    joints[hip]
                ),
            ));
        }
        // A module is the distance its step fixes between the two human-aligned joints.
        let module = |v: &Option<Spanned<String>>,
                      k: &str,
                      from: JointId,
                      to: JointId|
         -> Result<usize, ProblemError> {
            let v = v.as_ref().ok_or_else(|| {
                err(
                    roles_span.clone(),
                    format!("roles.{k}"),
                    "missing: which length is the module?".into(),
                )
            })?;
            let d = dims
                .get(v.get_ref())
                .copied()
                .filter(|&d| dimensions[d].1 == DimensionKind::Length);
            let fixed_by = |s: &StepSpec| match s {
                StepSpec::OnLink {
                    origin, distance, ..
                } if *origin == from => distance.as_dim(),
                StepSpec::Dyad { p, r_p, .. } if *p == from => r_p.as_dim(),
                StepSpec::Dyad { q, r_q, .. } if *q == from => r_q.as_dim(),
                StepSpec::Crank { pivot, length, .. } if *pivot == from => length.as_dim(),
                _ => None,
            };
            match d {
                Some(d) if fixed_by(&steps[to]) == Some(d) => Ok(d),
                _ => Err(err(
                    v.span(),
                    format!("roles.{k}"),
                    format!(
                        "`{}` is not the {k}: the {k} module is the length from `{}` to `{}`, which the step placing `{}` must fix",
                        v.get_ref(),
                        joints[from],
                        joints[to],
                        joints[to]
                    ),
                )),
            }
        };
        let femur = module(&r.femur, "femur", hip, knee)?;
        let tibia = module(&r.tibia, "tibia", knee, ankle)?;
        Ok(Roles {
            hip,
            knee,
            ankle,
            femur,
            tibia,
        })
    };
    let joint_named = |v: &Spanned<String>, k: &str| -> Result<JointId, ProblemError> {
        joints.iter().position(|j| j == v.get_ref()).ok_or_else(|| {
            err(
                v.span(),
                k.to_string(),
                format!("`{}` is not a joint of this topology", v.get_ref()),
            )
        })
    };
    let roles = match &raw.roles {
        None => None,
        Some(spanned) => Some(roles_of(spanned)?),
    };
    let trace = match (&roles, &raw.trace) {
        (Some(r), None) => r.ankle,
        (None, Some(t)) => joint_named(t, "trace")?,
        (Some(_), Some(t)) => {
            return Err(err(
                t.span(),
                "trace".into(),
                "a leg's traced point is its ankle (roles.ankle); remove `trace`".into(),
            ));
        }
        (None, None) => {
            return Err(ProblemError::new(
                file,
                None,
                Some("roles"),
                "missing: give [roles] (hip, knee, ankle, femur, tibia) for a leg, or `trace` (the output point) for a plain mechanism",
            ));
        }
    };
    if !limits.is_empty() && !limits.contains(&DyadLimit::Transmission) {
        return Err(ProblemError::new(
            file,
            None,
            Some("joint"),
            "every dyad is limit = \"knee-band\": at least one must count its transmission angle",
        ));
    }
    let example = match &raw.example {
        None => None,
        Some(e) => Some(
            example_of(e, &dimensions, &modes)
                .map_err(|(k, r)| err(e.span(), format!("example.{k}"), r))?,
        ),
    };
    let mut angles: Vec<LinkAngle> = Vec::new();
    for a in &raw.angle {
        let r = a.get_ref();
        let name = r.name.get_ref();
        if name.is_empty()
            || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            || angles.iter().any(|x| &x.name == name)
        {
            return Err(err(
                r.name.span(),
                "angle.name".into(),
                format!("{name:?}: a new name of letters, digits and '_'"),
            ));
        }
        let (from, to) = (
            joint_named(&r.from, "angle.from")?,
            joint_named(&r.to, "angle.to")?,
        );
        if from == to {
            return Err(err(
                r.to.span(),
                "angle.to".into(),
                "a link direction runs between two joints".into(),
            ));
        }
        angles.push(LinkAngle {
            name: name.clone(),
            from,
            to,
            about: r.about.clone().unwrap_or_default(),
            panel: r.panel.clone().unwrap_or_default(),
        });
    }
    let topology = Topology {
        name: raw.name.get_ref().clone(),
        joints,
        dimensions,
        steps,
        modes,
        roles,
        limits,
        trace,
        example,
        angles,
    };
    Ok(topology)
}

/// The `[example]` design: a value for every dimension (angles in degrees, kept so) and +1
/// or -1 for every mode. Errors give the key and the reason.
fn example_of(
    table: &Spanned<toml::Table>,
    dimensions: &[(String, DimensionKind)],
    modes: &[String],
) -> Result<crate::linkage::Example, (String, String)> {
    let t = table.get_ref();
    let number = |k: &str| -> Result<f64, (String, String)> {
        match t.get(k) {
            Some(toml::Value::Float(x)) if x.is_finite() => Ok(*x),
            Some(toml::Value::Integer(x)) => Ok(*x as f64),
            Some(_) => Err((k.into(), "give a number".into())),
            None => Err((
                k.into(),
                "missing: the example gives every dimension".into(),
            )),
        }
    };
    let mut values = Vec::with_capacity(dimensions.len());
    for (name, _) in dimensions {
        values.push(number(name)?);
    }
    let mut chosen = Vec::with_capacity(modes.len());
    for m in modes {
        let mode = match t.get(m) {
            Some(toml::Value::Integer(v)) => AssemblyMode::from_sign(*v),
            _ => None,
        }
        .ok_or_else(|| (m.clone(), "give +1 or -1".to_string()))?;
        chosen.push(mode);
    }
    for k in t.keys() {
        if !dimensions.iter().any(|(n, _)| n == k) && !modes.contains(k) {
            return Err((
                k.clone(),
                "is not a dimension or mode of this topology".into(),
            ));
        }
    }
    Ok(crate::linkage::Example {
        values,
        modes: chosen,
    })
}
