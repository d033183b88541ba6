//! Packing: flattened charts into square atlas pages at one texel density, padding guaranteed.
//!
//! Every chart is rasterised at atlas resolution into a conservative footprint ([`raster`]),
//! so charts nest into each other's concavities instead of sitting in bounding boxes. Charts
//! go in largest first, each at the lowest free place of the page ([`place`]) over a few
//! orientations (quarter turns of its minimum-area rectangle by default); the page stores each
//! placed footprint grown by the padding, so two charts are always at least `padding` empty
//! texels apart. All charts share one scale (flattening already gave every chart its 3D area,
//! so texel density is uniform), times the chart's own multiplier where the config weights
//! materials ([`PackConfig::material_density`]); by default it is the largest at which
//! everything fits one page, found by bisection, or a fixed `texels_per_unit` that fills as
//! many pages as needed.

mod place;
pub(crate) mod raster;
mod rounding;

pub use rounding::round_to_f32;

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::hash::FastMap;
use place::{Core, Page, Squares};
use raster::{GROW, Runs};

/// How charts may be turned before placing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Rotate {
    /// As flattened.
    None,
    /// Quarter turns of the flattened chart.
    Quarter,
    /// Quarter turns of the chart's minimum-area bounding rectangle: any-angle pre-rotation,
    /// then the best of four; a chart none of them finds room for tries 28 finer turns
    /// ([`RESCUE_TURNS`]) before the packing gives up on it. (Eighth turns for every chart
    /// measured below quarter turns with the bottom-left search, at twice the time.)
    Any,
}

/// `[pack]` settings.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PackConfig {
    /// Atlas side in texels (the atlas is square).
    pub resolution: u32,
    /// Empty texels kept between charts.
    pub padding: u32,
    /// Orientations tried per chart.
    pub rotate: Rotate,
    /// Fixed texel density (texels per model unit) instead of the largest that fits one page;
    /// charts then fill up to `max_atlases` pages.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texels_per_unit: Option<f64>,
    /// Pages a fixed `texels_per_unit` may fill; written as UDIM-style tiles, page k at
    /// u ∈ [k, k+1].
    pub max_atlases: u32,
    /// Align charts to 4×4 texel blocks, none shared by two charts (BCn compression).
    pub block_align: bool,
    /// Packings tried above the largest scale the search found, each placing the chart the
    /// last one failed on earlier in the order.
    pub attempts: u32,
    /// Charts the pipeline tries cutting in two for a denser atlas (those whose straight cut
    /// saves the most convex-hull area; each kept only when the pieces pack denser). 0 turns
    /// it off.
    pub halve_charts: u32,
    /// Texel density multipliers by material name: a chart of a material listed here gets
    /// that many times the atlas's texels per unit of length (a face, a logo or a hero prop's
    /// visible side sharper than the rest, the underside coarser). Charts never cross
    /// material borders unless `[segment] material_seams` is off; one that does takes the
    /// largest multiplier among its materials.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub material_density: BTreeMap<String, f64>,
}

impl Default for PackConfig {
    fn default() -> Self {
        PackConfig {
            resolution: 1024,
            padding: 2,
            rotate: Rotate::Any,
            texels_per_unit: None,
            max_atlases: 1,
            block_align: false,
            attempts: 16,
            halve_charts: 4,
            material_density: BTreeMap::new(),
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
    /// At a fixed density, one chart is larger than a page.
    #[error(
        "chart {chart} is {width}×{height} texels at {texels_per_unit} texels per unit, larger \
         than the {resolution}² atlas"
    )]
    ChartTooLarge {
        /// The chart.
        chart: usize,
        /// Its footprint width.
        width: i32,
        /// Its footprint height.
        height: i32,
        /// The density asked for.
        texels_per_unit: f64,
        /// Atlas side.
        resolution: u32,
    },
    /// At a fixed density, the charts need more pages than allowed.
    #[error(
        "the charts need more than max_atlases = {max_atlases} pages of {resolution}² at \
         {texels_per_unit} texels per unit"
    )]
    TooManyAtlases {
        /// The limit.
        max_atlases: u32,
        /// The density asked for.
        texels_per_unit: f64,
        /// Atlas side.
        resolution: u32,
    },
    /// A resolution of zero.
    #[error("resolution must be at least 1")]
    ZeroResolution,
    /// A chart's density multiplier is not a positive number.
    #[error("chart {chart} has texel density multiplier {density}; it must be positive")]
    BadDensity {
        /// The chart.
        chart: usize,
        /// Its multiplier.
        density: f64,
    },
}

/// One flattened chart: UVs at 3D scale and its triangles.
#[derive(Debug, Clone, Copy)]
pub struct ChartShape<'a> {
    /// Chart-local vertex positions in the plane.
    pub uv: &'a [[f64; 2]],
    /// Triangles over `uv`.
    pub faces: &'a [[u32; 3]],
    /// The boundary loop over `uv` (a valid chart's is a simple polygon, which is all the
    /// packer rasterises).
    pub boundary: &'a [u32],
    /// The chart's texel density as a multiple of the atlas's (1 for uniform density; see
    /// [`PackConfig::material_density`]).
    pub density: f64,
}

/// Where each chart went.
#[derive(Debug, Clone, PartialEq)]
pub struct Atlas {
    /// Final UVs per chart-local vertex, in [0, 1]² of the chart's page.
    pub uv: Vec<Vec<[f64; 2]>>,
    /// Pages used (1 unless a fixed density overflows one).
    pub pages: u32,
    /// Texels per model unit (of a chart at density multiplier 1).
    pub texels_per_unit: f64,
    /// Per chart: its page, footprint rectangle and turn.
    pub placements: Vec<Placement>,
}

impl Atlas {
    /// UVs with page k moved to u ∈ [k, k+1] (UDIM-style tiles); the same as `uv` for one page.
    pub fn tiled_uv(&self) -> Vec<Vec<[f64; 2]>> {
        self.uv
            .iter()
            .zip(&self.placements)
            .map(|(uv, p)| uv.iter().map(|t| [t[0] + p.page as f64, t[1]]).collect())
            .collect()
    }
}

/// One chart's place in the atlas.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Placement {
    /// Page index.
    pub page: u32,
    /// Lower-left texel of the chart's footprint (without padding).
    pub x: i32,
    /// Lower-left texel of the chart's footprint.
    pub y: i32,
    /// Footprint width, texels.
    pub width: i32,
    /// Footprint height, texels.
    pub height: i32,
    /// Rotation applied before placing, radians.
    pub angle: f64,
}

/// A chart at one scale and turn, ready to place.
#[derive(Clone)]
struct Oriented {
    angle: f64,
    /// Scale and the turned chart's lower-left corner, which place its vertices at
    /// chart-local texel coordinates ([`Oriented::local`]).
    scale: f64,
    lo: [f64; 2],
    /// What must land on free texels.
    test: Runs,
    /// What the page keeps taken once placed: `test` grown by the padding, made when the
    /// orientation is placed. Of a chart's 4 quarter turns (and 28 finer ones, when none of
    /// those fits) at most one is placed per packing, and growing every turn's footprint was
    /// half of its rasterising.
    store: std::sync::OnceLock<Runs>,
    /// The chart's own footprint bounds: min x, min y, max x, max y.
    bounds: [i32; 4],
    /// A square inside `test`, `[x, y, side]`: the largest for a quarter turn, found the first
    /// time one is asked for; for a finer turn, one turned from its chart's first quarter
    /// turn's (see [`finer_turns`]). Its [`Oriented::core`] lets a search try only places
    /// where it is free.
    square: std::sync::OnceLock<Option<[i32; 3]>>,
}

impl Oriented {
    /// Chart-local texel coordinates of vertex `v`: needed for the raster's outline and for
    /// the chosen orientation's final UVs, not for every orientation the search tries.
    fn local(&self, shape: &ChartShape, v: u32) -> [f64; 2] {
        texel_position(shape.uv[v as usize], self.angle, self.lo, self.scale)
    }

    /// The `store` footprint, grown by `padding` (the packing's) the first time it is asked for.
    fn store(&self, padding: u32) -> &Runs {
        self.store.get_or_init(|| self.test.dilate(padding))
    }

    /// Cells of the footprint's box.
    fn cells(&self) -> usize {
        (self.test.max_x() - self.test.min_x()).max(0) as usize * self.test.height()
    }

    fn square(&self) -> Option<[i32; 3]> {
        *self.square.get_or_init(|| {
            if self.cells() < CORE_MIN_CELLS {
                return None;
            }
            self.test.inscribed_square(CORE_CELLS)
        })
    }

    /// The square with its side rounded down to one of [`CORE_SIDES`].
    fn core(&self) -> Option<[i32; 3]> {
        let [x, y, side] = self.square()?;
        let s = CORE_SIDES.iter().copied().filter(|&s| s <= side).max()?;
        Some([x, y, s])
    }

    /// A square inside this turn's footprint from `from`'s square (another turn of its chart
    /// at the same scale), turned about its centre: the largest axis-aligned square inside the
    /// turned one, a texel smaller for the grid, and checked against the footprint (each
    /// row must hold it in one run), so it is inside whatever the rounding. Finding each
    /// turn's largest square costs a step per cell: on stanford-bunny 1.0 G instructions,
    /// more than the 0.8 G its cores saved the searches.
    fn turned_square(&self, from: &Oriented) -> Option<[i32; 3]> {
        if self.cells() < CORE_MIN_CELLS {
            return None;
        }
        let [x, y, side] = from.square()?;
        let half = side as f64 / 2.0;
        // The centre in `from`'s texels, back to the chart's UVs, then into this turn's.
        let t = [x as f64 + half - EDGE, y as f64 + half - EDGE];
        let q = [
            t[0] / from.scale + from.lo[0],
            t[1] / from.scale + from.lo[1],
        ];
        let c = texel_position(rotate(q, -from.angle), self.angle, self.lo, self.scale);
        let d = self.angle - from.angle;
        let s = (side as f64 / (d.cos().abs() + d.sin().abs())).floor() as i32 - 1;
        if s < 1 {
            return None;
        }
        let (ax, ay) = (
            (c[0] - s as f64 / 2.0).round() as i32,
            (c[1] - s as f64 / 2.0).round() as i32,
        );
        let inside = |[x, y, s]: [i32; 3]| {
            (y..y + s).all(|yy| {
                let k = yy - self.test.y0;
                k >= 0
                    && (k as usize) < self.test.height()
                    && self
                        .test
                        .row(k as usize)
                        .iter()
                        .any(|&(a, b)| a <= x && x + s <= b)
            })
        };
        let mut sq = [ax, ay, s];
        if !inside(sq) {
            return None;
        }
        // Turned, a chart's largest square is seldom much smaller: grown a texel at a time
        // (towards any corner) while it stays inside.
        'grow: loop {
            let [x, y, s] = sq;
            for (dx, dy) in [(0, 0), (-1, 0), (0, -1), (-1, -1)] {
                let wider = [x + dx, y + dy, s + 1];
                if inside(wider) {
                    sq = wider;
                    continue 'grow;
                }
            }
            break Some(sq);
        }
    }
}

/// Sides of core squares, so charts share a page's [`Squares`]. A chart whose footprint holds
/// no square of the smallest gets no core (it fits in most gaps anyway).
const CORE_SIDES: [i32; 9] = [4, 6, 8, 12, 16, 24, 32, 48, 64];

/// Footprints whose box has fewer cells than this get no core either: their searches are
/// short, and most gaps take them.
const CORE_MIN_CELLS: usize = 100;

/// Footprints whose box has fewer cells than this (but at least [`CORE_MIN_CELLS`]) start
/// squares of their core's side on a page only once it holds [`SMALL_CORE_CHARTS`] charts;
/// they use squares larger charts started at any time. On DamagedHelmet (874 charts), charts
/// of 100-400 cells made a third of the search time, and their cores cut the pack stage by
/// about 10 % (2.36-2.40 s -> 2.05-2.18 s, 7 of 7 paired runs; pack_1000_charts_2048 3.36 ->
/// 3.02 s); on pages of a few dozen charts (cow, bunny) their squares cost more to keep than
/// they save (pack stage +3-7 %), hence the count.
const SMALL_CORE_CELLS: usize = 400;

/// See [`SMALL_CORE_CELLS`].
const SMALL_CORE_CHARTS: usize = 128;

/// Footprints whose box has more cells than this get no core: finding the square costs a
/// step per cell, and such charts go in first, onto pages too empty for a core to pay.
const CORE_CELLS: usize = 1 << 16;

/// Candidate places tried per chart placed on a page (over all its turns' searches), on
/// average, from which the page's searches use cores: about 6600 on DamagedHelmet-as-OBJ
/// without them, 2000-4000 on the corpus meshes, 14 for 3000 separate quads (where keeping
/// the squares made the pack stage 20 % slower for nothing).
const CORE_WORK: u64 = 500;

/// Charts on a page from which its searches use cores: keeping a page's squares costs a
/// pass over it per side, and pays once the page is crowded.
const CORE_CHARTS: usize = 32;

/// Margin between a chart's lowest coordinate and its footprint's first texel edge.
const EDGE: f64 = 0.01;

/// A chart's UV point turned by `angle`, moved so the turned chart's corner `lo` sits at
/// [`EDGE`], and scaled to texels.
fn texel_position(p: [f64; 2], angle: f64, lo: [f64; 2], scale: f64) -> [f64; 2] {
    let q = rotate(p, angle);
    [(q[0] - lo[0]) * scale + EDGE, (q[1] - lo[1]) * scale + EDGE]
}

fn orient(shape: &ChartShape, angle: f64, scale: f64, cfg: &PackConfig) -> Oriented {
    let scale = scale * shape.density;
    let lo = shape.uv.iter().fold([f64::INFINITY; 2], |m, &p| {
        let q = rotate(p, angle);
        [m[0].min(q[0]), m[1].min(q[1])]
    });
    let at = |v: u32| texel_position(shape.uv[v as usize], angle, lo, scale);
    let raw = if shape.boundary.len() >= 3 {
        let poly: Vec<[f64; 2]> = shape.boundary.iter().map(|&v| at(v)).collect();
        raster::rasterize_polygon(&poly, GROW)
    } else {
        raster::rasterize(shape.faces.iter().map(|f| f.map(at)), GROW)
    };
    let bounds = [raw.min_x(), raw.y0, raw.max_x(), raw.max_y()];
    let store = std::sync::OnceLock::new();
    let test = if cfg.block_align {
        let b = raw.dilate(cfg.padding).to_blocks(4);
        let _ = store.set(b.clone());
        b
    } else {
        raw
    };
    Oriented {
        angle,
        scale,
        lo,
        test,
        store,
        bounds,
        square: std::sync::OnceLock::new(),
    }
}

/// Turns tried for a chart.
fn angles(shape: &ChartShape, rotate: Rotate) -> Vec<f64> {
    use std::f64::consts::FRAC_PI_2;
    match rotate {
        Rotate::None => vec![0.0],
        Rotate::Quarter => (0..4).map(|k| k as f64 * FRAC_PI_2).collect(),
        Rotate::Any => {
            let base = min_rect_angle(shape.uv);
            (0..4).map(|k| base + k as f64 * FRAC_PI_2).collect()
        }
    }
}

/// Twice the chart's area in its own units, at its density: the texels it takes at scale 1.
fn area(shape: &ChartShape) -> f64 {
    shape
        .faces
        .iter()
        .map(|f| {
            let [a, b, c] = f.map(|v| shape.uv[v as usize]);
            ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
        })
        .sum::<f64>()
        * shape.density
        * shape.density
}

/// A chart's turns are searched on one thread when all its footprints have fewer texel cells
/// than this and the page's searches have tried fewer than [`PARALLEL_WORK`] places per chart
/// so far. Measured on 8000 separate boxes (16k charts of a few dozen texels): pack stage
/// 7.1 -> 4.9 s; DamagedHelmet (874 charts, long searches on a crowded page) unchanged at
/// 1.9 s, where a rule on size alone took 2.5 s.
const PARALLEL_CELLS: usize = 1024;

/// See [`PARALLEL_CELLS`].
const PARALLEL_WORK: u64 = 64;

/// A chart placed: its orientation and origin on a page.
#[derive(Debug, Clone, Copy)]
struct Spot {
    page: usize,
    x: i32,
    y: i32,
    turn: usize,
}

/// The best place on `page` over a chart's orientations (searched in parallel): lowest bottom
/// edge, then leftmost, then the first turn (bottom-left fill). The searches share the best
/// bottom found so far, so none scans the page above a place another has found (on a crowded
/// page, most of it). Lowest bottom measured better than lowest top edge (which favours the
/// flattest turn): utilization +0.6 points on average over the corpus's meshes at 512², 1024²
/// and 2048², higher on 18 of 24, lower on 5.
fn best_spot(
    page: &Page,
    turns: &[Oriented],
    step: i32,
    tried: &FastMap<Runs, (i32, i32)>,
    squares: &FastMap<i32, Squares>,
) -> Option<(i32, i32, usize)> {
    let bottom = std::sync::atomic::AtomicI32::new(i32::MAX);
    let search = |(k, o): (usize, &Oriented)| {
        let after = tried.get(&o.test).copied();
        // Cores are used only where the page keeps squares for them (a crowded page).
        let core = (!squares.is_empty())
            .then(|| o.core())
            .flatten()
            .and_then(|[x, y, side]| {
                // The largest side kept that is no larger: a square at the same corner inside
                // the chart's.
                let squares = CORE_SIDES
                    .iter()
                    .rev()
                    .filter(|&&s| s <= side)
                    .find_map(|s| squares.get(s))?;
                Some(Core { x, y, squares })
            });
        let (x, y) = page.find_with(&o.test, step, &bottom, after, core)?;
        let b = y + o.test.y0;
        bottom.fetch_min(b, std::sync::atomic::Ordering::Relaxed);
        Some((b, x, y, k))
    };
    // The same place either way (the shared bottom only prunes places above the lowest found).
    // A small chart's searches on a page where searches are short do not pay for waking the
    // other threads, which cost a scene of 16k small charts more than the searches did.
    let best = if page.work_per_chart() < PARALLEL_WORK
        && turns.iter().all(|o| o.cells() < PARALLEL_CELLS)
    {
        turns.iter().enumerate().filter_map(search).min()
    } else {
        turns.par_iter().enumerate().filter_map(search).min()
    };
    best.map(|(_, x, y, k)| (x, y, k))
}

/// The first of `pages` from `first` on which one of `turns` fits: the page, the place and
/// the turn's index plus `offset`.
fn find_on(
    pages: &[Page],
    tried: &[FastMap<Runs, (i32, i32)>],
    squares: &[FastMap<i32, Squares>],
    first: usize,
    turns: &[Oriented],
    step: i32,
    offset: usize,
) -> Option<(usize, i32, i32, usize)> {
    (first..pages.len()).find_map(|p| {
        best_spot(&pages[p], turns, step, &tried[p], &squares[p])
            .map(|(x, y, k)| (p, x, y, offset + k))
    })
}

/// Adds to `squares` of each page from `first` those of the cores of `turns` it lacks; returns
/// which it added (page, side).
fn make_squares(
    pages: &[Page],
    squares: &mut [FastMap<i32, Squares>],
    first: usize,
    turns: &[Oriented],
) -> Vec<(usize, i32)> {
    let mut sides: Vec<i32> = turns
        .iter()
        .filter_map(|o| o.core())
        .map(|c| c[2])
        .collect();
    sides.sort_unstable();
    sides.dedup();
    let mut made = Vec::new();
    for p in first..pages.len() {
        for &side in &sides {
            if !squares[p].contains_key(&side) {
                squares[p].insert(side, Squares::new(&pages[p], side));
                made.push((p, side));
            }
        }
    }
    made
}

/// Charts rasterised together, in parallel: a packing that fails early (most of a scale
/// search's tries) rasterises only the charts it reached, not all of them.
const RASTER_CHUNK: usize = 16;

/// Places the charts (in `order`) at `scale`: into one page when `pages_max` is 1, else into
/// as many as needed up to `pages_max`. `Err(chart)` names the first chart that found no place.
fn place_all(
    shapes: &[ChartShape],
    turns: &[Vec<f64>],
    order: &[usize],
    scale: f64,
    pages_max: usize,
    cfg: &PackConfig,
) -> Result<(Vec<Oriented>, Vec<Spot>), usize> {
    let mut packer = Packer::new(shapes, turns, scale, pages_max, cfg, false);
    let layout = packer.place(order)?;
    Ok(packer.finish(layout))
}

/// What a packing has placed: its first `done` charts.
#[derive(Clone)]
struct Layout {
    done: usize,
    pages: Vec<Page>,
    /// Per page, the last place taken by each footprint. Pages only fill up, so a later chart
    /// with the same footprint (small charts often rasterise alike) fits nowhere the earlier
    /// one did not, and its search resumes from there: the same places, found sooner.
    tried: Vec<FastMap<Runs, (i32, i32)>>,
    /// Per page, where free squares of each core side fit once it holds [`CORE_CHARTS`] and
    /// its searches have grown long ([`CORE_WORK`]).
    squares: Vec<FastMap<i32, Squares>>,
    spots: Vec<Option<Spot>>,
}

/// Packings at one scale. Charts are rasterised once for all of them, and with `keep`, the
/// layouts of the last packing after its first 1, 2, 4, 8, ... charts are kept: a packing
/// whose order starts like the last one's starts from the longest of them it shares, and
/// places exactly what it would from an empty page.
struct Packer<'a> {
    shapes: &'a [ChartShape<'a>],
    turns: &'a [Vec<f64>],
    scale: f64,
    pages_max: usize,
    cfg: &'a PackConfig,
    oriented: Vec<Option<Vec<Oriented>>>,
    /// Per chart, its finer turns at this scale (see [`RESCUE_TURNS`]), made the first time
    /// its quarter turns find no place.
    finer: Vec<Option<Vec<Oriented>>>,
    keep: bool,
    order: Vec<usize>,
    saved: Vec<Layout>,
    /// Charts placed over all packings so far: the work they cost.
    placed: usize,
}

impl<'a> Packer<'a> {
    fn new(
        shapes: &'a [ChartShape<'a>],
        turns: &'a [Vec<f64>],
        scale: f64,
        pages_max: usize,
        cfg: &'a PackConfig,
        keep: bool,
    ) -> Packer<'a> {
        Packer {
            shapes,
            turns,
            scale,
            pages_max,
            cfg,
            oriented: (0..shapes.len()).map(|_| None).collect(),
            finer: (0..shapes.len()).map(|_| None).collect(),
            keep,
            order: Vec::new(),
            saved: Vec::new(),
            placed: 0,
        }
    }

    /// Places the charts in `order`; `Err(chart)` names the first that found no place.
    fn place(&mut self, order: &[usize]) -> Result<Layout, usize> {
        let cfg = self.cfg;
        let step = if cfg.block_align { 4 } else { 1 };
        let common = self
            .order
            .iter()
            .zip(order)
            .take_while(|(a, b)| a == b)
            .count();
        self.saved.retain(|l| l.done <= common);
        self.order = order.to_vec();
        let mut layout = self.saved.last().cloned().unwrap_or_else(|| Layout {
            done: 0,
            pages: vec![Page::new(cfg.resolution)],
            tried: vec![FastMap::default()],
            squares: vec![FastMap::default()],
            spots: (0..self.shapes.len()).map(|_| None).collect(),
        });
        for i in layout.done..order.len() {
            let c = order[i];
            if self.oriented[c].is_none() {
                // All orientations of the next charts at this scale (an earlier packing at
                // it may have rasterised some).
                let next: Vec<usize> = order[i..(i + RASTER_CHUNK).min(order.len())]
                    .iter()
                    .copied()
                    .filter(|&k| self.oriented[k].is_none())
                    .collect();
                let (shapes, turns, scale) = (self.shapes, self.turns, self.scale);
                let done: Vec<Vec<Oriented>> = next
                    .par_iter()
                    .map(|&k| {
                        turns[k]
                            .iter()
                            .map(|&a| orient(&shapes[k], a, scale, cfg))
                            .collect()
                    })
                    .collect();
                for (&k, o) in next.iter().zip(done) {
                    self.oriented[k] = Some(o);
                }
            }
            let mine = self.oriented[c].as_deref().unwrap_or_default();
            let Layout {
                pages,
                tried,
                squares,
                spots,
                ..
            } = &mut layout;
            for p in 0..pages.len() {
                // Cores pay where searches have grown long (a crowded page of medium charts),
                // not where thousands of small charts each find a gap at once.
                let count = pages[p].placed();
                if count < CORE_CHARTS || pages[p].work() < CORE_WORK * count as u64 {
                    continue;
                }
                let small_too = count >= SMALL_CORE_CHARTS;
                for side in mine
                    .iter()
                    .filter(|o| small_too || o.cells() >= SMALL_CORE_CELLS)
                    .filter_map(|o| o.core())
                    .map(|c| c[2])
                {
                    squares[p]
                        .entry(side)
                        .or_insert_with(|| Squares::new(&pages[p], side));
                }
            }
            // A chart no quarter turn finds room for tries finer turns before the packing
            // gives up on it (or on the page): a packing fails on one chart, mid-order, with
            // room left in pieces a slightly turned chart often fits. Only failing charts pay
            // for them, once per scale.
            let quarter = mine.len();
            let rescue = cfg.rotate == Rotate::Any && quarter == 4;
            let (shape, scale) = (&self.shapes[c], self.scale);
            let finer = &mut self.finer[c];
            // The quarter turns on the pages from `first`, then the finer turns on them.
            let mut search = |pages: &[Page],
                              tried: &[FastMap<Runs, (i32, i32)>],
                              squares: &mut [FastMap<i32, Squares>],
                              first| {
                find_on(pages, tried, squares, first, mine, step, 0).or_else(|| {
                    rescue
                        .then(|| {
                            let finer = finer
                                .get_or_insert_with(|| finer_turns(shape, &mine[0], scale, cfg));
                            // Most finer turns find no place either, and a search that finds
                            // none scans the whole page. Through their cores it tries only
                            // where a core's square is free: the same answer, sooner. Squares
                            // the page does not keep are made for this search alone, since
                            // keeping them costs an update per chart placed.
                            let made = make_squares(pages, squares, first, finer);
                            let found = find_on(pages, tried, squares, first, finer, step, quarter);
                            for (p, side) in made {
                                squares[p].remove(&side);
                            }
                            found
                        })
                        .flatten()
                })
            };
            let mut placed = search(pages, tried, squares, 0);
            if placed.is_none() && pages.len() < self.pages_max {
                pages.push(Page::new(cfg.resolution));
                tried.push(FastMap::default());
                squares.push(FastMap::default());
                placed = search(pages, tried, squares, pages.len() - 1);
            }
            let chosen = |k: usize| match k.checked_sub(quarter) {
                None => &mine[k],
                Some(f) => &finer.as_deref().unwrap_or_default()[f],
            };
            self.placed += 1;
            let (p, x, y, k) = placed.ok_or(c)?;
            let store = chosen(k).store(cfg.padding);
            pages[p].insert(store, x, y);
            for q in squares[p].values_mut() {
                q.insert(store, x, y);
            }
            tried[p].insert(chosen(k).test.clone(), (x, y));
            spots[c] = Some(Spot {
                page: p,
                x,
                y,
                turn: k,
            });
            layout.done = i + 1;
            if self.keep && layout.done.is_power_of_two() {
                self.saved.push(layout.clone());
            }
        }
        Ok(layout)
    }

    /// Takes from `rasters` the orientations of the charts it holds at this packer's scale
    /// (the same shape and density), so they are not rasterised again.
    fn reuse(&mut self, rasters: &mut Rasters) {
        if !rasters.at(self.scale, self.cfg) {
            return;
        }
        let mut by_key: FastMap<(usize, usize, u64), Vec<usize>> = FastMap::default();
        for (i, k) in rasters.charts.iter().enumerate() {
            by_key.entry(k.key()).or_default().push(i);
        }
        for (c, shape) in self.shapes.iter().enumerate() {
            let key = Kept::key_of(shape.uv, shape.faces.len());
            let Some(i) = by_key
                .get(&key)
                .and_then(|found| found.iter().copied().find(|&i| rasters.charts[i].is(shape)))
            else {
                continue;
            };
            let kept = &mut rasters.charts[i];
            self.oriented[c] = kept.quarter.take();
            self.finer[c] = kept.finer.take();
        }
    }

    /// Leaves this packer's rasters in `rasters` (see [`Packer::reuse`]), with those it holds
    /// at the same scale that this packer did not take: a chart cut for one try is whole
    /// again in the next.
    fn keep(self, rasters: &mut Rasters) {
        let mut charts = if rasters.at(self.scale, self.cfg) {
            std::mem::take(&mut rasters.charts)
        } else {
            Vec::new()
        };
        charts.retain(|k| k.quarter.is_some());
        *rasters = Rasters {
            scale: self.scale,
            padding: self.cfg.padding,
            block_align: self.cfg.block_align,
            rotate: self.cfg.rotate,
            charts,
        };
        rasters.charts.extend(
            self.shapes
                .iter()
                .zip(self.oriented.into_iter().zip(self.finer))
                .filter(|(_, (quarter, _))| quarter.is_some())
                .map(|(shape, (quarter, finer))| Kept {
                    uv: shape.uv.to_vec(),
                    faces: shape.faces.to_vec(),
                    boundary: shape.boundary.to_vec(),
                    density: shape.density,
                    quarter,
                    finer,
                }),
        );
    }

    /// Each chart's chosen orientation and place, from a layout of all of them (one that
    /// [`Packer::place`] returned).
    fn finish(self, layout: Layout) -> (Vec<Oriented>, Vec<Spot>) {
        let spots: Vec<Spot> = layout.spots.into_iter().flatten().collect();
        let chosen = self
            .oriented
            .into_iter()
            .zip(self.finer)
            .zip(&spots)
            .filter_map(|((o, finer), s)| {
                let mut o = o?;
                match s.turn.checked_sub(o.len()) {
                    None => Some(o.swap_remove(s.turn)),
                    Some(f) => finer.map(|mut t| t.swap_remove(f)),
                }
            })
            .collect();
        (chosen, spots)
    }
}

/// Charts as one packing rasterised them, at its scale, for a later packing at that scale of
/// mostly the same charts. The pipeline's cuts for packing try chart set after chart set, each
/// one chart cut in two from the last, and each first packs at the scale where the last one's
/// attempts ended ([`pack_denser`]): all but the two pieces are rasterised already, in all
/// their turns. A chart is taken only if its shape and density are the same, bit for bit, so
/// the packing places exactly what it would have after rasterising it again.
#[derive(Clone)]
pub struct Rasters {
    scale: f64,
    padding: u32,
    block_align: bool,
    rotate: Rotate,
    charts: Vec<Kept>,
}

impl Default for Rasters {
    /// Holds no chart.
    fn default() -> Rasters {
        Rasters {
            scale: 0.0,
            padding: 0,
            block_align: false,
            rotate: Rotate::None,
            charts: Vec::new(),
        }
    }
}

impl Rasters {
    /// Whether these were made at `scale` for packings with `cfg`'s padding and turns.
    fn at(&self, scale: f64, cfg: &PackConfig) -> bool {
        self.scale.to_bits() == scale.to_bits()
            && self.padding == cfg.padding
            && self.block_align == cfg.block_align
            && self.rotate == cfg.rotate
    }
}

/// One chart's orientations in [`Rasters`], with what they were made from.
#[derive(Clone)]
struct Kept {
    uv: Vec<[f64; 2]>,
    faces: Vec<[u32; 3]>,
    boundary: Vec<u32>,
    density: f64,
    quarter: Option<Vec<Oriented>>,
    finer: Option<Vec<Oriented>>,
}

impl Kept {
    /// What narrows the search for a chart's entry: vertex and face counts, first vertex.
    fn key_of(uv: &[[f64; 2]], faces: usize) -> (usize, usize, u64) {
        let first = uv
            .first()
            .map_or(0, |p| p[0].to_bits() ^ p[1].to_bits().rotate_left(1));
        (uv.len(), faces, first)
    }

    fn key(&self) -> (usize, usize, u64) {
        Kept::key_of(&self.uv, self.faces.len())
    }

    /// Whether these orientations are `shape`'s, bit for bit (its turns follow from its shape
    /// and the packing's `rotate`, which [`Rasters::at`] compares).
    fn is(&self, shape: &ChartShape) -> bool {
        let bits = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
        self.quarter.is_some()
            && self.density.to_bits() == shape.density.to_bits()
            && self.faces == shape.faces
            && self.boundary == shape.boundary
            && self.uv.len() == shape.uv.len()
            && self.uv.iter().zip(shape.uv).all(|(p, q)| bits(p, q))
    }
}

/// Packs charts (UVs at 3D scale, as [`crate::param::flatten`] returns them).
pub fn pack(charts: &[ChartShape], cfg: &PackConfig) -> Result<Atlas, PackError> {
    pack_keeping(charts, cfg, &mut Rasters::default())
}

/// [`pack`], leaving in `rasters` the charts as rasterised for its last packing, for a
/// [`pack_denser`] of mostly the same charts to start from.
pub fn pack_keeping(
    charts: &[ChartShape],
    cfg: &PackConfig,
    rasters: &mut Rasters,
) -> Result<Atlas, PackError> {
    check_inputs(charts, cfg)?;
    let n = cfg.resolution;
    let turns: Vec<Vec<f64>> = charts.iter().map(|s| angles(s, cfg.rotate)).collect();
    let areas: Vec<f64> = charts.iter().map(area).collect();
    let order = area_order(&areas);
    let does_not_fit = PackError::DoesNotFit {
        charts: charts.len(),
        resolution: n,
        padding: cfg.padding,
    };
    let (scale, (oriented, spots)) = match cfg.texels_per_unit {
        Some(s) => {
            let max = cfg.max_atlases.max(1) as usize;
            match place_all(charts, &turns, &order, s, max, cfg) {
                Ok(r) => (s, r),
                Err(c) => {
                    let o = orient(&charts[c], turns[c][0], s, cfg);
                    let (w, h) = (o.test.max_x() - o.test.min_x(), o.test.height() as i32);
                    return Err(if w > n as i32 || h > n as i32 {
                        PackError::ChartTooLarge {
                            chart: c,
                            width: w,
                            height: h,
                            texels_per_unit: s,
                            resolution: n,
                        }
                    } else {
                        PackError::TooManyAtlases {
                            max_atlases: cfg.max_atlases,
                            texels_per_unit: s,
                            resolution: n,
                        }
                    });
                }
            }
        }
        None => {
            // Largest scale that fits one page: bracketed from an estimate that counts each
            // chart's ring of padding (see `padded_scale`), then bisected to 0.3 %.
            let total = 0.5 * areas.iter().sum::<f64>();
            if charts.is_empty() {
                return Ok(Atlas {
                    uv: Vec::new(),
                    pages: 1,
                    texels_per_unit: 0.0,
                    placements: Vec::new(),
                });
            }
            let top = if total > 0.0 {
                n as f64 / total.sqrt()
            } else {
                1.0
            };
            let start = match PACKED_SHARE * padded_scale(charts, total, cfg) {
                s if s.is_finite() => s.clamp(top * 1e-3, top),
                _ => top,
            };
            let fit = |s: f64| place_all(charts, &turns, &order, s, 1, cfg);
            let (mut best, mut hi) = match fit(start) {
                Ok(r) => {
                    // Up, in growing steps, while packings fit (never past the area bound).
                    let (mut best, mut step) = ((start, r), BRACKET_STEP);
                    loop {
                        let s = best.0 * step;
                        if s >= top {
                            break (best, top);
                        }
                        match fit(s) {
                            Ok(r) => {
                                best = (s, r);
                                step *= step;
                            }
                            Err(_) => break (best, s),
                        }
                    }
                }
                Err(_) => {
                    // Down, in growing steps, until one fits. Below a millionth of the area
                    // bound every chart is one texel: if that does not fit, the padding and
                    // chart count are too much for the page.
                    let (mut hi, mut step) = (start, BRACKET_STEP);
                    loop {
                        let s = hi / step;
                        if s < top * 1e-6 {
                            return Err(does_not_fit);
                        }
                        match fit(s) {
                            Ok(r) => break ((s, r), hi),
                            Err(_) => {
                                hi = s;
                                step *= step;
                            }
                        }
                    }
                }
            };
            let mut lo = best.0;
            for _ in 0..12 {
                if hi / lo < 1.003 {
                    break;
                }
                let mid = (lo * hi).sqrt();
                match fit(mid) {
                    Ok(r) => {
                        lo = mid;
                        best = (mid, r);
                    }
                    Err(_) => hi = mid,
                }
            }
            let (scale, above) = attempt_denser(charts, &turns, &order, best.0, cfg, rasters);
            above.map_or(best, |layout| (scale, layout))
        }
    };
    Ok(assemble(charts, scale, &oriented, &spots, n))
}

/// Packs the charts denser than `than` texels per unit (which some packing reached), by the
/// attempts [`pack`] makes after its search; `None` when none of them fits. A caller weighing
/// two chart sets (a chart whole or cut in two) packs the second only where it could win,
/// without a search of its own. The charts `rasters` holds at the scale of the first attempt
/// are not rasterised again, and it is left holding those of the last attempt (see
/// [`Rasters`]).
pub fn pack_denser(
    charts: &[ChartShape],
    cfg: &PackConfig,
    than: f64,
    rasters: &mut Rasters,
) -> Result<Option<Atlas>, PackError> {
    check_inputs(charts, cfg)?;
    if cfg.texels_per_unit.is_some() || charts.is_empty() {
        return Ok(None);
    }
    let turns: Vec<Vec<f64>> = charts.iter().map(|s| angles(s, cfg.rotate)).collect();
    let areas: Vec<f64> = charts.iter().map(area).collect();
    let order = area_order(&areas);
    let (scale, above) = attempt_denser(charts, &turns, &order, than, cfg, rasters);
    Ok(above.map(|(oriented, spots)| assemble(charts, scale, &oriented, &spots, cfg.resolution)))
}

/// A page with no texels, or a chart density that scales nothing, is no packing problem.
fn check_inputs(charts: &[ChartShape], cfg: &PackConfig) -> Result<(), PackError> {
    if cfg.resolution == 0 {
        return Err(PackError::ZeroResolution);
    }
    if let Some((chart, s)) = charts
        .iter()
        .enumerate()
        .find(|(_, s)| !(s.density.is_finite() && s.density > 0.0))
    {
        return Err(PackError::BadDensity {
            chart,
            density: s.density,
        });
    }
    Ok(())
}

/// Charts largest first (ties by index), by their `areas`.
fn area_order(areas: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..areas.len()).collect();
    order.sort_by(|&a, &b| areas[b].total_cmp(&areas[a]).then(a.cmp(&b)));
    order
}

/// A layout: each chart's orientation and place.
type Placed = (Vec<Oriented>, Vec<Spot>);

/// Up to `cfg.attempts` packings above `scale` (see inside); the densest that fit, with its
/// scale (`scale` itself and `None` when none did).
fn attempt_denser(
    charts: &[ChartShape],
    turns: &[Vec<f64>],
    order: &[usize],
    scale: f64,
    cfg: &PackConfig,
    rasters: &mut Rasters,
) -> (f64, Option<Placed>) {
    let mut best: (f64, Option<Placed>) = (scale, None);
    // The search's packings all follow one greedy order. Just above its scale a
    // packing fails at one chart that found no place, with room left on the page in
    // pieces the charts before it cut up; placed earlier, it often takes one of them
    // whole. Each attempt packs a step above the best scale so far with the order the
    // failures taught: the failing chart moves halfway to the front. Failed attempts
    // at one scale share their charts' rasters and the layouts of the order's
    // unchanged first half.
    //
    // With many charts an attempt fails late and costs nearly a whole packing while it
    // moves little, so all attempts together place at most ATTEMPT_CHARTS charts each.
    let mut order = order.to_vec();
    let mut step = ATTEMPT_STEP;
    let mut t = best.0 * step;
    let mut packer = Packer::new(charts, turns, t, 1, cfg, true);
    packer.reuse(rasters);
    let (mut work, budget) = (0, cfg.attempts as usize * ATTEMPT_CHARTS);
    let mut failed_in_a_row = 0;
    for _ in 0..cfg.attempts {
        if work + packer.placed >= budget || failed_in_a_row >= ATTEMPT_PATIENCE {
            break;
        }
        match packer.place(&order) {
            Ok(layout) => {
                failed_in_a_row = 0;
                work += packer.placed;
                best = (t, Some(packer.finish(layout)));
                // A success says the step undershot: the next one is twice as
                // large (see ATTEMPT_STEP), and a failure goes back to the first.
                step *= step;
                t = best.0 * step;
                packer = Packer::new(charts, turns, t, 1, cfg, true);
            }
            Err(c) => {
                failed_in_a_row += 1;
                promote(&mut order, c);
                if step > ATTEMPT_STEP {
                    step = ATTEMPT_STEP;
                    t = best.0 * step;
                    work += packer.placed;
                    packer = Packer::new(charts, turns, t, 1, cfg, true);
                }
            }
        }
    }
    packer.keep(rasters);
    best
}

/// The atlas of a layout at `scale`.
fn assemble(
    charts: &[ChartShape],
    scale: f64,
    oriented: &[Oriented],
    spots: &[Spot],
    n: u32,
) -> Atlas {
    let inv = 1.0 / n as f64;
    let mut uv = Vec::with_capacity(charts.len());
    let mut placements = Vec::with_capacity(charts.len());
    for ((o, sp), shape) in oriented.iter().zip(spots).zip(charts) {
        uv.push(
            (0..shape.uv.len() as u32)
                .map(|v| {
                    let p = o.local(shape, v);
                    [(sp.x as f64 + p[0]) * inv, (sp.y as f64 + p[1]) * inv]
                })
                .collect(),
        );
        placements.push(Placement {
            page: sp.page as u32,
            x: sp.x + o.bounds[0],
            y: sp.y + o.bounds[1],
            width: o.bounds[2] - o.bounds[0],
            height: o.bounds[3] - o.bounds[1],
            angle: o.angle,
        });
    }
    let pages = spots.iter().map(|s| s.page as u32 + 1).max().unwrap_or(1);
    Atlas {
        uv,
        pages,
        texels_per_unit: scale,
        placements,
    }
}

/// The scale at which the charts' footprints, each grown by its share of the padding (half
/// of it, plus the bilinear reach the footprints include), would cover the page exactly:
/// s²·A + s·r·P + N·π·r² = n² for total area A, total perimeter P, N charts and the growth r in
/// texels (Steiner's formula for a convex chart). Many small charts spend most of the page on
/// padding, which the bare area bound ignores: 5000 separate quads pack at 0.66 of it and
/// 0.83 of this.
fn padded_scale(charts: &[ChartShape], total: f64, cfg: &PackConfig) -> f64 {
    let r = GROW + cfg.padding as f64 / 2.0;
    let perimeter: f64 = charts
        .iter()
        .map(|c| {
            let at = |k: usize| c.uv[c.boundary[k % c.boundary.len()] as usize];
            (0..c.boundary.len())
                .map(|k| {
                    let (a, b) = (at(k), at(k + 1));
                    (a[0] - b[0]).hypot(a[1] - b[1])
                })
                .sum::<f64>()
                * c.density
        })
        .sum();
    let page = (cfg.resolution as f64).powi(2);
    let rings = charts.len() as f64 * std::f64::consts::PI * r * r;
    let b = r * perimeter;
    (-b + (b * b + 4.0 * total * (page - rings).max(0.0)).sqrt()) / (2.0 * total)
}

/// Where the scale search starts, as a share of [`padded_scale`]: the packed scale measured
/// 0.80-0.91 of it (median 0.86) on the corpus's meshes, DamagedHelmet, the samples and 5000
/// separate quads at 1024² with 2 px padding.
const PACKED_SHARE: f64 = 0.86;

/// The scale search's first step from its start, up or down; each further step squares the
/// last, so a start far off (a page too small for the padding) costs a few packings, not
/// hundreds. Most starts are within one step of the largest scale that fits.
const BRACKET_STEP: f64 = 1.04;

/// Scale step of a packing attempt above the search's result: a little above its 0.3 %
/// resolution, so an attempt never repeats a scale the search already failed at with the same
/// order. After a success the step doubles (0.4 %, 0.8 %, 1.6 %, ...) until an attempt
/// fails, which goes back to this one: a few large charts (a prop of a dozen faces) often pack
/// several percent denser in a better order, which 0.4 % steps reached only at the end of the
/// attempts, if at all. Measured against fixed steps on the 86 meshes of CGAL's demo data up
/// to 3000 faces: utilization +0.77 points on average (13 higher, up to +22 points on
/// tetrahedra and single-patch sheets; 7 lower, at most -3.3); on the corpus at 512²-2048²
/// -0.05 points (3 of 24 packings higher, 5 lower), pack time unchanged.
const ATTEMPT_STEP: f64 = 1.004;

/// Charts an attempt may place on average (see [`pack`]): enough for all 16 default attempts
/// on the corpus's meshes (12-75 charts, attempts failing a third to halfway through), a few
/// on DamagedHelmet's 930 charts.
const ATTEMPT_CHARTS: usize = 64;

/// Failed attempts in a row after which the rest are not tried: over the corpus's meshes at
/// 512², 1024² and 2048², one success in 24 packings came later (rocker-arm at 512², 0.718 ->
/// 0.712 without it; -0.02 points on average), and the pack stage took 23 % less time (bunny
/// ~265 -> ~200 ms, where all 16 attempts fail).
const ATTEMPT_PATIENCE: u32 = 8;

/// Turns a whole circle is divided into for a chart that finds no place in its quarter turns
/// (with `rotate = "any"`); the quarter turns among them are not tried again. Measured on the
/// corpus's meshes at 512², 1024² and 2048² against none: utilization +0.9 points on average
/// at 32 (20 of 24 packings higher, 1 lower; a prototype measured +0.55 at 16, +1.05 at 64,
/// +1.26 at 128); pack stage at 32: bunny 253 -> 275 ms, cow 372 -> 502, teapot 263 -> 357.
const RESCUE_TURNS: usize = 32;

/// A chart's [`RESCUE_TURNS`] turns from `first` (its first quarter turn), less the quarter
/// turns themselves, their squares turned from `first`'s (see [`Oriented::turned_square`]).
fn finer_turns(
    shape: &ChartShape,
    first: &Oriented,
    scale: f64,
    cfg: &PackConfig,
) -> Vec<Oriented> {
    let base = first.angle;
    // Found before the turns are made in parallel, so that none of them waits on another
    // finding it.
    let _ = first.square();
    (0..RESCUE_TURNS)
        .filter(|k| k % (RESCUE_TURNS / 4) != 0)
        .collect::<Vec<usize>>()
        .par_iter()
        .map(|&k| {
            let a = base + k as f64 * std::f64::consts::TAU / RESCUE_TURNS as f64;
            let o = orient(shape, a, scale, cfg);
            let _ = o.square.set(o.turned_square(first));
            o
        })
        .collect()
}

/// Moves chart `c` halfway to the front of `order`.
fn promote(order: &mut Vec<usize>, c: usize) {
    if let Some(i) = order.iter().position(|&o| o == c) {
        let v = order.remove(i);
        order.insert(i / 2, v);
    }
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points.
pub(crate) fn hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut p: Vec<[f64; 2]> = points.to_vec();
    p.sort_by(lexical);
    hull_of_sorted(p)
}

/// Points in x-then-y order, the order [`hull_of_sorted`] takes.
pub(crate) fn lexical(a: &[f64; 2], b: &[f64; 2]) -> std::cmp::Ordering {
    a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1]))
}

/// [`hull`] of points already in [`lexical`] order: linear, for a caller taking the hulls of
/// many subsets of one point set (sorted once, each subset filtered in order).
pub(crate) fn hull_of_sorted(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    // Its sort finds the points in order: one pass.
    hull_indices(&p).into_iter().map(|i| p[i]).collect()
}

/// The indices of the points on their convex hull, counter-clockwise from the lowest-leftmost,
/// no collinear points (of coincident points, one).
fn hull_indices(points: &[[f64; 2]]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len()).collect();
    idx.sort_by(|&a, &b| {
        let (p, q) = (points[a], points[b]);
        p[0].total_cmp(&q[0])
            .then(p[1].total_cmp(&q[1]))
            .then(a.cmp(&b))
    });
    let mut h: Vec<usize> = Vec::with_capacity(2 * points.len());
    for pass in 0..2 {
        let start = h.len();
        let order: Box<dyn Iterator<Item = &usize>> = if pass == 0 {
            Box::new(idx.iter())
        } else {
            Box::new(idx.iter().rev())
        };
        for &q in order {
            while h.len() >= start + 2
                && cross2(points[h[h.len() - 2]], points[h[h.len() - 1]], points[q]) <= 0.0
            {
                h.pop();
            }
            h.push(q);
        }
        h.pop();
    }
    h
}

/// Twice the signed area of the triangle (o, a, b).
fn cross2(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// The pockets of a simple polygon (`boundary`, indices into `uv`): the regions between it
/// and its convex hull, one per hull edge that skips boundary vertices, as (area, width of
/// the pocket's mouth: the distance between where the boundary leaves the hull edge and where
/// it comes back to it).
pub fn pockets(uv: &[[f64; 2]], boundary: &[u32]) -> Vec<(f64, f64)> {
    let n = boundary.len();
    if n < 4 {
        return Vec::new();
    }
    let points: Vec<[f64; 2]> = boundary.iter().map(|&v| uv[v as usize]).collect();
    let at = |k: usize| points[k % n];
    let mut h = hull_indices(&points);
    if h.len() < 3 {
        return Vec::new();
    }
    h.sort_unstable();
    h.dedup();
    // Twice the signed area swept from the origin along the boundary, edge by edge.
    let mut prefix = vec![0.0; n + 1];
    for k in 0..n {
        let (p, q) = (at(k), at(k + 1));
        prefix[k + 1] = prefix[k] + (p[0] * q[1] - p[1] * q[0]);
    }
    let chain = |a: usize, b: usize| {
        if a <= b {
            prefix[b] - prefix[a]
        } else {
            prefix[n] - prefix[a] + prefix[b]
        }
    };
    (0..h.len())
        .filter_map(|i| {
            let (a, b) = (h[i], h[(i + 1) % h.len()]);
            if (b + n - a) % n <= 1 {
                return None;
            }
            let (p, q) = (at(a), at(b));
            let twice = chain(a, b) + (q[0] * p[1] - q[1] * p[0]);
            // The mouth is where the boundary leaves the hull edge: a chart whose boundary runs
            // straight along the edge before turning in opens only between the turns.
            let len2 = (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
            let on_edge = |k: usize| cross2(p, q, at(k)).abs() <= 1e-9 * len2;
            let (mut s, mut e) = (a, if b < a { b + n } else { b });
            while s + 1 < e && on_edge(s + 1) {
                s += 1;
            }
            while e > s + 1 && on_edge(e - 1) {
                e -= 1;
            }
            let (p, q) = (at(s), at(e));
            let mouth = ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2)).sqrt();
            let area = 0.5 * twice.abs();
            (area > 0.0).then_some((area, mouth))
        })
        .collect()
}

/// The sides of the points' minimum-area bounding rectangle, longer first.
pub fn min_rect(uv: &[[f64; 2]]) -> (f64, f64) {
    let h = hull(uv);
    if h.len() < 3 {
        return (0.0, 0.0);
    }
    let (w, hh) = extent(&h, min_rect_angle(&h));
    (w.max(hh), w.min(hh))
}

/// The rotation angle giving the minimum-area bounding rectangle (an edge of the hull lies on
/// the rectangle), normalised so the rectangle is at least as wide as tall.
pub(crate) fn min_rect_angle(uv: &[[f64; 2]]) -> f64 {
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
    let (lo, hi) = crate::geom::bounds2(points.iter().map(|&p| rotate(p, ang)));
    (hi[0] - lo[0], hi[1] - lo[1])
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::validate::{atlas_raster, overlapping_pairs};

    /// A chart as owned data: UVs, triangles, boundary loop.
    type Owned = (Vec<[f64; 2]>, Vec<[u32; 3]>, Vec<u32>);

    fn rect(w: f64, h: f64) -> Owned {
        (
            vec![[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]],
            vec![[0, 1, 2], [0, 2, 3]],
            vec![0, 1, 2, 3],
        )
    }

    /// A star-shaped polygon fanned from its centre: concave, and a valid chart.
    fn star(radii: &[f64], at: [f64; 2]) -> Owned {
        let k = radii.len();
        let mut uv = vec![at];
        for (i, r) in radii.iter().enumerate() {
            let a = i as f64 / k as f64 * std::f64::consts::TAU;
            uv.push([at[0] + r * a.cos(), at[1] + r * a.sin()]);
        }
        let faces = (0..k as u32)
            .map(|i| [0, 1 + i, 1 + (i + 1) % k as u32])
            .collect();
        (uv, faces, (1..=k as u32).collect())
    }

    fn shapes(owned: &[Owned]) -> Vec<ChartShape<'_>> {
        owned
            .iter()
            .map(|(uv, faces, boundary)| ChartShape {
                uv,
                faces,
                boundary,
                density: 1.0,
            })
            .collect()
    }

    /// Checks the packer's guarantees independently and returns the utilization.
    fn check(owned: &[Owned], atlas: &Atlas, cfg: &PackConfig) -> f64 {
        let uv = atlas.tiled_uv();
        let mut tris = Vec::new();
        let mut chart = Vec::new();
        for (c, (_, faces, _)) in owned.iter().enumerate() {
            for f in faces {
                tris.push(f.map(|v| uv[c][v as usize]));
                chart.push(c as u32);
            }
            let page = atlas.placements[c].page as f64;
            for t in &uv[c] {
                assert!(t[0] >= page && t[0] <= page + 1.0 && (0.0..=1.0).contains(&t[1]));
            }
        }
        assert_eq!(overlapping_pairs(&tris), 0);
        let r = atlas_raster(&tris, &chart, cfg.resolution, cfg.padding);
        assert_eq!(r.padding_violations, 0, "charts closer than the padding");
        r.utilization
    }

    /// A small deterministic generator (xorshift), so tests need no extra crate.
    pub(crate) fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed.max(1);
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn random_rectangles_and_concave_charts_keep_padding() {
        for seed in 1..=6 {
            let mut r = rng(seed);
            let mut owned: Vec<Owned> = Vec::new();
            for i in 0..40 {
                if i % 2 == 0 {
                    owned.push(rect(0.05 + r() * 2.0, 0.05 + r() * 2.0));
                } else {
                    let radii: Vec<f64> = (0..5 + (r() * 20.0) as usize)
                        .map(|_| 0.2 + r() * 1.5)
                        .collect();
                    owned.push(star(&radii, [r() * 10.0 - 5.0, r() * 10.0 - 5.0]));
                }
            }
            for (padding, block_align) in [(0, false), (2, false), (4, false), (2, true)] {
                let cfg = PackConfig {
                    resolution: 256,
                    padding,
                    block_align,
                    ..PackConfig::default()
                };
                let atlas = pack(&shapes(&owned), &cfg).unwrap();
                let util = check(&owned, &atlas, &cfg);
                assert!(
                    util > 0.3,
                    "seed {seed} padding {padding}: utilization {util}"
                );
            }
        }
    }

    /// `n` random concave stars of 6 to 6 + `spikes` points (deterministic in `seed`).
    fn stars(seed: u64, n: usize, spikes: f64) -> Vec<Owned> {
        let mut r = rng(seed);
        (0..n)
            .map(|_| {
                let radii: Vec<f64> = (0..6 + (r() * spikes) as usize)
                    .map(|_| 0.3 + r() * 1.2)
                    .collect();
                star(&radii, [0.0, 0.0])
            })
            .collect()
    }

    #[test]
    fn packing_attempts_only_raise_the_density_and_keep_padding() {
        // Concave stars leave pieces of page that a greedy order cuts up: the attempts must
        // find a denser packing on some of these sets and never a looser or invalid one.
        let mut gained = 0;
        for seed in 1..=8 {
            let owned = stars(100 + seed, 30, 12.0);
            let base = PackConfig {
                resolution: 256,
                attempts: 0,
                ..PackConfig::default()
            };
            let tried = PackConfig {
                attempts: 12,
                ..base.clone()
            };
            let a = pack(&shapes(&owned), &base).unwrap();
            let b = pack(&shapes(&owned), &tried).unwrap();
            check(&owned, &b, &tried);
            assert!(b.texels_per_unit >= a.texels_per_unit, "seed {seed}");
            if b.texels_per_unit > a.texels_per_unit {
                gained += 1;
            }
        }
        assert!(
            gained >= 2,
            "attempts raised the density on {gained} of 8 sets"
        );
    }

    #[test]
    fn kept_rasters_pack_the_next_chart_set_as_rasterising_it_again_does() {
        // Each try of the pipeline's cuts for packing is the last chart set with one chart
        // cut in two. Here the next set also shrinks one chart and changes another's density:
        // every star starts at its centre and several share vertex and face counts, so only
        // a comparison of the whole shape tells them apart.
        let cfg = PackConfig {
            resolution: 256,
            ..PackConfig::default()
        };
        for seed in 1..=4 {
            let owned = stars(300 + seed, 30, 4.0);
            let mut rasters = Rasters::default();
            let a = pack_keeping(&shapes(&owned), &cfg, &mut rasters).unwrap();
            let kept = rasters.charts.len();
            assert!(
                rasters.at(a.texels_per_unit * ATTEMPT_STEP, &cfg) && kept > 20,
                "seed {seed}: the packing kept {kept} charts at the next attempt's scale"
            );
            let mut next = owned.clone();
            let cut = next.remove(3);
            let radii: Vec<f64> = cut.0[1..].iter().map(|p| p[0].hypot(p[1])).collect();
            let half = radii.len() / 2 + 1;
            next.push(star(&radii[..half], [0.0, 0.0]));
            next.push(star(&radii[half - 1..], [0.0, 0.0]));
            // Shrunk about its centre: the same first vertex and counts, another shape.
            for p in &mut next[7].0 {
                *p = [p[0] * 0.6, p[1] * 0.6];
            }
            let mut charts = shapes(&next);
            charts[11].density = 1.25;
            // Every orientation taken is the one rasterising the chart again makes.
            let turns: Vec<Vec<f64>> = charts.iter().map(|s| angles(s, cfg.rotate)).collect();
            let scale = a.texels_per_unit * ATTEMPT_STEP;
            let mut probe = Packer::new(&charts, &turns, scale, 1, &cfg, true);
            probe.reuse(&mut rasters);
            let mut taken = 0;
            for (c, o) in probe.oriented.iter().enumerate() {
                for (k, o) in o.iter().flatten().enumerate() {
                    let again = orient(&charts[c], turns[c][k], scale, &cfg);
                    assert!(
                        o.test == again.test && o.lo == again.lo,
                        "seed {seed} chart {c}"
                    );
                    taken += 1;
                }
            }
            assert!(taken >= 4 * 20, "seed {seed}: {taken} orientations taken");
            // Back, with the charts it did not take, for the packing below.
            probe.keep(&mut rasters);
            let fresh = pack_denser(&charts, &cfg, a.texels_per_unit, &mut Rasters::default());
            let reused = pack_denser(&charts, &cfg, a.texels_per_unit, &mut rasters);
            let (fresh, reused) = (fresh.unwrap(), reused.unwrap());
            assert_eq!(reused, fresh, "seed {seed}");
            if let Some(atlas) = &reused {
                check(&next, atlas, &cfg);
            }
        }
    }

    #[test]
    fn a_packing_resumed_from_a_shared_start_places_what_a_fresh_one_does() {
        let owned = stars(77, 40, 10.0);
        let charts = shapes(&owned);
        let cfg = PackConfig {
            resolution: 128,
            ..PackConfig::default()
        };
        let turns: Vec<Vec<f64>> = charts.iter().map(|s| angles(s, cfg.rotate)).collect();
        let spots = |l: &Layout| -> Vec<Option<(usize, i32, i32, usize)>> {
            l.spots
                .iter()
                .map(|s| s.map(|s| (s.page, s.x, s.y, s.turn)))
                .collect()
        };
        let mut order: Vec<usize> = (0..charts.len()).collect();
        let (mut resumed, mut failures) = (0, 0);
        for scale in [14.0, 16.0, 18.0] {
            let mut packer = Packer::new(&charts, &turns, scale, 1, &cfg, true);
            for _ in 0..6 {
                // The longest kept layout this order shares: where the packing resumes.
                let common = packer
                    .order
                    .iter()
                    .zip(&order)
                    .take_while(|(a, b)| a == b)
                    .count();
                let start = packer
                    .saved
                    .iter()
                    .filter(|l| l.done <= common)
                    .map(|l| l.done)
                    .max()
                    .unwrap_or(0);
                let a = packer.place(&order);
                let b = Packer::new(&charts, &turns, scale, 1, &cfg, false).place(&order);
                match (&a, &b) {
                    (Ok(a), Ok(b)) => assert_eq!(spots(a), spots(b)),
                    (Err(a), Err(b)) => assert_eq!(a, b),
                    _ => panic!("resumed and fresh packings disagree at scale {scale}"),
                }
                resumed += usize::from(start > 0);
                match a {
                    Ok(_) => break,
                    Err(c) => {
                        failures += 1;
                        promote(&mut order, c);
                    }
                }
            }
        }
        assert!(
            failures >= 3 && resumed >= 3,
            "{failures} failures, {resumed} resumed"
        );
    }

    #[test]
    fn a_chart_no_quarter_turn_fits_goes_in_turned_finer() {
        // At a fixed density a 80×4-texel strip is longer than the 64² page is wide, and its
        // minimum rectangle is itself: only a diagonal turn fits it.
        let owned = vec![rect(80.0, 4.0)];
        let cfg = |rotate| PackConfig {
            resolution: 64,
            rotate,
            texels_per_unit: Some(1.0),
            ..PackConfig::default()
        };
        assert!(matches!(
            pack(&shapes(&owned), &cfg(Rotate::Quarter)),
            Err(PackError::ChartTooLarge { .. })
        ));
        let a = pack(&shapes(&owned), &cfg(Rotate::Any)).unwrap();
        check(&owned, &a, &cfg(Rotate::Any));
        let turn = a.placements[0]
            .angle
            .rem_euclid(std::f64::consts::FRAC_PI_2);
        assert!(turn > 0.1 && turn < 1.47, "turned {turn}");
        // The same on a page of its own, when the first is full.
        let owned = vec![rect(60.0, 60.0), rect(80.0, 4.0)];
        let cfg = PackConfig {
            max_atlases: 2,
            ..cfg(Rotate::Any)
        };
        let a = pack(&shapes(&owned), &cfg).unwrap();
        check(&owned, &a, &cfg);
        assert_eq!((a.pages, a.placements[1].page), (2, 1));
    }

    #[test]
    fn turned_squares_lie_inside_their_turns_and_keep_the_search_exact() {
        // A finer turn searches through a square turned from its first quarter turn's. One
        // reaching a texel outside its footprint would skip places the chart fits; one much
        // smaller than the largest inside would prune little.
        let cfg = PackConfig::default();
        let mut r = rng(31);
        let (mut found, mut turns, mut ratio, mut placed) = (0, 0, 0.0, 0);
        for case in 0..24 {
            let radii: Vec<f64> = (0..6 + (r() * 14.0) as usize).map(|_| 0.6 + r()).collect();
            let owned = vec![star(&radii, [r(), r()])];
            let shape = &shapes(&owned)[0];
            let scale = 8.0 + r() * 24.0;
            let first = orient(shape, r() * std::f64::consts::TAU, scale, &cfg);
            // A page cluttered by other charts, and the squares of every side on it.
            let mut page = place::Page::new(160);
            for k in 0..12 {
                let radii: Vec<f64> = (0..8).map(|_| 0.3 + r()).collect();
                let other = vec![star(&radii, [0.0, 0.0])];
                let o = orient(&shapes(&other)[0], 0.0, 12.0, &cfg);
                let (x, y) = ((r() * 140.0) as i32, (r() * 140.0) as i32);
                if page.find(&o.test, 1).is_some() && k % 3 != 0 {
                    page.insert(o.store(2), x, y);
                }
            }
            let squares: FastMap<i32, Squares> = CORE_SIDES
                .iter()
                .map(|&s| (s, Squares::new(&page, s)))
                .collect();
            for o in finer_turns(shape, &first, scale, &cfg) {
                turns += 1;
                let Some([x, y, side]) = o.square() else {
                    continue;
                };
                let taken: std::collections::HashSet<(i32, i32)> = o
                    .test
                    .rows()
                    .enumerate()
                    .flat_map(|(k, row)| {
                        let y = o.test.y0 + k as i32;
                        row.iter()
                            .flat_map(move |&(a, b)| (a..b).map(move |x| (x, y)))
                    })
                    .collect();
                for (dx, dy) in (0..side).flat_map(|dx| (0..side).map(move |dy| (dx, dy))) {
                    assert!(
                        taken.contains(&(x + dx, y + dy)),
                        "case {case}, turn {}: ({}, {}) outside",
                        o.angle,
                        x + dx,
                        y + dy
                    );
                }
                let [_, _, largest] = o.test.inscribed_square(usize::MAX).unwrap();
                ratio += side as f64 / largest as f64;
                found += 1;
                let Some([cx, cy, s]) = o.core() else {
                    continue;
                };
                let core = place::Core {
                    x: cx,
                    y: cy,
                    squares: &squares[&s],
                };
                let bottom = std::sync::atomic::AtomicI32::new(i32::MAX);
                let full = page.find(&o.test, 1);
                assert_eq!(
                    page.find_with(&o.test, 1, &bottom, None, Some(core)),
                    full,
                    "case {case}, turn {}",
                    o.angle
                );
                placed += usize::from(full.is_some());
            }
        }
        assert!(found * 10 >= turns * 9, "{found} squares of {turns} turns");
        assert!(
            placed * 4 >= found,
            "only {placed} of {found} searches found a place"
        );
        let mean = ratio / found as f64;
        assert!(
            mean > 0.85,
            "turned squares {mean} of the largest on average"
        );
    }

    #[test]
    fn block_aligned_charts_never_share_a_block() {
        let owned: Vec<Owned> = (0..30)
            .map(|i| rect(1.0 + (i % 5) as f64 * 0.3, 0.7))
            .collect();
        let cfg = PackConfig {
            resolution: 128,
            padding: 1,
            block_align: true,
            ..PackConfig::default()
        };
        let atlas = pack(&shapes(&owned), &cfg).unwrap();
        check(&owned, &atlas, &cfg);
        let mut owner = vec![u32::MAX; 32 * 32];
        for (c, uv) in atlas.uv.iter().enumerate() {
            // Every texel a chart's samples read, as 4×4 block indices.
            let t: Vec<[[f64; 2]; 3]> = owned[c]
                .1
                .iter()
                .map(|f| f.map(|v| uv[v as usize].map(|x| x * 128.0)))
                .collect();
            let fp = raster::rasterize(t.into_iter(), raster::REACH);
            for (k, row) in fp.rows().enumerate() {
                for &(a, b) in row {
                    for x in a..b {
                        let block = ((fp.y0 + k as i32) / 4 * 32 + x / 4) as usize;
                        assert!(owner[block] == u32::MAX || owner[block] == c as u32);
                        owner[block] = c as u32;
                    }
                }
            }
        }
    }

    #[test]
    fn a_denser_chart_takes_more_texels_per_unit_and_keeps_padding() {
        // Six equal squares, one at three times the density: its footprint is three times as
        // wide as the others' (to the texel), and the guarantees hold.
        let owned: Vec<Owned> = (0..6).map(|_| rect(1.0, 1.0)).collect();
        let mut charts = shapes(&owned);
        charts[4].density = 3.0;
        let cfg = PackConfig {
            resolution: 256,
            ..PackConfig::default()
        };
        let atlas = pack(&charts, &cfg).unwrap();
        check(&owned, &atlas, &cfg);
        let side = |c: usize| {
            let u = &atlas.uv[c];
            let (lo, hi) = crate::geom::bounds2(u.iter().copied());
            ((hi[0] - lo[0]).max(hi[1] - lo[1])) * cfg.resolution as f64
        };
        let expect = atlas.texels_per_unit;
        for c in [0, 1, 2, 3, 5] {
            assert!((side(c) - expect).abs() < 1e-6, "chart {c}: {}", side(c));
        }
        assert!((side(4) - 3.0 * expect).abs() < 1e-6, "dense: {}", side(4));
        charts[2].density = f64::NAN;
        assert!(matches!(
            pack(&charts, &cfg),
            Err(PackError::BadDensity { chart: 2, .. })
        ));
    }

    #[test]
    fn a_single_square_chart_fills_the_atlas() {
        let owned = vec![rect(1.0, 1.0)];
        let cfg = PackConfig::default();
        let atlas = pack(&shapes(&owned), &cfg).unwrap();
        let util = check(&owned, &atlas, &cfg);
        assert!(util >= 0.95, "{util}");
    }

    #[test]
    fn a_page_crowded_by_padding_still_packs_or_says_it_cannot() {
        // 300 squares on a 128² page with 3 texels of padding: the rings of padding take most
        // of the page, far below the area bound's scale, and the search must still find one
        // that fits. 2000 of them cannot fit at all (each needs at least one texel and its
        // ring): that is an error.
        let cfg = PackConfig {
            resolution: 128,
            padding: 3,
            ..PackConfig::default()
        };
        let owned: Vec<Owned> = (0..300).map(|_| rect(1.0, 1.0)).collect();
        let atlas = pack(&shapes(&owned), &cfg).unwrap();
        let util = check(&owned, &atlas, &cfg);
        // Each square and its share of the padding fill the page at most: a chart of side a
        // texels takes (a + 3)² of it, so a ≥ 1 texel guarantees 300 · 1 / 128² at least.
        assert!(util >= 300.0 / (128.0 * 128.0), "{util}");
        let many: Vec<Owned> = (0..2000).map(|_| rect(1.0, 1.0)).collect();
        assert!(matches!(
            pack(&shapes(&many), &cfg),
            Err(PackError::DoesNotFit { charts: 2000, .. })
        ));
    }

    #[test]
    fn quarter_turns_are_used_when_they_help() {
        // A wide and a tall 2:1 rectangle: turned alike they stack into a square.
        let owned = vec![rect(2.0, 1.0), rect(1.0, 2.0)];
        let util = |rotate| {
            let cfg = PackConfig {
                resolution: 256,
                rotate,
                ..PackConfig::default()
            };
            let a = pack(&shapes(&owned), &cfg).unwrap();
            (check(&owned, &a, &cfg), a)
        };
        let (fixed, _) = util(Rotate::None);
        let (turned, a) = util(Rotate::Quarter);
        assert!(turned > fixed + 0.1, "{turned} vs {fixed}");
        let quarter =
            |p: &Placement| (p.angle / std::f64::consts::FRAC_PI_2).round() as i64 % 2 != 0;
        assert!(a.placements.iter().any(quarter));
    }

    #[test]
    fn pockets_are_measured_from_where_the_boundary_leaves_the_hull() {
        // A 3×3 square with a 1-wide, 2-deep slot from the top, counter-clockwise, and the
        // same square with a midpoint on its bottom edge (on the hull: no pocket).
        let u = [
            [0.0, 0.0],
            [3.0, 0.0],
            [3.0, 3.0],
            [2.0, 3.0],
            [2.0, 1.0],
            [1.0, 1.0],
            [1.0, 3.0],
            [0.0, 3.0],
        ];
        let ids: Vec<u32> = (0..u.len() as u32).collect();
        let p = pockets(&u, &ids);
        assert_eq!(p.len(), 1, "{p:?}");
        assert!(
            (p[0].0 - 2.0).abs() < 1e-12 && (p[0].1 - 1.0).abs() < 1e-12,
            "{p:?}"
        );
        // Started mid-slot, the loop wraps around the end of the boundary: the same pocket.
        let turned: Vec<u32> = (0..u.len() as u32).map(|k| (k + 5) % 8).collect();
        assert_eq!(pockets(&u, &turned), p);
        let square = [[0.0, 0.0], [1.5, 0.0], [3.0, 0.0], [3.0, 3.0], [0.0, 3.0]];
        assert!(pockets(&square, &[0, 1, 2, 3, 4]).is_empty());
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

    #[test]
    fn a_fixed_density_spills_onto_more_pages_or_says_why_not() {
        let owned: Vec<Owned> = (0..12).map(|_| rect(1.0, 1.0)).collect();
        let cfg = PackConfig {
            resolution: 64,
            padding: 2,
            texels_per_unit: Some(25.0),
            max_atlases: 8,
            ..PackConfig::default()
        };
        let atlas = pack(&shapes(&owned), &cfg).unwrap();
        // 25 texels + reach and padding: two by two on a 64² page, so three pages.
        assert_eq!(atlas.pages, 3);
        assert_eq!(atlas.texels_per_unit, 25.0);
        check(&owned, &atlas, &cfg);
        let one = PackConfig {
            max_atlases: 1,
            ..cfg.clone()
        };
        assert!(matches!(
            pack(&shapes(&owned), &one),
            Err(PackError::TooManyAtlases { .. })
        ));
        let huge = PackConfig {
            texels_per_unit: Some(100.0),
            ..cfg
        };
        assert!(matches!(
            pack(&shapes(&owned), &huge),
            Err(PackError::ChartTooLarge { chart: 0, .. })
        ));
    }
}
