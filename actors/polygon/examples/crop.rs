//! Developer aid: `--example crop IN OUT X Y W H SCALE` writes an enlarged crop of an image.
use opencv::core::{Mat, Rect, Size, Vector};
use opencv::imgcodecs;
use opencv::imgproc;
use opencv::prelude::*;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let n = |i: usize| a[i].parse::<i32>().unwrap();
    let img = imgcodecs::imread(&a[1], imgcodecs::IMREAD_COLOR)?;
    let roi = Mat::roi(&img, Rect::new(n(3), n(4), n(5), n(6)))?.try_clone()?;
    let mut big = Mat::default();
    let s = n(7);
    imgproc::resize(
        &roi,
        &mut big,
        Size::new(n(5) * s, n(6) * s),
        0.0,
        0.0,
        imgproc::INTER_NEAREST,
    )?;
    imgcodecs::imwrite(&a[2], &big, &Vector::new())?;
    Ok(())
}
