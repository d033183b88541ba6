//! Packing: flattened charts into one square atlas with guaranteed padding.
//!
//! This first packer places bounding rectangles: every chart is turned to its minimum-area
//! bounding rectangle (rotating calipers over its convex hull), all charts share one scale
//! (uniform texel density, since flattening already gave each chart its 3D area), and the
//! rectangles, grown by the padding on every side and snapped to whole texels, go onto
//! shelves, tallest first. The scale is the largest one (found by bisection) at which the
//! shelves fit the square. Rectangles never overlap and each chart lies inside its own
//! rectangle's interior, so two charts are always at least 2 × padding texels apart, and
//! every UV lies in [0, 1]².

use serde::{Deserialize, Serialize};

/// `[pack]` settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PackConfig {
    /// Atlas side in texels (the atlas is square).
    pub resolution: u32,
    /// Empty texels kept around every chart.
    pub padding: u32,
}

impl Default for PackConfig {
    fn default() -> Self {
        PackConfig {
            resolution: 1024,
            padding: 2,
        }
    }
}

/// Why packing failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PackError {
    /// Resolution too small for the padding and chart count.
    #[error("{charts} charts with {padding} texels of padding do not fit a {resolution}² atlas")]
    DoesNotFit {
        /// Charts to place.
        charts: usize,
        /// Atlas side.
        resolution: u32,
        /// Padding.
        padding: u32,
    },
    /// A resolution of zero.
    #[error("resolution must be at least 1")]
    ZeroResolution,
}

/// Where each chart went.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// Final UVs per chart-local vertex, in [0, 1]².
    pub uv: Vec<Vec<[f64; 2]>>,
    /// Texels per model unit.
    pub texels_per_unit: f64,
    /// Per chart: lower-left texel of its padded rectangle, its size in texels, and whether
    /// it was turned (by its minimum-rectangle angle).
    pub placements: Vec<Placement>,
}

/// One chart's rectangle in the atlas.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Placement {
    /// Lower-left corner, texels.
    pub x: u32,
    /// Lower-left corner, texels.
    pub y: u32,
    /// Padded width, texels.
    pub width: u32,
    /// Padded height, texels.
    pub height: u32,
    /// Rotation applied before placing, radians.
    pub angle: f64,
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points.
fn hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut h: Vec<[f64; 2]> = Vec::with_capacity(2 * p.len());
    for pass in 0..2 {
        let start = h.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], q) <= 0.0 {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// The rotation angle giving the minimum-area bounding rectangle (an edge of the hull lies on
/// the rectangle), normalised so the rectangle is at least as wide as tall.
fn min_rect_angle(uv: &[[f64; 2]]) -> f64 {
    let h = hull(uv);
    if h.len() < 3 {
        return 0.0;
    }
    let mut best = (f64::INFINITY, 0.0);
    for i in 0..h.len() {
        let (a, b) = (h[i], h[(i + 1) % h.len()]);
        let ang = -(b[1] - a[1]).atan2(b[0] - a[0]);
        let (w, hh) = extent(&h, ang);
        if w * hh < best.0 - 1e-12 * best.0.abs().min(1e300) {
            best = (
                w * hh,
                if w >= hh {
                    ang
                } else {
                    ang + std::f64::consts::FRAC_PI_2
                },
            );
        }
    }
    best.1
}

fn rotate(p: [f64; 2], ang: f64) -> [f64; 2] {
    let (s, c) = ang.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

fn extent(points: &[[f64; 2]], ang: f64) -> (f64, f64) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for &p in points {
        let q = rotate(p, ang);
        for k in 0..2 {
            lo[k] = lo[k].min(q[k]);
            hi[k] = hi[k].max(q[k]);
        }
    }
    (hi[0] - lo[0], hi[1] - lo[1])
}

/// Shelf placement of padded texel rectangles (in the given order) into an `n`-wide square;
/// `None` if they do not fit.
fn shelves(sizes: &[(u32, u32)], order: &[usize], n: u32) -> Option<Vec<(u32, u32)>> {
    let mut pos = vec![(0, 0); sizes.len()];
    let (mut x, mut y, mut row_h) = (0u32, 0u32, 0u32);
    for &i in order {
        let (w, h) = sizes[i];
        if w > n || h > n {
            return None;
        }
        if x + w > n {
            y += row_h;
            x = 0;
            row_h = 0;
        }
        if y + h > n {
            return None;
        }
        pos[i] = (x, y);
        x += w;
        row_h = row_h.max(h);
    }
    Some(pos)
}

/// Packs charts (UVs at 3D scale, as [`crate::param::flatten`] returns them).
pub fn pack(charts: &[Vec<[f64; 2]>], cfg: &PackConfig) -> Result<Atlas, PackError> {
    if cfg.resolution == 0 {
        return Err(PackError::ZeroResolution);
    }
    let n = cfg.resolution;
    let pad = cfg.padding;
    let angles: Vec<f64> = charts.iter().map(|uv| min_rect_angle(uv)).collect();
    let rotated: Vec<Vec<[f64; 2]>> = charts
        .iter()
        .zip(&angles)
        .map(|(uv, &a)| {
            let r: Vec<[f64; 2]> = uv.iter().map(|&p| rotate(p, a)).collect();
            let lo0 = r.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let lo1 = r.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
            r.into_iter().map(|p| [p[0] - lo0, p[1] - lo1]).collect()
        })
        .collect();
    let dims: Vec<(f64, f64)> = rotated
        .iter()
        .map(|r| {
            (
                r.iter().map(|p| p[0]).fold(0.0, f64::max),
                r.iter().map(|p| p[1]).fold(0.0, f64::max),
            )
        })
        .collect();
    // Padded texel size at scale s: the chart spans ceil(w s) texels (+1 so it never touches
    // its rectangle's edge), with `pad` empty texels on each side.
    let sizes_at = |s: f64| -> Vec<(u32, u32)> {
        dims.iter()
            .map(|&(w, h)| {
                let t = |x: f64| {
                    ((x * s).ceil() as u64 + 1 + 2 * pad as u64).min(u32::MAX as u64) as u32
                };
                (t(w), t(h))
            })
            .collect()
    };
    let fits = |s: f64| -> Option<Vec<(u32, u32)>> {
        let sizes = sizes_at(s);
        let mut order: Vec<usize> = (0..sizes.len()).collect();
        order.sort_by(|&a, &b| {
            sizes[b]
                .1
                .cmp(&sizes[a].1)
                .then(sizes[b].0.cmp(&sizes[a].0))
                .then(a.cmp(&b))
        });
        shelves(&sizes, &order, n)
            .map(|p| (sizes, p))
            .map(|(_, p)| p)
    };
    if fits(0.0).is_none() {
        return Err(PackError::DoesNotFit {
            charts: charts.len(),
            resolution: n,
            padding: pad,
        });
    }
    // Bisection on the scale: an upper bound from the total area, then 60 halvings.
    let area: f64 = dims.iter().map(|&(w, h)| w * h).sum::<f64>().max(1e-300);
    let mut lo = 0.0;
    let mut hi = (n as f64) / area.sqrt() * 2.0;
    while fits(hi).is_some() && hi < 1e300 {
        hi *= 2.0;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if fits(mid).is_some() {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let s = lo;
    let sizes = sizes_at(s);
    let pos = fits(s).ok_or(PackError::DoesNotFit {
        charts: charts.len(),
        resolution: n,
        padding: pad,
    })?;
    let inv = 1.0 / n as f64;
    let uv = rotated
        .iter()
        .zip(&pos)
        .map(|(r, &(x, y))| {
            r.iter()
                .map(|p| {
                    [
                        ((x + pad) as f64 + 0.5 + p[0] * s) * inv,
                        ((y + pad) as f64 + 0.5 + p[1] * s) * inv,
                    ]
                })
                .collect()
        })
        .collect();
    let placements = pos
        .iter()
        .zip(&sizes)
        .zip(&angles)
        .map(|((&(x, y), &(w, h)), &a)| Placement {
            x,
            y,
            width: w,
            height: h,
            angle: a,
        })
        .collect();
    Ok(Atlas {
        uv,
        texels_per_unit: s,
        placements,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_stay_inside_their_rectangles_which_never_overlap() {
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let thin = vec![[0.0, 0.0], [3.0, 0.1], [2.9, 0.4]];
        let charts = vec![square.clone(), thin, square];
        let cfg = PackConfig {
            resolution: 256,
            padding: 4,
        };
        let a = pack(&charts, &cfg).unwrap();
        for (c, uv) in a.uv.iter().enumerate() {
            let p = a.placements[c];
            for t in uv {
                let (x, y) = (t[0] * 256.0, t[1] * 256.0);
                assert!(t[0] >= 0.0 && t[0] <= 1.0 && t[1] >= 0.0 && t[1] <= 1.0);
                assert!(
                    x >= (p.x + 4) as f64 && x <= (p.x + p.width - 4) as f64,
                    "{x} in {p:?}"
                );
                assert!(
                    y >= (p.y + 4) as f64 && y <= (p.y + p.height - 4) as f64,
                    "{y} in {p:?}"
                );
            }
        }
        for i in 0..3 {
            for j in 0..i {
                let (a, b) = (a.placements[i], a.placements[j]);
                let apart = a.x + a.width <= b.x
                    || b.x + b.width <= a.x
                    || a.y + a.height <= b.y
                    || b.y + b.height <= a.y;
                assert!(apart, "{a:?} overlaps {b:?}");
            }
        }
    }

    #[test]
    fn a_single_square_chart_fills_most_of_the_atlas() {
        let square = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let a = pack(&[square], &PackConfig::default()).unwrap();
        let span = a.uv[0].iter().map(|t| t[0]).fold(0.0, f64::max)
            - a.uv[0].iter().map(|t| t[0]).fold(1.0, f64::min);
        assert!(span > 0.99, "{span}");
    }

    #[test]
    fn min_rect_turns_a_diagonal_strip_straight() {
        let strip: Vec<[f64; 2]> = (0..10)
            .flat_map(|i| [[i as f64, i as f64], [i as f64 + 0.1, i as f64 - 0.1]])
            .collect();
        let ang = min_rect_angle(&strip);
        let (w, h) = extent(&strip, ang);
        assert!(h < 0.2 && w > 12.0, "{w} × {h}");
    }
}
