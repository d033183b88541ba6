//! Validation of flattened charts: flipped or collapsed triangles, and boundary loops that
//! cross themselves. A disk whose triangles all keep their orientation and whose boundary is a
//! simple polygon is embedded one-to-one, so these two checks are the whole injectivity test
//! for a chart (overlaps between charts are the packer's to rule out).
//!
//! Signs come from Shewchuk's adaptive exact `orient2d` (the `robust` crate): a flip is never
//! missed or invented by rounding.

use robust::{Coord, orient2d};
use serde::Serialize;

/// What is wrong with one chart's UVs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ChartCheck {
    /// Triangles whose UV orientation is opposite to the chart's majority.
    pub flipped: usize,
    /// Triangles with (near) zero UV area: below 1e-12 of the chart's UV area.
    pub degenerate: usize,
    /// Pairs of boundary edges that intersect or touch (other than neighbours at their
    /// shared vertex), and pairs of boundary vertices within rounding of each other.
    pub boundary_intersections: usize,
    /// The majority orientation is clockwise (mirrored chart).
    pub mirrored: bool,
}

impl ChartCheck {
    /// No flips, no collapsed triangles, a simple boundary.
    pub fn is_valid(&self) -> bool {
        self.flipped == 0 && self.degenerate == 0 && self.boundary_intersections == 0
    }
}

fn c(p: [f64; 2]) -> Coord<f64> {
    Coord { x: p[0], y: p[1] }
}

/// Signed UV area ×2 of a triangle (exact sign).
pub fn orient(a: [f64; 2], b: [f64; 2], d: [f64; 2]) -> f64 {
    orient2d(c(a), c(b), c(d))
}

/// Checks a chart: `faces` over `uv`, `boundary` its boundary loop (vertex ids in order).
pub fn check_chart(faces: &[[u32; 3]], uv: &[[f64; 2]], boundary: &[u32]) -> ChartCheck {
    let areas: Vec<f64> = faces
        .iter()
        .map(|f| orient(uv[f[0] as usize], uv[f[1] as usize], uv[f[2] as usize]))
        .collect();
    let signed: f64 = areas.iter().sum();
    let total: f64 = areas.iter().map(|a| a.abs()).sum();
    let major = if signed < 0.0 { -1.0 } else { 1.0 };
    let mut out = ChartCheck {
        mirrored: signed < 0.0,
        ..ChartCheck::default()
    };
    for &a in &areas {
        if a.abs() <= 1e-12 * total || a == 0.0 {
            out.degenerate += 1;
        } else if a * major < 0.0 {
            out.flipped += 1;
        }
    }
    out.boundary_intersections = boundary_self_intersections(uv, boundary)
        + boundary_touches(uv, boundary)
        + boundary_grazes(uv, boundary);
    out
}

/// Boundary vertices closer than this share of the boundary's extent count as one point.
const TOUCH: f64 = 1e-7;

/// Pairs of boundary vertices of `loop_` that lie within [`TOUCH`] of each other: the boundary
/// touches itself there, though rounding may have kept its edges a hair apart. A slit cut
/// through a flat chart (to open a hole) is laid out with its two sides a rounding error
/// apart, and written as `f32` they coincide: a hole again, not a disk.
fn boundary_touches(uv: &[[f64; 2]], loop_: &[u32]) -> usize {
    let pts: Vec<[f64; 2]> = loop_.iter().map(|&v| uv[v as usize]).collect();
    let (lo, hi) = crate::geom::bounds2(pts.iter().copied());
    let tol = TOUCH * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    if !tol.is_finite() || tol <= 0.0 {
        return 0;
    }
    // Cells of the tolerance: touching points share a cell or neighbouring ones.
    let cell = |p: [f64; 2]| {
        [
            ((p[0] - lo[0]) / tol).floor() as i64,
            ((p[1] - lo[1]) / tol).floor() as i64,
        ]
    };
    let mut grid: crate::hash::FastMap<[i64; 2], Vec<usize>> = crate::hash::FastMap::default();
    let mut count = 0;
    for (i, &p) in pts.iter().enumerate() {
        let [cx, cy] = cell(p);
        for x in cx - 1..=cx + 1 {
            for y in cy - 1..=cy + 1 {
                for &j in grid.get(&[x, y]).into_iter().flatten() {
                    let q = pts[j];
                    if (q[0] - p[0]).abs() <= tol && (q[1] - p[1]).abs() <= tol {
                        count += 1;
                    }
                }
            }
        }
        grid.entry([cx, cy]).or_default().push(i);
    }
    count
}

/// Boundary vertices of `loop_` within [`TOUCH`] of the inside of a boundary edge they are not
/// on: the boundary touches itself there too (a vertex of one side of a cut laid out on the
/// other side's edge, as a flat CAD part's T-junctions do), and rounding the packed UVs to
/// `f32` can push the vertex across (CGAL's boeing: packed, two triangles of one chart
/// crossed by 1.5e-9 of the atlas's side). Vertices near an edge's end are
/// [`boundary_touches`]' to count.
fn boundary_grazes(uv: &[[f64; 2]], loop_: &[u32]) -> usize {
    let n = loop_.len();
    if n < 4 {
        return 0;
    }
    let at = |i: usize| uv[loop_[i % n] as usize];
    let Some(cells) = LoopGrid::new(uv, loop_) else {
        return 0;
    };
    let (lo, hi) = (cells.lo, cells.hi);
    let tol = TOUCH * (hi[0] - lo[0]).hypot(hi[1] - lo[1]);
    if !(tol.is_finite() && tol > 0.0) {
        return 0;
    }
    let cell_of = |p: f64, k: usize| cells.cell_of(p, k);
    // Each edge, grown by the tolerance, under every cell it meets: a vertex within the
    // tolerance of an edge finds it in its own cell.
    let mut grid: crate::hash::FastMap<(usize, usize), Vec<u32>> = crate::hash::FastMap::default();
    for i in 0..n {
        let (a, b) = (at(i), at(i + 1));
        for x in cell_of(a[0].min(b[0]) - tol, 0)..=cell_of(a[0].max(b[0]) + tol, 0) {
            for y in cell_of(a[1].min(b[1]) - tol, 1)..=cell_of(a[1].max(b[1]) + tol, 1) {
                grid.entry((x, y)).or_default().push(i as u32);
            }
        }
    }
    let mut count = 0;
    for v in 0..n {
        let p = at(v);
        let Some(edges) = grid.get(&(cell_of(p[0], 0), cell_of(p[1], 1))) else {
            continue;
        };
        for &e in edges {
            let e = e as usize;
            // The vertex's own edges, and edges ending at its point, are not grazed.
            if e == v || (e + 1) % n == v || loop_[e] == loop_[v] || loop_[(e + 1) % n] == loop_[v]
            {
                continue;
            }
            let (a, b) = (at(e), at(e + 1));
            let d = [b[0] - a[0], b[1] - a[1]];
            let len2 = d[0] * d[0] + d[1] * d[1];
            if len2 <= 0.0 {
                continue;
            }
            let t = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2;
            let cross = d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0]);
            let near_end = t * len2.sqrt() <= tol || (1.0 - t) * len2.sqrt() <= tol;
            if t > 0.0 && t < 1.0 && !near_end && cross.abs() <= tol * len2.sqrt() {
                count += 1;
            }
        }
    }
    count
}

/// Counts intersecting pairs of edges of the closed polygon `loop_` (vertex ids into `uv`),
/// with a uniform grid so that only nearby edges are tested: O(n) for a well-spread boundary.
pub fn boundary_self_intersections(uv: &[[f64; 2]], loop_: &[u32]) -> usize {
    let mut count = 0;
    boundary_conflicts(uv, loop_, |_, _| {
        count += 1;
        true
    });
    count
}

/// The first pair of edges of `loop_` found to intersect, as positions in the loop (edge `i`
/// runs from `loop_[i]` to the next vertex): where a repair has to separate the chart.
pub fn boundary_crossing(uv: &[[f64; 2]], loop_: &[u32]) -> Option<(usize, usize)> {
    let mut first = None;
    boundary_conflicts(uv, loop_, |i, j| {
        first = Some((i, j));
        false
    });
    first
}

/// Calls `conflict(i, j)` for pairs of intersecting edges of `loop_` (a degenerate loop, with
/// every vertex in one place, is reported edge by edge) until it returns false.
fn boundary_conflicts(
    uv: &[[f64; 2]],
    loop_: &[u32],
    mut conflict: impl FnMut(usize, usize) -> bool,
) {
    let n = loop_.len();
    if n < 3 {
        return;
    }
    let seg = |i: usize| (uv[loop_[i] as usize], uv[loop_[(i + 1) % n] as usize]);
    let Some(cells) = LoopGrid::new(uv, loop_) else {
        // Every boundary vertex in one place: the boundary is degenerate throughout.
        for i in 0..n {
            if !conflict(i, (i + 1) % n) {
                return;
            }
        }
        return;
    };
    let cell_of = |p: f64, k: usize| cells.cell_of(p, k);
    let mut grid: crate::hash::FastMap<(usize, usize), Vec<u32>> = crate::hash::FastMap::default();
    let mut stamp = vec![usize::MAX; n];
    for i in 0..n {
        let (a, b) = seg(i);
        let (x0, x1) = (cell_of(a[0].min(b[0]), 0), cell_of(a[0].max(b[0]), 0));
        let (y0, y1) = (cell_of(a[1].min(b[1]), 1), cell_of(a[1].max(b[1]), 1));
        for x in x0..=x1 {
            for y in y0..=y1 {
                let bucket = grid.entry((x, y)).or_default();
                for &j in bucket.iter() {
                    let j = j as usize;
                    if stamp[j] == i {
                        continue;
                    }
                    stamp[j] = i;
                    if segments_conflict(i, j, n, &seg) && !conflict(i, j) {
                        return;
                    }
                }
                bucket.push(i as u32);
            }
        }
    }
}

/// The uniform grid the boundary searches bucket a loop's edges in: cells about as long as its
/// mean edge (at least 1/1024 of its extent), at most 4096 a side, so an edge meets a few.
struct LoopGrid {
    lo: [f64; 2],
    hi: [f64; 2],
    cell: f64,
    dims: [usize; 2],
}

impl LoopGrid {
    /// `None` when the loop has no extent (every vertex in one place) or is not finite.
    fn new(uv: &[[f64; 2]], loop_: &[u32]) -> Option<LoopGrid> {
        let n = loop_.len();
        let at = |i: usize| uv[loop_[i % n] as usize];
        let (lo, hi) = crate::geom::bounds2((0..n).map(at));
        let mut total_len = 0.0;
        for i in 0..n {
            let (a, b) = (at(i), at(i + 1));
            total_len += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        }
        let cell = (total_len / n as f64).max((hi[0] - lo[0]).max(hi[1] - lo[1]) / 1024.0);
        if !cell.is_finite() || cell <= 0.0 {
            return None;
        }
        let dims = [0, 1].map(|k| (((hi[k] - lo[k]) / cell).floor() as usize + 1).min(4096));
        Some(LoopGrid { lo, hi, cell, dims })
    }

    /// The cell column (`k = 0`) or row (`k = 1`) of coordinate `p`, clamped to the grid.
    fn cell_of(&self, p: f64, k: usize) -> usize {
        (((p - self.lo[k]) / self.cell).floor().max(0.0) as usize).min(self.dims[k] - 1)
    }
}

/// Whether boundary edges `i` and `j` (j < i) intersect in a way a simple polygon forbids.
fn segments_conflict(
    i: usize,
    j: usize,
    n: usize,
    seg: &impl Fn(usize) -> ([f64; 2], [f64; 2]),
) -> bool {
    let (a, b) = seg(i);
    let (p, q) = seg(j);
    let adjacent_after = (j + 1) % n == i; // j ends where i starts
    let adjacent_before = (i + 1) % n == j; // i ends where j starts
    if adjacent_after || adjacent_before {
        // Neighbours share a vertex; they conflict only if they fold back over each other.
        let (shared, x, y) = if adjacent_after { (a, b, p) } else { (b, a, q) };
        if n == 3 {
            return false;
        }
        return orient(shared, x, y) == 0.0
            && (x[0] - shared[0]) * (y[0] - shared[0]) + (x[1] - shared[1]) * (y[1] - shared[1])
                > 0.0;
    }
    let (o1, o2) = (orient(a, b, p), orient(a, b, q));
    let (o3, o4) = (orient(p, q, a), orient(p, q, b));
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    let on = |s: [f64; 2], e: [f64; 2], x: [f64; 2]| {
        x[0] >= s[0].min(e[0])
            && x[0] <= s[0].max(e[0])
            && x[1] >= s[1].min(e[1])
            && x[1] <= s[1].max(e[1])
    };
    (o1 == 0.0 && on(a, b, p))
        || (o2 == 0.0 && on(a, b, q))
        || (o3 == 0.0 && on(p, q, a))
        || (o4 == 0.0 && on(p, q, b))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_is_valid_and_a_bowtie_boundary_is_caught() {
        let uv = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let faces = [[0, 1, 2], [0, 2, 3]];
        let ok = check_chart(&faces, &uv, &[0, 1, 2, 3]);
        assert!(ok.is_valid(), "{ok:?}");
        // Swap two corners: the loop 0-1-3-2 crosses itself.
        assert_eq!(boundary_self_intersections(&uv, &[0, 1, 3, 2]), 1);
    }

    #[test]
    fn a_slit_whose_sides_a_rounding_error_apart_touches_itself() {
        // A square with a slit up from the middle of its bottom edge, the slit's sides `gap`
        // apart at the bottom: no two edges cross, but at 1e-12 the sides meet in f32.
        let boundary_of = |gap: f64| {
            vec![
                [0.0, 0.0],
                [0.5, 0.0],
                [0.5 + gap / 2.0, 0.5],
                [0.5 + gap, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.0, 1.0],
            ]
        };
        let ids: Vec<u32> = (0..7).collect();
        let tight = boundary_of(1e-12);
        assert_eq!(boundary_self_intersections(&tight, &ids), 0);
        assert_eq!(boundary_touches(&tight, &ids), 1);
        let open = boundary_of(1e-3);
        assert_eq!(boundary_self_intersections(&open, &ids), 0);
        assert_eq!(boundary_touches(&open, &ids), 0);
    }

    #[test]
    fn a_vertex_a_rounding_error_from_another_side_s_edge_grazes_it() {
        // A square with a notch whose tip comes down to the bottom edge's inside, `gap`
        // above it: the bottom edge runs straight under the tip, no vertex near another.
        let boundary_of = |gap: f64| {
            vec![
                [0.0, 0.0],
                [1.0, 0.0],
                [1.0, 1.0],
                [0.6, 1.0],
                [0.45, gap],
                [0.3, 1.0],
                [0.0, 1.0],
            ]
        };
        let ids: Vec<u32> = (0..7).collect();
        let tight = boundary_of(1e-12);
        assert_eq!(boundary_self_intersections(&tight, &ids), 0);
        assert_eq!(boundary_touches(&tight, &ids), 0);
        assert_eq!(boundary_grazes(&tight, &ids), 1);
        let faces = [[0, 1, 4], [1, 2, 3], [1, 3, 4], [0, 4, 5], [0, 5, 6]];
        assert!(!check_chart(&faces, &tight, &ids).is_valid());
        let open = boundary_of(1e-3);
        assert_eq!(boundary_grazes(&open, &ids), 0);
        assert!(check_chart(&faces, &open, &ids).is_valid());
    }

    #[test]
    fn flipped_and_collapsed_triangles_are_counted() {
        let uv = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [2.0, 0.0],
            [0.5, 0.0],
        ];
        // Two CCW, one CW, one with all corners on a line.
        let faces = [[0, 1, 2], [0, 2, 3], [1, 2, 4], [0, 5, 1]];
        let c = check_chart(&faces, &uv, &[0, 1, 4, 2, 3]);
        assert_eq!((c.flipped, c.degenerate, c.mirrored), (1, 1, false));
        assert!(!c.is_valid());
    }
}

/// Whether two UV triangles' interiors overlap, decided with exact predicates. Touching along
/// a shared edge or at a shared vertex is not an overlap.
pub fn triangles_overlap(a: &[[f64; 2]; 3], b: &[[f64; 2]; 3]) -> bool {
    let sign = |t: &[[f64; 2]; 3]| orient(t[0], t[1], t[2]).signum();
    let (sa, sb) = (sign(a), sign(b));
    if sa == 0.0 || sb == 0.0 {
        return false;
    }
    let strictly_inside = |p: [f64; 2], t: &[[f64; 2]; 3], s: f64| {
        (0..3).all(|i| orient(t[i], t[(i + 1) % 3], p) * s > 0.0)
    };
    for i in 0..3 {
        let (p, q) = (a[i], a[(i + 1) % 3]);
        for j in 0..3 {
            let (r, s) = (b[j], b[(j + 1) % 3]);
            if orient(p, q, r) * orient(p, q, s) < 0.0 && orient(r, s, p) * orient(r, s, q) < 0.0 {
                return true;
            }
        }
    }
    let centroid = |t: &[[f64; 2]; 3]| {
        [
            (t[0][0] + t[1][0] + t[2][0]) / 3.0,
            (t[0][1] + t[1][1] + t[2][1]) / 3.0,
        ]
    };
    a.iter().any(|&p| strictly_inside(p, b, sb))
        || b.iter().any(|&p| strictly_inside(p, a, sa))
        || strictly_inside(centroid(a), b, sb)
        || strictly_inside(centroid(b), a, sa)
}

/// Counts pairs of UV triangles whose interiors overlap, over a whole atlas (within and
/// across charts). Candidates come from a uniform grid, each triangle listed under the cells
/// it meets, so the cost is about linear for a valid atlas, long thin triangles included.
pub fn overlapping_pairs(tris: &[[[f64; 2]; 3]]) -> usize {
    use rayon::prelude::*;
    let n = tris.len();
    if n < 2 {
        return 0;
    }
    let boxes: Vec<[[f64; 2]; 2]> = tris
        .iter()
        .map(|t| {
            let (lo, hi) = crate::geom::bounds2(t.iter().copied());
            [lo, hi]
        })
        .collect();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for b in &boxes {
        for k in 0..2 {
            lo[k] = lo[k].min(b[0][k]);
            hi[k] = hi[k].max(b[1][k]);
        }
    }
    if !(lo[0].is_finite() && lo[1].is_finite() && hi[0].is_finite() && hi[1].is_finite()) {
        return 0;
    }
    let side = (n as f64).sqrt().ceil().clamp(1.0, 2048.0) as usize;
    // Grid units, the far edge just inside the last cell.
    let ext = [0, 1].map(|k| (hi[k] - lo[k]).max(1e-300) * (1.0 + 1e-9));
    let to_grid = |p: [f64; 2]| [0, 1].map(|k| (p[k] - lo[k]) / ext[k] * side as f64);
    // The cells each triangle meets, not those its box does: a long thin triangle laid
    // across the atlas (a pipe's full-length sliver) meets a line of cells where its box
    // covers a square of them, and every other such triangle's box with it.
    let cells: Vec<Vec<u32>> = tris
        .par_iter()
        .map(|t| {
            let runs = crate::pack::raster::rasterize(std::iter::once(t.map(to_grid)), 0.0);
            let mut out = Vec::new();
            for (k, row) in runs.rows().enumerate() {
                let y = runs.y0 + k as i32;
                if y < 0 || y >= side as i32 {
                    continue;
                }
                for &(a, b) in row {
                    for x in a.max(0)..b.min(side as i32) {
                        out.push(y as u32 * side as u32 + x as u32);
                    }
                }
            }
            out
        })
        .collect();
    // Cells as one flat array (counting sort): start[c]..start[c + 1] lists the triangles
    // meeting cell c, in index order.
    let mut start = vec![0u32; side * side + 1];
    for cs in &cells {
        for &c in cs {
            start[c as usize + 1] += 1;
        }
    }
    for c in 0..side * side {
        start[c + 1] += start[c];
    }
    let mut fill = start.clone();
    let mut members = vec![0u32; start[side * side] as usize];
    for (i, cs) in cells.iter().enumerate() {
        for &c in cs {
            members[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }
    // Each triangle tests the earlier ones it shares a cell with (each once), in parallel;
    // interiors can only meet where the boxes overlap with positive area. The count is an
    // integer sum, the same for any thread count.
    (0..n)
        .into_par_iter()
        // A mark per triangle for each task: a few dozen tasks, not one per triangle.
        .with_min_len((n / 64).max(256))
        .map_init(
            || vec![u32::MAX; n],
            |seen: &mut Vec<u32>, i| {
                // Earlier triangles sharing a cell with this one, each once (`seen[j] == i`
                // once met): triangles along one line of cells share all of them.
                let b = &boxes[i];
                let mut count = 0;
                for &c in &cells[i] {
                    let m = &members[start[c as usize] as usize..start[c as usize + 1] as usize];
                    for &j in m.iter().take_while(|&&j| (j as usize) < i) {
                        if seen[j as usize] == i as u32 {
                            continue;
                        }
                        seen[j as usize] = i as u32;
                        let o = &boxes[j as usize];
                        let boxes_meet = o[0][0] < b[1][0]
                            && b[0][0] < o[1][0]
                            && o[0][1] < b[1][1]
                            && b[0][1] < o[1][1];
                        if boxes_meet && triangles_overlap(&tris[i], &tris[j as usize]) {
                            count += 1;
                        }
                    }
                }
                count
            },
        )
        .sum()
}

#[cfg(test)]
mod overlap_tests {
    use super::*;

    #[test]
    fn neighbours_touch_but_stacked_triangles_overlap() {
        let a = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let b = [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]; // shares an edge
        let c = [[0.2, 0.2], [0.4, 0.2], [0.2, 0.4]]; // inside a
        let d = [[0.5, -0.5], [1.5, 0.5], [0.5, 0.5]]; // crosses a's edges
        assert!(!triangles_overlap(&a, &b));
        assert!(triangles_overlap(&a, &c) && triangles_overlap(&c, &a));
        assert!(triangles_overlap(&a, &d));
        assert!(triangles_overlap(&a, &a));
        assert_eq!(overlapping_pairs(&[a, b, c, d]), 3);
    }

    /// Overlapping pairs by testing every pair.
    fn brute_force(tris: &[[[f64; 2]; 3]]) -> usize {
        (0..tris.len())
            .map(|i| {
                (0..i)
                    .filter(|&j| triangles_overlap(&tris[i], &tris[j]))
                    .count()
            })
            .sum()
    }

    #[test]
    fn grid_count_equals_brute_force() {
        // Random triangles of mixed sizes (many share grid cells, some span many): every
        // overlapping pair counted exactly once.
        let mut r = crate::pack::tests::rng(0x9e37_79b9_7f4a_7c15);
        let tris: Vec<[[f64; 2]; 3]> = (0..400)
            .map(|k| {
                let size = if k % 50 == 0 { 0.5 } else { 0.03 };
                let o = [r(), r()];
                [0, 1, 2].map(|_| [o[0] + size * r(), o[1] + size * r()])
            })
            .collect();
        let brute = brute_force(&tris);
        assert!(brute > 50, "{brute}");
        assert_eq!(overlapping_pairs(&tris), brute);
    }

    #[test]
    fn long_thin_triangles_across_the_atlas_are_counted_exactly() {
        // A fan of 300 full-length slivers laid diagonally (a pipe's strip turned): each meets
        // a line of grid cells and only its neighbours, though every box covers most of the
        // grid; plus slivers that cross the fan and a small triangle on it. Every overlapping
        // pair counted exactly once.
        let sliver = |t: f64, w: f64| {
            let (a, b) = ([t, 0.0], [1.0 + t, 1.0]);
            [a, b, [t + w, 0.0]]
        };
        let mut tris: Vec<[[f64; 2]; 3]> =
            (0..300).map(|k| sliver(k as f64 * 0.002, 0.002)).collect();
        tris.push([[0.0, 0.5], [1.6, 0.4], [0.0, 0.52]]);
        tris.push([[0.3, 0.0], [0.35, 1.0], [0.31, 0.0]]);
        tris.push([[0.7, 0.45], [0.72, 0.45], [0.71, 0.47]]);
        let brute = brute_force(&tris);
        assert!(brute > 100, "{brute}");
        assert_eq!(overlapping_pairs(&tris), brute);
    }
}

/// Texel coverage of a packed atlas and the gaps between its charts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct RasterCheck {
    /// Fraction of the pages' texels whose cell touches a chart triangle (padding not counted).
    pub utilization: f64,
    /// Pairs of charts whose footprints (texels their bilinear samples read) are closer than
    /// `padding` empty texels, or share texels.
    pub padding_violations: usize,
}

/// Rasterises the atlas (`tris` in UV space, page k at u ∈ [k, k+1], `chart` per triangle) at
/// `resolution` and checks that every two charts keep `padding` empty texels between their
/// footprints. This is the packer's guarantee, checked independently of the packer on the
/// UVs that are written; the footprint is the packer's own definition
/// ([`crate::pack`]: every texel within half a texel of a triangle). Triangles of zero UV area
/// (faces cleanup set aside, put on a point of their host) cover nothing, as in
/// `atlas_eval.py`.
pub fn atlas_raster(
    tris: &[[[f64; 2]; 3]],
    chart: &[u32],
    resolution: u32,
    padding: u32,
) -> RasterCheck {
    use crate::pack::raster::{REACH, Runs, rasterize};
    let n = resolution as i64;
    let pages = tris
        .iter()
        .flat_map(|t| t.iter().map(|p| p[0].floor().max(0.0) as i64))
        .max()
        .map_or(1, |p| p + 1)
        .max(1);
    let charts = chart.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); charts];
    for (f, &c) in chart.iter().enumerate() {
        let [a, b, d] = tris[f];
        if orient(a, b, d) != 0.0 {
            members[c as usize].push(f);
        }
    }
    let cells = (pages * n * n) as usize;
    let mut label = vec![u32::MAX; cells];
    let mut touched = vec![false; cells];
    let mut pairs: crate::hash::FastSet<(u32, u32)> = Default::default();
    let texel = |t: &[[f64; 2]; 3], page: i64| {
        t.map(|p| [(p[0] - page as f64) * n as f64, p[1] * n as f64])
    };
    let page_of = |fs: &[usize]| {
        let c = fs.iter().flat_map(|&f| tris[f]).fold(0.0, |s, p| s + p[0]);
        ((c / (3 * fs.len()).max(1) as f64).floor().max(0.0) as i64).min(pages - 1)
    };
    // Footprints rasterised in parallel (most of the cost), labelled in chart order.
    use rayon::prelude::*;
    let footprints: Vec<(usize, Runs, Runs, Runs)> = members
        .par_iter()
        .map(|fs| {
            let page = page_of(fs);
            let base = (page * n * n) as usize;
            let own = rasterize(fs.iter().map(|&f| texel(&tris[f], page)), 0.0);
            let reach = rasterize(fs.iter().map(|&f| texel(&tris[f], page)), REACH);
            let padded = reach.dilate(padding);
            (base, own, reach, padded)
        })
        .collect();
    for (c, (base, own, reach, _)) in footprints.iter().enumerate() {
        for_texels(own, n, *base, |i| touched[i] = true);
        for_texels(reach, n, *base, |i| {
            let l = label[i];
            if l != u32::MAX && l != c as u32 {
                pairs.insert((l.min(c as u32), l.max(c as u32)));
            }
            label[i] = c as u32;
        });
    }
    for (c, (base, _, _, padded)) in footprints.iter().enumerate() {
        for_texels(padded, n, *base, |i| {
            let l = label[i];
            if l != u32::MAX && l != c as u32 {
                pairs.insert((l.min(c as u32), l.max(c as u32)));
            }
        });
    }
    RasterCheck {
        utilization: touched.iter().filter(|&&t| t).count() as f64 / cells.max(1) as f64,
        padding_violations: pairs.len(),
    }
}

/// Calls `visit` with the index (from `base`, rows of `n`) of every texel of `runs` inside the
/// `n`×`n` page.
fn for_texels(runs: &crate::pack::raster::Runs, n: i64, base: usize, mut visit: impl FnMut(usize)) {
    for (k, row) in runs.rows().enumerate() {
        let y = runs.y0 as i64 + k as i64;
        if !(0..n).contains(&y) {
            continue;
        }
        for &(a, b) in row {
            for x in (a as i64).max(0)..(b as i64).min(n) {
                visit(base + (y * n + x) as usize);
            }
        }
    }
}
