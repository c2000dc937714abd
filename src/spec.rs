//! What every case file's reading shares: the error that names the file and the field, typed
//! deserialization that keeps the field of a type error, allowed ranges and short numbers. The
//! kinds and the loading of files live in `cases`; nothing here knows a kind.

use std::path::{Path, PathBuf};

/// A bad case file or path: which file, which field, what is allowed.
#[derive(Debug, thiserror::Error)]
#[error("{}: {field}: {message}", file.display())]
pub struct SpecError {
    pub file: PathBuf,
    pub field: String,
    pub message: String,
}

impl SpecError {
    pub fn new(file: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        SpecError {
            file: file.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }
}

/// Keys every case file has.
#[derive(Clone, Debug)]
pub struct Common {
    pub id: String,
    pub kind: String,
    pub title: String,
    pub reference: String,
}

/// The field a TOML syntax error is in: the key it names (a duplicate), else the key on its line,
/// under the table header above it.
pub fn syntax_field(text: &str, e: &toml::de::Error) -> String {
    let message = e.message();
    if let Some(rest) = message.strip_prefix("duplicate key `") {
        let key = rest.split('`').next().unwrap_or_default();
        let table = rest.split("in table `").nth(1).and_then(|t| t.split('`').next());
        return match table {
            Some(t) => format!("{}.{}", clip(t), clip(key)),
            None => clip(key),
        };
    }
    let Some(start) = e.span().map(|s| s.start.min(text.len())) else {
        return "toml".into();
    };
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let table = text[..line_start]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('[') && l.contains(']'))
        .map(table_name);
    match (table, line_key(text, e)) {
        (Some(t), Some(k)) => format!("{}.{}", clip(&t), k),
        (None, Some(k)) => k,
        (Some(t), None) => clip(&t),
        (None, None) => "toml".into(),
    }
}

/// The name in a `[table]` or `[[array]]` header line, without a comment after it.
fn table_name(header: &str) -> String {
    let inside = header.trim_start_matches('[');
    inside.split(']').next().unwrap_or_default().trim().to_string()
}

/// The name on a file's top-level `kind = "..."` line, read without the TOML parser (for files it
/// refuses).
pub fn kind_line(text: &str) -> Option<String> {
    text.lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with('['))
        .filter_map(|l| l.split_once('='))
        .find(|(key, _)| key.trim() == "kind")
        .and_then(|(_, value)| {
            let value = value.trim();
            let quote = value.chars().next().filter(|c| *c == '"' || *c == '\'')?;
            value[1..].split(quote).next().map(str::to_string)
        })
}

/// The key of the `key = value` line an error points at.
fn line_key(text: &str, e: &toml::de::Error) -> Option<String> {
    let start = e.span()?.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or_default();
    line.split_once('=')
        .map(|(k, _)| k.trim())
        .filter(|k| !k.is_empty() && !k.starts_with('#') && !k.starts_with('['))
        .map(clip)
}

/// Deserializes a kind's raw spec, naming the field of a type error, a missing or an unknown key,
/// with what that field allows (`allowed` maps a dotted field to its description).
pub fn typed<T: serde::de::DeserializeOwned>(
    path: &Path,
    text: &str,
    allowed: fn(&str) -> Option<String>,
) -> Result<T, SpecError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let at = e.path().to_string();
        let at = if at == "." { String::new() } else { at };
        let inner = e.into_inner();
        let message = inner.message().trim().to_string();
        let key = ["missing field `", "unknown field `"]
            .iter()
            .find_map(|p| message.strip_prefix(p))
            .and_then(|rest| rest.split('`').next());
        let field = match (key, at.is_empty()) {
            (Some(k), true) => k.to_string(),
            (Some(k), false) if !at.ends_with(k) => format!("{at}.{k}"),
            (Some(_), false) => at,
            // Inside a tagged table (the contact model) the path stops at the table: the key is
            // the one on the error's line.
            (None, _) => match line_key(text, &inner) {
                Some(k) if at.is_empty() => k,
                Some(k) if !at.split('.').any(|p| p == k) && !at.contains('[') => format!("{at}.{k}"),
                _ if at.is_empty() => "toml".to_string(),
                _ => at,
            },
        };
        toml_error(path, text, &inner, &field, allowed(&field))
    })
}

/// A toml or serde error with the file, the field, the line and what the field allows.
pub fn toml_error(
    path: &Path,
    text: &str,
    e: &toml::de::Error,
    field: &str,
    allowed: Option<String>,
) -> SpecError {
    let message = clip_quoted(&shorten_numbers(e.message().trim()));
    let place = match e.span() {
        Some(span) => format!(
            "line {}: ",
            text[..span.start.min(text.len())].matches('\n').count() + 1
        ),
        None => String::new(),
    };
    let allowed = allowed.map(|a| format!(" (allowed: {a})")).unwrap_or_default();
    SpecError::new(path, field, format!("{place}{message}{allowed}"))
}

/// Long runs of digits in a message (a float printed in full) in short exponent form.
fn shorten_numbers(message: &str) -> String {
    let mut out = String::new();
    let mut rest = message;
    while let Some(start) = rest.find(|c: char| c.is_ascii_digit()) {
        out.push_str(&rest[..start]);
        let tail = &rest[start..];
        let end = tail
            .find(|c: char| !(c.is_ascii_digit() || c == '.' || c == 'e' || c == 'E' || c == '-' || c == '+'))
            .unwrap_or(tail.len());
        let token = &tail[..end];
        match token.parse::<f64>() {
            Ok(v) if token.len() > 12 => out.push_str(&short(v)),
            _ => out.push_str(token),
        }
        rest = &tail[end..];
    }
    out.push_str(rest);
    out
}

/// Quoted strings in a message (a value echoed back) cut to a length that fits in a message.
fn clip_quoted(message: &str) -> String {
    let clip_between = |text: &str, quote: char| {
        text.split(quote)
            .enumerate()
            .map(|(i, part)| if i % 2 == 1 { clip(part) } else { part.to_string() })
            .collect::<Vec<_>>()
            .join(&quote.to_string())
    };
    clip_between(&clip_between(message, '"'), '`')
}

/// A string from a case file, cut to a length that fits in a message.
pub fn clip(s: &str) -> String {
    if s.chars().count() <= 40 {
        s.to_string()
    } else {
        format!("{}…", s.chars().take(40).collect::<String>())
    }
}

/// A number in a few characters: 0.25, 18.4979, 1e-308, 1.2345e12, NaN, inf.
pub fn short(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    // Six significant digits: enough to recognise the number, short enough to read.
    crate::report::format::sig(v, 6)
}

/// An allowed range of a number: each end open or closed; `hi` may be infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bound {
    pub lo: f64,
    pub lo_closed: bool,
    pub hi: f64,
    pub hi_closed: bool,
    pub unit: &'static str,
}

impl Bound {
    /// [lo, hi].
    pub const fn closed(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: true,
            hi,
            hi_closed: true,
            unit,
        }
    }

    /// (lo, hi].
    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: false,
            hi,
            hi_closed: true,
            unit,
        }
    }

    /// [lo, hi).
    pub const fn below(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: true,
            hi,
            hi_closed: false,
            unit,
        }
    }

    /// (lo, hi).
    pub const fn open(lo: f64, hi: f64, unit: &'static str) -> Bound {
        Bound {
            lo,
            lo_closed: false,
            hi,
            hi_closed: false,
            unit,
        }
    }

    pub fn contains(&self, v: f64) -> bool {
        let above = if self.lo_closed { v >= self.lo } else { v > self.lo };
        let below = if self.hi_closed { v <= self.hi } else { v < self.hi };
        v.is_finite() && above && below
    }

    /// "a number in (0, 1]", "a number > 0 m".
    pub fn describe(&self) -> String {
        let unit = if self.unit.is_empty() {
            String::new()
        } else {
            format!(" {}", self.unit)
        };
        if self.hi.is_infinite() {
            let op = if self.lo_closed { "≥" } else { ">" };
            return format!("a finite number {op} {}{unit}", short(self.lo));
        }
        format!(
            "a number in {}{}, {}{}{unit}",
            if self.lo_closed { "[" } else { "(" },
            short(self.lo),
            short(self.hi),
            if self.hi_closed { "]" } else { ")" }
        )
    }
}

/// Checks used by every kind's validation.
pub struct Validator<'a> {
    pub file: &'a Path,
}

impl Validator<'_> {
    pub fn err(&self, field: &str, message: impl Into<String>) -> SpecError {
        SpecError::new(self.file, field, message)
    }

    /// `value` if it lies in `bound`; else a refusal naming the field, the value and the range.
    pub fn bounded(&self, field: &str, value: f64, bound: Bound) -> Result<f64, SpecError> {
        if bound.contains(value) {
            Ok(value)
        } else {
            Err(self.err(
                field,
                format!("{} is not allowed: must be {}", short(value), bound.describe()),
            ))
        }
    }

    pub fn positive(&self, field: &str, value: f64, unit: &str) -> Result<f64, SpecError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            Err(self.err(
                field,
                format!(
                    "{} is not allowed: must be a finite number > 0{unit}",
                    short(value)
                ),
            ))
        }
    }

    /// lo ≤ value < hi, or lo < value ≤ hi, as the flags say.
    pub fn within(
        &self,
        field: &str,
        value: f64,
        lo: (f64, bool),
        hi: (f64, bool),
        unit: &str,
    ) -> Result<f64, SpecError> {
        let bound = Bound {
            lo: lo.0,
            lo_closed: lo.1,
            hi: hi.0,
            hi_closed: hi.1,
            unit: "",
        };
        if bound.contains(value) {
            Ok(value)
        } else {
            let unit = if unit.is_empty() {
                String::new()
            } else {
                format!(" {unit}")
            };
            let range = format!(
                "{}{}, {}{}",
                if lo.1 { "[" } else { "(" },
                short(lo.0),
                short(hi.0),
                if hi.1 { "]" } else { ")" }
            );
            Err(self.err(
                field,
                format!("{} is not allowed: must lie in {range}{unit}", short(value)),
            ))
        }
    }

    /// No value twice in a list (the runs would repeat and their outputs collide).
    pub fn distinct(&self, field: &str, values: &[f64]) -> Result<(), SpecError> {
        for (k, v) in values.iter().enumerate() {
            if let Some(first) = values[..k].iter().position(|w| w == v) {
                return Err(self.err(
                    &format!("{field}[{k}]"),
                    format!(
                        "{} is already {field}[{first}]: each value is run once",
                        short(*v)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A list of at most `max` entries, at least one.
    pub fn list_len(&self, field: &str, len: usize, max: usize) -> Result<(), SpecError> {
        if len == 0 {
            Err(self.err(field, format!("is empty: give 1 to {max} values")))
        } else if len > max {
            Err(self.err(field, format!("has {len} values: allowed 1 to {max}")))
        } else {
            Ok(())
        }
    }

    /// A derived quantity that must come out finite and positive, named with the fields it comes from.
    pub fn derived(&self, fields: &str, what: &str, value: f64) -> Result<f64, SpecError> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.err(
                fields,
                format!(
                    "{what} computes to {} from these values: they are outside what the engine can represent",
                    short(value)
                ),
            ))
        }
    }

    pub fn identifier(&self, field: &str, value: &str) -> Result<(), SpecError> {
        let shown = if value.is_empty() {
            "(empty)".to_string()
        } else {
            clip(value)
        };
        let ok = !value.is_empty()
            && value.len() <= 80
            && value
                .chars()
                .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_');
        if ok {
            Ok(())
        } else {
            Err(self.err(
                field,
                format!("`{shown}` must be 1–80 characters of a–z, 0–9, '-' or '_' (it names a folder)"),
            ))
        }
    }

    pub fn text(&self, field: &str, value: &str) -> Result<(), SpecError> {
        if value.trim().is_empty() {
            Err(self.err(field, "must not be empty"))
        } else {
            Ok(())
        }
    }
}
