//! The camera as a cell actor, as plain data: an [`ObserveRequest`] in, a frame out
//! ([`FrameHeader`] and its BGR bytes), testable without processes. The process
//! (`camera-actor`, `src/main.rs`) publishes the frame zero-copy.
//!
//! Which frame: with a device source, the device's next frame. Otherwise the request's
//! `object` names an image of the objects folder, `<objects>/<object>.png`, where the
//! folder is the `HANDCELL_OBJECTS` environment variable (`cellctl run --objects DIR`
//! sets it) or else the `[camera] path` folder (a directory source) or the folder of
//! the `[camera] path` image. A frame that cannot be had is a header with zero size and
//! `source` beginning `error: `, which the polygon actor turns into a failed polygon.

use crate::{CameraError, FrameSource, read_image};
use cell_bus::messages::{FrameHeader, MAX_FRAME_BYTES, ObserveRequest, text};
use opencv::core::{Mat, MatTraitConst, MatTraitConstManual};
use shared::{CameraKind, CameraSection};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// The environment variable naming the objects folder.
pub const OBJECTS_ENV: &str = "HANDCELL_OBJECTS";

/// The objects folder: `over` (from [`OBJECTS_ENV`]), else the `[camera] path` folder
/// (a directory source) or the folder of the `[camera] path` file.
pub fn objects_dir(cfg: &CameraSection, over: Option<PathBuf>) -> PathBuf {
    let path = &cfg.path;
    over.unwrap_or_else(|| match cfg.source {
        CameraKind::Directory => path.to_path_buf(),
        _ => path.parent().map(Path::to_path_buf).unwrap_or_default(),
    })
}

/// The camera actor's state: the configured source and the frame counter.
pub struct Observer {
    cfg: CameraSection,
    objects: PathBuf,
    device: Option<Box<dyn FrameSource>>,
    frame_id: u64,
}

impl Observer {
    /// From `[camera]` and an objects folder override (`None`: from `[camera] path`).
    pub fn new(cfg: CameraSection, objects: Option<PathBuf>) -> Self {
        let objects = objects_dir(&cfg, objects);
        Self {
            cfg,
            objects,
            device: None,
            frame_id: 0,
        }
    }

    /// The objects folder.
    pub fn objects(&self) -> &Path {
        &self.objects
    }

    /// The frame answering `req`: its header and `width × height × 3` BGR bytes, or the
    /// error header (zero size, `source` = `error: …`) and no bytes.
    pub fn observe(&mut self, req: &ObserveRequest) -> (FrameHeader, Vec<u8>) {
        self.frame_id += 1;
        let mut h = FrameHeader {
            request_id: req.request_id,
            job: req.job,
            frame_id: self.frame_id,
            t_unix_ns: SystemTime::now()
                .duration_since(SystemTime::UNIX_EPOCH)
                .map_or(0, |d| d.as_nanos() as u64),
            ..FrameHeader::default()
        };
        match self.grab(req.object.to_string().as_str()) {
            Ok((source, pixels, w, hgt)) => {
                h.width_px = w;
                h.height_px = hgt;
                h.channels = 3;
                h.source = text(&source);
                (h, pixels)
            }
            Err(e) => {
                h.source = text(&format!("error: {e}"));
                (h, Vec::new())
            }
        }
    }

    fn grab(&mut self, object: &str) -> Result<(String, Vec<u8>, u32, u32), String> {
        let (source, mat) = if self.cfg.source == CameraKind::Device {
            if self.device.is_none() {
                let dev = crate::open(&self.cfg).map_err(|e| e.to_string())?;
                if let Some(w) = dev.lossy_warning() {
                    eprintln!("camera: {w}");
                }
                self.device = Some(dev);
            }
            let dev = self.device.as_mut().expect("opened above");
            match dev.next_frame() {
                Ok(Some(f)) => (f.source, f.image),
                Ok(None) => {
                    self.device = None;
                    return Err(format!("camera device {} gave no frame", self.cfg.device));
                }
                Err(e) => {
                    self.device = None;
                    return Err(e.to_string());
                }
            }
        } else {
            if object.is_empty() || object.contains('/') || object.contains("..") {
                return Err(format!("{object:?} is not an image name"));
            }
            let file = format!("{object}.png");
            let path = self.objects.join(&file);
            if !path.is_file() {
                // short: the reason travels in the frame header's 64-byte source name
                return Err(format!("no image {file}"));
            }
            (file, read_image(&path).map_err(|e: CameraError| e.to_string())?)
        };
        let (w, h, bytes) = bgr_bytes(&mat)?;
        Ok((source, bytes, w, h))
    }
}

/// The BGR bytes of an 8-bit 3-channel image, refused above [`MAX_FRAME_BYTES`].
fn bgr_bytes(m: &Mat) -> Result<(u32, u32, Vec<u8>), String> {
    if m.channels() != 3 {
        return Err(format!("frame has {} channels, not 3 (BGR)", m.channels()));
    }
    let (w, h) = (m.cols() as u32, m.rows() as u32);
    let len = w as usize * h as usize * 3;
    if len > MAX_FRAME_BYTES {
        return Err(format!(
            "frame {w}x{h} is larger than the bus's {MAX_FRAME_BYTES} bytes"
        ));
    }
    let m = if m.is_continuous() {
        m.clone()
    } else {
        m.try_clone().map_err(|e| e.to_string())?
    };
    let bytes = m.data_bytes().map_err(|e| e.to_string())?.to_vec();
    if bytes.len() != len {
        return Err(format!("frame holds {} bytes, expected {len}", bytes.len()));
    }
    Ok((w, h, bytes))
}

/// The highest [`ObserveRequest::request_id`] the camera has handled, kept in a file of
/// the cell's state directory ([`cell_bus::actor::record_path`]).
///
/// A restarted camera is handed its service's history (the last few requests), so that a
/// request sent while it was down reaches it. Requests it had already handled must not be
/// handled again: in the simulated cell each handled request places the photographed
/// object in the world, and a restarted camera re-placing it after the grasp had begun put
/// a fresh, never-lifted object back on the table while the cell went on and reported the
/// job delivered (the soak's "never lifted" failure). The sequencer's request ids only
/// grow (they start from the clock), so "handled" is "not above the record".
#[derive(Debug)]
pub struct HandledRecord {
    path: PathBuf,
    last: Option<u64>,
}

impl HandledRecord {
    /// The record at `path`; none yet (or unreadable, which is said on standard error and
    /// then treated as none: a request may be handled twice, never lost).
    pub fn load(path: PathBuf) -> Self {
        let last = match std::fs::read_to_string(&path) {
            Ok(text) => match text.trim().parse::<u64>() {
                Ok(id) => Some(id),
                Err(e) => {
                    eprintln!(
                        "camera: the record {} is not a request id ({e}): starting without one",
                        path.display()
                    );
                    None
                }
            },
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => {
                eprintln!(
                    "camera: the record {} cannot be read ({e}): starting without one",
                    path.display()
                );
                None
            }
        };
        Self { path, last }
    }

    /// Whether `request_id` is above every request handled so far.
    pub fn is_new(&self, request_id: u64) -> bool {
        self.last.is_none_or(|last| request_id > last)
    }

    /// Record `request_id` as handled ([`cell_bus::actor::write_atomic`]: a crash leaves the
    /// old record or the new one).
    pub fn mark(&mut self, request_id: u64) -> Result<(), String> {
        cell_bus::actor::write_atomic(&self.path, &request_id.to_string())?;
        self.last = Some(request_id);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_request_handled_before_a_restart_is_not_new_after_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("camera.handled");
        let mut r = HandledRecord::load(path.clone());
        assert!(r.is_new(7));
        r.mark(7).unwrap();
        assert!(!r.is_new(7) && !r.is_new(3) && r.is_new(8));
        let again = HandledRecord::load(path.clone());
        assert!(!again.is_new(7) && again.is_new(8), "the record outlives the process");
        std::fs::write(&path, "garbled").unwrap();
        assert!(HandledRecord::load(path).is_new(1), "an unreadable record is none");
    }

    fn objects() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config/objects")
    }

    fn request(object: &str) -> ObserveRequest {
        ObserveRequest {
            request_id: 5,
            job: 2,
            object: text(object),
        }
    }

    #[test]
    fn a_bundled_object_is_observed_as_its_image() {
        let mut o = Observer::new(CameraSection::default(), Some(objects()));
        let (h, px) = o.observe(&request("011_banana"));
        assert_eq!((h.request_id, h.job, h.frame_id), (5, 2, 1));
        assert_eq!((h.width_px, h.height_px, h.channels), (320, 240, 3));
        assert_eq!(px.len(), 320 * 240 * 3);
        assert_eq!(h.source.to_string(), "011_banana.png");
        let (h2, _) = o.observe(&request("013_apple"));
        assert_eq!(h2.frame_id, 2);
    }

    #[test]
    fn a_missing_or_bad_object_is_an_error_frame_naming_it() {
        let mut o = Observer::new(CameraSection::default(), Some(objects()));
        let (h, px) = o.observe(&request("999_nothing"));
        assert_eq!((h.width_px, px.len()), (0, 0));
        let s = h.source.to_string();
        assert!(s.starts_with("error: ") && s.contains("999_nothing"), "{s}");
        let (h, _) = o.observe(&request("../secret"));
        assert!(h.source.to_string().contains("not an image name"), "{}", h.source);
    }

    #[test]
    fn the_objects_folder_defaults_to_the_configured_image_folder() {
        let o = Observer::new(CameraSection::default(), None);
        assert_eq!(o.objects(), Path::new(&CameraSection::default().path).parent().unwrap());
    }
}
