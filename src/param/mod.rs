//! Flattening: every chart of the cut surface gets UVs, guaranteed flip-free and with a simple
//! boundary, or the chart is reported by id.
//!
//! Each chart is flattened with [`lscm`]; [`crate::validate`] checks the result, and a valid map
//! is refined by the distortion energy ([`refine`]). A chart that flips, whose boundary crosses
//! itself, whose refined map is stretched beyond `max_chart_stretch`, which sprawls over a
//! large, mostly empty bounding rectangle (`sprawl_fill`), wraps around a hole
//! (`sprawl_pocket`) or is longer than a page would be
//! wide (`max_chart_length`) is split in two along a short cut
//! ([`crate::segment::split_chart`]) and its halves are flattened again, up to
//! [`MAX_SPLIT_DEPTH`] times for the limits and as many again to repair invalid maps (pieces
//! of a few dozen faces further, see [`SMALL_SPLIT_FACES`]); a piece still invalid then is
//! split where that takes a defect out for good: across one of its holes while it has any (a
//! flat chart's slits close up, see [`crate::cut::across_hole`]), at a pinch, or between two
//! boundary edges that cross; a piece whose map only flips gets the [`convex`] mean-value
//! map, which is bijective by construction. Repair therefore adds a few charts per bad chart
//! (a flat chart with many holes: at most one per hole), never the slivers a
//! triangle-by-triangle fallback makes. Once nothing needs
//! splitting, charts too small to be worth an island of their own are merged into a
//! neighbour where the union flattens as well as the two did apart ([`absorb`]), and over a
//! `max_charts` cap, charts are merged down to it wherever the union's map is valid.
//!
//! Charts are independent and flattened in parallel (rayon); results are collected in chart
//! order, so the output does not depend on the thread count.

mod absorb;
mod adjacency;
pub mod convex;
pub mod halve;
pub mod lscm;
pub mod refine;
mod slit;
mod sparse;

use std::sync::Arc;

use rayon::prelude::*;
use serde::Serialize;

use crate::cut::{self, ChartMesh, Cut, CutError};
use crate::geom::{cross, norm, sub};
use crate::mesh::Mesh;
use crate::mesh::clean::Surface;
use crate::mesh::topology::Topology;
use crate::segment::{self, Charts, SegmentConfig};
use crate::validate::{self, ChartCheck};
use refine::Refiner;

/// Refinement iterations a chart's map gets before its stretch decides whether it is split:
/// the preconditioned refinement does most of its work in these, and a chart that is split
/// anyway does not pay for the rest.
const DECIDE_ITERATIONS: u32 = 10;

/// A pocket of a chart's map (a region between its boundary and its convex hull, see
/// [`crate::pack::pockets`]) counts as enclosed for `sprawl_pocket` when its area is at least
/// this times its mouth's width squared: a deep pocket, like the hole of a ring opened by a
/// narrow cut (a half disk over its diameter measures π/8 ≈ 0.39; a shallow bay less, and the
/// packer fills it with other charts). Measured on the samples, a fat torus, a bent half pipe
/// and the corpus: 1 splits the samples' torus rings (pockets of 65 % of their area) only; 0.5
/// also a fat torus's rings and a stanford-bunny chart (utilization about +1 point each); 0.35
/// also the half pipe's bends (0.536 -> 0.601 at 1024²) but cow's charts too (62 -> 66,
/// utilization 0.707 -> 0.685 at 512², 0.761 -> 0.749 at 2048², and by atlas_eval.py at
/// 1024² 0.732 -> 0.721).
const POCKET_DEPTH: f64 = 0.5;

/// The aspect (long side over short side of the minimum rectangle) above which a chart too
/// long for the page is halved: a rectangle of aspect a cut across its length stacks into
/// one of aspect 4/a, squarer than the whole only when a > 2. A squatter chart too long for
/// the page (a single chart of a 1.5:1 plane) gains nothing from a seam.
const LENGTH_ASPECT: f64 = 2.0;

/// A piece of a chart split for its length counts as shorter, and may be split for length
/// again, when its long side is under this share of the chart's: halves cut across come out
/// about half as long, halves cut lengthwise (all a mesh of full-length triangles allows) as
/// long as before.
const LENGTH_PROGRESS: f64 = 0.9;

/// How many times a chart may be halved for the limits, and how many times to repair an
/// invalid map before only splits at its defects (holes, pinches, crossings) are left.
pub const MAX_SPLIT_DEPTH: u32 = 6;

/// A piece of at most this many faces that still needs splitting (its map invalid, or over
/// the limits) is split on past [`MAX_SPLIT_DEPTH`]: it can add no more charts than it has
/// faces, and a single triangle always maps isometrically. On a patch crumpled at the
/// triangle scale (a noisy scan's spike, a pole where a surface pleats) the depth runs out
/// on pieces of a few dozen faces, which kept maps stretched 1.47 times in L2 (40 faces) or
/// took the mean-value map at 2.3 with σ1/σ2 at 5 (7 faces).
const SMALL_SPLIT_FACES: usize = 64;

/// `[param]` settings.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParamConfig {
    /// A chart whose finished map (LSCM, then the refinement) has a Sander L2 stretch (chart
    /// normalised to its own area) above this is split and flattened again, within the
    /// split-depth limit; 0 turns it off.
    pub max_chart_stretch: f64,
    /// Likewise for the finished map's area-weighted mean σ1/σ2 (1 is conformal): charts
    /// whose angles the map bends more than this are split; 0 turns it off.
    pub max_chart_conformal: f64,
    /// A chart whose angle distortion (area-weighted mean σ1/σ2, minus 1) times its share of
    /// the surface's area is above this is split too: no one chart then holds more than this
    /// much of the mesh's mean angle distortion. Unlike `max_chart_conformal` it spends
    /// charts where they buy the most (a large curved panel, not every small bent piece),
    /// and at most the mesh's whole excess over this many per round. 0 turns it off.
    pub max_chart_conformal_share: f64,
    /// A chart that fills less than this fraction of its minimum bounding rectangle (a long
    /// curved band, a C-shaped ring) is split, when that rectangle is large
    /// (`sprawl_share`): the packer must find room for the whole rectangle's extent, and the
    /// space such a chart encloses mostly stays empty. 0 turns it off.
    pub sprawl_fill: f64,
    /// The rectangle's area, as a fraction of the surface's, above which `sprawl_fill` and
    /// `sprawl_pocket` apply.
    pub sprawl_share: f64,
    /// A chart that wraps around a hole (a thick ring opened by a cut, a band around a
    /// handle) encloses a pocket: a region between the chart and its convex hull deep for the
    /// width of its mouth ([`POCKET_DEPTH`]). When that pocket holds more than this
    /// fraction of the chart's own area, the chart is split like a sprawling one (it may fill
    /// its rectangle too well for `sprawl_fill`): the packer can put only charts smaller than
    /// the hole there, and most of it stays empty. 0 turns it off.
    pub sprawl_pocket: f64,
    /// A chart whose minimum bounding rectangle is longer than this many times the side of a
    /// square of the whole surface's area, and more than twice as long as wide, is split: at
    /// 1.12 that square grown to 80 % utilization, so a longer chart (a strip off a pole, a
    /// cable, a pipe) fits such a page only diagonally or at a lower density. 0 turns it off.
    pub max_chart_length: f64,
    /// ε of the distortion energy (eq. 9 of the seed paper): 1 weighs only angle
    /// preservation, 0 only area preservation.
    pub angle_area_weight: f64,
    /// L-BFGS iterations of the distortion-energy refinement per chart (up to 4 times as many
    /// while each still lowers the energy by over 1 %); 0 keeps the LSCM map.
    pub refine_iterations: u32,
    /// Once repair is done, a chart smaller than this fraction of the surface's area is merged
    /// into the neighbour it shares the longest border with, when the union's map is valid,
    /// within the split limits and no more distorted than the two were apart (see
    /// `absorb`). 0 turns it off.
    pub absorb_share: f64,
    /// A chart whose LSCM map bends angles by more than this (area-weighted mean σ1/σ2,
    /// minus 1) is cut from its boundary towards its sharpest cone points while each cut
    /// lowers that clearly: less angle distortion for no extra chart. Charts stretched beyond
    /// `max_chart_stretch` are slit before they are split, and stay whole when that is
    /// enough (see `slit`). Negative turns both off.
    pub slit_conformal: f64,
    /// Factorise charts of up to 25k vertices with faer's simplicial Cholesky and LU, whose
    /// results do not depend on the CPU, instead of letting faer pick its faster supernodal
    /// ones with CPU-chosen (AVX-512 or AVX2) kernels (see `sparse`). false: faster on
    /// charts of over about 10k faces, and their UVs may differ between CPU generations.
    pub portable_solves: bool,
}

impl Default for ParamConfig {
    fn default() -> Self {
        ParamConfig {
            max_chart_stretch: 1.01,
            max_chart_conformal: 0.0,
            max_chart_conformal_share: 0.0,
            sprawl_fill: 0.4,
            sprawl_share: 0.02,
            sprawl_pocket: 0.25,
            max_chart_length: 1.12,
            angle_area_weight: 0.98,
            refine_iterations: 20,
            absorb_share: 0.003,
            slit_conformal: 0.005,
            portable_solves: true,
        }
    }
}

/// Sander L2 stretch of one chart's map, the chart normalised to its own area.
pub fn chart_stretch(surface: &Surface, chart: &ChartMesh, uv: &[[f64; 2]]) -> f64 {
    stretch_and_conformal(surface, chart, uv).0
}

/// One chart's Sander L2 stretch and area-weighted mean σ1/σ2 (infinite when no face can
/// be measured): the two measures flattening decides by, without the others' cost.
fn stretch_and_conformal(surface: &Surface, chart: &ChartMesh, uv: &[[f64; 2]]) -> (f64, f64) {
    let (xyz, t) = chart_triangles(surface, chart, uv);
    let (l2, conformal) = crate::metrics::stretch_and_conformal(&xyz, &t);
    (
        l2.unwrap_or(f64::INFINITY),
        conformal.unwrap_or(f64::INFINITY),
    )
}

/// Every distortion measure of one chart's map on its own.
pub fn chart_distortion(
    surface: &Surface,
    chart: &ChartMesh,
    uv: &[[f64; 2]],
) -> crate::metrics::Distortion {
    let (xyz, t) = chart_triangles(surface, chart, uv);
    crate::metrics::distortion(&xyz, &t, &vec![0; chart.faces.len()])
}

/// A chart's triangles in 3D and in UV, face by face.
#[allow(clippy::type_complexity)]
fn chart_triangles(
    surface: &Surface,
    chart: &ChartMesh,
    uv: &[[f64; 2]],
) -> (Vec<[[f64; 3]; 3]>, Vec<[[f64; 2]; 3]>) {
    let pos = chart_positions(surface, chart);
    let xyz: Vec<[[f64; 3]; 3]> = chart
        .faces
        .iter()
        .map(|f| f.map(|v| pos[v as usize]))
        .collect();
    let t: Vec<[[f64; 2]; 3]> = chart
        .faces
        .iter()
        .map(|f| f.map(|v| uv[v as usize]))
        .collect();
    (xyz, t)
}

/// Why a chart could not be flattened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// The chart's geometry makes the system singular.
    #[error("degenerate chart: {0}")]
    Degenerate(&'static str),
    /// The sparse solve failed.
    #[error("solver failed: {0}")]
    Solve(&'static str),
    /// Cutting failed.
    #[error(transparent)]
    Cut(#[from] CutError),
    /// Even the fallback left the chart invalid: reported rather than emitted.
    #[error("chart {chart} is still invalid after repair: {check:?}")]
    Invalid {
        /// The chart (final numbering).
        chart: u32,
        /// What is wrong.
        check: ChartCheck,
    },
}

/// Which map a chart ended up with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Least-squares conformal map.
    Lscm,
    /// Mean-value convex-combination map (the bijective fallback).
    MeanValue,
}

/// The flattened atlas before packing.
#[derive(Debug, Clone)]
pub struct Flattened {
    /// The final charts (after repair splits).
    pub charts: Charts,
    /// Their disk meshes and seams.
    pub cut: Cut,
    /// UV per chart-local vertex, each chart scaled so its UV area equals its 3D area and
    /// moved to start at the origin.
    pub uv: Vec<Vec<[f64; 2]>>,
    /// Map used per chart.
    pub method: Vec<Method>,
    /// Validation per chart (all valid).
    pub checks: Vec<ChartCheck>,
    /// Charts of the segmentation that needed repair.
    pub repaired_charts: usize,
    /// Charts that repair added.
    pub added_charts: usize,
    /// Charts cut in two for packing ([`halve::halve`]), each adding one chart.
    pub halved_charts: usize,
    /// Charts merged into a neighbour: small ones (`absorb_share`), and any over
    /// `max_charts`.
    pub absorbed_charts: usize,
}

/// A chart's vertex positions.
pub fn chart_positions(surface: &Surface, chart: &ChartMesh) -> Vec<[f64; 3]> {
    chart
        .vertex_surface
        .iter()
        .map(|&v| surface.positions[v as usize])
        .collect()
}

#[derive(Clone)]
struct Attempt {
    uv: Vec<[f64; 2]>,
    check: ChartCheck,
    stretch: f64,
    /// Area-weighted mean σ1/σ2 of the finished map.
    conformal: f64,
    /// Stretch and mean σ1/σ2 of the first, unrefined map.
    first: (f64, f64),
    /// Sides of the finished map's minimum-area bounding rectangle, longer first (the map is
    /// scaled to the chart's 3D area, so they compare with surface lengths and areas).
    rect_sides: (f64, f64),
    /// Area of the finished map's largest enclosed pocket ([`POCKET_DEPTH`]), for
    /// `sprawl_pocket`.
    pocket: f64,
    /// The refinement set up for the chart (LSCM maps), for the finishing iterations.
    refiner: Option<Arc<Refiner>>,
}

/// A chart's first map (LSCM, or the fallback), unrefined, with its stretch and angle
/// distortion: what slits are judged by, as it costs one solve where a whole [`Attempt`] also
/// sets up and runs the refinement.
struct FirstMap {
    pos: Vec<[f64; 3]>,
    uv: Vec<[f64; 2]>,
    check: ChartCheck,
    /// Sander L2 stretch and area-weighted mean σ1/σ2 (infinite when the map is invalid).
    distortion: (f64, f64),
}

fn first_map(
    surface: &Surface,
    chart: &ChartMesh,
    method: Method,
    portable: bool,
) -> Option<FirstMap> {
    let pos = chart_positions(surface, chart);
    let uv = match method {
        Method::Lscm => lscm::lscm(&pos, &chart.faces, &chart.boundary, portable),
        Method::MeanValue => convex::mean_value(&pos, &chart.faces, &chart.boundary, portable),
    }
    .ok()?;
    let check = validate::check_chart(&chart.faces, &uv, &chart.boundary);
    let distortion = if check.is_valid() {
        stretch_and_conformal(surface, chart, &uv)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    Some(FirstMap {
        pos,
        uv,
        check,
        distortion,
    })
}

/// Maps a chart with `method`; a valid LSCM map is also scaled and refined for
/// [`DECIDE_ITERATIONS`], so its stretch is close to that of the map the chart would keep.
fn attempt(
    surface: &Surface,
    chart: &ChartMesh,
    method: Method,
    cfg: &ParamConfig,
) -> Option<Attempt> {
    Some(refined(
        surface,
        chart,
        method,
        first_map(surface, chart, method, cfg.portable_solves)?,
        cfg,
    ))
}

/// [`attempt`] from the chart's first map.
fn refined(
    surface: &Surface,
    chart: &ChartMesh,
    method: Method,
    first: FirstMap,
    cfg: &ParamConfig,
) -> Attempt {
    let FirstMap {
        pos,
        mut uv,
        check,
        distortion: first,
    } = first;
    let mut rect_sides = (0.0, 0.0);
    let mut pocket = 0.0;
    let mut refiner = None;
    let (stretch, conformal) = if check.is_valid() {
        if method == Method::Lscm {
            refiner = refiner_for(&pos, chart, cfg).map(Arc::new);
            uv = finish(
                surface,
                chart,
                uv,
                cfg,
                cfg.refine_iterations.min(DECIDE_ITERATIONS),
                refiner.as_deref(),
            );
        }
        rect_sides = crate::pack::min_rect(&uv);
        if cfg.sprawl_pocket > 0.0 {
            pocket = crate::pack::pockets(&uv, &chart.boundary)
                .into_iter()
                .filter(|&(a, mouth)| a >= POCKET_DEPTH * mouth * mouth)
                .map(|(a, _)| a)
                .fold(0.0, f64::max);
        }
        stretch_and_conformal(surface, chart, &uv)
    } else {
        (f64::INFINITY, f64::INFINITY)
    };
    Attempt {
        uv,
        check,
        stretch,
        conformal,
        first,
        rect_sides,
        pocket,
        refiner,
    }
}

/// The chart's refinement problem, when refinement is on and the chart has one to solve.
fn refiner_for(pos: &[[f64; 3]], ch: &ChartMesh, cfg: &ParamConfig) -> Option<Refiner> {
    if cfg.refine_iterations == 0 || ch.faces.len() < 2 {
        return None;
    }
    Refiner::new(pos, &ch.faces, cfg.portable_solves)
}

/// Scales a valid map to the 3D area, then minimises the distortion energy from there with
/// `refiner` (the chart's, from [`refiner_for`]; none: no refinement); a refined map that is
/// not valid is dropped in favour of the one it started from.
fn finish(
    surface: &Surface,
    ch: &ChartMesh,
    mut start: Vec<[f64; 2]>,
    cfg: &ParamConfig,
    iterations: u32,
    refiner: Option<&Refiner>,
) -> Vec<[f64; 2]> {
    normalise(surface, ch, &mut start);
    let Some(refiner) = refiner.filter(|_| iterations > 0) else {
        return start;
    };
    let Some(mut r) = refiner.run(&start, cfg.angle_area_weight, iterations) else {
        return start;
    };
    if validate::check_chart(&ch.faces, &r, &ch.boundary).is_valid() {
        normalise(surface, ch, &mut r);
        r
    } else {
        start
    }
}

/// Flattens every chart (see the module docs).
pub fn flatten(
    mesh: &Mesh,
    surface: &Surface,
    topo: &Topology,
    charts: &Charts,
    seg_cfg: &SegmentConfig,
    cfg: &ParamConfig,
) -> Result<Flattened, ParamError> {
    let geom = segment::FaceGeom::new(mesh, surface, topo, seg_cfg);
    flatten_with(&geom, surface, topo, charts, seg_cfg.max_charts, cfg)
}

/// [`flatten`] with the surface's [`segment::FaceGeom`] (for `seg_cfg`) already built, and
/// `seg_cfg.max_charts` as `max_charts`.
///
/// `max_charts` (0: none) is the user's cap on islands, which the segmentation honoured but
/// the splits for the limits (`max_chart_stretch`, `sprawl_*`, ...) would exceed: once
/// nothing needs splitting, charts over the cap are merged into neighbours, smallest first,
/// wherever the union's map is valid, the merges that add the least distortion first, and
/// no more splits for the limits follow. Merging cannot join separate components or cross
/// a constraint edge, so a surface of more components than the cap ends above it.
pub fn flatten_with(
    geom: &segment::FaceGeom,
    surface: &Surface,
    topo: &Topology,
    charts: &Charts,
    max_charts: u32,
    cfg: &ParamConfig,
) -> Result<Flattened, ParamError> {
    let off_at_zero = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
    let (limit, conformal_limit) = (
        off_at_zero(cfg.max_chart_stretch),
        off_at_zero(cfg.max_chart_conformal),
    );
    let initial = cut::connected_charts(&topo.twin, charts);
    let initial_count = initial.count as usize;
    let mut labels = initial.clone();
    // Per face, how often the charts it was in were split: for the limits (stretch, sprawl,
    // length; index 0) and to repair invalid maps (index 1). Each count has its own cap: with
    // one count, the repair splits of a piece whose maps kept crossing used up the halvings
    // its pieces then needed for stretch, and they were kept at L2 stretch 1.14-1.48 (CGAL's
    // polygon_mesh, 32k faces: per-chart L2 1.0205 -> 1.0012 counted apart, 167 -> 169
    // charts; b9: 1.0079 -> 1.0032, 437 -> 460 charts).
    let mut depth = vec![[0u32; 2]; surface.faces.len()];
    // Per face, the long side of the chart it was in when that chart was split for its
    // length (infinite if it never was): a piece no shorter than that shows the mesh cannot
    // be cut across there (a strip of triangles as long as the chart), and is not split for
    // length again, which would only slice it into ever thinner strips.
    let mut split_length = vec![f64::INFINITY; surface.faces.len()];
    let mut repaired_initial = vec![false; initial_count];
    let mut cache: crate::hash::FastMap<Vec<u32>, Option<Attempt>> =
        crate::hash::FastMap::default();
    let mut cut_cache = cut::CutCache::default();
    let mut absorb_tried = absorb::Tried::default();
    // Merges down to `max_charts` refused (the union's map invalid), and whether they began.
    let mut cap_tried = absorb::Tried::default();
    let mut capping = false;
    let mut absorbed = 0;
    let total_area: f64 = geom.area.iter().sum();
    // A chart too long for the page (see `max_chart_length`) is split like a sprawling one:
    // its shape, not its map, is what the packer cannot use.
    let too_long = |a: &Attempt| {
        let (long, short) = a.rect_sides;
        cfg.max_chart_length > 0.0
            && long > cfg.max_chart_length * total_area.sqrt()
            && long > LENGTH_ASPECT * short
    };
    let hollow = |a: &Attempt, area: f64| {
        let rect_area = a.rect_sides.0 * a.rect_sides.1;
        rect_area > cfg.sprawl_share * total_area
            && (area < cfg.sprawl_fill * rect_area
                || (cfg.sprawl_pocket > 0.0 && a.pocket > cfg.sprawl_pocket * area))
    };
    let sprawls = |a: &Attempt, area: f64| hollow(a, area) || too_long(a);
    // Bends angles beyond `conformal_limit`, or holds too much of the mesh's angle
    // distortion.
    let bends = |a: &Attempt, area: f64| {
        a.conformal > conformal_limit
            || (cfg.max_chart_conformal_share > 0.0
                && (a.conformal - 1.0) * area > cfg.max_chart_conformal_share * total_area)
    };
    let needs_split =
        |a: &Attempt, area: f64| a.stretch > limit || bends(a, area) || sprawls(a, area);
    // Slits tried on stretched charts, by their faces: `Some` where they brought the chart
    // within the limits, so it is not split (see below).
    let mut slit_cache: crate::hash::FastMap<Vec<u32>, Option<slit::Slit>> =
        crate::hash::FastMap::default();
    // Mean-value maps already made of charts whose LSCM map is invalid past the split depth,
    // by their faces: the same map is the chart's fallback if it stays whole.
    let mut mean_value_cache: crate::hash::FastMap<Vec<u32>, Option<Attempt>> =
        crate::hash::FastMap::default();
    loop {
        let c = cut::cut_cached(surface, topo, &labels, &mut cut_cache)?;
        labels = cut::connected_charts(&topo.twin, &labels);
        // Charts a previous round already flattened (same faces, hence the same cut) are
        // not solved again: repair rounds only pay for the pieces they changed.
        // An invalid map's crossing, where repair will split it, is found from the map at
        // hand rather than by solving the chart again.
        let (results, crossings): (Vec<Option<Attempt>>, Vec<Option<FacePair>>) = largest_first(
            c.charts.iter().collect(),
            |ch| ch.faces.len(),
            |_, ch| match cache.get(&ch.face_surface) {
                Some(a) => (a.clone(), None),
                None => match attempt(surface, ch, Method::Lscm, cfg) {
                    Some(a) if a.check.is_valid() => (Some(a), None),
                    Some(a) => (None, crossing_faces(ch, &a.uv)),
                    None => (None, None),
                },
            },
        )
        .into_iter()
        .unzip();
        for (ch, r) in c.charts.iter().zip(&results) {
            cache
                .entry(ch.face_surface.clone())
                .or_insert_with(|| r.clone());
        }
        let areas: Vec<f64> = c
            .charts
            .iter()
            .map(|ch| ch.face_surface.iter().map(|&f| geom.area[f as usize]).sum())
            .collect();
        // A valid map stretched beyond the limits by cone points inside the chart is slit
        // open there instead of split, when that brings it within the limits and removes
        // most of its angle distortion too: that costs a seam, not a chart.
        if cfg.slit_conformal >= 0.0 {
            let rescued: Vec<Option<Option<slit::Slit>>> = largest_first(
                c.charts.iter().zip(&results).collect(),
                |(ch, _)| ch.faces.len(),
                |ci, (ch, r)| {
                    let a = r.as_ref()?;
                    let area = areas[ci];
                    if !needs_split(a, area)
                        || sprawls(a, area)
                        || slit_cache.contains_key(&ch.face_surface)
                    {
                        return None;
                    }
                    let fits = |b: &Attempt| {
                        !needs_split(b, area)
                            && b.conformal - 1.0 <= slit::RESCUE_SHARE * (a.conformal - 1.0)
                    };
                    Some(slit::slit_chart(
                        surface,
                        topo,
                        ci as u32,
                        ch,
                        a.first,
                        &slit::Goal::stretch(),
                        cfg,
                        &fits,
                    ))
                },
            );
            for (ch, r) in c.charts.iter().zip(rescued) {
                if let Some(r) = r {
                    slit_cache.insert(ch.face_surface.clone(), r);
                }
            }
        }
        let mut split_any = false;
        for (ci, r) in results.iter().enumerate() {
            let ch = &c.charts[ci];
            // Too long, and for nothing else, but no shorter than before its last split for
            // length: that split sliced it lengthwise, and so would the next.
            let sliced = |a: &Attempt| {
                let before = ch
                    .face_surface
                    .iter()
                    .map(|&f| split_length[f as usize])
                    .fold(0.0, f64::max);
                too_long(a)
                    && a.stretch <= limit
                    && !bends(a, areas[ci])
                    && !hollow(a, areas[ci])
                    && a.rect_sides.0 >= LENGTH_PROGRESS * before
            };
            // Valid and within the distortion limits: done. Valid but distorted: split while
            // the depth allows, else keep it (LSCM beats the fallback on distortion).
            let stretched = r
                .as_ref()
                .is_some_and(|a| needs_split(a, areas[ci]) && !sliced(a));
            let slit_open = slit_cache
                .get(&ch.face_surface)
                .is_some_and(|s| s.is_some());
            if r.is_some() && (!stretched || slit_open || capping) {
                continue;
            }
            let kind = usize::from(r.is_none());
            let d = ch
                .face_surface
                .iter()
                .map(|&f| depth[f as usize][kind])
                .max()
                .unwrap_or(0);
            // Past the depth cap, an invalid map is still split where the split takes a
            // defect out of the chart for good: across a hole (both halves have fewer holes:
            // a perforated sheet, whose slits close up flat), at a pinch, or between the two
            // boundary edges that cross (they end up in different pieces, which only shrink,
            // so this ends). Only a piece whose map flips without any of these falls back.
            // Measured on a CAD part (CGAL's b9, 10k faces): two pieces still crossed after 8
            // splits, and the fallback mapped them at L2 stretch 4.1 and 2.2 (the mesh's
            // per-chart L2 1.276); split on, none falls back (L2 1.008, 437 charts for 435).
            let defect = (r.is_none() && d >= MAX_SPLIT_DEPTH)
                .then(|| {
                    cut::across_hole(surface, topo, &geom.centroid, &ch.face_surface)
                        .or_else(|| cut::pinch(surface, topo, &ch.face_surface))
                        .or(crossings[ci])
                        .or_else(|| boundary_crossing_faces(surface, ch, cfg.portable_solves))
                })
                .flatten();
            let small = ch.face_surface.len() <= SMALL_SPLIT_FACES;
            // Past the cap with no defect to split at, a piece goes to the mean-value map; one
            // that map cannot flatten either (its far end squeezed below the degenerate area)
            // is split on, and its pieces only shrink, so this ends. Capping to `max_charts`
            // merges and re-splits charts, and the depth the merged faces carry runs out: with
            // max_charts = 5, CGAL's bull and femur each kept a piece of 1000 faces whose LSCM
            // map flipped and whose mean-value map had degenerate triangles, and failed.
            let mut hopeless = || {
                mean_value_cache
                    .entry(ch.face_surface.clone())
                    .or_insert_with(|| attempt(surface, ch, Method::MeanValue, cfg))
                    .as_ref()
                    .is_none_or(|a| !a.check.is_valid())
            };
            let can_split =
                (d < MAX_SPLIT_DEPTH || defect.is_some() || small || (r.is_none() && hopeless()))
                    && ch.face_surface.len() > 1;
            if can_split || r.is_none() {
                for &f in &ch.face_surface {
                    repaired_initial[initial.face_chart[f as usize] as usize] = true;
                }
            }
            if can_split {
                // An invalid map whose chart pinches is split at the pinch, where its boundary
                // touches itself; one whose boundary crosses itself, between the two crossing
                // edges (a cut elsewhere leaves them in one half, which stays invalid and is
                // split again and again); any other chart along a short cut.
                let seeds = r.is_none().then(|| {
                    defect
                        .or_else(|| cut::pinch(surface, topo, &ch.face_surface))
                        .or(crossings[ci])
                        .or_else(|| boundary_crossing_faces(surface, ch, cfg.portable_solves))
                });
                match seeds {
                    Some(Some(seeds)) => segment::split_faces_between(
                        geom,
                        &topo.twin,
                        &mut labels,
                        &ch.face_surface,
                        seeds,
                    ),
                    _ => segment::split_faces(geom, &topo.twin, &mut labels, &ch.face_surface),
                };
                for &f in &ch.face_surface {
                    depth[f as usize][kind] = d + 1;
                }
                if let Some(a) = r.as_ref().filter(|a| too_long(a)) {
                    for &f in &ch.face_surface {
                        split_length[f as usize] = a.rect_sides.0;
                    }
                }
                split_any = true;
            }
        }
        if split_any {
            continue;
        }
        // Merges: small charts absorbed where that costs nothing, then, over `max_charts`,
        // any valid union, the cheapest first, until the cap is met.
        let over = match max_charts {
            0 => 0,
            m => c.charts.len().saturating_sub(m as usize),
        };
        let phases = [
            (cfg.absorb_share > 0.0)
                .then_some((absorb::Bound::Limits, cfg.absorb_share * total_area)),
            (over > 0).then_some((absorb::Bound::Valid, f64::INFINITY)),
        ];
        let mut merged = false;
        for (bound, max_area) in phases.into_iter().flatten() {
            // Merging down to the cap ends the splits for the limits, which would undo it.
            capping |= bound == absorb::Bound::Valid;
            let tried = match bound {
                absorb::Bound::Limits => &mut absorb_tried,
                absorb::Bound::Valid => &mut cap_tried,
            };
            let members: Vec<&[u32]> = c.charts.iter().map(|ch| &ch.face_surface[..]).collect();
            let proposals = absorb::proposals(
                geom,
                &topo.twin,
                &labels.face_chart,
                &members,
                &areas,
                max_area,
                tried,
            );
            let trials: Vec<Option<absorb::Merged>> = largest_first(
                proposals.clone(),
                |p| members[p.small].len() + members[p.host].len(),
                |_, p| {
                    absorb::try_merge(
                        surface,
                        topo,
                        p,
                        &members,
                        &results,
                        &areas,
                        cfg,
                        &needs_split,
                        bound,
                    )
                },
            );
            let mut held = Vec::new();
            for (p, t) in proposals.into_iter().zip(trials) {
                match t {
                    Some(m) => held.push((p, m)),
                    None => tried.insert(members[p.small], members[p.host]),
                }
            }
            if bound == absorb::Bound::Valid {
                // The cheaper half per round: the rest are proposed again beside the new
                // unions, where a cheaper merge may have appeared.
                held.sort_by(|a, b| a.1.added.total_cmp(&b.1.added));
                held.truncate(over.min(held.len().div_ceil(2)));
            }
            for (
                p,
                absorb::Merged {
                    mesh, cuts, map, ..
                },
            ) in held
            {
                let host_label = labels.face_chart[members[p.host][0] as usize];
                let d = members[p.small]
                    .iter()
                    .chain(members[p.host])
                    .map(|&f| depth[f as usize])
                    .fold([0, 0], |m, d| [m[0].max(d[0]), m[1].max(d[1])]);
                for &f in members[p.small].iter().chain(members[p.host]) {
                    labels.face_chart[f as usize] = host_label;
                    depth[f as usize] = d;
                }
                cache.insert(mesh.face_surface.clone(), Some(map));
                cut_cache.insert(mesh.face_surface.clone(), (mesh, cuts));
                merged = true;
                absorbed += 1;
            }
            if merged {
                break;
            }
        }
        if merged {
            continue;
        }
        // No more splits: the remaining bad charts take the convex fallback.
        let mut uv = Vec::with_capacity(c.charts.len());
        let mut method = Vec::with_capacity(c.charts.len());
        let mut checks = Vec::with_capacity(c.charts.len());
        let fallbacks: Vec<Option<Attempt>> = largest_first(
            c.charts.iter().zip(&results).collect(),
            |(ch, _)| ch.faces.len(),
            |_, (ch, r)| {
                if r.is_none() {
                    match mean_value_cache.get(&ch.face_surface) {
                        Some(made) => made.clone(),
                        None => attempt(surface, ch, Method::MeanValue, cfg),
                    }
                } else {
                    None
                }
            },
        );
        // Charts that keep their LSCM map and bend its angles are slit where that helps.
        let (mut c, mut results) = (c, results);
        if cfg.slit_conformal >= 0.0 {
            let slits: Vec<Option<slit::Slit>> = largest_first(
                c.charts.iter().zip(&results).collect(),
                |(ch, _)| ch.faces.len(),
                |ci, (ch, r)| {
                    if let Some(Some(rescued)) = slit_cache.get(&ch.face_surface) {
                        return Some(rescued.clone());
                    }
                    let area = areas[ci];
                    let fits = |b: &Attempt| !needs_split(b, area);
                    slit::slit_chart(
                        surface,
                        topo,
                        ci as u32,
                        ch,
                        r.as_ref()?.first,
                        &slit::Goal::angles(cfg.slit_conformal),
                        cfg,
                        &fits,
                    )
                },
            );
            for (ci, s) in slits.into_iter().enumerate() {
                if let Some(s) = s {
                    c.interior_cuts += s.seams.len();
                    c.seams.extend(s.seams);
                    c.charts[ci] = s.chart;
                    results[ci] = Some(s.map);
                }
            }
            c.seams.sort_unstable();
        }
        for (ci, (r, fb)) in results.into_iter().zip(fallbacks).enumerate() {
            let (a, m) = match (r, fb) {
                (Some(a), _) => (a, Method::Lscm),
                (None, Some(a)) if a.check.is_valid() => (a, Method::MeanValue),
                (None, fb) => {
                    return Err(ParamError::Invalid {
                        chart: ci as u32,
                        check: fb.map(|a| a.check).unwrap_or_default(),
                    });
                }
            };
            uv.push((a.uv, a.refiner));
            method.push(m);
            checks.push(a.check);
        }
        // LSCM maps had their first refinement iterations when tried; they get the rest now,
        // and the fallback's maps all of them.
        let uv: Vec<Vec<[f64; 2]>> = largest_first(
            c.charts.iter().zip(uv).zip(&method).collect(),
            |((ch, _), _)| ch.faces.len(),
            |_, ((ch, (uv, refiner)), m)| match m {
                Method::Lscm => {
                    let rest = cfg.refine_iterations.saturating_sub(DECIDE_ITERATIONS);
                    finish(surface, ch, uv, cfg, rest, refiner.as_deref())
                }
                Method::MeanValue => {
                    let refiner = refiner_for(&chart_positions(surface, ch), ch, cfg);
                    finish(
                        surface,
                        ch,
                        uv,
                        cfg,
                        cfg.refine_iterations,
                        refiner.as_ref(),
                    )
                }
            },
        );
        let added = (c.charts.len() + absorbed).saturating_sub(initial_count);
        return Ok(Flattened {
            charts: labels,
            cut: c,
            uv,
            method,
            checks,
            repaired_charts: repaired_initial.iter().filter(|&&r| r).count(),
            added_charts: added,
            halved_charts: 0,
            absorbed_charts: absorbed,
        });
    }
}

/// `f` of each of `items` (with its index), computed in parallel with the items taken
/// largest first (by `faces`, the size of the chart each stands for), results in `items`'
/// order. Chart sizes are uneven (one chart can hold a fifth of a scan's faces), and a large
/// chart started last keeps one core busy while the others wait.
fn largest_first<T: Send, R: Send>(
    items: Vec<T>,
    faces: impl Fn(&T) -> usize,
    f: impl Fn(usize, T) -> R + Sync + Send,
) -> Vec<R> {
    let mut tagged: Vec<(usize, T)> = items.into_iter().enumerate().collect();
    tagged.sort_by_key(|(i, t)| (std::cmp::Reverse(faces(t)), *i));
    let mut out: Vec<(usize, R)> = tagged
        .into_par_iter()
        .with_max_len(1)
        .map(|(i, t)| (i, f(i, t)))
        .collect();
    out.sort_unstable_by_key(|r| r.0);
    out.into_iter().map(|r| r.1).collect()
}

/// The surface faces on the two boundary edges that cross in the chart's LSCM map, when
/// they are two faces.
fn boundary_crossing_faces(
    surface: &Surface,
    ch: &ChartMesh,
    portable: bool,
) -> Option<(u32, u32)> {
    crossing_faces(ch, &first_map(surface, ch, Method::Lscm, portable)?.uv)
}

/// Two surface faces.
type FacePair = (u32, u32);

/// The surface faces on the two boundary edges that cross in the chart's map `uv`, when they
/// are two faces.
fn crossing_faces(ch: &ChartMesh, uv: &[[f64; 2]]) -> Option<FacePair> {
    let (i, j) = validate::boundary_crossing(uv, &ch.boundary)?;
    let (a, b) = (ch.boundary_face(i)?, ch.boundary_face(j)?);
    (a != b).then(|| (ch.face_surface[a as usize], ch.face_surface[b as usize]))
}

/// Scales a chart's UVs so their area equals the chart's 3D area (uniform texel density across
/// charts once packed) and moves its bounding box to the origin. Orientation is kept.
fn normalise(surface: &Surface, chart: &ChartMesh, uv: &mut [[f64; 2]]) {
    normalise_faces(&chart_positions(surface, chart), &chart.faces, uv);
}

/// [`normalise`] for a chart given as its positions and faces.
fn normalise_faces(pos: &[[f64; 3]], faces: &[[u32; 3]], uv: &mut [[f64; 2]]) {
    let (mut a3, mut auv) = (0.0, 0.0);
    for f in faces {
        let p = f.map(|v| pos[v as usize]);
        a3 += norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))) / 2.0;
        let t = f.map(|v| uv[v as usize]);
        auv += ((t[1][0] - t[0][0]) * (t[2][1] - t[0][1])
            - (t[1][1] - t[0][1]) * (t[2][0] - t[0][0]))
            .abs()
            / 2.0;
    }
    let k = if auv > 0.0 { (a3 / auv).sqrt() } else { 1.0 };
    let (mut lo0, mut lo1) = (f64::INFINITY, f64::INFINITY);
    for t in uv.iter() {
        lo0 = lo0.min(t[0] * k);
        lo1 = lo1.min(t[1] * k);
    }
    for t in uv.iter_mut() {
        *t = [t[0] * k - lo0, t[1] * k - lo1];
    }
}

/// The output mesh of a flattened surface, given each chart's placed UVs (`placed[c][v]` for
/// chart `c`'s local vertex `v`): one output vertex per (input vertex, chart vertex) pair, so
/// seams split vertices and every input attribute is carried along; faces in input order.
///
/// Faces cleanup set aside get UVs on a point of their host face's chart (corner 0 of the
/// host), or the origin when they have no host; with `drop_set_aside` they are left out.
pub fn output_mesh(
    mesh: &Mesh,
    surface: &Surface,
    set_aside: &[crate::mesh::clean::SetAside],
    flat: &Flattened,
    placed: &[Vec<[f64; 2]>],
    drop_set_aside: bool,
) -> crate::mesh::OutputMesh {
    const NONE: u32 = u32::MAX;
    let mut surface_of_input = vec![NONE; mesh.faces.len()];
    for (sf, &fi) in surface.face_source.iter().enumerate() {
        surface_of_input[fi as usize] = sf as u32;
    }
    // Chart and local face per surface face.
    let mut local_face = vec![(NONE, NONE); surface.faces.len()];
    for (c, ch) in flat.cut.charts.iter().enumerate() {
        for (lf, &sf) in ch.face_surface.iter().enumerate() {
            local_face[sf as usize] = (c as u32, lf as u32);
        }
    }
    let corner_uv = |fi: usize, k: usize| -> Option<[f64; 2]> {
        let sf = surface_of_input[fi];
        if sf == NONE {
            return None;
        }
        let (c, lf) = local_face[sf as usize];
        let lv = flat.cut.charts[c as usize].faces[lf as usize][k];
        Some(placed[c as usize][lv as usize])
    };
    let host_of: crate::hash::FastMap<u32, Option<u32>> =
        set_aside.iter().map(|s| (s.face, s.host)).collect();
    let mut ids: crate::hash::FastMap<(u32, u32, u32), u32> = crate::hash::FastMap::default();
    let mut out = crate::mesh::OutputMesh {
        vertex_source: Vec::new(),
        faces: Vec::with_capacity(mesh.faces.len()),
        face_source: Vec::with_capacity(mesh.faces.len()),
        uv: Some(Vec::new()),
    };
    let mut vertex =
        |out: &mut crate::mesh::OutputMesh, key: (u32, u32, u32), src: u32, uv: [f64; 2]| {
            *ids.entry(key).or_insert_with(|| {
                out.vertex_source.push(src);
                if let Some(u) = out.uv.as_mut() {
                    u.push([uv[0] as f32, uv[1] as f32]);
                }
                (out.vertex_source.len() - 1) as u32
            })
        };
    for (fi, (&sf, &tri)) in surface_of_input.iter().zip(&mesh.faces).enumerate() {
        let mut face = [0u32; 3];
        if sf != NONE {
            let (c, lf) = local_face[sf as usize];
            for k in 0..3 {
                let lv = flat.cut.charts[c as usize].faces[lf as usize][k];
                let uv = placed[c as usize][lv as usize];
                face[k] = vertex(&mut out, (tri[k], c, lv), tri[k], uv);
            }
        } else {
            if drop_set_aside {
                continue;
            }
            let host = host_of.get(&(fi as u32)).copied().flatten();
            let uv = host
                .and_then(|h| corner_uv(h as usize, 0))
                .unwrap_or([0.0, 0.0]);
            for k in 0..3 {
                // Keyed by the face itself: these corners share nothing with charts.
                face[k] = vertex(&mut out, (tri[k], NONE, fi as u32), tri[k], uv);
            }
        }
        out.faces.push(face);
        out.face_source.push(fi as u32);
    }
    out
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A jittered planar grid in 3D, tilted out of the xy plane.
    fn tilted_grid(n: u32) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, Vec<u32>) {
        let nf = n as f64;
        grid_surface(n, |u, v| {
            let (i, j) = ((u * nf).round() as u32, (v * nf).round() as u32);
            let interior = i > 0 && i < n && j > 0 && j < n;
            let jitter = 0.3 * ((i * 7 + j * 3) % 5) as f64 / 5.0 * f64::from(interior);
            let (x, y) = (u * nf + jitter, v * nf);
            // Plane spanned by (1,0,1)/√2 and (0,1,0).
            [x / 2f64.sqrt(), y, x / 2f64.sqrt()]
        })
    }

    fn stretch_and_conformal(
        pos: &[[f64; 3]],
        faces: &[[u32; 3]],
        uv: &[[f64; 2]],
    ) -> crate::metrics::Distortion {
        let xyz: Vec<_> = faces.iter().map(|f| f.map(|v| pos[v as usize])).collect();
        let t: Vec<_> = faces.iter().map(|f| f.map(|v| uv[v as usize])).collect();
        crate::metrics::distortion(&xyz, &t, &vec![0; faces.len()])
    }

    #[test]
    fn lscm_maps_a_planar_chart_isometrically() {
        let (pos, faces, boundary) = tilted_grid(8);
        let uv = lscm::lscm(&pos, &faces, &boundary, true).unwrap();
        let d = stretch_and_conformal(&pos, &faces, &uv);
        assert!((d.stretch_l2.unwrap() - 1.0).abs() < 1e-9, "{d:?}");
        assert!((d.stretch_linf.unwrap() - 1.0).abs() < 1e-9, "{d:?}");
        assert!((d.conformal_max.unwrap() - 1.0).abs() < 1e-9, "{d:?}");
        assert!(validate::check_chart(&faces, &uv, &boundary).is_valid());
        // Pinned at 3D scale: isometric without rescaling.
        let a3: f64 = faces
            .iter()
            .map(|f| {
                let p = f.map(|v| pos[v as usize]);
                norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))) / 2.0
            })
            .sum();
        let auv: f64 = faces
            .iter()
            .map(|f| {
                validate::orient(uv[f[0] as usize], uv[f[1] as usize], uv[f[2] as usize]) / 2.0
            })
            .sum();
        assert!((a3 - auv).abs() < 1e-9 * a3, "{a3} vs {auv}");
    }

    #[test]
    fn mean_value_map_is_valid_on_a_planar_chart() {
        let (pos, faces, boundary) = tilted_grid(8);
        let uv = convex::mean_value(&pos, &faces, &boundary, true).unwrap();
        assert!(validate::check_chart(&faces, &uv, &boundary).is_valid());
    }

    /// A (u, v)-grid surface with its boundary loop, counter-clockwise in (u, v).
    pub(crate) fn grid_surface(
        n: u32,
        f: impl Fn(f64, f64) -> [f64; 3],
    ) -> (Vec<[f64; 3]>, Vec<[u32; 3]>, Vec<u32>) {
        let m = crate::mesh::primitives::patch(n, f);
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let mut b = Vec::new();
        for i in 0..n {
            b.push(id(i, 0));
        }
        for j in 0..n {
            b.push(id(n, j));
        }
        for i in (1..=n).rev() {
            b.push(id(i, n));
        }
        for j in (1..=n).rev() {
            b.push(id(0, j));
        }
        (m.positions, m.faces, b)
    }

    /// The refinement lowers the stretch of a strongly curved chart, which LSCM maps far from
    /// area-preserving. Eq. (9) as it stands rewards growing most of such a map, its area term
    /// being bounded where triangles grow, and the iterations left charts more stretched than
    /// they started; taken at the map scaled to the chart's area, it cannot.
    #[test]
    fn refinement_lowers_the_stretch_of_charts_lscm_maps_far_from_area_preserving() {
        // Tubes cut open along their length, narrowing along it (a leg, a horn): a conformal
        // map's scale changes exponentially along the axis as the radius narrows.
        for (taper, turn) in [(20.0f64, 0.8f64), (50.0, 0.9), (100.0, 0.6)] {
            let (pos, faces, b) = grid_surface(32, |u, v| {
                let r = 1.0 / (1.0 + taper * v * v);
                let a = u * turn * std::f64::consts::TAU;
                [r * a.cos(), r * a.sin(), 6.0 * v]
            });
            // LSCM's map scaled to the chart's area, as flattening starts the refinement.
            let mut start = lscm::lscm(&pos, &faces, &b, true).unwrap();
            normalise_faces(&pos, &faces, &mut start);
            let before = stretch_and_conformal(&pos, &faces, &start)
                .stretch_l2
                .unwrap();
            for iterations in [5, 10, 20] {
                let uv = refine::refine(&pos, &faces, &start, 0.98, iterations, true).unwrap();
                assert!(validate::check_chart(&faces, &uv, &b).is_valid());
                let after = stretch_and_conformal(&pos, &faces, &uv).stretch_l2.unwrap();
                assert!(
                    after < before,
                    "taper {taper}, {iterations} iterations: {before} -> {after}"
                );
                // And by most of the way, with the iterations flattening spends (1.03-1.51
                // down to 1.002-1.008 here; 1.36 went to 1.83 in 5 iterations before).
                if iterations == 20 {
                    assert!(after - 1.0 < 0.25 * (before - 1.0), "{before} -> {after}");
                }
            }
        }
    }

    /// A large curved patch (a terrain tile) that LSCM maps far from area-preserving is
    /// refined close to where the refinement converges: 20 iterations (taken on while they
    /// are fast) leave at most three times the stretch excess 400 do (LSCM: 50 times; 20
    /// iterations without going on: 6.8 times).
    #[test]
    fn refinement_goes_on_while_a_patch_is_far_from_converged() {
        let (pos, faces, b) = grid_surface(80, |u, v| {
            let (x, y) = (10.0 * u, 10.0 * v);
            let z = 0.6 * (0.9 * x).sin() * (0.7 * y).cos()
                + 0.25 * (2.3 * x + 1.1 * y).sin()
                + 0.08 * (7.1 * x).sin() * (6.3 * y).sin();
            [x, y, z]
        });
        let start = lscm::lscm(&pos, &faces, &b, true).unwrap();
        let excess = |iterations| {
            let uv = refine::refine(&pos, &faces, &start, 0.98, iterations, true).unwrap();
            assert!(validate::check_chart(&faces, &uv, &b).is_valid());
            stretch_and_conformal(&pos, &faces, &uv).stretch_l2.unwrap() - 1.0
        };
        let lscm_excess = stretch_and_conformal(&pos, &faces, &start)
            .stretch_l2
            .unwrap()
            - 1.0;
        let (few, converged) = (excess(20), excess(400));
        assert!(
            few <= 3.0 * converged,
            "{few} vs {converged} (LSCM {lscm_excess})"
        );
    }

    #[test]
    fn lscm_unrolls_a_cylinder_patch_isometrically() {
        // Developable: the conformal map is an isometry up to the discretisation of the chords.
        let (pos, faces, b) = grid_surface(24, |u, v| {
            let a = u * 2.5;
            [a.cos(), a.sin(), 2.0 * v]
        });
        let uv = lscm::lscm(&pos, &faces, &b, true).unwrap();
        let d = stretch_and_conformal(&pos, &faces, &uv);
        assert!(d.conformal_max.unwrap() < 1.0 + 1e-9, "{d:?}");
        assert!(d.stretch_l2.unwrap() < 1.0 + 1e-9, "{d:?}");
    }

    #[test]
    fn lscm_maps_a_spherical_cap_near_conformally_with_area_distortion() {
        // A cap of the unit sphere (a gnomonic grid over ±67°): a smooth conformal map exists,
        // so LSCM's discrete conformal error must shrink under refinement, while area cannot be
        // preserved at all.
        let cap = |n: u32| {
            let (pos, faces, b) = grid_surface(n, |u, v| {
                let (x, y) = (((u - 0.5) * 2.4).tan(), ((v - 0.5) * 2.4).tan());
                let l = (1.0 + x * x + y * y).sqrt();
                [x / l, y / l, 1.0 / l]
            });
            let uv = lscm::lscm(&pos, &faces, &b, true).unwrap();
            assert!(validate::check_chart(&faces, &uv, &b).is_valid());
            stretch_and_conformal(&pos, &faces, &uv)
        };
        let (coarse, fine) = (cap(16), cap(32));
        let (ec, ef) = (
            coarse.conformal_mean.unwrap() - 1.0,
            fine.conformal_mean.unwrap() - 1.0,
        );
        assert!(ef < 0.03 && ef < 0.7 * ec, "conformal error {ec} -> {ef}");
        assert!(fine.area_l2.unwrap() > 0.03, "{fine:?}");
        assert!(fine.angle_l2.unwrap() < 1e-3, "{fine:?}");
    }
}
