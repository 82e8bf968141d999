//! A frame's silhouettes as PNG, to look at what the carve was given: per camera
//! `DIR/<camera>_foreground.png` and `DIR/<camera>_skin.png`, 8-bit grey, 255 on and 0 off,
//! the camera's image size (pixels, origin top-left). Written atomically
//! ([`fsutil::write_atomic`]).
//!
//! Which files a camera gets is what its carve used ([`FrameMasks`]): the occlusion-aware carve
//! (the default) has both masks; a silhouette-only carve has the one mask of the silhouette
//! mode, a foreground (background difference, backdrop key) or a skin mask (skin key, skin AND
//! foreground).

use std::path::{Path, PathBuf};

use image::ImageEncoder;
use image::codecs::png::PngEncoder;

use super::ExportError;
use crate::engine::fsutil::{self, FsError};
use crate::engine::mask::Mask;
use crate::engine::pipeline::FrameMasks;
use crate::engine::silhouette::SilhouetteMode;

/// What a mask holds, and its file name's suffix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MaskKind {
    Foreground,
    Skin,
}

impl MaskKind {
    pub fn name(self) -> &'static str {
        match self {
            MaskKind::Foreground => "foreground",
            MaskKind::Skin => "skin",
        }
    }
}

/// The masks of one camera's [`FrameMasks`] and what each holds; `mode` is the camera's
/// silhouette mode (its overrides applied), which says what a lone carve mask is.
pub fn labelled(masks: &FrameMasks, mode: SilhouetteMode) -> Vec<(MaskKind, &Mask)> {
    match &masks.skin {
        Some(skin) => vec![(MaskKind::Foreground, &masks.carve), (MaskKind::Skin, skin)],
        None => {
            let kind = match mode {
                SilhouetteMode::Difference | SilhouetteMode::Backdrop => MaskKind::Foreground,
                SilhouetteMode::Skin | SilhouetteMode::SkinAndForeground => MaskKind::Skin,
            };
            vec![(kind, &masks.carve)]
        }
    }
}

/// Writes one mask as an 8-bit grey PNG (255 on, 0 off).
pub fn write_mask_png(path: &Path, mask: &Mask) -> Result<(), ExportError> {
    let grey: Vec<u8> = mask
        .bytes()
        .iter()
        .map(|&b| if b != 0 { 255 } else { 0 })
        .collect();
    let (Ok(w), Ok(h)) = (u32::try_from(mask.width()), u32::try_from(mask.height())) else {
        return Err(FsError::Write {
            path: path.to_path_buf(),
            io: std::io::Error::other("the mask is too large for a PNG"),
        }
        .into());
    };
    fsutil::write_atomic_with(path, |file| {
        PngEncoder::new(std::io::BufWriter::new(file))
            .write_image(&grey, w, h, image::ExtendedColorType::L8)
            .map_err(std::io::Error::other)
    })?;
    Ok(())
}

/// Writes every camera's masks into `dir` (made if missing) as `<camera>_<kind>.png`;
/// `cameras` gives each camera's name and silhouette mode, in the order of `masks`. Returns
/// the files written.
pub fn write_frame_masks(
    dir: &Path,
    cameras: &[(&str, SilhouetteMode)],
    masks: &[FrameMasks],
) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|io| FsError::Write {
        path: dir.to_path_buf(),
        io,
    })?;
    let mut written = Vec::new();
    for (&(name, mode), frame_masks) in cameras.iter().zip(masks) {
        for (kind, mask) in labelled(frame_masks, mode) {
            let path = dir.join(format!("{name}_{}.png", kind.name()));
            write_mask_png(&path, mask)?;
            written.push(path);
        }
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_are_written_as_grey_pngs_named_by_camera_and_kind() {
        let dir = std::env::temp_dir()
            .join(format!("voxarm-masks-{}", std::process::id()))
            .join("new");
        let _ = std::fs::remove_dir_all(&dir);
        let fg = Mask::from_fn(7, 5, |x, y| x > 1 && y < 3);
        let skin = Mask::from_fn(7, 5, |x, y| x > 4 && y < 3);
        let both = FrameMasks {
            carve: fg.clone(),
            skin: Some(skin.clone()),
        };
        let lone = FrameMasks {
            carve: skin.clone(),
            skin: None,
        };
        let cameras = [
            ("front", SilhouetteMode::Backdrop),
            ("side", SilhouetteMode::SkinAndForeground),
        ];
        let written = write_frame_masks(&dir, &cameras, &[both, lone]).unwrap();
        let names: Vec<String> = written
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(
            names,
            ["front_foreground.png", "front_skin.png", "side_skin.png"]
        );
        for (path, mask) in written.iter().zip([&fg, &skin, &skin]) {
            let png = image::open(path).unwrap().to_luma8();
            assert_eq!(png.dimensions(), (7, 5));
            for (x, y, p) in png.enumerate_pixels() {
                let on = mask.get(x as usize, y as usize);
                assert_eq!(p.0[0], if on { 255 } else { 0 }, "{path:?} ({x}, {y})");
            }
        }
        std::fs::remove_dir_all(dir.parent().unwrap()).unwrap();
    }
}
