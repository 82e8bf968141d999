//! The current frame through the engine, on a worker thread: decode each camera's image, cut
//! the silhouettes, carve, and the per-camera blame. The UI sends the project as it is now
//! with the frame it shows; the worker always takes the newest request (a slider drag sends
//! many) and keeps its pipeline, redoing only what an edit touches
//! ([`FramePipeline::reconfigure`]), so a threshold change reaches the volume in milliseconds.

use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, TryRecvError, channel};
use std::time::Instant;

use image::RgbImage;

use crate::engine::carve::{Blame, Hull};
use crate::engine::frame_cache::FrameCache;
use crate::engine::pipeline::{FrameMasks, FramePipeline};
use crate::engine::project::Project;

/// What the UI asks for.
pub struct Request {
    pub project: Project,
    pub path: PathBuf,
    pub frame: usize,
    /// The document generation the project comes from (to match answers to requests).
    pub generation: u64,
}

/// The processed frame.
pub struct FrameData {
    pub generation: u64,
    pub frame: usize,
    pub images: Arc<Vec<RgbImage>>,
    pub masks: Vec<FrameMasks>,
    /// The carved volume, or why it could not be carved (e.g. an empty silhouette).
    pub hull: Result<Hull, String>,
    pub blame: Vec<Blame>,
    pub silhouette_ms: f64,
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

struct Cache {
    pipeline: Option<(PathBuf, FramePipeline)>,
    /// Decoded frames around the one shown (bounded: long sequences stream).
    images: FrameCache,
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
    let images = cache
        .images
        .get_or_load(key, frame, || pipeline.load_frame(frame))
        .map_err(|e| e.to_string())?;
    let t = Instant::now();
    let masks = pipeline.silhouettes(&images).map_err(|e| e.to_string())?;
    let silhouette_ms = t.elapsed().as_secs_f64() * 1e3;
    let t = Instant::now();
    let hull = pipeline.carve(&masks).map_err(|e| e.to_string());
    let carve_ms = t.elapsed().as_secs_f64() * 1e3;
    let blame = if hull.is_ok() {
        pipeline
            .carver
            .blame(&FrameMasks::views(&masks), &pipeline.project.carve)
            .map_err(|e| e.to_string())?
    } else {
        Vec::new()
    };
    Ok(FrameData {
        generation,
        frame,
        images,
        masks,
        hull,
        blame,
        silhouette_ms,
        carve_ms,
    })
}
