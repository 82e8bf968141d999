//! `voxarm --screenshots DIR`: the workbench visits each panel of the open project (running
//! tracking once for the Track panel), waits until the panel shows processed data, and saves
//! a screenshot of the real window as `DIR/workbench_PANEL.png` (and the Pose panel once more
//! marking joints, `workbench_pose_marks.png`, with the truth's joints of two cameras marked
//! as a user would click them); then it closes. This is how
//! `screenshots/` is regenerated (see `screenshots/regenerate.sh`).

use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::{Level, Panel, WorkbenchApp};

/// Frames drawn on a panel after its data is ready, so layout and textures have settled.
const SETTLE_FRAMES: usize = 8;
/// A panel that never becomes ready is shot anyway after this (its status says why).
const PANEL_TIMEOUT: Duration = Duration::from_secs(120);

enum Stage {
    /// Waiting for the panel's data.
    Preparing { since: Instant, settled: usize },
    /// Screenshot asked for; the callback puts the image here.
    Shooting(Arc<Mutex<Option<Arc<egui::ColorImage>>>>),
}

/// A screenshot: the panel, and whether the Pose panel is marking joints.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shot {
    Panel(Panel),
    PoseMarks,
}

impl Shot {
    fn panel(self) -> Panel {
        match self {
            Shot::Panel(p) => p,
            Shot::PoseMarks => Panel::Pose,
        }
    }

    fn file_name(self) -> String {
        match self {
            Shot::Panel(p) => format!("workbench_{}.png", p.name().to_lowercase()),
            Shot::PoseMarks => "workbench_pose_marks.png".into(),
        }
    }
}

/// Every panel in order, the marking Pose panel after the plain one.
fn shots() -> Vec<Shot> {
    let mut out = Vec::new();
    for panel in Panel::ALL {
        out.push(Shot::Panel(panel));
        if panel == Panel::Pose {
            out.push(Shot::PoseMarks);
        }
    }
    out
}

/// Cameras whose marks the marking shot shows (the first is the one on screen).
const MARKED_CAMERAS: usize = 2;

pub struct Tour {
    dir: PathBuf,
    next: usize,
    stage: Stage,
}

impl Tour {
    pub fn new(dir: PathBuf) -> Self {
        Self {
            dir,
            next: 0,
            stage: Stage::Preparing {
                since: Instant::now(),
                settled: 0,
            },
        }
    }

    /// One UI frame of the tour; true when every panel is done.
    pub fn step(&mut self, app: &mut WorkbenchApp, ctx: &egui::Context) -> bool {
        ctx.request_repaint();
        let Some(&shot) = shots().get(self.next) else {
            return true;
        };
        let panel = shot.panel();
        if app.doc.is_none() {
            // The demo is still rendering (or the project failed to open: shoot the message).
            if app.studio_job.is_some() {
                return false;
            }
        }
        app.panel = panel;
        app.pose.marking = shot == Shot::PoseMarks;
        if shot == Shot::PoseMarks {
            mark_truth(app);
        }
        match &mut self.stage {
            Stage::Preparing { since, settled } => {
                if panel == Panel::Track
                    && app.track.result.is_none()
                    && app.track.job.is_none()
                    && app.track.error.is_none()
                    && let Some(doc) = &app.doc
                {
                    app.track.start(doc);
                }
                if panel == Panel::Calibrate && app.calibrate.selected_point.is_none() {
                    app.calibrate.selected_point = app
                        .doc
                        .as_ref()
                        .and_then(|d| d.target.points.first().map(|p| p.name.clone()));
                }
                let ready =
                    app.frame_is_current() && (panel != Panel::Track || app.track.job.is_none());
                if ready || since.elapsed() > PANEL_TIMEOUT {
                    *settled += 1;
                }
                if *settled >= SETTLE_FRAMES {
                    let slot = Arc::new(Mutex::new(None));
                    let filled = slot.clone();
                    let repaint = ctx.clone();
                    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(
                        egui::ScreenshotCallback::new(move |image| {
                            if let Ok(mut s) = filled.lock() {
                                *s = Some(image);
                            }
                            repaint.request_repaint();
                        }),
                    ));
                    self.stage = Stage::Shooting(slot);
                }
            }
            Stage::Shooting(slot) => {
                let image = slot.lock().ok().and_then(|mut s| s.take());
                if let Some(image) = image {
                    let path = self.dir.join(shot.file_name());
                    if let Err(e) = save_png(&image, &path) {
                        app.set_status(Level::Error, format!("screenshot {}: {e}", path.display()));
                        eprintln!("screenshot {}: {e}", path.display());
                    } else {
                        eprintln!("wrote {}", path.display());
                    }
                    self.next += 1;
                    self.stage = Stage::Preparing {
                        since: Instant::now(),
                        settled: 0,
                    };
                }
            }
        }
        false
    }
}

/// The marking shot's marks: the truth's joints of the shown frame projected into the first
/// cameras, as a user would click them (once; the next joint to mark is the first one).
fn mark_truth(app: &mut WorkbenchApp) {
    let frame = app.timeline.frame;
    let Some(doc) = app.doc.as_mut() else {
        return;
    };
    if doc.project.pose_marks.is_some() {
        return;
    }
    let Some(truth) = doc
        .truth
        .as_ref()
        .and_then(|t| t.frames.iter().find(|f| f.index == frame))
    else {
        return;
    };
    let Ok(cameras) = doc.project.solved_cameras() else {
        return;
    };
    let mut marks = crate::engine::marks::PoseMarks {
        frame: Some(frame),
        ..Default::default()
    };
    for cam in cameras.iter().take(MARKED_CAMERAS) {
        for (side, joint) in super::pose::MARK_ORDER {
            let key = format!("{}_{}", side.name(), joint.name());
            let Some(&point) = truth.joints_cm.get(&key) else {
                continue;
            };
            if let Some(px) = cam.project(glam::DVec3::from(point)) {
                marks
                    .arm_mut(side)
                    .joint_mut(joint)
                    .insert(cam.name.clone(), [px.x, px.y]);
            }
        }
    }
    doc.edit_as("marks", crate::engine::change::Change::default(), |p| {
        p.pose_marks = Some(marks);
    });
    app.pose.mark_camera = 0;
}

fn save_png(image: &egui::ColorImage, path: &std::path::Path) -> Result<(), String> {
    let [w, h] = image.size;
    let bytes: Vec<u8> = image
        .pixels
        .iter()
        .flat_map(egui::Color32::to_array)
        .collect();
    let rgba = image::RgbaImage::from_raw(w as u32, h as u32, bytes)
        .ok_or_else(|| "the screenshot has the wrong size".to_string())?;
    let mut png = Vec::new();
    rgba.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    crate::engine::fsutil::write_atomic(path, &png).map_err(|e| e.to_string())?;
    // Screenshots are regenerated at will: no backup of the previous one is wanted.
    let _ = std::fs::remove_file(crate::engine::fsutil::backup_path(path));
    Ok(())
}
