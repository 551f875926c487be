//! `--set key.path=value` overrides. The file is parsed into a TOML table, each assignment
//! sets its dotted path (creating missing tables; a numeric segment indexes an array), and
//! the table is deserialised again after every assignment so that a key that does not
//! exist is reported against the assignment that introduced it. The value is read as a
//! TOML value (`3`, `2.5`, `true`, `[1, 2]`, `"text"`), and as a bare string otherwise
//! (`start.init=front`).

use super::ScenarioError;
use super::file::ScenarioFile;

/// The scenario file of `text` with `overrides` applied.
pub(super) fn parse_with_overrides(
    text: &str,
    origin: &str,
    overrides: &[String],
) -> Result<ScenarioFile, ScenarioError> {
    let parse_error = |message: String| ScenarioError::Parse { origin: origin.to_string(), message };
    let file: ScenarioFile = toml::from_str(text).map_err(|e| parse_error(e.to_string()))?;
    if overrides.is_empty() {
        return Ok(file);
    }
    let mut root = toml::Value::Table(text.parse::<toml::Table>().map_err(|e| parse_error(e.to_string()))?);
    let mut last = file;
    for assignment in overrides {
        let fail = |reason: String| ScenarioError::Override {
            origin: origin.to_string(),
            assignment: assignment.clone(),
            reason,
        };
        let (path, raw) = assignment.split_once('=').ok_or_else(|| fail("expected key.path=value".into()))?;
        let segments: Vec<&str> = path.trim().split('.').map(str::trim).collect();
        if segments.iter().any(|s| s.is_empty()) {
            return Err(fail(format!("`{}` is not a dotted key path", path.trim())));
        }
        set_path(&mut root, &segments, parse_value(raw.trim())).map_err(fail)?;
        last = root.clone().try_into().map_err(|e: toml::de::Error| fail(e.message().to_string()))?;
    }
    Ok(last)
}

/// A TOML value from the text after `=`, or the text itself as a string.
fn parse_value(raw: &str) -> toml::Value {
    format!("value = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("value"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()))
}

/// Sets `segments` (non-empty) below `node` to `value`.
fn set_path(node: &mut toml::Value, segments: &[&str], value: toml::Value) -> Result<(), String> {
    let mut current = node;
    for (depth, segment) in segments.iter().enumerate() {
        let last = depth + 1 == segments.len();
        let here = segments[..depth].join(".");
        current = match current {
            toml::Value::Table(table) => {
                if last {
                    table.insert(segment.to_string(), value);
                    return Ok(());
                }
                table.entry(segment.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(items) => {
                let len = items.len();
                let slot = segment
                    .parse::<usize>()
                    .ok()
                    .and_then(|i| items.get_mut(i))
                    .ok_or_else(|| format!("`{here}` is an array of {len}; `{segment}` is not an index in it"))?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            other => return Err(format!("`{here}` is a {}, not a table", other.type_str())),
        };
    }
    Ok(())
}
