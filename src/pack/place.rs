//! One atlas page as a bitmap of taken texels, and the search for the lowest place a
//! footprint fits.
//!
//! The page stores every placed chart's footprint grown by the padding, and a new chart's own
//! footprint must miss it. The search scans rows bottom-up and, along a row, jumps past the
//! last taken texel under each run instead of stepping one texel at a time, so a crowded page
//! costs a few word operations per candidate row. On a page crowded with charts most of those
//! candidates sit in thin channels between charts; a footprint's core square ([`Squares`])
//! lets the search jump past every place the core does not fit.

use std::sync::atomic::{AtomicI32, Ordering};

use super::raster::Runs;

/// The first set bit of `row` (of its complement, with `flip`) at or after `p`, or `n`.
fn first_bit(row: &[u64], p: usize, flip: bool, n: i32) -> i32 {
    let word = |w: usize| if flip { !row[w] } else { row[w] };
    let mut w = p / 64;
    let mut m = word(w) & (!0u64 << (p % 64));
    loop {
        if m != 0 {
            return ((w * 64) as i32 + m.trailing_zeros() as i32).min(n);
        }
        w += 1;
        if w >= row.len() {
            return n;
        }
        m = word(w);
    }
}

/// The highest set bit of `bits` in `[lo, hi)`.
fn highest_bit_in(bits: &[u64], lo: usize, hi: usize) -> Option<usize> {
    if lo >= hi {
        return None;
    }
    let (wl, wh) = (lo / 64, (hi - 1) / 64);
    for w in (wl..=wh).rev() {
        let mut m = bits[w];
        if w == wh && (hi - 1) % 64 < 63 {
            m &= (1u64 << ((hi - 1) % 64 + 1)) - 1;
        }
        if w == wl {
            m &= !0u64 << (lo % 64);
        }
        if m != 0 {
            return Some(w * 64 + 63 - m.leading_zeros() as usize);
        }
    }
    None
}

/// The lowest bit in `[lo, hi)` of `bits` (of its complement, with `flip`).
fn lowest_bit_in(bits: &[u64], lo: usize, hi: usize, flip: bool) -> Option<usize> {
    if lo >= hi {
        return None;
    }
    let (wl, wh) = (lo / 64, (hi - 1) / 64);
    for (w, &word) in bits.iter().enumerate().take(wh + 1).skip(wl) {
        let mut m = if flip { !word } else { word };
        if w == wl {
            m &= !0u64 << (lo % 64);
        }
        if w == wh && (hi - 1) % 64 < 63 {
            m &= (1u64 << ((hi - 1) % 64 + 1)) - 1;
        }
        if m != 0 {
            return Some(w * 64 + m.trailing_zeros() as usize);
        }
    }
    None
}

/// Words per row up to which a page scans a row's words instead of reading its summaries
/// (1024 texels: 8000 small charts at 1024² took 13 % more instructions with the summaries).
const NARROW_WORDS: usize = 16;

/// Rows of a footprint tested together against [`Page`]'s `gap_block`: of the rows a search
/// tests, most pass (cow at 1024²: 81 % of 209 M row tests were on candidate rows where every
/// row had room), and a block passes in one test.
const GAP_BLOCK: usize = 16;

/// Taken texels of one `n`×`n` page, one bit each.
#[derive(Debug)]
pub(crate) struct Page {
    n: i32,
    words: usize,
    bits: Vec<u64>,
    /// Per row, one bit per word of `bits`: set when that word has a taken texel (`occupied`),
    /// when all its 64 are taken (`full`). A search testing a run of a wide footprint (a
    /// thousand texels at 4096²) skips the words between the run's ends in one step.
    occupied: Vec<u64>,
    full: Vec<u64>,
    /// Words of `occupied` and `full` per row.
    summary_words: usize,
    /// Longest run of free texels per row: a row whose longest gap is shorter than a chart
    /// row's run cannot hold it anywhere, which rules most candidate rows out in O(1).
    gap: Vec<i32>,
    /// Per row, the least `gap` over it and the [`GAP_BLOCK`] − 1 rows above (those on the
    /// page): a block of a footprint's rows none wider than that fits there without testing
    /// each row.
    gap_block: Vec<i32>,
    /// Rows below this are completely taken.
    floor: i32,
    /// Candidate places the searches on this page have tried: what a search here costs,
    /// which decides whether cores pay (it varies with the timing of parallel searches, the
    /// places found do not).
    work: std::sync::atomic::AtomicU64,
    /// Footprints inserted.
    placed: u32,
}

impl Clone for Page {
    fn clone(&self) -> Page {
        Page {
            n: self.n,
            words: self.words,
            bits: self.bits.clone(),
            occupied: self.occupied.clone(),
            full: self.full.clone(),
            summary_words: self.summary_words,
            gap: self.gap.clone(),
            gap_block: self.gap_block.clone(),
            floor: self.floor,
            work: self.work().into(),
            placed: self.placed,
        }
    }
}

impl Page {
    /// Candidate places tried on this page so far.
    pub fn work(&self) -> u64 {
        self.work.load(Ordering::Relaxed)
    }

    /// Footprints inserted: the charts on the page.
    pub fn placed(&self) -> usize {
        self.placed as usize
    }

    /// Candidate places tried per footprint inserted (all of them before the first).
    pub fn work_per_chart(&self) -> u64 {
        self.work() / u64::from(self.placed.max(1))
    }

    pub fn new(n: u32) -> Page {
        let words = (n as usize).div_ceil(64);
        let summary_words = words.div_ceil(64);
        Page {
            n: n as i32,
            words,
            bits: vec![0; words * n as usize],
            occupied: vec![0; summary_words * n as usize],
            full: vec![0; summary_words * n as usize],
            summary_words,
            gap: vec![n as i32; n as usize],
            gap_block: vec![n as i32; n as usize],
            floor: 0,
            work: 0.into(),
            placed: 0,
        }
    }

    fn row(&self, y: i32) -> &[u64] {
        let s = y as usize * self.words;
        &self.bits[s..s + self.words]
    }

    fn summary<'s>(&self, of: &'s [u64], y: i32) -> &'s [u64] {
        let s = y as usize * self.summary_words;
        &of[s..s + self.summary_words]
    }

    /// The last taken texel in `[a, b)` of row `y` (`0 ≤ a < b ≤ n`).
    fn last_taken(&self, y: i32, a: i32, b: i32) -> Option<i32> {
        let row = self.row(y);
        let (a, b) = (a as usize, b as usize);
        let (wa, wb) = (a / 64, (b - 1) / 64);
        let last =
            |w: usize, m: u64| (m != 0).then(|| (w * 64 + 63 - m.leading_zeros() as usize) as i32);
        let top = (b - 1) % 64;
        let below_b = if top < 63 {
            (1u64 << (top + 1)) - 1
        } else {
            !0
        };
        let from_a = !0u64 << (a % 64);
        if wa == wb {
            return last(wa, row[wa] & from_a & below_b);
        }
        if self.words <= NARROW_WORDS {
            // A narrow page's row is a few words: scanning them beats the summary.
            return (wa..=wb).rev().find_map(|w| {
                let m =
                    row[w] & if w == wa { from_a } else { !0 } & if w == wb { below_b } else { !0 };
                last(w, m)
            });
        }
        last(wb, row[wb] & below_b)
            .or_else(|| {
                highest_bit_in(self.summary(&self.occupied, y), wa + 1, wb)
                    .map(|w| (w * 64 + 63 - row[w].leading_zeros() as usize) as i32)
            })
            .or_else(|| last(wa, row[wa] & from_a))
    }

    /// The first bit at or after `p` in row `y` whose value is `taken`, or `n`.
    #[inline(always)]
    fn next_bit(&self, y: i32, p: i32, taken: bool) -> i32 {
        if p >= self.n {
            return self.n;
        }
        let (row, p) = (self.row(y), p as usize);
        let word = |w: usize| if taken { row[w] } else { !row[w] };
        let w = p / 64;
        let m = word(w) & (!0u64 << (p % 64));
        let at = |w: usize, m: u64| ((w * 64) as i32 + m.trailing_zeros() as i32).min(self.n);
        if m != 0 {
            return at(w, m);
        }
        if self.words <= NARROW_WORDS {
            return first_bit(row, p, !taken, self.n);
        }
        // Most runs end in the next word; past it, the summary of words with a taken texel,
        // or with a free one (those not full).
        match row.get(w + 1).map(|_| word(w + 1)) {
            None => return self.n,
            Some(m) if m != 0 => return at(w + 1, m),
            Some(_) => {}
        }
        let summary = self.summary(if taken { &self.occupied } else { &self.full }, y);
        lowest_bit_in(summary, w + 2, self.words, !taken).map_or(self.n, |w| at(w, word(w)))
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
        let (a, b) = (a as usize, b as usize);
        super::raster::set_range(&mut self.bits[s..s + self.words], a, b);
        if self.words <= NARROW_WORDS {
            return; // its searches scan the words, not the summaries
        }
        let t = y as usize * self.summary_words;
        for w in a / 64..=(b - 1) / 64 {
            self.occupied[t + w / 64] |= 1u64 << (w % 64);
            if self.bits[s + w] == !0 {
                self.full[t + w / 64] |= 1u64 << (w % 64);
            }
        }
    }

    /// Marks `runs` placed with its local origin at `(x, y)`.
    pub fn insert(&mut self, runs: &Runs, x: i32, y: i32) {
        self.placed += 1;
        for (k, row) in runs.rows().enumerate() {
            for &(a, b) in row {
                self.take(y + runs.y0 + k as i32, x + a, x + b);
            }
        }
        let lo = (y + runs.y0).max(0);
        let hi = (y + runs.max_y()).min(self.n);
        for yy in lo..hi {
            self.gap[yy as usize] = self.longest_gap(yy);
        }
        for i in (lo - GAP_BLOCK as i32 + 1).max(0) as usize..hi as usize {
            let end = (i + GAP_BLOCK).min(self.n as usize);
            self.gap_block[i] = self.gap[i..end].iter().copied().min().unwrap_or(0);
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

    /// [`Page::find_with`] without a core.
    #[cfg(test)]
    pub fn find_below(
        &self,
        runs: &Runs,
        step: i32,
        bottom: &AtomicI32,
        after: Option<(i32, i32)>,
    ) -> Option<(i32, i32)> {
        self.find_with(runs, step, bottom, after, None)
    }

    /// [`Page::find`] among origins whose footprint bottom (`y + runs.y0`) is at most `bottom`,
    /// read as the scan goes: searches of other orientations running alongside lower it when
    /// they find a place, and a place above theirs can never win. Lowering `bottom` only cuts
    /// scans that could not have won, so the best place found over all of them is the same
    /// whatever the timing. `after`, when given, is an origin known to be taken or unfit, with
    /// every origin before it in scan order (lower, or as low and further left): the scan
    /// resumes there. With a `core` (a square inside `runs`, and where such squares are free on
    /// this page), only origins that put the core on a free square are tried: the same place,
    /// found sooner (see [`Squares`]).
    pub fn find_with(
        &self,
        runs: &Runs,
        step: i32,
        bottom: &AtomicI32,
        after: Option<(i32, i32)>,
        core: Option<Core>,
    ) -> Option<(i32, i32)> {
        let (min_x, max_x) = (runs.min_x(), runs.max_x());
        if runs.height() == 0 || max_x - min_x > self.n || runs.height() as i32 > self.n {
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
        // Each row's widest run.
        let need: Vec<i32> = runs
            .rows()
            .map(|r| r.iter().map(|&(a, b)| b - a).max().unwrap_or(0))
            .collect();
        let mut widest: Vec<(i32, i32)> = need
            .iter()
            .enumerate()
            .map(|(k, &l)| (l, k as i32))
            .filter(|&(l, _)| l > 0)
            .collect();
        widest.sort_unstable_by(|a, b| b.cmp(a));
        // Candidates test rows in the same order, widest first (a wide run is the likeliest to
        // hit a taken texel, and its conflict moves the candidate furthest), starting at the
        // row that conflicted last: neighbouring candidates usually fail on it.
        let mut hot = 0usize;
        let mut tally = Tally(&self.work, 0);
        // Resuming: rows below `after`'s are skipped, and its own row starts right of it.
        let (mut y, mut resume_x) = match after {
            Some((ax, ay)) if ay >= y_lo => (ay, Some(ax + step)),
            _ => (y_lo, None),
        };
        // Per block of GAP_BLOCK rows from the first, the widest of their runs, widest first:
        // where a block's widest run is no longer than the least gap over its page rows, all of
        // them have room; only the rows of other blocks are tested.
        // (A footprint of one block, most charts of a many-chart scene, needs no list.)
        let one_block = need.len() <= GAP_BLOCK;
        let widest_run = widest.first().map_or(0, |w| w.0);
        let mut blocks: Vec<(i32, usize)> = (0..if one_block { 0 } else { need.len() })
            .step_by(GAP_BLOCK)
            .map(|k0| {
                let widest = need[k0..(k0 + GAP_BLOCK).min(need.len())].iter().max();
                (widest.copied().unwrap_or(0), k0)
            })
            .filter(|&(l, _)| l > 0)
            .collect();
        blocks.sort_unstable_by(|a, b| b.cmp(a));
        let no_room = |base: usize| {
            if one_block {
                return self.gap_block[base] < widest_run
                    && widest.iter().any(|&(l, k)| self.gap[base + k as usize] < l);
            }
            blocks.iter().any(|&(l, k0)| {
                self.gap_block[base + k0] < l
                    && need[k0..(k0 + GAP_BLOCK).min(need.len())]
                        .iter()
                        .zip(&self.gap[base + k0..])
                        .any(|(&r, &g)| g < r)
            })
        };
        while y <= limit() {
            let base = y + runs.y0;
            let first_x = resume_x.take().map_or(x_lo, |ax| ax.max(x_lo));
            if no_room(base as usize) {
                y += step;
                continue;
            }
            let mut x = first_x;
            'cand: while x <= x_hi {
                tally.1 += 1;
                if let Some(c) = core {
                    let a = c.squares.next(y + c.y, x + c.x);
                    if a > x + c.x {
                        x = up(a - c.x);
                        continue 'cand;
                    }
                }
                for i in 0..widest.len() {
                    // (i + hot) mod len, without a division per row tested.
                    let h = if i + hot >= widest.len() {
                        i + hot - widest.len()
                    } else {
                        i + hot
                    };
                    let k = widest[h].1 as usize;
                    let yy = y + runs.y0 + k as i32;
                    for &(a, b) in runs.row(k) {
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

/// Adds the candidates a search tried to its page's work when the search ends.
struct Tally<'a>(&'a std::sync::atomic::AtomicU64, u64);

impl Drop for Tally<'_> {
    fn drop(&mut self) {
        self.0.fetch_add(self.1, Ordering::Relaxed);
    }
}

/// Where a free `side`×`side` square fits on a page: bit (x, y) set when the texels
/// `[x, x + side) × [y, y + side)` are all free.
///
/// A crowded page is mostly thin channels between charts, and the search for a chart's
/// lowest place tries every gap along them. A chart contains a square (its core, see
/// [`super::raster::Runs::inscribed_square`]), so it fits only where its core's square does:
/// the search jumps straight to those places, and finds what the full scan finds.
#[derive(Debug, Clone)]
pub(crate) struct Squares {
    side: i32,
    /// Scratch for [`Squares::insert`]'s mask of cleared anchors.
    mask: Vec<u64>,
    n: i32,
    words: usize,
    bits: Vec<u64>,
}

/// Clears each bit x of `row` whose bit x + k is clear (bits past the row count as clear).
/// Words are read before they are written, lowest first, so each reads the row as it was.
fn and_shifted_down(row: &mut [u64], k: usize) {
    let (wk, bk) = (k / 64, k % 64);
    let n = row.len();
    for w in 0..n {
        let lo = if w + wk < n { row[w + wk] } else { 0 };
        row[w] &= if bk == 0 {
            lo
        } else {
            let hi = if w + wk + 1 < n { row[w + wk + 1] } else { 0 };
            (lo >> bk) | (hi << (64 - bk))
        };
    }
}

impl Squares {
    /// The squares of `side` on `page` as it is.
    pub fn new(page: &Page, side: i32) -> Squares {
        let (n, words) = (page.n, page.words);
        let tail = n as usize % 64;
        let side_len = side.max(1) as usize;
        // Free texels, then the anchors of free runs of `side` per row (AND of shifts,
        // doubling the span), then of `side` such rows (the same over rows), in place.
        let mut bits: Vec<u64> = page.bits.iter().map(|&m| !m).collect();
        for (row, &gap) in bits.chunks_exact_mut(words).zip(&page.gap) {
            if gap < side {
                // No free run of `side` in the row: no anchor.
                row.fill(0);
                continue;
            }
            if tail != 0 {
                row[words - 1] &= (1u64 << tail) - 1;
            }
            let mut span = 1usize;
            while span < side_len {
                let k = span.min(side_len - span);
                and_shifted_down(row, k);
                span += k;
            }
        }
        let mut span = 1usize;
        while span < side_len {
            let k = span.min(side_len - span);
            // Ascending, so each row reads the row `k` above it as it was at this span.
            for y in 0..n as usize {
                let (here, above) = bits.split_at_mut((y + 1) * words);
                let row = &mut here[y * words..];
                match above.get((k - 1) * words..k * words) {
                    Some(up) => row.iter_mut().zip(up).for_each(|(a, &b)| *a &= b),
                    None => row.fill(0),
                }
            }
            span += k;
        }
        Squares {
            side,
            mask: Vec::new(),
            n,
            words,
            bits,
        }
    }

    /// Takes the squares `runs` placed at `(x, y)` now meets: the anchors within `side - 1`
    /// texels left of or below one of its texels. Done on a bitmap of the footprint's box:
    /// each row widened leftwards, then each anchor row the OR of the `side` rows from it up.
    pub fn insert(&mut self, runs: &Runs, x: i32, y: i32) {
        let s = self.side;
        let (lo, hi) = (runs.min_x(), runs.max_x());
        if lo >= hi {
            return;
        }
        // Mask columns: page column x + lo - s + 1 + i for bit i.
        let x0 = x + lo - s + 1;
        let width = (hi - lo + s - 1) as usize;
        let mw = width.div_ceil(64);
        let h = runs.height();
        let rows = h + s as usize - 1;
        let mut mask = std::mem::take(&mut self.mask);
        mask.clear();
        mask.resize(mw * rows, 0);
        // Row r of `mask` is anchor row y + runs.y0 - s + 1 + r; footprint row k widened
        // leftwards lands on rows k ..= k + s - 1.
        for (k, row) in runs.rows().enumerate() {
            for &(a, b) in row {
                let at = &mut mask[k * mw..(k + 1) * mw];
                super::raster::set_range(at, (a - lo) as usize, (b - lo + s - 1) as usize);
            }
        }
        super::raster::spread_rows(&mut mask, mw, s as usize);
        let ay0 = y + runs.y0 - s + 1;
        for r in 0..h + s as usize - 1 {
            let ay = ay0 + r as i32;
            if ay < 0 || ay >= self.n {
                continue;
            }
            let row = &mut self.bits[ay as usize * self.words..(ay as usize + 1) * self.words];
            let m = &mask[r * mw..(r + 1) * mw];
            // Clear page bits x0 + i where mask bit i is set.
            for (wi, &word) in m.iter().enumerate() {
                let mut word = word;
                while word != 0 {
                    let t = word.trailing_zeros() as i32;
                    let run = (word >> t).trailing_ones() as i32;
                    let a = x0 + (wi as i32) * 64 + t;
                    let (a, b) = (a.max(0), (a + run).min(self.n));
                    if a < b {
                        super::raster::clear_range(row, a as usize, b as usize);
                    }
                    word = if t + run >= 64 {
                        0
                    } else {
                        word & (!0u64 << (t + run))
                    };
                }
            }
        }
        self.mask = mask;
    }

    /// The first anchor at or after column `x` in row `y` (`n` when none, or `y` is off the page).
    fn next(&self, y: i32, x: i32) -> i32 {
        if y < 0 || y >= self.n || x >= self.n {
            return self.n;
        }
        let r = &self.bits[y as usize * self.words..(y as usize + 1) * self.words];
        first_bit(r, x.max(0) as usize, false, self.n)
    }
}

/// A footprint's core for the search: its square's anchor in the footprint's frame, and
/// where such squares fit on the page.
#[derive(Clone, Copy)]
pub(crate) struct Core<'a> {
    pub x: i32,
    pub y: i32,
    pub squares: &'a Squares,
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
            let block = Runs::from_rows(0, vec![vec![(0, w)]; h as usize]);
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

    /// Whether texel `x` of row `y` is taken, read from the bits alone (what the page's
    /// summaries and gaps are checked against).
    fn taken_texel(page: &Page, y: i32, x: i32) -> bool {
        page.row(y)[x as usize / 64] >> (x % 64) & 1 == 1
    }

    /// A page of `n`² with `k` random blocks, and the blocks.
    fn cluttered(n: u32, k: usize, seed: u64) -> (Page, Vec<(Runs, i32, i32)>) {
        let mut page = Page::new(n);
        let mut r = crate::pack::tests::rng(seed);
        let mut blocks = Vec::new();
        for _ in 0..k {
            let (w, h) = (1 + (r() * 6.0) as i32, 1 + (r() * 6.0) as i32);
            let (x, y) = (
                (r() * (n as i32 - w) as f64) as i32,
                (r() * (n as i32 - h) as f64) as i32,
            );
            let block = Runs::from_rows(0, vec![vec![(0, w)]; h as usize]);
            page.insert(&block, x, y);
            blocks.push((block, x, y));
        }
        (page, blocks)
    }

    #[test]
    fn row_gaps_and_block_gaps_stay_exact_as_the_page_fills() {
        // Inserts update the gaps of the rows they touch and of the blocks over those rows;
        // after every insert, each must still be what reading the page gives.
        let n = 150;
        let (_, blocks) = cluttered(n, 700, 8);
        let mut page = Page::new(n);
        let tall = Runs::from_rows(0, vec![vec![(0, 3)]; 40]);
        let mut r = crate::pack::tests::rng(9);
        for (i, (b, x, y)) in blocks.iter().enumerate() {
            page.insert(b, *x, *y);
            if i % 50 == 0 {
                // Footprints taller than a block, and one reaching past the page's top.
                let at = (r() * (n - 3) as f64) as i32;
                page.insert(&tall, at, (r() * n as f64) as i32 - 20);
            }
            for y in 0..n as i32 {
                let (mut best, mut cur) = (0, 0);
                for t in 0..n as i32 {
                    let free = !taken_texel(&page, y, t);
                    cur = if free { cur + 1 } else { 0 };
                    best = best.max(cur);
                }
                assert_eq!(page.gap[y as usize], best, "insert {i}, row {y}");
            }
            for k in 0..n as usize {
                let least = page.gap[k..(k + GAP_BLOCK).min(n as usize)].iter().min();
                assert_eq!(Some(&page.gap_block[k]), least, "insert {i}, block at {k}");
            }
        }
    }

    #[test]
    fn squares_are_where_free_squares_fit_as_charts_go_in() {
        let n = 70;
        let (_, blocks) = cluttered(n, 60, 3);
        let mut page = Page::new(n);
        let mut squares: Vec<Squares> = [1, 4, 7].iter().map(|&s| Squares::new(&page, s)).collect();
        for (i, (b, x, y)) in blocks.iter().enumerate() {
            page.insert(b, *x, *y);
            for q in &mut squares {
                q.insert(b, *x, *y);
            }
            if i % 10 != 9 {
                continue;
            }
            for q in &squares {
                let fresh = Squares::new(&page, q.side);
                assert_eq!(q.bits, fresh.bits, "side {} after {} blocks", q.side, i + 1);
                for ay in 0..n as i32 {
                    for ax in 0..n as i32 {
                        let free = ax + q.side <= n as i32
                            && ay + q.side <= n as i32
                            && (ay..ay + q.side)
                                .all(|yy| page.last_taken(yy, ax, ax + q.side).is_none());
                        assert_eq!(
                            q.next(ay, ax) == ax,
                            free,
                            "side {} at ({ax}, {ay})",
                            q.side
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn a_search_with_a_core_finds_what_the_full_scan_finds() {
        // Irregular footprints into a cluttered page, each placed where the full scan puts
        // it: the search through its core's squares must land on the same place every time.
        let (mut page, _) = cluttered(96, 120, 9);
        let mut r = crate::pack::tests::rng(21);
        let mut squares: crate::hash::FastMap<i32, Squares> = Default::default();
        let mut placed = 0;
        for _ in 0..80 {
            let s = 2.0 + r() * 9.0;
            let t = [
                [[0.01, 0.01], [s, 0.01], [s, s * r()]],
                [[0.01, 0.01], [s * r(), s], [0.01, s * r()]],
            ];
            let f = rasterize(t.into_iter(), 0.0);
            let Some([cx, cy, side]) = f.inscribed_square(usize::MAX) else {
                continue;
            };
            let q = squares
                .entry(side)
                .or_insert_with(|| Squares::new(&page, side));
            let core = Core {
                x: cx,
                y: cy,
                squares: q,
            };
            let full = page.find(&f, 1);
            let with = page.find_with(&f, 1, &AtomicI32::new(i32::MAX), None, Some(core));
            assert_eq!(with, full);
            let Some((x, y)) = full else { continue };
            let store = f.dilate(1);
            page.insert(&store, x, y);
            for q in squares.values_mut() {
                q.insert(&store, x, y);
            }
            placed += 1;
        }
        assert!(placed > 20, "{placed}");
    }

    #[test]
    fn row_queries_agree_with_reading_each_texel() {
        // Wide enough for two summary words per row (66 words), with runs that fill whole
        // words, end mid-word and cross word ends: the summaries must answer as the bits do.
        let n = 4200;
        let mut page = Page::new(n);
        let mut r = crate::pack::tests::rng(11);
        let rows = 6;
        for _ in 0..120 {
            let w = 1 + (r() * 700.0) as i32;
            let x = (r() * (n as i32 - w) as f64) as i32;
            let y = (r() * rows as f64) as i32;
            page.insert(&Runs::from_rows(0, vec![vec![(0, w)]]), x, y);
        }
        let taken = |y: i32, x: i32| taken_texel(&page, y, x);
        let mut full_words = 0;
        for y in 0..rows {
            full_words += page.row(y).iter().filter(|&&m| m == !0).count();
            for _ in 0..400 {
                let a = (r() * n as f64) as i32;
                let b = (a + 1 + (r() * 2000.0) as i32).min(n as i32);
                let want = (a..b).rev().find(|&x| taken(y, x));
                assert_eq!(page.last_taken(y, a, b), want, "row {y} [{a}, {b})");
                for t in [true, false] {
                    let want = (a..n as i32)
                        .find(|&x| taken(y, x) == t)
                        .unwrap_or(n as i32);
                    assert_eq!(page.next_bit(y, a, t), want, "row {y} from {a}, taken {t}");
                }
            }
        }
        assert!(full_words > 50, "{full_words}");
    }

    #[test]
    fn footprints_of_any_height_land_where_a_brute_force_scan_puts_them() {
        // The row test goes a block of GAP_BLOCK rows at a time (it only decides which rows are
        // tested one by one, the texels decide the place): footprints of one row to several
        // blocks, with a ragged last block and some rows far wider than others, on a page that
        // fills up, must each land on the lowest, then leftmost, free place.
        let n = 200;
        let (mut page, _) = cluttered(n as u32, 900, 21);
        let mut r = crate::pack::tests::rng(4);
        let fits = |page: &Page, f: &Runs, x: i32, y: i32| {
            f.rows().enumerate().all(|(k, row)| {
                let yy = y + f.y0 + k as i32;
                row.iter().all(|&(a, b)| {
                    (0..n).contains(&yy)
                        && x + a >= 0
                        && x + b <= n
                        && (x + a..x + b).all(|t| !taken_texel(page, yy, t))
                })
            })
        };
        let (mut placed, mut tallest) = (0, 0);
        for i in 0..50 {
            let (w, h) = (2.0 + r() * 25.0, 1.0 + (i % 5) as f64 * 25.0 + r() * 25.0);
            let t = [
                [[0.01, 0.01], [w, 0.01], [w * r(), h]],
                [[0.01, 0.01], [w * r(), h * r()], [0.01, h]],
            ];
            let f = rasterize(t.into_iter(), 0.0);
            let brute = (-f.y0..n)
                .flat_map(|y| (-f.min_x()..n).map(move |x| (x, y)))
                .find(|&(x, y)| fits(&page, &f, x, y));
            assert_eq!(
                page.find(&f, 1),
                brute,
                "footprint {i}, {} rows",
                f.height()
            );
            let Some((x, y)) = brute else { continue };
            page.insert(&f.dilate(1), x, y);
            placed += 1;
            tallest = tallest.max(f.height());
        }
        assert!(
            placed > 10 && tallest > 3 * GAP_BLOCK,
            "{placed}, {tallest}"
        );
    }

    #[test]
    fn full_page_refuses() {
        let mut page = Page::new(8);
        let all = Runs::from_rows(0, vec![vec![(0, 8)]; 8]);
        assert_eq!(page.find(&all, 1), Some((0, 0)));
        page.insert(&all, 0, 0);
        assert_eq!(page.find(&all, 1), None);
        let one = Runs::from_rows(0, vec![vec![(0, 1)]]);
        assert_eq!(page.find(&one, 1), None);
    }
}
