//! Qualisys Track Manager calibration files (`*.qca.txt`, XML), as the Pose2Sim demos and
//! QTM exports carry them: one `<camera serial="NAME">` per camera under `<cameras>`, with
//!
//! - `<fov_video left top right bottom>`: the video image's region on the sensor, inclusive
//!   pixel bounds, so the image is `right - left + 1` by `bottom - top + 1` px;
//! - `<intrinsic focalLengthU focalLengthV centerPointU centerPointV skew radialDistortion1..3
//!   tangentalDistortion1..2>`: focal lengths, principal point and distortion terms all stored
//!   times 64 (QTM's sub-pixel unit); the principal point is on the sensor, so `fov_video`'s
//!   left and top are taken off;
//! - `<transform x y z r11 .. r33>`: the camera centre `C` in the lab frame (mm) and a
//!   rotation `R_q` whose camera axes point x right, y up, z backwards. The usual
//!   computer-vision world-to-camera rotation (x right, y down, z forward) is
//!   `R = diag(1, -1, -1) R_q`, and `t = -R C`.
//!
//! This is how Pose2Sim reads the same files (its `calibration.py`); the distortion terms map
//! to OpenCV's k1, k2, k3, p1, p2 and the pixels follow OpenCV (first pixel centre at (0, 0)).
//! Cameras with `active="0"` are skipped with a note in the camera list's order.

use std::borrow::Cow;
use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use quick_xml::XmlVersion;
use quick_xml::events::{BytesStart, Event};

use super::foreign::{self, ForeignCamera, OpenCvDistortion};
use super::{At, ImportError};

/// QTM stores focal lengths, principal points and distortion terms in 1/64 units.
const QTM_SUBPIXEL: f64 = 64.0;

/// The cameras of a `.qca.txt` calibration (`path` names the file in messages). Inactive
/// cameras are left out.
pub fn parse(text: &str, path: &Path) -> Result<Vec<ForeignCamera>, ImportError> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut cameras = Vec::new();
    let mut current: Option<Partial> = None;
    loop {
        let offset = reader.buffer_position() as usize;
        let event = reader.read_event().map_err(|e| ImportError::Syntax {
            path: path.to_path_buf(),
            at: At(Some(line_at(text, reader.error_position() as usize))),
            message: format!("not valid XML ({e}); is it a Qualisys .qca.txt calibration?"),
        })?;
        let at = At(Some(line_at(text, offset)));
        let self_closed = matches!(event, Event::Empty(_));
        match event {
            Event::Start(e) | Event::Empty(e) => {
                let name = e.local_name();
                let attrs = attributes(&e, path, at)?;
                match name.as_ref() {
                    b"camera" => {
                        let serial = find(&attrs, "serial").unwrap_or_default();
                        let active = find(&attrs, "active").is_none_or(|a| a != "0");
                        if serial.is_empty() {
                            return Err(ImportError::Syntax {
                                path: path.to_path_buf(),
                                at,
                                message: "a <camera> has no serial; QTM names every camera by its serial attribute".into(),
                            });
                        }
                        current = Some(Partial {
                            name: serial,
                            at,
                            active,
                            fov: None,
                            intrinsic: None,
                            transform: None,
                        });
                    }
                    b"fov_video" | b"intrinsic" | b"transform" => {
                        if let Some(cam) = current.as_mut() {
                            let slot = match name.as_ref() {
                                b"fov_video" => &mut cam.fov,
                                b"intrinsic" => &mut cam.intrinsic,
                                _ => &mut cam.transform,
                            };
                            *slot = Some((attrs, at));
                        }
                    }
                    _ => {}
                }
                // A self-closed <camera .../> has no children: finish it at once.
                if self_closed && name.as_ref() == b"camera" {
                    finish(current.take(), path, &mut cameras)?;
                }
            }
            Event::End(e) if e.local_name().as_ref() == b"camera" => {
                finish(current.take(), path, &mut cameras)?;
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if cameras.is_empty() {
        return Err(ImportError::NoCamerasIn {
            path: path.to_path_buf(),
            hint: "a Qualisys calibration lists its cameras as <camera serial=...> under <cameras>; export it from QTM again",
        });
    }
    Ok(cameras)
}

type Attrs = Vec<(String, String)>;

/// A camera whose children are still being read.
struct Partial {
    name: String,
    at: At,
    active: bool,
    fov: Option<(Attrs, At)>,
    intrinsic: Option<(Attrs, At)>,
    transform: Option<(Attrs, At)>,
}

fn finish(
    partial: Option<Partial>,
    path: &Path,
    out: &mut Vec<ForeignCamera>,
) -> Result<(), ImportError> {
    let Some(p) = partial else {
        return Ok(());
    };
    if p.active {
        out.push(p.camera(path)?);
    }
    Ok(())
}

impl Partial {
    fn section<'a>(
        &'a self,
        slot: &'a Option<(Attrs, At)>,
        element: &'static str,
        path: &'a Path,
    ) -> Result<Section<'a>, ImportError> {
        let (attrs, at) = slot.as_ref().ok_or_else(|| ImportError::MissingField {
            path: path.to_path_buf(),
            at: self.at,
            camera: self.name.clone(),
            field: format!("<{element}>"),
        })?;
        Ok(Section {
            camera: &self.name,
            attrs,
            at: *at,
            element,
            path,
        })
    }

    fn camera(&self, path: &Path) -> Result<ForeignCamera, ImportError> {
        let fov = self.section(&self.fov, "fov_video", path)?;
        let intrinsic = self.section(&self.intrinsic, "intrinsic", path)?;
        let transform = self.section(&self.transform, "transform", path)?;

        let [left, top, right, bottom] = ["left", "top", "right", "bottom"].map(|k| fov.number(k));
        let (left, top, right, bottom) = (left?, top?, right?, bottom?);
        let width = right - left + 1.0;
        let height = bottom - top + 1.0;
        let whole = |v: f64| v.fract() == 0.0 && v >= 1.0 && v <= f64::from(u32::MAX);
        if !(whole(width) && whole(height) && left >= 0.0 && top >= 0.0) {
            return Err(fov.bad(format!(
                "left {left}, top {top}, right {right}, bottom {bottom} is not an image region (whole pixels, right >= left, bottom >= top)"
            )));
        }
        let sub = |k: &str| intrinsic.number(k).map(|v| v / QTM_SUBPIXEL);
        let optional = |k: &str| {
            intrinsic
                .optional_number(k)
                .map(|v| v.unwrap_or(0.0) / QTM_SUBPIXEL)
        };
        let (fu, fv) = (sub("focalLengthU")?, sub("focalLengthV")?);
        let cu = sub("centerPointU")? - left;
        let cv = sub("centerPointV")? - top;
        let skew = intrinsic.optional_number("skew")?.unwrap_or(0.0);
        let k = foreign::check_k(&[fu, skew, cu, 0.0, fv, cv, 0.0, 0.0, 1.0])
            .map_err(|p| intrinsic.bad(p))?;
        let (k1, k2, k3) = (
            optional("radialDistortion1")?,
            optional("radialDistortion2")?,
            optional("radialDistortion3")?,
        );
        let (p1, p2) = (
            optional("tangentalDistortion1")?,
            optional("tangentalDistortion2")?,
        );
        let distortion = OpenCvDistortion::from_coefficients(&[k1, k2, p1, p2, k3])
            .map_err(|p| intrinsic.bad(p))?;

        let mut r_q = [0.0; 9];
        for (i, slot) in r_q.iter_mut().enumerate() {
            *slot = transform.number(&format!("r{}{}", i / 3 + 1, i % 3 + 1))?;
        }
        let r_q = Matrix3::from_row_slice(&r_q);
        foreign::check_rotation(&r_q).map_err(|p| transform.bad(p))?;
        let rotation = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)) * r_q;
        let centre = Vector3::new(
            transform.number("x")?,
            transform.number("y")?,
            transform.number("z")?,
        );
        Ok(ForeignCamera {
            name: self.name.clone(),
            line: self.at.0,
            image_size_px: Some([width as u32, height as u32]),
            k,
            distortion,
            camera_from_world_translation: -(rotation * centre),
            camera_from_world_rotation: rotation,
        })
    }
}

/// One child element's attributes, with what messages need.
struct Section<'a> {
    camera: &'a str,
    attrs: &'a Attrs,
    at: At,
    element: &'static str,
    path: &'a Path,
}

impl Section<'_> {
    fn optional_number(&self, key: &str) -> Result<Option<f64>, ImportError> {
        let Some(text) = find(self.attrs, key) else {
            return Ok(None);
        };
        match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(ImportError::BadField {
                path: self.path.to_path_buf(),
                at: self.at,
                camera: self.camera.to_string(),
                field: format!("{} {key}", self.element),
                problem: format!(
                    "'{text}' is not a finite number; the calibration is broken there"
                ),
            }),
        }
    }

    fn number(&self, key: &str) -> Result<f64, ImportError> {
        self.optional_number(key)?
            .ok_or_else(|| ImportError::MissingField {
                path: self.path.to_path_buf(),
                at: self.at,
                camera: self.camera.to_string(),
                field: format!("<{} {key}=...>", self.element),
            })
    }

    fn bad(&self, problem: impl Into<String>) -> ImportError {
        ImportError::BadField {
            path: self.path.to_path_buf(),
            at: self.at,
            camera: self.camera.to_string(),
            field: format!("<{}>", self.element),
            problem: problem.into(),
        }
    }
}

fn attributes(e: &BytesStart<'_>, path: &Path, at: At) -> Result<Attrs, ImportError> {
    let syntax = |what: String| ImportError::Syntax {
        path: path.to_path_buf(),
        at,
        message: format!("{what}; is it a Qualisys .qca.txt calibration?"),
    };
    let mut out = Vec::new();
    for attr in e.attributes() {
        let attr = attr.map_err(|err| syntax(format!("a broken attribute ({err})")))?;
        let key = String::from_utf8_lossy(attr.key.local_name().as_ref()).into_owned();
        let value: Cow<'_, str> = attr
            .normalized_value(XmlVersion::Implicit1_0)
            .map_err(|err| syntax(format!("attribute {key} cannot be read ({err})")))?;
        out.push((key, value.into_owned()));
    }
    Ok(out)
}

fn find(attrs: &Attrs, key: &str) -> Option<String> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone())
}

fn line_at(text: &str, offset: usize) -> usize {
    let before = text.get(..offset.min(text.len())).unwrap_or(text);
    before.bytes().filter(|b| *b == b'\n').count() + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    const SAMPLE: &str = r#"<?xml version='1.0' encoding='ASCII'?>
<calibration>
  <cameras>
    <camera active="1" serial="cam01">
      <fov_video bottom="1919" left="0" right="1087" top="0"/>
      <transform r11="1" r12="0" r13="0" r21="0" r22="1" r23="0" r31="0" r32="0" r33="1" x="0" y="0" z="3000"/>
      <intrinsic centerPointU="34816" centerPointV="61440" focalLengthU="107520" focalLengthV="107520" radialDistortion1="-0.064" radialDistortion2="0.128" radialDistortion3="0" skew="0" tangentalDistortion1="0.0064" tangentalDistortion2="0"/>
    </camera>
    <camera active="0" serial="spare">
      <fov_video bottom="1" left="0" right="1" top="0"/>
    </camera>
  </cameras>
</calibration>"#;

    #[test]
    fn reads_k_distortion_and_the_flipped_rotation() {
        let cams = parse(SAMPLE, Path::new("c.qca.txt")).unwrap();
        assert_eq!(cams.len(), 1, "the inactive camera is skipped");
        let c = &cams[0];
        assert_eq!(c.name, "cam01");
        assert_eq!(c.image_size_px, Some([1088, 1920]));
        assert_eq!(c.k[(0, 0)], 1680.0);
        assert_eq!(c.k[(0, 2)], 544.0);
        assert_eq!(c.k[(1, 2)], 960.0);
        let d = c.distortion.coeffs;
        assert_eq!([d[0], d[1], d[2], d[3]], [-0.001, 0.002, 0.0001, 0.0]);
        // R_q = I: the camera looks down the lab's -Z from 3 m up, image y along lab -Y.
        let r = c.camera_from_world_rotation;
        assert_eq!(r, Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0)));
        // The lab origin is 3000 mm in front of it.
        let origin_in_camera = c.camera_from_world_translation;
        assert_eq!(origin_in_camera, Vector3::new(0.0, 0.0, 3000.0));
    }

    #[test]
    fn a_missing_field_and_a_bad_number_are_named() {
        let no_fu = SAMPLE.replace("focalLengthU=\"107520\"", "");
        let err = parse(&no_fu, Path::new("c.qca.txt"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("cam01") && err.contains("focalLengthU"),
            "{err}"
        );
        let bad = SAMPLE.replace("x=\"0\"", "x=\"nan\"");
        let err = parse(&bad, Path::new("c.qca.txt")).unwrap_err().to_string();
        assert!(err.contains("transform x") && err.contains(":6"), "{err}");
        let err = parse(
            "<calibration><cameras/></calibration>",
            Path::new("c.qca.txt"),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("no camera found"), "{err}");
        assert!(parse("<calibration><cameras>", Path::new("c.qca.txt")).is_err());
    }
}
