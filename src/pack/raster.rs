//! Chart footprints at texel resolution, as runs of texels per row.
//!
//! Packing footprints instead of bounding boxes is what lets a chart sit in another chart's
//! concavity. A footprint holds every texel within half a texel (Chebyshev) of a chart
//! triangle: exactly the texels a bilinear filter reads when it samples anywhere on the chart,
//! and also every pixel a truncating rasteriser (PIL, which `atlas_eval.py` uses) draws for it.
//! Padding is then counted in empty texels between what two charts' samples can read.

/// Half a texel, the reach of a bilinear sample.
pub(crate) const REACH: f64 = 0.5;

/// How far triangles are grown before rasterising for packing, in texels: the bilinear reach
/// plus a margin for the `f64` → `f32` rounding of written UVs (about 1e-4 texel at 4096²).
pub(crate) const GROW: f64 = REACH + 1e-3;

/// Rows of half-open texel runs `[start, end)`, in a chart-local frame whose row 0 is
/// `y0` (rows may start below zero once dilated). All rows' runs sit in one vector, row after
/// row: the packer makes a footprint per chart, turn and scale, and a vector per row cost a
/// scene of 16k small charts a sixth of its time in the allocator.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub(crate) struct Runs {
    /// Row of `row(0)`.
    pub y0: i32,
    /// Sorted, disjoint, non-adjacent runs per row, row after row.
    runs: Vec<(i32, i32)>,
    /// Where each row's runs start in `runs`, and where the last ends.
    starts: Vec<u32>,
}

impl Default for Runs {
    fn default() -> Runs {
        Runs::new(0)
    }
}

impl Runs {
    /// No rows yet, the first to be row `y0`.
    pub fn new(y0: i32) -> Runs {
        Runs {
            y0,
            runs: Vec::new(),
            starts: vec![0],
        }
    }

    /// Rows given one by one.
    #[cfg(test)]
    pub fn from_rows(y0: i32, rows: Vec<Vec<(i32, i32)>>) -> Runs {
        let mut r = Runs::new(y0);
        for row in rows {
            r.push_row(row);
        }
        r
    }

    /// Appends a row above the others.
    pub fn push_row(&mut self, row: impl IntoIterator<Item = (i32, i32)>) {
        self.runs.extend(row);
        self.starts.push(self.runs.len() as u32);
    }

    /// Number of rows.
    pub fn height(&self) -> usize {
        self.starts.len() - 1
    }

    /// Row `k`'s runs.
    pub fn row(&self, k: usize) -> &[(i32, i32)] {
        &self.runs[self.starts[k] as usize..self.starts[k + 1] as usize]
    }

    /// The rows from row 0 up.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[(i32, i32)]> + '_ {
        self.starts
            .windows(2)
            .map(|w| &self.runs[w[0] as usize..w[1] as usize])
    }

    /// Leftmost texel column (i32::MAX if empty).
    pub fn min_x(&self) -> i32 {
        self.rows()
            .filter_map(|r| r.first().map(|x| x.0))
            .min()
            .unwrap_or(i32::MAX)
    }

    /// One past the rightmost texel column (i32::MIN if empty).
    pub fn max_x(&self) -> i32 {
        self.rows()
            .filter_map(|r| r.last().map(|x| x.1))
            .max()
            .unwrap_or(i32::MIN)
    }

    /// One past the top row.
    pub fn max_y(&self) -> i32 {
        self.y0 + self.height() as i32
    }

    /// Texels covered.
    #[cfg(test)]
    pub fn area(&self) -> u64 {
        self.runs.iter().map(|&(a, b)| (b - a) as u64).sum()
    }

    /// Chebyshev dilation by `p` texels: every texel within `p` of the footprint, the texels a
    /// neighbour must leave empty. Done on a bitmap: each row's runs widened by `p`, then every
    /// output row the OR of the `2p + 1` widened rows around it (sorting and merging runs row
    /// by row cost more than the rasterising, on every chart orientation the packer tries).
    pub fn dilate(&self, p: u32) -> Runs {
        let p = p as i32;
        if p == 0 {
            return self.clone();
        }
        let n = self.height();
        let (x_lo, x_hi) = (self.min_x(), self.max_x());
        if x_lo > x_hi {
            let mut empty = Runs::new(self.y0 - p);
            for _ in 0..n + 2 * p as usize {
                empty.push_row([]);
            }
            return empty;
        }
        let (x_lo, x_hi) = (x_lo - p, x_hi + p);
        let words = ((x_hi - x_lo) as usize).div_ceil(64);
        let out_rows = n + 2 * p as usize;
        let mut canvas = Canvas {
            lo: [x_lo, self.y0 - p],
            words,
            rows: out_rows,
            bits: vec![0; words * out_rows],
        };
        // Source row k, widened, lands on output rows k ..= k + 2p.
        for (k, row) in self.rows().enumerate() {
            let bits = &mut canvas.bits[k * words..(k + 1) * words];
            for &(a, b) in row {
                set_range(bits, (a - p - x_lo) as usize, (b + p - x_lo) as usize);
            }
        }
        spread_rows(&mut canvas.bits, words, 2 * p as usize + 1);
        canvas.into_runs()
    }

    /// The largest square of texels inside the footprint, as `[x, y, side]` in its frame
    /// (largest rectangle in a histogram, row by row, with the square's side the lesser of
    /// each candidate rectangle's), or `None` when the footprint has over `max_cells` cells
    /// in its box (the sweep costs one step per cell).
    pub fn inscribed_square(&self, max_cells: usize) -> Option<[i32; 3]> {
        let (x0, x1) = (self.min_x(), self.max_x());
        if x0 >= x1 || (x1 - x0) as usize * self.height() > max_cells {
            return None;
        }
        let w = (x1 - x0) as usize;
        let mut height = vec![0i32; w];
        let mut stack: Vec<(usize, i32)> = Vec::new();
        let mut best = [0i32; 3];
        let mut inside = vec![false; w];
        for (k, row) in self.rows().enumerate() {
            inside.fill(false);
            for &(a, b) in row {
                inside[(a - x0) as usize..(b - x0) as usize].fill(true);
            }
            for (h, &i) in height.iter_mut().zip(&inside) {
                *h = if i { *h + 1 } else { 0 };
            }
            stack.clear();
            // A zero height past the last column empties the stack.
            for (c, h) in height.iter().copied().chain(std::iter::once(0)).enumerate() {
                let mut start = c;
                while let Some(&(s, sh)) = stack.last() {
                    if sh < h {
                        break;
                    }
                    stack.pop();
                    let side = sh.min((c - s) as i32);
                    if side > best[2] {
                        best = [x0 + s as i32, self.y0 + k as i32 - sh + 1, side];
                    }
                    start = s;
                }
                if h > 0 {
                    stack.push((start, h));
                }
            }
        }
        (best[2] > 0).then_some(best)
    }

    /// Rounds the footprint out to whole `b`×`b` blocks of the chart-local frame (which the
    /// packer aligns with the atlas's blocks), so no compression block holds two charts.
    pub fn to_blocks(&self, b: i32) -> Runs {
        let y_lo = self.y0.div_euclid(b) * b;
        let y_hi = (self.max_y() + b - 1).div_euclid(b) * b;
        let mut out = Runs::new(y_lo);
        for by in (y_lo..y_hi).step_by(b as usize) {
            let mut spans: Vec<(i32, i32)> = Vec::new();
            for y in by..by + b {
                let k = y - self.y0;
                if k >= 0 && (k as usize) < self.height() {
                    spans.extend(
                        self.row(k as usize)
                            .iter()
                            .map(|&(a, e)| (a.div_euclid(b) * b, (e + b - 1).div_euclid(b) * b)),
                    );
                }
            }
            let merged = merge(spans);
            for _ in 0..b {
                out.push_row(merged.iter().copied());
            }
        }
        out
    }
}

/// Sorts and merges runs that overlap or touch.
fn merge(mut runs: Vec<(i32, i32)>) -> Vec<(i32, i32)> {
    runs.sort_unstable();
    let mut out: Vec<(i32, i32)> = Vec::with_capacity(runs.len());
    for (a, b) in runs {
        match out.last_mut() {
            Some(last) if a <= last.1 => last.1 = last.1.max(b),
            _ => out.push((a, b)),
        }
    }
    out
}

/// A chart's box as a bitmap, filled span by span, then read back as runs.
struct Canvas {
    lo: [i32; 2],
    words: usize,
    rows: usize,
    bits: Vec<u64>,
}

impl Canvas {
    /// A canvas holding every cell within `grow` of `points` (non-finite points ignored).
    fn around(points: impl Iterator<Item = [f64; 2]>, grow: f64) -> Option<Canvas> {
        let (mut lo, mut hi) = ([i32::MAX; 2], [i32::MIN; 2]);
        for p in points.filter(|p| p[0].is_finite() && p[1].is_finite()) {
            for k in 0..2 {
                lo[k] = lo[k].min(floor(p[k] - grow) - 1);
                hi[k] = hi[k].max(floor(p[k] + grow) + 1);
            }
        }
        if lo[0] > hi[0] {
            return None;
        }
        let words = ((hi[0] - lo[0] + 1) as usize).div_ceil(64);
        let rows = (hi[1] - lo[1] + 1) as usize;
        Some(Canvas {
            lo,
            words,
            rows,
            bits: vec![0; words * rows],
        })
    }

    /// Sets texels `[a, b)` of row `j` (atlas-local texel indices). Inlined: it is called for
    /// every row of every outline segment, and a change elsewhere in `rasterize_polygon` once
    /// made the compiler call it instead (teapot +0.6 % instructions).
    #[inline(always)]
    fn span(&mut self, j: i32, a: i32, b: i32) {
        let r = (j - self.lo[1]) as usize;
        let row = &mut self.bits[r * self.words..(r + 1) * self.words];
        set_range(row, (a - self.lo[0]) as usize, (b - self.lo[0]) as usize);
    }

    /// Every cell within `grow` of the convex polygon `t` (a triangle, or a segment as
    /// `[a, b, b]`).
    fn cover(&mut self, t: &[[f64; 2]; 3], grow: f64) {
        if t.iter().any(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return;
        }
        let ymin = t.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min) - grow;
        let ymax = t.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max) + grow;
        for j in floor(ymin)..=floor(ymax) {
            let (y0, y1) = (j as f64 - grow, (j + 1) as f64 + grow);
            if let Some((x0, x1)) = strip_extent(t, y0, y1) {
                self.span(j, floor(x0 - grow), floor(x1 + grow) + 1);
            }
        }
    }

    /// [`Canvas::cover`] of the segment `a`–`b` (the triangle `[a, b, b]`), the same cells:
    /// each row's extent is [`segment_extent`], which compares the values `strip_extent`
    /// would, without its degenerate third edge. A footprint's outline is covered a segment
    /// at a time, so this is most of rasterising one.
    fn cover_segment(&mut self, a: [f64; 2], b: [f64; 2], grow: f64) {
        if !(a[0].is_finite() && a[1].is_finite() && b[0].is_finite() && b[1].is_finite()) {
            return;
        }
        let ymin = a[1].min(b[1]) - grow;
        let ymax = a[1].max(b[1]) + grow;
        for j in floor(ymin)..=floor(ymax) {
            let (y0, y1) = (j as f64 - grow, (j + 1) as f64 + grow);
            if let Some((x0, x1)) = segment_extent(a, b, y0, y1) {
                self.span(j, floor(x0 - grow), floor(x1 + grow) + 1);
            }
        }
    }

    fn into_runs(self) -> Runs {
        let mut out = Runs::new(self.lo[1]);
        out.starts.reserve(self.rows);
        let x0 = self.lo[0];
        for r in 0..self.rows {
            let row = &self.bits[r * self.words..(r + 1) * self.words];
            let mut start: Option<i32> = None;
            for (w, &m) in row.iter().enumerate() {
                let base = (w * 64) as i32 + x0;
                let mut bit = 0u32;
                while bit < 64 {
                    let rest = m >> bit;
                    match start {
                        None if rest == 0 => break,
                        None => {
                            bit += rest.trailing_zeros();
                            start = Some(base + bit as i32);
                        }
                        Some(s0) => {
                            let ones = rest.trailing_ones();
                            bit += ones;
                            if bit < 64 {
                                out.runs.push((s0, base + bit as i32));
                                start = None;
                            }
                        }
                    }
                }
            }
            if let Some(s0) = start {
                out.runs.push((s0, (self.words * 64) as i32 + x0));
            }
            out.starts.push(out.runs.len() as u32);
        }
        // Trim empty rows at both ends (the box has a texel of slack): the rows before the
        // first and after the last non-empty one hold no runs, so only `starts` shrinks.
        let h = out.height();
        let first = (0..h).find(|&k| !out.row(k).is_empty()).unwrap_or(h);
        let last = (0..h)
            .rev()
            .find(|&k| !out.row(k).is_empty())
            .map_or(first, |l| l + 1);
        out.starts.truncate(last + 1);
        out.starts.drain(..first);
        out.y0 += first as i32;
        out
    }
}

/// `x.floor() as i32` without the libm call (hot in rasterising).
fn floor(x: f64) -> i32 {
    let i = x as i32;
    if (i as f64) > x { i - 1 } else { i }
}

/// The conservative footprint of triangles given in texel coordinates (texel `(i, j)` is the
/// cell `[i, i+1] × [j, j+1]`), each triangle grown by `grow` texels.
pub(crate) fn rasterize(tris: impl Iterator<Item = [[f64; 2]; 3]> + Clone, grow: f64) -> Runs {
    let Some(mut canvas) = Canvas::around(tris.clone().flatten(), grow) else {
        return Runs::default();
    };
    for t in tris {
        canvas.cover(&t, grow);
    }
    canvas.into_runs()
}

/// The same footprint as [`rasterize`] gives for the triangles of a flattened chart, from its
/// boundary polygon alone (a simple polygon, since the chart is a valid disk): every cell
/// within `grow` of the boundary, plus every cell whose centre is inside. Any cell meeting the
/// chart either meets its boundary or lies inside it, so nothing is lost, and the cost is the
/// boundary's length instead of the triangle count.
pub(crate) fn rasterize_polygon(poly: &[[f64; 2]], grow: f64) -> Runs {
    rasterize_polygon_bucketing(poly, grow, BUCKET_CROSSINGS)
}

/// [`rasterize_polygon`], its crossings bucketed by row when there are more than `above`.
fn rasterize_polygon_bucketing(poly: &[[f64; 2]], grow: f64, above: usize) -> Runs {
    let Some(mut canvas) = Canvas::around(poly.iter().copied(), grow) else {
        return Runs::default();
    };
    let mut crossings: Vec<(i32, f64)> = Vec::new();
    for (i, &a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        canvas.cover_segment(a, b, grow);
        // Centre rows y = j + ½ with a ≤ y < b (half-open, so a vertex counts once).
        let (p, q) = if a[1] <= b[1] { (a, b) } else { (b, a) };
        if !(p[1].is_finite() && q[1].is_finite()) || p[1] == q[1] {
            continue;
        }
        // j from ceil(p.y − ½) up to, not including, ceil(q.y − ½).
        for j in -floor(0.5 - p[1])..-floor(0.5 - q[1]) {
            let y = j as f64 + 0.5;
            crossings.push((j, p[0] + (y - p[1]) / (q[1] - p[1]) * (q[0] - p[0])));
        }
    }
    // Crossings by row, then by x, paired in that order. A tall footprint's are bucketed by
    // row first (each row holds a few), where one sort of them all by (row, x) spent most of
    // its comparisons; a short one's are sorted at once, cheaper than the buckets.
    let (y0, rows) = (canvas.lo[1], canvas.rows);
    let mut pairs = |j: i32, xa: f64, xb: f64| {
        // Centres x = i + ½ inside [xa, xb].
        let (a, b) = (floor(xa - 0.5) + 1, floor(xb - 0.5) + 1);
        if a < b {
            canvas.span(j, a, b);
        }
    };
    if crossings.len() <= above {
        crossings.sort_unstable_by(|u, v| u.0.cmp(&v.0).then(u.1.total_cmp(&v.1)));
        for pair in crossings.chunks_exact(2) {
            pairs(pair[0].0, pair[0].1, pair[1].1);
        }
    } else {
        let row_of = |j: i32| (j - y0) as usize;
        let mut start = vec![0u32; rows + 1];
        for &(j, _) in &crossings {
            start[row_of(j) + 1] += 1;
        }
        for r in 0..rows {
            start[r + 1] += start[r];
        }
        // Each row's start advances as its crossings go in, to where the next row starts.
        let mut xs = vec![0.0f64; crossings.len()];
        for &(j, x) in &crossings {
            let at = &mut start[row_of(j)];
            xs[*at as usize] = x;
            *at += 1;
        }
        // Paired in order across rows, as the sorted list would be.
        let mut open: Option<(i32, f64)> = None;
        for r in 0..rows {
            let from = if r == 0 { 0 } else { start[r - 1] as usize };
            let row = &mut xs[from..start[r] as usize];
            row.sort_unstable_by(f64::total_cmp);
            for &x in row.iter() {
                match open.take() {
                    None => open = Some((y0 + r as i32, x)),
                    Some((j, xa)) => pairs(j, xa, x),
                }
            }
        }
    }
    canvas.into_runs()
}

/// Crossings of a footprint's outline with its rows' centre lines above which they are
/// bucketed by row instead of sorted at once (see [`rasterize_polygon`]). Measured
/// (instructions, 1 thread) against sorting all: teapot -1.8 %, stanford-bunny -1.2 %,
/// pack_8000_small_charts_1024 -0.1 %; bucketing all cost that bench +0.5 %.
const BUCKET_CROSSINGS: usize = 16;

/// Rows of `words` words each, every row made the OR of the `span` rows at and before it
/// (rows before the first count as empty), in place, by doubling spans: what stretches a
/// bitmap's set bits `span - 1` rows further along.
pub(crate) fn spread_rows(bits: &mut [u64], words: usize, span: usize) {
    let rows = bits.len() / words.max(1);
    let mut have = 1usize;
    while have < span {
        let d = have.min(span - have);
        // Descending, so each row reads the row `d` before it as it was at this span.
        for r in (d..rows).rev() {
            let (before, here) = bits.split_at_mut(r * words);
            for (m, &w) in here[..words]
                .iter_mut()
                .zip(&before[(r - d) * words..(r - d + 1) * words])
            {
                *m |= w;
            }
        }
        have += d;
    }
}

/// Sets bits `[a, b)` of a row.
pub(crate) fn set_range(row: &mut [u64], a: usize, b: usize) {
    for_range(row, a, b, |word, mask| *word |= mask);
}

/// Clears bits `[a, b)` of a row.
pub(crate) fn clear_range(row: &mut [u64], a: usize, b: usize) {
    for_range(row, a, b, |word, mask| *word &= !mask);
}

/// `op(word, mask)` on each word of `row` that bits `[a, b)` meet, with those bits as mask.
fn for_range(row: &mut [u64], a: usize, b: usize, op: impl Fn(&mut u64, u64)) {
    if a >= b {
        return;
    }
    let (wa, wb) = (a / 64, (b - 1) / 64);
    for (w, word) in row.iter_mut().enumerate().take(wb + 1).skip(wa) {
        let lo = if w == wa { a % 64 } else { 0 };
        let hi = if w == wb { (b - 1) % 64 + 1 } else { 64 };
        let mask = if hi - lo == 64 {
            !0
        } else {
            ((1u64 << (hi - lo)) - 1) << lo
        };
        op(word, mask);
    }
}

/// [`strip_extent`] of the triangle `[a, b, b]`: the ends that lie in the strip and the points
/// where a–b crosses its edges, each crossing computed from both ends as the triangle's two
/// edges a→b and b→a give it, so the extent is the same to the last bit.
fn segment_extent(a: [f64; 2], b: [f64; 2], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |x: f64| {
        lo = lo.min(x);
        hi = hi.max(x);
    };
    for p in [a, b] {
        if p[1] >= y0 && p[1] <= y1 {
            see(p[0]);
        }
    }
    if a[1] != b[1] {
        for yl in [y0, y1] {
            if (a[1] - yl) * (b[1] - yl) <= 0.0 {
                see(a[0] + (yl - a[1]) / (b[1] - a[1]) * (b[0] - a[0]));
                see(b[0] + (yl - b[1]) / (a[1] - b[1]) * (a[0] - b[0]));
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

/// The x-extent of a triangle clipped to the strip `y0 ≤ y ≤ y1`, if they meet.
pub(crate) fn strip_extent(t: &[[f64; 2]; 3], y0: f64, y1: f64) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |x: f64| {
        lo = lo.min(x);
        hi = hi.max(x);
    };
    for k in 0..3 {
        let (a, b) = (t[k], t[(k + 1) % 3]);
        if a[1] >= y0 && a[1] <= y1 {
            see(a[0]);
        }
        if a[1] != b[1] {
            for yl in [y0, y1] {
                if (a[1] - yl) * (b[1] - yl) <= 0.0 {
                    let s = (yl - a[1]) / (b[1] - a[1]);
                    see(a[0] + s * (b[0] - a[0]));
                }
            }
        }
    }
    (lo <= hi).then_some((lo, hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texels(r: &Runs) -> Vec<(i32, i32)> {
        let mut v = Vec::new();
        for (k, row) in r.rows().enumerate() {
            for &(a, b) in row {
                for x in a..b {
                    v.push((x, r.y0 + k as i32));
                }
            }
        }
        v
    }

    #[test]
    fn a_segment_covers_the_cells_its_degenerate_triangle_does() {
        // Outline segments are covered by their own routine; it must set exactly the cells
        // the triangle [a, b, b] sets, on segments that start and end on texel edges, run
        // along them, are points, or lie anywhere.
        let mut r = crate::pack::tests::rng(5);
        let mut cases: Vec<([f64; 2], [f64; 2])> = vec![
            ([1.0, 1.0], [4.0, 1.0]),
            ([2.0, 0.5], [2.0, 6.0]),
            ([3.0, 3.0], [3.0, 3.0]),
            ([0.0, 0.0], [5.0, 5.0]),
            ([1.5, 2.0], [4.0, 3.0]),
        ];
        for _ in 0..3000 {
            let q = |r: &mut dyn FnMut() -> f64| {
                let v = r() * 12.0;
                // A quarter of the coordinates on texel edges or centres.
                if r() < 0.25 {
                    (v * 2.0).round() / 2.0
                } else {
                    v
                }
            };
            cases.push(([q(&mut r), q(&mut r)], [q(&mut r), q(&mut r)]));
        }
        for (a, b) in cases {
            for grow in [0.0, GROW, 1.0] {
                let mut seg = Canvas::around([a, b].into_iter(), grow).unwrap();
                let mut tri = Canvas::around([a, b].into_iter(), grow).unwrap();
                seg.cover_segment(a, b, grow);
                tri.cover(&[a, b, b], grow);
                assert_eq!(seg.bits, tri.bits, "{a:?}-{b:?} grown by {grow}");
            }
        }
    }

    #[test]
    fn conservative_raster_covers_every_cell_a_triangle_touches() {
        let t = [[0.3, 0.2], [5.7, 1.1], [2.2, 4.9]];
        let r = rasterize(std::iter::once(t), 0.0);
        // Sample the triangle densely: every sample's cell must be in the footprint.
        let got: std::collections::HashSet<(i32, i32)> = texels(&r).into_iter().collect();
        for i in 0..=200 {
            for j in 0..=200 - i {
                let (a, b) = (i as f64 / 200.0, j as f64 / 200.0);
                let p = [
                    t[0][0] + a * (t[1][0] - t[0][0]) + b * (t[2][0] - t[0][0]),
                    t[0][1] + a * (t[1][1] - t[0][1]) + b * (t[2][1] - t[0][1]),
                ];
                let cell = (p[0].floor() as i32, p[1].floor() as i32);
                assert!(got.contains(&cell), "{p:?} in {cell:?} missing");
            }
        }
        // And it is not a bounding box: the cell at the far corner is empty.
        assert!(!got.contains(&(5, 4)));
    }

    #[test]
    fn star_footprints_short_and_tall_equal_their_triangles() {
        // Short and tall outlines, their crossings with the rows' centre lines sorted at once
        // and bucketed by row: the same cells as their triangles either way.
        let mut r = crate::pack::tests::rng(12);
        let (mut short, mut tall) = (0, 0);
        for k in 0..60 {
            let size = if k % 2 == 0 { 3.0 } else { 70.0 };
            let spikes = 5 + (r() * 40.0) as usize;
            let at = [r() * 9.0 + size * 1.5, r() * 9.0 + size * 1.5];
            let rim: Vec<[f64; 2]> = (0..spikes)
                .map(|i| {
                    let a = i as f64 / spikes as f64 * std::f64::consts::TAU;
                    let len = size * (0.2 + r());
                    [at[0] + len * a.cos(), at[1] + len * a.sin()]
                })
                .collect();
            let tris: Vec<[[f64; 2]; 3]> = (0..spikes)
                .map(|i| [at, rim[i], rim[(i + 1) % spikes]])
                .collect();
            for grow in [0.0, GROW] {
                let want = rasterize(tris.iter().copied(), grow);
                for above in [0, usize::MAX] {
                    let got = rasterize_polygon_bucketing(&rim, grow, above);
                    assert_eq!(got, want, "star {k}, grow {grow}, bucketed above {above}");
                }
                short += usize::from(want.height() <= 8);
                tall += usize::from(want.height() > 100);
            }
        }
        assert!(short >= 40 && tall >= 40, "{short} short, {tall} tall");
    }

    #[test]
    fn polygon_footprint_equals_triangle_footprint() {
        // A concave (L-shaped) polygon and a triangulation of it.
        let poly = [
            [0.3, 0.2],
            [9.6, 0.4],
            [9.1, 3.7],
            [4.2, 3.9],
            [4.1, 6.8],
            [0.5, 6.1],
        ];
        let tris = [
            [poly[0], poly[1], poly[2]],
            [poly[0], poly[2], poly[3]],
            [poly[0], poly[3], poly[5]],
            [poly[3], poly[4], poly[5]],
        ];
        for grow in [0.0, 0.5, 0.501] {
            for shift in [0.0, 0.25, 0.5, 0.77] {
                let p: Vec<[f64; 2]> = poly.iter().map(|q| [q[0] + shift, q[1] + shift]).collect();
                let t: Vec<[[f64; 2]; 3]> = tris
                    .iter()
                    .map(|t| t.map(|q| [q[0] + shift, q[1] + shift]))
                    .collect();
                assert_eq!(
                    rasterize_polygon(&p, grow),
                    rasterize(t.iter().copied(), grow),
                    "grow {grow} shift {shift}"
                );
            }
        }
    }

    #[test]
    fn dilation_is_chebyshev() {
        let r = rasterize(std::iter::once([[0.1, 0.1], [0.9, 0.1], [0.1, 0.9]]), 0.0);
        assert_eq!(texels(&r), vec![(0, 0)]);
        let d = r.dilate(2);
        assert_eq!(d.area(), 25);
        assert_eq!((d.min_x(), d.max_x(), d.y0, d.max_y()), (-2, 3, -2, 3));
    }

    /// Up to `rows` rows of sorted, apart runs: each row starts in `x.0 .. x.0 + x.1` and runs
    /// on while a draw is under `more` and the start is before `x.2`, each run up to `run.0`
    /// long with gaps up to `run.1`.
    fn random_runs(
        r: &mut impl FnMut() -> f64,
        rows: usize,
        x: (i32, i32, i32),
        run: (i32, i32),
        more: f64,
    ) -> Runs {
        let rows: Vec<Vec<(i32, i32)>> = (0..1 + (r() * rows as f64) as usize)
            .map(|_| {
                let mut row = Vec::new();
                let mut at = x.0 + (r() * x.1 as f64) as i32;
                while r() < more && at < x.2 {
                    let len = 1 + (r() * run.0 as f64) as i32;
                    row.push((at, at + len));
                    at += len + 1 + (r() * run.1 as f64) as i32;
                }
                row
            })
            .collect();
        Runs::from_rows((r() * 10.0) as i32 - 5, rows)
    }

    #[test]
    fn dilation_holds_exactly_the_texels_within_p() {
        let mut r = crate::pack::tests::rng(11);
        for case in 0..40 {
            let src = random_runs(&mut r, 12, (-70, 20, 90), (9, 30), 0.7);
            let have: std::collections::HashSet<(i32, i32)> = texels(&src).into_iter().collect();
            for p in 1..4u32 {
                let d = src.dilate(p);
                let got: std::collections::HashSet<(i32, i32)> = texels(&d).into_iter().collect();
                let q = p as i32;
                let mut want = std::collections::HashSet::new();
                for &(x, y) in &have {
                    for dy in -q..=q {
                        for dx in -q..=q {
                            want.insert((x + dx, y + dy));
                        }
                    }
                }
                assert_eq!(got, want, "case {case}, p {p}");
                // Runs stay sorted, disjoint and apart (the packer's search relies on it).
                for row in d.rows() {
                    assert!(row.windows(2).all(|w| w[0].1 < w[1].0));
                }
            }
        }
    }

    #[test]
    fn inscribed_square_is_the_largest_square_inside() {
        let mut r = crate::pack::tests::rng(5);
        for case in 0..60 {
            let f = random_runs(&mut r, 14, (-10, 6, 30), (12, 4), 0.8);
            let cells: std::collections::HashSet<(i32, i32)> = texels(&f).into_iter().collect();
            let inside = |x: i32, y: i32, s: i32| {
                (0..s).all(|dy| (0..s).all(|dx| cells.contains(&(x + dx, y + dy))))
            };
            let mut best = 0;
            for &(x, y) in &cells {
                let mut s = best + 1;
                while inside(x, y, s) {
                    best = s;
                    s += 1;
                }
            }
            match f.inscribed_square(usize::MAX) {
                None => assert_eq!(best, 0, "case {case}"),
                Some([x, y, s]) => {
                    assert_eq!(s, best, "case {case}");
                    assert!(inside(x, y, s), "case {case}: square not inside");
                }
            }
        }
    }

    #[test]
    fn blocks_are_aligned_and_cover() {
        let r = rasterize(std::iter::once([[1.1, 1.1], [6.9, 1.1], [1.1, 4.5]]), 0.0);
        let b = r.to_blocks(4);
        assert_eq!(b.y0 % 4, 0);
        assert_eq!(b.height() % 4, 0);
        let all: std::collections::HashSet<_> = texels(&b).into_iter().collect();
        assert!(texels(&r).iter().all(|t| all.contains(t)));
        assert!(b.rows().flatten().all(|&(a, e)| a % 4 == 0 && e % 4 == 0));
    }
}
