//! The current frame through the engine, on a worker thread: decode each camera's image, cut
//! the silhouettes, carve, and the per-camera blame. The UI sends the project as it is now
//! with the frame it shows; the worker always takes the newest request (a slider drag sends
//! many) and keeps its pipeline, redoing only what an edit touches
//! ([`FramePipeline::reconfigure`]), so a threshold change reaches the volume in milliseconds.
//!
//! A camera whose image or silhouette cannot be used this frame is left out of the carve, as
//! in tracking ([`FramePipeline::process_tolerant`]): the frame shows the volume of the other
//! cameras and the faults, the camera's image shown black and its mask empty.

use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};

use image::RgbImage;

use crate::engine::carve::{Blame, Hull};
use crate::engine::fault::{Fault, FaultKind};
use crate::engine::frame_cache::FrameCache;
use crate::engine::mask::Mask;
use crate::engine::pipeline::{FrameMasks, FramePipeline, MIN_CARVE_VIEWS, PipelineError, Recut};
use crate::engine::project::Project;

/// What the UI asks for.
pub struct Request {
    pub project: Project,
    pub path: PathBuf,
    pub frame: usize,
    /// The document's frame generation the project comes from (to match answers to
    /// requests; a pose or fit edit does not move it).
    pub generation: u64,
}

/// The processed frame.
pub struct FrameData {
    pub generation: u64,
    pub frame: usize,
    /// Every camera's image (black where it could not be read).
    pub images: Arc<Vec<RgbImage>>,
    /// Every camera's masks (empty where there was no image).
    pub masks: Vec<FrameMasks>,
    /// The carved volume, or why it could not be carved (too few cameras left).
    pub hull: Result<Hull, String>,
    pub blame: Vec<Blame>,
    /// Cameras left out of the carve, and why (empty on a clean frame).
    pub faults: Vec<Fault>,
    pub silhouette_ms: f64,
    /// Carve and blame.
    pub carve_ms: f64,
}

pub struct Answer {
    pub generation: u64,
    pub frame: usize,
    pub result: Result<FrameData, String>,
}

pub struct FrameWorker {
    requests: Sender<Request>,
    answers: Receiver<Answer>,
    /// The last request sent and not answered yet.
    pending: Option<(u64, usize)>,
}

impl Default for FrameWorker {
    fn default() -> Self {
        Self::start()
    }
}

impl FrameWorker {
    pub fn start() -> Self {
        let (requests, inbox) = channel::<Request>();
        let (outbox, answers) = channel();
        std::thread::spawn(move || serve(&inbox, &outbox));
        Self {
            requests,
            answers,
            pending: None,
        }
    }

    /// Asks for `frame` of `project` unless that exact request is already on its way.
    pub fn request(&mut self, request: Request) {
        let key = (request.generation, request.frame);
        if self.pending == Some(key) {
            return;
        }
        self.pending = Some(key);
        // A worker that died cannot answer: the UI reports the silence as "processing".
        let _ = self.requests.send(request);
    }

    pub fn is_busy(&self) -> bool {
        self.pending.is_some()
    }

    /// The newest answer, if any came.
    pub fn poll(&mut self) -> Option<Answer> {
        let mut newest = None;
        while let Ok(answer) = self.answers.try_recv() {
            newest = Some(answer);
        }
        if let Some(a) = &newest
            && self.pending == Some((a.generation, a.frame))
        {
            self.pending = None;
        }
        newest
    }

    /// Forgets the pending request so the same one can be sent again (a new project).
    pub fn reset(&mut self) {
        self.pending = None;
    }
}

/// Per camera, the fault that kept its image out (`None`: the image is good).
type LoadFaults = Vec<Option<FaultKind>>;

struct Cache {
    pipeline: Option<(PathBuf, FramePipeline)>,
    /// Decoded frames around the one shown (bounded: long sequences stream); a camera whose
    /// image could not be used holds a black stand-in.
    images: FrameCache,
    /// The load faults of the cached frames that have any (by images key and frame): a
    /// stand-in does not say why it stands in.
    load_faults: HashMap<(u64, usize), LoadFaults>,
}

/// A frame's images with black stand-ins for the unusable ones, and the faults.
fn with_stand_ins(
    pipeline: &FramePipeline,
    loaded: Vec<Result<RgbImage, FaultKind>>,
) -> (Vec<RgbImage>, LoadFaults) {
    loaded
        .into_iter()
        .zip(&pipeline.project.cameras)
        .map(|(l, cam)| match l {
            Ok(image) => (image, None),
            Err(kind) => {
                let [w, h] = cam.image_size_px;
                (RgbImage::new(w, h), Some(kind))
            }
        })
        .unzip()
}

/// The cameras' faults in words with what to do: `front: black, above: empty silhouette;
/// check ...` (the frame-wide `too_few_views` left to the caller).
pub fn faults_text(faults: &[Fault]) -> String {
    let cameras: Vec<&Fault> = faults
        .iter()
        .filter(|f| f.kind != FaultKind::TooFewViews)
        .collect();
    let items: Vec<String> = cameras.iter().map(ToString::to_string).collect();
    let silhouette = |k| matches!(k, FaultKind::EmptySilhouette | FaultKind::FullSilhouette);
    let hint = match (
        cameras.iter().any(|f| !silhouette(f.kind)),
        cameras.iter().any(|f| silhouette(f.kind)),
    ) {
        (true, true) => "check those cameras' frame files, thresholds and backgrounds",
        (true, false) => "check those cameras' frame files",
        (false, _) => "check those cameras' thresholds and backgrounds",
    };
    format!("{}; {hint}", items.join(", "))
}

/// What a frame's decoded images depend on: the project file and every camera's image files.
fn images_key(path: &Path, project: &Project) -> u64 {
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    path.hash(&mut hasher);
    for cam in &project.cameras {
        (&cam.images, cam.image_size_px).hash(&mut hasher);
    }
    hasher.finish()
}

fn serve(inbox: &Receiver<Request>, outbox: &Sender<Answer>) {
    let mut cache = Cache {
        pipeline: None,
        images: FrameCache::default(),
        load_faults: HashMap::new(),
    };
    while let Ok(mut request) = inbox.recv() {
        // Only the newest request matters.
        loop {
            match inbox.try_recv() {
                Ok(newer) => request = newer,
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return,
            }
        }
        let (generation, frame) = (request.generation, request.frame);
        let result = process(&mut cache, request);
        if outbox
            .send(Answer {
                generation,
                frame,
                result,
            })
            .is_err()
        {
            return;
        }
    }
}

fn process(cache: &mut Cache, request: Request) -> Result<FrameData, String> {
    let Request {
        project,
        path,
        frame,
        generation,
    } = request;
    if project.frame_count == 0 {
        return Err("the project has no frames; add each camera's frame images".into());
    }
    let key = images_key(&path, &project);
    let pipeline = match cache.pipeline.take() {
        Some((p, mut pipeline)) if p == path => match pipeline.reconfigure(project) {
            Ok(()) => pipeline,
            Err(e) => return Err(e.to_string()),
        },
        _ => FramePipeline::new(project, &path).map_err(|e| e.to_string())?,
    };
    let pipeline = &cache.pipeline.insert((path, pipeline)).1;
    let mut loaded_faults = None;
    let images = cache
        .images
        .get_or_load(key, frame, || {
            let (images, faults) = with_stand_ins(pipeline, pipeline.load_frame_tolerant(frame)?);
            loaded_faults = Some(faults);
            Ok::<_, PipelineError>(images)
        })
        .map_err(|e| e.to_string())?;
    cache.load_faults.retain(|(k, _), _| *k == key);
    let load_faults = match loaded_faults {
        Some(faults) => {
            if faults.iter().any(Option::is_some) {
                cache.load_faults.insert((key, frame), faults.clone());
            } else {
                cache.load_faults.remove(&(key, frame));
            }
            faults
        }
        None => cache
            .load_faults
            .get(&(key, frame))
            .cloned()
            .unwrap_or_else(|| vec![None; images.len()]),
    };
    let usable: Vec<Option<&RgbImage>> = images
        .iter()
        .zip(&load_faults)
        .map(|(image, fault)| fault.is_none().then_some(image))
        .collect();
    let faults = load_faults
        .iter()
        .zip(&pipeline.project.cameras)
        .filter_map(|(f, cam)| f.map(|kind| Fault::new(cam.name.clone(), kind)))
        .collect();
    let Recut {
        outcome,
        blame,
        silhouette_ms,
        carve_ms,
    } = pipeline.recut(&usable, faults).map_err(|e| e.to_string())?;
    let needed = pipeline.project.carve.min_views.max(MIN_CARVE_VIEWS);
    let hull = outcome.hull.ok_or_else(|| {
        format!(
            "not carved, fewer than {needed} cameras left: {}",
            faults_text(&outcome.faults)
        )
    });
    let masks = outcome
        .masks
        .into_iter()
        .zip(&pipeline.project.cameras)
        .map(|(m, cam)| {
            m.unwrap_or_else(|| {
                let [w, h] = cam.image_size_px.map(|v| v as usize);
                FrameMasks {
                    carve: Mask::empty(w, h),
                    skin: None,
                }
            })
        })
        .collect();
    Ok(FrameData {
        generation,
        frame,
        images,
        masks,
        hull,
        blame,
        faults: outcome.faults,
        silhouette_ms,
        carve_ms,
    })
}
