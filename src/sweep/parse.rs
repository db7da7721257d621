//! Reading a sweep file: the problem, the patients, the variants and the seeds, every file it
//! names checked before any job runs.

use crate::problem::cohort::{RawPatients, patients_of};
use crate::problem::{
    Goal, Problem, ProblemError, SweepPatient, line_of, parse_problem, read_text, toml_error,
};
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// One variant: a problem, possibly with constraints changed.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// The variant's name (a folder name).
    pub name: String,
    /// Its problem as parsed (patient to be replaced per job).
    pub problem: Problem,
    /// The problem file, for the manifest.
    pub problem_file: PathBuf,
}

/// A validated sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// The sweep's name; results go to results/<name>/.
    pub name: String,
    /// The patients, in order.
    pub patients: Vec<SweepPatient>,
    /// The variants, in order.
    pub variants: Vec<Variant>,
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Every input file (sweep, problems, patient list, gait tables), for hashing.
    pub inputs: Vec<PathBuf>,
    /// Extra `#SBATCH` options for `sweep --slurm` (`[slurm] sbatch = ["--account=lab"]`).
    pub slurm_sbatch: Vec<String>,
}

/// One job: a patient, a variant and a seed.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// Index in the sweep's job order.
    pub index: usize,
    /// The patient.
    pub patient: SweepPatient,
    /// Index of the variant.
    pub variant: usize,
    /// The seed.
    pub seed: u64,
}

impl Sweep {
    /// Every job, patients outermost, then variants, then seeds: a fixed order, whatever
    /// finishes first.
    ///
    /// ```
    /// let f = std::path::Path::new("problems/default-sweep.toml");
    /// let s = exosynth::sweep::parse_sweep(f, &std::fs::read_to_string(f).unwrap()).unwrap();
    /// assert_eq!(s.jobs().len(), 5 * 2 * 1); // patients x variants x seeds
    /// assert_eq!(s.jobs()[9].patient.id, "h1900");
    /// assert_eq!(s.jobs()[9].variant, 1);
    /// ```
    pub fn jobs(&self) -> Vec<Job> {
        let mut out = Vec::new();
        for p in &self.patients {
            for v in 0..self.variants.len() {
                for &seed in &self.seeds {
                    out.push(Job {
                        index: out.len(),
                        patient: p.clone(),
                        variant: v,
                        seed,
                    });
                }
            }
        }
        out
    }

    /// The folder of a job, relative to the sweep's results folder.
    pub fn job_dir(&self, job: &Job) -> PathBuf {
        let v = &self.variants[job.variant].name;
        let leaf = if self.seeds.len() > 1 {
            format!("{v}-seed{}", job.seed)
        } else {
            v.clone()
        };
        PathBuf::from(&job.patient.id).join(leaf)
    }

    /// The problem of a job: the variant's, for this patient and seed.
    pub fn job_problem(&self, job: &Job) -> Problem {
        let mut p = self.variants[job.variant].problem.clone();
        if let Some(patient) = p.patient_mut() {
            patient.height_mm = job.patient.height_mm;
            patient.thigh_mm = job.patient.thigh_mm;
            patient.shank_mm = job.patient.shank_mm;
            if let Some(g) = &job.patient.gait {
                patient.gait = g.clone();
            }
        }
        p.budget.seed = job.seed;
        p.name = format!("{}-{}", job.patient.id, self.variants[job.variant].name);
        p
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    name: Option<Spanned<String>>,
    description: Option<String>,
    problem: Spanned<String>,
    seeds: Option<Spanned<Vec<i64>>>,
    evaluations: Option<Spanned<i64>>,
    patients: RawPatients,
    variants: Option<Vec<RawVariant>>,
    slurm: Option<RawSlurm>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSlurm {
    sbatch: Option<Spanned<Vec<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVariant {
    name: Spanned<String>,
    problem: Option<Spanned<String>>,
    min_transmission_deg: Option<f64>,
    rom_tolerance_deg: Option<f64>,
}

fn valid_name(s: &str) -> bool {
    crate::problem::valid_folder_name(s)
}

/// Parses and validates a sweep file and everything it names, before any job runs.
pub fn parse_sweep(file: &Path, text: &str) -> Result<Sweep, ProblemError> {
    let raw: RawSweep = toml::from_str(text).map_err(|e| toml_error(file, text, &e))?;
    let _ = raw.description;
    let dir = file.parent().unwrap_or(Path::new("")).to_path_buf();
    let at = |s: std::ops::Range<usize>| Some(line_of(text, s.start));
    let mut inputs = vec![file.to_path_buf()];
    let load = |rel: &Spanned<String>,
                inputs: &mut Vec<PathBuf>|
     -> Result<(Problem, PathBuf), ProblemError> {
        let path = dir.join(rel.get_ref());
        let t = read_text(&path).map_err(|e| ProblemError {
            line: at(rel.span()),
            ..e
        })?;
        inputs.push(path.clone());
        let problem = parse_problem(&path, &t)?;
        if !matches!(problem.goal, Goal::Leg { .. }) {
            return Err(ProblemError::new(
                file,
                at(rel.span()),
                Some("problem"),
                format!(
                    "{} has a point target: a sweep is over patients",
                    rel.get_ref()
                ),
            ));
        }
        // the topology file (unless built in) and the seed designs are inputs too: a changed
        // file changes the results
        if let Some(topology) = toml_topology(&t).filter(|n| n.ends_with(".toml")) {
            let topology = path.parent().unwrap_or(Path::new("")).join(topology);
            if !inputs.contains(&topology) {
                inputs.push(topology);
            }
        }
        if let Some(s) = &problem.seed_designs
            && !inputs.contains(&s.file)
        {
            inputs.push(s.file.clone());
        }
        Ok((problem, path))
    };
    let (base, base_file) = load(&raw.problem, &mut inputs)?;
    let evaluations = match &raw.evaluations {
        None => None,
        Some(e) if *e.get_ref() > 0 => Some(*e.get_ref() as u64),
        Some(e) => {
            return Err(ProblemError::new(
                file,
                at(e.span()),
                Some("evaluations"),
                "must be a whole number > 0",
            ));
        }
    };
    let mut variants = Vec::new();
    let raw_variants = raw.variants.unwrap_or_default();
    if raw_variants.is_empty() {
        variants.push(Variant {
            name: "base".into(),
            problem: base.clone(),
            problem_file: base_file.clone(),
        });
    }
    let mut names = BTreeSet::new();
    for v in &raw_variants {
        let name = v.name.get_ref().clone();
        if crate::store::CLUSTER_FOLDERS.contains(&name.as_str()) {
            return Err(ProblemError::new(
                file,
                at(v.name.span()),
                Some("variants.name"),
                format!("{name:?} is the name of a cluster run's folder; choose another"),
            ));
        }
        if !valid_name(&name) || !names.insert(name.clone()) {
            return Err(ProblemError::new(
                file,
                at(v.name.span()),
                Some("variants.name"),
                format!("a variant needs a unique folder name, got {name:?}"),
            ));
        }
        let (mut problem, problem_file) = match &v.problem {
            Some(p) => load(p, &mut inputs)?,
            None => (base.clone(), base_file.clone()),
        };
        if let Some(c) = problem.constraints_mut() {
            if let Some(t) = v.min_transmission_deg {
                c.min_transmission_deg = t;
            }
            if let Some(t) = v.rom_tolerance_deg {
                c.rom_tolerance_deg = t;
            }
        }
        variants.push(Variant {
            name,
            problem,
            problem_file,
        });
    }
    for v in &mut variants {
        if let Some(e) = evaluations {
            v.problem.budget.evaluations = e;
        }
    }
    let patients = patients_of(file, text, &raw.patients, &dir, &mut inputs)?;
    if let Some(p) = patients
        .iter()
        .find(|p| crate::store::CLUSTER_FOLDERS.contains(&p.id.as_str()))
    {
        return Err(ProblemError::new(
            file,
            None,
            Some("patients"),
            format!(
                "a patient's id {:?} is the name of a cluster run's folder; choose another",
                p.id
            ),
        ));
    }
    let slurm_sbatch = match raw.slurm.as_ref().and_then(|s| s.sbatch.as_ref()) {
        None => Vec::new(),
        Some(lines) => {
            for l in lines.get_ref() {
                if !l.starts_with("--") || l.contains(['\n', '\r']) {
                    return Err(ProblemError::new(
                        file,
                        at(lines.span()),
                        Some("slurm.sbatch"),
                        format!(
                            "each entry is one sbatch option such as \"--account=lab\", got {l:?}"
                        ),
                    ));
                }
            }
            lines.get_ref().clone()
        }
    };
    // every variant's modules must hold every patient
    for p in &patients {
        for v in &variants {
            let sizes = crate::gait::Patient::new(file, p.height_mm, p.thigh_mm, p.shank_mm)?;
            let Some((f, t)) = v.problem.module_ranges() else {
                continue;
            };
            if !(f.0..=f.1).contains(&sizes.thigh_mm) || !(t.0..=t.1).contains(&sizes.shank_mm) {
                return Err(ProblemError::new(
                    &v.problem_file,
                    None,
                    Some("modules"),
                    format!(
                        "patient {} (thigh {:.1}, shank {:.1} mm) does not fit the module ranges {f:?} and {t:?} of variant {}",
                        p.id, sizes.thigh_mm, sizes.shank_mm, v.name
                    ),
                ));
            }
        }
    }
    let seeds = match &raw.seeds {
        None => vec![1],
        Some(s) if !s.get_ref().is_empty() && s.get_ref().iter().all(|x| *x >= 0) => {
            s.get_ref().iter().map(|x| *x as u64).collect()
        }
        Some(s) => {
            return Err(ProblemError::new(
                file,
                at(s.span()),
                Some("seeds"),
                "a list of whole numbers >= 0",
            ));
        }
    };
    let name = crate::problem::folder_name(file, text, raw.name, "sweep")?;
    Ok(Sweep {
        name,
        patients,
        variants,
        seeds,
        inputs,
        slurm_sbatch,
    })
}

/// The `topology` key of a problem file's text.
fn toml_topology(text: &str) -> Option<String> {
    let t: toml::Table = text.parse().ok()?;
    t.get("topology")?.as_str().map(str::to_string)
}
