//! The forces and walking of one design, as `analyse` shows them: a table, JSON, torque
//! columns for curves.csv, and three figures -- the torque over the turn with its parts, two
//! legs walking along the floor, and the mechanism animated over one cycle.

use super::plots::{self, WalkFrame, Xy};
use super::{Provenance, ResultFile};
use crate::Error;
use crate::dynamics::{BodyKind, DynamicsSpec, Forces, SpeedFigures, TorqueSummary};
use crate::fit::Metrics;
use crate::linkage::human::Forward;
use crate::linkage::{Aligned, CrankGrid, Linkage};
use std::fmt::Write as _;

/// The human references the walking figures are shown next to, with their sources.
pub const HUMAN_STANCE_SHARE: f64 = 0.60;
/// The hip's vertical excursion in level walking, mm (Perry; Whittle 1997; docs/design.md §6).
pub const HUMAN_HIP_EXCURSION_MM: f64 = 46.0;
/// Foot off in the normative table's source (gaitutils `normal.gcd`), % of the cycle.
pub const NORMATIVE_FOOT_OFF_PCT: f64 = 65.481;
/// Step length in the same source, mm.
pub const NORMATIVE_STEP_MM: f64 = 732.540;

/// The geometry the figures need besides the forces themselves.
#[derive(Clone, Copy)]
pub(crate) struct Geometry<'a> {
    pub(crate) linkage: &'a Linkage,
    pub(crate) aligned: Option<Aligned>,
    pub(crate) forward: Forward,
}

/// The gait phase (%) at a crank angle, by the fit's timing: crank = offset + direction *
/// 360 * phase.
fn phase_pct(crank_deg: f64, fit: &Metrics) -> f64 {
    let d = f64::from(fit.direction);
    (100.0 * (crank_deg - fit.phase_offset_deg) / (d * 360.0)).rem_euclid(100.0)
}

fn speed_rows(s: &mut String, label: &str, f: &SpeedFigures, fit: Option<&Metrics>) {
    let row = |s: &mut String, what: &str, t: &TorqueSummary| {
        let phase = fit.map_or(String::new(), |m| {
            format!("{:>7.1}", phase_pct(t.peak_at_crank_deg, m))
        });
        let _ = writeln!(
            s,
            "  {:<38} {:>6.2} {:>8.3} {:>7.1}{phase} {:>8.3} {:>9.2} {:>9.2} {:>9.3} {:>9.3}",
            format!("{what}, {label}"),
            t.omega_rad_s,
            t.peak_crank_torque_nm,
            t.peak_at_crank_deg,
            t.rms_crank_torque_nm,
            t.peak_crank_power_w,
            t.min_crank_power_w,
            t.gravity_peak_crank_torque_nm,
            t.inertia_peak_crank_torque_nm
        );
    };
    row(s, "one crank", &f.crank);
    row(s, "shaft (both legs)", &f.shaft);
    if let (Some(t), Some(rpm)) = (f.motor_peak_torque_nm, f.motor_speed_rpm) {
        let _ = writeln!(
            s,
            "  {:<38} motor side of the reducer: peak {t:.4} N m at {rpm:.0} rpm",
            ""
        );
    }
}

/// The forces and walking section of `analyse`'s table; with the patient's fit, each peak's
/// crank angle is also given as a gait phase (0 % at foot strike of the table).
pub(crate) fn forces_table(f: &Forces, spec: &DynamicsSpec, fit: Option<&Metrics>) -> String {
    let mut s = String::new();
    let exo: f64 = f
        .bodies
        .iter()
        .filter(|b| matches!(b.kind, BodyKind::Bar { .. }))
        .map(|b| b.mass_kg)
        .sum();
    let patient = f.bodies.iter().any(|b| b.kind == BodyKind::Thigh);
    let _ = writeln!(
        s,
        "crank torque at constant speed ({:.3} kg of bars at {} kg/m{}; gravity {} m/s^2{}):",
        exo,
        spec.link_kg_per_m,
        if patient {
            format!(", the leg of a {} kg patient", spec.mass_kg)
        } else {
            String::new()
        },
        spec.gravity_m_s2,
        if spec.stance_load_share > 0.0 {
            format!(
                ", {} of body weight on the stance ankle",
                spec.stance_load_share
            )
        } else {
            String::new()
        }
    );
    if f.direction < 0 {
        let _ = writeln!(
            s,
            "  the crank turns against the crank angle, as the fit's gait phase runs"
        );
    }
    let (ph1, ph2) = if fit.is_some() {
        (format!("{:>7}", "phase"), format!("{:>7}", "%"))
    } else {
        (String::new(), String::new())
    };
    let _ = writeln!(
        s,
        "  {:<38} {:>6} {:>8} {:>7}{ph1} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "", "omega", "peak", "at", "rms", "power", "min pow", "gravity", "inertia"
    );
    let _ = writeln!(
        s,
        "  {:<38} {:>6} {:>8} {:>7}{ph2} {:>8} {:>9} {:>9} {:>9} {:>9}",
        "", "rad/s", "N m", "deg", "N m", "W", "W", "peak N m", "peak N m"
    );
    speed_rows(&mut s, "file's speed", &f.at_file_speed, fit);
    if let Some((omega, c)) = &f.at_cadence {
        let per_min = omega * 60.0 / std::f64::consts::TAU;
        speed_rows(&mut s, &format!("cadence {per_min:.1}/min"), c, fit);
    }
    if let Some(w) = &f.walking {
        let _ = writeln!(
            s,
            "walking on the ground, two legs half a turn apart (contact within {} mm of the lower ankle):",
            spec.contact_tol_mm
        );
        let _ = writeln!(
            s,
            "  stance {:.3} of the cycle (human about {HUMAN_STANCE_SHARE}; normative foot off at {NORMATIVE_FOOT_OFF_PCT:.1} %), double support {:.3}",
            w.stance_share, w.double_support_share
        );
        let _ = writeln!(
            s,
            "  hip vertical excursion {:.1} mm (human about {HUMAN_HIP_EXCURSION_MM} mm)",
            w.hip_vertical_excursion_mm
        );
        let _ = writeln!(
            s,
            "  stride {:.1} mm, step {:.1} mm (normative step {NORMATIVE_STEP_MM:.1} mm), {:.3} m/s at the file's crank speed",
            w.stride_length_mm, w.step_length_mm, w.walking_speed_m_s
        );
        let _ = writeln!(
            s,
            "  swing clearance {:.1} mm (lowest ankle height over the floor in mid-swing)",
            w.swing_clearance_mm
        );
    }
    s
}

/// The forces as JSON: the figures at each speed and the walking figures.
pub(crate) fn forces_json(f: &Forces) -> serde_json::Value {
    serde_json::json!({
        "at_file_speed": f.at_file_speed,
        "at_cadence": f.at_cadence.as_ref().map(|(omega, c)| serde_json::json!({
            "omega_rad_s": omega,
            "figures": c,
        })),
        "walking": f.walking,
    })
}

/// The torque columns curves.csv gains, at the file's speed: one crank's total and parts,
/// and the shaft's total.
pub(crate) const TORQUE_COLUMNS: [&str; 5] = [
    "crank_torque_nm",
    "gravity_torque_nm",
    "inertia_torque_nm",
    "load_torque_nm",
    "shaft_torque_nm",
];

/// Sample `i`'s values for [`TORQUE_COLUMNS`].
pub(crate) fn torque_row(f: &Forces, i: usize) -> [f64; 5] {
    [
        f.crank.total(i),
        f.crank.gravity_nm[i],
        f.crank.inertia_nm[i],
        f.crank.load_nm[i],
        f.shaft.total(i),
    ]
}

fn plot(name: &str) -> impl Fn(plots::PlotError) -> Error + '_ {
    move |e| Error::Plot {
        name: name.to_string(),
        reason: e,
    }
}

/// torque.svg, and for a leg walking.svg; and animation.svg for any mechanism.
pub(crate) fn forces_files(
    title: &str,
    f: &Forces,
    g: Geometry,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let deg: Vec<f64> = f.crank.crank_rad.iter().map(|a| a.to_degrees()).collect();
    let series = |v: Vec<f64>| -> Vec<Xy> { deg.iter().copied().zip(v).collect() };
    let mut lines = vec![
        ("one crank, total", series(f.crank.totals())),
        ("gravity part", series(f.crank.gravity_nm.clone())),
        ("inertia part", series(f.crank.inertia_nm.clone())),
    ];
    if f.crank.load_nm.iter().any(|t| *t != 0.0) {
        lines.push(("stance load part", series(f.crank.load_nm.clone())));
    }
    lines.push(("shaft of both legs", series(f.shaft.totals())));
    let cadence_label = f
        .at_cadence
        .as_ref()
        .map(|(omega, _)| format!("shaft at the cadence's {omega:.2} rad/s"));
    if let (Some(label), Some((omega, _))) = (&cadence_label, &f.at_cadence) {
        lines.push((label, series(f.shaft.at_speed(*omega).totals())));
    }
    let caption = format!(
        "{title}: crank torque at {:.2} rad/s, positive in the direction of rotation",
        f.crank.omega_rad_s
    );
    let torque = plots::line_chart(
        &caption,
        "crank angle (deg)",
        "torque (N m)",
        &lines,
        provenance,
    )
    .map_err(plot("torque.svg"))?;
    let mut files = vec![ResultFile::new("torque.svg", torque)];
    if let (Some(w), Some(at)) = (&f.walking, g.aligned) {
        let n = w.hip.len();
        let grid = CrankGrid::uniform(n);
        // one leg at sample i, relative to its hip and turned to face forward
        let leg = |i: usize| -> Vec<nalgebra::Point2<f64>> {
            let p = g.linkage.pose_at(grid.dirs()[i]);
            let hip = p.joints[at.hip];
            p.joints[..g.linkage.joint_count()]
                .iter()
                .map(|j| g.forward.to_human(nalgebra::Point2::from(j - hip)))
                .collect()
        };
        let bars = |pose: &[nalgebra::Point2<f64>], hip: nalgebra::Point2<f64>| -> Vec<(Xy, Xy)> {
            f.bodies
                .iter()
                .filter(|b| matches!(b.kind, BodyKind::Bar { .. }))
                .map(|b| {
                    let (p, q) = (pose[b.from], pose[b.to]);
                    ((hip.x + p.x, hip.y + p.y), (hip.x + q.x, hip.y + q.y))
                })
                .collect()
        };
        let frames: Vec<WalkFrame> = (0..8)
            .map(|k| {
                let i = k * n / 8;
                let hip = w.hip[i];
                let s = f.sample_of(i);
                [bars(&leg(s), hip), bars(&leg((s + n / 2) % n), hip)]
            })
            .collect();
        let path = |shift: usize| -> Vec<Xy> {
            (0..=n)
                .map(|i| {
                    let hip = w.hip[i % n];
                    let x_extra = if i == n { w.stride_length_mm } else { 0.0 };
                    let a = leg((f.sample_of(i) + shift) % n)[at.ankle];
                    (hip.x + x_extra + a.x, hip.y + a.y)
                })
                .collect()
        };
        let caption = format!(
            "{title}: two legs half a turn apart walking on the floor (stance {:.2}, hip excursion {:.0} mm, stride {:.0} mm)",
            w.stance_share, w.hip_vertical_excursion_mm, w.stride_length_mm
        );
        let svg = plots::walking_sequence(&caption, &frames, &[path(0), path(n / 2)], provenance)
            .map_err(plot("walking.svg"))?;
        files.push(ResultFile::new("walking.svg", svg));
    }
    files.push(ResultFile::new(
        "animation.svg",
        animation_svg(title, f, g, provenance),
    ));
    Ok(files)
}

/// The mechanism over one cycle as an SVG that plays by itself (SMIL animation: a browser
/// shows it moving, at the file's crank speed), on its support with the hip fixed.
fn animation_svg(title: &str, f: &Forces, g: Geometry, provenance: &Provenance) -> String {
    const FRAMES: usize = 72;
    let grid = CrankGrid::uniform(FRAMES);
    let origin = g.aligned.map(|a| a.hip);
    let poses: Vec<Vec<nalgebra::Point2<f64>>> = grid
        .dirs()
        .iter()
        .map(|d| {
            let p = g.linkage.pose_at(*d);
            let o = origin.map_or(nalgebra::Point2::origin(), |h| p.joints[h]);
            p.joints[..g.linkage.joint_count()]
                .iter()
                .map(|j| g.forward.to_human(nalgebra::Point2::from(j - o)))
                .collect()
        })
        .collect();
    let (mut lo, mut hi) = (
        nalgebra::Point2::new(f64::INFINITY, f64::INFINITY),
        nalgebra::Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for p in poses.iter().flatten() {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = 0.08 * (hi - lo).norm().max(1.0);
    let (w, h) = (hi.x - lo.x + 2.0 * pad, hi.y - lo.y + 2.0 * pad);
    // SVG's y points down: draw (x, -y)
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{:.1} {:.1} {:.1} {:.1}" width="{:.0}" height="{:.0}">"#,
        lo.x - pad,
        -hi.y - pad,
        w,
        h,
        720.0,
        720.0 * h / w
    );
    let _ = writeln!(s, "<desc>{}</desc>", plots::escape_xml(&provenance.line()));
    let _ = writeln!(
        s,
        "<title>{}: one crank turn, {:.2} s at {:.2} rad/s</title>",
        plots::escape_xml(title),
        std::f64::consts::TAU / f.crank.omega_rad_s,
        f.crank.omega_rad_s
    );
    let stroke = (w.max(h) / 300.0).max(0.5);
    let dur = std::f64::consts::TAU / f.crank.omega_rad_s;
    if let Some(at) = g.aligned {
        let pts: Vec<String> = poses
            .iter()
            .map(|p| format!("{:.1},{:.1}", p[at.ankle].x, -p[at.ankle].y))
            .collect();
        let _ = writeln!(
            s,
            r##"<polygon points="{}" fill="none" stroke="#d55e00" stroke-width="{stroke:.2}"/>"##,
            pts.join(" ")
        );
    }
    for b in f
        .bodies
        .iter()
        .filter(|b| matches!(b.kind, BodyKind::Bar { .. }))
    {
        let _ = write!(
            s,
            r##"<line stroke="#0072b2" stroke-width="{:.2}" stroke-linecap="round">"##,
            2.0 * stroke
        );
        // the first frame again at the end, so the loop closes without a jump
        let cycle = || (0..=FRAMES).map(|i| &poses[i % FRAMES]);
        for (attr, values) in [
            ("x1", cycle().map(|p| p[b.from].x).collect::<Vec<_>>()),
            ("y1", cycle().map(|p| -p[b.from].y).collect()),
            ("x2", cycle().map(|p| p[b.to].x).collect()),
            ("y2", cycle().map(|p| -p[b.to].y).collect()),
        ] {
            let v: Vec<String> = values.iter().map(|x| format!("{x:.1}")).collect();
            let _ = write!(
                s,
                r#"<animate attributeName="{attr}" dur="{dur:.3}s" repeatCount="indefinite" values="{}"/>"#,
                v.join(";")
            );
        }
        let _ = writeln!(s, "</line>");
    }
    let _ = writeln!(s, "</svg>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_crank_angle_becomes_the_gait_phase_of_the_fit() {
        let mut m = crate::fit::evaluate(
            &crate::problem::paper_leg(),
            &crate::problem::GaitSource::Normative
                .load()
                .map(|t| {
                    crate::gait::Target::new(
                        crate::gait::Patient::new("t", Some(1750.0), None, None).unwrap(),
                        &t,
                        crate::gait::ThighReference::Pelvis,
                    )
                    .unwrap()
                })
                .unwrap(),
        )
        .unwrap()
        .metrics;
        m.phase_offset_deg = 90.0;
        m.direction = 1;
        assert!((phase_pct(180.0, &m) - 25.0).abs() < 1e-12);
        assert!((phase_pct(45.0, &m) - 87.5).abs() < 1e-12); // a quarter turn before the offset
        m.direction = -1;
        assert!((phase_pct(0.0, &m) - 25.0).abs() < 1e-12);
    }
}
