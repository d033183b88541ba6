//! One atlas page as a bitmap of taken texels, and the search for the lowest place a
//! footprint fits.
//!
//! The page stores every placed chart's footprint grown by the padding, and a new chart's own
//! footprint must miss it. The search scans rows bottom-up and, along a row, jumps past the
//! last taken texel under each run instead of stepping one texel at a time, so a crowded page
//! costs a few word operations per candidate row.

use std::sync::atomic::{AtomicI32, Ordering};

use super::raster::Runs;

/// Taken texels of one `n`×`n` page, one bit each.
#[derive(Debug, Clone)]
pub(crate) struct Page {
    n: i32,
    words: usize,
    bits: Vec<u64>,
    /// Longest run of free texels per row: a row whose longest gap is shorter than a chart
    /// row's run cannot hold it anywhere, which rules most candidate rows out in O(1).
    gap: Vec<i32>,
    /// Rows below this are completely taken.
    floor: i32,
}

impl Page {
    pub fn new(n: u32) -> Page {
        let words = (n as usize).div_ceil(64);
        Page {
            n: n as i32,
            words,
            bits: vec![0; words * n as usize],
            gap: vec![n as i32; n as usize],
            floor: 0,
        }
    }

    fn row(&self, y: i32) -> &[u64] {
        let s = y as usize * self.words;
        &self.bits[s..s + self.words]
    }

    /// The last taken texel in `[a, b)` of row `y` (`0 ≤ a < b ≤ n`).
    fn last_taken(&self, y: i32, a: i32, b: i32) -> Option<i32> {
        let row = self.row(y);
        let (a, b) = (a as usize, b as usize);
        let (wa, wb) = (a / 64, (b - 1) / 64);
        for w in (wa..=wb).rev() {
            let mut m = row[w];
            if w == wa {
                m &= !0u64 << (a % 64);
            }
            if w == wb {
                let top = (b - 1) % 64;
                if top < 63 {
                    m &= (1u64 << (top + 1)) - 1;
                }
            }
            if m != 0 {
                return Some((w * 64 + 63 - m.leading_zeros() as usize) as i32);
            }
        }
        None
    }

    /// The first bit at or after `p` in row `y` whose value is `taken`, or `n`.
    fn next_bit(&self, y: i32, p: i32, taken: bool) -> i32 {
        if p >= self.n {
            return self.n;
        }
        let row = self.row(y);
        let mut w = p as usize / 64;
        let mut m = if taken { row[w] } else { !row[w] } & (!0u64 << (p % 64));
        loop {
            if m != 0 {
                return ((w * 64) as i32 + m.trailing_zeros() as i32).min(self.n);
            }
            w += 1;
            if w >= self.words {
                return self.n;
            }
            m = if taken { row[w] } else { !row[w] };
        }
    }

    /// Start of the first run of at least `len` free texels at or after `p` in row `y`.
    fn next_gap(&self, y: i32, mut p: i32, len: i32) -> Option<i32> {
        while p < self.n {
            let f = self.next_bit(y, p, false);
            if f >= self.n {
                return None;
            }
            let t = self.next_bit(y, f, true);
            if t - f >= len {
                return Some(f);
            }
            p = t;
        }
        None
    }

    fn take(&mut self, y: i32, a: i32, b: i32) {
        let (a, b) = (a.max(0), b.min(self.n));
        if y < 0 || y >= self.n || a >= b {
            return;
        }
        let s = y as usize * self.words;
        for x in a as usize..b as usize {
            self.bits[s + x / 64] |= 1u64 << (x % 64);
        }
    }

    /// Marks `runs` placed with its local origin at `(x, y)`.
    pub fn insert(&mut self, runs: &Runs, x: i32, y: i32) {
        for (k, row) in runs.rows.iter().enumerate() {
            for &(a, b) in row {
                self.take(y + runs.y0 + k as i32, x + a, x + b);
            }
        }
        let lo = (y + runs.y0).max(0);
        let hi = (y + runs.max_y()).min(self.n);
        for yy in lo..hi {
            self.gap[yy as usize] = self.longest_gap(yy);
        }
        while self.floor < self.n && self.gap[self.floor as usize] == 0 {
            self.floor += 1;
        }
    }

    fn longest_gap(&self, y: i32) -> i32 {
        let tail = self.n as u32 % 64;
        let (mut best, mut cur) = (0u32, 0u32);
        for (w, &m) in self.row(y).iter().enumerate() {
            let bits = if w + 1 == self.words && tail != 0 {
                tail
            } else {
                64
            };
            let free = !m & if bits == 64 { !0 } else { (1u64 << bits) - 1 };
            let mut pos = 0;
            while pos < bits {
                let rest = free >> pos;
                if rest == 0 {
                    best = best.max(cur);
                    cur = 0;
                    break;
                }
                let taken = rest.trailing_zeros();
                if taken > 0 {
                    best = best.max(cur);
                    cur = 0;
                    pos += taken;
                    continue;
                }
                let run = rest.trailing_ones().min(bits - pos);
                cur += run;
                pos += run;
            }
        }
        best.max(cur) as i32
    }

    /// The lowest, then leftmost, origin (multiples of `step`) at which `runs` lies inside the
    /// page and misses every taken texel.
    #[cfg(test)]
    pub fn find(&self, runs: &Runs, step: i32) -> Option<(i32, i32)> {
        self.find_below(runs, step, &AtomicI32::new(i32::MAX), None)
    }

    /// [`Page::find`] among origins whose footprint bottom (`y + runs.y0`) is at most `bottom`,
    /// read as the scan goes: searches of other orientations running alongside lower it when
    /// they find a place, and a place above theirs can never win. Lowering `bottom` only cuts
    /// scans that could not have won, so the best place found over all of them is the same
    /// whatever the timing. `after`, when given, is an origin known to be taken or unfit, with
    /// every origin before it in scan order (lower, or as low and further left): the scan
    /// resumes there.
    pub fn find_below(
        &self,
        runs: &Runs,
        step: i32,
        bottom: &AtomicI32,
        after: Option<(i32, i32)>,
    ) -> Option<(i32, i32)> {
        let (min_x, max_x) = (runs.min_x(), runs.max_x());
        if runs.rows.is_empty() || max_x - min_x > self.n || runs.rows.len() as i32 > self.n {
            return None;
        }
        let up =
            |v: i32| v.div_euclid(step) * step + if v.rem_euclid(step) == 0 { 0 } else { step };
        // Origins keeping the footprint inside: x + min_x ≥ 0, x + max_x ≤ n, same for y.
        let (x_lo, x_hi) = (up(-min_x), self.n - max_x);
        let y_lo = up((self.floor - runs.y0).max(-runs.y0));
        let y_hi = self.n - runs.max_y();
        let limit = || y_hi.min(bottom.load(Ordering::Relaxed).saturating_sub(runs.y0));
        // Chart rows by their longest run, longest first: the cheap gap test fails fastest there.
        let mut widest: Vec<(i32, i32)> = runs
            .rows
            .iter()
            .enumerate()
            .map(|(k, r)| (r.iter().map(|&(a, b)| b - a).max().unwrap_or(0), k as i32))
            .filter(|&(l, _)| l > 0)
            .collect();
        widest.sort_unstable_by(|a, b| b.cmp(a));
        // Candidates test rows in the same order, widest first (a wide run is the likeliest to
        // hit a taken texel, and its conflict moves the candidate furthest), starting at the
        // row that conflicted last: neighbouring candidates usually fail on it.
        let mut hot = 0usize;
        // Resuming: rows below `after`'s are skipped, and its own row starts right of it.
        let (mut y, mut resume_x) = match after {
            Some((ax, ay)) if ay >= y_lo => (ay, Some(ax + step)),
            _ => (y_lo, None),
        };
        while y <= limit() {
            let base = y + runs.y0;
            let first_x = resume_x.take().map_or(x_lo, |ax| ax.max(x_lo));
            if widest
                .iter()
                .any(|&(l, k)| self.gap[(base + k) as usize] < l)
            {
                y += step;
                continue;
            }
            let mut x = first_x;
            'cand: while x <= x_hi {
                for i in 0..widest.len() {
                    let h = (i + hot) % widest.len();
                    let k = widest[h].1 as usize;
                    let yy = y + runs.y0 + k as i32;
                    for &(a, b) in &runs.rows[k] {
                        if let Some(c) = self.last_taken(yy, x + a, x + b) {
                            hot = h;
                            // Next place this run fits in its own row; none: next y.
                            match self.next_gap(yy, c + 1, b - a) {
                                Some(g) => x = up(g - a),
                                None => break 'cand,
                            }
                            continue 'cand;
                        }
                    }
                }
                return Some((x, y));
            }
            y += step;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::super::raster::rasterize;
    use super::*;

    #[test]
    fn footprints_nest_into_concavities() {
        // An L-shaped chart leaves a square notch; a small square must go into it, not above.
        let l = [
            [[0.0, 0.0], [10.0, 0.0], [10.0, 4.0]],
            [[0.0, 0.0], [10.0, 4.0], [0.0, 4.0]],
            [[0.0, 4.0], [4.0, 4.0], [4.0, 10.0]],
            [[0.0, 4.0], [4.0, 10.0], [0.0, 10.0]],
        ];
        let big = rasterize(l.iter().map(|t| t.map(|p| [p[0] + 0.01, p[1] + 0.01])), 0.0);
        let mut page = Page::new(12);
        page.insert(&big, 0, 0);
        let small = rasterize(
            [
                [[0.01, 0.01], [3.9, 0.01], [3.9, 3.9]],
                [[0.01, 0.01], [3.9, 3.9], [0.01, 3.9]],
            ]
            .into_iter(),
            0.0,
        );
        // The L takes columns 0..11 of rows 0..5 and columns 0..5 above: the only place left
        // is the notch (a bounding-box packer would put the square above the L, at row 11).
        assert_eq!(page.find(&small, 1), Some((5, 5)));
        page.insert(&small, 5, 5);
        assert_eq!(page.find(&small, 1), None);
    }

    #[test]
    fn block_step_keeps_origins_aligned() {
        let mut page = Page::new(64);
        let sq = rasterize(std::iter::once([[0.0, 0.0], [5.5, 0.0], [0.0, 5.5]]), 0.0).to_blocks(4);
        let mut seen = Vec::new();
        for _ in 0..10 {
            let (x, y) = page.find(&sq, 4).unwrap();
            assert!(x % 4 == 0 && y % 4 == 0);
            page.insert(&sq, x, y);
            seen.push((x, y));
        }
        seen.sort();
        seen.dedup();
        assert_eq!(seen.len(), 10);
    }

    #[test]
    fn resuming_after_the_last_place_of_a_footprint_finds_what_a_full_scan_finds() {
        // A cluttered page (irregular blocks), then one footprint placed over and over: each
        // search resumed after the previous place must land where a scan from the floor does.
        let mut page = Page::new(48);
        let mut r = crate::pack::tests::rng(7);
        for _ in 0..40 {
            let (x, y) = ((r() * 44.0) as i32, (r() * 44.0) as i32);
            let (w, h) = (1 + (r() * 4.0) as i32, 1 + (r() * 4.0) as i32);
            let block = Runs {
                y0: 0,
                rows: vec![vec![(0, w)]; h as usize],
            };
            page.insert(&block, x.min(48 - w), y.min(48 - h));
        }
        let l = rasterize(
            [
                [[0.01, 0.01], [2.9, 0.01], [2.9, 1.9]],
                [[0.01, 0.01], [2.9, 1.9], [0.01, 1.9]],
                [[0.01, 1.9], [1.2, 1.9], [0.01, 3.9]],
            ]
            .into_iter(),
            0.0,
        );
        let mut last = None;
        let mut placed = 0;
        while let Some(full) = page.find(&l, 1) {
            let resumed = page.find_below(&l, 1, &AtomicI32::new(i32::MAX), last);
            assert_eq!(resumed, Some(full), "after {last:?}");
            page.insert(&l.dilate(1), full.0, full.1);
            last = Some(full);
            placed += 1;
        }
        assert!(placed > 5, "{placed}");
        assert_eq!(
            page.find_below(&l, 1, &AtomicI32::new(i32::MAX), last),
            None
        );
    }

    #[test]
    fn full_page_refuses() {
        let mut page = Page::new(8);
        let all = Runs {
            y0: 0,
            rows: vec![vec![(0, 8)]; 8],
        };
        assert_eq!(page.find(&all, 1), Some((0, 0)));
        page.insert(&all, 0, 0);
        assert_eq!(page.find(&all, 1), None);
        let one = Runs {
            y0: 0,
            rows: vec![vec![(0, 1)]],
        };
        assert_eq!(page.find(&one, 1), None);
    }
}
