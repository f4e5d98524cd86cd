//! Developer aid: time each pipeline stage on one image (`--release --example stages IMAGE
//! [RUNS]`, 200 runs by default), through the pipeline's own stage laps
//! ([`polygon::Polygonizer::polygonize_timed`]); prints each stage's median and the median total.
use polygon::Bgr;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let path = std::env::args().nth(1).ok_or_else(|| {
        anyhow::anyhow!("usage: stages IMAGE [RUNS] (from the repository's root: config/camera.toml)")
    })?;
    let runs: usize = std::env::args().nth(2).map_or(Ok(200), |r| r.parse())?;
    anyhow::ensure!(runs > 0, "RUNS must be at least 1");
    let img = Bgr::from_mat(&camera::read_image(path.as_ref())?)?;
    let h = polygon::CameraFile::load("config/camera.toml".as_ref())?.homography()?;
    let p = polygon::Polygonizer::new(shared::PolygonSection::default(), h)?;
    let mut names: Vec<&'static str> = Vec::new();
    let mut laps: Vec<Vec<f64>> = Vec::new();
    let mut totals = Vec::with_capacity(runs);
    for _ in 0..runs {
        let start = Instant::now();
        let (mut t, mut k) = (start, 0);
        p.polygonize_timed(&img, &mut |name| {
            if k == names.len() {
                names.push(name);
                laps.push(Vec::with_capacity(runs));
            }
            assert_eq!(names[k], name, "the stages differ between runs");
            laps[k].push(t.elapsed().as_secs_f64() * 1e3);
            (t, k) = (Instant::now(), k + 1);
        })?;
        totals.push(start.elapsed().as_secs_f64() * 1e3);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (name, lap) in names.iter().zip(&mut laps) {
        println!("{name:>10}: {:6.3} ms", median(lap));
    }
    println!("     total: {:6.3} ms (median of {runs})", median(&mut totals));
    Ok(())
}
