//! Vehicle and world files: strict TOML parsing and validation with errors that name the
//! file, the key, the value and the line.
//!
//! Parsing is two-phase: serde (`deny_unknown_fields` everywhere) catches unknown keys,
//! wrong types and missing fields; then [`Check`] validates physical ranges (mass > 0,
//! finite numbers, positive rates, known path names). Either way the result is one
//! [`SpecError`] whose message reads `file:line: table.key = value: what is wrong`.

pub mod overrides;
pub mod params;
pub mod vehicle;
pub mod world;

use std::fmt;
use std::path::{Path, PathBuf};

/// A file that could not be loaded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SpecError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// The file.
        file: PathBuf,
        /// The operating system's reason.
        reason: String,
    },
    /// Neither a file nor a known name.
    #[error("{}", format_not_found(.given, .what, .dir, .available))]
    NotFound {
        /// What was given.
        given: PathBuf,
        /// What kind of file (`vehicle`, `world`, `sweep`).
        what: &'static str,
        /// Where names are looked up.
        dir: PathBuf,
        /// The names there.
        available: Vec<String>,
    },
    /// The file is malformed or holds a non-physical value.
    #[error("{}", format_invalid(.file, *.line, .key, .value, .message))]
    Invalid {
        /// The file.
        file: PathBuf,
        /// 1-based line of the offending key, when known.
        line: Option<usize>,
        /// Dotted key path (`chassis.mass_kg`, `sensors[1].rate_hz`).
        key: String,
        /// The value as written (empty when missing).
        value: String,
        /// What is wrong.
        message: String,
    },
}

fn format_invalid(
    file: &Path,
    line: Option<usize>,
    key: &str,
    value: &str,
    message: &str,
) -> String {
    let loc = line.map_or_else(
        || file.display().to_string(),
        |l| format!("{}:{l}", file.display()),
    );
    match (key.is_empty(), value.is_empty()) {
        (true, _) => format!("{loc}: {message}"),
        (false, true) => format!("{loc}: {key}: {message}"),
        (false, false) => format!("{loc}: {key} = {value}: {message}"),
    }
}

fn format_not_found(given: &Path, what: &str, dir: &Path, available: &[String]) -> String {
    let list = if available.is_empty() {
        "none".to_owned()
    } else {
        available.join(", ")
    };
    format!(
        "{}: no such file, and no {what} of that name in {}/ (available: {list})",
        given.display(),
        dir.display()
    )
}

/// Where files of each kind are found by name.
#[must_use]
pub fn default_dir(kind: params::FileKind) -> (&'static str, PathBuf) {
    match kind {
        params::FileKind::Vehicle => ("vehicle", PathBuf::from("vehicles")),
        params::FileKind::World => ("world", PathBuf::from("worlds")),
        params::FileKind::Sweep => ("sweep", Path::new("worlds").join("sweeps")),
    }
}

/// The `.toml` stems in `dir`, sorted.
#[must_use]
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(Result::ok)
                .map(|e| e.path())
                .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "toml"))
                .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// A command-line file argument: a path, or a name (file stem) looked up in the kind's
/// directory (`car` → `vehicles/car.toml`, `car_path_2` → `worlds/car_path_2.toml`,
/// `smoke` → `worlds/sweeps/smoke.toml`), relative to the working directory.
///
/// # Errors
/// [`SpecError::NotFound`] listing the available names when neither exists.
pub fn resolve(kind: params::FileKind, given: &Path) -> Result<PathBuf, SpecError> {
    if given.is_file() {
        return Ok(given.to_owned());
    }
    let (what, dir) = default_dir(kind);
    let is_name = given.components().count() == 1 && given.extension().is_none();
    if is_name {
        let candidate = dir.join(given).with_extension("toml");
        if candidate.is_file() {
            return Ok(candidate);
        }
    }
    Err(SpecError::NotFound {
        given: given.to_owned(),
        what,
        available: names_in(&dir),
        dir,
    })
}

/// Reads a file to a string.
///
/// # Errors
/// [`SpecError::Io`].
pub fn read(path: &Path) -> Result<String, SpecError> {
    std::fs::read_to_string(path).map_err(|e| SpecError::Io {
        file: path.to_owned(),
        reason: e.to_string(),
    })
}

/// Parses TOML text into `T`, mapping serde errors to [`SpecError::Invalid`] with the
/// key, value and line recovered from the error's span.
///
/// # Errors
/// [`SpecError::Invalid`].
pub fn parse<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, SpecError> {
    toml::from_str(text).map_err(|e| {
        let (line, key, value) = e.span().map_or((None, String::new(), String::new()), |s| {
            locate(text, s.start)
        });
        let message = e.message().trim().to_owned();
        // Missing fields have no useful span: name the table from the message.
        SpecError::Invalid {
            file: path.to_owned(),
            line,
            key,
            value,
            message,
        }
    })
}

/// The 1-based line, dotted key path and value text of the `key = value` line holding
/// byte `offset`.
fn locate(text: &str, offset: usize) -> (Option<usize>, String, String) {
    let offset = offset.min(text.len());
    let line_no = text[..offset].matches('\n').count() + 1;
    let line = text.lines().nth(line_no - 1).unwrap_or("");
    let table = enclosing_table(text, line_no);
    let stripped = strip_comment(line);
    match stripped.split_once('=') {
        Some((k, v)) => {
            let k = k.trim();
            let key = if table.is_empty() {
                k.to_owned()
            } else {
                format!("{table}.{k}")
            };
            (Some(line_no), key, v.trim().to_owned())
        }
        None => (Some(line_no), table, String::new()),
    }
}

fn strip_comment(line: &str) -> &str {
    // Values here never contain '#' inside strings in practice; keep it simple and
    // honest: strings with '#' would be cut in the message only, not in parsing.
    line.split_once('#').map_or(line, |(a, _)| a)
}

/// The table path (`chassis`, `sensors[2]`) in force at line `line_no` (1-based).
fn enclosing_table(text: &str, line_no: usize) -> String {
    let mut current = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
    for line in text.lines().take(line_no) {
        let t = strip_comment(line).trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim().to_owned();
            let idx = counts.entry(name.clone()).or_insert(0);
            current = format!("{name}[{idx}]");
            *idx += 1;
        } else if let Some(name) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            current = name.trim().to_owned();
        }
    }
    current
}

/// The line and value text of `key` inside table `table` (`sensors[1]` for the second
/// `[[sensors]]`), if written.
fn find_key(text: &str, table: &str, key: &str) -> Option<(usize, String)> {
    let mut current = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
    for (i, line) in text.lines().enumerate() {
        let t = strip_comment(line).trim();
        if let Some(name) = t.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let name = name.trim().to_owned();
            let idx = counts.entry(name.clone()).or_insert(0);
            current = format!("{name}[{idx}]");
            *idx += 1;
            continue;
        }
        if let Some(name) = t.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            current = name.trim().to_owned();
            continue;
        }
        if current == table
            && let Some((k, v)) = t.split_once('=')
            && k.trim() == key
        {
            return Some((i + 1, v.trim().to_owned()));
        }
    }
    None
}

/// The line of the header of `table`, if present.
fn find_table(text: &str, table: &str) -> Option<usize> {
    text.lines()
        .position(|l| {
            let t = strip_comment(l).trim();
            t.strip_prefix('[')
                .and_then(|r| r.strip_suffix(']'))
                .is_some_and(|n| n.trim() == table)
        })
        .map(|i| i + 1)
}

/// Range checks after parsing; the first failure becomes the file's error.
pub struct Check<'a> {
    file: &'a Path,
    text: &'a str,
    error: Option<SpecError>,
}

impl<'a> Check<'a> {
    /// Starts checking `text`, read from `file`.
    #[must_use]
    pub fn new(file: &'a Path, text: &'a str) -> Self {
        Self {
            file,
            text,
            error: None,
        }
    }

    /// Records a failure of `table.key` (value shown as written in the file).
    pub fn fail(
        &mut self,
        table: &str,
        key: &str,
        shown: impl fmt::Display,
        message: impl Into<String>,
    ) {
        if self.error.is_some() {
            return;
        }
        // A missing key is reported at its table's header line.
        let found = if key.is_empty() {
            find_table(self.text, table).map(|l| (l, String::new()))
        } else {
            find_key(self.text, table, key)
                .or_else(|| find_table(self.text, table).map(|l| (l, String::new())))
        };
        let (line, value) = found.map_or((None, shown.to_string()), |(l, v)| (Some(l), v));
        let path = match (table.is_empty(), key.is_empty()) {
            (true, _) => key.to_owned(),
            (false, true) => format!("[{table}]"),
            (false, false) => format!("{table}.{key}"),
        };
        self.error = Some(SpecError::Invalid {
            file: self.file.to_owned(),
            line,
            key: path,
            value,
            message: message.into(),
        });
    }

    /// Whether the header of `table` is written in the file.
    #[must_use]
    pub fn has_table(&self, table: &str) -> bool {
        find_table(self.text, table).is_some()
    }

    /// Whether `table.key` is written in the file.
    #[must_use]
    pub fn has_key(&self, table: &str, key: &str) -> bool {
        find_key(self.text, table, key).is_some()
    }

    /// `value` must be finite and `> 0`.
    pub fn positive(&mut self, table: &str, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(table, key, value, "must be a finite number > 0");
        }
    }

    /// `value` must be finite and `≥ 0`.
    pub fn non_negative(&mut self, table: &str, key: &str, value: f64) {
        if !(value.is_finite() && value >= 0.0) {
            self.fail(table, key, value, "must be a finite number >= 0");
        }
    }

    /// `value` must be finite.
    pub fn finite(&mut self, table: &str, key: &str, value: f64) {
        if !value.is_finite() {
            self.fail(table, key, value, "must be a finite number");
        }
    }

    /// `lo ≤ value ≤ hi`.
    pub fn within(&mut self, table: &str, key: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            self.fail(table, key, value, format!("must be within [{lo}, {hi}]"));
        }
    }

    /// `value` must lie in the documented range of `table.key` ([`params`]).
    pub fn range(&mut self, table: &str, key: &str, value: f64) {
        match params::lookup(table, key).map(|p| p.rule) {
            Some(params::Rule::Range(lo, hi) | params::Rule::List(lo, hi, _)) => {
                if !(value.is_finite() && value >= lo && value <= hi) {
                    self.fail(
                        table,
                        key,
                        value,
                        format!(
                            "must be within [{}, {}] (the documented range)",
                            params::show(lo),
                            params::show(hi)
                        ),
                    );
                }
            }
            _ => self.fail(
                table,
                key,
                value,
                "has no documented range (a bug in agvlab)",
            ),
        }
    }

    /// `values` must have `len` entries (`len` = `None`: any number), each in the
    /// documented range of `table.key`.
    pub fn range_list(&mut self, table: &str, key: &str, values: &[f64], len: Option<usize>) {
        if let Some(len) = len
            && values.len() != len
        {
            let what = params::lookup(table, key).map_or("", |p| match p.rule {
                params::Rule::List(_, _, t) => t,
                _ => "",
            });
            self.fail(
                table,
                key,
                format!("{values:?}"),
                format!("must have {len} entries ({what})"),
            );
            return;
        }
        let Some(params::Rule::List(lo, hi, _)) = params::lookup(table, key).map(|p| p.rule) else {
            self.fail(table, key, "", "has no documented range (a bug in agvlab)");
            return;
        };
        if let Some(bad) = values
            .iter()
            .find(|v| !(v.is_finite() && **v >= lo && **v <= hi))
        {
            self.fail(
                table,
                key,
                format!("{values:?}"),
                format!(
                    "every entry must be within [{}, {}] (found {bad})",
                    params::show(lo),
                    params::show(hi)
                ),
            );
        }
    }

    /// Whether a failure has been recorded.
    #[must_use]
    pub fn failed(&self) -> bool {
        self.error.is_some()
    }

    /// `values` must have `len` entries, each finite and `≥ 0` (`> 0` if `strict`).
    pub fn weights(&mut self, table: &str, key: &str, values: &[f64], len: usize, strict: bool) {
        if values.len() != len {
            self.fail(
                table,
                key,
                format!("{values:?}"),
                format!(
                    "must have {len} entries (one per {})",
                    if key.starts_with('r') {
                        "input"
                    } else {
                        "state"
                    }
                ),
            );
            return;
        }
        if let Some(bad) = values
            .iter()
            .find(|v| !(v.is_finite() && (**v > 0.0 || (!strict && **v == 0.0))))
        {
            let need = if strict { "> 0" } else { ">= 0" };
            self.fail(
                table,
                key,
                format!("{values:?}"),
                format!("every entry must be finite and {need} (found {bad})"),
            );
        }
    }

    /// The first failure, if any.
    ///
    /// # Errors
    /// The recorded [`SpecError`].
    pub fn finish(self) -> Result<(), SpecError> {
        self.error.map_or(Ok(()), Err)
    }
}

/// Whether a number is exactly zero (serde's `skip_serializing_if` for keys whose
/// absence means zero, so a resolved file lists only what was set).
#[allow(clippy::trivially_copy_pass_by_ref, clippy::float_cmp)]
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_keys_in_tables_and_array_tables() {
        let text = "[a]\nx = 1\n\n[[s]]\nk = 2\n[[s]]\nk = 3 # third\n";
        assert_eq!(find_key(text, "a", "x"), Some((2, "1".to_owned())));
        assert_eq!(find_key(text, "s[1]", "k"), Some((7, "3".to_owned())));
        let off = text.find("k = 3").expect("present");
        assert_eq!(
            locate(text, off),
            (Some(7), "s[1].k".to_owned(), "3".to_owned())
        );
    }
}
