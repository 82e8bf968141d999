//! `voxarm skin learn PROJECT --camera NAME|all --frame K --skin [CAM:]X,Y,W,H ...
//! [--background [CAM:]X,Y,W,H ...]`: learns a Gaussian skin model from boxes marked on one
//! frame (`engine::silhouette::learn_skin_model_from`), prints how it does on the marked
//! pixels next to the model it replaces, and saves it into the project (atomically).
//!
//! `--camera NAME` takes the boxes on that camera's image and saves the model as that
//! camera's own setting; `--camera all` saves it in the shared settings (every camera without
//! a model of its own follows it) and each box names its camera (`--skin cam02:560,330,60,90`),
//! so boxes on several cameras are pooled.

use std::path::{Path, PathBuf};

use anyhow::{Context, bail};
use serde_json::{Value, json};

use super::Outcome;
use crate::engine::pipeline::{CameraImage, load_camera_image};
use crate::engine::project::Project;
use crate::engine::silhouette::{
    GaussianSkin, LearnedSkin, MarkedImage, PixelRect, SilhouetteConfig, SkinModel, SkinRates,
    learn_skin_model_from, skin_rates,
};

#[derive(Debug, clap::Args)]
#[command(about = "Learn the skin colour of a recording from boxes marked on a frame")]
pub struct Args {
    #[command(subcommand)]
    pub action: Action,
    /// Print one JSON object instead of text.
    #[arg(long, global = true)]
    pub json: bool,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// Learn a Gaussian (Cb, Cr) skin model from boxes on skin (and on background) and save it.
    Learn(LearnArgs),
}

#[derive(Debug, clap::Args)]
pub struct LearnArgs {
    pub project: PathBuf,
    /// The camera whose image the boxes are on, whose own setting the model becomes; `all`:
    /// the shared setting, boxes named by camera (`CAM:X,Y,W,H`).
    #[arg(long)]
    pub camera: String,
    /// The frame the boxes are on.
    #[arg(long, default_value_t = 0)]
    pub frame: usize,
    /// A box holding only skin, `[CAM:]X,Y,W,H` in px (repeat for more).
    #[arg(long = "skin", required = true, value_name = "[CAM:]X,Y,W,H", value_parser = parse_mark)]
    pub skin: Vec<Mark>,
    /// A box holding only background, `[CAM:]X,Y,W,H` (repeat): the threshold is set to
    /// reject it while keeping most of the skin.
    #[arg(long = "background", value_name = "[CAM:]X,Y,W,H", value_parser = parse_mark)]
    pub background: Vec<Mark>,
}

/// A box, optionally on a named camera.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Mark {
    pub camera: Option<String>,
    pub rect: PixelRect,
}

fn parse_mark(s: &str) -> Result<Mark, String> {
    let (camera, rect) = match s.rsplit_once(':') {
        Some((camera, rect)) => (Some(camera.to_string()), rect),
        None => (None, s),
    };
    Ok(Mark {
        camera,
        rect: rect.parse()?,
    })
}

pub fn run(args: &Args) -> anyhow::Result<Outcome> {
    match &args.action {
        Action::Learn(learn) => run_learn(learn),
    }
}

/// Where the model goes: the shared settings or one camera's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Scope {
    Shared,
    Camera(usize),
}

fn run_learn(args: &LearnArgs) -> anyhow::Result<Outcome> {
    let path = &args.project;
    let mut project = Project::load(path)?;
    let scope = if args.camera == "all" {
        Scope::Shared
    } else {
        Scope::Camera(camera_index(&project, &args.camera)?)
    };
    if args.frame >= project.frame_count {
        bail!(
            "frame {} is past the end: the project has {} frames (0..={})",
            args.frame,
            project.frame_count,
            project.frame_count.saturating_sub(1)
        );
    }
    // Per camera (index into the project): its skin and background boxes.
    let mut boxes: Vec<(Vec<PixelRect>, Vec<PixelRect>)> =
        vec![(Vec::new(), Vec::new()); project.cameras.len()];
    for (marks, background) in [(&args.skin, false), (&args.background, true)] {
        for mark in marks {
            let c = mark_camera(&project, scope, mark)?;
            let side = if background {
                &mut boxes[c].1
            } else {
                &mut boxes[c].0
            };
            side.push(mark.rect);
        }
    }
    let images = load_marked(&project, path, args.frame, &boxes)?;
    let marked: Vec<MarkedImage> = images
        .iter()
        .map(|(c, image)| MarkedImage {
            image,
            skin: &boxes[*c].0,
            background: &boxes[*c].1,
        })
        .collect();
    let before = effective(&project, scope);
    let before_rates = skin_rates(&before.skin, &before.skin_model, &marked)?;
    let learned = learn_skin_model_from(&marked).context("learning the skin model")?;
    let model = SkinModel::Gaussian(learned.model);
    match scope {
        Scope::Shared => project.silhouette.skin_model = model,
        Scope::Camera(c) => project.cameras[c].silhouette.skin_model = Some(model),
    }
    // Learned models are valid by construction; checked anyway before anything is written.
    effective(&project, scope).validate()?;
    project.save(path)?;
    Ok(report(
        &project,
        path,
        args,
        scope,
        &learned,
        &before,
        &before_rates,
    ))
}

fn camera_index(project: &Project, name: &str) -> anyhow::Result<usize> {
    project
        .cameras
        .iter()
        .position(|c| c.name == name)
        .with_context(|| {
            let names: Vec<&str> = project.cameras.iter().map(|c| c.name.as_str()).collect();
            format!(
                "the project has no camera '{name}'; give one of {} or all",
                names.join(", ")
            )
        })
}

/// The camera a box is on: its own prefix, or the `--camera` one.
fn mark_camera(project: &Project, scope: Scope, mark: &Mark) -> anyhow::Result<usize> {
    match (&mark.camera, scope) {
        (Some(name), Scope::Shared) => camera_index(project, name),
        (Some(name), Scope::Camera(c)) => {
            let on = camera_index(project, name)?;
            if on != c {
                bail!(
                    "the box {name}:{} is on another camera than --camera {}; learn one camera's model from its own image, or use --camera all",
                    mark.rect,
                    project.cameras[c].name
                );
            }
            Ok(c)
        }
        (None, Scope::Camera(c)) => Ok(c),
        (None, Scope::Shared) if project.cameras.len() == 1 => Ok(0),
        (None, Scope::Shared) => bail!(
            "with --camera all, say which camera each box is on: --skin {}:{}",
            project.cameras[0].name,
            mark.rect
        ),
    }
}

/// The frame's image of every camera with a box on it.
fn load_marked(
    project: &Project,
    path: &Path,
    frame: usize,
    boxes: &[(Vec<PixelRect>, Vec<PixelRect>)],
) -> anyhow::Result<Vec<(usize, image::RgbImage)>> {
    let mut images = Vec::new();
    for (c, (skin, background)) in boxes.iter().enumerate() {
        if skin.is_empty() && background.is_empty() {
            continue;
        }
        let cam = &project.cameras[c];
        let Some(image) = load_camera_image(path, cam, CameraImage::Frame(frame))? else {
            bail!(
                "camera '{}' has no frames in the project; give it footage first",
                cam.name
            );
        };
        images.push((c, image));
    }
    Ok(images)
}

fn effective(project: &Project, scope: Scope) -> SilhouetteConfig {
    match scope {
        Scope::Shared => project.silhouette,
        Scope::Camera(c) => project
            .silhouette
            .with_overrides(&project.cameras[c].silhouette),
    }
}

fn model_name(model: &SkinModel) -> &'static str {
    match model {
        SkinModel::Box {} => "box",
        SkinModel::Gaussian(_) => "gaussian",
    }
}

fn rates_json(rates: &SkinRates) -> Value {
    json!({"skin_kept": rates.skin_kept, "background_rejected": rates.background_rejected})
}

fn rates_text(rates: &SkinRates) -> String {
    let mut text = format!("keeps {:.1} % of the marked skin", 100.0 * rates.skin_kept);
    if let Some(r) = rates.background_rejected {
        text += &format!(", rejects {:.1} % of the marked background", 100.0 * r);
    }
    text
}

fn report(
    project: &Project,
    path: &Path,
    args: &LearnArgs,
    scope: Scope,
    learned: &LearnedSkin,
    before: &SilhouetteConfig,
    before_rates: &SkinRates,
) -> Outcome {
    let GaussianSkin {
        mean,
        cov,
        max_mahalanobis,
        y_min,
    } = learned.model;
    let scope_name = match scope {
        Scope::Shared => "all".to_string(),
        Scope::Camera(c) => project.cameras[c].name.clone(),
    };
    let mut text = format!(
        "learned from {} skin and {} background pixels of frame {}: Cb, Cr mean {:.1}, {:.1}, sigma {:.1}, {:.1}, correlation {:.2}; skin within {:.2} (Mahalanobis), luma >= {:.0}\n",
        learned.pixels[0],
        learned.pixels[1],
        args.frame,
        mean[0],
        mean[1],
        cov[0][0].sqrt(),
        cov[1][1].sqrt(),
        cov[0][1] / (cov[0][0] * cov[1][1]).sqrt(),
        max_mahalanobis,
        y_min
    );
    text += &format!("  learned model: {}\n", rates_text(&learned.rates));
    text += &format!(
        "  before ({}): {}\n",
        model_name(&before.skin_model),
        rates_text(before_rates)
    );
    text += &match scope {
        Scope::Shared => {
            let own: Vec<&str> = project
                .cameras
                .iter()
                .filter(|c| c.silhouette.skin_model.is_some())
                .map(|c| c.name.as_str())
                .collect();
            let mut t = format!("saved as the shared skin model in {}\n", path.display());
            if !own.is_empty() {
                t += &format!(
                    "  (cameras with a model of their own keep it: {})\n",
                    own.join(", ")
                );
            }
            t
        }
        Scope::Camera(_) => format!(
            "saved as camera {scope_name}'s skin model in {}\n",
            path.display()
        ),
    };
    let mode = effective(project, scope).mode;
    if !matches!(
        mode,
        crate::engine::silhouette::SilhouetteMode::Skin
            | crate::engine::silhouette::SilhouetteMode::SkinAndForeground
    ) {
        text += &format!(
            "  note: the silhouette mode is {mode:?}, which uses no skin key; the model takes effect in the skin modes\n"
        );
    }
    Outcome {
        json: json!({
            "project": path.display().to_string(),
            "frame": args.frame,
            "camera": scope_name,
            "model": SkinModel::Gaussian(learned.model),
            "pixels": {"skin": learned.pixels[0], "background": learned.pixels[1]},
            "learned": rates_json(&learned.rates),
            "before": {"model": model_name(&before.skin_model), "rates": rates_json(before_rates)},
        }),
        text,
        exit_code: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_parse_with_and_without_a_camera() {
        assert_eq!(
            parse_mark("cam02:560,330,60,90"),
            Ok(Mark {
                camera: Some("cam02".into()),
                rect: PixelRect {
                    x: 560,
                    y: 330,
                    w: 60,
                    h: 90
                }
            })
        );
        assert!(matches!(
            parse_mark("1,2,3,4"),
            Ok(Mark { camera: None, .. })
        ));
        assert!(parse_mark("cam02:1,2,3").is_err());
    }
}
