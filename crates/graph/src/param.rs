//! Typed node parameters: their declarations in node manifests, their literal form in graph
//! files, and the typed values the runtime uses.

use std::fmt;

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// A parameter as a node manifest declares it.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// The name graph files use; the shader's `var<uniform> params` member of that name receives
    /// the value.
    pub name: String,
    /// The parameter's type, default and allowed range.
    pub value: ParamKind,
    /// What the parameter does, for help text.
    #[serde(default)]
    pub description: String,
    /// What the number measures, where it matters to the runtime: a length in pixels scales
    /// with the image (a proxy at half the resolution halves it, `crate::proxy`).
    #[serde(default)]
    pub unit: Option<ParamUnit>,
}

/// What a number parameter measures ([`ParamSpec::unit`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum ParamUnit {
    /// A length in pixels of the image (a standard deviation, a radius, a size).
    Pixels,
}

/// The type of a parameter, with its default and its allowed range.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ParamKind {
    /// A number; shaders receive it as `f32`.
    Float {
        /// The value of a node that does not set it.
        default: f64,
        /// The smallest value allowed, if any.
        #[serde(default)]
        min: Option<f64>,
        /// The largest value allowed, if any.
        #[serde(default)]
        max: Option<f64>,
        /// The span of the editor's slider when it is narrower than `min..max` (the useful
        /// values); values beyond it, within `min..max`, can still be typed.
        #[serde(default)]
        slider: Option<(f64, f64)>,
    },
    /// An integer within 32 bits; shaders receive it as `i32`, or as `u32` if they declare
    /// that and `min` is at least 0.
    Int {
        /// The value of a node that does not set it.
        default: i64,
        /// The smallest value allowed, if any.
        #[serde(default)]
        min: Option<i64>,
        /// The largest value allowed, if any.
        #[serde(default)]
        max: Option<i64>,
        /// The span of the editor's slider when it is narrower than `min..max`, as for floats.
        #[serde(default)]
        slider: Option<(i64, i64)>,
    },
    /// A switch; shaders receive it as a `u32`, 1 or 0.
    Bool {
        /// The value of a node that does not set it.
        default: bool,
    },
    /// One of a fixed list of names; shaders receive the index as `u32`.
    Enum {
        /// The choice of a node that does not set it.
        default: String,
        /// The names allowed, in the order that gives their indices.
        choices: Vec<String>,
    },
    /// Two numbers; shaders receive them as `vec2<f32>`.
    Vec2 {
        /// The value of a node that does not set it.
        default: [f64; 2],
        /// The smallest value allowed for each component, if any.
        #[serde(default)]
        min: Option<f64>,
        /// The largest value allowed for each component, if any.
        #[serde(default)]
        max: Option<f64>,
    },
    /// Four numbers; shaders receive them as `vec4<f32>`.
    Vec4 {
        /// The value of a node that does not set it.
        default: [f64; 4],
        /// The smallest value allowed for each component, if any.
        #[serde(default)]
        min: Option<f64>,
        /// The largest value allowed for each component, if any.
        #[serde(default)]
        max: Option<f64>,
    },
    /// Linear RGBA.
    Color {
        /// The colour of a node that does not set it.
        default: [f64; 4],
    },
    /// A file path, resolved against the graph file's folder. Never reaches a shader.
    Path {
        /// The path of a node that does not set it; empty if the manifest gives none.
        #[serde(default)]
        default: String,
    },
}

impl ParamKind {
    /// The slider's span for a number: `slider` if given, else `min..max` when both exist.
    pub fn slider_range(&self) -> Option<(f64, f64)> {
        match self {
            ParamKind::Float {
                slider: Some(s), ..
            } => Some(*s),
            ParamKind::Float {
                min: Some(lo),
                max: Some(hi),
                ..
            } => Some((*lo, *hi)),
            ParamKind::Int {
                slider: Some((lo, hi)),
                ..
            } => Some((*lo as f64, *hi as f64)),
            ParamKind::Int {
                min: Some(lo),
                max: Some(hi),
                ..
            } => Some((*lo as f64, *hi as f64)),
            _ => None,
        }
    }

    /// A slider span that is empty or leaves `min..max`.
    pub fn check_slider(&self) -> Result<(), String> {
        let Some((lo, hi)) = self.slider_range() else {
            return Ok(());
        };
        let (min, max) = match self {
            ParamKind::Float { min, max, .. } => (*min, *max),
            ParamKind::Int { min, max, .. } => (min.map(|v| v as f64), max.map(|v| v as f64)),
            _ => (None, None),
        };
        if lo >= hi || min.is_some_and(|m| lo < m) || max.is_some_and(|m| hi > m) {
            return Err(format!(
                "the slider span [{}, {}] must be increasing and within the allowed range",
                format_number(lo),
                format_number(hi)
            ));
        }
        Ok(())
    }

    /// "float in [0.0, 1.0] = 0.5": the type, its range and its default, for listings.
    pub fn summary(&self) -> String {
        let range = |min: &Option<f64>, max: &Option<f64>| match (min, max) {
            (Some(a), Some(b)) => format!(" in [{}, {}]", format_number(*a), format_number(*b)),
            (Some(a), None) => format!(" >= {}", format_number(*a)),
            (None, Some(b)) => format!(" <= {}", format_number(*b)),
            (None, None) => String::new(),
        };
        let default = self.default_value();
        let slider = match self {
            ParamKind::Float {
                slider: Some((lo, hi)),
                ..
            } => format!(" (slider {}..{})", format_number(*lo), format_number(*hi)),
            ParamKind::Int {
                slider: Some((lo, hi)),
                ..
            } => format!(" (slider {lo}..{hi})"),
            _ => String::new(),
        };
        match self {
            ParamKind::Float { min, max, .. }
            | ParamKind::Vec2 { min, max, .. }
            | ParamKind::Vec4 { min, max, .. } => {
                format!(
                    "{}{} = {default}{slider}",
                    self.type_name(),
                    range(min, max)
                )
            }
            ParamKind::Int { min, max, .. } => {
                let r = range(&min.map(|v| v as f64), &max.map(|v| v as f64)).replace(".0", "");
                format!("int{r} = {default}{slider}")
            }
            ParamKind::Enum { choices, .. } => format!("one of {} = {default}", choices.join("|")),
            _ => format!("{} = {default}", self.type_name()),
        }
    }

    /// The type's name in listings and messages (`float`, `vec2`, `colour`...).
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamKind::Float { .. } => "float",
            ParamKind::Int { .. } => "int",
            ParamKind::Bool { .. } => "bool",
            ParamKind::Enum { .. } => "enum",
            ParamKind::Vec2 { .. } => "vec2",
            ParamKind::Vec4 { .. } => "vec4",
            ParamKind::Color { .. } => "colour",
            ParamKind::Path { .. } => "path",
        }
    }

    /// The same type and range with another default (a group's parameter defaults to what
    /// the node inside holds). A value of another type leaves the default as it was.
    pub fn with_default(&self, value: &ParamValue) -> ParamKind {
        let mut kind = self.clone();
        match (&mut kind, value) {
            (ParamKind::Float { default, .. }, ParamValue::Float(v)) => *default = *v,
            (ParamKind::Int { default, .. }, ParamValue::Int(v)) => *default = *v,
            (ParamKind::Bool { default }, ParamValue::Bool(v)) => *default = *v,
            (ParamKind::Enum { default, .. }, ParamValue::Enum(v)) => default.clone_from(v),
            (ParamKind::Vec2 { default, .. }, ParamValue::Vec2(v)) => *default = *v,
            (ParamKind::Vec4 { default, .. }, ParamValue::Vec4(v)) => *default = *v,
            (ParamKind::Color { default }, ParamValue::Color(v)) => *default = *v,
            (ParamKind::Path { default }, ParamValue::Path(v)) => default.clone_from(v),
            _ => {}
        }
        kind
    }

    /// The declared default, as a typed value.
    pub fn default_value(&self) -> ParamValue {
        match self {
            ParamKind::Float { default, .. } => ParamValue::Float(*default),
            ParamKind::Int { default, .. } => ParamValue::Int(*default),
            ParamKind::Bool { default } => ParamValue::Bool(*default),
            ParamKind::Enum { default, .. } => ParamValue::Enum(default.clone()),
            ParamKind::Vec2 { default, .. } => ParamValue::Vec2(*default),
            ParamKind::Vec4 { default, .. } => ParamValue::Vec4(*default),
            ParamKind::Color { default } => ParamValue::Color(*default),
            ParamKind::Path { default } => ParamValue::Path(default.clone()),
        }
    }

    /// Checks a typed value against this declaration's type and range.
    pub fn check(&self, value: &ParamValue) -> Result<(), ParamError> {
        let range_f = |v: f64, min: &Option<f64>, max: &Option<f64>| -> Result<(), ParamError> {
            // Shaders see 32-bit floats: 1e300 is finite here and infinite there.
            if !v.is_finite() || !(v as f32).is_finite() {
                return Err(ParamError::NotFinite);
            }
            if min.is_some_and(|m| v < m) || max.is_some_and(|m| v > m) {
                return Err(ParamError::OutOfRange {
                    value: format_number(v),
                    range: describe_range(min.map(format_number), max.map(format_number)),
                });
            }
            Ok(())
        };
        match (self, value) {
            (ParamKind::Float { min, max, .. }, ParamValue::Float(v)) => range_f(*v, min, max),
            (ParamKind::Int { min, max, .. }, ParamValue::Int(v)) => {
                if i32::try_from(*v).is_err() {
                    return Err(ParamError::OutOfRange {
                        value: v.to_string(),
                        range: "of 32-bit integers, which shaders use".to_string(),
                    });
                }
                if min.is_some_and(|m| *v < m) || max.is_some_and(|m| *v > m) {
                    return Err(ParamError::OutOfRange {
                        value: v.to_string(),
                        range: describe_range(
                            min.map(|m| m.to_string()),
                            max.map(|m| m.to_string()),
                        ),
                    });
                }
                Ok(())
            }
            (ParamKind::Bool { .. }, ParamValue::Bool(_)) => Ok(()),
            (ParamKind::Enum { choices, .. }, ParamValue::Enum(v)) => {
                if choices.iter().any(|c| c == v) {
                    Ok(())
                } else {
                    Err(ParamError::UnknownChoice {
                        value: v.clone(),
                        choices: choices.clone(),
                    })
                }
            }
            (ParamKind::Vec2 { min, max, .. }, ParamValue::Vec2(v)) => {
                v.iter().try_for_each(|c| range_f(*c, min, max))
            }
            (ParamKind::Vec4 { min, max, .. }, ParamValue::Vec4(v)) => {
                v.iter().try_for_each(|c| range_f(*c, min, max))
            }
            (ParamKind::Color { .. }, ParamValue::Color(v)) => {
                v.iter().try_for_each(|c| range_f(*c, &None, &None))
            }
            (ParamKind::Path { .. }, ParamValue::Path(_)) => Ok(()),
            _ => Err(ParamError::WrongType {
                expected: self.type_name(),
                found: value.type_name().to_string(),
            }),
        }
    }

    /// Interprets a literal from a graph file as a value of this type, then checks the range.
    pub fn coerce(&self, literal: &Literal) -> Result<ParamValue, ParamError> {
        let wrong = || ParamError::WrongType {
            expected: self.type_name(),
            found: literal.describe(),
        };
        let value = match (self, literal) {
            (ParamKind::Float { .. }, Literal::Float(v)) => ParamValue::Float(*v),
            (ParamKind::Float { .. }, Literal::Int(v)) => ParamValue::Float(*v as f64),
            (ParamKind::Int { .. }, Literal::Int(v)) => ParamValue::Int(*v),
            (ParamKind::Bool { .. }, Literal::Bool(v)) => ParamValue::Bool(*v),
            (ParamKind::Enum { .. }, Literal::Str(v)) => ParamValue::Enum(v.clone()),
            (ParamKind::Path { .. }, Literal::Str(v)) => ParamValue::Path(v.clone()),
            (ParamKind::Vec2 { .. }, Literal::List(v)) if v.len() == 2 => {
                ParamValue::Vec2([v[0], v[1]])
            }
            (ParamKind::Vec4 { .. }, Literal::List(v)) if v.len() == 4 => {
                ParamValue::Vec4([v[0], v[1], v[2], v[3]])
            }
            (ParamKind::Color { .. }, Literal::List(v)) if v.len() == 4 => {
                ParamValue::Color([v[0], v[1], v[2], v[3]])
            }
            (ParamKind::Color { .. }, Literal::List(v)) if v.len() == 3 => {
                ParamValue::Color([v[0], v[1], v[2], 1.0])
            }
            _ => return Err(wrong()),
        };
        self.check(&value)?;
        Ok(value)
    }

    /// Parses a value typed on a command line (`--set sigma=2.5`, `--set tint=1,0.5,0`).
    pub fn parse_text(&self, text: &str) -> Result<ParamValue, ParamError> {
        let text = text.trim();
        let bad = || ParamError::Unparsable {
            expected: self.type_name(),
            text: text.to_string(),
        };
        let floats = |n: usize| -> Result<Vec<f64>, ParamError> {
            let parts: Vec<f64> = text
                .split(',')
                .map(|p| p.trim().parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| bad())?;
            if parts.len() == n {
                Ok(parts)
            } else {
                Err(bad())
            }
        };
        let literal = match self {
            ParamKind::Float { .. } => Literal::Float(text.parse().map_err(|_| bad())?),
            ParamKind::Int { .. } => Literal::Int(text.parse().map_err(|_| bad())?),
            ParamKind::Bool { .. } => Literal::Bool(match text {
                "true" | "1" | "yes" | "on" => true,
                "false" | "0" | "no" | "off" => false,
                _ => return Err(bad()),
            }),
            ParamKind::Enum { .. } | ParamKind::Path { .. } => Literal::Str(text.to_string()),
            ParamKind::Vec2 { .. } => Literal::List(floats(2)?),
            ParamKind::Vec4 { .. } => Literal::List(floats(4)?),
            ParamKind::Color { .. } => {
                if let Some(hex) = text.strip_prefix('#') {
                    Literal::List(parse_hex_colour(hex).ok_or_else(bad)?.to_vec())
                } else {
                    let parts = floats(4).or_else(|_| floats(3))?;
                    Literal::List(parts)
                }
            }
        };
        self.coerce(&literal)
    }
}

/// `#rrggbb` or `#rrggbbaa`, sRGB-encoded as colour pickers show them, decoded to linear.
fn parse_hex_colour(hex: &str) -> Option<[f64; 4]> {
    if !(hex.len() == 6 || hex.len() == 8) || !hex.is_ascii() {
        return None;
    }
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).ok();
    let srgb_to_linear = |c: f64| {
        if c <= 0.04045 {
            c / 12.92
        } else {
            ((c + 0.055) / 1.055).powf(2.4)
        }
    };
    let r = srgb_to_linear(byte(0)? as f64 / 255.0);
    let g = srgb_to_linear(byte(2)? as f64 / 255.0);
    let b = srgb_to_linear(byte(4)? as f64 / 255.0);
    let a = if hex.len() == 8 {
        byte(6)? as f64 / 255.0
    } else {
        1.0
    };
    Some([r, g, b, a])
}

fn describe_range(min: Option<String>, max: Option<String>) -> String {
    match (min, max) {
        (Some(a), Some(b)) => format!("[{a}, {b}]"),
        (Some(a), None) => format!(">= {a}"),
        (None, Some(b)) => format!("<= {b}"),
        (None, None) => "any finite value".to_string(),
    }
}

/// Formats a float the way graph files write it: always with a decimal point.
pub fn format_number(v: f64) -> String {
    if v.is_finite() && v.fract() == 0.0 && v.abs() < 1e15 {
        format!("{v:.1}")
    } else if v.is_finite() && v != 0.0 && !(1e-4..1e15).contains(&v.abs()) {
        // 1e300, not a line of 301 digits.
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Why a parameter value was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// A value or literal of another type than the parameter's.
    #[error("expected a {expected} value, found {found}")]
    WrongType {
        /// The parameter's type name.
        expected: &'static str,
        /// What was given instead: a type name, or a literal's kind and value.
        found: String,
    },
    /// A number lies outside the declared `min` and `max`, or an `int` outside 32 bits.
    #[error("value {value} is outside the allowed range {range}")]
    OutOfRange {
        /// The number, as messages write it.
        value: String,
        /// The allowed range, in words (`[0.0, 1.0]`, `>= 1`).
        range: String,
    },
    /// An enum value is not one of its choices.
    #[error("`{value}` is not one of: {}", choices.join(", "))]
    UnknownChoice {
        /// The name given.
        value: String,
        /// The names allowed.
        choices: Vec<String>,
    },
    /// A float (or a component) is NaN or infinite, or too large for a 32-bit float.
    #[error("value is not a finite number (as a 32-bit float, which shaders use)")]
    NotFinite,
    /// Text from a command line cannot be read as a value of the parameter's type.
    #[error("cannot read `{text}` as a {expected} value")]
    Unparsable {
        /// The parameter's type name.
        expected: &'static str,
        /// The text as given, trimmed.
        text: String,
    },
}

/// A typed parameter value.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamValue {
    /// A `float`; shaders receive it as `f32`.
    Float(f64),
    /// An `int`, within 32 bits once checked; shaders receive it as `i32` or `u32`.
    Int(i64),
    /// A `bool`; shaders receive it as a `u32`, 1 or 0.
    Bool(bool),
    /// The chosen name of an `enum`; shaders receive its index as `u32`.
    Enum(String),
    /// A `vec2`; shaders receive it as `vec2<f32>`.
    Vec2([f64; 2]),
    /// A `vec4`; shaders receive it as `vec4<f32>`.
    Vec4([f64; 4]),
    /// A linear RGBA colour; shaders receive it as `vec4<f32>`.
    Color([f64; 4]),
    /// A file path as written, resolved against the graph file's folder; never reaches a shader.
    Path(String),
}

impl ParamValue {
    /// The name of the value's type, as [`ParamKind::type_name`] spells it.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamValue::Float(_) => "float",
            ParamValue::Int(_) => "int",
            ParamValue::Bool(_) => "bool",
            ParamValue::Enum(_) => "enum",
            ParamValue::Vec2(_) => "vec2",
            ParamValue::Vec4(_) => "vec4",
            ParamValue::Color(_) => "colour",
            ParamValue::Path(_) => "path",
        }
    }

    /// The literal a graph file stores for this value.
    pub fn to_literal(&self) -> Literal {
        match self {
            ParamValue::Float(v) => Literal::Float(*v),
            ParamValue::Int(v) => Literal::Int(*v),
            ParamValue::Bool(v) => Literal::Bool(*v),
            ParamValue::Enum(v) | ParamValue::Path(v) => Literal::Str(v.clone()),
            ParamValue::Vec2(v) => Literal::List(v.to_vec()),
            ParamValue::Vec4(v) | ParamValue::Color(v) => Literal::List(v.to_vec()),
        }
    }

    /// The value of a `float` or an `int`; `None` for other types.
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Float(v) => Some(*v),
            ParamValue::Int(v) => Some(*v as f64),
            _ => None,
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.to_literal())
    }
}

/// A parameter value as written in a graph file, before its type is known. Graph files
/// write plain RON values (`2.5`, `3`, `true`, `"linear"`, `[1.0, 0.5]`) so that a person can
/// edit them; the node's manifest decides what they mean.
#[derive(Clone, Debug, PartialEq)]
pub enum Literal {
    /// An integer (`3`).
    Int(i64),
    /// A number with a decimal point or an exponent (`2.5`).
    Float(f64),
    /// `true` or `false`.
    Bool(bool),
    /// A string (`"linear"`): an enum choice or a path.
    Str(String),
    /// A list of numbers (`[1.0, 0.5]`): a vector or a colour.
    List(Vec<f64>),
}

impl Literal {
    /// The literal's kind and value, for messages (`integer 3`, `list of 2 numbers`).
    pub fn describe(&self) -> String {
        match self {
            Literal::Int(v) => format!("integer {v}"),
            Literal::Float(v) => format!("number {}", format_number(*v)),
            Literal::Bool(v) => format!("boolean {v}"),
            Literal::Str(v) => format!("string \"{v}\""),
            Literal::List(v) => format!("list of {} numbers", v.len()),
        }
    }
}

impl fmt::Display for Literal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Literal::Int(v) => write!(f, "{v}"),
            Literal::Float(v) => write!(f, "{}", format_number(*v)),
            Literal::Bool(v) => write!(f, "{v}"),
            Literal::Str(v) => write!(f, "\"{v}\""),
            Literal::List(v) => {
                let parts: Vec<String> = v.iter().map(|c| format_number(*c)).collect();
                write!(f, "[{}]", parts.join(", "))
            }
        }
    }
}

impl Serialize for Literal {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            Literal::Int(v) => serializer.serialize_i64(*v),
            Literal::Float(v) => serializer.serialize_f64(*v),
            Literal::Bool(v) => serializer.serialize_bool(*v),
            Literal::Str(v) => serializer.serialize_str(v),
            Literal::List(v) => v.serialize(serializer),
        }
    }
}

impl<'de> Deserialize<'de> for Literal {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct LiteralVisitor;

        impl<'de> Visitor<'de> for LiteralVisitor {
            type Value = Literal;

            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a number, a boolean, a string or a list of numbers")
            }
            fn visit_bool<E: de::Error>(self, v: bool) -> Result<Literal, E> {
                Ok(Literal::Bool(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Literal, E> {
                Ok(Literal::Int(v))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Literal, E> {
                i64::try_from(v)
                    .map(Literal::Int)
                    .map_err(|_| E::custom("integer too large"))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Literal, E> {
                Ok(Literal::Float(v))
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Literal, E> {
                Ok(Literal::Str(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Literal, A::Error> {
                let mut values = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    values.push(v);
                }
                Ok(Literal::List(values))
            }
        }

        deserializer.deserialize_any(LiteralVisitor)
    }
}
