//! The command line's arguments: every command, its flags and its `--help`.

use clap::{Args, Parser, Subcommand, ValueEnum};
use exosynth::analysis::PatientOverrides;
use exosynth::gait::ThighReference;
use std::path::PathBuf;

/// The sweep `cargo run --release` runs when given no command.
pub(super) const DEFAULT_SWEEP: &str = "problems/default-sweep.toml";

#[derive(Parser)]
#[command(
    name = "exosynth",
    version,
    about = "Dimensional synthesis of a single-actuator leg exoskeleton (a 5-link, 7-joint \
             closed chain driven by one crank).",
    long_about = "Dimensional synthesis of a single-actuator leg exoskeleton: the closed 5-link, \
                  7-joint chain of \"Kinematics and Design of a New Leg Exoskeleton for Human \
                  Motion Assistance\", driven by one crank, and any other one-crank leg \
                  mechanism written as a topology file (problems/topologies/; `exosynth compare` \
                  weighs them against each other).\n\nWith no command it runs \
                  problems/default-sweep.toml: the paper's leg and a Stephenson six-bar leg, each \
                  synthesised for patients of 1500 to 1900 mm in steps of 100 mm.\n\n\
                  Exit codes: 0 done, 2 bad input (the message names the file, the key and the \
                  reason; nothing is written), 3 a sweep finished with failed jobs, 1 any other \
                  failure."
)]
pub(super) struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand)]
pub(super) enum Command {
    /// Simulate a design over a full crank turn in every assembly-mode combination of its
    /// dyads (four for the paper's leg), and fit it to a patient.
    ///
    /// Prints a table per mode (hip and knee ranges, M's extent, the smallest transmission
    /// angle, full-turn assembly; the wearable mode is marked) and writes results/<name>/ for
    /// the chosen mode (the file's own modes, else the wearable one): curves.csv and SVG
    /// figures that redo the paper's Figs. 3 and 4 (angles.svg), 5 (trace-xy.svg) and 8
    /// (mechanism.svg). With a patient (the file's [patient]
    /// section or the flags below) it adds the fit: path_rms_mm, path_max_mm, shape_mm, the
    /// ranges against the target's, hip_rms_deg, knee_rms_deg, min_transmission_deg,
    /// assembly_margin_mm, phase_offset_deg and direction, and draws fit-path.svg and
    /// fit-angles.svg.
    ///
    /// Forces and walking: the crank torque at constant speed (one crank and the shaft that
    /// drives both legs half a turn apart: peak, RMS, power, gravity and inertia parts, at the
    /// file's crank speed and at the patient's cadence) and two legs walking on the ground
    /// (stance and double-support shares, hip vertical excursion, step length, speed, swing
    /// clearance); torque columns in curves.csv, torque.svg, walking.svg and animation.svg.
    /// The mass model and the rest are the file's [dynamics] and [patient] mass_kg (docs/method.md,
    /// "Forces and walking").
    Analyse {
        /// The design file (TOML, see docs/formats.md): a design of any topology as `optimise`
        /// writes them (its patient or target points re-checked), or the paper leg's flat form
        /// of earlier versions (problems/paper-leg.toml).
        file: PathBuf,
        /// Print the table as JSON instead.
        #[arg(long)]
        json: bool,
        /// Crank angles per turn for the curves and the mode table.
        #[arg(long, default_value_t = 360, value_parser = clap::value_parser!(u32).range(8..=1_000_000))]
        samples: u32,
        /// Folder that receives the result folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        #[command(flatten)]
        patient: PatientArgs,
        /// Manufacturing tolerance: build the design this many times with uniform errors of
        /// +- this many mm on every length and pivot coordinate (the modules and settings
        /// as set), fit each to the patient, and report the path RMS distribution and the
        /// share that still assembles and meets the default constraints. Writes
        /// tolerance.csv and tolerance.svg.
        #[arg(long, value_name = "T")]
        tolerance_mm: Option<f64>,
        /// The angle error bound of the tolerance study, +- deg on every angle (default 0).
        #[arg(long, value_name = "A", requires = "tolerance_mm")]
        tolerance_deg: Option<f64>,
        /// Samples of the tolerance study.
        #[arg(long, default_value_t = 1000, value_parser = clap::value_parser!(u32).range(1..=1_000_000), requires = "tolerance_mm")]
        tolerance_samples: u32,
        /// Seed of the tolerance study.
        #[arg(long, default_value_t = 1, requires = "tolerance_mm")]
        tolerance_seed: u64,
    },
    /// Let a design walk on the ground: forward dynamics of the whole exoskeleton, as the
    /// paper's ADAMS model (its section 5 and Table 1).
    ///
    /// Two legs hang from one frame free in the plane (x, y, pitch); the motor holds the crank
    /// speed (or, with --motor-max-torque-nm, gives at most that and lets the crank lag); each
    /// foot is rigid with its tibia and touches the ground at heel and toe by the IMPACT law
    /// (1200 N/mm, exponent 1.2, damping 400 N s/mm in full at 0.1 mm) with Coulomb friction
    /// 0.4. Masses: steel bars of 0.78 kg/m (20 x 5 mm), the frame's own 2 kg at the hip, no
    /// wearer; a --ground file changes any of it (docs/formats.md, problems/ground-paper.toml).
    /// The walk starts with the right foot on the ground and the left in swing, settles for a
    /// turn, and is measured over the next ten: it FALLS if the frame pitches past 45 deg or
    /// a joint other than the ankle touches the ground, and WALKS if it advances on every
    /// measured turn. Prints the figures beside the kinematic walk's and writes
    /// results/<name>-walk/: walk.csv (time_s, the frame, the motor, each foot's normal and
    /// tangential ground force, hip and knee on the ground), walk.json, ground-forces.svg,
    /// motor.svg, frame.svg, angles.svg and walk-animation.svg (plays in a browser).
    Simulate(SimulateArgs),
    /// Search a synthesis problem's link lengths for the patient: a ranked list of designs.
    ///
    /// Runs many short differential-evolution restarts per assembly mode and crank direction
    /// (most of them for the most promising, on all cores, deterministic for a given seed),
    /// starting also from the problem's seed designs scaled to the patient, under the
    /// problem's constraints; re-checks the best designs with the full metrics, refines them
    /// by SQP, and writes results/<name>/: designs.csv (the top K
    /// distinct designs), design-<rank>.toml (each a file `analyse` accepts), manifest.json
    /// (version, problem sha256, seed, settings, evaluations, wall time, why each start
    /// stopped) and SVG plots of the best design and of convergence.
    ///
    /// Every topology is searched the same way (a problem without `topology` is the paper's
    /// leg, built in; `topology = "topologies/four-bar-leg.toml"` names another): with a
    /// [patient] (a leg) or a point [target] (the path-synthesis benchmarks,
    /// problems/fourbar-*.toml). designs.csv has the topology's own columns; the design files
    /// are self-contained (topology.toml and gait.csv copied beside them). A [search] table
    /// tunes the search (docs/formats.md); Ctrl-C stops it early and keeps what it found.
    Optimise {
        /// The synthesis problem (TOML, see problems/leg-synthesis.toml).
        file: PathBuf,
        /// Print the ranked summary as JSON.
        #[arg(long)]
        json: bool,
        /// Override the problem's seed.
        #[arg(long)]
        seed: Option<u64>,
        /// Override the problem's evaluation budget.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        evaluations: Option<u64>,
        /// Search without the problem's seed designs (`seed_designs`): what the search alone
        /// finds, as for a patient whose own gait is far from the seeds' normative one.
        #[arg(long)]
        no_seeds: bool,
        /// Folder that receives the result folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// The patient to design for, instead of the file's (any size flag replaces all of
        /// the file's sizes; the modules' ranges must hold the patient).
        #[command(flatten)]
        patient: PatientArgs,
    },
    /// Run a synthesis problem for many patients (and variants and seeds), overnight-safe.
    ///
    /// A variant's problem may name a topology file: the sweep then compares topologies
    /// patient by patient.
    ///
    /// Writes results/<sweep>/<patient>/<variant>/ for every job (as `optimise` does, each job
    /// committed atomically: a killed run leaves no half-written job), summary.csv with one row
    /// per job, SVG plots across sizes, and manifest.json (version, git commit, sha256 of every
    /// input, seeds, settings, threads, start and end time). Exit code 3 when some jobs failed
    /// (they are recorded with their reason and the sweep goes on).
    ///
    /// On a cluster, --slurm writes a Slurm job array instead of running (see --slurm), and
    /// `exosynth sweep status DIR` says which shards and jobs are done, failed or missing.
    #[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
    Sweep {
        #[command(subcommand)]
        action: Option<SweepAction>,
        /// The sweep file (TOML, see problems/default-sweep.toml).
        #[arg(required = true)]
        file: Option<PathBuf>,
        /// Keep the jobs already committed in the results folder and run the rest.
        #[arg(long)]
        resume: bool,
        /// With --resume: accept a folder made by a different sweep file.
        #[arg(long)]
        force: bool,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Folder that receives the sweep folder <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Run only the i-th of n deterministic slices of the jobs (job k is in slice
        /// k mod n + 1), for a cluster's job array; `exosynth merge` combines the slices.
        #[arg(long, value_name = "I/N", value_parser = parse_shard, conflicts_with = "slurm")]
        shard: Option<(usize, usize)>,
        /// Write a Slurm job array for the sweep instead of running it, into
        /// <out>/<name>/slurm/: array.sbatch (one shard per array task, each into its own
        /// folder <out>/<name>/shards/<i>/, requeueable, resuming), merge.sbatch (merge and
        /// verify into <out>/<name>/ once the array has ended, --dependency=afterany) and
        /// submit.sh. The binary, the sweep's files and <out> must be on a file system every
        /// node sees; each task checks that before it writes. Extra #SBATCH options go in
        /// the sweep file's [slurm] sbatch = ["--account=lab"].
        #[arg(long)]
        slurm: bool,
        /// With --slurm: array tasks (default: one per 10 jobs, at least 1).
        #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u64).range(1..))]
        shards: Option<u64>,
        /// With --slurm: the partition.
        #[arg(long, requires = "slurm")]
        partition: Option<String>,
        /// With --slurm: the time limit per task, as Slurm takes it (2:00:00).
        #[arg(long, requires = "slurm")]
        time: Option<String>,
        /// With --slurm: the memory per task (4G).
        #[arg(long, requires = "slurm")]
        mem: Option<String>,
        /// With --slurm: CPUs per task; each task's exosynth runs that many threads.
        #[arg(long, requires = "slurm", value_parser = clap::value_parser!(u32).range(1..))]
        cpus_per_task: Option<u32>,
        /// With --slurm: at most K tasks at once (the array's %K).
        #[arg(long, value_name = "K", requires = "slurm", value_parser = clap::value_parser!(u64).range(1..))]
        parallel: Option<u64>,
        /// With --slurm: submit the array and the merge (runs submit.sh) and print the job ids.
        #[arg(long, requires = "slurm")]
        submit: bool,
    },
    /// Design one frame of any topology for many patients: shared links; per patient the femur
    /// and tibia modules are set to the thigh and shank, and any adjustments the file declares
    /// by the topology's dimension names (a pivot sliding along its link, a telescoping link,
    /// a frame pivot in a slot) by an inner optimisation.
    ///
    /// Writes results/<name>/: device.toml (the shared dimensions and each adjustment's
    /// range), settings.csv (one row per patient: its weight, the module lengths and
    /// adjustments to set, the metrics, whether it is served), design-<patient>.toml (each a
    /// file `analyse` accepts), coverage.svg (path RMS, range errors and settings against
    /// height, with the thresholds) and manifest.json. Prints the share of the (weighted)
    /// patient range served. See problems/family-1500-1900-adjustable.toml for every key.
    Family {
        /// The family file (TOML, see problems/family-1500-1900.toml).
        file: PathBuf,
        /// Override the evaluation budget.
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        evaluations: Option<u64>,
        /// Folder that receives <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
        /// Find the fewest frame sizes (S/M/L...) that keep every patient within
        /// path_rms_threshold_mm: frames grow from the shortest patient while one device
        /// still serves them all, each try a full family search. Writes <out>/<name>-frames/.
        #[arg(long, conflicts_with = "plan")]
        frames: bool,
        /// Choose up to K adjustments besides the modules from the file's [plan] candidates,
        /// by forward selection: each step runs one family search per candidate left and
        /// keeps the best. Writes <out>/<name>-plan/: frontier.csv and frontier.svg (worst
        /// and mean path RMS and patients served against the number chosen), tries.csv (every
        /// search) and k0/, k1/, ... (each point's family, which `fit` takes).
        #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
        plan: Option<u64>,
    },
    /// Fit a new patient to a device that exists: a family's device.toml, the family's results
    /// folder, or a `family --frames` folder (each frame is tried and the best is chosen).
    ///
    /// Holds every shared dimension of the device fixed, sets the femur module AF to the
    /// patient's thigh and the tibia module FM to the shank, and sets the device's adjustments
    /// (AB or FG on their module, the crank pivot D on its slot) by the family's inner
    /// optimisation, under the constraints and path RMS threshold that device.toml records.
    /// Prints the settings to make with their ranges, the predicted metrics and whether the
    /// patient is served, and writes <out>/<device>-fit-<id>/: settings.csv (the family's
    /// columns), design-<id>.toml (a file `analyse` accepts), device.toml (the chosen frame's,
    /// copied), gait.csv (a patient's own gait), fit-path.svg, fit-angles.svg and
    /// manifest.json (every frame tried). `exosynth verify` re-checks the folder.
    ///
    /// A device of a topology file (its device.toml names topology.toml) has no adjustments:
    /// the femur and tibia modules, by the topology's names, are its only settings, and its
    /// patients are fitted on the family's gait (gait.csv beside device.toml, where it has
    /// one) unless --gait gives the patient's own. Nothing is searched, so --seed has no
    /// effect; the folder also holds topology.toml.
    ///
    /// A patient whose thigh or shank is outside the modules' ranges is refused (exit 2,
    /// naming the range). A patient who is fitted but not served still exits 0: the table
    /// and manifest.json say so.
    Fit {
        /// device.toml, a family's results folder, or a `family --frames` folder.
        device: std::path::PathBuf,
        /// The patient (at least --height-mm, or --thigh-mm and --shank-mm).
        #[command(flatten)]
        patient: PatientArgs,
        /// The patient's id, which names the result folder and the design file (default: from
        /// the sizes, such as h1725).
        #[arg(long)]
        id: Option<String>,
        /// Seed of the inner searches.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Fit the patient a crank schedule of this many harmonics too (0: constant speed).
        /// The drive then follows it; design-<id>.toml carries it in [schedule].
        #[arg(long, default_value_t = 0)]
        schedule_terms: i64,
        /// The schedule's speed ratio range LO,HI (crank speed over its mean), 0 < LO <= 1 <=
        /// HI.
        #[arg(long, value_delimiter = ',', num_args = 2, default_values_t = [0.5, 1.5])]
        speed_ratio: Vec<f64>,
        /// What turns the cranks: "shaft", one motor for both legs half a turn apart (even
        /// harmonics only, so both legs follow one schedule), or "per-leg", a motor each
        /// (every harmonic).
        #[arg(long, default_value = "shaft", value_parser = ["shaft", "per-leg"])]
        schedule_drive: String,
        /// Folder that receives <out>/<device>-fit-<id>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// Print nothing but errors.
        #[arg(long)]
        quiet: bool,
    },
    /// Combine the folders of a sweep's shards into the folder one run would have written.
    ///
    /// Refuses (exit code 4, nothing written) a set that misses a job, naming the missing
    /// shards and jobs; run them with --resume and merge again.
    Merge {
        /// The shard folders (each a results/<sweep> folder).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// The merged sweep folder to write.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
    },
    /// Re-evaluate every design in a results folder from its own files and check every
    /// metric to 1e-9 against designs.csv or a family's settings.csv (and a family's shared
    /// dimensions against device.toml); report mismatches and missing or extra design files.
    /// Exit code 1 if anything is found.
    Verify {
        /// A results folder (of `optimise` or `sweep`).
        dir: PathBuf,
    },
    /// Check a topology file (a one-crank mechanism as data, see
    /// problems/topologies/paper-second.toml) and print its joints, dimensions and roles.
    ///
    /// Refuses (exit 2, naming the file, the key and the line) a joint used before a step
    /// places it, a second crank, a mobility other than 1, a missing hip, knee or ankle, a hip
    /// that is not on the frame, and a femur or tibia module that is not the length between
    /// those joints.
    ///
    /// With an `[example]` design in the file it also writes <out>/<name>-topology/:
    /// mechanism.svg (the example at 8 crank angles, joints named, the ankle's path) and
    /// dimensions.csv.
    Topology {
        /// The topology file (TOML).
        file: PathBuf,
        /// Folder that receives <out>/<name>-topology.
        #[arg(long, default_value = "results")]
        out: PathBuf,
    },
    /// Compare topologies: run each listed mechanism problem for every patient height and
    /// seed by the same search and the same rules, and say which comes closest to the
    /// patient's walking.
    ///
    /// Writes results/<name>/: compare.csv (one row per run: topology, links, joints,
    /// height, seed, feasibility, path RMS, ranges, transmission), compare.svg (path RMS
    /// against height, per topology: every seed and the median), summary.md (the table it
    /// prints: feasible runs and best / median / worst path RMS over the seeds) and
    /// manifest.json (hashes, threads and each run's time).
    Compare {
        /// The compare file (TOML, see problems/compare-topologies.toml).
        file: PathBuf,
        /// Search without the problems' seed designs (`seed_designs`): what the search alone
        /// finds, as for a patient whose own gait is far from the seeds' normative one.
        #[arg(long)]
        no_seeds: bool,
        /// Folder that receives <out>/<name>.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// No progress bar and no table.
        #[arg(long)]
        quiet: bool,
    },
    /// The trade-off between path RMS and motor size: search a leg problem (any topology)
    /// without a torque limit, then under ever lower limits on the peak torque of
    /// the shaft that drives both legs (`max_peak_torque_nm`, at the file's crank speed), and
    /// keep the non-dominated designs.
    ///
    /// Without --levels the limits are 0.9, 0.8, ... 0.4 times the unconstrained optimum's
    /// peak torque. Writes results/<name>-pareto/: pareto.csv (each search: limit, path RMS,
    /// peak and RMS shaft torque, peak power, one crank's peak, hip excursion), pareto-<k>.toml
    /// for each design on the front (`exosynth analyse` re-checks it, forces included),
    /// pareto.svg (the front), summary.md (the table it prints) and manifest.json.
    Pareto {
        /// The problem file (TOML; it must name a topology and a patient).
        file: PathBuf,
        /// Torque limits to search under, N m, comma-separated (each > 0).
        #[arg(long, value_delimiter = ',', value_parser = positive_nm)]
        levels: Option<Vec<f64>>,
        /// Override the file's seed.
        #[arg(long, conflicts_with = "seeds")]
        seed: Option<u64>,
        /// Search every point with each of these seeds and keep the best (a torque limit makes
        /// one search far less reliable than the unconstrained one), comma-separated.
        #[arg(long, value_delimiter = ',')]
        seeds: Option<Vec<u64>>,
        /// Override the file's evaluation budget (per search).
        #[arg(long)]
        evaluations: Option<u64>,
        /// Folder that receives <out>/<name>-pareto.
        #[arg(long, default_value = "results")]
        out: PathBuf,
        /// No progress bar and no table.
        #[arg(long)]
        quiet: bool,
    },
    /// Gait data: turn recordings into gait tables.
    Gait {
        #[command(subcommand)]
        command: GaitCommand,
    },
}

#[derive(Subcommand)]
pub(super) enum SweepAction {
    /// Which shards and jobs of a sweep folder are done, failed or missing: of each array
    /// task's folder under DIR/shards/ (a --slurm run), else of DIR's own run. Exit code 4
    /// while a job is missing.
    Status {
        /// The sweep folder (<out>/<name>).
        dir: PathBuf,
    },
}

#[derive(Subcommand)]
pub(super) enum GaitCommand {
    /// Average a raw recording of many strides into a mean cycle with an SD band.
    ///
    /// The recording is a CSV time series with columns time_s, hip_deg and knee_deg (blank or
    /// NaN cells are missing samples). Cycles are detected from the hip, each is normalised to
    /// 0-100 %, and their mean and SD are written as a gait table that `analyse --gait`
    /// accepts, with an SVG of every cycle and the mean beside it (MEAN.svg).
    Average {
        /// The recording.
        recording: PathBuf,
        /// The gait table to write.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Samples per cycle in the table (phases k/N, 0 to (N-1)/N).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(8..=10_000))]
        samples: u32,
    },
    /// Import a patient's gait-lab files into one gait table: C3D trials (Vicon Nexus,
    /// Plug-in Gait) and OpenSim motion files (.mot, .sto); the cycles of all files are pooled.
    ///
    /// C3D: the side's HipAngles, KneeAngles and PelvisAngles (first component; other names
    /// by --angle-labels), cycles cut at its "Foot Strike" events (from the EVENT parameter
    /// group, else the header's slots); the joint centres FEP, FEO and TIO give the thigh and
    /// shank (median over frames), written with PROCESSING:Height (and Bodymass) to
    /// MEAN.patient.toml. Refused (exit 2): foot strikes that are not gait cycles (fewer
    /// than two, repeated, a stride outside 0.5-5 s); a stride whose hip or knee has a gap
    /// over 5 % of it is dropped, and none left is refused. See docs/gait-lab.md. OpenSim: time, hip_flexion_<side> and knee_angle_<side> (and
    /// pelvis_tilt, counted posterior-positive by OpenSim, which becomes the anterior
    /// pelvic_tilt_deg); inDegrees=yes|no gives the unit; the knee's sign differs between
    /// models (gait2392 flexion negative, Rajagopal positive) and is found from the data
    /// unless --knee-sign says. A file without events is cut as `gait average` cuts (where the
    /// hip rises through its mean), and the output says so. Writes MEAN.csv and MEAN.svg
    /// (every cycle and the mean).
    Import {
        /// The lab files of one patient (.c3d, .mot, .sto): their cycles are pooled.
        #[arg(required = true, num_args = 1..)]
        files: Vec<PathBuf>,
        /// The gait table to write.
        #[arg(short = 'o', long = "output")]
        output: PathBuf,
        /// Which leg.
        #[arg(long, value_enum, default_value = "right")]
        side: SideArg,
        /// How the file counts knee flexion.
        #[arg(long, value_enum, default_value = "detect")]
        knee_sign: KneeSignArg,
        /// The C3D point labels of the hip, knee and (optionally) pelvis angles, `{S}` for
        /// the side's L or R: for model outputs named otherwise than Plug-in Gait's
        /// {S}HipAngles, {S}KneeAngles, {S}PelvisAngles, e.g. '{S}HipAnglesV,{S}KneeAnglesV,{S}PelvisAnglesV'.
        /// Given two, no pelvis is read; given three, the pelvis must be there.
        #[arg(long, value_name = "HIP,KNEE[,PELVIS]", value_parser = angle_labels)]
        angle_labels: Option<exosynth::gait::c3d::AngleLabels>,
        /// Samples per cycle in the table (phases k/N, 0 to (N-1)/N).
        #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u32).range(8..=10_000))]
        samples: u32,
    },
}

/// `--side`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub(super) enum SideArg {
    /// The left leg's coordinates (`_l`).
    Left,
    /// The right leg's coordinates (`_r`).
    Right,
}

/// `--knee-sign`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub(super) enum KneeSignArg {
    /// Found from the data (the sign with the larger excursion is flexion).
    Detect,
    /// Flexion positive (Rajagopal).
    Positive,
    /// Flexion negative (gait2392).
    Negative,
}

/// `simulate`'s arguments (see [`Command::Simulate`]).
#[derive(Args)]
pub(super) struct SimulateArgs {
    /// The design file (as `analyse` takes it).
    pub(super) file: PathBuf,
    /// The ground, feet, masses and time (a TOML file with a [ground] table).
    #[arg(long, value_name = "FILE")]
    pub(super) ground: Option<PathBuf>,
    /// Crank turns to measure (after the settling turn).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub(super) turns: Option<u32>,
    /// Crank speed, rad/s (default: the design's).
    #[arg(long, value_name = "W")]
    pub(super) omega_rad_s: Option<f64>,
    /// The motor's torque limit on the shaft, N m: the crank becomes free when it is
    /// reached.
    #[arg(long, value_name = "T")]
    pub(super) motor_max_torque_nm: Option<f64>,
    /// Carry the wearer's thigh, shank and foot (the design's [dynamics] mass_kg).
    #[arg(long)]
    pub(super) wearer: bool,
    /// Hold the frame level (as the wearer's trunk or a harness would) instead of letting
    /// it pitch; the holding torque is reported. Writes <out>/<name>-walk-held.
    #[arg(long)]
    pub(super) pitch_held: bool,
    /// Print the figures as JSON instead.
    #[arg(long)]
    pub(super) json: bool,
    /// Folder that receives <out>/<name>-walk.
    #[arg(long, default_value = "results")]
    pub(super) out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub(super) quiet: bool,
    #[command(flatten)]
    pub(super) patient: PatientArgs,
}

#[derive(Args)]
pub(super) struct PatientArgs {
    /// Patient height in mm (thigh = 0.245 H, shank = 0.246 H). Any size flag replaces all
    /// of the file's patient sizes.
    #[arg(long, value_name = "H")]
    height_mm: Option<f64>,
    /// Measured thigh (hip joint to knee joint), mm.
    #[arg(long, value_name = "T")]
    thigh_mm: Option<f64>,
    /// Measured shank (knee joint to ankle joint), mm.
    #[arg(long, value_name = "S")]
    shank_mm: Option<f64>,
    /// The patient's gait table (CSV; see problems/gait/README.md), or gait-lab files of one
    /// patient (.c3d, .mot, .sto; repeat the flag to pool several trials, and give --side).
    /// Default: the file's, else the built-in normative table.
    #[arg(long, value_name = "FILE")]
    gait: Vec<PathBuf>,
    /// The leg of the --gait lab files.
    #[arg(long, value_enum)]
    side: Option<SideArg>,
    /// The C3D point labels of the --gait lab files' angles, `{S}` for L or R (as `gait
    /// import --angle-labels`).
    #[arg(long, value_name = "HIP,KNEE[,PELVIS]", value_parser = angle_labels)]
    angle_labels: Option<exosynth::gait::c3d::AngleLabels>,
    /// What the table's hip flexion is measured against; "vertical" subtracts the table's
    /// pelvic tilt.
    #[arg(long, value_enum)]
    thigh_reference: Option<Reference>,
}

#[derive(Clone, Copy, ValueEnum)]
pub(super) enum Reference {
    Pelvis,
    Vertical,
}

impl PatientArgs {
    pub(super) fn overrides(&self) -> PatientOverrides {
        PatientOverrides {
            height_mm: self.height_mm,
            thigh_mm: self.thigh_mm,
            shank_mm: self.shank_mm,
            gait: self.gait.clone(),
            side: self.side.map(|s| match s {
                SideArg::Left => exosynth::gait::opensim::Side::Left,
                SideArg::Right => exosynth::gait::opensim::Side::Right,
            }),
            angle_labels: self.angle_labels.clone(),
            reference: self.thigh_reference.map(|r| match r {
                Reference::Pelvis => ThighReference::Pelvis,
                Reference::Vertical => ThighReference::Vertical,
            }),
        }
    }
}

/// Parses `--angle-labels`.
fn angle_labels(s: &str) -> Result<exosynth::gait::c3d::AngleLabels, String> {
    exosynth::gait::c3d::AngleLabels::parse(s)
}

/// Parses `--shard i/n` (1 <= i <= n).
fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or("write it as i/n, for example 2/3")?;
    let (i, n): (usize, usize) = (
        i.trim()
            .parse()
            .map_err(|_| format!("{i:?} is not a whole number"))?,
        n.trim()
            .parse()
            .map_err(|_| format!("{n:?} is not a whole number"))?,
    );
    if n == 0 || i == 0 || i > n {
        return Err(format!("needs 1 <= i <= n, got {i}/{n}"));
    }
    Ok((i, n))
}

/// A torque limit: a finite number > 0 (N m).
fn positive_nm(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!(
            "a torque limit is a finite number > 0 (N m), got {v}"
        )),
        Err(e) => Err(format!("not a number ({e})")),
    }
}
