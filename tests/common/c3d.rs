//! A small C3D writer of the tests' own, written from c3d.org's format description and
//! independent of the reader under test: an Intel-format file with float points, the events
//! in the EVENT parameter group as Vicon Nexus writes them (EVENT:TIMES 2 x N, minutes then
//! seconds) and, where asked, in the header's slots as well. c3dio's writer cannot make such
//! files: it fills the header and panics beyond 30 events.

/// What to write.
pub struct Spec {
    /// Point frame rate, Hz.
    pub rate: f32,
    /// The header's first frame, 1-based.
    pub first_frame: u16,
    /// POINT:LABELS.
    pub labels: Vec<String>,
    /// Per frame, per point: x, y, z and whether the point is valid (a residual of -1 if not).
    pub frames: Vec<Vec<([f32; 3], bool)>>,
    /// The EVENT group's events: time (s), label, context. Empty: no TIMES at all.
    pub events: Vec<(f64, String, String)>,
    /// Events in the header's slots: time (s) and 4-character id.
    pub header_events: Vec<(f32, [u8; 4])>,
    /// EVENT:USED, when it should differ from the number of events.
    pub used_override: Option<i16>,
    /// POINT:UNITS.
    pub units: String,
    /// PROCESSING:Bodymass and Height.
    pub processing: Vec<(String, f32)>,
}

impl Spec {
    /// A spec of these labels at 100 Hz from frame 1, nothing else.
    pub fn new(labels: &[&str]) -> Spec {
        Spec {
            rate: 100.0,
            first_frame: 1,
            labels: labels.iter().map(|l| l.to_string()).collect(),
            frames: Vec::new(),
            events: Vec::new(),
            header_events: Vec::new(),
            used_override: None,
            units: "mm".into(),
            processing: Vec::new(),
        }
    }
}

/// The parameter section's entries, written in order.
struct Section {
    bytes: Vec<u8>,
    last_offset_at: Option<usize>,
}

impl Section {
    fn entry(&mut self, id: i8, name: &str, body: &[u8]) {
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend(name.as_bytes());
        self.last_offset_at = Some(self.bytes.len());
        // the offset counts from its own first byte to the next entry
        self.bytes
            .extend(((body.len() + 2 + 1) as i16).to_le_bytes());
        self.bytes.extend(body);
        self.bytes.push(0); // no description
    }
    fn group(&mut self, id: i8, name: &str) {
        self.entry(-id, name, &[]);
    }
    fn param(&mut self, group: i8, name: &str, kind: i8, dims: &[usize], data: &[u8]) {
        let mut body = vec![kind as u8, dims.len() as u8];
        body.extend(dims.iter().map(|d| *d as u8));
        body.extend(data);
        self.entry(group, name, &body);
    }
    fn int(&mut self, group: i8, name: &str, v: i16) {
        self.param(group, name, 2, &[], &v.to_le_bytes());
    }
    fn real(&mut self, group: i8, name: &str, v: f32) {
        self.param(group, name, 4, &[], &v.to_le_bytes());
    }
    fn strings(&mut self, group: i8, name: &str, v: &[String]) {
        let w = v.iter().map(|s| s.len()).max().unwrap_or(1).max(1);
        let mut data = Vec::new();
        for s in v {
            let mut b = s.as_bytes().to_vec();
            b.resize(w, b' ');
            data.extend(b);
        }
        self.param(group, name, -1, &[w, v.len()], &data);
    }
}

/// The file's bytes.
pub fn write(spec: &Spec) -> Vec<u8> {
    let (point, analog, event, processing) = (1i8, 2i8, 3i8, 4i8);
    let n = spec.labels.len();
    let frames = spec.frames.len();
    let mut s = Section {
        bytes: Vec::new(),
        last_offset_at: None,
    };
    s.group(point, "POINT");
    s.group(analog, "ANALOG");
    s.group(event, "EVENT");
    s.group(processing, "PROCESSING");
    s.int(point, "USED", n as i16);
    s.int(point, "FRAMES", frames as i16);
    s.real(point, "SCALE", -1.0);
    s.real(point, "RATE", spec.rate);
    s.strings(point, "LABELS", &spec.labels);
    s.strings(point, "DESCRIPTIONS", &vec![String::new(); n]);
    s.param(
        point,
        "UNITS",
        -1,
        &[spec.units.len()],
        spec.units.as_bytes(),
    );
    s.int(analog, "USED", 0);
    let used = spec.used_override.unwrap_or(spec.events.len() as i16);
    s.int(event, "USED", used);
    if !spec.events.is_empty() {
        let mut times = Vec::new();
        for (t, _, _) in &spec.events {
            let minutes = (t / 60.0).floor();
            times.extend((minutes as f32).to_le_bytes());
            times.extend(((t - 60.0 * minutes) as f32).to_le_bytes());
        }
        s.param(event, "TIMES", 4, &[2, spec.events.len()], &times);
        let labels: Vec<String> = spec.events.iter().map(|e| e.1.clone()).collect();
        let contexts: Vec<String> = spec.events.iter().map(|e| e.2.clone()).collect();
        s.strings(event, "LABELS", &labels);
        s.strings(event, "CONTEXTS", &contexts);
    }
    for (name, v) in &spec.processing {
        s.real(processing, name, *v);
    }
    // DATA_START is known once the section's size is: written last, before the end mark
    let blocks = (s.bytes.len() + 4 + 32).div_ceil(512);
    let data_start = 2 + blocks;
    s.int(point, "DATA_START", data_start as i16);
    if let Some(at) = s.last_offset_at {
        s.bytes[at..at + 2].copy_from_slice(&0i16.to_le_bytes());
    }
    let mut params = vec![0x01, 0x50, blocks as u8, 84];
    params.extend(&s.bytes);
    params.resize(blocks * 512, 0);

    let mut header = vec![0u8; 512];
    let mut word = |n: usize, v: i16| header[2 * (n - 1)..2 * n].copy_from_slice(&v.to_le_bytes());
    word(2, n as i16);
    word(3, 0);
    word(4, spec.first_frame as i16);
    word(5, (spec.first_frame as usize + frames - 1) as i16);
    word(6, 10);
    word(9, data_start as i16);
    word(10, 0);
    word(150, 12345);
    word(151, spec.header_events.len() as i16);
    header[0] = 2;
    header[1] = 0x50;
    header[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    header[20..24].copy_from_slice(&spec.rate.to_le_bytes());
    for (i, (t, id)) in spec.header_events.iter().enumerate() {
        header[304 + 4 * i..308 + 4 * i].copy_from_slice(&t.to_le_bytes());
        header[396 + 4 * i..400 + 4 * i].copy_from_slice(id);
    }

    let mut data = Vec::new();
    for frame in &spec.frames {
        for (p, valid) in frame {
            for v in p {
                data.extend(v.to_le_bytes());
            }
            data.extend((if *valid { 0.0f32 } else { -1.0 }).to_le_bytes());
        }
    }
    let mut out = header;
    out.extend(params);
    out.extend(data);
    out.resize(out.len().div_ceil(512) * 512, 0);
    out
}
