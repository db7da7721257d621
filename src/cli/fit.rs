//! `exosynth fit`: one new patient on a device that exists (a family's device.toml, its
//! folder, or a `--frames` folder).

use super::{patient_flags, stdout_closed};
use exosynth::Error;
use exosynth::analysis::PatientOverrides;
use exosynth::problem::read_devices;
use exosynth::problem::{ProblemError, SweepPatient};
use exosynth::report::{self, Provenance, tables};
use exosynth::store::write_files;
use std::path::Path;
use std::time::Instant;

/// The patient's id when none is given: its height, else its segments.
fn default_id(o: &PatientOverrides) -> String {
    let mut parts = Vec::new();
    if let Some(h) = o.height_mm {
        parts.push(format!("h{h}"));
    }
    if let Some(t) = o.thigh_mm {
        parts.push(format!("t{t}"));
    }
    if let Some(s) = o.shank_mm {
        parts.push(format!("s{s}"));
    }
    parts.join("-")
}

pub(super) fn fit_command(
    device: &Path,
    overrides: &PatientOverrides,
    id: Option<&str>,
    seed: u64,
    (terms, speed_ratio, drive): (i64, &[f64], &str),
    out: &Path,
    quiet: bool,
) -> Result<(), Error> {
    let started = Instant::now();
    let flag =
        |key: &str, reason: String| ProblemError::new("command line", None, Some(key), reason);
    let schedule = exosynth::gait::CrankScheduleSpec {
        terms: exosynth::gait::CrankScheduleSpec::terms_from(terms)
            .map_err(|r| flag("--schedule-terms", r))?,
        speed_ratio: match speed_ratio {
            [lo, hi] => {
                exosynth::gait::CrankScheduleSpec::check_speed_ratio(*lo, *hi)
                    .map_err(|r| flag("--speed-ratio", r))?;
                (*lo, *hi)
            }
            _ => return Err(flag("--speed-ratio", "two numbers LO,HI".into()).into()),
        },
        drive: if drive == "per-leg" {
            exosynth::gait::ScheduleDrive::PerLeg
        } else {
            exosynth::gait::ScheduleDrive::Shaft
        },
    };
    let mut spec = overrides.apply(None)?.ok_or_else(|| {
        ProblemError::new(
            "command line",
            None,
            Some("--height-mm"),
            "fit needs the patient: give --height-mm, or --thigh-mm and --shank-mm",
        )
    })?;
    let given = id.is_some();
    let id = id.map_or_else(|| default_id(overrides), str::to_string);
    if !exosynth::problem::valid_folder_name(&id) {
        return Err(ProblemError::new(
            "command line",
            None,
            Some("--id"),
            format!(
                "{id:?}: an id is letters, digits, '-', '_' and '.', and does not start with '.'"
            ),
        )
        .into());
    }
    let who = SweepPatient {
        id: id.clone(),
        height_mm: spec.height_mm,
        thigh_mm: spec.thigh_mm,
        shank_mm: spec.shank_mm,
        gait: None,
    };
    let mut command = format!("exosynth fit {}", device.display());
    command.push_str(&patient_flags(overrides));
    let mut frames = read_devices(device)?;
    for f in &mut frames {
        f.device.set_schedule(schedule);
    }
    // the device's gait and thigh reference unless the flags say otherwise
    if overrides.gait.is_empty() {
        spec.gait = frames[0].device.gait.clone();
    }
    if overrides.reference.is_none() {
        spec.reference = frames[0].device.reference;
    }
    let choice = exosynth::optimise::fit_frames(&frames, &who, &spec, seed)?;
    let chosen = frames
        .iter()
        .find(|f| f.label == choice.best().frame)
        .unwrap_or(&frames[0]);
    let bytes = exosynth::store::read(&chosen.device.file)?;
    if seed != 1 {
        command.push_str(&format!(" --seed {seed}"));
    }
    if given {
        command.push_str(&format!(" --id {id}"));
    }
    if schedule.is_scheduled() {
        let (lo, hi) = schedule.speed_ratio;
        command.push_str(&format!(
            " --schedule-terms {} --speed-ratio {lo},{hi} --schedule-drive {}",
            schedule.terms,
            schedule.drive.as_str()
        ));
    }
    let provenance = Provenance::new(command, &bytes);
    let files = report::fit_files(
        &frames,
        &choice,
        &spec,
        seed,
        &bytes,
        &provenance,
        started.elapsed().as_secs_f64(),
    )?;
    let dir = out.join(format!("{}-fit-{id}", chosen.device.name));
    write_files(&dir, &files)?;
    if !quiet {
        say_raw!("{}", tables::fit_table(&frames, &choice, &dir));
    }
    Ok(())
}
