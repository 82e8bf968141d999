//! `voxarm set PROJECT KEY=VALUE ...`: any project setting by script, the way the workbench's
//! panels set them (grid, silhouette thresholds, carve mode, fitter, filter...).
//!
//! KEY is a dotted path into the project file (see `engine::project`): `grid.voxel_cm=0.5`,
//! `carve.volume=silhouette`, `silhouette.difference.threshold=30`. A camera is named by its
//! name: `cameras.front.silhouette.threshold=40`; list items by index (`grid.dims.2=120`).
//! VALUE is JSON (`[150,150,100]`, `true`, `2.5`), or taken as a string when it does not parse.
//! A silhouette threshold takes a plain number of levels (stored as `{"levels": 40}`) or
//! `auto`. The edited project is checked as a whole (unknown keys, wrong types, values out of
//! range) and only then saved, atomically; a rejected setting is named with the reason, and
//! nothing is written.

use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::{Value, json};

use super::Outcome;
use crate::engine::fsutil;
use crate::engine::pipeline::auto_grid::{AutoGrid, auto_grid};
use crate::engine::project::{Project, ProjectError};

#[derive(Debug, clap::Args)]
#[command(about = "Set project settings by dotted key: grid.voxel_cm=0.5 carve.volume=silhouette")]
pub struct Args {
    pub project: PathBuf,
    /// KEY=VALUE settings (VALUE as JSON, or a string; a silhouette threshold: levels or auto).
    #[arg(required = true, value_parser = parse_assignment)]
    pub settings: Vec<Assignment>,
    /// `grid=auto` sizes the grid from this frame's hull (default: 8 frames spread over the
    /// take).
    #[arg(long)]
    pub frame: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

/// One `KEY=VALUE` of the command line.
#[derive(Clone, Debug, PartialEq)]
pub struct Assignment {
    pub key: String,
    /// VALUE as typed, for messages.
    pub text: String,
    /// VALUE as it goes into the project file.
    pub value: Value,
}

fn parse_assignment(s: &str) -> Result<Assignment, String> {
    let Some((key, text)) = s.split_once('=') else {
        return Err(format!("'{s}' is not KEY=VALUE"));
    };
    let key = key.trim();
    if key.is_empty() {
        return Err(format!("'{s}' has no key before '='"));
    }
    let value = serde_json::from_str(text).unwrap_or_else(|_| Value::String(text.to_string()));
    Ok(Assignment {
        key: key.to_string(),
        text: text.to_string(),
        value: natural_value(key, value),
    })
}

/// Whether `key` holds a silhouette threshold (`"auto"` or `{"levels": N}` in the file).
fn is_threshold_key(key: &str) -> bool {
    let segments: Vec<&str> = key.split('.').collect();
    matches!(
        segments.as_slice(),
        ["silhouette", "difference", "threshold"] | ["cameras", _, "silhouette", "threshold"]
    )
}

/// The value the file wants for what a person types: a plain number for a threshold is a
/// number of levels.
fn natural_value(key: &str, value: Value) -> Value {
    if is_threshold_key(key) && value.is_number() {
        json!({ "levels": value })
    } else {
        value
    }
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
    let root: Value =
        serde_json::from_str(&before.to_json()).context("reading the project back")?;
    let (settings, auto) = resolve_auto_grid(&args.settings, &before, path, args.frame)?;
    let after = edited(&root, &settings, path)
        .map_err(|reason| anyhow::anyhow!("{reason}; {} was not changed", path.display()))?;
    fsutil::write_atomic(path, after.to_json().as_bytes())?;
    let keys: Vec<&str> = settings.iter().map(|a| a.key.as_str()).collect();
    let mut text = format!("set {} in {}\n", keys.join(", "), path.display());
    if let Some(a) = &auto {
        let [lo, hi] = a.person_cm;
        let g = &a.grid;
        text += &format!(
            "grid=auto: the person spans ({:.0}, {:.0}, {:.0})..({:.0}, {:.0}, {:.0}) cm in frames {:?}; grid from ({:.0}, {:.0}, {:.0}) cm, {} x {} x {} voxels of {} cm\n",
            lo[0],
            lo[1],
            lo[2],
            hi[0],
            hi[1],
            hi[2],
            a.frames,
            g.origin_cm[0],
            g.origin_cm[1],
            g.origin_cm[2],
            g.dims[0],
            g.dims[1],
            g.dims[2],
            g.voxel_cm
        );
    }
    Ok(Outcome {
        json: json!({
            "project": path.display().to_string(),
            "set": keys,
            "grid_auto": auto.map(|a| json!({
                "grid": a.grid,
                "common_view_cm": a.common_view_cm,
                "person_cm": a.person_cm,
                "frames": a.frames,
            })),
        }),
        text,
        exit_code: 0,
    })
}

/// `grid=auto` replaced by the grid [`auto_grid`] finds (the cameras' common view and the
/// person's hull in it), at the project's voxel size.
fn resolve_auto_grid(
    settings: &[Assignment],
    project: &Project,
    path: &Path,
    frame: Option<usize>,
) -> anyhow::Result<(Vec<Assignment>, Option<AutoGrid>)> {
    let mut auto = None;
    let mut out = Vec::with_capacity(settings.len());
    for a in settings {
        if a.key == "grid" && a.value == Value::String("auto".into()) {
            let frames = frame.map(|f| vec![f]);
            let found = auto_grid(project, path, frames.as_deref())
                .with_context(|| format!("grid=auto; {} was not changed", path.display()))?;
            let value = serde_json::to_value(found.grid).context("writing the grid")?;
            out.push(Assignment {
                key: a.key.clone(),
                text: value.to_string(),
                value,
            });
            auto = Some(found);
        } else {
            out.push(a.clone());
        }
    }
    Ok((out, auto))
}

/// The project with every setting applied, or why not: the setting that is rejected on its
/// own (key, value and reason), else the reason the settings fail together.
fn edited(root: &Value, settings: &[Assignment], path: &Path) -> Result<Project, String> {
    let together = match apply(root, settings, path) {
        Ok(project) => return Ok(project),
        Err((Some(a), reason)) => return Err(rejected(a, &reason)),
        Err((None, reason)) => reason,
    };
    for a in settings {
        if let Err((_, reason)) = apply(root, std::slice::from_ref(a), path) {
            return Err(rejected(a, &reason));
        }
    }
    let all: Vec<String> = settings
        .iter()
        .map(|a| format!("{}={}", a.key, a.text))
        .collect();
    Err(format!(
        "{} are rejected together: {together}",
        all.join(" ")
    ))
}

/// `root` with `settings` applied and checked as a project; on error the setting whose key
/// could not be placed, if it was that, and the reason.
fn apply<'a>(
    root: &Value,
    settings: &'a [Assignment],
    path: &Path,
) -> Result<Project, (Option<&'a Assignment>, String)> {
    let mut root = root.clone();
    for a in settings {
        set_value(&mut root, &a.key, a.value.clone()).map_err(|e| (Some(a), e))?;
    }
    let text = serde_json::to_string_pretty(&root).map_err(|e| (None, e.to_string()))?;
    Project::from_json(&text, path).map_err(|e| (None, rejection(&e, path)))
}

fn rejected(a: &Assignment, reason: &str) -> String {
    format!("{}={} is rejected: {reason}", a.key, a.text)
}

/// Why the edited project is refused, in the words of the setting: the file's name and the
/// position in the generated text are left out (the user never saw that text).
fn rejection(e: &ProjectError, path: &Path) -> String {
    let text = match e {
        ProjectError::Parse { message, .. } => match message.rfind(" at line ") {
            Some(at) => message[..at].to_string(),
            None => message.clone(),
        },
        other => other.to_string(),
    };
    let prefix = format!("{}: ", path.display());
    let text = text.strip_prefix(&prefix).unwrap_or(&text).to_string();
    if text.starts_with("unknown field") {
        format!("{text}: no such setting; check the key (names: src/engine/project.rs)")
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::project::ProjectCamera;
    use crate::engine::silhouette::Threshold;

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
        assert_eq!(parse_assignment("a.b=[1,2]").unwrap().value, json!([1, 2]));
        assert_eq!(
            parse_assignment("a=silhouette").unwrap().value,
            json!("silhouette")
        );
        assert!(parse_assignment("novalue").is_err());
    }

    fn project_root() -> Value {
        let camera = ProjectCamera {
            name: "front".into(),
            image_size_px: [640, 480],
            image_from_world: None,
            distortion: Default::default(),
            correspondences: Vec::new(),
            images: Default::default(),
            intrinsics: None,
            silhouette: Default::default(),
        };
        serde_json::from_str(&Project::new("t", vec![camera]).to_json()).unwrap()
    }

    fn assignments(settings: &[&str]) -> Vec<Assignment> {
        settings
            .iter()
            .map(|s| parse_assignment(s).unwrap())
            .collect()
    }

    #[test]
    fn a_plain_number_for_a_silhouette_threshold_means_levels() {
        let settings = assignments(&[
            "silhouette.difference.threshold=25",
            "cameras.front.silhouette.threshold=40",
        ]);
        let p = edited(&project_root(), &settings, Path::new("p.json")).unwrap();
        assert_eq!(p.silhouette.difference.threshold, Threshold::Levels(25.0));
        assert_eq!(
            p.cameras[0].silhouette.threshold,
            Some(Threshold::Levels(40.0))
        );
        let auto = assignments(&["cameras.front.silhouette.threshold=auto"]);
        let p = edited(&project_root(), &auto, Path::new("p.json")).unwrap();
        assert_eq!(p.cameras[0].silhouette.threshold, Some(Threshold::Auto));
        // Other numbers stay numbers (the fit's threshold is a plain share).
        assert_eq!(
            parse_assignment("fit.threshold=0.5").unwrap().value,
            json!(0.5)
        );
    }

    #[test]
    fn a_rejected_setting_is_named_with_its_reason() {
        let root = project_root();
        let path = Path::new("/some/where/p.json");
        let reason = |settings: &[&str]| edited(&root, &assignments(settings), path).unwrap_err();
        let bad_mode = reason(&["grid.voxel_cm=0.5", "carve.volume=hull"]);
        assert!(
            bad_mode.starts_with("carve.volume=hull is rejected: unknown variant `hull`"),
            "{bad_mode}"
        );
        let negative = reason(&["silhouette.difference.threshold=-3"]);
        assert!(
            negative.contains("silhouette.difference.threshold=-3 is rejected")
                && negative.contains(">= 0"),
            "{negative}"
        );
        let typo = reason(&["grid.voxel=2"]);
        assert!(
            typo.contains("grid.voxel=2 is rejected: unknown field `voxel`")
                && typo.contains("no such setting"),
            "{typo}"
        );
        let no_camera = reason(&["cameras.back.silhouette.threshold=3"]);
        assert!(
            no_camera.starts_with("cameras.back.silhouette.threshold=3 is rejected")
                && no_camera.contains("no item 'back'"),
            "{no_camera}"
        );
        // Fine alone, wrong together: both named.
        let swapped = reason(&["silhouette.skin.cb_min=120", "silhouette.skin.cb_max=100"]);
        assert!(
            swapped.contains(
                "silhouette.skin.cb_min=120 silhouette.skin.cb_max=100 are rejected together"
            ),
            "{swapped}"
        );
        for message in [bad_mode, negative, typo, no_camera, swapped] {
            assert!(
                !message.contains("not a valid project file")
                    && !message.contains("restore")
                    && !message.contains("line "),
                "{message}"
            );
        }
    }
}
