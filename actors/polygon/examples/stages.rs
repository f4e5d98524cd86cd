//! Developer aid: time each pipeline stage on one image (`--release --example stages IMAGE`).
use opencv::core::Size;
use opencv::imgproc;
use opencv::prelude::*;
use polygon::{Bgr, Features, TableModel};
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap();
    let img = Bgr::from_mat(&camera::read_image(path.as_ref())?)?;
    let h = polygon::CameraFile::load("config/camera.toml".as_ref())?.homography()?;
    let cfg = shared::PolygonSection::default();
    for _ in 0..6 {
        let t = Instant::now();
        let lap = |name: &str, t: &mut Instant| {
            println!("{name:>10}: {:6.2} ms", t.elapsed().as_secs_f64() * 1e3);
            *t = Instant::now();
        };
        let mut t0 = t;
        polygon::check_exposure(&img)?;
        lap("exposure", &mut t0);
        let full = img.as_mat()?;
        let mut small = opencv::core::Mat::default();
        let (w, h2) = (img.width as i32 / 2, img.height as i32 / 2);
        let part = opencv::core::Mat::roi(&full, opencv::core::Rect::new(0, 0, 2 * w, 2 * h2))?;
        imgproc::resize(&part, &mut small, Size::new(w, h2), 0.0, 0.0, imgproc::INTER_AREA)?;
        let data = small.data_bytes()?;
        let (w, h2) = (w as usize, h2 as usize);
        lap("half", &mut t0);
        let model = TableModel::fit(data, w, h2)?;
        lap("table", &mut t0);
        let feats = Features::compute(data, &model);
        lap("features", &mut t0);
        let rule = polygon::segment::PixelRule::new(&feats, cfg.shadow_floor);
        let coarse = polygon::segment::coarse_mask(&feats, &rule)?;
        lap("segment", &mut t0);
        let to_full = polygon::Homography([2.0, 0.0, 0.5, 0.0, 2.0, 0.5, 0.0, 0.0, 1.0]);
        let (mut blob_mask, _, _) = polygon::blob::choose(&coarse, w, h2, &h.compose(&to_full), &cfg)?;
        lap("blob", &mut t0);
        polygon::shadow::join_before_valley(&mut blob_mask, &feats, &rule)?;
        lap("valley", &mut t0);
        polygon::shadow::join_lit_side(&mut blob_mask, &feats, &rule)?;
        lap("lit side", &mut t0);
        polygon::shadow::join_thin_rim(&mut blob_mask, &feats, &rule)?;
        lap("thin rim", &mut t0);
        polygon::shadow::trim_penumbra(&mut blob_mask, &feats, &rule)?;
        lap("penumbra", &mut t0);
        let blob_mask = polygon::segment::close(&blob_mask, w, h2)?;
        lap("close", &mut t0);
        let _ = polygon::refine::refine_outline(&blob_mask, &feats, &rule, 2, &full, &model.upscaled(2))?;
        lap("refine", &mut t0);
        let p = polygon::Polygonizer::new(cfg, h)?;
        let t1 = Instant::now();
        p.polygonize(&img)?;
        println!("     total: {:6.2} ms", t1.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}
