//! Developer aid: time each pipeline stage on one image (`--release --example stages IMAGE`),
//! through the pipeline's own stage laps ([`polygon::Polygonizer::polygonize_timed`]).
use polygon::Bgr;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).unwrap();
    let img = Bgr::from_mat(&camera::read_image(path.as_ref())?)?;
    let h = polygon::CameraFile::load("config/camera.toml".as_ref())?.homography()?;
    let p = polygon::Polygonizer::new(shared::PolygonSection::default(), h)?;
    for _ in 0..6 {
        let start = Instant::now();
        let mut t = start;
        p.polygonize_timed(&img, &mut |name| {
            println!("{name:>10}: {:6.2} ms", t.elapsed().as_secs_f64() * 1e3);
            t = Instant::now();
        })?;
        println!("     total: {:6.2} ms", start.elapsed().as_secs_f64() * 1e3);
    }
    Ok(())
}
