//! Developer aid: write the coarse mask and an overlay (truth green, extracted red) of one
//! image of an `objects.json` set to /tmp (feature planes at the working, half resolution). Usage: `--example debug DIR NAME`.

use opencv::core::{Point, Scalar, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use opencv::prelude::*;
use polygon::{Bgr, Features, Polygonizer, TableModel, dataset};
use std::path::PathBuf;

fn main() -> anyhow::Result<()> {
    let (Some(dir), Some(name)) = (std::env::args().nth(1), std::env::args().nth(2)) else {
        anyhow::bail!("usage: debug DIR NAME (DIR holds an objects.json)");
    };
    let dir = PathBuf::from(dir);
    let gt = dataset::load(&dir)?
        .into_iter()
        .find(|g| g.name.contains(&name))
        .ok_or_else(|| anyhow::anyhow!("no image named like {name:?} in {}", dir.display()))?;
    let mut img = camera::read_image(&gt.image)?;
    let full = Bgr::from_mat(&img)?;
    let block_coded = polygon::codec::is_block_coded(&full.data, full.width);
    // The pipeline's working image: the frame reduced 2x by block averages.
    let mut sm = opencv::core::Mat::default();
    let size = opencv::core::Size::new(img.cols() / 2, img.rows() / 2);
    imgproc::resize(&img, &mut sm, size, 0.0, 0.0, imgproc::INTER_AREA)?;
    let bgr = Bgr::from_mat(&sm)?;
    let model = TableModel::fit(&bgr.data, bgr.width, bgr.height)?;
    let f = Features::compute(&bgr.data, &model);
    println!(
        "table fraction {:.2} sigma_s {:.4} chroma med {:.4} sigma_k {:.4} t med {:.4} sigma_t {:.4}",
        model.table_fraction, f.sigma_brightness, f.chroma_median, f.sigma_chroma, f.texture_median, f.sigma_texture
    );
    let pts: Vec<(usize, usize)> = std::env::args()
        .skip(3)
        .map(|a| {
            let v: Vec<usize> = a.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1])
        })
        .collect();
    for (u, v) in pts {
        let i = v / 2 * bgr.width + u / 2;
        let (s, k) = (f.brightness[i], f.chroma[i]);
        println!(
            "({u},{v}) s={s:.3} k={k:.4} g={:.3} t={:.4} bgr={:?}",
            (k * k + 3.0 * (s - 1.0).powi(2)).sqrt(),
            f.texture(u / 2, v / 2),
            &bgr.data[i * 3..i * 3 + 3]
        );
    }
    let t: Vec<u8> = (0..f.width * f.height)
        .map(|i| (f.texture(i % f.width, i / f.width) * 1000.0).clamp(0.0, 255.0) as u8)
        .collect();
    let m = opencv::core::Mat::new_rows_cols_with_data(bgr.height as i32, bgr.width as i32, &t)?;
    imgcodecs::imwrite(format!("/tmp/dbg_{name}_t.png").as_str(), &m, &Vector::new())?;
    let coarse = polygon::segment::coarse_mask(&f, &polygon::segment::PixelRule::new(&f, 0.45, block_coded))?;
    let m = opencv::core::Mat::new_rows_cols_with_data(bgr.height as i32, bgr.width as i32, &coarse)?;
    imgcodecs::imwrite(format!("/tmp/dbg_{name}_coarse.png"), &m, &Vector::new())?;
    let s: Vec<u8> = f
        .brightness
        .iter()
        .map(|v| (v * 128.0).clamp(0.0, 255.0) as u8)
        .collect();
    let m = opencv::core::Mat::new_rows_cols_with_data(bgr.height as i32, bgr.width as i32, &s)?;
    imgcodecs::imwrite(format!("/tmp/dbg_{name}_s.png"), &m, &Vector::new())?;
    let p = Polygonizer::new(shared::PolygonSection::default(), gt.homography)?;
    let out = p.polygonize_mat(&img)?;
    println!("lit side {:?}", out.lit_side);
    let inv = gt.homography.inverse();
    let draw = |img: &mut opencv::core::Mat, ring: &[[f64; 2]], c: Scalar| {
        let pts: Vector<Point> = ring
            .iter()
            .map(|q| {
                let p = inv.apply(q[0], q[1]);
                Point::new(p[0].round() as i32, p[1].round() as i32)
            })
            .collect();
        let all: Vector<Vector<Point>> = [pts].into_iter().collect();
        imgproc::polylines(img, &all, true, c, 1, imgproc::LINE_8, 0).unwrap();
    };
    draw(&mut img, &gt.outline_mm, Scalar::new(0.0, 255.0, 0.0, 0.0));
    draw(&mut img, &out.outline_mm, Scalar::new(0.0, 0.0, 255.0, 0.0));
    imgcodecs::imwrite(format!("/tmp/dbg_{name}_overlay.png"), &img, &Vector::new())?;
    Ok(())
}
