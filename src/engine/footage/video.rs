//! Video files, decoded once by the system `ffmpeg` into a frame cache.
//!
//! voxarm does not link a video decoder: it runs the `ffmpeg` program (or the one named by
//! the `VOXARM_FFMPEG` environment variable) as a subprocess that writes every frame as a
//! high-quality JPEG (`-q:v 2`; the video is lossy already, and PNG would take ~10x the disk)
//! into `cache_dir/frame_%06d.jpg`, numbered from 0, with every decoded frame kept
//! (`-fps_mode passthrough`: no frame dropped or duplicated, so frame k is the video's k-th
//! picture in every camera). Progress comes from ffmpeg's `-progress` lines. A finished cache
//! records its source (path, size, modification time) in `source.json` and is reused while
//! that matches. The frame rate is read with `ffprobe` when it is there.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use super::FrameSequence;
use crate::engine::fsutil;

/// The environment variable naming the ffmpeg program to run.
pub const FFMPEG_ENV: &str = "VOXARM_FFMPEG";
/// File extensions taken as video (lower case).
pub const VIDEO_EXTENSIONS: [&str; 12] = [
    "mp4", "mov", "avi", "mkv", "webm", "m4v", "mpg", "mpeg", "wmv", "flv", "mts", "m2ts",
];
/// The cache's frame file pattern.
const CACHE_PATTERN: &str = "frame_%06d.jpg";
const MARKER: &str = "source.json";
/// Lines of ffmpeg's error output quoted in a failure.
const STDERR_LINES: usize = 6;

#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error(
        "cannot run '{program}' to decode {video}: {message}. voxarm decodes video with the ffmpeg program: install it (Debian/Ubuntu: apt install ffmpeg; macOS: brew install ffmpeg), or set {FFMPEG_ENV} to its path, or extract the frames into a folder and give that folder"
    )]
    NoFfmpeg {
        program: String,
        video: PathBuf,
        message: String,
    },
    #[error(
        "ffmpeg could not decode {video} ({status}): {stderr}; check that the file plays and is a video"
    )]
    Failed {
        video: PathBuf,
        status: String,
        stderr: String,
    },
    #[error("ffmpeg decoded no frame from {video}; is it a video with a picture stream?")]
    NoFrames { video: PathBuf },
    #[error(
        "cannot use the frame cache {path}: {message}; check that the project folder is writable"
    )]
    Cache { path: PathBuf, message: String },
    #[error("cancelled")]
    Cancelled,
}

pub fn is_video(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| VIDEO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
}

/// The ffmpeg program: `$VOXARM_FFMPEG`, else `ffmpeg` on the PATH.
pub fn ffmpeg_program() -> String {
    std::env::var(FFMPEG_ENV)
        .ok()
        .filter(|p| !p.is_empty())
        .unwrap_or_else(|| "ffmpeg".into())
}

/// What the cache was made from.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
struct Source {
    video: PathBuf,
    bytes: u64,
    modified_secs: u64,
    frames: usize,
    fps: Option<f64>,
}

fn source_of(video: &Path) -> Option<(u64, u64)> {
    let meta = std::fs::metadata(video).ok()?;
    let modified = meta
        .modified()
        .ok()?
        .duration_since(std::time::UNIX_EPOCH)
        .ok()?;
    Some((meta.len(), modified.as_secs()))
}

/// A decoded video: its frames in the cache, and its frame rate when known.
#[derive(Clone, Debug, PartialEq)]
pub struct Decoded {
    pub frames: FrameSequence,
    pub fps: Option<f64>,
}

/// Decodes `video` into `cache_dir` (or reuses a cache made from the same file), calling
/// `progress(frames_done)` as frames arrive. `cancel` stops ffmpeg.
pub fn decode(
    video: &Path,
    cache_dir: &Path,
    progress: &dyn Fn(usize),
    cancel: &AtomicBool,
) -> Result<Decoded, VideoError> {
    let cache_err = |path: &Path, e: &dyn std::fmt::Display| VideoError::Cache {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let pattern = cache_dir.join(CACHE_PATTERN);
    let stamp = source_of(video);
    let marker = cache_dir.join(MARKER);
    if let (Some((bytes, modified_secs)), Ok(text)) = (stamp, std::fs::read_to_string(&marker))
        && let Ok(old) = serde_json::from_str::<Source>(&text)
        && old.video == video
        && old.bytes == bytes
        && old.modified_secs == modified_secs
        && old.frames > 0
    {
        return Ok(Decoded {
            frames: FrameSequence {
                pattern,
                numbers: (0..old.frames).collect(),
            },
            fps: old.fps,
        });
    }
    std::fs::create_dir_all(cache_dir).map_err(|e| cache_err(cache_dir, &e))?;
    let _ = std::fs::remove_file(&marker);
    clear_frames(cache_dir).map_err(|e| cache_err(cache_dir, &e))?;

    let program = ffmpeg_program();
    let mut child = Command::new(&program)
        .args(["-nostdin", "-hide_banner", "-loglevel", "error"])
        .args(["-progress", "pipe:1", "-i"])
        .arg(video)
        .args(["-map", "0:v:0", "-fps_mode", "passthrough", "-q:v", "2"])
        .args(["-start_number", "0"])
        .arg(&pattern)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| VideoError::NoFfmpeg {
            program: program.clone(),
            video: video.to_path_buf(),
            message: e.to_string(),
        })?;
    // Read stderr on its own thread so a chatty ffmpeg never blocks on a full pipe.
    let stderr = child.stderr.take();
    let stderr_reader = std::thread::spawn(move || {
        let mut text = String::new();
        if let Some(mut s) = stderr {
            let _ = s.read_to_string(&mut text);
        }
        text
    });
    if let Some(stdout) = child.stdout.take() {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if cancel.load(Ordering::Relaxed) {
                let _ = child.kill();
                break;
            }
            if let Some(n) = line
                .strip_prefix("frame=")
                .and_then(|n| n.trim().parse().ok())
            {
                progress(n);
            }
        }
    }
    let status = child.wait().map_err(|e| VideoError::Failed {
        video: video.to_path_buf(),
        status: "could not wait for ffmpeg".into(),
        stderr: e.to_string(),
    })?;
    let stderr = stderr_reader.join().unwrap_or_default();
    if cancel.load(Ordering::Relaxed) {
        let _ = clear_frames(cache_dir);
        return Err(VideoError::Cancelled);
    }
    if !status.success() {
        let tail: Vec<&str> = stderr.lines().rev().take(STDERR_LINES).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        return Err(VideoError::Failed {
            video: video.to_path_buf(),
            status: status.to_string(),
            stderr: tail.join(" / "),
        });
    }
    let frames = count_frames(cache_dir);
    if frames == 0 {
        return Err(VideoError::NoFrames {
            video: video.to_path_buf(),
        });
    }
    let fps = probe_fps(&program, video);
    if let Some((bytes, modified_secs)) = stamp {
        let source = Source {
            video: video.to_path_buf(),
            bytes,
            modified_secs,
            frames,
            fps,
        };
        let text = serde_json::to_string_pretty(&source).unwrap_or_default();
        fsutil::write_atomic(&marker, text.as_bytes()).map_err(|e| cache_err(&marker, &e))?;
    }
    Ok(Decoded {
        frames: FrameSequence {
            pattern,
            numbers: (0..frames).collect(),
        },
        fps,
    })
}

fn cache_file(cache_dir: &Path, n: usize) -> PathBuf {
    cache_dir.join(crate::engine::project::frame_path(CACHE_PATTERN, n))
}

/// Frames 0, 1, ... present without a gap.
fn count_frames(cache_dir: &Path) -> usize {
    (0..)
        .take_while(|&n| cache_file(cache_dir, n).is_file())
        .count()
}

fn clear_frames(cache_dir: &Path) -> std::io::Result<()> {
    for entry in std::fs::read_dir(cache_dir)?.flatten() {
        let name = entry.file_name();
        let name = name.to_string_lossy();
        if name.starts_with("frame_") && name.ends_with(".jpg") {
            std::fs::remove_file(entry.path())?;
        }
    }
    Ok(())
}

/// The video's frame rate by `ffprobe` (beside the ffmpeg used), or `None`.
fn probe_fps(ffmpeg: &str, video: &Path) -> Option<f64> {
    let ffprobe = match ffmpeg.rsplit_once("ffmpeg") {
        Some((head, tail)) => format!("{head}ffprobe{tail}"),
        None => "ffprobe".into(),
    };
    let out = Command::new(ffprobe)
        .args(["-v", "error", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=avg_frame_rate", "-of", "csv=p=0"])
        .arg(video)
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    let rate = text.trim();
    let (num, den) = rate.split_once('/').unwrap_or((rate, "1"));
    let fps = num.trim().parse::<f64>().ok()? / den.trim().parse::<f64>().ok()?;
    (fps.is_finite() && fps > 0.0).then_some(fps)
}
