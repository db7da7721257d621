//! The C3D header and parameter section, read here rather than through `c3dio`.
//!
//! Why: `c3dio` 0.8.0 takes event times only from the header's 18 slots, which Vicon Nexus,
//! ezc3d and BTK leave empty (their events live in the EVENT parameter group), and it removes
//! EVENT:USED/TIMES/LABELS/CONTEXTS from the parameters it exposes. So the events are read
//! from the file's bytes, and `c3dio` is given a copy whose header and EVENT:USED say "no
//! events" (see [`without_events`]), which also keeps it clear of the index panic it has for
//! 52 or more events.
//!
//! The format (c3d.org, "The C3D File Format User Guide"): 512-byte blocks; the header is
//! block 1, its first byte names the parameter section's first block. The parameter section
//! opens with 4 bytes (the 4th is the processor: 84 Intel, 85 DEC, 86 MIPS), then a chain of
//! groups and parameters, each
//! `[name length (i8, < 0 locked)] [group id (i8: < 0 a group, > 0 the parameter's group)]
//! [name] [i16 offset to the next entry, counted from this field; 0 ends the chain]`, and for
//! a parameter `[type (i8: -1 char, 1 byte, 2 i16, 4 f32)] [dimension count] [dimensions
//! (u8 each)] [data, column-major]` before its description.

use std::collections::BTreeMap;

/// The byte order and float format a file was written in.
///
/// ```
/// use exosynth::gait::c3d::parameters::Processor;
/// // VAX F-floating 1.0 is the word 0x4080 then 0x0000, stored little-endian
/// assert_eq!(Processor::Dec.f32([0x80, 0x40, 0, 0]), 1.0);
/// assert_eq!(Processor::Intel.f32(1.5f32.to_le_bytes()), 1.5);
/// assert_eq!(Processor::Mips.i16([0x01, 0x02]), 0x0102);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Little-endian IEEE (parameter byte 84).
    Intel,
    /// Little-endian integers, VAX F-floating reals (85).
    Dec,
    /// Big-endian IEEE (86).
    Mips,
}

impl Processor {
    /// The processor of a parameter section's 4th byte.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::Processor;
    /// assert_eq!(Processor::from_byte(84), Some(Processor::Intel));
    /// assert_eq!(Processor::from_byte(7), None);
    /// ```
    pub fn from_byte(b: u8) -> Option<Self> {
        match b {
            84 => Some(Processor::Intel),
            85 => Some(Processor::Dec),
            86 => Some(Processor::Mips),
            _ => None,
        }
    }

    /// A signed 16-bit integer.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::Processor;
    /// assert_eq!(Processor::Intel.i16([0xff, 0xff]), -1);
    /// ```
    pub fn i16(self, b: [u8; 2]) -> i16 {
        match self {
            Processor::Mips => i16::from_be_bytes(b),
            _ => i16::from_le_bytes(b),
        }
    }

    /// A 32-bit real, widened to f64. DEC's VAX F-floating is decoded from its fields
    /// (sign, 8-bit exponent of bias 128, a fraction 0.1f): its two 16-bit words are stored
    /// high word first, each little-endian; an exponent of 0 is zero.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::Processor;
    /// // 60.0 = 0.9375 * 2^6: exponent 134, fraction 0.1111 -> 0x4370, 0x0000
    /// assert_eq!(Processor::Dec.f32([0x70, 0x43, 0, 0]), 60.0);
    /// assert_eq!(Processor::Dec.f32([0, 0, 0, 0]), 0.0);
    /// assert_eq!(Processor::Mips.f32(100.0f32.to_be_bytes()), 100.0);
    /// ```
    pub fn f32(self, b: [u8; 4]) -> f64 {
        match self {
            Processor::Intel => f64::from(f32::from_le_bytes(b)),
            Processor::Mips => f64::from(f32::from_be_bytes(b)),
            Processor::Dec => {
                let w = u32::from_le_bytes([b[2], b[3], b[0], b[1]]);
                let exponent = ((w >> 23) & 0xff) as i32;
                if exponent == 0 {
                    return 0.0;
                }
                let fraction = 1.0 + f64::from(w & 0x7f_ffff) / f64::from(1u32 << 23);
                let sign = if w >> 31 == 1 { -1.0 } else { 1.0 };
                sign * fraction * 2f64.powi(exponent - 129)
            }
        }
    }
}

/// One parameter: its group and name (upper case, as the format compares them), type,
/// dimensions and data bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// The group's name.
    pub group: String,
    /// The parameter's name.
    pub name: String,
    /// -1 char, 1 byte, 2 i16, 4 f32.
    pub kind: i8,
    /// The dimensions, first varying fastest (empty for a scalar).
    pub dims: Vec<usize>,
    /// Where the data starts in the file, bytes.
    pub offset: usize,
    /// The data.
    pub data: Vec<u8>,
    processor: Processor,
}

impl Parameter {
    /// The values as reals: f32 data, or integers and bytes widened. `None` for characters.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::ParameterSection;
    /// let file = exosynth::gait::c3d::parameters::tiny_file();
    /// let s = ParameterSection::read(&file).unwrap();
    /// assert_eq!(s.get("point", "rate").unwrap().reals(), Some(vec![100.0]));
    /// ```
    pub fn reals(&self) -> Option<Vec<f64>> {
        let p = self.processor;
        match self.kind {
            4 => Some(
                self.data
                    .chunks_exact(4)
                    .map(|c| p.f32([c[0], c[1], c[2], c[3]]))
                    .collect(),
            ),
            2 => Some(
                self.data
                    .chunks_exact(2)
                    .map(|c| f64::from(p.i16([c[0], c[1]])))
                    .collect(),
            ),
            1 => Some(self.data.iter().map(|b| f64::from(*b as i8)).collect()),
            _ => None,
        }
    }

    /// The values as strings: a character parameter of dimensions `[w, n, ...]` is n (times
    /// the rest) strings of w characters, trailing blanks and NULs trimmed; `[w]` is one.
    /// `None` for numbers.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::ParameterSection;
    /// let file = exosynth::gait::c3d::parameters::tiny_file();
    /// let s = ParameterSection::read(&file).unwrap();
    /// assert_eq!(s.get("EVENT", "LABELS").unwrap().strings(), Some(vec!["Foot Strike".to_string()]));
    /// ```
    pub fn strings(&self) -> Option<Vec<String>> {
        if self.kind != -1 {
            return None;
        }
        let w = self.dims.first().copied().unwrap_or(self.data.len()).max(1);
        Some(
            self.data
                .chunks(w)
                .map(|c| {
                    String::from_utf8_lossy(c)
                        .trim_end_matches(['\0', ' '])
                        .trim_start()
                        .to_string()
                })
                .collect(),
        )
    }
}

/// A file's parameter section: every parameter, by group and name.
///
/// ```
/// use exosynth::gait::c3d::parameters::{ParameterSection, Processor};
/// let s = ParameterSection::read(&exosynth::gait::c3d::parameters::tiny_file()).unwrap();
/// assert_eq!(s.processor, Processor::Intel);
/// assert!(s.get("Event", "Times").is_some()); // names compare in any case
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterSection {
    /// The byte order and float format.
    pub processor: Processor,
    /// The 1-based block where the section starts.
    pub first_block: usize,
    parameters: BTreeMap<(String, String), Parameter>,
    groups: Vec<String>,
}

impl ParameterSection {
    /// Reads the section the header points at. Refuses, with the reason: a file shorter than
    /// a header, a parameter block outside the file, an unknown processor byte, or an entry
    /// that runs past the section.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::ParameterSection;
    /// assert!(ParameterSection::read(b"too short").unwrap_err().contains("header"));
    /// ```
    pub fn read(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() < 512 {
            return Err(format!(
                "shorter than a C3D header (512 bytes): {} bytes",
                bytes.len()
            ));
        }
        let first_block = usize::from(bytes[0]);
        if first_block < 2 {
            return Err(format!(
                "the header's first byte names parameter block {first_block}: not a C3D file"
            ));
        }
        let start = (first_block - 1) * 512;
        let head = bytes.get(start..start + 4).ok_or_else(|| {
            format!("the parameter section (block {first_block}) is past the end of the file")
        })?;
        let processor = Processor::from_byte(head[3]).ok_or_else(|| {
            format!(
                "unknown processor type {} in the parameter section (84 Intel, 85 DEC, 86 MIPS)",
                head[3]
            )
        })?;
        let blocks = usize::from(head[2]).max(1);
        let end = (start + blocks * 512).min(bytes.len());
        let mut raw: Vec<(i8, String, Parameter)> = Vec::new();
        let mut group_names: BTreeMap<u8, String> = BTreeMap::new();
        let mut at = start + 4;
        let truncated = |what: &str, at: usize| {
            format!("the parameter section is cut short in {what} at byte {at}")
        };
        while at + 2 <= end {
            let len = usize::from((bytes[at] as i8).unsigned_abs());
            let id = bytes[at + 1] as i8;
            if len == 0 || id == 0 {
                break; // the chain's end, as some writers mark it
            }
            let name_end = at + 2 + len;
            let name = bytes
                .get(at + 2..name_end)
                .ok_or_else(|| truncated("a name", at))?;
            let name = String::from_utf8_lossy(name).trim().to_ascii_uppercase();
            let next_at = name_end;
            let next = bytes
                .get(next_at..next_at + 2)
                .map(|b| processor.i16([b[0], b[1]]))
                .ok_or_else(|| truncated("an offset", next_at))?;
            if id < 0 {
                group_names.insert(id.unsigned_abs(), name);
            } else {
                let kind = *bytes
                    .get(next_at + 2)
                    .ok_or_else(|| truncated("a type", next_at))? as i8;
                let ndims = usize::from(
                    *bytes
                        .get(next_at + 3)
                        .ok_or_else(|| truncated("a dimension count", next_at))?,
                );
                let dims: Vec<usize> = bytes
                    .get(next_at + 4..next_at + 4 + ndims)
                    .ok_or_else(|| truncated("the dimensions", next_at))?
                    .iter()
                    .map(|d| usize::from(*d))
                    .collect();
                let width = match kind {
                    -1 | 1 => 1,
                    2 => 2,
                    4 => 4,
                    other => {
                        return Err(format!(
                            "parameter {name} has type {other} (-1, 1, 2 or 4 are defined)"
                        ));
                    }
                };
                let count: usize = dims.iter().product();
                let offset = next_at + 4 + ndims;
                let data = bytes
                    .get(offset..offset + width * count)
                    .ok_or_else(|| truncated(&format!("parameter {name}'s data"), offset))?
                    .to_vec();
                raw.push((
                    id,
                    name.clone(),
                    Parameter {
                        group: String::new(),
                        name,
                        kind,
                        dims,
                        offset,
                        data,
                        processor,
                    },
                ));
            }
            if next <= 0 {
                break;
            }
            at = next_at + usize::from(next.unsigned_abs());
        }
        let mut parameters = BTreeMap::new();
        for (id, name, mut p) in raw {
            let group = group_names
                .get(&id.unsigned_abs())
                .cloned()
                .unwrap_or_else(|| format!("#{id}"));
            p.group = group.clone();
            parameters.insert((group, name), p);
        }
        Ok(ParameterSection {
            processor,
            first_block,
            parameters,
            groups: group_names.into_values().collect(),
        })
    }

    /// A parameter by group and name, in any case.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::ParameterSection;
    /// let s = ParameterSection::read(&exosynth::gait::c3d::parameters::tiny_file()).unwrap();
    /// assert!(s.get("EVENT", "NOPE").is_none());
    /// ```
    pub fn get(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.parameters
            .get(&(group.to_ascii_uppercase(), name.to_ascii_uppercase()))
    }

    /// Whether the file has a group of this name (in any case).
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::ParameterSection;
    /// let s = ParameterSection::read(&exosynth::gait::c3d::parameters::tiny_file()).unwrap();
    /// assert!(s.has_group("event") && !s.has_group("FORCE_PLATFORM"));
    /// ```
    pub fn has_group(&self, group: &str) -> bool {
        self.groups.iter().any(|g| g.eq_ignore_ascii_case(group))
    }
}

/// Where a trial's events came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventSource {
    /// The EVENT parameter group (EVENT:TIMES, LABELS, CONTEXTS), as Vicon Nexus, ezc3d and
    /// BTK write them.
    Parameters,
    /// The header's 18 event slots (the group has no TIMES).
    Header,
    /// Neither holds an event.
    None,
}

/// One event: when, what ("Foot Strike") and on which side ("Left").
#[derive(Debug, Clone, PartialEq)]
pub struct GaitEvent {
    /// Seconds from the start of capture, on the frames' clock.
    pub time_s: f64,
    /// EVENT:LABELS, or a label made from the header's 4-character id.
    pub label: String,
    /// EVENT:CONTEXTS ("Left", "Right"), empty where the file gives none.
    pub context: String,
}

/// The header numbers exosynth checks against its reader's (frames and rate), in the file's
/// processor order.
#[derive(Debug, Clone, PartialEq)]
pub struct Header {
    /// Word 4: the first frame, 1-based.
    pub first_frame: u16,
    /// Word 5: the last frame.
    pub last_frame: u16,
    /// Words 11-12: the point frame rate, Hz.
    pub rate_hz: f64,
    /// Word 151: how many of the 18 event slots are used.
    pub event_count: i16,
}

impl Header {
    /// Reads the header of a file whose parameter section gave `processor`.
    ///
    /// ```
    /// use exosynth::gait::c3d::parameters::{Header, Processor};
    /// let h = Header::read(&exosynth::gait::c3d::parameters::tiny_file(), Processor::Intel).unwrap();
    /// assert_eq!((h.first_frame, h.last_frame, h.rate_hz), (1, 3, 100.0));
    /// assert!(Header::read(&[0; 100], Processor::Intel).is_none());
    /// ```
    pub fn read(bytes: &[u8], processor: Processor) -> Option<Header> {
        if bytes.len() < 512 {
            return None;
        }
        let word = |n: usize| processor.i16([bytes[2 * (n - 1)], bytes[2 * (n - 1) + 1]]);
        Some(Header {
            first_frame: word(4) as u16,
            last_frame: word(5) as u16,
            rate_hz: processor.f32([bytes[20], bytes[21], bytes[22], bytes[23]]),
            event_count: word(151),
        })
    }
}

/// A trial's events: from the EVENT group where it has TIMES, else from the header's slots.
/// Refuses, with the key and reason: an EVENT:USED larger than TIMES holds, TIMES or LABELS
/// of the wrong type, and a header count outside 0..=18 when the header is the source.
///
/// ```
/// use exosynth::gait::c3d::parameters::{events, EventSource, ParameterSection};
/// let file = exosynth::gait::c3d::parameters::tiny_file();
/// let s = ParameterSection::read(&file).unwrap();
/// let (e, from) = events(&file, &s).unwrap();
/// assert_eq!(from, EventSource::Parameters);
/// assert_eq!((e[0].time_s, e[0].context.as_str()), (61.5, "Left")); // 1 min 1.5 s
/// ```
pub fn events(
    bytes: &[u8],
    section: &ParameterSection,
) -> Result<(Vec<GaitEvent>, EventSource), (String, String)> {
    let bad = |key: &str, reason: String| (key.to_string(), reason);
    let strings = |name: &str| -> Result<Vec<String>, (String, String)> {
        match section.get("EVENT", name) {
            None => Ok(Vec::new()),
            Some(p) => p.strings().ok_or_else(|| {
                bad(
                    &format!("EVENT:{name}"),
                    format!("holds numbers (type {}), not characters", p.kind),
                )
            }),
        }
    };
    let labels = strings("LABELS")?;
    let contexts = strings("CONTEXTS")?;
    let at = |v: &[String], i: usize| v.get(i).cloned().unwrap_or_default();
    if let Some(times) = section.get("EVENT", "TIMES") {
        let reals = times.reals().filter(|_| times.kind == 4).ok_or_else(|| {
            bad(
                "EVENT:TIMES",
                format!("holds type {}, not reals", times.kind),
            )
        })?;
        let used_given = section
            .get("EVENT", "USED")
            .and_then(|p| p.reals())
            .and_then(|u| u.first().copied());
        // The standard shape is 2 x N (minutes, seconds). Vicon Nexus also writes the same
        // 2N reals as one dimension, and c3dio writes N seconds: EVENT:USED tells them apart.
        let pairs = match times.dims.as_slice() {
            [2, _, ..] => true,
            [n] => used_given.map_or(n % 2 == 0, |u| *n as f64 == 2.0 * u),
            _ => false,
        };
        let seconds: Vec<f64> = if pairs {
            reals.chunks_exact(2).map(|c| 60.0 * c[0] + c[1]).collect()
        } else {
            reals
        };
        let used = match used_given {
            Some(n) => {
                if n < 0.0 || n > seconds.len() as f64 {
                    return Err(bad(
                        "EVENT:USED",
                        format!("says {n} events, but EVENT:TIMES holds {}", seconds.len()),
                    ));
                }
                n as usize
            }
            None => seconds.len(),
        };
        if used > 0 {
            let e = (0..used)
                .map(|i| GaitEvent {
                    time_s: seconds[i],
                    label: at(&labels, i),
                    context: at(&contexts, i),
                })
                .collect();
            return Ok((e, EventSource::Parameters));
        }
    }
    let processor = section.processor;
    let header = Header::read(bytes, processor)
        .ok_or_else(|| bad("header", "shorter than 512 bytes".into()))?;
    let n = header.event_count;
    if n == 0 {
        return Ok((Vec::new(), EventSource::None));
    }
    if !(0..=18).contains(&n) {
        return Err(bad(
            "header event count",
            format!("is {n}; the header has 18 event slots and the EVENT group no TIMES"),
        ));
    }
    let e = (0..n as usize)
        .map(|i| {
            let t = 304 + 4 * i;
            let id = String::from_utf8_lossy(&bytes[396 + 4 * i..400 + 4 * i])
                .trim_end_matches(['\0', ' '])
                .to_string();
            let (label, context) = if labels.len() > i {
                (at(&labels, i), at(&contexts, i))
            } else {
                header_label(&id)
            };
            GaitEvent {
                time_s: processor.f32([bytes[t], bytes[t + 1], bytes[t + 2], bytes[t + 3]]),
                label,
                context,
            }
        })
        .collect();
    Ok((e, EventSource::Header))
}

/// The label and context of a header event's 4-character id where the EVENT group has no
/// labels: `RHS`/`RFS` a right foot strike, `LTO`/`LFO` a left foot off, and so on.
fn header_label(id: &str) -> (String, String) {
    let id = id.trim().to_ascii_uppercase();
    let context = match id.chars().next() {
        Some('L') => "Left",
        Some('R') => "Right",
        _ => "",
    };
    let label = match id.get(1..) {
        Some("HS" | "FS") => "Foot Strike",
        Some("TO" | "FO") => "Foot Off",
        _ => id.as_str(),
    };
    (label.to_string(), context.to_string())
}

/// A copy of a C3D file whose header event count and EVENT:USED are 0, for `c3dio`, which
/// would otherwise read the events wrongly, refuse a header count above 18 and panic at
/// EVENT:USED >= 52 (it indexes the header's slots by EVENT:USED). Its events are read by
/// [`events`] instead.
///
/// ```
/// use exosynth::gait::c3d::parameters::{without_events, ParameterSection};
/// let file = exosynth::gait::c3d::parameters::tiny_file();
/// let s = ParameterSection::read(&file).unwrap();
/// let copy = without_events(&file, &s);
/// let s2 = ParameterSection::read(&copy).unwrap();
/// assert_eq!(s2.get("EVENT", "USED").unwrap().reals(), Some(vec![0.0]));
/// ```
pub fn without_events(bytes: &[u8], section: &ParameterSection) -> Vec<u8> {
    let mut copy = bytes.to_vec();
    copy[300] = 0;
    copy[301] = 0;
    if let Some(used) = section.get("EVENT", "USED") {
        copy[used.offset..used.offset + used.data.len()].fill(0);
    }
    copy
}

/// A three-frame Intel C3D file with one event in its EVENT group (1 min 1.5 s, "Foot
/// Strike", "Left") and POINT:RATE 100, for the examples of this module. Not a gait trial.
///
/// ```
/// assert_eq!(exosynth::gait::c3d::parameters::tiny_file().len() % 512, 0);
/// ```
pub fn tiny_file() -> Vec<u8> {
    let mut p: Vec<u8> = vec![0x01, 0x50, 1, 84];
    let mut entry = |id: i8, name: &str, body: &[u8]| {
        p.push(name.len() as u8);
        p.push(id as u8);
        p.extend(name.as_bytes());
        p.extend(((body.len() + 2) as i16).to_le_bytes());
        p.extend(body);
    };
    entry(-1, "POINT", &[0]);
    entry(-2, "EVENT", &[0]);
    let mut rate = vec![4u8, 0];
    rate.extend(100f32.to_le_bytes());
    rate.push(0);
    entry(1, "RATE", &rate);
    let mut used = vec![2u8, 0];
    used.extend(1i16.to_le_bytes());
    used.push(0);
    entry(2, "USED", &used);
    let mut times = vec![4u8, 2, 2, 1];
    times.extend(1f32.to_le_bytes());
    times.extend(1.5f32.to_le_bytes());
    times.push(0);
    entry(2, "TIMES", &times);
    let mut labels = vec![0xff, 2, 11, 1];
    labels.extend(b"Foot Strike");
    labels.push(0);
    entry(2, "LABELS", &labels);
    let mut contexts = vec![0xff, 2, 4, 1];
    contexts.extend(b"Left");
    contexts.push(0);
    entry(2, "CONTEXTS", &contexts);
    let mut header = vec![0u8; 512];
    header[0] = 2;
    header[1] = 0x50;
    header[6..8].copy_from_slice(&1i16.to_le_bytes());
    header[8..10].copy_from_slice(&3i16.to_le_bytes());
    header[20..24].copy_from_slice(&100f32.to_le_bytes());
    header[298..300].copy_from_slice(&12345i16.to_le_bytes());
    p.resize(512, 0);
    header.extend(p);
    header
}
