//! A 640x480 frame to polygon: the full pipeline against the plain Otsu-and-contour baseline
//! ([`polygon::baseline`]) on the same frame, in the same run (report the ratio, not absolute
//! times alone). The frames are the shared renderings of the banana (a small object) and of the
//! plate (the largest outline, and with the bleach cleanser, the spatula, the power drill and
//! the extra-large clamp among the slowest frames of the 14: the grey-part rules' windows and
//! the refinement grow with the outline) when `../shared/objects` is present, else the
//! repository's 320x240 fixture enlarged 2x.

use criterion::{Criterion, criterion_group, criterion_main};
use opencv::core::{Mat, Size};
use opencv::imgproc;
use polygon::{Bgr, Homography, Polygonizer, dataset};
use std::path::PathBuf;

fn frames() -> Vec<(String, Bgr, Homography)> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let shared = root.join("../shared/objects");
    if shared.join("objects.json").is_file() {
        let set = dataset::load(&shared).unwrap();
        return ["011_banana", "029_plate"]
            .into_iter()
            .map(|name| {
                let gt = set
                    .iter()
                    .find(|g| g.name == name)
                    .unwrap_or_else(|| panic!("no {name} in {shared:?}"));
                let img = camera::read_image(&gt.image).unwrap();
                (gt.name.clone(), Bgr::from_mat(&img).unwrap(), gt.homography)
            })
            .collect();
    }
    let gt = dataset::load(&root.join("config/objects")).unwrap().remove(0);
    let img = camera::read_image(&gt.image).unwrap();
    let mut big = Mat::default();
    imgproc::resize(&img, &mut big, Size::new(640, 480), 0.0, 0.0, imgproc::INTER_LINEAR).unwrap();
    // Pixel centre u' of the enlarged image is u = (u' - 0.5) / 2 of the fixture.
    let up = Homography([0.5, 0.0, -0.25, 0.0, 0.5, -0.25, 0.0, 0.0, 1.0]);
    vec![(
        format!("{} (fixture x2)", gt.name),
        Bgr::from_mat(&big).unwrap(),
        gt.homography.compose(&up),
    )]
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("frame_640x480_to_polygon");
    for (name, img, h) in frames() {
        assert_eq!((img.width, img.height), (640, 480));
        let p = Polygonizer::new(shared::PolygonSection::default(), h).unwrap();
        g.bench_function(format!("pipeline/{name}"), |b| {
            b.iter(|| p.polygonize(std::hint::black_box(&img)).unwrap())
        });
        g.bench_function(format!("otsu_contour_baseline/{name}"), |b| {
            b.iter(|| polygon::baseline::otsu_contour(std::hint::black_box(&img), 0.6).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
