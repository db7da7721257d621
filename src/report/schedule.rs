//! A crank schedule for the drive: the table's rows, schedule.csv (what a motor controller
//! loads: time, crank angle and speed over one gait cycle) and schedule.svg (the speed ratio
//! and the drive's torque over the cycle, against constant speed).

use super::{Provenance, ResultFile, plots};
use crate::analysis::DriveOnSchedule;
use crate::dynamics::{Forces, ScheduledTorque};
use crate::error::Error;
use std::fmt::Write as _;

/// The table's rows: the schedule's speed range, and the shaft's peak torque and power on it
/// next to constant speed's, at each speed.
pub(crate) fn schedule_table(d: &DriveOnSchedule, f: &Forces) -> String {
    let mut s = String::new();
    let (lo, hi) = d.schedule.speed_ratio_range();
    let what = if d.shared_shaft {
        "one shaft drives both legs (even harmonics only)"
    } else {
        "a motor per leg (odd harmonics: one shaft cannot drive both legs on it)"
    };
    let _ = writeln!(
        s,
        "\ncrank schedule: harmonics up to {}, speed ratio {lo:.3} to {hi:.3} of the mean; {what}",
        d.schedule.terms()
    );
    let part = if d.shared_shaft { "shaft" } else { "motor" };
    let mut row = |label: &str, on: &ScheduledTorque, constant: &crate::dynamics::TorqueSummary| {
        let o = on.summary();
        let _ = writeln!(
            s,
            "  {label:<28} peak {part} torque {:7.3} N m (constant speed {:7.3}), peak power {:7.2} W ({:7.2})",
            o.peak_crank_torque_nm,
            constant.peak_crank_torque_nm,
            o.peak_crank_power_w,
            constant.peak_crank_power_w
        );
    };
    let pick = |f: &crate::dynamics::SpeedFigures| if d.shared_shaft { f.shaft } else { f.crank };
    row(
        &format!("at {:.2} rad/s (file)", d.at_file_speed.omega_rad_s),
        &d.at_file_speed,
        &pick(&f.at_file_speed),
    );
    if let (Some(on), Some((_, c))) = (&d.at_cadence, &f.at_cadence) {
        row(
            &format!("at {:.2} rad/s (cadence)", on.omega_rad_s),
            on,
            &pick(c),
        );
    }
    s
}

/// The drive's JSON: the schedule, its speed range and, at each speed, the shaft's figures.
pub(crate) fn schedule_json(d: &DriveOnSchedule) -> serde_json::Value {
    let (lo, hi) = d.schedule.speed_ratio_range();
    serde_json::json!({
        "cos": d.schedule.cos,
        "sin": d.schedule.sin,
        "speed_ratio_min": lo,
        "speed_ratio_max": hi,
        "shared_shaft": d.shared_shaft,
        "at_file_speed": d.at_file_speed.summary(),
        "at_cadence": d.at_cadence.as_ref().map(|t| t.summary()),
    })
}

/// schedule.csv for one speed: per instant of the cycle its time, gait phase, crank angle,
/// speed and acceleration, and the drive's torque there (the shaft's, or one leg's motor's).
///
/// ```
/// use exosynth::dynamics::ScheduledTorque;
/// let t = ScheduledTorque { time_s: vec![0.0, 1.0], crank_rad: vec![0.0, 3.0],
///     crank_speed_rad_s: vec![3.0, 3.2], crank_acceleration_rad_s2: vec![0.0, 0.1],
///     torque_nm: vec![1.0, 2.0], omega_rad_s: std::f64::consts::PI };
/// let csv = exosynth::report::schedule_csv(&t, &exosynth::report::Provenance::new("cmd", b""));
/// assert!(csv.lines().nth(1).unwrap().starts_with("time_s,gait_phase,crank_deg,crank_speed_rad_s"));
/// assert_eq!(csv.lines().count(), 4);
/// ```
pub fn schedule_csv(t: &ScheduledTorque, provenance: &Provenance) -> String {
    let mut s = format!("# {}\n", provenance.line());
    s.push_str(
        "time_s,gait_phase,crank_deg,crank_speed_rad_s,crank_acceleration_rad_s2,torque_nm\n",
    );
    let period = std::f64::consts::TAU / t.omega_rad_s;
    for i in 0..t.time_s.len() {
        let _ = writeln!(
            s,
            "{:?},{:?},{:?},{:?},{:?},{:?}",
            t.time_s[i],
            t.time_s[i] / period,
            t.crank_rad[i].to_degrees(),
            t.crank_speed_rad_s[i],
            t.crank_acceleration_rad_s2[i],
            t.torque_nm[i]
        );
    }
    s
}

/// schedule.csv (at the file's speed), schedule-cadence.csv (at the cadence's, where known)
/// and schedule.svg.
pub(crate) fn schedule_files(
    title: &str,
    d: &DriveOnSchedule,
    provenance: &Provenance,
) -> Result<Vec<ResultFile>, Error> {
    let mut files = vec![ResultFile::new(
        "schedule.csv",
        schedule_csv(&d.at_file_speed, provenance),
    )];
    if let Some(c) = &d.at_cadence {
        files.push(ResultFile::new(
            "schedule-cadence.csv",
            schedule_csv(c, provenance),
        ));
    }
    let on = &d.at_file_speed;
    let pct = |i: usize| 100.0 * i as f64 / on.time_s.len().max(1) as f64;
    let ratio: Vec<(f64, f64)> = (0..on.time_s.len())
        .map(|i| (pct(i), on.crank_speed_rad_s[i] / on.omega_rad_s))
        .collect();
    let c = &d.constant_at_file_speed;
    let mut torque = vec![(
        "torque on the schedule (N m)",
        (0..on.time_s.len())
            .map(|i| (pct(i), on.torque_nm[i]))
            .collect::<Vec<_>>(),
    )];
    torque.push((
        "torque at constant speed (N m)",
        (0..c.time_s.len())
            .map(|i| (pct(i), c.torque_nm[i]))
            .collect(),
    ));
    let panels = vec![
        plots::Panel {
            title: "crank speed over its mean".into(),
            y_desc: "speed ratio".into(),
            band: None,
            thin: None,
            lines: vec![("speed ratio".into(), ratio)],
        },
        plots::Panel {
            title: format!(
                "{} torque at {:.2} rad/s mean",
                if d.shared_shaft {
                    "shaft (both legs)"
                } else {
                    "one leg's motor"
                },
                on.omega_rad_s
            ),
            y_desc: "torque (N m)".into(),
            band: None,
            thin: None,
            lines: torque
                .into_iter()
                .map(|(n, v)| (n.to_string(), v))
                .collect(),
        },
    ];
    let svg = plots::panels_chart(
        &format!("{title}: the crank's schedule over the gait cycle"),
        "gait cycle (%)",
        &panels,
        provenance,
    )
    .map_err(|reason| Error::Plot {
        name: "schedule.svg".into(),
        reason,
    })?;
    files.push(ResultFile::new("schedule.svg", svg));
    Ok(files)
}
