//! PLY point clouds: ASCII and binary little-endian in, binary little-endian out.
//!
//! Only what lfd uses is kept from a file: vertex positions, optional colours and
//! optional class probabilities `prob_0..prob_{K-1}`. Every other element and property
//! is still decoded, both so that the body offsets stay right and so that a damaged
//! file is reported instead of silently yielding shifted data.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::fs;
use std::io;
use std::path::Path;

/// A point cloud as lfd reads and writes it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PointCloud {
    /// Vertex positions.
    pub points: Vec<[f64; 3]>,
    /// Per-point colour, when the file has red/green/blue.
    pub colors: Option<Vec<[u8; 3]>>,
    /// Per-point class probabilities `prob_0..prob_{K-1}`: (K, row-major N×K values).
    pub probabilities: Option<(usize, Vec<f64>)>,
    /// Every other scalar vertex property (pixel coordinates, ground truth, normals...):
    /// name and one value per point, in file order. Written as 32-bit floats.
    pub extra: Vec<(String, Vec<f64>)>,
}

/// What is wrong with a PLY file, or with a cloud about to be written.
///
/// Messages name the header line, element index and property involved but never the
/// path: callers add that, since they know how the file was named to the user.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlyError {
    /// Reading the file, or writing and renaming the output, failed.
    #[error("{action}")]
    Io {
        /// The step that failed.
        action: &'static str,
        /// The underlying failure.
        #[source]
        source: io::Error,
    },
    /// An extra property cannot be written under its name.
    #[error(
        "property `{name}`: a name of printable characters, not x/y/z/red/green/blue/prob_K and not repeated, expected"
    )]
    ExtraName {
        /// The name.
        name: String,
    },
    /// An extra property has the wrong number of values.
    #[error("property `{name}`: {found} values for {points} points")]
    ExtraLength {
        /// The name.
        name: String,
        /// Points in the cloud.
        points: usize,
        /// Values given.
        found: usize,
    },
    /// The input has no bytes at all.
    #[error("empty input")]
    Empty,
    /// The first line is not `ply`.
    #[error("not a PLY file: the first line is not `ply`")]
    NotPly,
    /// A header line is not valid text.
    #[error("header line {line} is not valid text")]
    HeaderNotText {
        /// 1-based header line number.
        line: usize,
    },
    /// The header never says how the body is encoded.
    #[error("header has no `format` line")]
    MissingFormat,
    /// The `format` line is not one of the known ones.
    #[error("header line {line}: expected `format ascii 1.0` or `format binary_little_endian 1.0`, found `{found}`")]
    BadFormat {
        /// 1-based header line number.
        line: usize,
        /// The line as found.
        found: String,
    },
    /// A known PLY format this reader does not decode.
    #[error("header line {line}: format {format} is not supported (only ascii and binary_little_endian are)")]
    UnsupportedFormat {
        /// 1-based header line number.
        line: usize,
        /// The format name.
        format: String,
    },
    /// A property type that PLY does not define.
    #[error("header line {line}: unknown property type `{name}`")]
    UnknownType {
        /// 1-based header line number.
        line: usize,
        /// The type as written.
        name: String,
    },
    /// A header line that does not have the shape its keyword requires.
    #[error("header line {line}: {reason}")]
    MalformedHeader {
        /// 1-based header line number.
        line: usize,
        /// What was expected and what was found.
        reason: String,
    },
    /// An element count that is not a non-negative integer.
    #[error("header line {line}: count `{found}` of element `{element}` is not a number")]
    BadCount {
        /// 1-based header line number.
        line: usize,
        /// The element name.
        element: String,
        /// The count as written.
        found: String,
    },
    /// Two properties of one element share a name.
    #[error("header line {line}: element `{element}` already has a property `{name}`")]
    DuplicateProperty {
        /// 1-based header line number.
        line: usize,
        /// The element name.
        element: String,
        /// The repeated property name.
        name: String,
    },
    /// A second `vertex` element, which would make the point set ambiguous.
    #[error("header line {line}: a second `vertex` element")]
    DuplicateVertexElement {
        /// 1-based header line number.
        line: usize,
    },
    /// The header is not closed by `end_header`.
    #[error("header has no `end_header` line")]
    MissingEndHeader,
    /// The header declares no `vertex` element.
    #[error("header declares no `vertex` element")]
    MissingVertexElement,
    /// Some of `x`, `y`, `z` are not vertex properties.
    #[error("vertex element lacks required property {missing}")]
    MissingCoordinate {
        /// The missing names, comma separated.
        missing: String,
    },
    /// Only some of `red`, `green`, `blue` are vertex properties.
    #[error("vertex element has {present} but not {missing}: colours need red, green and blue together")]
    PartialColor {
        /// The colour channels present, comma separated.
        present: String,
        /// The colour channels missing, comma separated.
        missing: String,
    },
    /// A colour channel stored as a floating-point type.
    #[error("vertex property `{name}` has type {ty}; colour channels must have an integer type")]
    ColorType {
        /// The channel name.
        name: String,
        /// The declared type.
        ty: &'static str,
    },
    /// A coordinate, colour channel or probability declared as a list.
    #[error("vertex property `{name}` is a list; it must be a single number")]
    UnexpectedList {
        /// The property name.
        name: String,
    },
    /// Probability properties that are not numbered contiguously from 0.
    #[error("vertex property prob_{missing} is missing but prob_{present} exists")]
    ProbabilityGap {
        /// The first absent class index.
        missing: usize,
        /// A class index above it that is present.
        present: usize,
    },
    /// A binary body that ends before the declared elements do.
    #[error(
        "truncated: {element} element needs {}{missing} bytes more ({element} {index} of {count} is incomplete)",
        if *.exact { "" } else { "at least " }
    )]
    Truncated {
        /// The element being read.
        element: String,
        /// 0-based index of the first incomplete instance.
        index: usize,
        /// The declared instance count.
        count: usize,
        /// Bytes missing (a lower bound unless `exact`).
        missing: usize,
        /// Whether `missing` is exact; elements with lists only give a lower bound.
        exact: bool,
    },
    /// An ASCII line with the wrong number of values for its element.
    #[error("{element} {index}: expected {expected} values, found {found}")]
    ValueCount {
        /// The element being read.
        element: String,
        /// 0-based instance index.
        index: usize,
        /// Values the declared properties need (as far as list lengths are known).
        expected: usize,
        /// Values on the line.
        found: usize,
    },
    /// An ASCII body that ends before the declared elements do.
    #[error("unexpected end of file: {element} {index} of {count} is missing")]
    UnexpectedEof {
        /// The element being read.
        element: String,
        /// 0-based index of the first missing instance.
        index: usize,
        /// The declared instance count.
        count: usize,
    },
    /// An ASCII value that does not parse as its property's type.
    #[error("{element} {index}: property `{property}`: `{text}` is not a valid {ty}")]
    BadNumber {
        /// The element being read.
        element: String,
        /// 0-based instance index.
        index: usize,
        /// The property name.
        property: String,
        /// The declared type.
        ty: &'static str,
        /// The offending text (shortened when long).
        text: String,
    },
    /// A list whose length prefix is negative.
    #[error("{element} {index}: list `{property}` has negative length {length}")]
    NegativeListLength {
        /// The element being read.
        element: String,
        /// 0-based instance index.
        index: usize,
        /// The list property name.
        property: String,
        /// The length as stored.
        length: i64,
    },
    /// A coordinate or probability that is NaN or infinite.
    #[error("vertex {index}: {property} is not finite")]
    NotFinite {
        /// 0-based vertex index.
        index: usize,
        /// The property name.
        property: String,
    },
    /// A probability below zero.
    #[error("vertex {index}: {property} is negative ({value:?})")]
    NegativeProbability {
        /// 0-based vertex index.
        index: usize,
        /// The property name.
        property: String,
        /// The value found.
        value: f64,
    },
    /// A colour channel value that does not fit a byte.
    #[error("vertex {index}: {property} = {value} is outside 0..=255")]
    ColorRange {
        /// 0-based vertex index.
        index: usize,
        /// The channel name.
        property: String,
        /// The value found.
        value: i64,
    },
    /// A cloud to write whose colour count differs from its point count.
    #[error("cloud has {found} colours for {points} points")]
    ColorLength {
        /// Number of points.
        points: usize,
        /// Number of colours.
        found: usize,
    },
    /// A cloud to write whose probability table does not have N×K values.
    #[error("cloud has {found} probability values for {points} points × {classes} classes")]
    ProbabilityLength {
        /// Number of points.
        points: usize,
        /// Declared class count K.
        classes: usize,
        /// Number of values.
        found: usize,
    },
    /// A cloud to write with a probability table of zero classes, which PLY cannot express.
    #[error("cloud has probabilities with zero classes")]
    NoClasses,
    /// A probability too large for the 32-bit float it is written as.
    #[error("vertex {index}: {property} = {value:?} does not fit the 32-bit float it is written as")]
    ProbabilityOverflow {
        /// 0-based vertex index.
        index: usize,
        /// The property name.
        property: String,
        /// The value found.
        value: f64,
    },
}

/// Reads a PLY point cloud from memory.
///
/// Elements other than `vertex` are checked and skipped; bytes after the last element
/// are ignored. A vertex element with zero instances gives an empty cloud.
///
/// # Errors
///
/// Any [`PlyError`] but [`PlyError::Io`] and the write-side checks, naming the header
/// line or the element instance and property that is wrong.
pub fn parse(bytes: &[u8]) -> Result<PointCloud, PlyError> {
    let header = parse_header(bytes)?;
    let (vertex, element) =
        header.elements.iter().enumerate().find(|(_, e)| e.name == "vertex").ok_or(PlyError::MissingVertexElement)?;
    // Checked before the body, so that a header without usable vertices fails fast.
    let plan = VertexPlan::new(element)?;
    let body = bytes.get(header.body_start..).unwrap_or_default();
    match header.format {
        Format::Ascii => decode(&mut AsciiBody::new(body), &header.elements, vertex, &plan),
        Format::BinaryLittleEndian => decode(&mut BinaryBody::new(body), &header.elements, vertex, &plan),
    }
}

/// Reads a PLY point cloud from a file.
///
/// # Errors
///
/// [`PlyError::Io`] when the file cannot be read, otherwise as [`parse`].
pub fn read(path: &Path) -> Result<PointCloud, PlyError> {
    let bytes = fs::read(path).map_err(io_error("cannot read the file"))?;
    parse(&bytes)
}

/// Encodes a cloud as binary little-endian PLY: `x y z` as double, `red green blue` as
/// uchar when there are colours, `prob_k` as float when there are probabilities.
///
/// Lengths are not checked here ([`write()`] does): a missing colour or probability is
/// written as zero so that the output is always well-formed.
#[must_use]
pub fn to_bytes(cloud: &PointCloud) -> Vec<u8> {
    let n = cloud.points.len();
    let classes = cloud.probabilities.as_ref().map_or(0, |(k, _)| *k);
    let color_properties =
        if cloud.colors.is_some() { "property uchar red\nproperty uchar green\nproperty uchar blue\n" } else { "" };
    let mut prob_properties = (0..classes).fold(String::new(), |mut text, k| {
        // Formatting into a String cannot fail.
        let _ = writeln!(text, "property float prob_{k}");
        text
    });
    for (name, _) in &cloud.extra {
        let _ = writeln!(prob_properties, "property float {name}");
    }
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex {n}\n\
         property double x\nproperty double y\nproperty double z\n\
         {color_properties}{prob_properties}end_header\n"
    );

    let stride =
        (classes + cloud.extra.len()).saturating_mul(4).saturating_add(if cloud.colors.is_some() { 27 } else { 24 });
    let mut out = Vec::new();
    // Only a hint: an absurd class count must not abort on a capacity overflow here.
    let _ = out.try_reserve_exact(n.saturating_mul(stride).saturating_add(header.len()));
    out.extend_from_slice(header.as_bytes());
    for (i, point) in cloud.points.iter().enumerate() {
        for c in point {
            out.extend_from_slice(&c.to_le_bytes());
        }
        if let Some(colors) = &cloud.colors {
            out.extend_from_slice(&colors.get(i).copied().unwrap_or_default());
        }
        if let Some((k, values)) = &cloud.probabilities {
            let start = i.checked_mul(*k);
            for j in 0..*k {
                let p = start.and_then(|s| s.checked_add(j)).and_then(|at| values.get(at)).copied().unwrap_or(0.0);
                out.extend_from_slice(&narrow(p).to_le_bytes());
            }
        }
        for (_, values) in &cloud.extra {
            out.extend_from_slice(&narrow(values.get(i).copied().unwrap_or(0.0)).to_le_bytes());
        }
    }
    out
}

/// Writes a cloud as binary little-endian PLY (see [`to_bytes`]), atomically.
///
/// The bytes go to `.<file>.tmp-<pid>` in the target's directory, are synced, and the
/// temporary file is then renamed over the target, so readers see either the old file
/// or the complete new one. On failure the temporary file is removed.
///
/// # Errors
///
/// [`PlyError::ColorLength`], [`PlyError::ProbabilityLength`], [`PlyError::NoClasses`],
/// [`PlyError::NotFinite`], [`PlyError::NegativeProbability`],
/// [`PlyError::ProbabilityOverflow`], [`PlyError::ExtraName`] or [`PlyError::ExtraLength`]
/// when the cloud could not be read back faithfully (nothing is written then; extra
/// columns are stored as 32-bit floats, as read back); [`PlyError::Io`] when a file step
/// fails.
pub fn write(path: &Path, cloud: &PointCloud) -> Result<(), PlyError> {
    crate::output::write_atomic(path, &encode(cloud)?).map_err(io_error("cannot write the output file"))
}

/// The file form of `cloud` ([`to_bytes`]) after checking that it reads back as the same
/// cloud.
pub fn encode(cloud: &PointCloud) -> Result<Vec<u8>, PlyError> {
    validate(cloud)?;
    Ok(to_bytes(cloud))
}

/// The probabilities are stored as 32-bit floats, the usual width for PLY scalar
/// attributes; precision beyond that is not meaningful for class probabilities.
#[allow(clippy::cast_possible_truncation)]
fn narrow(value: f64) -> f32 {
    value as f32
}

fn io_error(action: &'static str) -> impl FnOnce(io::Error) -> PlyError {
    move |source| PlyError::Io { action, source }
}

/// Rejects clouds whose file would not read back as the same cloud.
fn validate(cloud: &PointCloud) -> Result<(), PlyError> {
    let n = cloud.points.len();
    let mut seen = HashSet::new();
    for (name, values) in &cloud.extra {
        let reserved =
            COORDS.contains(&name.as_str()) || CHANNELS.contains(&name.as_str()) || probability_class(name).is_some();
        if name.is_empty() || name.bytes().any(|b| !b.is_ascii_graphic()) || reserved || !seen.insert(name.as_str()) {
            return Err(PlyError::ExtraName { name: name.clone() });
        }
        if values.len() != n {
            return Err(PlyError::ExtraLength { name: name.clone(), points: n, found: values.len() });
        }
    }
    if let Some(colors) = &cloud.colors
        && colors.len() != n
    {
        return Err(PlyError::ColorLength { points: n, found: colors.len() });
    }
    for (index, p) in cloud.points.iter().enumerate() {
        for (c, name) in p.iter().zip(["x", "y", "z"]) {
            if !c.is_finite() {
                return Err(PlyError::NotFinite { index, property: name.to_owned() });
            }
        }
    }
    if let Some((k, values)) = &cloud.probabilities {
        if *k == 0 {
            return Err(PlyError::NoClasses);
        }
        if n.checked_mul(*k) != Some(values.len()) {
            return Err(PlyError::ProbabilityLength { points: n, classes: *k, found: values.len() });
        }
        for (i, &value) in values.iter().enumerate() {
            let (index, class) = (i / k, i % k);
            let property = || format!("prob_{class}");
            if !value.is_finite() {
                return Err(PlyError::NotFinite { index, property: property() });
            }
            if value < 0.0 {
                return Err(PlyError::NegativeProbability { index, property: property(), value });
            }
            if !narrow(value).is_finite() {
                return Err(PlyError::ProbabilityOverflow { index, property: property(), value });
            }
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Header

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    BinaryLittleEndian,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }

    /// Decodes a little-endian value from the start of `bytes`; `None` if too short.
    fn decode_le(self, bytes: &[u8]) -> Option<Value> {
        Some(match self {
            Self::I8 => Value::int(i8::from_le_bytes(*bytes.first_chunk()?)),
            Self::U8 => Value::int(u8::from_le_bytes(*bytes.first_chunk()?)),
            Self::I16 => Value::int(i16::from_le_bytes(*bytes.first_chunk()?)),
            Self::U16 => Value::int(u16::from_le_bytes(*bytes.first_chunk()?)),
            Self::I32 => Value::int(i32::from_le_bytes(*bytes.first_chunk()?)),
            Self::U32 => Value::int(u32::from_le_bytes(*bytes.first_chunk()?)),
            Self::F32 => Value::float(f64::from(f32::from_le_bytes(*bytes.first_chunk()?))),
            Self::F64 => Value::float(f64::from_le_bytes(*bytes.first_chunk()?)),
        })
    }

    /// Parses an ASCII value; integers outside the type's range are rejected.
    fn parse_text(self, text: &str) -> Option<Value> {
        match self {
            Self::I8 => text.parse::<i8>().ok().map(Value::int),
            Self::U8 => text.parse::<u8>().ok().map(Value::int),
            Self::I16 => text.parse::<i16>().ok().map(Value::int),
            Self::U16 => text.parse::<u16>().ok().map(Value::int),
            Self::I32 => text.parse::<i32>().ok().map(Value::int),
            Self::U32 => text.parse::<u32>().ok().map(Value::int),
            Self::F32 | Self::F64 => text.parse::<f64>().ok().map(Value::float),
        }
    }
}

/// A decoded scalar. Integers are also kept exactly, so that colour channels and list
/// lengths need no float-to-integer conversion.
#[derive(Debug, Clone, Copy)]
struct Value {
    float: f64,
    /// `Some` exactly for the integer types.
    int: Option<i64>,
}

impl Value {
    fn int<T: Copy + Into<f64> + Into<i64>>(v: T) -> Self {
        Self { float: v.into(), int: Some(v.into()) }
    }

    fn float(float: f64) -> Self {
        Self { float, int: None }
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

impl Property {
    /// Bytes the property takes at the least in a binary body (an empty list for lists).
    fn min_size(&self) -> usize {
        match self.kind {
            Kind::Scalar(t) | Kind::List { count: t, .. } => t.size(),
        }
    }
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    /// Bytes per instance in a binary body, when no property is a list.
    fn fixed_stride(&self) -> Option<usize> {
        self.properties.iter().try_fold(0, |acc, p| match p.kind {
            Kind::Scalar(t) => Some(acc + t.size()),
            Kind::List { .. } => None,
        })
    }

    fn min_stride(&self) -> usize {
        self.properties.iter().map(Property::min_size).sum()
    }
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Offset of the first body byte.
    body_start: usize,
}

/// The line of `bytes` starting at `pos`, without its `\n`, and the offset of the line
/// after it; `None` at the end of the input.
fn next_line(bytes: &[u8], pos: usize) -> Option<(&[u8], usize)> {
    let rest = bytes.get(pos..).filter(|r| !r.is_empty())?;
    Some(
        rest.iter()
            .position(|&b| b == b'\n')
            .map_or((rest, bytes.len()), |end| (rest.get(..end).unwrap_or_default(), pos + end + 1)),
    )
}

fn parse_header(bytes: &[u8]) -> Result<Header, PlyError> {
    let (first, mut pos) = next_line(bytes, 0).ok_or(PlyError::Empty)?;
    if first.trim_ascii_end() != b"ply" {
        return Err(PlyError::NotPly);
    }
    let mut line = 1;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    // Sets rather than scans, so that a header with very many properties or elements
    // costs linear, not quadratic, time.
    let mut property_names: HashSet<String> = HashSet::new();
    let mut seen_vertex = false;
    loop {
        let (raw, next) = next_line(bytes, pos).ok_or(PlyError::MissingEndHeader)?;
        pos = next;
        line += 1;
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let text = std::str::from_utf8(raw).map_err(|_| PlyError::HeaderNotText { line })?;
        let words: Vec<&str> = text.split_ascii_whitespace().collect();
        let malformed = |reason: String| PlyError::MalformedHeader { line, reason };
        match words.as_slice() {
            [] | ["comment" | "obj_info", ..] => {}
            ["format", rest @ ..] => {
                if format.is_some() {
                    return Err(malformed("a second `format` line".to_owned()));
                }
                format = Some(match rest {
                    ["ascii", "1.0"] => Format::Ascii,
                    ["binary_little_endian", "1.0"] => Format::BinaryLittleEndian,
                    ["binary_big_endian", ..] => {
                        return Err(PlyError::UnsupportedFormat { line, format: "binary_big_endian".to_owned() });
                    }
                    _ => return Err(PlyError::BadFormat { line, found: text.trim().to_owned() }),
                });
            }
            ["element", name, count] => {
                let count = count.parse::<usize>().map_err(|_| PlyError::BadCount {
                    line,
                    element: (*name).to_owned(),
                    found: (*count).to_owned(),
                })?;
                if *name == "vertex" {
                    if seen_vertex {
                        return Err(PlyError::DuplicateVertexElement { line });
                    }
                    seen_vertex = true;
                }
                property_names.clear();
                elements.push(Element { name: (*name).to_owned(), count, properties: Vec::new() });
            }
            ["element", ..] => {
                return Err(malformed(format!("expected `element NAME COUNT`, found `{}`", text.trim())));
            }
            ["property", spec @ ..] => {
                let Some(element) = elements.last_mut() else {
                    return Err(malformed("property before any element".to_owned()));
                };
                let property = parse_property(spec, line, text)?;
                if !property_names.insert(property.name.clone()) {
                    return Err(PlyError::DuplicateProperty {
                        line,
                        element: element.name.clone(),
                        name: property.name,
                    });
                }
                element.properties.push(property);
            }
            ["end_header"] => break,
            ["end_header", ..] => {
                return Err(malformed(format!("expected `end_header` alone, found `{}`", text.trim())));
            }
            [keyword, ..] => return Err(malformed(format!("unknown header keyword `{keyword}`"))),
        }
    }
    let format = format.ok_or(PlyError::MissingFormat)?;
    Ok(Header { format, elements, body_start: pos })
}

/// Parses the words after `property` on header line `line` (whose text is `text`).
fn parse_property(spec: &[&str], line: usize, text: &str) -> Result<Property, PlyError> {
    let malformed = |reason: String| PlyError::MalformedHeader { line, reason };
    let scalar =
        |name: &str| Scalar::from_name(name).ok_or_else(|| PlyError::UnknownType { line, name: name.to_owned() });
    let (name, kind) = match spec {
        ["list", count, item, name] => {
            let count = scalar(count)?;
            if !count.is_integer() {
                return Err(malformed(format!(
                    "list length type `{}` of `{name}` is not an integer type",
                    count.name()
                )));
            }
            (*name, Kind::List { count, item: scalar(item)? })
        }
        ["list", ..] => {
            return Err(malformed(format!(
                "expected `property list COUNT_TYPE ITEM_TYPE NAME`, found `{}`",
                text.trim()
            )));
        }
        [ty, name] => (*name, Kind::Scalar(scalar(ty)?)),
        _ => return Err(malformed(format!("expected `property TYPE NAME`, found `{}`", text.trim()))),
    };
    Ok(Property { name: name.to_owned(), kind })
}

// ---------------------------------------------------------------------------------------
// Vertex layout

#[derive(Debug, Clone, Copy)]
enum Role {
    Coord(usize),
    Color(usize),
    Prob(usize),
    Extra(usize),
    Ignore,
}

#[derive(Debug)]
struct VertexPlan {
    /// One role per vertex property, in declaration order.
    roles: Vec<Role>,
    has_color: bool,
    classes: usize,
    extras: Vec<String>,
}

const COORDS: [&str; 3] = ["x", "y", "z"];
const CHANNELS: [&str; 3] = ["red", "green", "blue"];

/// The class index of a `prob_K` name, only in canonical decimal so that `prob_01`
/// cannot alias `prob_1`.
fn probability_class(name: &str) -> Option<usize> {
    let digits = name.strip_prefix("prob_")?;
    let k = digits.parse::<usize>().ok()?;
    (digits.bytes().all(|b| b.is_ascii_digit()) && (digits == "0" || !digits.starts_with('0'))).then_some(k)
}

impl VertexPlan {
    fn new(element: &Element) -> Result<Self, PlyError> {
        let mut roles = Vec::with_capacity(element.properties.len());
        let mut coords = [false; 3];
        let mut channels = [false; 3];
        let mut classes = Vec::new();
        let mut extras = Vec::new();
        for p in &element.properties {
            let role = if let Some(i) = COORDS.iter().position(|&c| c == p.name) {
                coords[i] = true;
                Role::Coord(i)
            } else if let Some(i) = CHANNELS.iter().position(|&c| c == p.name) {
                if let Kind::Scalar(t) = p.kind
                    && !t.is_integer()
                {
                    return Err(PlyError::ColorType { name: p.name.clone(), ty: t.name() });
                }
                channels[i] = true;
                Role::Color(i)
            } else if let Some(k) = probability_class(&p.name) {
                classes.push(k);
                Role::Prob(k)
            } else if matches!(p.kind, Kind::Scalar(_)) {
                extras.push(p.name.clone());
                Role::Extra(extras.len() - 1)
            } else {
                Role::Ignore
            };
            if !matches!(role, Role::Ignore | Role::Extra(_)) && matches!(p.kind, Kind::List { .. }) {
                return Err(PlyError::UnexpectedList { name: p.name.clone() });
            }
            roles.push(role);
        }
        let names = |names: &[&str; 3], flags: &[bool; 3], want: bool| {
            names.iter().zip(flags).filter(|&(_, &f)| f == want).map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        };
        if coords.contains(&false) {
            return Err(PlyError::MissingCoordinate { missing: names(&COORDS, &coords, false) });
        }
        let has_color = channels.contains(&true);
        if has_color && channels.contains(&false) {
            return Err(PlyError::PartialColor {
                present: names(&CHANNELS, &channels, true),
                missing: names(&CHANNELS, &channels, false),
            });
        }
        classes.sort_unstable();
        for (expected, &k) in classes.iter().enumerate() {
            if k != expected {
                return Err(PlyError::ProbabilityGap { missing: expected, present: k });
            }
        }
        Ok(Self { roles, has_color, classes: classes.len(), extras })
    }
}

// ---------------------------------------------------------------------------------------
// Body decoding

/// Where in the body a value is being read, for error messages.
#[derive(Clone, Copy)]
struct At<'e> {
    element: &'e Element,
    index: usize,
    property: usize,
}

impl At<'_> {
    fn property_name(&self) -> &str {
        self.element.properties.get(self.property).map_or("", |p| p.name.as_str())
    }
}

/// The encoding-specific half of body decoding; the walk over elements is shared.
trait Body {
    /// Called before the first instance of an element.
    fn start_element(&mut self, element: &Element) -> Result<(), PlyError>;
    /// How many instances it is safe to allocate for up front.
    fn capacity_hint(&self, element: &Element) -> usize;
    fn start_instance(&mut self, element: &Element, index: usize) -> Result<(), PlyError>;
    fn scalar(&mut self, at: At<'_>, ty: Scalar) -> Result<Value, PlyError>;
    fn skip_list(&mut self, at: At<'_>, count: Scalar, item: Scalar) -> Result<(), PlyError>;
    fn finish_instance(&mut self, element: &Element, index: usize) -> Result<(), PlyError>;

    fn skip_element(&mut self, element: &Element) -> Result<(), PlyError> {
        // Instances without properties occupy no bytes, so a huge count of them must
        // not turn into a huge loop.
        if element.properties.is_empty() {
            return Ok(());
        }
        self.start_element(element)?;
        for index in 0..element.count {
            walk_instance(self, element, index, |_, _| Ok(()))?;
        }
        Ok(())
    }
}

/// Reads one instance, handing each scalar to `visit` with its property index.
fn walk_instance<B: Body + ?Sized>(
    body: &mut B,
    element: &Element,
    index: usize,
    mut visit: impl FnMut(usize, Value) -> Result<(), PlyError>,
) -> Result<(), PlyError> {
    body.start_instance(element, index)?;
    for (property, p) in element.properties.iter().enumerate() {
        let at = At { element, index, property };
        match p.kind {
            Kind::Scalar(ty) => {
                let value = body.scalar(at, ty)?;
                visit(property, value)?;
            }
            Kind::List { count, item } => body.skip_list(at, count, item)?,
        }
    }
    body.finish_instance(element, index)
}

fn decode<B: Body>(
    body: &mut B,
    elements: &[Element],
    vertex: usize,
    plan: &VertexPlan,
) -> Result<PointCloud, PlyError> {
    let mut cloud = PointCloud::default();
    for (i, element) in elements.iter().enumerate() {
        if i == vertex {
            cloud = read_vertices(body, element, plan)?;
        } else {
            body.skip_element(element)?;
        }
    }
    Ok(cloud)
}

fn read_vertices<B: Body>(body: &mut B, element: &Element, plan: &VertexPlan) -> Result<PointCloud, PlyError> {
    body.start_element(element)?;
    let capacity = body.capacity_hint(element);
    let k = plan.classes;
    let mut points = Vec::with_capacity(capacity);
    let mut colors = plan.has_color.then(|| Vec::with_capacity(capacity));
    let mut probs = (k > 0).then(|| Vec::with_capacity(capacity.saturating_mul(k)));
    let mut row = vec![0.0; k];
    let mut extras: Vec<Vec<f64>> = plan.extras.iter().map(|_| Vec::with_capacity(capacity)).collect();
    for index in 0..element.count {
        let mut xyz = [0.0; 3];
        let mut rgb = [0u8; 3];
        walk_instance(body, element, index, |property, value| {
            let name = || element.properties.get(property).map_or_else(String::new, |p| p.name.clone());
            let value_f = value.float;
            match plan.roles.get(property).copied().unwrap_or(Role::Ignore) {
                Role::Coord(c) => {
                    if !value_f.is_finite() {
                        return Err(PlyError::NotFinite { index, property: name() });
                    }
                    if let Some(slot) = xyz.get_mut(c) {
                        *slot = value_f;
                    }
                }
                Role::Color(c) => {
                    // The plan admits integer types only, so `int` is always there.
                    let v = value.int.unwrap_or_default();
                    let byte =
                        u8::try_from(v).map_err(|_| PlyError::ColorRange { index, property: name(), value: v })?;
                    if let Some(slot) = rgb.get_mut(c) {
                        *slot = byte;
                    }
                }
                Role::Prob(class) => {
                    if !value_f.is_finite() {
                        return Err(PlyError::NotFinite { index, property: name() });
                    }
                    if value_f < 0.0 {
                        return Err(PlyError::NegativeProbability { index, property: name(), value: value_f });
                    }
                    // Every class is a property of every vertex, so each slot is
                    // overwritten for each vertex and the row needs no reset.
                    if let Some(slot) = row.get_mut(class) {
                        *slot = value_f;
                    }
                }
                Role::Extra(e) => {
                    if let Some(column) = extras.get_mut(e) {
                        column.push(value_f);
                    }
                }
                Role::Ignore => {}
            }
            Ok(())
        })?;
        points.push(xyz);
        if let Some(colors) = &mut colors {
            colors.push(rgb);
        }
        if let Some(probs) = &mut probs {
            probs.extend_from_slice(&row);
        }
    }
    Ok(PointCloud {
        points,
        colors,
        probabilities: probs.map(|p| (k, p)),
        extra: plan.extras.iter().cloned().zip(extras).collect(),
    })
}

struct BinaryBody<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> BinaryBody<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0 }
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let slice = self.bytes.get(self.pos..)?.get(..n)?;
        self.pos += n;
        Some(slice)
    }

    /// The error for a read of `need` bytes at `at` that does not fit, with a lower
    /// bound on everything the element still needs after it.
    fn truncated(&self, at: At<'_>, need: usize) -> PlyError {
        let element = at.element;
        let rest_of_instance: usize = element.properties.iter().skip(at.property + 1).map(Property::min_size).sum();
        let later_instances = element.count.saturating_sub(at.index + 1).saturating_mul(element.min_stride());
        PlyError::Truncated {
            element: element.name.clone(),
            index: at.index,
            count: element.count,
            missing: need
                .saturating_sub(self.remaining())
                .saturating_add(rest_of_instance)
                .saturating_add(later_instances),
            exact: false,
        }
    }
}

impl Body for BinaryBody<'_> {
    fn start_element(&mut self, element: &Element) -> Result<(), PlyError> {
        // Fixed-size elements are checked as a whole, which both gives an exact message
        // and bounds the allocation for the vertices before any is read.
        let Some(stride) = element.fixed_stride().filter(|&s| s > 0) else {
            return Ok(());
        };
        let remaining = self.remaining();
        let need = element.count.checked_mul(stride);
        if need.is_none_or(|n| n > remaining) {
            return Err(PlyError::Truncated {
                element: element.name.clone(),
                index: remaining / stride,
                count: element.count,
                missing: need.map_or(usize::MAX, |n| n - remaining),
                exact: need.is_some(),
            });
        }
        Ok(())
    }

    fn capacity_hint(&self, element: &Element) -> usize {
        element.count.min(self.remaining() / element.min_stride().max(1))
    }

    fn start_instance(&mut self, _: &Element, _: usize) -> Result<(), PlyError> {
        Ok(())
    }

    fn scalar(&mut self, at: At<'_>, ty: Scalar) -> Result<Value, PlyError> {
        self.take(ty.size()).and_then(|b| ty.decode_le(b)).ok_or_else(|| self.truncated(at, ty.size()))
    }

    fn skip_list(&mut self, at: At<'_>, count: Scalar, item: Scalar) -> Result<(), PlyError> {
        let length = list_length(self.scalar(at, count)?, at)?;
        // Saturation can only overstate the need, which still reports the truncation.
        let need = length.saturating_mul(item.size());
        if self.take(need).is_none() {
            return Err(self.truncated(at, need));
        }
        Ok(())
    }

    fn finish_instance(&mut self, _: &Element, _: usize) -> Result<(), PlyError> {
        Ok(())
    }

    fn skip_element(&mut self, element: &Element) -> Result<(), PlyError> {
        if let Some(stride) = element.fixed_stride() {
            // Checks that `count * stride` bytes are there, so the sum cannot overflow.
            self.start_element(element)?;
            self.pos = self.pos.saturating_add(element.count.saturating_mul(stride));
            return Ok(());
        }
        for index in 0..element.count {
            walk_instance(self, element, index, |_, _| Ok(()))?;
        }
        Ok(())
    }
}

struct AsciiBody<'a> {
    bytes: &'a [u8],
    pos: usize,
    /// Whitespace-separated values of the current line.
    tokens: Vec<&'a [u8]>,
    /// Index of the next unread token.
    next: usize,
}

impl<'a> AsciiBody<'a> {
    fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, pos: 0, tokens: Vec::new(), next: 0 }
    }

    fn next_token(&mut self) -> Option<&'a [u8]> {
        let token = self.tokens.get(self.next).copied()?;
        self.next += 1;
        Some(token)
    }

    fn value_count(&self, at: At<'_>, expected: usize) -> PlyError {
        PlyError::ValueCount { element: at.element.name.clone(), index: at.index, expected, found: self.tokens.len() }
    }
}

/// The length of a list from its decoded length prefix.
fn list_length(value: Value, at: At<'_>) -> Result<usize, PlyError> {
    // Length types are integer types (checked in the header), so `int` is always there.
    let length = value.int.unwrap_or_default();
    usize::try_from(length).map_err(|_| PlyError::NegativeListLength {
        element: at.element.name.clone(),
        index: at.index,
        property: at.property_name().to_owned(),
        length,
    })
}

/// Parses one ASCII value as `ty`, rejecting integers outside the type's range.
fn parse_ascii(token: &[u8], ty: Scalar, at: At<'_>) -> Result<Value, PlyError> {
    let value = std::str::from_utf8(token).ok().and_then(|t| ty.parse_text(t));
    value.ok_or_else(|| {
        const SHOWN: usize = 32;
        let lossy = String::from_utf8_lossy(token);
        let text = if lossy.chars().count() > SHOWN {
            format!("{}…", lossy.chars().take(SHOWN).collect::<String>())
        } else {
            lossy.into_owned()
        };
        PlyError::BadNumber {
            element: at.element.name.clone(),
            index: at.index,
            property: at.property_name().to_owned(),
            ty: ty.name(),
            text,
        }
    })
}

impl Body for AsciiBody<'_> {
    fn start_element(&mut self, _: &Element) -> Result<(), PlyError> {
        Ok(())
    }

    fn capacity_hint(&self, element: &Element) -> usize {
        // Every value takes at least one character and one separator.
        let min_line = 2 * element.properties.len().max(1);
        element.count.min(self.bytes.len().saturating_sub(self.pos) / min_line + 1)
    }

    fn start_instance(&mut self, element: &Element, index: usize) -> Result<(), PlyError> {
        self.tokens.clear();
        self.next = 0;
        // Blank lines carry no instance; skipping them tolerates a trailing empty line
        // after the header or between blocks.
        while self.tokens.is_empty() {
            let Some((line, next)) = next_line(self.bytes, self.pos) else {
                return Err(PlyError::UnexpectedEof { element: element.name.clone(), index, count: element.count });
            };
            self.pos = next;
            self.tokens.extend(line.split(u8::is_ascii_whitespace).filter(|t| !t.is_empty()));
        }
        Ok(())
    }

    fn scalar(&mut self, at: At<'_>, ty: Scalar) -> Result<Value, PlyError> {
        let Some(token) = self.next_token() else {
            let unread = at.element.properties.len().saturating_sub(at.property);
            return Err(self.value_count(at, self.next + unread));
        };
        parse_ascii(token, ty, at)
    }

    fn skip_list(&mut self, at: At<'_>, count: Scalar, item: Scalar) -> Result<(), PlyError> {
        let length = list_length(self.scalar(at, count)?, at)?;
        let available = self.tokens.len().saturating_sub(self.next);
        if length > available {
            let later = at.element.properties.len().saturating_sub(at.property + 1);
            return Err(self.value_count(at, self.next.saturating_add(length).saturating_add(later)));
        }
        for _ in 0..length {
            if let Some(token) = self.next_token() {
                parse_ascii(token, item, at)?;
            }
        }
        Ok(())
    }

    fn finish_instance(&mut self, element: &Element, index: usize) -> Result<(), PlyError> {
        if self.next < self.tokens.len() {
            return Err(PlyError::ValueCount {
                element: element.name.clone(),
                index,
                expected: self.next,
                found: self.tokens.len(),
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    type TestResult = Result<(), Box<dyn std::error::Error>>;

    /// A cloud with `n` points whose values are exact in both f64 and (for the
    /// probabilities) f32, so that round trips compare equal.
    fn sample(n: u32, colors: bool, classes: u32) -> PointCloud {
        let points = (0..n)
            .map(|i| {
                let t = f64::from(i);
                [t * 0.5 - 3.25, 0.1 * t, -1e-300 * t]
            })
            .collect();
        let colors = colors.then(|| {
            (0..n)
                .map(|i| {
                    let b = u8::try_from(i % 256).unwrap_or_default();
                    [b, b.wrapping_mul(7), 255 - b]
                })
                .collect()
        });
        let probabilities = (classes > 0).then(|| {
            let values = (0..n).flat_map(|i| (0..classes).map(move |k| f64::from(i + k) * 0.125)).collect();
            (classes as usize, values)
        });
        PointCloud { points, colors, probabilities, extra: Vec::new() }
    }

    fn ascii(header: &str, body: &str) -> Vec<u8> {
        format!("ply\nformat ascii 1.0\n{header}end_header\n{body}").into_bytes()
    }

    fn binary(header: &str, body: &[u8]) -> Vec<u8> {
        let mut bytes = format!("ply\nformat binary_little_endian 1.0\n{header}end_header\n").into_bytes();
        bytes.extend_from_slice(body);
        bytes
    }

    const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    fn fails(bytes: &[u8]) -> PlyError {
        match parse(bytes) {
            Ok(cloud) => panic!("expected an error, parsed {cloud:?}"),
            Err(e) => e,
        }
    }

    /// Asserts that parsing fails with a message containing every one of `words`, and
    /// returns the error for a check of its variant.
    fn fails_with(bytes: &[u8], words: &[&str]) -> PlyError {
        let error = fails(bytes);
        let message = error.to_string();
        for word in words {
            assert!(message.contains(word), "message `{message}` lacks `{word}`");
        }
        error
    }

    /// A small deterministic generator, so that failures reproduce.
    struct XorShift(u64);

    impl XorShift {
        fn next(&mut self) -> u64 {
            let mut x = self.0;
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            self.0 = x;
            x
        }

        fn below(&mut self, n: usize) -> usize {
            let n = u64::try_from(n).unwrap_or(u64::MAX);
            usize::try_from(self.next() % n).unwrap_or(0)
        }
    }

    /// A binary file with list elements before and after the vertices and mixed types.
    fn mixed_binary() -> Vec<u8> {
        let header = "element face 2\nproperty list uchar int vertex_indices\n\
                      element vertex 2\nproperty float x\nproperty double y\nproperty int z\n\
                      property short s\nproperty uchar red\nproperty uint8 green\nproperty ushort blue\n\
                      property list uchar float normals\nproperty float32 prob_0\n\
                      element tail 2\nproperty list int uchar name\nproperty char flag\n";
        let mut body = Vec::new();
        for face in [[0i32, 1, 2].as_slice(), &[1, 0]] {
            body.push(u8::try_from(face.len()).unwrap_or_default());
            for i in face {
                body.extend_from_slice(&i.to_le_bytes());
            }
        }
        for (x, y, z, red, normals, prob) in
            [(1.5f32, -2.25f64, 7i32, 10u8, [0.5f32].as_slice(), 0.25f32), (-0.5, 1e300, -4, 255, &[], 1.0)]
        {
            body.extend_from_slice(&x.to_le_bytes());
            body.extend_from_slice(&y.to_le_bytes());
            body.extend_from_slice(&z.to_le_bytes());
            body.extend_from_slice(&(-3i16).to_le_bytes());
            body.push(red);
            body.push(20);
            body.extend_from_slice(&30u16.to_le_bytes());
            body.push(u8::try_from(normals.len()).unwrap_or_default());
            for n in normals {
                body.extend_from_slice(&n.to_le_bytes());
            }
            body.extend_from_slice(&prob.to_le_bytes());
        }
        body.extend_from_slice(&2i32.to_le_bytes());
        body.extend_from_slice(b"ab");
        body.push(1);
        body.extend_from_slice(&0i32.to_le_bytes());
        body.push(0xff);
        binary(header, &body)
    }

    fn mixed_ascii() -> Vec<u8> {
        let text = "ply\r\n\
                    format ascii 1.0\r\n\
                    comment scanned at 0.5 mm\r\n\
                    obj_info scanner 7\r\n\
                    element face 2\r\n\
                    property list uchar int vertex_indices\r\n\
                    element vertex 3\r\n\
                    property float x\r\n\
                    property double y\r\n\
                    property int z\r\n\
                    property float u\r\n\
                    property float v\r\n\
                    property list uchar float extra\r\n\
                    element edge 1\r\n\
                    property int vertex1\r\n\
                    property list ushort uint path\r\n\
                    end_header\r\n\
                    3 0 1 2\r\n\
                    4 0 1 2 0\r\n\
                    1.5 -2.25 7 0.1 0.2 0\r\n\
                    0 1e3 -4 0 0 2 1.0 2.0\r\n\
                    -0.5 0.125 0 9 9 1 5\r\n\
                    0 3 1 2 3\r\n";
        text.as_bytes().to_vec()
    }

    // --- round trips -------------------------------------------------------------------

    #[test]
    fn round_trip_points_only() -> TestResult {
        let cloud = sample(7, false, 0);
        assert_eq!(parse(&to_bytes(&cloud))?, cloud);
        Ok(())
    }

    #[test]
    fn round_trip_with_colors() -> TestResult {
        let cloud = sample(300, true, 0);
        assert_eq!(parse(&to_bytes(&cloud))?, cloud);
        Ok(())
    }

    #[test]
    fn round_trip_with_probabilities() -> TestResult {
        let cloud = sample(9, false, 4);
        assert_eq!(parse(&to_bytes(&cloud))?, cloud);
        Ok(())
    }

    #[test]
    fn round_trip_with_colors_and_probabilities() -> TestResult {
        let cloud = sample(11, true, 3);
        assert_eq!(parse(&to_bytes(&cloud))?, cloud);
        Ok(())
    }

    #[test]
    fn round_trip_with_extra_properties_and_bad_names_refused() -> TestResult {
        let mut cloud = sample(5, true, 2);
        cloud.extra =
            vec![("u".into(), vec![0.0, 1.0, 2.0, 3.0, 319.0]), ("rope_s".into(), vec![-1.0, 0.25, 0.5, 0.75, 1.0])];
        assert_eq!(parse(&encode(&cloud)?)?, cloud);
        for (name, values) in [("x", 5), ("prob_0", 5), ("two words", 5), ("u", 4)] {
            let mut bad = cloud.clone();
            bad.extra = vec![(name.into(), vec![0.0; values])];
            assert!(matches!(encode(&bad), Err(PlyError::ExtraName { .. } | PlyError::ExtraLength { .. })), "{name}");
        }
        Ok(())
    }

    #[test]
    fn round_trip_empty_clouds() -> TestResult {
        let empty = PointCloud::default();
        assert_eq!(parse(&to_bytes(&empty))?, empty);
        let with_attributes =
            PointCloud { points: vec![], colors: Some(vec![]), probabilities: Some((2, vec![])), extra: Vec::new() };
        assert_eq!(parse(&to_bytes(&with_attributes))?, with_attributes);
        Ok(())
    }

    #[test]
    fn to_bytes_writes_the_documented_layout() {
        let bytes = to_bytes(&sample(2, true, 2));
        let header = "ply\nformat binary_little_endian 1.0\nelement vertex 2\n\
                      property double x\nproperty double y\nproperty double z\n\
                      property uchar red\nproperty uchar green\nproperty uchar blue\n\
                      property float prob_0\nproperty float prob_1\nend_header\n";
        assert!(bytes.starts_with(header.as_bytes()));
        assert_eq!(bytes.len(), header.len() + 2 * (24 + 3 + 8));
    }

    #[test]
    fn to_bytes_pads_inconsistent_clouds_instead_of_panicking() -> TestResult {
        let mut cloud = sample(3, true, 2);
        cloud.colors = Some(vec![[1, 2, 3]]);
        cloud.probabilities = Some((2, vec![0.5]));
        let back = parse(&to_bytes(&cloud))?;
        assert_eq!(back.colors, Some(vec![[1, 2, 3], [0, 0, 0], [0, 0, 0]]));
        assert_eq!(back.probabilities, Some((2, vec![0.5, 0.0, 0.0, 0.0, 0.0, 0.0])));
        Ok(())
    }

    // --- accepted inputs ---------------------------------------------------------------

    #[test]
    fn ascii_with_comments_crlf_lists_and_mixed_types() -> TestResult {
        let cloud = parse(&mixed_ascii())?;
        assert_eq!(cloud.points, vec![[1.5, -2.25, 7.0], [0.0, 1000.0, -4.0], [-0.5, 0.125, 0.0]]);
        assert_eq!(cloud.colors, None);
        assert_eq!(cloud.probabilities, None);
        Ok(())
    }

    #[test]
    fn ascii_colors_and_probabilities_in_any_property_order() -> TestResult {
        let header = "element vertex 2\nproperty float x\nproperty float y\nproperty float z\n\
                      property double prob_1\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
                      property uchar prob_0\nproperty int label\n";
        let cloud = parse(&ascii(header, "1 2 3 0.75 10 20 30 0 5\n\n4 5 6 0.5 255 0 1 1 -1\n"))?;
        assert_eq!(cloud.points, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(cloud.colors, Some(vec![[10, 20, 30], [255, 0, 1]]));
        assert_eq!(cloud.probabilities, Some((2, vec![0.0, 0.75, 1.0, 0.5])));
        Ok(())
    }

    #[test]
    fn binary_with_lists_around_vertices_and_mixed_types() -> TestResult {
        let cloud = parse(&mixed_binary())?;
        assert_eq!(cloud.points, vec![[1.5, -2.25, 7.0], [-0.5, 1e300, -4.0]]);
        assert_eq!(cloud.colors, Some(vec![[10, 20, 30], [255, 20, 30]]));
        assert_eq!(cloud.probabilities, Some((1, vec![0.25, 1.0])));
        Ok(())
    }

    #[test]
    fn zero_vertices_are_allowed() -> TestResult {
        let header = format!("element vertex 0\n{XYZ}property uchar red\nproperty uchar green\nproperty uchar blue\n");
        let expected = PointCloud { points: vec![], colors: Some(vec![]), probabilities: None, extra: Vec::new() };
        assert_eq!(parse(&ascii(&header, ""))?, expected);
        assert_eq!(parse(&binary(&header, &[]))?, expected);
        // A header whose `end_header` is the last byte of the file.
        let bare = format!("ply\nformat binary_little_endian 1.0\nelement vertex 0\n{XYZ}end_header");
        assert_eq!(parse(bare.as_bytes())?.points, Vec::<[f64; 3]>::new());
        Ok(())
    }

    #[test]
    fn bytes_after_the_last_element_are_ignored() -> TestResult {
        let mut bytes = to_bytes(&sample(3, false, 0));
        bytes.extend_from_slice(b"trailing garbage");
        assert_eq!(parse(&bytes)?, sample(3, false, 0));
        let text = ascii(&format!("element vertex 1\n{XYZ}"), "1 2 3\n4 5 6 7\n");
        assert_eq!(parse(&text)?.points, vec![[1.0, 2.0, 3.0]]);
        Ok(())
    }

    #[test]
    fn elements_without_properties_and_huge_counts_are_skipped_at_once() -> TestResult {
        let header = format!("element marker 18446744073709551615\nelement vertex 1\n{XYZ}");
        assert_eq!(parse(&ascii(&header, "1 2 3\n"))?.points, vec![[1.0, 2.0, 3.0]]);
        let body: Vec<u8> = [1f32, 2.0, 3.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert_eq!(parse(&binary(&header, &body))?.points, vec![[1.0, 2.0, 3.0]]);
        Ok(())
    }

    // --- header errors -----------------------------------------------------------------

    #[test]
    fn empty_input() {
        assert!(matches!(fails_with(b"", &["empty"]), PlyError::Empty));
    }

    #[test]
    fn missing_magic() {
        assert!(matches!(fails_with(b"plyx\nformat ascii 1.0\n", &["not a PLY file"]), PlyError::NotPly));
        assert!(matches!(fails(b"\x00\x01\x02"), PlyError::NotPly));
        assert!(matches!(fails(b"\nply\n"), PlyError::NotPly));
    }

    #[test]
    fn header_line_that_is_not_text() {
        let error = fails_with(b"ply\nformat ascii 1.0\ncomment \xff\xfe\nend_header\n", &["header line 3"]);
        assert!(matches!(error, PlyError::HeaderNotText { line: 3 }));
    }

    #[test]
    fn missing_format_line() {
        let bytes = format!("ply\nelement vertex 0\n{XYZ}end_header\n");
        assert!(matches!(fails_with(bytes.as_bytes(), &["format"]), PlyError::MissingFormat));
    }

    #[test]
    fn bad_format_lines() {
        for line in ["format ascii 2.0", "format binary 1.0", "format", "format ascii"] {
            let bytes = format!("ply\n{line}\nelement vertex 0\n{XYZ}end_header\n");
            let error = fails_with(bytes.as_bytes(), &["header line 2", line]);
            assert!(matches!(error, PlyError::BadFormat { line: 2, .. }), "{error:?}");
        }
        let twice = format!("ply\nformat ascii 1.0\nformat ascii 1.0\nelement vertex 0\n{XYZ}end_header\n");
        fails_with(twice.as_bytes(), &["header line 3", "second `format`"]);
    }

    #[test]
    fn big_endian_is_not_supported() {
        let bytes = format!("ply\nformat binary_big_endian 1.0\nelement vertex 0\n{XYZ}end_header\n");
        let error = fails_with(bytes.as_bytes(), &["binary_big_endian", "not supported", "header line 2"]);
        assert!(matches!(error, PlyError::UnsupportedFormat { line: 2, .. }));
    }

    #[test]
    fn unknown_property_type() {
        let bytes = ascii("element vertex 0\nproperty flaot x\n", "");
        let error = fails_with(&bytes, &["header line 4", "unknown property type `flaot`"]);
        assert!(matches!(error, PlyError::UnknownType { line: 4, .. }));
        let list = ascii("element face 0\nproperty list uchar integer idx\n", "");
        fails_with(&list, &["header line 4", "`integer`"]);
    }

    #[test]
    fn malformed_element_and_property_lines() {
        for (header, line, words) in [
            ("element vertex\n", 3, "element NAME COUNT"),
            ("element vertex 1 2\n", 3, "element NAME COUNT"),
            ("element vertex 1\nproperty float\n", 4, "property TYPE NAME"),
            ("element vertex 1\nproperty float x y\n", 4, "property TYPE NAME"),
            ("element vertex 1\nproperty list uchar x\n", 4, "property list COUNT_TYPE ITEM_TYPE NAME"),
            ("element face 1\nproperty list float int idx\n", 4, "not an integer type"),
            ("property float x\n", 3, "before any element"),
            ("element vertex 1\nend_header now\n", 4, "`end_header` alone"),
            ("element vertex 1\nvertex 3\n", 4, "unknown header keyword `vertex`"),
        ] {
            let error = fails_with(&ascii(header, ""), &[&format!("header line {line}"), words]);
            assert!(matches!(error, PlyError::MalformedHeader { .. }), "{error:?}");
        }
    }

    #[test]
    fn duplicate_property_and_vertex_element() {
        let error = fails_with(
            &ascii(&format!("element vertex 0\n{XYZ}property double y\n"), ""),
            &["header line 7", "already has a property `y`"],
        );
        assert!(matches!(error, PlyError::DuplicateProperty { line: 7, .. }));
        let error = fails_with(
            &ascii(&format!("element vertex 0\n{XYZ}element vertex 0\n{XYZ}"), ""),
            &["header line 7", "second `vertex`"],
        );
        assert!(matches!(error, PlyError::DuplicateVertexElement { line: 7 }));
    }

    #[test]
    fn missing_end_header() {
        let bytes = format!("ply\nformat ascii 1.0\nelement vertex 1\n{XYZ}comment end_header\n");
        assert!(matches!(fails_with(bytes.as_bytes(), &["end_header"]), PlyError::MissingEndHeader));
        assert!(matches!(fails(b"ply"), PlyError::MissingEndHeader));
    }

    #[test]
    fn vertex_count_not_a_number() {
        for count in ["abc", "-1", "1.5", "99999999999999999999999"] {
            let error = fails_with(&ascii(&format!("element vertex {count}\n{XYZ}"), ""), &["header line 3", count]);
            assert!(matches!(error, PlyError::BadCount { line: 3, .. }), "{error:?}");
        }
    }

    #[test]
    fn missing_vertex_element() {
        let error = fails_with(&ascii("element face 0\nproperty list uchar int idx\n", ""), &["no `vertex`"]);
        assert!(matches!(error, PlyError::MissingVertexElement));
    }

    #[test]
    fn missing_coordinates_are_named() {
        let error = fails_with(
            &ascii("element vertex 0\nproperty float x\nproperty float z\n", ""),
            &["lacks required property y"],
        );
        assert!(matches!(error, PlyError::MissingCoordinate { .. }));
        fails_with(&ascii("element vertex 0\nproperty float y\n", ""), &["x, z"]);
    }

    #[test]
    fn partial_and_float_colors() {
        let partial = ascii(&format!("element vertex 0\n{XYZ}property uchar red\nproperty uchar blue\n"), "");
        let error = fails_with(&partial, &["red, blue", "not green"]);
        assert!(matches!(error, PlyError::PartialColor { .. }));
        let float = ascii(
            &format!("element vertex 0\n{XYZ}property float red\nproperty uchar green\nproperty uchar blue\n"),
            "",
        );
        let error = fails_with(&float, &["`red`", "float", "integer type"]);
        assert!(matches!(error, PlyError::ColorType { .. }));
    }

    #[test]
    fn probability_gaps_are_named() {
        let gap = ascii(
            &format!("element vertex 0\n{XYZ}property float prob_0\nproperty float prob_1\nproperty float prob_3\n"),
            "",
        );
        let error = fails_with(&gap, &["prob_2 is missing but prob_3 exists"]);
        assert!(matches!(error, PlyError::ProbabilityGap { missing: 2, present: 3 }));
        let no_zero = ascii(&format!("element vertex 0\n{XYZ}property float prob_1\n"), "");
        fails_with(&no_zero, &["prob_0 is missing but prob_1 exists"]);
        // Non-canonical names are ordinary properties, not classes.
        let odd =
            ascii(&format!("element vertex 1\n{XYZ}property float prob_01\nproperty float prob_x\n"), "1 2 3 4 5\n");
        assert!(parse(&odd).is_ok_and(|c| c.probabilities.is_none()));
    }

    #[test]
    fn list_where_a_number_is_needed() {
        let bytes = ascii("element vertex 0\nproperty list uchar float x\nproperty float y\nproperty float z\n", "");
        let error = fails_with(&bytes, &["`x`", "is a list"]);
        assert!(matches!(error, PlyError::UnexpectedList { .. }));
    }

    // --- body errors -------------------------------------------------------------------

    #[test]
    fn ascii_wrong_value_counts() {
        let header = format!("element vertex 3\n{XYZ}property float u\nproperty float v\nproperty float w\n");
        let error = fails_with(&ascii(&header, "1 2 3 4 5 6\n1 2 3 4\n"), &["vertex 1: expected 6 values, found 4"]);
        assert!(matches!(error, PlyError::ValueCount { index: 1, expected: 6, found: 4, .. }));
        fails_with(&ascii(&header, "1 2 3 4 5 6 7\n"), &["vertex 0: expected 6 values, found 7"]);
        let lists = ascii(&format!("element vertex 0\n{XYZ}element face 1\nproperty list uchar int idx\n"), "3 1 2\n");
        fails_with(&lists, &["face 0: expected 4 values, found 3"]);
    }

    #[test]
    fn ascii_unexpected_end_of_file() {
        let error = fails_with(
            &ascii(&format!("element vertex 3\n{XYZ}"), "1 2 3\n4 5 6\n\n"),
            &["unexpected end of file", "vertex 2 of 3"],
        );
        assert!(matches!(error, PlyError::UnexpectedEof { index: 2, count: 3, .. }));
        let header = format!("element vertex 1\n{XYZ}element face 2\nproperty list uchar int idx\n");
        fails_with(&ascii(&header, "1 2 3\n3 0 0 0\n"), &["unexpected end of file", "face 1 of 2"]);
        // A huge count must fail at the data, not at an allocation.
        fails_with(&ascii(&format!("element vertex 1000000000000\n{XYZ}"), "1 2 3\n"), &["vertex 1 of"]);
    }

    #[test]
    fn ascii_unparsable_numbers() {
        let header = format!("element vertex 2\n{XYZ}property uchar q\n");
        let error = fails_with(&ascii(&header, "1 2 3 4\n1 abc 3 4\n"), &["vertex 1", "`y`", "`abc`", "float"]);
        assert!(matches!(error, PlyError::BadNumber { index: 1, .. }));
        fails_with(&ascii(&header, "1 2 3 300\n"), &["vertex 0", "`q`", "`300`", "uchar"]);
        fails_with(&ascii(&header, "1 2 3 1.5\n"), &["vertex 0", "`q`", "`1.5`"]);
        let long = "9".repeat(100) + "x";
        let message = fails(&ascii(&header, &format!("1 2 {long} 0\n"))).to_string();
        assert!(message.contains('…') && message.len() < 120, "{message}");
        let lists = format!("element vertex 1\n{XYZ}element face 1\nproperty list uchar int idx\n");
        fails_with(&ascii(&lists, "1 2 3\n2 1 x\n"), &["face 0", "`idx`", "`x`"]);
    }

    #[test]
    fn non_finite_coordinates() {
        let header = format!("element vertex 2\n{XYZ}");
        let error = fails_with(&ascii(&header, "1 2 3\nnan 2 3\n"), &["vertex 1: x is not finite"]);
        assert!(matches!(error, PlyError::NotFinite { index: 1, .. }));
        fails_with(&ascii(&header, "1 2 3\n1 2 inf\n"), &["vertex 1: z is not finite"]);
        let mut cloud = sample(18, false, 0);
        if let Some(p) = cloud.points.get_mut(17) {
            p[1] = f64::NEG_INFINITY;
        }
        fails_with(&to_bytes(&cloud), &["vertex 17: y is not finite"]);
    }

    #[test]
    fn invalid_probabilities() {
        let header = format!("element vertex 2\n{XYZ}property float prob_0\nproperty float prob_1\n");
        let error = fails_with(&ascii(&header, "0 0 0 0.5 0.5\n0 0 0 -0.25 1\n"), &["vertex 1", "prob_0", "negative"]);
        assert!(matches!(error, PlyError::NegativeProbability { index: 1, .. }));
        fails_with(&ascii(&header, "0 0 0 0.5 NaN\n"), &["vertex 0: prob_1 is not finite"]);
    }

    #[test]
    fn colors_out_of_range() {
        let header = format!("element vertex 2\n{XYZ}property int red\nproperty char green\nproperty uchar blue\n");
        let error = fails_with(&ascii(&header, "0 0 0 1 2 3\n0 0 0 256 2 3\n"), &["vertex 1", "red", "256", "0..=255"]);
        assert!(matches!(error, PlyError::ColorRange { index: 1, value: 256, .. }));
        fails_with(&ascii(&header, "0 0 0 1 -1 3\n"), &["vertex 0", "green", "-1"]);
        let mut body = Vec::new();
        for v in [0f32, 0.0, 0.0] {
            body.extend_from_slice(&v.to_le_bytes());
        }
        body.extend_from_slice(&1000i32.to_le_bytes());
        body.extend_from_slice(&[0, 0]);
        let one = header.replace("vertex 2", "vertex 1");
        fails_with(&binary(&one, &body), &["vertex 0", "red = 1000"]);
    }

    #[test]
    fn binary_truncation_is_reported_exactly_for_fixed_size_elements() {
        let header = "element vertex 3\nproperty double x\nproperty double y\nproperty double z\n";
        let error = fails_with(
            &binary(header, &[0; 60]),
            &["truncated: vertex element needs 12 bytes more (vertex 2 of 3 is incomplete)"],
        );
        assert!(matches!(error, PlyError::Truncated { index: 2, count: 3, missing: 12, exact: true, .. }));
        let face_after = format!("{header}element face 2\nproperty int a\n");
        fails_with(&binary(&face_after, &[0; 76]), &["face element needs 4 bytes more", "face 1 of 2"]);
    }

    #[test]
    fn binary_truncation_in_list_elements_gives_a_lower_bound() {
        let header = format!("element vertex 0\n{XYZ}element face 2\nproperty list uchar int idx\n");
        let mut body = vec![3];
        body.extend_from_slice(&[0; 8]);
        let error = fails_with(&binary(&header, &body), &["truncated", "at least 5 bytes more", "face 0 of 2"]);
        assert!(matches!(error, PlyError::Truncated { exact: false, missing: 5, .. }));
        let huge = format!("element vertex 0\n{XYZ}element face 1\nproperty list uint double idx\n");
        fails_with(&binary(&huge, &u32::MAX.to_le_bytes()), &["truncated", "face 0 of 1"]);
    }

    #[test]
    fn binary_huge_counts_fail_before_allocating() {
        for count in ["18446744073709551615", "1000000000000"] {
            let header = format!("element vertex {count}\n{XYZ}");
            fails_with(&binary(&header, &[0; 24]), &["truncated: vertex element needs", "vertex 2 of"]);
            let with_list = format!("{header}property list uchar uchar extra\n");
            fails_with(&binary(&with_list, &[0; 26]), &["truncated: vertex element needs at least", "vertex 2 of"]);
        }
    }

    #[test]
    fn negative_list_lengths() {
        let header = format!("element vertex 1\n{XYZ}element face 1\nproperty list char int idx\n");
        let error = fails_with(&ascii(&header, "0 0 0\n-2 1 1\n"), &["face 0", "`idx`", "negative length -2"]);
        assert!(matches!(error, PlyError::NegativeListLength { length: -2, .. }));
        let mut body = vec![0; 12];
        body.push(0xff);
        fails_with(&binary(&header, &body), &["face 0", "negative length -1"]);
    }

    // --- robustness --------------------------------------------------------------------

    #[test]
    fn every_binary_truncation_fails_without_panicking() -> TestResult {
        for full in [to_bytes(&sample(4, true, 2)), mixed_binary()] {
            parse(&full)?;
            for len in 0..full.len() {
                let prefix = full.get(..len).unwrap_or_default();
                assert!(parse(prefix).is_err(), "a {len}-byte prefix parsed");
            }
        }
        Ok(())
    }

    #[test]
    fn ascii_truncation_never_panics() -> TestResult {
        let full = mixed_ascii();
        parse(&full)?;
        for len in 0..full.len() {
            let _ = parse(full.get(..len).unwrap_or_default());
        }
        Ok(())
    }

    #[test]
    fn random_bit_flips_never_panic() {
        let mut rng = XorShift(0x9e37_79b9_7f4a_7c15);
        for original in [to_bytes(&sample(5, true, 3)), mixed_binary(), mixed_ascii()] {
            for _ in 0..2000 {
                let mut bytes = original.clone();
                for _ in 0..=rng.below(4) {
                    let at = rng.below(bytes.len());
                    if let Some(b) = bytes.get_mut(at) {
                        *b ^= 1 << rng.below(8);
                    }
                }
                let _ = parse(&bytes);
            }
        }
    }

    // --- files -------------------------------------------------------------------------

    fn listing(dir: &Path) -> Result<Vec<String>, io::Error> {
        let mut names = fs::read_dir(dir)?
            .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
            .collect::<Result<Vec<_>, _>>()?;
        names.sort();
        Ok(names)
    }

    #[test]
    fn write_then_read_leaves_no_temporary_file() -> TestResult {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("cloud.ply");
        let cloud = sample(20, true, 2);
        write(&path, &cloud)?;
        assert_eq!(read(&path)?, cloud);
        // Overwriting goes through the same rename.
        write(&path, &sample(3, false, 0))?;
        assert_eq!(read(&path)?, sample(3, false, 0));
        assert_eq!(listing(dir.path())?, ["cloud.ply"]);
        Ok(())
    }

    #[test]
    fn invalid_clouds_leave_an_existing_file_untouched() -> TestResult {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("cloud.ply");
        fs::write(&path, b"old contents")?;
        let good = sample(2, true, 2);
        let cases: Vec<(PointCloud, &str)> = vec![
            (PointCloud { colors: Some(vec![[0; 3]]), ..good.clone() }, "1 colours for 2 points"),
            (PointCloud { probabilities: Some((2, vec![0.5; 3])), ..good.clone() }, "3 probability values"),
            (PointCloud { probabilities: Some((0, vec![])), ..good.clone() }, "zero classes"),
            (PointCloud { points: vec![[0.0; 3], [0.0, f64::NAN, 0.0]], ..good.clone() }, "vertex 1: y is not finite"),
            (PointCloud { probabilities: Some((2, vec![0.5, 0.5, -1.0, 0.5])), ..good.clone() }, "vertex 1: prob_0"),
            (PointCloud { probabilities: Some((2, vec![0.5, 1e300, 0.0, 0.5])), ..good.clone() }, "prob_1 = 1e300"),
            (
                PointCloud { probabilities: Some((2, vec![0.5, 0.5, 0.0, f64::INFINITY])), ..good },
                "prob_1 is not finite",
            ),
        ];
        for (cloud, words) in cases {
            match write(&path, &cloud) {
                Ok(()) => panic!("wrote an invalid cloud ({words})"),
                Err(e) => assert!(e.to_string().contains(words), "`{e}` lacks `{words}`"),
            }
            assert_eq!(fs::read(&path)?, b"old contents");
            assert_eq!(listing(dir.path())?, ["cloud.ply"]);
        }
        Ok(())
    }

    #[test]
    fn failed_rename_removes_the_temporary_file() -> TestResult {
        let dir = tempfile::tempdir()?;
        let target = dir.path().join("taken");
        fs::create_dir(&target)?;
        fs::write(target.join("inside"), b"x")?;
        let error = write(&target, &sample(2, false, 0)).err();
        assert!(matches!(error, Some(PlyError::Io { .. })), "{error:?}");
        assert_eq!(listing(dir.path())?, ["taken"]);
        assert_eq!(listing(&target)?, ["inside"]);
        Ok(())
    }

    #[test]
    fn io_failures_are_io_errors() -> TestResult {
        let dir = tempfile::tempdir()?;
        let missing = dir.path().join("missing.ply");
        match read(&missing) {
            Err(PlyError::Io { source, .. }) => assert_eq!(source.kind(), io::ErrorKind::NotFound),
            other => panic!("expected an I/O error, got {other:?}"),
        }
        let no_dir = dir.path().join("no").join("such.ply");
        assert!(matches!(write(&no_dir, &sample(1, false, 0)), Err(PlyError::Io { .. })));
        assert!(matches!(write(Path::new(".."), &sample(1, false, 0)), Err(PlyError::Io { .. })));
        assert!(listing(dir.path())?.is_empty());
        Ok(())
    }

    #[test]
    fn read_reports_parse_errors() -> TestResult {
        let dir = tempfile::tempdir()?;
        let path = dir.path().join("bad.ply");
        fs::write(&path, b"ply\nformat ascii 1.0\n")?;
        assert!(matches!(read(&path), Err(PlyError::MissingEndHeader)));
        Ok(())
    }
}
