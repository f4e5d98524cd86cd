//! An SVG overlay: the image (embedded as PNG) with the extracted outline drawn over it.

use crate::PolygonError;
use crate::error::cv;
use opencv::core::{Mat, Vector};
use opencv::imgcodecs;
use opencv::prelude::*;

/// Standard base64 (RFC 4648, with padding).
pub fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16 | (*c.get(1).unwrap_or(&0) as u32) << 8 | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                out.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The overlay: `image` as background, `rings_px` (pixel coordinates) as closed polylines, with
/// their colours and a caption.
pub fn overlay(image: &Mat, rings_px: &[(&[[f64; 2]], &str)], caption: &str) -> Result<String, PolygonError> {
    let mut png: Vector<u8> = Vector::new();
    imgcodecs::imencode(".png", image, &mut png, &Vector::new()).map_err(cv("PNG encode"))?;
    let (w, h) = (image.cols(), image.rows());
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"-0.5 -0.5 {w} {h}\">\n\
         <image x=\"-0.5\" y=\"-0.5\" width=\"{w}\" height=\"{h}\" href=\"data:image/png;base64,{}\"/>\n",
        base64(png.as_slice())
    );
    for (ring, colour) in rings_px {
        let pts: Vec<String> = ring.iter().map(|p| format!("{:.2},{:.2}", p[0], p[1])).collect();
        s.push_str(&format!(
            "<polygon points=\"{}\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"1\"/>\n",
            pts.join(" ")
        ));
    }
    s.push_str(&format!(
        "<text x=\"6\" y=\"18\" font-family=\"monospace\" font-size=\"13\" fill=\"yellow\">{}</text>\n</svg>\n",
        caption.replace('&', "&amp;").replace('<', "&lt;")
    ));
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_vectors() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }
}
