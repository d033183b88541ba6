//! Pictures for people: the atlas layout as a PNG, charts in distinct colours with dark
//! outlines, so a layout can be judged at a glance (in a report or next to an output mesh).

use std::path::Path;

use image::{Rgb, RgbImage};

use crate::pack::raster::strip_extent;

/// A colour per chart: golden-ratio hue steps, so neighbours in the chart order differ.
fn chart_colour(c: u32) -> [u8; 3] {
    let h = (c as f64 * 0.618_033_988_749_895).fract() * 6.0;
    let (s, v) = (0.55, 0.92);
    let f = h.fract();
    let (p, q, t) = (v * (1.0 - s), v * (1.0 - s * f), v * (1.0 - s * (1.0 - f)));
    let rgb = match h as u32 {
        0 => (v, t, p),
        1 => (q, v, p),
        2 => (p, v, t),
        3 => (p, q, v),
        4 => (t, p, v),
        _ => (v, p, q),
    };
    [rgb.0, rgb.1, rgb.2].map(|x| (x * 255.0).round() as u8)
}

/// The layout of `faces` over `uv` (page k at u ∈ [k, k+1]), `chart` per face, at
/// `resolution` texels per page side; pages side by side, v up. Texels are filled where their
/// centre lies in a triangle; chart borders are drawn dark, empty texels are near-black.
pub fn atlas_image(
    uv: &[[f32; 2]],
    faces: &[[u32; 3]],
    chart: &[u32],
    resolution: u32,
    pages: u32,
) -> RgbImage {
    let (w, h) = (resolution * pages.max(1), resolution);
    let n = resolution as f64;
    let mut label = vec![u32::MAX; w as usize * h as usize];
    for (f, tri) in faces.iter().enumerate() {
        let t = tri.map(|v| {
            let p = uv[v as usize];
            [p[0] as f64 * n, p[1] as f64 * n]
        });
        let ymin = t.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
        let ymax = t.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
        if !(ymin.is_finite() && ymax.is_finite()) {
            continue;
        }
        let (j0, j1) = (
            (ymin - 0.5).ceil().max(0.0),
            (ymax - 0.5).floor().min(h as f64 - 1.0),
        );
        let mut j = j0;
        while j <= j1 {
            let yc = j + 0.5;
            if let Some((x0, x1)) = strip_extent(&t, yc, yc) {
                let (i0, i1) = (
                    (x0 - 0.5).ceil().max(0.0),
                    (x1 - 0.5).floor().min(w as f64 - 1.0),
                );
                let mut i = i0;
                while i <= i1 {
                    label[j as usize * w as usize + i as usize] = chart[f];
                    i += 1.0;
                }
            }
            j += 1.0;
        }
    }
    let mut img = RgbImage::new(w, h);
    for y in 0..h {
        for x in 0..w {
            let l = label[(y * w + x) as usize];
            let px = if l == u32::MAX {
                [24, 24, 28]
            } else {
                let edge = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)]
                    .iter()
                    .any(|&(dx, dy)| {
                        let (xx, yy) = (x as i64 + dx, y as i64 + dy);
                        xx < 0
                            || yy < 0
                            || xx >= w as i64
                            || yy >= h as i64
                            || label[(yy * w as i64 + xx) as usize] != l
                    });
                let c = chart_colour(l);
                if edge { c.map(|v| v / 3) } else { c }
            };
            img.put_pixel(x, h - 1 - y, Rgb(px));
        }
    }
    img
}

/// Why a picture could not be written.
#[derive(Debug, thiserror::Error)]
#[error("{}: {source}", path.display())]
pub struct ImageWriteError {
    /// The picture's path.
    pub path: std::path::PathBuf,
    /// What failed.
    pub source: std::io::Error,
}

/// Encodes `img` as PNG and writes it atomically.
pub fn write_png(path: &Path, img: &RgbImage) -> Result<(), ImageWriteError> {
    let err = |source| ImageWriteError {
        path: path.to_path_buf(),
        source,
    };
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .map_err(|e| err(std::io::Error::other(e)))?;
    crate::fsutil::write_atomically(path, &bytes).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_charts_get_two_colours_and_empty_stays_dark() {
        let uv = [
            [0.1, 0.1],
            [0.4, 0.1],
            [0.1, 0.4],
            [0.6, 0.6],
            [0.9, 0.6],
            [0.6, 0.9],
        ];
        let img = atlas_image(&uv, &[[0, 1, 2], [3, 4, 5]], &[0, 1], 64, 1);
        // Image rows run downwards: v = 0.2 is row 64 - 1 - 12.
        let a = img.get_pixel(12, 51).0;
        let b = img.get_pixel(44, 19).0;
        assert_ne!(a, b);
        assert_eq!(a, chart_colour(0));
        assert_eq!(img.get_pixel(60, 2).0, [24, 24, 28]);
    }
}
