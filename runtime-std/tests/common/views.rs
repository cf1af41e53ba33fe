//! Test views made from the committed demo images.

use super::data;

/// A 3 x 3 matrix, row-major.
pub type Mat3 = [[f64; 3]; 3];

/// The committed 160 x 120 OAK-D demo image `side` (left or right), gray.
pub fn demo(side: &str) -> image::GrayImage {
    image::open(data().join(format!("images/oakd_bedroom_chair_{side}_160x120.png")))
        .unwrap()
        .to_luma8()
}

/// Inverse of `m` by its adjugate.
fn inverse(m: &Mat3) -> Mat3 {
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 1, 2, 2), -c(0, 1, 2, 2), c(0, 1, 1, 2)],
        [-c(1, 0, 2, 2), c(0, 0, 2, 2), -c(0, 0, 1, 2)],
        [c(1, 0, 2, 1), -c(0, 0, 2, 1), c(0, 0, 1, 1)],
    ];
    let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
    adj.map(|r| r.map(|v| v / det))
}

/// `img` warped by `h` (image-1 pixels to new pixels), bilinear, black outside,
/// with a gain on the intensities.
pub fn warp(img: &image::GrayImage, h: &Mat3, gain: f64) -> image::GrayImage {
    let inv = inverse(h);
    let (w, ht) = img.dimensions();
    image::GrayImage::from_fn(w, ht, |x, y| {
        let (x, y) = (f64::from(x), f64::from(y));
        let v = inv.map(|r| r[0] * x + r[1] * y + r[2]);
        let (sx, sy) = (v[0] / v[2], v[1] / v[2]);
        let (x0, y0) = (sx.floor(), sy.floor());
        if x0 < 0.0 || y0 < 0.0 || x0 + 1.0 >= f64::from(w) || y0 + 1.0 >= f64::from(ht) {
            return image::Luma([0]);
        }
        let (fx, fy) = (sx - x0, sy - y0);
        let p = |dx: u32, dy: u32| f64::from(img.get_pixel(x0 as u32 + dx, y0 as u32 + dy)[0]);
        let top = p(0, 0) * (1.0 - fx) + p(1, 0) * fx;
        let bottom = p(0, 1) * (1.0 - fx) + p(1, 1) * fx;
        image::Luma([((top * (1.0 - fy) + bottom * fy) * gain).clamp(0.0, 255.0) as u8])
    })
}
