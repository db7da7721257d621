//! A mechanism problem's `[target]` of points: the CSV of points (and, for a prescribed timing,
//! each point's crank angle), the timing, and the constraints the literature uses, checked
//! before any search runs (see [`super::synthesis`] for the rest of a problem file).

use super::ProblemError;
use super::sections::Ctx;
use super::synthesis::{Goal, Timing};
use crate::linkage::{DimensionKind, Topology};
use nalgebra::Point2;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// `[target]` as a problem file gives it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTarget {
    points: Spanned<String>,
    timing: Spanned<String>,
    step_deg: Option<Spanned<f64>>,
    grashof: Option<Spanned<Vec<String>>>,
    closes: Option<Spanned<bool>>,
    crank_rotates: Option<bool>,
}

/// A point goal: its CSV (x, y and, for prescribed timing, crank_deg), its timing and its
/// constraints.
pub(super) fn points_goal(
    cx: Ctx,
    t: &Spanned<RawTarget>,
    topology: &Topology,
) -> Result<Goal, ProblemError> {
    let raw = t.get_ref();
    let path = cx
        .file
        .parent()
        .unwrap_or(Path::new(""))
        .join(raw.points.get_ref());
    let text = std::fs::read_to_string(&path).map_err(|e| {
        cx.err(
            raw.points.span(),
            "target.points",
            format!("cannot read {}: {e}", path.display()),
        )
    })?;
    let kind = raw.timing.get_ref().as_str();
    if !matches!(kind, "prescribed" | "uniform" | "free") {
        return Err(cx.err(
            raw.timing.span(),
            "target.timing",
            format!(
                "\"prescribed\" (a crank_deg column), \"uniform\" (with step_deg) or \"free\" (angles searched), got {kind:?}"
            ),
        ));
    }
    let prescribed = kind == "prescribed";
    if let Some(c) = &raw.closes
        && kind != "free"
    {
        return Err(cx.err(
            c.span(),
            "target.closes",
            format!("only a \"free\" timing takes closes (this one is {kind:?})"),
        ));
    }
    let closes = raw.closes.as_ref().is_some_and(|c| *c.get_ref());
    let bad = |line: usize, key: &str, reason: String| {
        ProblemError::new(&path, Some(line), Some(key), reason)
    };
    let (mut reader, headers) = crate::gait::csv_with_headers(&path, &text, false)?;
    let col = |name: &str| headers.iter().position(|h| h == name);
    let (Some(xi), Some(yi)) = (col("x"), col("y")) else {
        return Err(bad(1, "header", "needs columns x and y".into()));
    };
    let ci = col("crank_deg");
    if prescribed && ci.is_none() {
        return Err(bad(
            1,
            "header",
            "prescribed timing needs a crank_deg column".into(),
        ));
    }
    // (a uniform timing has always ignored the column)
    if kind == "free" && ci.is_some() {
        return Err(bad(
            1,
            "crank_deg",
            "a \"free\" timing searches the crank angles; remove the crank_deg column or use timing = \"prescribed\"".into(),
        ));
    }
    let (mut points, mut cranks, mut lines) = (Vec::new(), Vec::new(), Vec::new());
    for row in reader.records() {
        let row = row.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            bad(line, "row", e.to_string())
        })?;
        let line = row.position().map_or(0, |p| p.line() as usize);
        let num = |i: usize, key: &str| -> Result<f64, ProblemError> {
            let s = row.get(i).unwrap_or("");
            s.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| bad(line, key, format!("not a finite number: {s:?}")))
        };
        points.push(Point2::new(num(xi, "x")?, num(yi, "y")?));
        lines.push(line);
        if let (true, Some(c)) = (prescribed, ci) {
            cranks.push(num(c, "crank_deg")?.to_radians());
        }
    }
    if points.len() < 2 {
        return Err(bad(
            1,
            "points",
            format!("give at least 2 points, got {}", points.len()),
        ));
    }
    if kind == "free" {
        free_points(&points, &lines, closes, &bad)?;
    }
    let timing = if kind == "free" {
        if raw.step_deg.is_some() {
            return Err(cx.err(
                t.span(),
                "target.step_deg",
                "a free timing searches every point's crank angle; remove step_deg".into(),
            ));
        }
        Timing::Free { closes }
    } else if prescribed {
        if raw.step_deg.is_some() {
            return Err(cx.err(
                t.span(),
                "target.step_deg",
                "prescribed timing takes its angles from crank_deg; remove step_deg".into(),
            ));
        }
        Timing::Prescribed(cranks)
    } else {
        match &raw.step_deg {
            Some(s) if s.get_ref().is_finite() && *s.get_ref() != 0.0 => Timing::Uniform {
                step_rad: s.get_ref().to_radians(),
            },
            Some(s) => {
                return Err(cx.err(
                    s.span(),
                    "target.step_deg",
                    "must be a finite number other than 0".into(),
                ));
            }
            None => {
                return Err(cx.err(
                    t.span(),
                    "target.step_deg",
                    "missing: uniform timing needs the crank step between points".into(),
                ));
            }
        }
    };
    let grashof = match &raw.grashof {
        None => None,
        Some(g) => {
            let idx = g
                .get_ref()
                .iter()
                .map(|n| {
                    topology
                        .dimensions
                        .iter()
                        .position(|(d, k)| d == n && *k == DimensionKind::Length)
                        .ok_or_else(|| {
                            cx.err(
                                g.span(),
                                "target.grashof",
                                format!("`{n}` is not a length of {}", topology.name),
                            )
                        })
                })
                .collect::<Result<Vec<_>, _>>()?;
            match idx.as_slice() {
                [a, b, c, d] => Some([*a, *b, *c, *d]),
                _ => {
                    return Err(cx.err(
                        g.span(),
                        "target.grashof",
                        "give the four links' lengths".into(),
                    ));
                }
            }
        }
    };
    Ok(Goal::Points {
        points,
        timing,
        grashof,
        crank_rotates: raw.crank_rotates.unwrap_or(false),
        file: PathBuf::from(raw.points.get_ref()),
    })
}

/// The points of a free timing, checked: at least 3 distinct, no point equal to the one
/// before it (the searched increments could not tell them apart), and with `closes` the last
/// equal to the first.
fn free_points(
    points: &[Point2<f64>],
    lines: &[usize],
    closes: bool,
    bad: &dyn Fn(usize, &str, String) -> ProblemError,
) -> Result<(), ProblemError> {
    let distinct = points.len() - usize::from(closes);
    if distinct < 3 {
        return Err(bad(
            1,
            "points",
            format!(
                "a free timing needs at least 3 distinct points, got {distinct}{}",
                if closes { " and the closing one" } else { "" }
            ),
        ));
    }
    for (i, w) in points.windows(2).enumerate() {
        let closing = closes && i + 2 == points.len();
        if w[0] == w[1] && !closing {
            return Err(bad(
                lines[i + 1],
                "points",
                format!(
                    "point {} equals the one before it; list each point once{}",
                    i + 2,
                    if closes {
                        ""
                    } else {
                        " (a closed curve's repeated first point needs closes = true)"
                    }
                ),
            ));
        }
    }
    // the last point is the first's neighbour round the turn
    if let (false, Some(first), Some(last)) = (closes, points.first(), points.last())
        && first == last
    {
        return Err(bad(
            lines[points.len() - 1],
            "points",
            "the last point equals the first, its neighbour round the turn; a closed curve's repeated first point needs closes = true".into(),
        ));
    }
    if let (true, Some(first), Some(last)) = (closes, points.first(), points.last())
        && first != last
    {
        return Err(bad(
            lines[points.len() - 1],
            "points",
            format!(
                "closes = true: the last point ({}, {}) must repeat the first ({}, {})",
                last.x, last.y, first.x, first.y
            ),
        ));
    }
    Ok(())
}
