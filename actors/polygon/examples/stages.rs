//! Developer aid: time each pipeline stage on one image (`--release --example stages IMAGE`).
use opencv::core::{BORDER_REPLICATE, Size};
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
        let src = img.to_mat()?;
        let mut smooth = opencv::core::Mat::default();
        imgproc::gaussian_blur(&src, &mut smooth, Size::new(3, 3), 0.0, 0.0, BORDER_REPLICATE)?;
        let data = smooth.data_bytes()?;
        lap("blur", &mut t0);
        let model = TableModel::fit(data, img.width, img.height)?;
        lap("table", &mut t0);
        let feats = Features::compute(data, &model);
        lap("features", &mut t0);
        let coarse = polygon::segment::coarse_mask(&feats, cfg.shadow_floor)?;
        lap("segment", &mut t0);
        let (blob_mask, _, _) = polygon::blob::choose(&coarse, img.width, img.height, &h, &cfg)?;
        lap("blob", &mut t0);
        let _ = polygon::refine::refine_outline(&blob_mask, &feats)?;
        lap("refine", &mut t0);
        let p = polygon::Polygonizer::new(cfg, h)?;
        let t1 = Instant::now();
        p.polygonize(&img)?;
        println!("     total: {:6.2} ms", t1.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}
