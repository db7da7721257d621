//! `simulate`: a design walking on the ground.

use super::args::SimulateArgs;
use super::{file_name, patient_flags, progress, stdout_closed};
use exosynth::Error;
use exosynth::dynamics::Drive;
use exosynth::dynamics::ground::{GroundError, KinematicWalk, Pitch, held_torque, simulate};
use exosynth::problem::{ProblemError, check_ground, parse_ground, read_text};
use exosynth::report::{self, LegJoints, Provenance};
use exosynth::store::write_files;
use std::path::Path;

/// `simulate`: the ground (the file's, with the command line's changes), the design's walk,
/// its files and its table.
pub(super) fn simulate_command(args: &SimulateArgs) -> Result<(), Error> {
    let (file, ground, overrides) = (args.file.as_path(), args.ground.as_deref(), args);
    let (json, out, quiet, patient) = (args.json, args.out.as_path(), args.quiet, &args.patient);
    for (flag, v) in [
        ("--omega-rad-s", overrides.omega_rad_s),
        ("--motor-max-torque-nm", overrides.motor_max_torque_nm),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            return Err(ProblemError::new(
                "command line",
                None,
                Some(flag),
                format!("must be a number > 0, got {v}"),
            )
            .into());
        }
    }
    let (mut spec, ground_text) = match ground {
        Some(g) => {
            let text = read_text(g)?;
            (parse_ground(g, &text)?, text)
        }
        None => (Default::default(), String::new()),
    };
    if let Some(t) = overrides.turns {
        spec.turns = t;
    }
    if overrides.omega_rad_s.is_some() {
        spec.omega_rad_s = overrides.omega_rad_s;
    }
    if overrides.motor_max_torque_nm.is_some() {
        spec.motor_max_torque_nm = overrides.motor_max_torque_nm;
    }
    spec.wearer |= overrides.wearer;
    if overrides.pitch_held {
        spec.pitch = Pitch::Held;
    }
    check_ground(
        ground.unwrap_or(Path::new("command line")),
        &ground_text,
        &spec,
    )?;
    let text = read_text(file)?;
    let design = exosynth::problem::parse_design(file, &text)?;
    let name = design.name.clone();
    let patient_overrides = patient.overrides();
    let analysis = exosynth::analysis::analyse(design, 360, &patient_overrides)?;
    let mechanism = &analysis.design.mechanism;
    let Some(at) = mechanism.topology.aligned() else {
        return Err(ProblemError::new(
            file,
            None,
            Some("topology"),
            "simulate walks a leg: the topology names no hip, knee and ankle",
        )
        .into());
    };
    let linkage = mechanism.linkage().map_err(|e| {
        ProblemError::new(
            file,
            None,
            Some("values"),
            format!("not a valid linkage: {e}"),
        )
    })?;
    let drive = Drive {
        forward: mechanism.forward,
        omega_rad_s: mechanism.omega_rad_s,
        direction: analysis
            .patient
            .as_ref()
            .map_or(1, |p| p.fit.metrics.direction),
    };
    let refuse = |e: GroundError| -> Error {
        match e {
            GroundError::Spec(key, reason) => {
                ProblemError::new(file, None, Some(&format!("ground.{key}")), reason).into()
            }
            GroundError::Assembly(_) => {
                ProblemError::new(file, None, Some("values"), e.to_string()).into()
            }
            GroundError::Foot => {
                ProblemError::new(file, None, Some("topology"), e.to_string()).into()
            }
            GroundError::Integration { .. } => Error::Solver(e.to_string()),
        }
    };
    let total = u64::from(spec.settle_turns + spec.turns);
    let bar = progress::shown(quiet).then(|| {
        progress::progress_bar(
            total,
            "{spinner} walking on the ground [{bar:40}] {pos}/{len} crank turns, ETA {eta}",
        )
    });
    let sim = simulate(
        &linkage,
        at,
        drive,
        &analysis.design.dynamics,
        &spec,
        &mut |k| {
            if let Some(b) = &bar {
                b.set_position(u64::from(k));
            }
        },
    )
    .map_err(refuse)?;
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let held =
        held_torque(&linkage, at, drive, &analysis.design.dynamics, &spec, 360).map_err(refuse)?;
    let walking = analysis.forces.as_ref().and_then(|f| f.walking.as_ref());
    let kin = KinematicWalk::new(walking, &held, sim.omega_rad_s);
    let mut line = format!("exosynth simulate {}", file_name(file));
    if let Some(g) = ground {
        line.push_str(&format!(" --ground {}", file_name(g)));
    }
    if let Some(t) = overrides.turns {
        line.push_str(&format!(" --turns {t}"));
    }
    if let Some(w) = overrides.omega_rad_s {
        line.push_str(&format!(" --omega-rad-s {w}"));
    }
    if let Some(t) = overrides.motor_max_torque_nm {
        line.push_str(&format!(" --motor-max-torque-nm {t}"));
    }
    if overrides.wearer {
        line.push_str(" --wearer");
    }
    if overrides.pitch_held {
        line.push_str(" --pitch-held");
    }
    line.push_str(&patient_flags(&patient_overrides));
    let provenance = Provenance::new(line, format!("{text}{ground_text}").as_bytes());
    let legs = LegJoints {
        hip: at.hip,
        knee: at.knee,
        ankle: at.ankle,
    };
    let files = report::simulation_files(&name, &sim, &kin, legs, &provenance)?;
    let suffix = if spec.pitch == Pitch::Held {
        "-walk-held"
    } else {
        "-walk"
    };
    let dir = out.join(format!("{name}{suffix}"));
    write_files(&dir, &files)?;
    if json {
        say!("{}", report::simulation_json(&sim, &kin));
    } else {
        say_raw!("{}", report::simulation_table(&name, &sim, &kin));
        say!("results: {}", dir.display());
    }
    Ok(())
}
