//! The gait commands: `gait average` (a recording) and `gait import` (a patient's gait-lab
//! files), both written as a gait table with its plot.

use super::args;
use super::{file_name, stdout_closed};
use exosynth::Error;
use exosynth::gait::recording::{Recording, average};
use exosynth::problem::read_text;
use exosynth::report::{self, Provenance};
use exosynth::store::write_atomic;
use std::path::Path;

pub(super) fn gait_average(recording: &Path, output: &Path, samples: usize) -> Result<(), Error> {
    let text = read_text(recording)?;
    let rec = Recording::parse(recording, &text)?;
    let command = format!(
        "exosynth gait average {} -o {} --samples {samples}",
        file_name(recording),
        file_name(output)
    );
    write_average(&rec, text.as_bytes(), command, output, samples)
}

/// Averages a recording (cut where its hip rises through its mean) and writes the table and
/// its plot; says how many strides it used.
fn write_average(
    rec: &Recording,
    text: &[u8],
    command: String,
    output: &Path,
    samples: usize,
) -> Result<(), Error> {
    write_averaged(&average(rec, samples)?, text, command, output)
}

/// Writes an averaged cycle and its plot; says which strides it used and which it dropped.
fn write_averaged(
    avg: &exosynth::gait::recording::AveragedGait,
    source: &[u8],
    command: String,
    output: &Path,
) -> Result<(), Error> {
    let (csv, svg) = report::gait_average_files(avg, &Provenance::new(command, source))?;
    let plot = output.with_extension("svg");
    write_atomic(output, csv.as_bytes())?;
    write_atomic(&plot, svg.as_bytes())?;
    for d in &avg.dropped {
        say!(
            "dropped the cycle from {:.3} s ({:.3} s): {}",
            d.start_s,
            d.duration_s,
            d.reason
        );
    }
    say!(
        "averaged {} strides ({} dropped) into {} and {}",
        avg.strides.len(),
        avg.dropped.len(),
        output.display(),
        plot.display()
    );
    Ok(())
}

/// `gait import`: a patient's lab files into one gait table, and a patient file where the
/// C3D files give the segments.
pub(super) fn gait_import(
    files: &[std::path::PathBuf],
    output: &Path,
    side: args::SideArg,
    knee_sign: args::KneeSignArg,
    labels: Option<exosynth::gait::c3d::AngleLabels>,
    samples: usize,
) -> Result<(), Error> {
    use exosynth::gait::opensim::{KneeSign, Side};
    let (side, side_name) = match side {
        args::SideArg::Left => (Side::Left, "left"),
        args::SideArg::Right => (Side::Right, "right"),
    };
    let (knee, knee_name) = match knee_sign {
        args::KneeSignArg::Detect => (KneeSign::Detect, "detect"),
        args::KneeSignArg::Positive => (KneeSign::FlexionPositive, "positive"),
        args::KneeSignArg::Negative => (KneeSign::FlexionNegative, "negative"),
    };
    exosynth::gait::lab::only_lab_files(files)?;
    let options = exosynth::gait::lab::LabOptions {
        side,
        knee,
        labels: labels.clone().unwrap_or_default(),
        samples,
    };
    let lab = exosynth::gait::lab::import_lab(files, &options)?;
    for n in &lab.notes {
        say!("{n}");
    }
    let names: Vec<String> = files.iter().map(|f| file_name(f)).collect();
    let command = format!(
        "exosynth gait import {} -o {} --side {side_name} --knee-sign {knee_name}{} --samples {samples}",
        names.join(" "),
        file_name(output),
        labels.map_or(String::new(), |l| format!(
            " --angle-labels '{}'",
            l.template()
        ))
    );
    // the provenance hashes every input file, in order
    let mut source = Vec::new();
    for f in files {
        source.extend(exosynth::store::read(f)?);
    }
    write_averaged(&lab.averaged, &source, command.clone(), output)?;
    if let Some((thigh, shank)) = lab.segments_mm {
        let patient = output.with_extension("patient.toml");
        let mut text = format!(
            "# {}\n# the patient measured in {}: joint centres FEP-FEO (thigh) and FEO-TIO (shank), median over frames\n[patient]\nthigh_mm = {thigh:.1}\nshank_mm = {shank:.1}\n",
            Provenance::new(command, &source).line(),
            names.join(", ")
        );
        if let Some(h) = lab.height_mm {
            text.push_str(&format!("height_mm = {h:.1}   # PROCESSING:Height\n"));
        }
        if let Some(m) = lab.mass_kg {
            text.push_str(&format!(
                "# mass_kg = {m:.1}   # PROCESSING:Bodymass: for forces (design files and topology problems)\n"
            ));
        }
        text.push_str(&format!("gait = \"{}\"\n", file_name(output)));
        write_atomic(&patient, text.as_bytes())?;
        say!(
            "thigh {thigh:.1} mm, shank {shank:.1} mm (joint centres){}{}; patient file {}",
            lab.height_mm
                .map_or(String::new(), |h| format!(", height {h:.0} mm")),
            lab.mass_kg
                .map_or(String::new(), |m| format!(", body mass {m:.1} kg")),
            patient.display()
        );
    }
    Ok(())
}
