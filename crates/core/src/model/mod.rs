//! The plant family, its nominal and uncertainty box, the IMC-PD controller and any PD, PI or
//! PID controller ([`controller`]).
//!
//! * Plant (Eqs. 1, 7): p(s, q) = K e^{-theta s} / (s (tau s + 1)), q = (K, tau, theta)
//!   (Eq. 9). Its frequency response is evaluated exactly, delay included (no Pade).
//! * Family (Section 2.1.3, Table 2): a list of identified members. The nominal p0 is the
//!   arithmetic mean of the members (Eq. 6) and the uncertainty box Q is the interval
//!   [min, max] of each parameter over the members (Eqs. 10, 11). A single member or a
//!   zero-width interval is a valid (degenerate) box.
//! * IMC-PD (Eqs. 18-20): Kc = 1 / (lambda K0), Ti -> infinity, Td = tau0, so that
//!   c(s) = Kc (1 + Td s) and the nominal loop is L0(s) = p0(s) c(s) = e^{-theta0 s} / (lambda s).
//!   T0 = L0 / (1 + L0) is the nominal complementary sensitivity; the uncertain loop is
//!   L(jw, q) = p(jw, q) c(jw).
//! * Gains: K is accepted within [`MIN_GAIN`] ..= [`MAX_GAIN`] (1e-100 to 1e100). The analysis
//!   depends on the gains only through K/K0, but it evaluates p(jw) and c(jw) = Kc (1 + jw Td),
//!   Kc = 1/(lambda K0), as separate numbers: a gain near 1e308 or 1e-308 makes one of them
//!   overflow or lose its digits (subnormal), and the results stop being true. Within the range
//!   both keep 200 decades of room for the frequency factors, far beyond any gain in any units.

pub mod controller;

pub use controller::{Controller, ControllerError, ControllerKind};

use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The Table 2 family of the paper, shipped with the program.
pub const TABLE2_CSV: &str = include_str!("../../../../assets/table2_family.csv");

/// Smallest gain K accepted (see the module docs).
pub const MIN_GAIN: f64 = 1e-100;
/// Largest gain K accepted (see the module docs).
pub const MAX_GAIN: f64 = 1e100;

/// Sampling period of the paper's experiments, T = 0.0084 s (Table 2).
pub const SAMPLING_PERIOD_S: f64 = 0.0084;

/// What goes wrong reading any CSV input of the program (families here, records in
/// `ident`): the message names the file and, past the reading, the line and the field.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CsvInputError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}: line {line}: {message}")]
    Csv {
        file: String,
        line: u64,
        message: String,
    },
    #[error("{file}: line {line}: field `{field}`: {message}")]
    Field {
        file: String,
        line: u64,
        field: String,
        message: String,
    },
    #[error("{file}: not a UTF-8 text file (invalid byte at offset {offset})")]
    NotText { file: String, offset: usize },
}

impl CsvInputError {
    /// A bad value in a field.
    pub fn field(file: &str, line: u64, field: &str, message: String) -> Self {
        Self::Field {
            file: file.to_string(),
            line,
            field: field.to_string(),
            message,
        }
    }

    /// A csv reader error, with its line and a readable message.
    pub fn from_csv(file: &str, e: &csv::Error) -> Self {
        let (line, message) = describe_csv_error(e);
        Self::Csv {
            file: file.to_string(),
            line,
            message,
        }
    }
}

/// Reads a text file (see [`decode_input_text`]); returns its text and its name for messages.
pub fn read_input_file(path: &Path) -> Result<(String, String), CsvInputError> {
    let file = path.display().to_string();
    match std::fs::read(path) {
        Ok(bytes) => Ok((decode_input_text(bytes, &file)?, file)),
        Err(e) => Err(CsvInputError::Io {
            file,
            message: e.to_string(),
        }),
    }
}

/// A file's bytes as text: UTF-8, a leading byte-order mark dropped; the error names the file
/// and the first byte that is not UTF-8. Every file the program reads goes through it (the
/// CLI's, the app's dialogs, the browser's picker).
pub fn decode_input_text(bytes: Vec<u8>, file: &str) -> Result<String, CsvInputError> {
    let mut text = String::from_utf8(bytes).map_err(|e| CsvInputError::NotText {
        file: file.to_string(),
        offset: e.utf8_error().valid_up_to(),
    })?;
    let bom = text.len() - strip_bom(&text).len();
    text.drain(..bom);
    Ok(text)
}

/// `text` without a leading UTF-8 byte-order mark (spreadsheets write one).
pub(crate) fn strip_bom(text: &str) -> &str {
    text.strip_prefix('\u{feff}').unwrap_or(text)
}

/// The 1-based lines of the records of one `text`, read in order: each record's line is
/// counted from the previous record's, so a file costs one pass over its bytes whatever its
/// number of records (the csv reader's own line count, and its offset, stop at the blank lines
/// before a record: they are skipped here).
pub(crate) struct LineCounter<'a> {
    bytes: &'a [u8],
    /// The byte up to which newlines are counted, and the line it is on.
    byte: usize,
    line: u64,
}

impl<'a> LineCounter<'a> {
    pub(crate) fn new(text: &'a str) -> Self {
        Self {
            bytes: text.as_bytes(),
            byte: 0,
            line: 1,
        }
    }

    /// The line of `record`, which starts at or after the previous record asked for.
    pub(crate) fn line_of(&mut self, record: &csv::StringRecord) -> u64 {
        let bytes = self.bytes;
        let mut byte = record
            .position()
            .map_or(0, |p| p.byte() as usize)
            .min(bytes.len());
        while byte < bytes.len() && matches!(bytes[byte], b'\n' | b'\r') {
            byte += 1;
        }
        if byte < self.byte {
            // Not in order: count from the start (never the case for a reader's records).
            self.byte = 0;
            self.line = 1;
        }
        self.line += bytes[self.byte..byte]
            .iter()
            .filter(|&&b| b == b'\n')
            .count() as u64;
        self.byte = byte;
        self.line
    }
}

/// The csv reader of every CSV input: fields trimmed, every row as long as the header.
pub(crate) fn csv_reader(text: &str) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(text.as_bytes())
}

/// Errors of the model layer: reading a family and checking parameters.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ModelError {
    /// Reading the file, the CSV syntax, a bad field: shared with the records of `ident`.
    #[error(transparent)]
    Input(#[from] CsvInputError),
    #[error(
        "{file}: the header lacks the column `{column}` (expected label,K,tau,theta[,amplitude_rev])"
    )]
    MissingColumn { file: String, column: String },
    #[error("{file}: the family has no members")]
    Empty { file: String },
    /// A parameter outside its field's bound ([`MemberField::bound`]).
    #[error("parameter `{}` = {value} must be {}", .field.name(), .field.bound())]
    BadParameter { field: MemberField, value: f64 },
    #[error("{file}: the mean of `{name}` over the members is not finite (values too large)")]
    MeanOverflow { file: String, name: &'static str },
    #[error("interval [{lo}, {hi}] must have finite ends with lo <= hi")]
    BadInterval { lo: f64, hi: f64 },
    #[error("lambda = {0} must be finite and > 0")]
    BadLambda(f64),
    #[error(
        "the IMC-PD gain Kc = 1/(lambda K0) is not a finite positive number for lambda = {lambda_s} s and K0 = {k0}"
    )]
    BadGain { lambda_s: f64, k0: f64 },
    #[error(
        "the IMC-PD's Kc = {kc}, Td = {td_s} s and lambda = {lambda_s} s must be finite and > 0"
    )]
    BadImcPd { lambda_s: f64, kc: f64, td_s: f64 },
}

/// The three uncertain parameters q = (K, tau, theta) of Eq. (9). Built only valid
/// ([`PlantParams::new`], serde through the same check): K within [`MIN_GAIN`] ..=
/// [`MAX_GAIN`], tau finite and > 0, theta finite and >= 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "PlantParamsFields")]
pub struct PlantParams {
    /// Gain K in rev/(unit s): output in rev, input in the controller's output units (as
    /// identified under unity P control; `sim` maps a unit to volts by the drive gain).
    #[serde(rename = "K")]
    k: f64,
    /// Time constant tau in seconds.
    tau: f64,
    /// Dead time theta in seconds (>= 0: a delay-free plant is valid).
    theta: f64,
}

/// The serialised form of [`PlantParams`], checked by [`PlantParams::new`] as it is read.
#[derive(Deserialize)]
struct PlantParamsFields {
    #[serde(rename = "K")]
    k: f64,
    tau: f64,
    theta: f64,
}

impl TryFrom<PlantParamsFields> for PlantParams {
    type Error = ModelError;

    fn try_from(f: PlantParamsFields) -> Result<Self, ModelError> {
        PlantParams::new(f.k, f.tau, f.theta)
    }
}

impl PlantParams {
    /// The plant (K, tau, theta), checked: K within [`MIN_GAIN`] ..= [`MAX_GAIN`], tau finite
    /// and > 0, theta finite and >= 0 (a delay-free plant is valid).
    pub fn new(k: f64, tau: f64, theta: f64) -> Result<Self, ModelError> {
        MemberField::K.check(k)?;
        MemberField::Tau.check(tau)?;
        MemberField::Theta.check(theta)?;
        Ok(Self { k, tau, theta })
    }

    /// This plant with one parameter set to `value`, checked as [`PlantParams::new`] does.
    pub fn with(self, param: Param, value: f64) -> Result<Self, ModelError> {
        let (mut k, mut tau, mut theta) = (self.k, self.tau, self.theta);
        match param {
            Param::K => k = value,
            Param::Tau => tau = value,
            Param::Theta => theta = value,
        }
        Self::new(k, tau, theta)
    }

    /// The gain K, rev/(unit s).
    pub fn k(&self) -> f64 {
        self.k
    }

    /// The time constant tau, s.
    pub fn tau(&self) -> f64 {
        self.tau
    }

    /// The dead time theta, s.
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// The value of one parameter (K in rev/(unit s), tau and theta in s).
    pub fn get(&self, param: Param) -> f64 {
        match param {
            Param::K => self.k,
            Param::Tau => self.tau,
            Param::Theta => self.theta,
        }
    }

    /// p(jw, q) = K e^{-j w theta} / (j w (1 + j w tau)), exact (Eq. 1).
    pub fn freq_response(&self, omega_rad_s: f64) -> Complex64 {
        let jw = Complex64::new(0.0, omega_rad_s);
        let delay = Complex64::from_polar(1.0, -omega_rad_s * self.theta);
        self.k * delay / (jw * (1.0 + jw * self.tau))
    }
}

/// One of the plant's three uncertain parameters: the gain K, the time constant tau, the
/// delay theta (the axes of the box Q, Eq. 10; the value set's edges vary one of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Param {
    #[serde(rename = "K")]
    K,
    #[serde(rename = "tau")]
    Tau,
    #[serde(rename = "theta")]
    Theta,
}

impl std::fmt::Display for Param {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Param {
    pub const ALL: [Param; 3] = [Param::K, Param::Tau, Param::Theta];

    /// The parameter's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            Param::K => "K",
            Param::Tau => "tau",
            Param::Theta => "theta",
        }
    }
}

/// The numbers of a family member, each with its bound: the one place where the bounds are
/// written (the CSV reader, [`Family::new`], the app's family table use it).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MemberField {
    /// K within [`MIN_GAIN`] ..= [`MAX_GAIN`].
    K,
    /// tau finite and > 0.
    Tau,
    /// theta finite and >= 0 (a delay-free plant is valid).
    Theta,
    /// The step amplitude the member was identified at, finite and > 0.
    AmplitudeRev,
}

impl MemberField {
    /// The field's name in files and messages.
    pub fn name(self) -> &'static str {
        match self {
            MemberField::K => Param::K.name(),
            MemberField::Tau => Param::Tau.name(),
            MemberField::Theta => Param::Theta.name(),
            MemberField::AmplitudeRev => "amplitude_rev",
        }
    }

    /// Whether `value` lies within the field's bound.
    pub fn admits(self, value: f64) -> bool {
        match self {
            MemberField::K => (MIN_GAIN..=MAX_GAIN).contains(&value),
            MemberField::Theta => value.is_finite() && value >= 0.0,
            MemberField::Tau | MemberField::AmplitudeRev => value.is_finite() && value > 0.0,
        }
    }

    /// The bound in words ("must be ...").
    pub fn bound(self) -> &'static str {
        match self {
            MemberField::K => {
                "within 1e-100 ..= 1e100 (gains beyond are not representable in the loop)"
            }
            MemberField::Theta => "finite and >= 0",
            MemberField::Tau | MemberField::AmplitudeRev => "finite and > 0",
        }
    }

    /// [`MemberField::admits`] as a [`ModelError::BadParameter`].
    pub fn check(self, value: f64) -> Result<(), ModelError> {
        if self.admits(value) {
            Ok(())
        } else {
            Err(ModelError::BadParameter { field: self, value })
        }
    }
}

/// A plant parameter's field, with its bound.
impl From<Param> for MemberField {
    fn from(param: Param) -> Self {
        match param {
            Param::K => MemberField::K,
            Param::Tau => MemberField::Tau,
            Param::Theta => MemberField::Theta,
        }
    }
}

/// A closed interval [lo, hi] of one parameter. Built only valid ([`Interval::new`], serde
/// through the same check): both ends finite, lo <= hi (lo == hi is a point).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "IntervalFields")]
pub struct Interval {
    lo: f64,
    hi: f64,
}

/// The serialised form of [`Interval`], checked by [`Interval::new`] as it is read.
#[derive(Deserialize)]
struct IntervalFields {
    lo: f64,
    hi: f64,
}

impl TryFrom<IntervalFields> for Interval {
    type Error = ModelError;

    fn try_from(f: IntervalFields) -> Result<Self, ModelError> {
        Interval::new(f.lo, f.hi)
    }
}

impl Interval {
    /// [lo, hi], checked: both finite, lo <= hi.
    pub fn new(lo: f64, hi: f64) -> Result<Self, ModelError> {
        if lo.is_finite() && hi.is_finite() && lo <= hi {
            Ok(Self { lo, hi })
        } else {
            Err(ModelError::BadInterval { lo, hi })
        }
    }

    /// The lower end.
    pub fn lo(&self) -> f64 {
        self.lo
    }

    /// The upper end.
    pub fn hi(&self) -> f64 {
        self.hi
    }

    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    pub fn contains(&self, v: f64) -> bool {
        v >= self.lo && v <= self.hi
    }

    /// The two bounds, lower first.
    pub fn bounds(&self) -> [f64; 2] {
        [self.lo, self.hi]
    }

    /// `v` put into [lo, hi]: the nearest end for a value outside, lo for a NaN.
    pub fn clamp(&self, v: f64) -> f64 {
        v.max(self.lo).min(self.hi)
    }
}

/// The uncertainty box Q of Eq. (10). Built only valid ([`ParamBox::new`], serde through the
/// same check): the ends of each interval within its parameter's bound, so that every point
/// of the box is a valid [`PlantParams`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ParamBoxFields")]
pub struct ParamBox {
    #[serde(rename = "K")]
    k: Interval,
    tau: Interval,
    theta: Interval,
}

/// The serialised form of [`ParamBox`], checked by [`ParamBox::new`] as it is read.
#[derive(Deserialize)]
struct ParamBoxFields {
    #[serde(rename = "K")]
    k: Interval,
    tau: Interval,
    theta: Interval,
}

impl TryFrom<ParamBoxFields> for ParamBox {
    type Error = ModelError;

    fn try_from(f: ParamBoxFields) -> Result<Self, ModelError> {
        ParamBox::new(f.k, f.tau, f.theta)
    }
}

impl ParamBox {
    /// The box K x tau x theta, checked: each interval's ends within its parameter's bound
    /// (as [`PlantParams::new`] checks them).
    pub fn new(k: Interval, tau: Interval, theta: Interval) -> Result<Self, ModelError> {
        for (field, iv) in [
            (MemberField::K, k),
            (MemberField::Tau, tau),
            (MemberField::Theta, theta),
        ] {
            field.check(iv.lo)?;
            field.check(iv.hi)?;
        }
        Ok(Self { k, tau, theta })
    }

    /// The gain's interval.
    pub fn k(&self) -> Interval {
        self.k
    }

    /// The time constant's interval.
    pub fn tau(&self) -> Interval {
        self.tau
    }

    /// The delay's interval.
    pub fn theta(&self) -> Interval {
        self.theta
    }

    /// The interval of one parameter.
    pub fn get(&self, param: Param) -> Interval {
        match param {
            Param::K => self.k,
            Param::Tau => self.tau,
            Param::Theta => self.theta,
        }
    }

    /// This box with the interval of `param` replaced, checked as [`ParamBox::new`] does.
    pub fn with(self, param: Param, iv: Interval) -> Result<Self, ModelError> {
        let (mut k, mut tau, mut theta) = (self.k, self.tau, self.theta);
        match param {
            Param::K => k = iv,
            Param::Tau => tau = iv,
            Param::Theta => theta = iv,
        }
        Self::new(k, tau, theta)
    }

    /// The member of the box at (K, tau, theta), each value put into its interval
    /// ([`Interval::clamp`]): valid, because the box's ends are.
    pub fn member(&self, k: f64, tau: f64, theta: f64) -> PlantParams {
        PlantParams {
            k: self.k.clamp(k),
            tau: self.tau.clamp(tau),
            theta: self.theta.clamp(theta),
        }
    }

    /// The 8 vertices, K's bound outermost, then tau's, theta's innermost (lower first).
    pub fn vertices(&self) -> [PlantParams; 8] {
        let at = |i: usize| {
            let pick = |iv: Interval, hi: bool| if hi { iv.hi } else { iv.lo };
            PlantParams {
                k: pick(self.k, i & 4 != 0),
                tau: pick(self.tau, i & 2 != 0),
                theta: pick(self.theta, i & 1 != 0),
            }
        };
        std::array::from_fn(at)
    }
}

/// One identified member of the family (a row of Table 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Member {
    pub label: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_rev: Option<f64>,
    #[serde(flatten)]
    pub params: PlantParams,
}

/// A family of plants: the members, from which the nominal and the box derive. Built only
/// valid ([`Family::new`], the CSV reader, serde through the same check): at least one member,
/// every parameter within its bound, a finite nominal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FamilyFields")]
pub struct Family {
    members: Vec<Member>,
}

/// The serialised form of [`Family`], checked by [`Family::new`] as it is read.
#[derive(Deserialize)]
struct FamilyFields {
    members: Vec<Member>,
}

impl TryFrom<FamilyFields> for Family {
    type Error = ModelError;

    fn try_from(fields: FamilyFields) -> Result<Self, ModelError> {
        Family::new(fields.members)
    }
}

impl Family {
    /// Table 2 of the paper.
    pub fn table2() -> Self {
        // Parsed once per process (share links and defaults ask for it often), then cloned.
        static TABLE2: std::sync::OnceLock<Family> = std::sync::OnceLock::new();
        TABLE2
            .get_or_init(|| {
                Self::from_csv_str(TABLE2_CSV, "assets/table2_family.csv")
                    .expect("the shipped Table 2 is valid")
            })
            .clone()
    }

    /// Reads a family CSV with the columns label,K,tau,theta and optionally amplitude_rev,
    /// in any order. `source` names the file in error messages.
    pub fn from_csv_str(text: &str, source: &str) -> Result<Self, ModelError> {
        let file = source.to_string();
        let text = strip_bom(text);
        if text.trim().is_empty() {
            return Err(ModelError::Empty { file });
        }
        let mut reader = csv_reader(text);
        let headers = reader.headers().map_err(|e| csv_error(&file, &e))?.clone();
        let col = |name: &str| headers.iter().position(|h| h.eq_ignore_ascii_case(name));
        let need = |name: &str| {
            col(name).ok_or_else(|| ModelError::MissingColumn {
                file: file.clone(),
                column: name.to_string(),
            })
        };
        let (i_label, i_k, i_tau, i_theta) =
            (need("label")?, need("K")?, need("tau")?, need("theta")?);
        let i_amp = col("amplitude_rev");
        let mut members = Vec::new();
        let mut lines = LineCounter::new(text);
        for record in reader.records() {
            let record = record.map_err(|e| csv_error(&file, &e))?;
            let line = lines.line_of(&record);
            if record.iter().all(|f| f.is_empty()) {
                continue;
            }
            let number = |idx: usize, field: MemberField| -> Result<f64, ModelError> {
                let raw = record.get(idx).unwrap_or("");
                let field_err = |message: String| {
                    ModelError::from(CsvInputError::field(&file, line, field.name(), message))
                };
                let v: f64 = raw
                    .parse()
                    .map_err(|_| field_err(format!("`{raw}` is not a number")))?;
                if !v.is_finite() {
                    return Err(field_err(format!("{raw} is not finite")));
                }
                if !field.admits(v) {
                    return Err(field_err(format!("{raw} must be {}", field.bound())));
                }
                Ok(v)
            };
            let params = PlantParams::new(
                number(i_k, MemberField::K)?,
                number(i_tau, MemberField::Tau)?,
                number(i_theta, MemberField::Theta)?,
            )?;
            let amplitude_rev = match i_amp {
                Some(i) if !record.get(i).unwrap_or("").is_empty() => {
                    Some(number(i, MemberField::AmplitudeRev)?)
                }
                _ => None,
            };
            members.push(Member {
                label: record.get(i_label).unwrap_or("").to_string(),
                amplitude_rev,
                params,
            });
        }
        Self::checked(members, &file)
    }

    /// A family of `members`, checked: at least one, an amplitude finite and > 0 (each
    /// member's [`PlantParams`] is valid as built), a finite nominal.
    pub fn new(members: Vec<Member>) -> Result<Self, ModelError> {
        Self::checked(members, "family")
    }

    /// [`Family::new`] with `file` named in its errors.
    fn checked(members: Vec<Member>, file: &str) -> Result<Self, ModelError> {
        if members.is_empty() {
            return Err(ModelError::Empty {
                file: file.to_string(),
            });
        }
        for m in &members {
            if let Some(a) = m.amplitude_rev {
                MemberField::AmplitudeRev.check(a)?;
            }
        }
        let family = Self { members };
        family.check_mean(file)?;
        Ok(family)
    }

    /// The members, in their order.
    pub fn members(&self) -> &[Member] {
        &self.members
    }

    /// The members, to edit and build a new family from ([`Family::new`]).
    pub fn into_members(self) -> Vec<Member> {
        self.members
    }

    /// This family with its members edited by `edit`, checked again as [`Family::new`] does.
    pub fn edited(self, edit: impl FnOnce(&mut Vec<Member>)) -> Result<Self, ModelError> {
        let mut members = self.members;
        edit(&mut members);
        Self::new(members)
    }

    /// The nominal must be finite: members near f64::MAX can overflow a sum.
    fn check_mean(&self, file: &str) -> Result<(), ModelError> {
        let [k, tau, theta] = self.mean();
        for (name, v) in [("K", k), ("tau", tau), ("theta", theta)] {
            if !v.is_finite() {
                return Err(ModelError::MeanOverflow {
                    file: file.to_string(),
                    name,
                });
            }
        }
        Ok(())
    }

    /// The arithmetic mean of each parameter over the members, summed as x_i / n so that
    /// members near f64::MAX do not overflow the sum.
    fn mean(&self) -> [f64; 3] {
        let n = self.members.len().max(1) as f64;
        let mean =
            |f: fn(&PlantParams) -> f64| self.members.iter().map(|m| f(&m.params) / n).sum::<f64>();
        [mean(|p| p.k), mean(|p| p.tau), mean(|p| p.theta)]
    }

    /// Reads a family CSV file.
    pub fn from_csv_path(path: &Path) -> Result<Self, ModelError> {
        let (text, file) = read_input_file(path)?;
        Self::from_csv_str(&text, &file)
    }

    /// Writes the family in the CSV format that [`Family::from_csv_str`] reads (header
    /// `label,amplitude_rev,K,tau,theta`, an empty amplitude where a member has none),
    /// through the csv crate's writer (a label with a comma, a quote or a line break is
    /// quoted); numbers in Rust's shortest round-trip form.
    pub fn write_csv<W: std::io::Write>(&self, out: W) -> Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(["label", "amplitude_rev", "K", "tau", "theta"])?;
        let mut row = crate::csv_out::FloatRow::default();
        for m in &self.members {
            w.write_field(&m.label)?;
            match m.amplitude_rev {
                Some(a) => row.field(&mut w, a)?,
                None => w.write_field("")?,
            }
            row.write(&mut w, &[m.params.k, m.params.tau, m.params.theta])?;
        }
        w.flush()?;
        Ok(())
    }

    /// [`Family::write_csv`] into a string.
    pub fn to_csv_string(&self) -> String {
        crate::csv_out::to_string(|buf| self.write_csv(buf))
    }

    /// The nominal plant: the arithmetic mean of the members (Eq. 6), summed as x_i / n so
    /// that members near f64::MAX do not overflow the sum. The mean of valid values is finite
    /// (the family's check) and within their bound but for the rounding of the sum at a bound
    /// (members all at K = 1e-100, or at a subnormal tau): such a mean is put into the box.
    pub fn nominal(&self) -> PlantParams {
        let [k, tau, theta] = self.mean();
        PlantParams::new(k, tau, theta).unwrap_or_else(|_| self.param_box().member(k, tau, theta))
    }

    /// The uncertainty box: [min, max] of each parameter over the members (Eq. 11). Valid:
    /// each end is a member's value.
    pub fn param_box(&self) -> ParamBox {
        let range = |f: fn(&PlantParams) -> f64| {
            let (lo, hi) = self
                .members
                .iter()
                .map(|m| f(&m.params))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                });
            Interval { lo, hi }
        };
        ParamBox {
            k: range(|p| p.k),
            tau: range(|p| p.tau),
            theta: range(|p| p.theta),
        }
    }

    /// The nominal and box together, as the analysis consumes them.
    pub fn uncertain_plant(&self) -> UncertainPlant {
        UncertainPlant {
            nominal: self.nominal(),
            param_box: self.param_box(),
        }
    }
}

fn csv_error(file: &str, e: &csv::Error) -> ModelError {
    CsvInputError::from_csv(file, e).into()
}

/// The line and a readable message of a csv reader error.
fn describe_csv_error(e: &csv::Error) -> (u64, String) {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    let message = match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            format!("{len} fields where the header has {expected_len}")
        }
        csv::ErrorKind::Utf8 { .. } => "not valid UTF-8".to_string(),
        _ => e.to_string(),
    };
    (line, message)
}

/// The nominal plant and the uncertainty box: what the robust analysis needs. Valid as built
/// ([`UncertainPlant::new`]): both parts are checked by their own constructors (the nominal
/// need not lie in the box: a family's mean may round an ulp outside it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UncertainPlant {
    nominal: PlantParams,
    param_box: ParamBox,
}

impl UncertainPlant {
    /// The nominal plant `nominal` with the uncertainty box `param_box`.
    pub fn new(nominal: PlantParams, param_box: ParamBox) -> Self {
        Self { nominal, param_box }
    }

    /// The nominal plant p0.
    pub fn nominal(&self) -> PlantParams {
        self.nominal
    }

    /// The uncertainty box Q.
    pub fn param_box(&self) -> ParamBox {
        self.param_box
    }
}

/// The IMC-PD controller c(s) = Kc (1 + Td s) of Eqs. (18-20). Built only valid
/// ([`ImcPd::design`], serde through a check of the same bounds): lambda, Kc and Td finite and
/// > 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ImcPdFields")]
pub struct ImcPd {
    /// IMC filter time constant lambda, seconds.
    lambda_s: f64,
    /// Proportional gain Kc = 1 / (lambda K0) (Eq. 18).
    kc: f64,
    /// Derivative time Td = tau0, seconds (Eq. 20). Ti -> infinity (Eq. 19).
    td_s: f64,
}

/// The serialised form of [`ImcPd`], checked as it is read.
#[derive(Deserialize)]
struct ImcPdFields {
    lambda_s: f64,
    kc: f64,
    td_s: f64,
}

impl TryFrom<ImcPdFields> for ImcPd {
    type Error = ModelError;

    fn try_from(f: ImcPdFields) -> Result<Self, ModelError> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if ok(f.lambda_s) && ok(f.kc) && ok(f.td_s) {
            Ok(Self {
                lambda_s: f.lambda_s,
                kc: f.kc,
                td_s: f.td_s,
            })
        } else {
            Err(ModelError::BadImcPd {
                lambda_s: f.lambda_s,
                kc: f.kc,
                td_s: f.td_s,
            })
        }
    }
}

impl ImcPd {
    /// The IMC-PD tuned on the nominal plant with filter time constant lambda.
    pub fn design(nominal: &PlantParams, lambda_s: f64) -> Result<Self, ModelError> {
        if !(lambda_s.is_finite() && lambda_s > 0.0) {
            return Err(ModelError::BadLambda(lambda_s));
        }
        let kc = 1.0 / (lambda_s * nominal.k);
        if !(kc.is_finite() && kc > 0.0) {
            return Err(ModelError::BadGain {
                lambda_s,
                k0: nominal.k,
            });
        }
        Ok(Self {
            lambda_s,
            kc,
            td_s: nominal.tau,
        })
    }

    /// The IMC filter time constant lambda, s.
    pub fn lambda_s(&self) -> f64 {
        self.lambda_s
    }

    /// The proportional gain Kc = 1 / (lambda K0).
    pub fn kc(&self) -> f64 {
        self.kc
    }

    /// The derivative time Td = tau0, s.
    pub fn td_s(&self) -> f64 {
        self.td_s
    }

    /// c(jw) = Kc (1 + j w Td).
    pub fn freq_response(&self, omega_rad_s: f64) -> Complex64 {
        self.kc * Complex64::new(1.0, omega_rad_s * self.td_s)
    }
}

/// L(jw, q) = p(jw, q) c(jw).
pub fn loop_response(q: &PlantParams, c: &ImcPd, omega_rad_s: f64) -> Complex64 {
    q.freq_response(omega_rad_s) * c.freq_response(omega_rad_s)
}

/// T0 = L0 / (1 + L0).
pub fn complementary_sensitivity(l0: Complex64) -> Complex64 {
    l0 / (1.0 + l0)
}

/// The nominal stability limit of the IMC-PD loop: L0 = e^{-theta0 s}/(lambda s) is stable
/// under unity feedback iff lambda > 2 theta0 / pi (0 for a delay-free nominal: then every
/// lambda > 0 is stable).
pub fn nominal_stability_limit(nominal: &PlantParams) -> f64 {
    2.0 * nominal.theta / std::f64::consts::PI
}

/// Where a family comes from: a CSV path, or the built-in Table 2.
pub fn load_family(path: Option<&PathBuf>) -> Result<Family, ModelError> {
    match path {
        Some(p) => Family::from_csv_path(p),
        None => Ok(Family::table2()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_of_a_bad_row_counts_blank_lines() {
        // header 1, blank 2 and 3, a on 4, blank 5, b on 6.
        let text = "label,K,tau,theta\n\n\na,2.6,0.25,0.1\n\nb,x,0.2,0.1\n";
        let err = Family::from_csv_str(text, "f.csv").unwrap_err().to_string();
        assert!(err.contains("line 6") && err.contains("`K`"), "{err}");
        let crlf = "label,K,tau,theta\r\n\r\na,2.6,-0.25,0.1\r\n";
        let err = Family::from_csv_str(crlf, "f.csv").unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("`tau`"), "{err}");
    }

    #[test]
    fn theta_zero_is_a_plant_and_negative_theta_is_not() {
        let f = Family::from_csv_str("label,K,tau,theta\na,2.6,0.25,0\n", "f.csv").unwrap();
        assert_eq!(f.nominal().theta(), 0.0);
        assert_eq!(nominal_stability_limit(&f.nominal()), 0.0);
        let err = Family::from_csv_str("label,K,tau,theta\na,2.6,0.25,-0.1\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(err.contains("must be finite and >= 0"), "{err}");
        let err = Family::from_csv_str("label,K,tau,theta\na,2.6,0,0.1\n", "f.csv")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("`tau`") && err.contains("must be finite and > 0"),
            "{err}"
        );
        assert!(PlantParams::new(1.0, 1.0, 0.0).is_ok());
        assert!(PlantParams::new(0.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn the_mean_of_huge_members_stays_finite() {
        let f = Family::from_csv_str("label,K,tau,theta\na,1,1e308,0.1\nb,1,1e308,0.1\n", "f.csv")
            .unwrap();
        assert_eq!(f.nominal().tau(), 1e308);
    }

    #[test]
    fn a_gain_outside_its_range_is_refused_with_its_line() {
        for k in ["1e307", "1.7e308", "1.0000001e100", "1e-307", "9.9e-101"] {
            let text = format!("label,K,tau,theta\na,2.6,0.25,0.1\nb,{k},0.25,0.1\n");
            let err = Family::from_csv_str(&text, "f.csv")
                .unwrap_err()
                .to_string();
            assert!(
                err.starts_with("f.csv: line 3: field `K`") && err.contains("1e-100 ..= 1e100"),
                "{k}: {err}"
            );
        }
        for k in ["1e100", "1e-100"] {
            let text = format!("label,K,tau,theta\na,{k},0.25,0.1\n");
            assert!(Family::from_csv_str(&text, "f.csv").is_ok(), "{k}");
        }
    }

    #[test]
    fn a_family_is_built_only_valid() {
        let member = |k: f64, tau: f64, theta: f64, amplitude_rev: Option<f64>| Member {
            label: "m".into(),
            amplitude_rev,
            params: PlantParams::new(k, tau, theta).unwrap(),
        };
        assert!(matches!(
            Family::new(Vec::new()),
            Err(ModelError::Empty { .. })
        ));
        let refused = |k: f64, tau: f64, theta: f64| match PlantParams::new(k, tau, theta) {
            Err(ModelError::BadParameter { field, .. }) => field.name(),
            other => panic!("{other:?}"),
        };
        assert_eq!(refused(0.0, 0.25, 0.1), "K");
        assert_eq!(refused(2.6, 0.0, 0.1), "tau");
        assert_eq!(refused(2.6, 0.25, -1e-9), "theta");
        assert_eq!(refused(2.6, 0.25, f64::NAN), "theta");
        match Family::new(vec![
            member(2.6, 0.25, 0.1, None),
            member(2.6, 0.25, 0.1, Some(0.0)),
        ]) {
            Err(ModelError::BadParameter { field, .. }) => {
                assert_eq!(field, MemberField::AmplitudeRev)
            }
            other => panic!("{other:?}"),
        }
        // Members near f64::MAX: the mean, summed as x_i / n, stays finite.
        assert!(
            Family::new(vec![
                member(1e100, f64::MAX, 0.1, None),
                member(1e100, f64::MAX, 0.1, None)
            ])
            .is_ok()
        );
        // Read from JSON through the same check: the error names the field and its place.
        let bad = r#"{"members": [{"label": "a", "K": 2.6, "tau": -0.25, "theta": 0.1}]}"#;
        let e = serde_json::from_str::<Family>(bad).unwrap_err().to_string();
        assert!(e.contains("tau") && e.contains("finite and > 0"), "{e}");
        let good = r#"{"members": [{"label": "a", "K": 2.6, "tau": 0.25, "theta": 0.1}]}"#;
        let f: Family = serde_json::from_str(good).unwrap();
        assert_eq!(f.members().len(), 1);
        // An edit is checked again.
        assert!(Family::table2().edited(|ms| ms.clear()).is_err());
        assert!(Family::table2().edited(|ms| ms.truncate(2)).is_ok());
    }

    #[test]
    fn intervals_boxes_and_imc_pds_are_built_only_valid() {
        assert!(Interval::new(1.0, 1.0).is_ok());
        for (lo, hi) in [(2.0, 1.0), (f64::NAN, 1.0), (0.0, f64::INFINITY)] {
            assert!(matches!(
                Interval::new(lo, hi),
                Err(ModelError::BadInterval { .. })
            ));
        }
        let iv = |lo: f64, hi: f64| Interval::new(lo, hi).unwrap();
        assert!(ParamBox::new(iv(1.0, 2.0), iv(0.1, 0.2), iv(0.0, 0.1)).is_ok());
        assert!(ParamBox::new(iv(1.0, 2.0), iv(0.0, 0.2), iv(0.0, 0.1)).is_err());
        assert!(ParamBox::new(iv(1.0, 2.0), iv(0.1, 0.2), iv(-0.1, 0.1)).is_err());
        let b = Family::table2().param_box();
        let q = b.member(f64::NAN, 1e9, -1.0);
        assert_eq!(
            [q.k(), q.tau(), q.theta()],
            [b.k().lo(), b.tau().hi(), b.theta().lo()]
        );
        // Serde goes through the same checks, in the same forms.
        let text = serde_json::to_string(&Family::table2().uncertain_plant()).unwrap();
        let back: UncertainPlant = serde_json::from_str(&text).unwrap();
        assert_eq!(back, Family::table2().uncertain_plant());
        assert_eq!(
            serde_json::to_string(&PlantParams::new(2.6, 0.25, 0.1).unwrap()).unwrap(),
            r#"{"K":2.6,"tau":0.25,"theta":0.1}"#
        );
        assert!(serde_json::from_str::<Interval>(r#"{"lo": 2, "hi": 1}"#).is_err());
        assert!(serde_json::from_str::<PlantParams>(r#"{"K": 0, "tau": 1, "theta": 0}"#).is_err());
        let c = ImcPd::design(&Family::table2().nominal(), 0.265).unwrap();
        let back: ImcPd = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
        assert_eq!(back, c);
        assert!(
            serde_json::from_str::<ImcPd>(r#"{"lambda_s": 0.2, "kc": -1, "td_s": 0.2}"#).is_err()
        );
    }
}
