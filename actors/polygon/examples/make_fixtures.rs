//! Write the repository's small test fixtures: a few of the shared YCB renderings, cropped to
//! 320x240 around the object at full resolution (so the pixel statistics are the camera's),
//! with their ground truth in `objects.json` format (the homography composed with the crop's
//! shift, outlines unchanged), and each crop's camera file `NAME.camera.toml`.
//!
//! Usage: `cargo run -p polygon --example make_fixtures -- SRC_DIR OUT_DIR NAME...`
//! e.g. `../shared/objects config/objects 011_banana 004_sugar_box 077_rubiks_cube`.

use anyhow::{Context, bail};
use opencv::core::{Mat, Rect, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;
use polygon::Homography;
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        bail!("usage: make_fixtures SRC_DIR OUT_DIR NAME...");
    }
    let (src, out) = (PathBuf::from(&args[0]), PathBuf::from(&args[1]));
    let text = std::fs::read_to_string(src.join("objects.json"))?;
    let all: serde_json::Value = serde_json::from_str(&text)?;
    std::fs::create_dir_all(&out)?;
    let mut images = Vec::new();
    for name in &args[2..] {
        let e = all["images"]
            .as_array()
            .and_then(|a| a.iter().find(|e| e["file"].as_str() == Some(&format!("{name}.png"))))
            .with_context(|| format!("{name} not in objects.json"))?;
        let rows: [[f64; 3]; 3] = serde_json::from_value(e["homography_px_to_table_mm"].clone())?;
        let h_full = Homography::from_rows(rows)?;
        let ring: Vec<[f64; 2]> = serde_json::from_value(e["outline_m"].clone())?;
        let inv = h_full.inverse();
        let px: Vec<[f64; 2]> = ring.iter().map(|p| inv.apply(p[0] * 1000.0, p[1] * 1000.0)).collect();
        let mid = |k: usize| {
            let lo = px.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
            let hi = px.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
            0.5 * (lo + hi)
        };
        let (cw, ch) = (320, 240);
        let x0 = ((mid(0) - cw as f64 / 2.0).round() as i32).clamp(0, 640 - cw);
        let y0 = ((mid(1) - ch as f64 / 2.0).round() as i32).clamp(0, 480 - ch);
        let shift = Homography([1.0, 0.0, x0 as f64, 0.0, 1.0, y0 as f64, 0.0, 0.0, 1.0]);
        let h = h_full.compose(&shift);
        let img = camera::read_image(&src.join(format!("{name}.png")))?;
        let small = Mat::roi(&img, Rect::new(x0, y0, cw, ch))?.try_clone()?;
        let file = format!("{name}.png");
        imgcodecs::imwrite(out.join(&file).display().to_string(), &small, &Vector::new())?;
        let cam = polygon::CameraFile {
            homography_px_to_table_mm: h.rows(),
            rms_error_mm: None,
            max_error_mm: None,
            image_size: Some([cw as u32, ch as u32]),
            source: Some(format!(
                "camera model of the shared {name}.png, shifted by the crop at [{x0}, {y0}]"
            )),
        };
        std::fs::write(out.join(format!("{name}.camera.toml")), cam.to_toml())?;
        images.push(serde_json::json!({
            "file": file,
            "name": e["name"],
            "image_size": [cw, ch],
            "homography_px_to_table_mm": h.rows(),
            "outline_m": e["outline_m"],
            "outline_area_m2": e["outline_area_m2"],
            "footprint_vertical_m": e["footprint_vertical_m"],
            "object_pose": {"position_m": e["object_pose"]["position_m"], "yaw_deg": e["object_pose"]["yaw_deg"]},
            "object_height_m": e["object_height_m"],
            "derived_from": format!("{name}.png of the shared YCB renderings, pixels [{x0}, {y0}] to [{}, {}] (crop)", x0 + cw, y0 + ch),
        }));
    }
    let doc = serde_json::json!({
        "description": "Test fixtures: 320x240 crops of YCB renderings, ground truth as in the shared objects.json (outline_m, footprint_vertical_m in metres, table frame; object_pose position_m and yaw_deg; object_height_m).",
        "images": images,
    });
    std::fs::write(out.join("objects.json"), serde_json::to_string_pretty(&doc)? + "\n")?;
    Ok(())
}
