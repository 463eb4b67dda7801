//! Reading Magic Formula coefficients from a `.tir` tire property file (the MDI/ADAMS
//! format of MF-Tyre and PAC2002).
//!
//! A `.tir` file is a list of `[SECTION]`s of `KEY = value` lines; `$` starts a comment
//! anywhere outside quotes, `!` a comment line; strings are quoted with `'`. What is
//! read, and how strictly:
//!
//! - `[MODEL]`: `FITTYP` 5 or 6 (MF 5.x), or `PROPERTY_FILE_FORMAT = 'PAC2002'` (MF 5.2),
//!   or `FITTYP` 61 or 62 (MF 6.1, 6.2, evaluated at zero camber and the nominal
//!   inflation pressure, where their force equations are MF 5.2's with `p_Ky4`, and
//!   their relaxation lengths follow from the `[STRUCTURAL]` carcass stiffnesses);
//!   any other model is an error.
//!   `TYRESIDE` `'LEFT'` (default) or `'RIGHT'`: the side of the vehicle the data
//!   describe; tires on the other side are mirrored.
//! - `[UNITS]`: SI only (`meter`, `newton`, `radian(s)`, `kg`, `second`); another unit is
//!   an error rather than a silent conversion. A file without `[UNITS]` is SI.
//! - `[VERTICAL]` `FNOMIN`, `[DIMENSION]` `UNLOADED_RADIUS`, `[STRUCTURAL]`
//!   `LONGITUDINAL_STIFFNESS`, `LATERAL_STIFFNESS`, and the coefficients of
//!   [`super::magic_formula::COEFFICIENTS`] in `[SCALING_COEFFICIENTS]`,
//!   `[LONGITUDINAL_COEFFICIENTS]` and `[LATERAL_COEFFICIENTS]`: each must be a finite
//!   number and given once; the required ones must be there.
//! - Everything else (aligning, overturning, rolling, camber, pressure and turn-slip
//!   terms, other sections, tables such as `[SHAPE]`) is not used by the model and is
//!   skipped; in the sections above, a line that is not `KEY = value` is an error.
//!
//! Errors name the file, the line, `SECTION.KEY`, the value and what is wrong.

use std::collections::BTreeMap;
use std::path::Path;

use super::magic_formula::COEFFICIENTS;
use crate::files::SpecError;

/// Which side of the vehicle a file's data describe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Left-hand tires use the data as they are (`TYRESIDE = 'LEFT'`, the default).
    Left,
    /// Right-hand tires do.
    Right,
}

impl Side {
    /// `"left"` or `"right"`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
        }
    }
}

/// What a `.tir` file gives.
#[derive(Debug, Clone, PartialEq)]
pub struct TirFile {
    /// The coefficients found, by book name (`p_Cy1`).
    pub coefficients: BTreeMap<String, f64>,
    /// `TYRESIDE`.
    pub side: Side,
    /// The model the file declares (`MF 5.2`, `MF 6.1 at zero camber`).
    pub model: String,
}

/// Sections whose lines must all be `KEY = value`.
const READ_SECTIONS: &[&str] = &[
    "MODEL",
    "UNITS",
    "DIMENSION",
    "VERTICAL",
    "SCALING_COEFFICIENTS",
    "LONGITUDINAL_COEFFICIENTS",
    "LATERAL_COEFFICIENTS",
    "STRUCTURAL",
];

/// Reads and checks the `.tir` file at `path`.
///
/// # Errors
/// [`SpecError`] naming the file, line, `SECTION.KEY` and value.
pub fn load(path: &Path) -> Result<TirFile, SpecError> {
    let text = crate::files::read(path)?;
    parse(path, &text)
}

/// Strips a `$` comment outside quotes.
fn strip(line: &str) -> &str {
    let mut quoted = false;
    for (i, ch) in line.char_indices() {
        match ch {
            '\'' | '"' => quoted = !quoted,
            '$' if !quoted => return &line[..i],
            _ => {}
        }
    }
    line
}

/// A value as written: a quoted string's contents, or the bare text.
fn unquote(v: &str) -> &str {
    let v = v.trim();
    v.strip_prefix('\'')
        .and_then(|s| s.strip_suffix('\''))
        .or_else(|| v.strip_prefix('"').and_then(|s| s.strip_suffix('"')))
        .unwrap_or(v)
        .trim()
}

/// Parses `text` as if read from `path` (see the module docs).
///
/// # Errors
/// [`SpecError::Invalid`].
#[allow(clippy::too_many_lines)]
pub fn parse(path: &Path, text: &str) -> Result<TirFile, SpecError> {
    let err = |line: usize, key: String, value: &str, message: String| SpecError::Invalid {
        file: path.to_owned(),
        line: Some(line),
        key,
        value: value.to_owned(),
        message,
    };
    let mut section = String::new();
    let mut coefficients = BTreeMap::new();
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut side = Side::Left;
    let mut model: Option<(usize, String, String)> = None;
    let mut format: Option<(usize, String)> = None;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        let trimmed = raw.trim_start();
        if trimmed.starts_with('!') {
            continue;
        }
        let line = strip(raw).trim();
        if line.is_empty() {
            continue;
        }
        if let Some(name) = line.strip_prefix('[').and_then(|s| s.strip_suffix(']')) {
            section = name.trim().to_ascii_uppercase();
            continue;
        }
        if !READ_SECTIONS.contains(&section.as_str()) {
            continue;
        }
        let Some((k, v)) = line.split_once('=') else {
            return Err(err(
                n,
                format!("[{section}]"),
                line,
                "expected KEY = value".to_owned(),
            ));
        };
        let key = k.trim().to_ascii_uppercase();
        let value = unquote(v);
        let dotted = format!("{section}.{key}");
        if let Some(first) = seen.insert(dotted.clone(), n) {
            return Err(err(
                n,
                dotted,
                value,
                format!("given twice (first on line {first})"),
            ));
        }
        match section.as_str() {
            "UNITS" => {
                let ok: &[&str] = match key.as_str() {
                    "LENGTH" => &["meter", "metre", "m"],
                    "FORCE" => &["newton", "n"],
                    "ANGLE" => &["radian", "radians", "rad"],
                    "MASS" => &["kg", "kilogram"],
                    "TIME" => &["second", "sec", "s"],
                    _ => &[],
                };
                if !ok.is_empty() && !ok.iter().any(|u| value.eq_ignore_ascii_case(u)) {
                    return Err(err(
                        n,
                        dotted,
                        value,
                        format!(
                            "only SI units are read (here: '{}'); convert the file",
                            ok[0]
                        ),
                    ));
                }
            }
            "MODEL" => match key.as_str() {
                "FITTYP" => model = Some((n, dotted, value.to_owned())),
                "PROPERTY_FILE_FORMAT" => format = Some((n, value.to_owned())),
                "TYRESIDE" => {
                    side = match value.to_ascii_uppercase().as_str() {
                        "LEFT" | "SYMMETRIC" => Side::Left,
                        "RIGHT" => Side::Right,
                        _ => {
                            return Err(err(
                                n,
                                dotted,
                                value,
                                "must be 'LEFT' or 'RIGHT'".to_owned(),
                            ));
                        }
                    }
                }
                _ => {}
            },
            _ => {
                let Some(info) = COEFFICIENTS
                    .iter()
                    .find(|c| c.section == section && c.tir.eq_ignore_ascii_case(&key))
                else {
                    continue;
                };
                let x: f64 = value.parse().map_err(|_| {
                    err(
                        n,
                        dotted.clone(),
                        value,
                        format!("{} must be a number", info.book),
                    )
                })?;
                if !x.is_finite() {
                    return Err(err(
                        n,
                        dotted,
                        value,
                        format!("{} must be finite", info.book),
                    ));
                }
                coefficients.insert(info.book.to_owned(), x);
            }
        }
    }
    let model = match (&model, &format) {
        (Some((n, dotted, v)), _) => match v.parse::<f64>().ok() {
            Some(x) if x == 5.0 || x == 6.0 => "MF 5.2".to_owned(),
            Some(x) if x == 61.0 || x == 62.0 => {
                format!(
                    "MF 6.{} at zero camber and nominal pressure",
                    if x == 61.0 { 1 } else { 2 }
                )
            }
            _ => {
                return Err(err(
                    *n,
                    dotted.clone(),
                    v,
                    "unsupported Magic Formula version: FITTYP 5 or 6 (MF 5.2), 61 or 62 (MF 6.1, 6.2) are read"
                        .to_owned(),
                ));
            }
        },
        (None, Some((_, f))) if f.eq_ignore_ascii_case("PAC2002") => "MF 5.2".to_owned(),
        (None, Some((n, f))) => {
            return Err(err(
                *n,
                "MODEL.PROPERTY_FILE_FORMAT".to_owned(),
                f,
                "unsupported tire model: 'PAC2002' (or FITTYP 5, 6, 61, 62) is read".to_owned(),
            ));
        }
        (None, None) => {
            return Err(SpecError::Invalid {
                file: path.to_owned(),
                line: None,
                key: "[MODEL]".to_owned(),
                value: String::new(),
                message: "no FITTYP or PROPERTY_FILE_FORMAT: which Magic Formula is this?"
                    .to_owned(),
            });
        }
    };
    for c in COEFFICIENTS {
        if c.default.is_none() && !coefficients.contains_key(c.book) {
            return Err(SpecError::Invalid {
                file: path.to_owned(),
                line: None,
                key: format!("{}.{}", c.section, c.tir),
                value: String::new(),
                message: format!("missing: {} ({}) is required", c.book, c.doc),
            });
        }
    }
    Ok(TirFile {
        coefficients,
        side,
        model,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[MDI_HEADER]
FILE_TYPE = 'tir'
! a comment line
[UNITS]
LENGTH = 'meter'
FORCE = 'newton'
[MODEL]
PROPERTY_FILE_FORMAT = 'PAC2002'
TYRESIDE = 'RIGHT'   $ the side
[DIMENSION]
UNLOADED_RADIUS = 0.31
[SHAPE]
{radial width}
 1.0    0.0
[VERTICAL]
FNOMIN = 4000
[LONGITUDINAL_COEFFICIENTS]
PCX1 = 1.65 $Shape factor
PDX1 = 1.2
PKX1 = 21.5
RBX1 = 12.3
RCX1 = 1.1
QSX1 = 0.1
[LATERAL_COEFFICIENTS]
PCY1 = 1.3
PDY1 = .99E+00
PKY1 = -15.3
PKY2 = 1.7
RBY1 = 10.6
RCY1 = 1.0
PDY3 = 9.9
";

    #[test]
    fn reads_the_used_keys_and_skips_the_rest() {
        let f = parse(Path::new("t.tir"), MINIMAL).expect("parses");
        assert_eq!(f.side, Side::Right);
        assert_eq!(f.model, "MF 5.2");
        assert_eq!(f.coefficients["p_Dy1"], 0.99);
        assert_eq!(f.coefficients["F_z0"], 4000.0);
        assert_eq!(f.coefficients["R_0"], 0.31);
        assert!(!f.coefficients.contains_key("p_Dy3"));
    }

    fn error(text: &str) -> String {
        parse(Path::new("t.tir"), text)
            .expect_err("must fail")
            .to_string()
    }

    #[test]
    fn located_errors() {
        let e = error(&MINIMAL.replace("PKY2 = 1.7", "PKY2 = 1.7x"));
        assert_eq!(
            e,
            "t.tir:28: LATERAL_COEFFICIENTS.PKY2 = 1.7x: p_Ky2 must be a number"
        );
        let e = error(&MINIMAL.replace("FORCE = 'newton'", "FORCE = 'kN'"));
        assert!(
            e.starts_with("t.tir:6: UNITS.FORCE = kN: only SI units"),
            "{e}"
        );
        let e = error(&MINIMAL.replace("PROPERTY_FILE_FORMAT = 'PAC2002'", "FITTYP = 21"));
        assert!(
            e.starts_with("t.tir:8: MODEL.FITTYP = 21: unsupported"),
            "{e}"
        );
        let e = error(&MINIMAL.replace("RCY1 = 1.0\n", ""));
        assert!(
            e.starts_with("t.tir: LATERAL_COEFFICIENTS.RCY1: missing: r_Cy1"),
            "{e}"
        );
        let e = error(&MINIMAL.replace("PCY1 = 1.3", "PCY1 = 1.3\nPCY1 = 1.4"));
        assert!(e.contains("given twice (first on line 25)"), "{e}");
        let e = error(&MINIMAL.replace("PCX1 = 1.65", "PCX1 1.65"));
        assert!(e.contains("[LONGITUDINAL_COEFFICIENTS]") && e.contains("expected KEY = value"));
        let e = error(&MINIMAL.replace("TYRESIDE = 'RIGHT'", "TYRESIDE = 'UP'"));
        assert!(
            e.contains("MODEL.TYRESIDE = UP: must be 'LEFT' or 'RIGHT'"),
            "{e}"
        );
        let e = error(&MINIMAL.replace("PDX1 = 1.2", "PDX1 = inf"));
        assert!(e.contains("p_Dx1 must be finite"), "{e}");
    }
}
