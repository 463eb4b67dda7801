//! Edits of a world or vehicle file by dotted key, applied to the file's text before it
//! is parsed and validated like any file (`reference.speed_mps = 20`,
//! `sensors[1].noise_std = 0.01`, `chassis.mass_kg = 1800`). The edit keeps the file's
//! layout, so a value an override makes invalid is reported at its own line with the
//! file, key and value, as for a value written in the file.

use std::path::Path;

use super::SpecError;

/// One edit: a dotted key path and a TOML value literal (`20`, `1e-3`, `"slalom"`,
/// `[1.0, 2.0]`, `true`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Override {
    /// Dotted key path in the file: `table.key`, `array_of_tables[i].key` (or
    /// `array_of_tables.i.key`), `table.sub.key`.
    pub key: String,
    /// The value as a TOML literal.
    pub value: String,
}

fn invalid(file: &Path, key: &str, value: &str, message: String) -> SpecError {
    SpecError::Invalid {
        file: file.to_owned(),
        line: None,
        key: key.to_owned(),
        value: value.to_owned(),
        message: format!("override: {message}"),
    }
}

/// The parts of a dotted key: names and array indices (`sensors[1].rate_hz` and
/// `sensors.1.rate_hz` are both `sensors`, `1`, `rate_hz`).
fn parts(key: &str) -> Vec<String> {
    key.replace('[', ".")
        .replace(']', "")
        .split('.')
        .map(str::trim)
        .map(str::to_owned)
        .collect()
}

/// `text` (the file at `file`) with `overrides` applied in order.
///
/// # Errors
/// [`SpecError::Invalid`] naming the file and the override's key when the file is not
/// TOML, the key is empty or names an index the file does not have, the path runs
/// through a value that is not a table, or the value is not a TOML literal. Keys the
/// file format does not know are left for the parser to reject (strictly, with the
/// line).
pub fn apply(file: &Path, text: &str, overrides: &[Override]) -> Result<String, SpecError> {
    if overrides.is_empty() {
        return Ok(text.to_owned());
    }
    let mut doc: toml_edit::DocumentMut = text
        .parse()
        .map_err(|e| invalid(file, "", "", format!("the file is not TOML: {e}")))?;
    for o in overrides {
        let fail = |m: String| invalid(file, &o.key, &o.value, m);
        let value: toml_edit::Value = o
            .value
            .trim()
            .parse()
            .map_err(|e| fail(format!("{:?} is not a TOML value ({e})", o.value)))?;
        let path = parts(&o.key);
        let Some((last, tables)) = path.split_last() else {
            return Err(fail("empty key".to_owned()));
        };
        if path.iter().any(String::is_empty) {
            return Err(fail(format!("{:?} is not a dotted key", o.key)));
        }
        let mut table: &mut dyn toml_edit::TableLike = doc.as_table_mut();
        let mut i = 0;
        while i < tables.len() {
            let name = &tables[i];
            if !table.contains_key(name) {
                table.insert(name, toml_edit::Item::Table(toml_edit::Table::new()));
            }
            let Some(item) = table.get_mut(name) else {
                return Err(fail(format!("{name:?} cannot be made a table")));
            };
            table = match item {
                toml_edit::Item::ArrayOfTables(a) => {
                    let len = a.len();
                    let index = tables.get(i + 1).ok_or_else(|| {
                        fail(format!(
                            "{name:?} is a list of tables: give an index, {name}[0].key"
                        ))
                    })?;
                    let n: usize = index.parse().map_err(|_| {
                        fail(format!(
                            "{index:?} is not an index of {name} ({len} entries)"
                        ))
                    })?;
                    i += 1;
                    a.get_mut(n).ok_or_else(|| {
                        fail(format!(
                            "{name}[{n}]: the file has {len} (indices 0..{len})"
                        ))
                    })?
                }
                other => other
                    .as_table_like_mut()
                    .ok_or_else(|| fail(format!("{name:?} is a value, not a table")))?,
            };
            i += 1;
        }
        match table.get_mut(last) {
            Some(toml_edit::Item::Value(v)) => {
                // Keep the key's position and comments; replace the value.
                let decor = v.decor().clone();
                *v = value;
                *v.decor_mut() = decor;
            }
            Some(_) => return Err(fail(format!("{last:?} is a table, not a value"))),
            None => {
                table.insert(last, toml_edit::Item::Value(value));
            }
        }
    }
    Ok(doc.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(key: &str, value: &str) -> Override {
        Override {
            key: key.to_owned(),
            value: value.to_owned(),
        }
    }

    const TEXT: &str = "[world]\nname = \"w\" # the name\n\n[reference]\nspeed_mps = 15.0\n\n[[sensors]]\nkind = \"velocity\"\nnoise_std = 0.02\n\n[[sensors]]\nkind = \"heading\"\nnoise_std = 0.001\n";

    #[test]
    fn values_are_replaced_in_place_and_keys_added() {
        let f = Path::new("w.toml");
        let out = apply(
            f,
            TEXT,
            &[
                o("reference.speed_mps", "20"),
                o("sensors[1].noise_std", "0.01"),
                o("sensors.0.rate_hz", "50.0"),
                o("reference.path", "\"slalom\""),
                o("mismatch.iz_scale", "1.2"),
            ],
        )
        .expect("applies");
        let v: toml::Table = toml::from_str(&out).expect("toml");
        assert_eq!(v["reference"]["speed_mps"].as_integer(), Some(20));
        assert_eq!(v["reference"]["path"].as_str(), Some("slalom"));
        assert_eq!(v["sensors"][1]["noise_std"].as_float(), Some(0.01));
        assert_eq!(v["sensors"][0]["rate_hz"].as_float(), Some(50.0));
        assert_eq!(v["mismatch"]["iz_scale"].as_float(), Some(1.2));
        // The layout is kept: the edited value is on its own line, the comment stays.
        let line = |t: &str, k: &str| t.lines().position(|l| l.starts_with(k));
        assert_eq!(line(&out, "speed_mps"), line(TEXT, "speed_mps"));
        assert!(out.contains("name = \"w\" # the name"));
    }

    #[test]
    fn bad_overrides_name_the_file_and_key() {
        let f = Path::new("w.toml");
        for (key, value, says) in [
            ("sensors[5].noise_std", "1", "the file has 2"),
            ("sensors.x.noise_std", "1", "not an index"),
            ("sensors.noise_std", "1", "give an index"),
            ("reference.speed_mps.x", "1", "a value, not a table"),
            ("reference", "1", "a table, not a value"),
            ("reference.speed_mps", "fast", "not a TOML value"),
            ("", "1", "not a dotted key"),
        ] {
            let e = apply(f, TEXT, &[o(key, value)]).expect_err(key).to_string();
            assert!(e.contains("w.toml") && e.contains(says), "{key}: {e}");
        }
    }
}
