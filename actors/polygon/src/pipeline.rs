//! The whole polygonization (report §V-A), made robust:
//!
//! 1. sanity of the frame (blank or saturated → error), and whether a block codec coded it
//!    (JPEG's grid, [`crate::codec`]: then colour must stand out of the codec's ringing);
//! 2. the *working image*: the frame reduced 2x by 2x2 block averages (which also denoises);
//! 3. contrast balancing: flat-field by the fitted table illumination ([`crate::TableModel`]);
//! 4. thresholding against that background model, close and open ([`crate::segment`]);
//! 5. blob choice: specks and border-cut objects rejected, largest in the pick-up zone
//!    ([`crate::blob`]); grey parts between the object and the darkest line of a shadow, and
//!    on the side of the object away from its shadow, and thin grey rims with a sharp outer edge,
//!    joined, and a shadow's darkest line with its penumbra trimmed ([`crate::shadow`]), then
//!    closed;
//! 6. back at full resolution, in a window around the blob only: hole filling and sub-pixel
//!    edge placement, by the linear mixing model beside a shadow ([`crate::refine`]);
//! 7. pixels → table mm by the homography, then Douglas–Peucker with `tolerance_mm` on the table,
//!    counter-clockwise, checked simple (a self-crossing contour resolved to its largest simple
//!    part).

use crate::error::cv;
use crate::geometry::{douglas_peucker, signed_area};
use crate::{Bgr, Blob, Features, Homography, PolygonError, TableModel};
use opencv::prelude::*;
use serde::Serialize;
use shared::PolygonSection;

/// Smallest grey-level standard deviation of a usable frame.
pub const MIN_SPREAD: f64 = 2.0;
/// Largest percentage of saturated pixels of a usable frame.
pub const MAX_SATURATED_PERCENT: f64 = 40.0;

/// The object outline on the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectOutline {
    /// Outer ring, table mm, counter-clockwise, first point not repeated.
    pub outline_mm: Vec<[f64; 2]>,
    /// Its area, mm².
    pub area_mm2: f64,
    /// Pixels of the object's refined blob: its largest part, holes filled, slots closed, spurs
    /// opened.
    pub pixels: usize,
    /// The same ring in image pixels (for overlays).
    #[serde(skip)]
    pub outline_px: Vec<[f64; 2]>,
    /// The chosen blob.
    #[serde(skip)]
    pub blob: Blob,
    /// Number of non-speck candidate blobs seen.
    #[serde(skip)]
    pub candidates: usize,
    /// The shadow side found and the grey pixels joined on the lit side ([`crate::shadow`]).
    #[serde(skip)]
    pub lit_side: crate::shadow::LitSide,
}

impl ObjectOutline {
    /// The configuration-space outline of a round fingertip of radius `radius_mm`: the outline
    /// offset outward on the table, in mm, by the one offset function of the cell
    /// ([`shared::offset_outline`], round joins by `i_overlay`) — never an image erosion with a
    /// pixel-rounded kernel.
    pub fn cspace_outline(&self, radius_mm: f64) -> Result<Vec<[f64; 2]>, PolygonError> {
        let outline = shared::Outline::new(self.outline_mm.clone())
            .map_err(|e| PolygonError::Degenerate(format!("outline: {e}")))?;
        let c = shared::offset_outline(&outline, radius_mm)
            .map_err(|e| PolygonError::Degenerate(format!("C-space offset: {e}")))?;
        Ok(c.vertices().to_vec())
    }

    /// The JSON object `cellctl polygon --json` prints (and `cellctl grasp` reads as
    /// OBJECT.json): `outline_mm`, `cspace_outline_mm` when a fingertip radius is given,
    /// `area_mm2`, `pixels`.
    pub fn to_json(&self, fingertip_radius_mm: Option<f64>) -> Result<serde_json::Value, PolygonError> {
        let mut v = serde_json::json!({
            "outline_mm": self.outline_mm,
            "area_mm2": self.area_mm2,
            "pixels": self.pixels,
        });
        if let Some(r) = fingertip_radius_mm {
            v["cspace_outline_mm"] = serde_json::json!(self.cspace_outline(r)?);
        }
        Ok(v)
    }
}

/// Image → object outline, with fixed settings and homography.
#[derive(Debug, Clone)]
pub struct Polygonizer {
    cfg: PolygonSection,
    h: Homography,
    /// The frame size the homography was calibrated at, when known.
    image_size: Option<[u32; 2]>,
}

impl Polygonizer {
    /// A polygonizer with settings `cfg` (validated) and pixel → table homography `h`.
    pub fn new(cfg: PolygonSection, h: Homography) -> Result<Self, PolygonError> {
        cfg.validate().map_err(PolygonError::BadImage)?;
        Ok(Self {
            cfg,
            h,
            image_size: None,
        })
    }

    /// A polygonizer for the calibrated camera `camera`: its homography, and, when the file
    /// records the size it was calibrated at (`image_size`), frames of that size only (a
    /// homography of a 640x480 calibration does not apply to a 320x240 frame).
    pub fn for_camera(cfg: PolygonSection, camera: &crate::CameraFile) -> Result<Self, PolygonError> {
        Ok(Self {
            image_size: camera.image_size,
            ..Self::new(cfg, camera.homography()?)?
        })
    }

    /// The settings.
    pub fn config(&self) -> &PolygonSection {
        &self.cfg
    }

    /// The homography.
    pub fn homography(&self) -> &Homography {
        &self.h
    }

    /// Polygonize an OpenCV image (grey, BGR or BGRA).
    pub fn polygonize_mat(&self, m: &Mat) -> Result<ObjectOutline, PolygonError> {
        self.polygonize(&Bgr::from_mat(m)?)
    }

    /// Polygonize an 8-bit BGR image.
    pub fn polygonize(&self, img: &Bgr) -> Result<ObjectOutline, PolygonError> {
        self.polygonize_timed(img, &mut |_| {})
    }

    /// [`Polygonizer::polygonize`], calling `lap` with each stage's name as it ends (a
    /// profiling aid: the `stages` example times them; the pipeline itself keeps no clock).
    pub fn polygonize_timed(
        &self,
        img: &Bgr,
        lap: &mut dyn FnMut(&'static str),
    ) -> Result<ObjectOutline, PolygonError> {
        if let Some([w, h]) = self.image_size
            && (img.width, img.height) != (w as usize, h as usize)
        {
            return Err(PolygonError::BadImage(format!(
                "the frame is {}x{} pixels, the camera was calibrated at {w}x{h} (its camera file's image_size): \
                 the homography does not apply to this frame",
                img.width, img.height
            )));
        }
        self.h.check_frame(img.width, img.height)?;
        check_exposure(img)?;
        let block_coded = crate::codec::is_block_coded(&img.data, img.width);
        lap("exposure");
        let full = img.as_mat()?;
        let small = crate::image::half(&full)?;
        let data = small.data_bytes().map_err(cv("working image"))?;
        let (w, h) = (small.cols() as usize, small.rows() as usize);
        lap("half");
        let model = TableModel::fit(data, w, h)?;
        lap("table");
        let feats = Features::compute(data, &model);
        lap("features");
        let rule = crate::segment::PixelRule::new(&feats, self.cfg.shadow_floor, block_coded);
        let coarse = crate::segment::coarse_mask(&feats, &rule)?;
        lap("segment");
        // Working pixel (u, v) is centred on (2u + 0.5, 2v + 0.5) of the frame.
        let to_full = Homography([2.0, 0.0, 0.5, 0.0, 2.0, 0.5, 0.0, 0.0, 1.0]);
        let (mut blob_mask, mut blob, all) = crate::blob::choose(&coarse, w, h, &self.h.compose(&to_full), &self.cfg)?;
        lap("blob");
        crate::shadow::join_before_valley(&mut blob_mask, &feats, &rule)?;
        lap("valley");
        let lit_side = crate::shadow::join_lit_side(&mut blob_mask, &feats, &rule)?;
        lap("lit side");
        crate::shadow::join_thin_rim(&mut blob_mask, &feats, &rule)?;
        lap("thin rim");
        crate::shadow::trim_penumbra(&mut blob_mask, &feats, &rule)?;
        lap("penumbra");
        crate::tint::join_own_tint(&mut blob_mask, &feats, &rule, data, &model)?;
        lap("tint");
        // The joins may leave cracks one or two pixels wide between what they added and the
        // blob; the same close as the coarse mask's bridges them.
        let blob_mask = crate::segment::close(&blob_mask, w, h)?;
        lap("close");
        blob.bbox = blob.bbox.map(|x| 2 * x);
        blob.area_px *= 4;
        let (ring_px, pixels) = crate::refine::refine_outline(
            &blob_mask,
            &feats,
            &rule,
            2,
            img,
            &model.upscaled(2),
            lit_side.shadow_dir.map(|[x, y]| [-x, -y]),
        )?;
        lap("refine");
        let ring_mm: Vec<[f64; 2]> = ring_px.iter().map(|p| self.h.apply(p[0], p[1])).collect();
        if !ring_mm.iter().all(|p| p[0].is_finite() && p[1].is_finite()) {
            return Err(PolygonError::Homography("maps part of the object to infinity".into()));
        }
        let outline = simplify(&ring_mm, self.cfg.tolerance_mm)?;
        lap("simplify");
        let area_mm2 = signed_area(&outline);
        if area_mm2 < self.cfg.min_blob_mm2 {
            return Err(PolygonError::Degenerate(format!(
                "outline area {area_mm2:.1} mm² is below polygon.min_blob_mm2 = {}",
                self.cfg.min_blob_mm2
            )));
        }
        let inv = self.h.inverse();
        let outline_px = outline.iter().map(|p| inv.apply(p[0], p[1])).collect();
        Ok(ObjectOutline {
            outline_mm: outline,
            area_mm2,
            pixels,
            outline_px,
            blob,
            candidates: all.len(),
            lit_side,
        })
    }
}

/// Douglas–Peucker with `tolerance_mm` on the table, counter-clockwise, halving the tolerance
/// until the result is a valid outline (the cell's one rule, [`shared::Outline::new`]: no two
/// edges cross, touch or run along each other, no repeated vertex, at least 1 mm², so that
/// `cellctl grasp` accepts it); a contour that crosses itself even so (a one-pixel neck whose
/// sides the sub-pixel step moved past each other) is resolved to its largest simple part
/// ([`crate::geometry::largest_simple_part`]) and simplified again.
fn simplify(ring_mm: &[[f64; 2]], tolerance_mm: f64) -> Result<Vec<[f64; 2]>, PolygonError> {
    if let Some(s) = simple_at_some_tolerance(ring_mm, tolerance_mm)? {
        return Ok(s);
    }
    let part = crate::geometry::largest_simple_part(ring_mm)
        .ok_or_else(|| PolygonError::Degenerate("the outline encloses no area".into()))?;
    simple_at_some_tolerance(&part, tolerance_mm)?.ok_or_else(|| {
        PolygonError::Degenerate(format!(
            "the outline's largest simple part ({} vertices) is not a valid outline after simplification",
            part.len()
        ))
    })
}

/// Douglas–Peucker of `ring` at `tolerance`, halved down to [`MIN_TOLERANCE_MM`] until the
/// result is a valid outline ([`shared::Outline::new`]), counter-clockwise; `None` if none is.
fn simple_at_some_tolerance(ring: &[[f64; 2]], tolerance: f64) -> Result<Option<Vec<[f64; 2]>>, PolygonError> {
    let mut tol = tolerance;
    loop {
        if let Ok(outline) = shared::Outline::new(douglas_peucker(ring, tol)?) {
            return Ok(Some(outline.into()));
        }
        if tol < MIN_TOLERANCE_MM {
            return Ok(None);
        }
        tol *= 0.5;
    }
}

/// The Douglas–Peucker tolerance below which [`simplify`] stops halving it.
const MIN_TOLERANCE_MM: f64 = 0.05;

/// Rows of the frame [`check_exposure`] samples: one in this many.
const EXPOSURE_ROW_STEP: usize = 4;

/// Reject blank (uniform) and saturated frames, judged on every `EXPOSURE_ROW_STEP`th row.
#[cfg_attr(not(feature = "baseline-only"), multiversion::multiversion(targets("x86_64+avx2")))]
pub fn check_exposure(img: &Bgr) -> Result<(), PolygonError> {
    if img.width * img.height == 0 {
        return Err(PolygonError::BadImage("empty image".into()));
    }
    // Integer sums of the channel sums g3 = B + G + R (grey = g3 / 3), exact for any frame size,
    // over every fourth row (statistics of the frame, not of each pixel, are wanted: 120 rows
    // of a 640x480 frame are 76 800 pixels).
    let (mut sum, mut sum2, mut sat) = (0u64, 0u64, 0usize);
    let n = (img.height.div_ceil(EXPOSURE_ROW_STEP) * img.width) as f64;
    for row in img.data.chunks_exact(img.width * 3).step_by(EXPOSURE_ROW_STEP) {
        // u32 sums over runs of 4096 pixels vectorise and cannot overflow (g3² ≤ 585 225).
        let (mut rs, mut rs2, mut rsat) = (0u64, 0u64, 0usize);
        for part in row.chunks(3 * 4096) {
            let (mut s1, mut s2, mut st) = (0u32, 0u32, 0u32);
            for px in part.chunks_exact(3) {
                let g3 = px[0] as u32 + px[1] as u32 + px[2] as u32;
                s1 += g3;
                s2 += g3 * g3;
                st += u32::from(px[0].max(px[1]).max(px[2]) >= 254);
            }
            (rs, rs2, rsat) = (rs + s1 as u64, rs2 + s2 as u64, rsat + st as usize);
        }
        sum += rs;
        sum2 += rs2;
        sat += rsat;
    }
    let percent = 100.0 * sat as f64 / n;
    if percent > MAX_SATURATED_PERCENT {
        return Err(PolygonError::Saturated {
            percent,
            max: MAX_SATURATED_PERCENT,
        });
    }
    let mean = sum as f64 / n;
    let spread = (sum2 as f64 / n - mean * mean).max(0.0).sqrt() / 3.0;
    if spread < MIN_SPREAD {
        return Err(PolygonError::Blank {
            spread,
            min: MIN_SPREAD,
        });
    }
    Ok(())
}
