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

/// Side of the checkerboard renders the batch report and `unwrap --checker` write, pixels.
pub const CHECKER_SIZE: u32 = 512;

/// Checks across one atlas side in [`checker_render`]: fine enough to show stretch and
/// shear inside a chart, coarse enough to read at thumbnail size.
const CHECKS_PER_SIDE: f64 = 32.0;

/// The mesh drawn with a checkerboard texture through its UVs, so a person sees what the
/// atlas does on the surface: squares stay square where the map is conformal, keep their size
/// where it preserves area, and seams show where squares break. An orthographic three-quarter
/// view of `positions[faces]` fitted into `size`², z-buffered, lit by one light over an
/// ambient term; the background is near-black like [`atlas_image`].
pub fn checker_render(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    uv: &[[f32; 2]],
    size: u32,
) -> RgbImage {
    let (yaw, pitch) = (35f64.to_radians(), 25f64.to_radians());
    // View space: x right, y up, z towards the viewer.
    let view = |p: [f64; 3]| {
        let (x, z) = (
            p[0] * yaw.cos() + p[2] * yaw.sin(),
            -p[0] * yaw.sin() + p[2] * yaw.cos(),
        );
        let (y, z) = (
            p[1] * pitch.cos() - z * pitch.sin(),
            p[1] * pitch.sin() + z * pitch.cos(),
        );
        [x, y, z]
    };
    let vp: Vec<[f64; 3]> = positions.iter().map(|&p| view(p)).collect();
    let used = faces.iter().flatten().map(|&v| vp[v as usize]);
    let (lo, hi) = crate::geom::bounds2(used.map(|p| [p[0], p[1]]));
    let mut img = RgbImage::from_pixel(size, size, Rgb([24, 24, 28]));
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    if !(extent.is_finite() && extent > 0.0) {
        return img;
    }
    let n = size as f64;
    let scale = 0.94 * n / extent;
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let screen = |p: [f64; 3]| {
        [
            (p[0] - centre[0]) * scale + n / 2.0,
            (p[1] - centre[1]) * scale + n / 2.0,
            p[2] * scale,
        ]
    };
    let light = crate::geom::normalize([0.4, 0.7, 0.6]);
    let mut depth = vec![f64::NEG_INFINITY; (size * size) as usize];
    for tri in faces {
        let p = tri.map(|v| screen(vp[v as usize]));
        let t = tri.map(|v| uv.get(v as usize).copied().unwrap_or([0.0, 0.0]));
        let e1 = [p[1][0] - p[0][0], p[1][1] - p[0][1], p[1][2] - p[0][2]];
        let e2 = [p[2][0] - p[0][0], p[2][1] - p[0][1], p[2][2] - p[0][2]];
        let normal = crate::geom::cross(e1, e2);
        let area2 = normal[2];
        if area2.abs() < 1e-12 {
            continue;
        }
        let nlen = crate::geom::norm(normal);
        // Both sides lit alike: open meshes show their inside.
        let lambert = (crate::geom::dot(normal, light) / nlen).abs();
        let shade = 0.25 + 0.75 * lambert;
        let (x0, x1) = bounds(p.map(|q| q[0]), n);
        let (y0, y1) = bounds(p.map(|q| q[1]), n);
        for y in y0..y1 {
            for x in x0..x1 {
                let c = [x as f64 + 0.5, y as f64 + 0.5];
                let edge = |a: [f64; 3], b: [f64; 3]| {
                    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
                };
                let w = [edge(p[1], p[2]), edge(p[2], p[0]), edge(p[0], p[1])].map(|e| e / area2);
                if w.iter().any(|&b| b < 0.0) {
                    continue;
                }
                let z = w[0] * p[0][2] + w[1] * p[1][2] + w[2] * p[2][2];
                let at = (y * size + x) as usize;
                if z <= depth[at] {
                    continue;
                }
                depth[at] = z;
                let u = w[0] * t[0][0] as f64 + w[1] * t[1][0] as f64 + w[2] * t[2][0] as f64;
                let v = w[0] * t[0][1] as f64 + w[1] * t[1][1] as f64 + w[2] * t[2][1] as f64;
                let odd = ((u * CHECKS_PER_SIDE).floor() + (v * CHECKS_PER_SIDE).floor())
                    .rem_euclid(2.0)
                    == 1.0;
                let base = if odd {
                    [235.0, 235.0, 235.0]
                } else {
                    [70.0, 90.0, 140.0]
                };
                let px = base.map(|b: f64| (b * shade).round().clamp(0.0, 255.0) as u8);
                img.put_pixel(x, size - 1 - y, Rgb(px));
            }
        }
    }
    img
}

/// [`checker_render`] of an output mesh over the input it came from, at its new UVs.
pub fn checker_render_output(
    input: &crate::mesh::Mesh,
    out: &crate::mesh::OutputMesh,
    size: u32,
) -> RgbImage {
    let positions: Vec<[f64; 3]> = out
        .vertex_source
        .iter()
        .map(|&v| input.positions[v as usize])
        .collect();
    checker_render(
        &positions,
        &out.faces,
        out.uv.as_deref().unwrap_or(&[]),
        size,
    )
}

/// The pixel range `[lo, hi)` whose centres may lie within `xs`, clipped to `[0, n)`.
fn bounds(xs: [f64; 3], n: f64) -> (u32, u32) {
    let lo = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lo = (lo - 0.5).ceil().clamp(0.0, n) as u32;
    let hi = ((hi - 0.5).floor() + 1.0).clamp(0.0, n) as u32;
    (lo, hi.max(lo))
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

    /// A flat square with UVs equal to its coordinates shows both check colours about
    /// equally; with every UV at one point it shows one; nothing drawn stays background.
    #[test]
    fn checker_follows_the_uvs() {
        let positions = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let faces = [[0, 1, 2], [0, 2, 3]];
        let count = |uv: &[[f32; 2]]| {
            let img = checker_render(&positions, &faces, uv, 256);
            let (mut light, mut dark, mut bg) = (0usize, 0usize, 0usize);
            for p in img.pixels() {
                match p.0 {
                    [24, 24, 28] => bg += 1,
                    [r, g, b] if r == g && g == b => light += 1,
                    _ => dark += 1,
                }
            }
            (light, dark, bg)
        };
        let (light, dark, bg) = count(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        assert!(bg > 0 && light > 0 && dark > 0);
        let share = light as f64 / (light + dark) as f64;
        assert!((0.45..0.55).contains(&share), "{share}");
        let (light, dark, _) = count(&[[0.01, 0.01]; 4]);
        assert_eq!(light, 0);
        assert!(dark > 0);
    }
}
