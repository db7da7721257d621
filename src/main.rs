//! The exosynth command line: parse, load, call the library, print, map errors to exit codes.

use clap::{Parser, Subcommand};
use exosynth::analysis::analyse_leg;
use exosynth::problem::{parse_leg_problem, read_text};
use exosynth::report::{self, Provenance};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The problem `cargo run --release` analyses when given no command.
const DEFAULT_PROBLEM: &str = "problems/paper-leg.toml";

#[derive(Parser)]
#[command(
    name = "exosynth",
    version,
    about = "Dimensional synthesis of a single-actuator leg exoskeleton (a 5-link, 7-joint \
             closed chain driven by one crank).",
    long_about = "Dimensional synthesis of a single-actuator leg exoskeleton: the closed 5-link, \
                  7-joint chain of \"Kinematics and Design of a New Leg Exoskeleton for Human \
                  Motion Assistance\", driven by one crank.\n\nWith no command it analyses \
                  problems/paper-leg.toml, the paper's published design.\n\nExit codes: 0 done, \
                  2 bad input (the message names the file, the key and the reason), 1 any other \
                  failure."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Simulate a leg design over a full crank turn in all four assembly modes.
    ///
    /// Prints a table per mode (hip and knee ranges, M's extent, the smallest transmission
    /// angle, full-turn assembly) and writes results/<name>/ for the chosen mode (the file's
    /// own modes, else the wearable one): curves.csv and SVG figures that redo the paper's
    /// Figs. 3, 4, 5 and 8.
    Analyse {
        /// The design file (TOML with the paper's joint pairs as keys, see README).
        file: PathBuf,
        /// Print the table as JSON instead.
        #[arg(long)]
        json: bool,
        /// Crank angles per turn.
        #[arg(long, default_value_t = 360, value_parser = clap::value_parser!(u32).range(8..=1_000_000))]
        samples: u32,
        /// Folder that receives results/<name>/ (the result folder itself is <out>/<name>).
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
}

fn analyse(file: &Path, json: bool, samples: usize, out: &Path) -> Result<(), exosynth::Error> {
    let text = read_text(file)?;
    let problem = parse_leg_problem(file, &text)?;
    let name = problem.name.clone();
    let analysis = analyse_leg(file, problem, samples)?;
    let command = format!(
        "exosynth analyse {} --samples {samples}",
        file.file_name()
            .map(|f| f.to_string_lossy())
            .unwrap_or_default()
    );
    let provenance = Provenance::new(command, text.as_bytes());
    let files = report::leg_result_files(&analysis, &provenance)?;
    let dir = out.join(&name);
    report::write_result_files(&dir, &files)?;
    if json {
        println!("{}", report::analysis_json(&analysis));
    } else {
        print!("{}", report::analysis_table(&analysis));
        println!("results: {}", dir.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Some(Command::Analyse {
            file,
            json,
            samples,
            out,
        }) => analyse(&file, json, samples as usize, &out),
        None => analyse(Path::new(DEFAULT_PROBLEM), false, 360, Path::new("results")),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let code = if e.is_bad_input() { 2 } else { 1 };
            eprintln!("error: {:#}", anyhow::Error::from(e));
            ExitCode::from(code)
        }
    }
}
