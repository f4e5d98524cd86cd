//! The polygonization as a cell actor, as plain data: a frame ([`FrameHeader`] and its
//! BGR bytes) in, a [`PolygonMsg`] out, testable without processes. The process
//! (`polygon-actor`, `src/main.rs`) reads the frame in place from shared memory.
//!
//! The calibration: a frame whose source is `NAME.png` of the objects folder uses
//! `NAME.camera.toml` beside it when there is one (the bundled renderings each have
//! their own camera), else the `[camera] calibration` file.

use crate::{Bgr, CameraFile, PolygonError, Polygonizer};
use cell_bus::messages::{FrameHeader, MAX_VERTICES, PolygonMsg, text};
use iceoryx2_bb_container::vector::Vector;
use shared::{CellGeometry, PolygonSection};
use std::path::{Path, PathBuf};

/// [`PolygonMsg::status`] values.
pub mod status {
    /// An outline.
    pub const OK: u32 = 0;
    /// No object in the frame.
    pub const NO_OBJECT: u32 = 1;
    /// Failed (bad frame, calibration, outline too long): see `error`.
    pub const FAILED: u32 = 2;
}

/// The polygon actor's settings.
#[derive(Debug, Clone)]
pub struct Outliner {
    /// `[polygon]`.
    pub cfg: PolygonSection,
    /// `[camera] calibration`.
    pub calibration: PathBuf,
    /// The objects folder (see `camera::actor::objects_dir`).
    pub objects: PathBuf,
    /// `[cell_geometry]`: the outline goes out in the cell's table frame
    /// ([`CellGeometry::camera_to_table`] of the calibration's).
    pub geometry: CellGeometry,
}

impl Outliner {
    /// The calibration file for a frame from `source`.
    pub fn calibration_for(&self, source: &str) -> PathBuf {
        let own = Path::new(source)
            .file_stem()
            .map(|s| self.objects.join(format!("{}.camera.toml", s.to_string_lossy())));
        match own {
            Some(p) if p.is_file() => p,
            _ => self.calibration.clone(),
        }
    }

    /// The polygon of one frame.
    pub fn answer(&self, h: &FrameHeader, pixels: &[u8]) -> PolygonMsg {
        let mut out = PolygonMsg {
            request_id: h.request_id,
            job: h.job,
            frame_id: h.frame_id,
            frame_width_px: h.width_px,
            frame_height_px: h.height_px,
            ..PolygonMsg::default()
        };
        let source = h.source.to_string();
        if let Some(e) = source.strip_prefix("error: ") {
            out.status = status::FAILED;
            out.error = text(&format!("camera: {e}"));
            return out;
        }
        match self.outline(h, &source, pixels) {
            Ok(v) if v.len() > MAX_VERTICES => {
                out.status = status::FAILED;
                out.error = text(&format!(
                    "outline has {} vertices, the bus holds {MAX_VERTICES}",
                    v.len()
                ));
            }
            Ok(v) => {
                for p in v {
                    let _ = out.vertices_mm.push(p); // length checked above
                }
            }
            Err(e @ PolygonError::EmptyTable { .. }) => {
                out.status = status::NO_OBJECT;
                out.error = text(&e.to_string());
            }
            Err(e) => {
                out.status = status::FAILED;
                out.error = text(&e.to_string());
            }
        }
        out
    }

    fn outline(&self, h: &FrameHeader, source: &str, pixels: &[u8]) -> Result<Vec<[f64; 2]>, PolygonError> {
        let (w, ht) = (h.width_px as usize, h.height_px as usize);
        if h.channels != 3 || pixels.len() != w * ht * 3 {
            return Err(PolygonError::BadImage(format!(
                "frame {w}x{ht}x{} with {} bytes is not 8-bit BGR",
                h.channels,
                pixels.len()
            )));
        }
        let cal = self.calibration_for(source);
        let p = Polygonizer::for_camera(self.cfg, &CameraFile::load(&cal)?)?;
        let img = Bgr {
            width: w,
            height: ht,
            data: pixels.to_vec(),
        };
        let outline = p.polygonize(&img)?.outline_mm;
        Ok(outline.into_iter().map(|q| self.geometry.camera_to_table(q)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use camera::actor::Observer;
    use cell_bus::messages::ObserveRequest;

    fn objects() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/objects")
    }

    fn outliner() -> Outliner {
        Outliner {
            cfg: PolygonSection::default(),
            calibration: objects().join("011_banana.camera.toml"),
            objects: objects(),
            geometry: CellGeometry::default(),
        }
    }

    fn frame(object: &str) -> (FrameHeader, Vec<u8>) {
        Observer::new(shared::CameraSection::default(), Some(objects())).observe(&ObserveRequest {
            request_id: 3,
            job: 1,
            object: text(object),
        })
    }

    #[test]
    fn each_bundled_frame_gives_an_outline_with_its_own_calibration() {
        for name in ["011_banana", "013_apple"] {
            let (h, px) = frame(name);
            let p = outliner().answer(&h, &px);
            assert_eq!(p.status, status::OK, "{name}: {}", p.error);
            assert_eq!((p.request_id, p.job, p.frame_id), (3, 1, h.frame_id));
            assert!(h.width_px > 0 && h.height_px > 0, "{name}");
            assert_eq!((p.frame_width_px, p.frame_height_px), (h.width_px, h.height_px));
            assert!(p.vertices_mm.len() >= 3, "{name}");
            assert_eq!(
                outliner().calibration_for(&format!("{name}.png")),
                objects().join(format!("{name}.camera.toml"))
            );
        }
    }

    #[test]
    fn a_camera_error_or_a_bad_frame_fails_saying_why() {
        let (h, px) = frame("missing_object");
        let p = outliner().answer(&h, &px);
        assert_eq!(p.status, status::FAILED);
        assert!(p.error.to_string().starts_with("camera: "), "{}", p.error);
        let (mut h, px) = frame("011_banana");
        h.width_px += 1;
        let p = outliner().answer(&h, &px);
        assert_eq!(p.status, status::FAILED);
        assert!(p.error.to_string().contains("not 8-bit BGR"), "{}", p.error);
    }
}
