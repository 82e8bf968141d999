//! `voxarm set PROJECT KEY=VALUE ...`: any project setting by script, the way the workbench's
//! panels set them (grid, silhouette thresholds, carve mode, fitter, filter...).
//!
//! KEY is a dotted path into the project file (see `engine::project`): `grid.voxel_cm=0.5`,
//! `carve.volume=silhouette`, `silhouette.threshold=30`. A camera is named by its name:
//! `cameras.front.silhouette.threshold=40`; list items by index (`grid.dims.2=120`). VALUE is
//! JSON (`[150,150,100]`, `true`, `2.5`), or taken as a string when it does not parse. The
//! edited project is checked as a whole (unknown keys, wrong types, values out of range) and
//! only then saved, atomically; nothing is written on error.

use std::path::PathBuf;

use anyhow::Context;
use serde_json::{Value, json};

use super::Outcome;
use crate::engine::fsutil;
use crate::engine::project::Project;

#[derive(Debug, clap::Args)]
#[command(about = "Set project settings by dotted key: grid.voxel_cm=0.5 carve.volume=silhouette")]
pub struct Args {
    pub project: PathBuf,
    /// KEY=VALUE settings (VALUE as JSON, or a string).
    #[arg(required = true, value_parser = parse_assignment)]
    pub settings: Vec<(String, Value)>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

fn parse_assignment(s: &str) -> Result<(String, Value), String> {
    let Some((key, value)) = s.split_once('=') else {
        return Err(format!("'{s}' is not KEY=VALUE"));
    };
    if key.trim().is_empty() {
        return Err(format!("'{s}' has no key before '='"));
    }
    let value = serde_json::from_str(value).unwrap_or_else(|_| Value::String(value.to_string()));
    Ok((key.trim().to_string(), value))
}

/// Sets `key` (dotted) in `root` to `value`; a missing last key of an object is added (the
/// file leaves defaults out), a missing inner one is an error.
pub fn set_value(root: &mut Value, key: &str, value: Value) -> Result<(), String> {
    let segments: Vec<&str> = key.split('.').collect();
    let mut node = root;
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        let here = segments[..i].join(".");
        node = match node {
            Value::Object(map) => {
                if last {
                    map.insert((*seg).to_string(), value);
                    return Ok(());
                }
                map.entry((*seg).to_string()).or_insert_with(|| json!({}))
            }
            Value::Array(items) => {
                let index = match seg.parse::<usize>() {
                    Ok(n) => Some(n),
                    Err(_) => items
                        .iter()
                        .position(|item| item.get("name").and_then(Value::as_str) == Some(seg)),
                };
                let Some(index) = index.filter(|&n| n < items.len()) else {
                    return Err(format!(
                        "'{here}' has no item '{seg}' (give an index below {} or an item's name)",
                        items.len()
                    ));
                };
                if last {
                    items[index] = value;
                    return Ok(());
                }
                &mut items[index]
            }
            other => {
                return Err(format!(
                    "'{here}' is {other}, not a group of settings; '{seg}' cannot go inside it"
                ));
            }
        };
    }
    Err("empty key".into())
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    let path = &args.project;
    // Loading first refuses broken or newer files before anything is edited.
    let before = Project::load(path)?;
    let mut root: Value =
        serde_json::from_str(&before.to_json()).context("reading the project back")?;
    for (key, value) in &args.settings {
        set_value(&mut root, key, value.clone()).map_err(|e| anyhow::anyhow!("{key}: {e}"))?;
    }
    let text = serde_json::to_string_pretty(&root).context("writing the project")?;
    let after = Project::from_json(&text, path).context(
        "the project would not be valid with these settings, so nothing was saved; check the key names and values (docs: src/engine/project.rs)",
    )?;
    fsutil::write_atomic(path, after.to_json().as_bytes())?;
    let keys: Vec<&str> = args.settings.iter().map(|(k, _)| k.as_str()).collect();
    Ok(Outcome {
        json: json!({"project": path.display().to_string(), "set": keys}),
        text: format!("set {} in {}\n", keys.join(", "), path.display()),
        exit_code: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dotted_keys_reach_objects_named_items_and_indices() {
        let mut v = json!({"grid": {"dims": [1, 2, 3]}, "cameras": [{"name": "front"}]});
        set_value(&mut v, "grid.dims.2", json!(9)).unwrap();
        set_value(&mut v, "cameras.front.silhouette.threshold", json!(40)).unwrap();
        set_value(&mut v, "carve.volume", json!("silhouette")).unwrap();
        assert_eq!(v["grid"]["dims"], json!([1, 2, 9]));
        assert_eq!(v["cameras"][0]["silhouette"]["threshold"], json!(40));
        assert_eq!(v["carve"]["volume"], json!("silhouette"));
        assert!(
            set_value(&mut v, "cameras.back.x", json!(1))
                .unwrap_err()
                .contains("no item 'back'")
        );
        assert!(set_value(&mut v, "grid.dims.0.x", json!(1)).is_err());
        assert_eq!(parse_assignment("a.b=[1,2]").unwrap().1, json!([1, 2]));
        assert_eq!(
            parse_assignment("a=silhouette").unwrap().1,
            json!("silhouette")
        );
        assert!(parse_assignment("novalue").is_err());
    }
}
