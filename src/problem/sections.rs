//! The sections every synthesis problem shares, whatever its mechanism: the walking frame, the
//! crank speed, assembly-mode choices, the constraints, the budget and the patient. Each is
//! read and checked once, here, with the file, key and line of any refusal.

use super::{GaitSource, PatientSpec, ProblemError, line_of};
use crate::dynamics::{DynamicsSpec, Limits};
use crate::fit::Constraints;
use crate::gait::ThighReference;
use crate::linkage::AssemblyMode;
use crate::linkage::human::Forward;
use serde::Deserialize;
use std::ops::Range;
use std::path::Path;
use toml::Spanned;

use super::{Budget, ModeChoice};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPatientSection {
    height_mm: Option<Spanned<f64>>,
    thigh_mm: Option<Spanned<f64>>,
    shank_mm: Option<Spanned<f64>>,
    gait: Option<Spanned<toml::Value>>,
    side: Option<Spanned<String>>,
    angle_labels: Option<Spanned<String>>,
    thigh_reference: Option<Spanned<String>>,
    mass_kg: Option<Spanned<f64>>,
    modules: Option<Spanned<String>>,
}

impl RawPatientSection {
    /// A design file's `modules`: "segments" (the default: the femur and tibia modules are set
    /// to the patient's thigh and shank) or "set" (they keep the lengths of `[values]`, as a
    /// device built with positions sets them). A problem file's patient has no such key.
    pub(super) fn modules_set(&self, cx: &Ctx, design: bool) -> Result<bool, ProblemError> {
        let Some(m) = &self.modules else {
            return Ok(false);
        };
        if !design {
            return Err(cx.err(
                m.span(),
                "patient.modules",
                "only a design file says how its modules are set: a search sets them to the patient".into(),
            ));
        }
        match m.get_ref().as_str() {
            "segments" => Ok(false),
            "set" => Ok(true),
            other => Err(cx.err(
                m.span(),
                "patient.modules",
                format!("\"segments\" or \"set\", got {other:?}"),
            )),
        }
    }

    /// `mass_kg`, which belongs to the mass model rather than the fit.
    pub(super) fn mass_kg(&self) -> Option<&Spanned<f64>> {
        self.mass_kg.as_ref()
    }
}

/// `[dynamics]`: the mass model's numbers, a reducer, the cadence and the ground contact.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDynamics {
    link_kg_per_m: Option<Spanned<f64>>,
    gravity_m_s2: Option<Spanned<f64>>,
    stance_load_share: Option<Spanned<f64>>,
    reducer_ratio: Option<Spanned<f64>>,
    reducer_efficiency: Option<Spanned<f64>>,
    cadence_strides_per_min: Option<Spanned<f64>>,
    contact_tol_mm: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawConstraints {
    rom_tolerance_deg: Option<Spanned<f64>>,
    min_transmission_deg: Option<Spanned<f64>>,
    min_assembly_margin_mm: Option<Spanned<f64>>,
    knee_flexion_deg: Option<Spanned<Vec<f64>>>,
    hip_flexion_deg: Option<Spanned<Vec<f64>>>,
    pub(super) max_peak_torque_nm: Option<Spanned<f64>>,
    pub(super) max_hip_vertical_excursion_mm: Option<Spanned<f64>>,
    pub(super) max_slip_mm: Option<Spanned<f64>>,
    pub(super) min_advance_per_turn_mm: Option<Spanned<f64>>,
    pub(super) speed_ratio: Option<Spanned<Vec<f64>>>,
}

/// `[schedule]`: the crank's freedom over the gait cycle.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSchedule {
    terms: Spanned<i64>,
    drive: Option<Spanned<String>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBudget {
    pub(super) evaluations: Option<Spanned<i64>>,
    seconds: Option<Spanned<f64>>,
    seed: Option<Spanned<i64>>,
    keep: Option<Spanned<i64>>,
}

/// A problem file being read: where refusals point.
#[derive(Clone, Copy)]
pub(super) struct Ctx<'a> {
    pub(super) file: &'a Path,
    pub(super) text: &'a str,
}

impl Ctx<'_> {
    /// A refusal at `span` of key `key`.
    pub(super) fn err(&self, span: Range<usize>, key: &str, reason: String) -> ProblemError {
        ProblemError::new(
            self.file,
            Some(line_of(self.text, span.start)),
            Some(key),
            reason,
        )
    }

    /// Bounds `[lo, hi]`: two finite numbers, `lo <= hi`.
    pub(super) fn pair(
        &self,
        key: &str,
        v: &Spanned<Vec<f64>>,
    ) -> Result<(f64, f64), ProblemError> {
        match v.get_ref().as_slice() {
            [lo, hi] if lo.is_finite() && hi.is_finite() => {
                if lo > hi {
                    Err(self.err(v.span(), key, format!("bounds [{lo}, {hi}] have lo > hi")))
                } else {
                    Ok((*lo, *hi))
                }
            }
            other => Err(self.err(
                v.span(),
                key,
                format!("expected two finite numbers [lo, hi], got {other:?}"),
            )),
        }
    }

    /// A built design's modes, one per mode the topology names (+1 or -1 each), in its order;
    /// a mode it does not name is refused.
    pub(super) fn built_modes(
        &self,
        names: &[String],
        raw: &std::collections::BTreeMap<String, Spanned<toml::Value>>,
    ) -> Result<Vec<AssemblyMode>, ProblemError> {
        let mut modes = Vec::with_capacity(names.len());
        for m in names {
            let v = raw.get(m).ok_or_else(|| {
                ProblemError::new(
                    self.file,
                    None,
                    Some(&format!("modes.{m}")),
                    "missing: +1 or -1",
                )
            })?;
            // any value reads, so that "search" or 1.5 is refused by its key, not by serde
            let sign = v.get_ref().as_integer();
            modes.push(sign.and_then(AssemblyMode::from_sign).ok_or_else(|| {
                self.err(
                    v.span(),
                    &format!("modes.{m}"),
                    format!(
                        "a built design has one assembly mode: +1 or -1, got {}",
                        v.get_ref()
                    ),
                )
            })?);
        }
        if let Some((k, v)) = raw.iter().find(|(k, _)| !names.contains(k)) {
            return Err(self.err(
                v.span(),
                &format!("modes.{k}"),
                format!("no such mode; the topology's are {}", names.join(", ")),
            ));
        }
        Ok(modes)
    }

    /// `forward`: "+x" (the default) or "-x".
    pub(super) fn forward(&self, v: &Option<Spanned<String>>) -> Result<Forward, ProblemError> {
        match v.as_ref().map(|s| (s.get_ref().as_str(), s.span())) {
            None | Some(("+x", _)) => Ok(Forward::PlusX),
            Some(("-x", _)) => Ok(Forward::MinusX),
            Some((other, span)) => {
                Err(self.err(span, "forward", format!("\"+x\" or \"-x\", got {other:?}")))
            }
        }
    }

    /// `omega_rad_s`: a finite number > 0, 3 by default.
    pub(super) fn omega(&self, v: &Option<Spanned<f64>>) -> Result<f64, ProblemError> {
        match v {
            None => Ok(3.0),
            Some(v) if v.get_ref().is_finite() && *v.get_ref() > 0.0 => Ok(*v.get_ref()),
            Some(v) => Err(self.err(
                v.span(),
                "omega_rad_s",
                "must be a finite number > 0".into(),
            )),
        }
    }

    /// An assembly mode's choice: "search" (the default), +1 or -1.
    pub(super) fn mode(
        &self,
        key: &str,
        v: &Option<Spanned<toml::Value>>,
    ) -> Result<ModeChoice, ProblemError> {
        match v {
            None => Ok(ModeChoice::Search),
            Some(s) => match s.get_ref() {
                toml::Value::String(t) if t == "search" => Ok(ModeChoice::Search),
                toml::Value::Integer(i) => AssemblyMode::from_sign(*i)
                    .map(ModeChoice::Fixed)
                    .ok_or_else(|| {
                        self.err(
                            s.span(),
                            key,
                            format!("an assembly mode is +1, -1 or \"search\", got {i}"),
                        )
                    }),
                other => Err(self.err(
                    s.span(),
                    key,
                    format!("an assembly mode is +1, -1 or \"search\", got {other}"),
                )),
            },
        }
    }

    /// `[constraints]`, each value defaulting to [`Constraints::default`].
    pub(super) fn constraints(
        &self,
        raw: Option<&RawConstraints>,
    ) -> Result<Constraints, ProblemError> {
        let d = Constraints::default();
        let Some(c) = raw else { return Ok(d) };
        let num = |key: &str, v: &Option<Spanned<f64>>, default: f64| match v {
            None => Ok(default),
            Some(s) if s.get_ref().is_finite() => Ok(*s.get_ref()),
            Some(s) => Err(self.err(s.span(), key, "must be a finite number".into())),
        };
        let band = |key: &str, v: &Option<Spanned<Vec<f64>>>, default: (f64, f64)| match v {
            None => Ok(default),
            Some(s) => self.pair(key, s),
        };
        Ok(Constraints {
            rom_tolerance_deg: num(
                "constraints.rom_tolerance_deg",
                &c.rom_tolerance_deg,
                d.rom_tolerance_deg,
            )?,
            min_transmission_deg: num(
                "constraints.min_transmission_deg",
                &c.min_transmission_deg,
                d.min_transmission_deg,
            )?,
            min_assembly_margin_mm: num(
                "constraints.min_assembly_margin_mm",
                &c.min_assembly_margin_mm,
                d.min_assembly_margin_mm,
            )?,
            knee_flexion_deg: band(
                "constraints.knee_flexion_deg",
                &c.knee_flexion_deg,
                d.knee_flexion_deg,
            )?,
            hip_flexion_deg: band(
                "constraints.hip_flexion_deg",
                &c.hip_flexion_deg,
                d.hip_flexion_deg,
            )?,
        })
    }

    /// `[dynamics]` and `[patient] mass_kg`, each number checked against its physical range.
    pub(super) fn dynamics(
        &self,
        raw: Option<&RawDynamics>,
        mass_kg: Option<&Spanned<f64>>,
    ) -> Result<DynamicsSpec, ProblemError> {
        let d = DynamicsSpec::default();
        // a number in [lo, hi] (or above lo where hi is infinite), lo itself allowed or not
        let ranged = |key: &str,
                      v: Option<&Spanned<f64>>,
                      default: f64,
                      (lo, lo_ok, hi): (f64, bool, f64),
                      what: &str|
         -> Result<f64, ProblemError> {
            let Some(v) = v else { return Ok(default) };
            let x = *v.get_ref();
            let inside = x.is_finite() && (x > lo || (lo_ok && x == lo)) && x <= hi;
            if inside {
                Ok(x)
            } else {
                Err(self.err(v.span(), key, format!("{what}, got {x}")))
            }
        };
        let mass_kg = ranged(
            "patient.mass_kg",
            mass_kg,
            d.mass_kg,
            (
                crate::gait::limits::MASS_KG.0,
                true,
                crate::gait::limits::MASS_KG.1,
            ),
            "a body mass is 30 to 200 kg",
        )?;
        let Some(r) = raw else {
            return Ok(DynamicsSpec { mass_kg, ..d });
        };
        let inf = f64::INFINITY;
        Ok(DynamicsSpec {
            mass_kg,
            link_kg_per_m: ranged(
                "dynamics.link_kg_per_m",
                r.link_kg_per_m.as_ref(),
                d.link_kg_per_m,
                (0.0, true, inf),
                "a linear density is a finite number >= 0",
            )?,
            gravity_m_s2: ranged(
                "dynamics.gravity_m_s2",
                r.gravity_m_s2.as_ref(),
                d.gravity_m_s2,
                (0.0, true, inf),
                "gravity is a finite number >= 0",
            )?,
            stance_load_share: ranged(
                "dynamics.stance_load_share",
                r.stance_load_share.as_ref(),
                d.stance_load_share,
                (0.0, true, 1.0),
                "a share of body weight is in [0, 1]",
            )?,
            reducer_ratio: r
                .reducer_ratio
                .as_ref()
                .map(|v| {
                    ranged(
                        "dynamics.reducer_ratio",
                        Some(v),
                        1.0,
                        (0.0, false, inf),
                        "a reducer ratio is a finite number > 0",
                    )
                })
                .transpose()?,
            reducer_efficiency: ranged(
                "dynamics.reducer_efficiency",
                r.reducer_efficiency.as_ref(),
                d.reducer_efficiency,
                (0.0, false, 1.0),
                "an efficiency is in (0, 1]",
            )?,
            cadence_strides_per_min: r
                .cadence_strides_per_min
                .as_ref()
                .map(|v| {
                    ranged(
                        "dynamics.cadence_strides_per_min",
                        Some(v),
                        0.0,
                        (0.0, false, 200.0),
                        "a cadence is more than 0 and at most 200 strides per minute",
                    )
                })
                .transpose()?,
            contact_tol_mm: ranged(
                "dynamics.contact_tol_mm",
                r.contact_tol_mm.as_ref(),
                d.contact_tol_mm,
                (0.0, true, inf),
                "a contact tolerance is a finite number >= 0 (mm)",
            )?,
        })
    }

    /// `[schedule] terms` and `[constraints] speed_ratio`: a whole number of harmonics from 0
    /// to [`crate::gait::schedule::MAX_TERMS`], and a range `0 < lo <= 1 <= hi` (a crank that stops, turns
    /// back, or can never run at its mean speed is no schedule). `leg` is whether the goal
    /// is a leg's: a point goal gives each point's crank angle itself.
    pub(super) fn schedule(
        &self,
        raw: Option<&Spanned<RawSchedule>>,
        constraints: Option<&RawConstraints>,
        leg: bool,
    ) -> Result<crate::gait::CrankScheduleSpec, ProblemError> {
        let mut spec = crate::gait::CrankScheduleSpec::default();
        if let Some(r) = raw {
            let t = &r.get_ref().terms;
            if !leg {
                return Err(self.err(
                    r.span(),
                    "schedule",
                    "a crank schedule times a leg's gait cycle: a point goal gives each point's crank angle itself".into(),
                ));
            }
            spec.terms = crate::gait::CrankScheduleSpec::terms_from(*t.get_ref())
                .map_err(|reason| self.err(t.span(), "schedule.terms", reason))?;
            if let Some(d) = &r.get_ref().drive {
                spec.drive = match d.get_ref().as_str() {
                    "shaft" => crate::gait::ScheduleDrive::Shaft,
                    "per-leg" => crate::gait::ScheduleDrive::PerLeg,
                    other => {
                        return Err(self.err(
                            d.span(),
                            "schedule.drive",
                            format!("\"shaft\" (one motor, both legs) or \"per-leg\" (a motor each), got {other:?}"),
                        ));
                    }
                };
            }
        }
        if let Some(v) = constraints.and_then(|c| c.speed_ratio.as_ref()) {
            let key = "constraints.speed_ratio";
            let (lo, hi) = self.pair(key, v)?;
            crate::gait::CrankScheduleSpec::check_speed_ratio(lo, hi)
                .map_err(|reason| self.err(v.span(), key, reason))?;
            spec.speed_ratio = (lo, hi);
        }
        Ok(spec)
    }

    /// A design's `[schedule]`: as many sines as cosines, at most [`crate::gait::schedule::MAX_TERMS`],
    /// every one finite, and the crank's speed ratio > 0 over the whole cycle (a crank that
    /// stops or turns back is no schedule). Only a leg's (`leg`) has a gait cycle to time.
    pub(super) fn crank_schedule(
        &self,
        s: &Spanned<crate::gait::CrankSchedule>,
        leg: bool,
    ) -> Result<crate::gait::CrankSchedule, ProblemError> {
        let (c, span) = (s.get_ref(), s.span());
        let reason = if !leg {
            Some("a crank schedule times a leg's gait cycle; this design has no patient".into())
        } else if c.cos.len() != c.sin.len() {
            Some(format!(
                "as many sines as cosines: {} cos, {} sin",
                c.cos.len(),
                c.sin.len()
            ))
        } else if c.cos.len() > crate::gait::schedule::MAX_TERMS {
            Some(format!(
                "at most {} harmonics, got {}",
                crate::gait::schedule::MAX_TERMS,
                c.cos.len()
            ))
        } else if c.cos.iter().chain(&c.sin).any(|v| !v.is_finite()) {
            Some("every coefficient must be a finite number".into())
        } else {
            let (lo, _) = c.speed_ratio_range();
            (c.terms() > 0 && lo <= 0.0).then(|| {
                format!("the crank's speed ratio falls to {lo:.3}: it would stop or turn back (it must stay > 0)")
            })
        };
        match reason {
            Some(r) => Err(self.err(span, "schedule", r)),
            None => Ok(c.clone()),
        }
    }

    /// One limit of `[constraints]`, where given: a finite number > 0.
    fn limit(&self, key: &str, v: &Option<Spanned<f64>>) -> Result<Option<f64>, ProblemError> {
        match v {
            None => Ok(None),
            Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => Ok(Some(*s.get_ref())),
            Some(s) => Err(self.err(
                s.span(),
                key,
                format!("a limit is a finite number > 0, got {}", s.get_ref()),
            )),
        }
    }

    /// The force and walking limits of `[constraints]`: each a finite number > 0.
    pub(super) fn limits(&self, raw: Option<&RawConstraints>) -> Result<Limits, ProblemError> {
        let Some(c) = raw else {
            return Ok(Limits::default());
        };
        let positive = |key: &str, v: &Option<Spanned<f64>>| self.limit(key, v);
        Ok(Limits {
            max_peak_torque_nm: positive("constraints.max_peak_torque_nm", &c.max_peak_torque_nm)?,
            max_hip_vertical_excursion_mm: positive(
                "constraints.max_hip_vertical_excursion_mm",
                &c.max_hip_vertical_excursion_mm,
            )?,
        })
    }

    /// The walking limits of `[constraints]` (checked by simulation on the refined designs):
    /// each a finite number > 0.
    pub(super) fn walk_limits(
        &self,
        raw: Option<&RawConstraints>,
    ) -> Result<crate::dynamics::ground::WalkLimits, ProblemError> {
        let Some(c) = raw else {
            return Ok(Default::default());
        };
        let positive = |key: &str, v: &Option<Spanned<f64>>| self.limit(key, v);
        Ok(crate::dynamics::ground::WalkLimits {
            max_slip_mm: positive("constraints.max_slip_mm", &c.max_slip_mm)?,
            min_advance_per_turn_mm: positive(
                "constraints.min_advance_per_turn_mm",
                &c.min_advance_per_turn_mm,
            )?,
        })
    }

    /// `[search]`: the search's settings, each field defaulted and every one checked.
    pub(super) fn settings(
        &self,
        raw: Option<&Spanned<super::SearchSettings>>,
    ) -> Result<super::SearchSettings, ProblemError> {
        let Some(s) = raw else {
            return Ok(super::SearchSettings::default());
        };
        s.get_ref()
            .validate()
            .map_err(|(field, why)| self.err(s.span(), &format!("search.{field}"), why))?;
        Ok(*s.get_ref())
    }

    /// `[budget]`: evaluations and/or seconds, the seed (1) and how many designs to keep (10).
    pub(super) fn budget(&self, raw: &RawBudget) -> Result<Budget, ProblemError> {
        let positive =
            |key: &str, v: &Option<Spanned<i64>>, default: i64| -> Result<i64, ProblemError> {
                match v {
                    None => Ok(default),
                    Some(s) if *s.get_ref() > 0 => Ok(*s.get_ref()),
                    Some(s) => Err(self.err(
                        s.span(),
                        key,
                        format!("must be a whole number > 0, got {}", s.get_ref()),
                    )),
                }
            };
        let seconds = match &raw.seconds {
            None => None,
            Some(s) if s.get_ref().is_finite() && *s.get_ref() > 0.0 => Some(*s.get_ref()),
            Some(s) => {
                return Err(self.err(
                    s.span(),
                    "budget.seconds",
                    format!("must be a number > 0, got {}", s.get_ref()),
                ));
            }
        };
        if raw.evaluations.is_none() && seconds.is_none() {
            return Err(ProblemError::new(
                self.file,
                None,
                Some("budget.evaluations"),
                "a budget needs evaluations (reproducible) and/or seconds",
            ));
        }
        Ok(Budget {
            evaluations: positive("budget.evaluations", &raw.evaluations, i64::MAX)? as u64,
            seconds,
            seed: match &raw.seed {
                None => 1,
                Some(s) if *s.get_ref() >= 0 => *s.get_ref() as u64,
                Some(s) => {
                    return Err(self.err(
                        s.span(),
                        "budget.seed",
                        "must be a whole number >= 0".into(),
                    ));
                }
            },
            keep: positive("budget.keep", &raw.keep, 10)? as usize,
        })
    }

    /// `[patient] gait`, `side` and `angle_labels`: one gait table, or gait-lab files (a
    /// name or a list of names, found from the problem file's folder) of one side, their C3D
    /// angles under the labels given; the normative table without either.
    pub(super) fn gait(
        &self,
        p: &RawPatientSection,
        section: &str,
    ) -> Result<GaitSource, ProblemError> {
        let source = self.gait_files(&p.gait, &p.side, section)?;
        match &p.angle_labels {
            None => Ok(source),
            Some(l) => {
                let key = format!("{section}.angle_labels");
                let labels = crate::gait::c3d::AngleLabels::parse(l.get_ref())
                    .map_err(|reason| self.err(l.span(), &key, reason))?;
                source
                    .with_labels(labels)
                    .map_err(|reason| self.err(l.span(), &key, reason))
            }
        }
    }

    /// `gait` and `side` of [`Ctx::gait`].
    fn gait_files(
        &self,
        gait: &Option<Spanned<toml::Value>>,
        side: &Option<Spanned<String>>,
        section: &str,
    ) -> Result<GaitSource, ProblemError> {
        let folder = self.file.parent().unwrap_or(Path::new(""));
        let key = format!("{section}.gait");
        let side_value = match side {
            None => None,
            Some(s) => Some(match s.get_ref().as_str() {
                "left" => crate::gait::opensim::Side::Left,
                "right" => crate::gait::opensim::Side::Right,
                other => {
                    return Err(self.err(
                        s.span(),
                        &format!("{section}.side"),
                        format!("\"left\" or \"right\", got {other:?}"),
                    ));
                }
            }),
        };
        let Some(g) = gait else {
            return match side {
                Some(s) => Err(self.err(
                    s.span(),
                    &format!("{section}.side"),
                    "a side without gait-lab files in `gait`".into(),
                )),
                None => Ok(GaitSource::Normative),
            };
        };
        let names: Vec<String> = match g.get_ref() {
            toml::Value::String(n) => vec![n.clone()],
            toml::Value::Array(a) if a.iter().all(|v| v.is_str()) => a
                .iter()
                .filter_map(|v| v.as_str().map(String::from))
                .collect(),
            other => {
                return Err(self.err(
                    g.span(),
                    &key,
                    format!("a file name, or a list of gait-lab file names, got {other}"),
                ));
            }
        };
        GaitSource::of_files(names.iter().map(|n| folder.join(n)).collect(), side_value)
            .map_err(|reason| self.err(g.span(), &key, reason))
    }

    /// `[patient]`, resolved now so that bad sizes fail before any search.
    pub(super) fn patient(&self, p: &RawPatientSection) -> Result<PatientSpec, ProblemError> {
        let value = |s: &Option<Spanned<f64>>| s.as_ref().map(|v| *v.get_ref());
        let patient = PatientSpec {
            source: self.file.to_path_buf(),
            height_mm: value(&p.height_mm),
            thigh_mm: value(&p.thigh_mm),
            shank_mm: value(&p.shank_mm),
            gait: self.gait(p, "patient")?,
            reference: match &p.thigh_reference {
                None => ThighReference::Pelvis,
                Some(r) => ThighReference::parse(r.get_ref()).ok_or_else(|| {
                    self.err(
                        r.span(),
                        "patient.thigh_reference",
                        format!("\"pelvis\" or \"vertical\", got {:?}", r.get_ref()),
                    )
                })?,
            },
        };
        // a bad size fails now, before anything runs, at its line
        patient.patient().map_err(|e| {
            let line =
                |s: &Option<Spanned<f64>>| s.as_ref().map(|v| line_of(self.text, v.span().start));
            let at = match e.key.as_deref() {
                Some("height_mm") => line(&p.height_mm),
                Some("thigh_mm") => line(&p.thigh_mm).or(line(&p.height_mm)),
                Some("shank_mm") => line(&p.shank_mm).or(line(&p.height_mm)),
                _ => None,
            };
            ProblemError {
                line: at.or(e.line),
                key: e.key.map(|k| format!("patient.{k}")),
                ..e
            }
        })?;
        Ok(patient)
    }
}
