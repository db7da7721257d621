//! `simulate`'s table, JSON, time series and plots: the walk on the ground beside the same
//! design's kinematic walk.

use super::plots::{self, Xy};
use super::{Provenance, ResultFile};
use crate::Error;
use crate::dynamics::ground::{KinematicWalk, Simulation};
use std::fmt::Write as _;

/// The hip's flexion relative to the downward vertical (forward positive) and the knee's
/// flexion, deg, of one leg at sample `k`: on the ground, so the frame's pitch is in them.
fn angles(sim: &Simulation, k: usize, hip: usize, knee: usize, ankle: usize) -> [(f64, f64); 2] {
    let legs = sim.joints_at(k);
    std::array::from_fn(|leg| {
        let j = &legs[leg];
        let thigh = j[knee] - j[hip];
        let shank = j[ankle] - j[knee];
        let down = |v: nalgebra::Vector2<f64>| v.x.atan2(-v.y).to_degrees();
        (down(thigh), down(thigh) - down(shank))
    })
}

/// The joints that make the hip, knee and ankle, for the angle columns.
///
/// ```
/// let at = exosynth::problem::paper_leg().topology.aligned().unwrap();
/// let legs = exosynth::report::LegJoints { hip: at.hip, knee: at.knee, ankle: at.ankle };
/// assert_ne!(legs.hip, legs.ankle);
/// ```
#[derive(Debug, Clone, Copy)]
pub struct LegJoints {
    /// Hip joint.
    pub hip: usize,
    /// Knee joint.
    pub knee: usize,
    /// Ankle point.
    pub ankle: usize,
}

/// The table `simulate` prints: each figure of the walk on the ground, and the kinematic
/// walk's where it has one.
///
/// ```
/// use exosynth::dynamics::ground::{simulate, GroundSpec, KinematicWalk};
/// use exosynth::dynamics::{Drive, DynamicsSpec};
/// let d = exosynth::problem::paper_leg();
/// let (leg, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
/// let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
/// let spec = GroundSpec { turns: 1, settle_turns: 0, output_step_s: 0.05, ..Default::default() };
/// let sim = simulate(&leg, at, drive, &DynamicsSpec::default(), &spec, &mut |_| {}).unwrap();
/// let table = exosynth::report::simulation_table("paper", &sim, &KinematicWalk::default());
/// // with its pitch free the frame tips over in the first turn
/// assert!(table.contains("FALLS at") && table.contains("energy: motor"));
/// let json = exosynth::report::simulation_json(&sim, &KinematicWalk::default());
/// assert_eq!(json["figures"]["walks"], false);
/// ```
pub fn simulation_table(title: &str, sim: &Simulation, kin: &KinematicWalk) -> String {
    let f = &sim.figures;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{title}: walking on the ground, {:.3} kg, {:.2} rad/s ({:.2} s a turn), {} + {} turns",
        sim.total_mass_kg, sim.omega_rad_s, sim.turn_s, sim.spec.settle_turns, sim.spec.turns
    );
    let verdict = match (&sim.fell, f.walks) {
        (Some((t, why)), _) => format!("FALLS at {t:.2} s: {why}"),
        (None, true) => "WALKS: it advanced on every measured turn".into(),
        (None, false) => format!(
            "does not walk: {} of {} measured turns, smallest advance {:.1} mm",
            f.turns_completed, sim.spec.turns, f.min_advance_per_turn_mm
        ),
    };
    let _ = writeln!(s, "{verdict}");
    let opt = |v: Option<f64>, d: usize| v.map_or("-".to_string(), |v| format!("{v:.d$}"));
    let rows: Vec<(&str, String, String)> = vec![
        (
            "advance per turn, mean (mm)",
            format!("{:.1}", f.mean_advance_per_turn_mm),
            opt(kin.stride_length_mm, 1),
        ),
        (
            "advance per turn, least (mm)",
            format!("{:.1}", f.min_advance_per_turn_mm),
            "-".into(),
        ),
        (
            "speed (m/s)",
            format!("{:.3}", f.speed_m_s),
            opt(kin.walking_speed_m_s, 3),
        ),
        (
            "frame pitch (deg)",
            format!("{:.1} .. {:.1}", f.pitch_min_deg, f.pitch_max_deg),
            "0 (level)".into(),
        ),
        (
            "hip height excursion (mm)",
            format!("{:.1}", f.hip_height_excursion_mm),
            opt(kin.hip_vertical_excursion_mm, 1),
        ),
        (
            "slip per step, mean / worst (mm)",
            format!(
                "{:.2} / {:.2} ({} steps)",
                f.mean_slip_per_step_mm, f.max_slip_per_step_mm, f.steps
            ),
            "0 (no slip)".into(),
        ),
        (
            "duty factor, right / left",
            format!("{:.3} / {:.3}", f.duty_factor[0], f.duty_factor[1]),
            opt(kin.stance_share, 3),
        ),
        (
            "peak normal ground force (N)",
            format!("{:.1}", f.peak_normal_n),
            "-".into(),
        ),
        (
            "peak tangential ground force (N)",
            format!("{:.1}", f.peak_tangential_n),
            "-".into(),
        ),
        (
            "motor torque, peak / RMS (N m)",
            format!(
                "{:.3} / {:.3}",
                f.peak_motor_torque_nm, f.rms_motor_torque_nm
            ),
            format!(
                "{:.3} / {:.3}",
                kin.held_peak_torque_nm, kin.held_rms_torque_nm
            ),
        ),
        (
            "motor power, peak / RMS (W)",
            format!("{:.2} / {:.2}", f.peak_motor_power_w, f.rms_motor_power_w),
            "-".into(),
        ),
    ];
    let mut rows = rows;
    if sim.spec.pitch == crate::dynamics::ground::Pitch::Held {
        rows.push((
            "torque holding the frame level, peak (N m)",
            format!("{:.2}", f.peak_pitch_torque_nm),
            "-".into(),
        ));
    }
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let w2 = rows.iter().map(|r| r.1.len()).max().unwrap_or(0).max(8);
    let _ = writeln!(s, "{:width$}  {:>w2$}  kinematic", "", "on ground");
    for (name, a, b) in &rows {
        let _ = writeln!(s, "{name:width$}  {a:>w2$}  {b}");
    }
    let e = &sim.energy;
    let _ = writeln!(
        s,
        "energy: motor {:.3} J = kinetic {:+.3} + potential {:+.3} + springs {:+.4} + damping {:.3} + friction {:.3} (residual {:.2e} of the largest)",
        e.motor_work_j,
        e.kinetic_change_j,
        e.potential_change_j,
        e.stored_change_j,
        e.damping_j,
        e.friction_j,
        e.relative_residual()
    );
    if e.relative_residual() > 0.01 {
        let _ = writeln!(
            s,
            "WARNING: the energy balance misses by more than 1 %: the integration is not accurate enough; give a smaller [ground] tolerance"
        );
    }
    let _ = writeln!(
        s,
        "integrator: {} evaluations, {} steps accepted, {} rejected",
        sim.steps.0, sim.steps.1, sim.steps.2
    );
    s
}

/// The walk as JSON: the spec, the figures, the energy balance and the kinematic figures
/// (example at [`simulation_table`]).
pub fn simulation_json(sim: &Simulation, kin: &KinematicWalk) -> serde_json::Value {
    serde_json::json!({
        "total_mass_kg": sim.total_mass_kg,
        "omega_rad_s": sim.omega_rad_s,
        "turn_s": sim.turn_s,
        "fell": sim.fell.as_ref().map(|(t, why)| serde_json::json!({"time_s": t, "why": why})),
        "figures": sim.figures,
        "energy": sim.energy,
        "energy_relative_residual": sim.energy.relative_residual(),
        "kinematic": kin,
        "ground": sim.spec,
        "integrator": {"evaluations": sim.steps.0, "accepted": sim.steps.1, "rejected": sim.steps.2},
    })
}

/// `walk.csv`: every sample, with each foot's ground forces and the legs' angles on the ground.
///
/// ```
/// use exosynth::dynamics::ground::{simulate, GroundSpec, KinematicWalk};
/// use exosynth::dynamics::{Drive, DynamicsSpec};
/// use exosynth::report::{walk_csv, simulation_files, LegJoints, Provenance};
/// let d = exosynth::problem::paper_leg();
/// let (leg, at) = (d.linkage().unwrap(), d.topology.aligned().unwrap());
/// let drive = Drive { forward: d.forward, omega_rad_s: 3.0, direction: 1 };
/// let spec = GroundSpec { turns: 1, settle_turns: 0, output_step_s: 0.05, ..Default::default() };
/// let sim = simulate(&leg, at, drive, &DynamicsSpec::default(), &spec, &mut |_| {}).unwrap();
/// let legs = LegJoints { hip: at.hip, knee: at.knee, ankle: at.ankle };
/// let p = Provenance::new("exosynth simulate paper-leg.toml", b"");
/// let csv = walk_csv(&sim, legs, &p);
/// assert_eq!(csv.lines().count(), 2 + sim.samples.len());
/// assert!(csv.lines().nth(1).unwrap().contains("right_normal_n,right_tangential_n"));
/// let files = simulation_files("paper", &sim, &KinematicWalk::default(), legs, &p).unwrap();
/// assert!(files.iter().any(|f| f.name == "walk-animation.svg"));
/// ```
pub fn walk_csv(sim: &Simulation, legs: LegJoints, provenance: &Provenance) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# {}", provenance.line());
    let _ = writeln!(
        s,
        "time_s,hip_x_mm,hip_y_mm,pitch_deg,crank_deg,crank_speed_rad_s,motor_torque_nm,motor_power_w,\
right_normal_n,right_tangential_n,left_normal_n,left_tangential_n,\
right_hip_flexion_deg,right_knee_flexion_deg,left_hip_flexion_deg,left_knee_flexion_deg"
    );
    for (k, x) in sim.samples.iter().enumerate() {
        let a = angles(sim, k, legs.hip, legs.knee, legs.ankle);
        let _ = writeln!(
            s,
            "{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.5},{:.5},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            x.time_s,
            x.hip_x_mm,
            x.hip_y_mm,
            x.pitch_deg,
            x.crank_deg,
            x.crank_speed_rad_s,
            x.motor_torque_nm,
            x.motor_power_w,
            x.feet[0].normal_n,
            x.feet[0].tangential_n,
            x.feet[1].normal_n,
            x.feet[1].tangential_n,
            a[0].0,
            a[0].1,
            a[1].0,
            a[1].1
        );
    }
    s
}

/// The most samples a plotted line shows.
const PLOT_POINTS: usize = 1500;

fn plot(name: &str) -> impl Fn(plots::PlotError) -> Error + '_ {
    move |e| Error::Plot {
        name: name.to_string(),
        reason: e,
    }
}

/// Every file of a simulation: walk.csv, walk.json, ground-forces.svg, motor.svg,
/// frame.svg, angles.svg and walk-animation.svg (example at [`walk_csv`]).
pub fn simulation_files(
    title: &str,
    sim: &Simulation,
    kin: &KinematicWalk,
    legs: LegJoints,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    // the plots show at most PLOT_POINTS samples a line (walk.csv has them all)
    let every = sim.samples.len().div_ceil(PLOT_POINTS).max(1);
    let series = |f: &dyn Fn(&crate::dynamics::ground::GroundSample) -> f64| -> Vec<Xy> {
        sim.samples
            .iter()
            .step_by(every)
            .map(|x| (x.time_s, f(x)))
            .collect()
    };
    let forces = plots::line_chart(
        &format!("{title}: ground forces on each foot"),
        "time (s)",
        "force (N)",
        &[
            ("right foot, normal", series(&|x| x.feet[0].normal_n)),
            ("left foot, normal", series(&|x| x.feet[1].normal_n)),
            (
                "right foot, tangential",
                series(&|x| x.feet[0].tangential_n),
            ),
            ("left foot, tangential", series(&|x| x.feet[1].tangential_n)),
        ],
        provenance,
    )
    .map_err(plot("ground-forces.svg"))?;
    let motor = plots::line_chart(
        &format!("{title}: motor torque on the shaft (turning direction) and power"),
        "time (s)",
        "torque (N m), power (W)",
        &[
            ("torque on the ground", series(&|x| x.motor_torque_nm)),
            ("power on the ground", series(&|x| x.motor_power_w)),
        ],
        provenance,
    )
    .map_err(plot("motor.svg"))?;
    let frame = plots::line_chart(
        &format!("{title}: the frame's pitch and the hip's height change"),
        "time (s)",
        "pitch (deg), height change (cm)",
        &[
            ("pitch", series(&|x| x.pitch_deg)),
            (
                "hip height less the start's",
                series(&|x| (x.hip_y_mm - sim.samples[0].hip_y_mm) / 10.0),
            ),
        ],
        provenance,
    )
    .map_err(plot("frame.svg"))?;
    let picked: Vec<usize> = (0..sim.samples.len()).step_by(every).collect();
    let ang: Vec<(f64, [(f64, f64); 2])> = picked
        .iter()
        .map(|&k| {
            (
                sim.samples[k].time_s,
                angles(sim, k, legs.hip, legs.knee, legs.ankle),
            )
        })
        .collect();
    let curve = |leg: usize, knee: bool| -> Vec<Xy> {
        ang.iter()
            .map(|(t, a)| (*t, if knee { a[leg].1 } else { a[leg].0 }))
            .collect()
    };
    let angles_svg = plots::line_chart(
        &format!("{title}: hip and knee flexion on the ground (hip from the vertical)"),
        "time (s)",
        "angle (deg)",
        &[
            ("right hip", curve(0, false)),
            ("right knee", curve(0, true)),
            ("left hip", curve(1, false)),
            ("left knee", curve(1, true)),
        ],
        provenance,
    )
    .map_err(plot("angles.svg"))?;
    let json =
        serde_json::to_string_pretty(&simulation_json(sim, kin)).unwrap_or_else(|_| "{}".into());
    Ok(vec![
        ResultFile::new("walk.csv", walk_csv(sim, legs, provenance)),
        ResultFile::new("walk.json", format!("{json}\n")),
        ResultFile::new("ground-forces.svg", forces),
        ResultFile::new("motor.svg", motor),
        ResultFile::new("frame.svg", frame),
        ResultFile::new("angles.svg", angles_svg),
        ResultFile::new("walk-animation.svg", animation(title, sim, provenance)),
    ])
}

/// The walk as an SVG that plays by itself (SMIL), the view following the hip, each foot's
/// ground force drawn as an arrow at its centre of pressure (1 mm per N).
fn animation(title: &str, sim: &Simulation, provenance: &Provenance) -> String {
    const FPS: f64 = 10.0;
    let every = ((1.0 / FPS) / sim.spec.output_step_s).round().max(1.0) as usize;
    let frames: Vec<usize> = (0..sim.samples.len()).step_by(every).collect();
    let dur = sim.samples.last().map_or(1.0, |x| x.time_s).max(0.1);
    let bars = sim.bars();
    let poses: Vec<[Vec<nalgebra::Vector2<f64>>; 2]> =
        frames.iter().map(|&k| sim.joints_at(k)).collect();
    let feet: Vec<_> = frames.iter().map(|&k| sim.feet_at(k)).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in poses.iter().flat_map(|p| p.iter().flatten()) {
        lo = lo.min(p.y);
        hi = hi.max(p.y);
    }
    let height = (hi.max(0.0) - lo.min(0.0)) + 200.0;
    let width = height * 1.4;
    let mut s = String::new();
    let view = |k: usize| {
        let hip = sim.samples[frames[k]].hip_x_mm;
        format!(
            "{:.1} {:.1} {:.1} {:.1}",
            hip - width / 2.0,
            -hi.max(0.0) - 100.0,
            width,
            height
        )
    };
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" viewBox="{}" width="840" height="{:.0}">"#,
        view(0),
        840.0 * height / width
    );
    let _ = writeln!(s, "<desc>{}</desc>", plots::escape_xml(&provenance.line()));
    let _ = writeln!(
        s,
        "<title>{}: {:.1} s on the ground; arrows: ground force, 1 mm per N</title>",
        plots::escape_xml(title),
        dur
    );
    let values = |v: Vec<String>| v.join(";");
    let anim = |attr: &str, v: Vec<String>| {
        format!(
            r#"<animate attributeName="{attr}" dur="{dur:.3}s" repeatCount="indefinite" calcMode="discrete" values="{}"/>"#,
            values(v)
        )
    };
    let _ = writeln!(
        s,
        "{}",
        anim("viewBox", (0..frames.len()).map(view).collect())
    );
    let (x0, x1) = sim
        .samples
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x.hip_x_mm), b.max(x.hip_x_mm))
        });
    let _ = writeln!(
        s,
        r##"<line x1="{:.1}" y1="0" x2="{:.1}" y2="0" stroke="#000" stroke-width="3"/>"##,
        x0 - width,
        x1 + width
    );
    let line = |color: &str, w: f64, pts: &dyn Fn(usize) -> (f64, f64, f64, f64)| {
        let mut l =
            format!(r##"<line stroke="{color}" stroke-width="{w:.1}" stroke-linecap="round">"##);
        for (i, attr) in ["x1", "y1", "x2", "y2"].iter().enumerate() {
            let v = (0..frames.len())
                .map(|k| {
                    let p = pts(k);
                    format!("{:.1}", [p.0, -p.1, p.2, -p.3][i])
                })
                .collect();
            l.push_str(&anim(attr, v));
        }
        l.push_str("</line>");
        l
    };
    for (leg, color) in [(1usize, "#e69f00"), (0, "#0072b2")] {
        for &(a, b) in &bars {
            let _ = writeln!(
                s,
                "{}",
                line(color, 6.0, &|k| {
                    let p = &poses[k][leg];
                    (p[a].x, p[a].y, p[b].x, p[b].y)
                })
            );
        }
        let _ = writeln!(
            s,
            "{}",
            line(color, 8.0, &|k| {
                let f = feet[k][leg];
                (f[0].x, f[0].y, f[1].x, f[1].y)
            })
        );
        let _ = writeln!(
            s,
            "{}",
            line("#009e73", 4.0, &|k| {
                let x = &sim.samples[frames[k]].feet[leg];
                let toe = x.normal_n - x.heel_normal_n;
                let cop = if x.normal_n > 0.0 {
                    (x.heel_normal_n * x.heel_x_mm + toe * x.toe_x_mm) / x.normal_n
                } else {
                    feet[k][leg][0].x
                };
                (cop, 0.0, cop + x.tangential_n, x.normal_n)
            })
        );
    }
    let _ = writeln!(s, "</svg>");
    s
}
