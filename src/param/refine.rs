//! Distortion-energy refinement: the seed paper's eq. (9) ("Parameterization of triangulated
//! surface meshes based on constraints of distortion energy optimization"),
//! E(T) = ε·|∂f/∂u + i ∂f/∂v|² + (1 − ε)·|det I − 1|², minimised from the LSCM (or convex)
//! start with an injectivity-preserving solver.
//!
//! f maps a UV triangle onto its 3D triangle (in the triangle's own plane). With G the 2×2
//! Jacobian of the inverse map (3D → UV, linear in the UVs) and D = det G:
//! |f_u + i f_v|² = ((G₂₂ − G₁₁)² + (G₁₂ + G₂₁)²) / D² (zero exactly for similarities) and
//! det I = det(J)² = 1 / D² (one exactly when area is kept). Each triangle's energy is weighted
//! by its 3D area; ε trades angle against area preservation. The sum is taken at the map
//! scaled to the chart's 3D area (see [`area_scale`]), so no step gains by growing or
//! shrinking the whole map. Both terms grow without bound as D → 0, and the line search never
//! lets any D reach 0: every step is capped at 90% of the first step at which some triangle
//! would flip (a quadratic in the step length per triangle), so the map stays flip-free
//! throughout. L-BFGS gives the directions, with the
//! chart's Dirichlet Laplacian as its initial inverse Hessian: near a good map the energy
//! curves like a Laplacian, so the preconditioned iteration moves the whole chart at once
//! instead of diffusing a correction a ring of triangles per step, and converges in a fraction
//! of the iterations plain L-BFGS needs.

use faer::prelude::*;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use rayon::prelude::*;

use super::adjacency::Adjacency;
use super::sparse::Cholesky;
use crate::geom::{cross, dot, norm, normalize, sub};

/// The factorised Dirichlet Laplacian K = Σ_T A_T G_Tᵀ G_T (G_T the gradient of a linear
/// function on T), plus a tiny multiple of the identity for its constant null space (the
/// energy's gradient has no constant part, as the energy ignores translation).
struct Precond {
    llt: Cholesky,
    /// K's lower triangle, for products K·s.
    lower: Vec<(u32, u32, f64)>,
}

impl Precond {
    fn new(tris: &[Tri], n: usize, portable: bool) -> Option<Precond> {
        let faces: Vec<[u32; 3]> = tris.iter().map(|t| t.v.map(|v| v as u32)).collect();
        let adj = Adjacency::new(n, &faces);
        let mut entry = vec![0.0; adj.len()];
        for (t, f) in tris.iter().zip(&faces) {
            let m = &t.pinv;
            // Gradient coefficients (x and y components) of corners a, b, c.
            let g = [
                [-(m[0][0] + m[1][0]), -(m[0][1] + m[1][1])],
                [m[0][0], m[0][1]],
                [m[1][0], m[1][1]],
            ];
            for i in 0..3 {
                for j in 0..3 {
                    entry[adj.slot(f[i], f[j])] += t.area * (g[i][0] * g[j][0] + g[i][1] * g[j][1]);
                }
            }
        }
        let diag: Vec<f64> = (0..n as u32).map(|v| entry[adj.slot(v, v)]).collect();
        let mean = diag.iter().sum::<f64>() / n.max(1) as f64;
        if !(mean.is_finite() && mean > 0.0) {
            return None;
        }
        // The lower triangle, column by column, rows ascending.
        let (mut col_ptr, mut row_idx, mut val) = (vec![0], Vec::new(), Vec::new());
        let mut lower = Vec::with_capacity(adj.len().div_ceil(2));
        for j in 0..n as u32 {
            for (s, i) in adj.row(j).filter(|&(_, i)| i >= j) {
                let k = if i == j {
                    entry[s] + 1e-8 * mean
                } else {
                    entry[s]
                };
                row_idx.push(i as usize);
                val.push(k);
                lower.push((i, j, k));
            }
            col_ptr.push(row_idx.len());
        }
        let symbolic = SymbolicSparseColMat::<usize>::new_checked(n, n, col_ptr, None, row_idx);
        let k = SparseColMat::<usize, f64>::new(symbolic, val);
        let llt = Cholesky::new(k.as_ref(), portable)?;
        Some(Precond { llt, lower })
    }

    /// sᵀ K s.
    fn quadratic(&self, s: &[[f64; 2]]) -> f64 {
        self.lower
            .iter()
            .map(|&(i, j, k)| {
                let (a, b) = (s[i as usize], s[j as usize]);
                let d = a[0] * b[0] + a[1] * b[1];
                if i == j { k * d } else { 2.0 * k * d }
            })
            .sum()
    }

    /// K⁻¹ applied to u and v separately.
    fn apply(&self, q: &mut [[f64; 2]]) {
        let n = q.len();
        let mut b = Mat::<f64>::from_fn(n, 2, |i, c| q[i][c]);
        self.llt.solve_in_place(b.as_mut());
        for (i, v) in q.iter_mut().enumerate() {
            *v = [b[(i, 0)], b[(i, 1)]];
        }
    }
}

/// Per-triangle constants: the inverse of the triangle's local-frame edge matrix, its area.
struct Tri {
    v: [usize; 3],
    /// P⁻¹ as [[α, β], [γ, δ]].
    pinv: [[f64; 2]; 2],
    area: f64,
}

fn setup(positions: &[[f64; 3]], faces: &[[u32; 3]]) -> Option<Vec<Tri>> {
    faces
        .iter()
        .map(|f| {
            let p = f.map(|v| positions[v as usize]);
            let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
            let n = cross(e1, e2);
            let d = norm(n);
            if d <= 0.0 {
                return None;
            }
            let x = normalize(e1);
            let y = normalize(cross(n, e1));
            // P = [[x2 − x1, x3 − x1], [y2 − y1, y3 − y1]] in the local frame.
            let m = [[dot(e1, x), dot(e2, x)], [dot(e1, y), dot(e2, y)]];
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            if det.abs() <= 0.0 {
                return None;
            }
            let pinv = [
                [m[1][1] / det, -m[0][1] / det],
                [-m[1][0] / det, m[0][0] / det],
            ];
            Some(Tri {
                v: f.map(|v| v as usize),
                pinv,
                area: d / 2.0,
            })
        })
        .collect()
}

/// G = Q P⁻¹ for one triangle, Q its UV edge matrix.
fn jac(t: &Tri, uv: &[[f64; 2]]) -> [f64; 4] {
    let [a, b, c] = t.v.map(|i| uv[i]);
    let q = [[b[0] - a[0], c[0] - a[0]], [b[1] - a[1], c[1] - a[1]]];
    let m = &t.pinv;
    [
        q[0][0] * m[0][0] + q[0][1] * m[1][0],
        q[0][0] * m[0][1] + q[0][1] * m[1][1],
        q[1][0] * m[0][0] + q[1][1] * m[1][0],
        q[1][0] * m[0][1] + q[1][1] * m[1][1],
    ]
}

/// Energy of one triangle of the map scaled by `k` and, when `grad` is given, its gradient
/// (with respect to the unscaled UVs, `k` held fixed) written into it.
fn tri_energy(t: &Tri, uv: &[[f64; 2]], eps: f64, k: f64, grad: Option<&mut [[f64; 2]; 3]>) -> f64 {
    let [p, q, r, s] = jac(t, uv).map(|x| k * x);
    let d = p * s - q * r;
    if d <= 0.0 {
        return f64::INFINITY;
    }
    let n = (s - p).powi(2) + (q + r).powi(2);
    let d2 = d * d;
    let w = 1.0 / d2;
    let e1 = n / d2;
    let e2 = (w - 1.0).powi(2);
    let e = t.area * (eps * e1 + (1.0 - eps) * e2);
    if let Some(g) = grad {
        // ∂E/∂(p, q, r, s).
        let dd = [s, -r, -q, p];
        let dn = [-2.0 * (s - p), 2.0 * (q + r), 2.0 * (q + r), 2.0 * (s - p)];
        let mut de = [0.0; 4];
        for i in 0..4 {
            let d_e1 = dn[i] / d2 - 2.0 * n / (d2 * d) * dd[i];
            let d_e2 = 2.0 * (w - 1.0) * (-2.0 / (d2 * d)) * dd[i];
            de[i] = k * t.area * (eps * d_e1 + (1.0 - eps) * d_e2);
        }
        // (p, q) depend on u, (r, s) on v: ∂p/∂u₂ = α, ∂p/∂u₃ = γ, ∂q/∂u₂ = β, ∂q/∂u₃ = δ.
        let m = &t.pinv;
        for (comp, (dx, dy)) in [(0usize, (de[0], de[1])), (1, (de[2], de[3]))] {
            let g2 = dx * m[0][0] + dy * m[0][1];
            let g3 = dx * m[1][0] + dy * m[1][1];
            g[1][comp] = g2;
            g[2][comp] = g3;
            g[0][comp] = -(g2 + g3);
        }
    }
    e
}

/// Charts with at least this many triangles evaluate their energy on several threads. The
/// largest chart of a scan is the critical path of flattening; small charts already run in
/// parallel with each other.
const PARALLEL_TRIS: usize = 4096;

/// Least triangles per parallel work item. Each triangle's terms are its own, and they are
/// summed in triangle order, so the split (which rayon adapts to the threads) changes no bit.
const CHUNK: usize = 1024;

/// Twice the signed UV area of one triangle.
fn twice_area(t: &Tri, uv: &[[f64; 2]]) -> f64 {
    let [a, b, c] = t.v.map(|i| uv[i]);
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The factor that scales the map to the chart's 3D area (`None` when its UV area is not
/// positive). Energy and gradient are taken at the map so scaled, which makes the energy
/// blind to scale: eq. (9)'s area term is bounded (by 1) where a triangle grows and unbounded
/// where it shrinks, so on a chart whose LSCM map is far from area-preserving, growing most
/// of the map (and shrinking the rest) lowered the energy while the map got worse by every
/// measure (a 588-face chart's L2 stretch went from 1.028 to 6.5 in 10 iterations; 19 of 679
/// corpus and sample charts came out more stretched than they went in). Returned with twice
/// the map's UV area, which the gradient needs too.
fn area_scale(tris: &[Tri], uv: &[[f64; 2]]) -> Option<(f64, f64)> {
    let (mut twice_uv, mut surface) = (0.0, 0.0);
    for t in tris {
        twice_uv += twice_area(t, uv);
        surface += t.area;
    }
    (twice_uv > 0.0).then(|| ((2.0 * surface / twice_uv).sqrt(), twice_uv))
}

/// Eq. (9) summed over the chart, taken at the map scaled to the chart's area
/// ([`area_scale`]); infinite where a triangle is flipped or the map has no area.
fn energy(tris: &[Tri], uv: &[[f64; 2]], eps: f64) -> f64 {
    let Some((k, _)) = area_scale(tris, uv) else {
        return f64::INFINITY;
    };
    if tris.len() < PARALLEL_TRIS {
        return tris.iter().map(|t| tri_energy(t, uv, eps, k, None)).sum();
    }
    // Per-triangle terms in parallel, summed in triangle order: the same bits as the serial
    // sum, whatever the thread count.
    // (Collected rather than written into a zeroed vector: on stanford-bunny the zeroing, here
    // and in `gradient`, cost 0.09 G instructions, against 0.54 G for the terms.)
    let terms: Vec<f64> = tris
        .par_iter()
        .with_min_len(CHUNK)
        .map(|t| tri_energy(t, uv, eps, k, None))
        .collect();
    terms.iter().sum()
}

/// [`energy`] and its gradient, written into `g`.
fn gradient(tris: &[Tri], uv: &[[f64; 2]], eps: f64, g: &mut [[f64; 2]]) -> f64 {
    g.iter_mut().for_each(|x| *x = [0.0; 2]);
    let Some((k, twice_uv)) = area_scale(tris, uv) else {
        return f64::INFINITY;
    };
    let scatter = |g: &mut [[f64; 2]], t: &Tri, corner: &[[f64; 2]; 3]| {
        for (k, &v) in t.v.iter().enumerate() {
            g[v][0] += corner[k][0];
            g[v][1] += corner[k][1];
        }
    };
    let mut e = 0.0;
    if tris.len() < PARALLEL_TRIS {
        for t in tris {
            let mut corner = [[0.0; 2]; 3];
            e += tri_energy(t, uv, eps, k, Some(&mut corner));
            scatter(g, t, &corner);
        }
    } else {
        // Each triangle's energy and corner gradients in parallel, then added up in triangle
        // order: the same sums as the serial loop, whatever the thread count.
        let terms: Vec<(f64, [[f64; 2]; 3])> = tris
            .par_iter()
            .with_min_len(CHUNK)
            .map(|t| {
                let mut corner = [[0.0; 2]; 3];
                (tri_energy(t, uv, eps, k, Some(&mut corner)), corner)
            })
            .collect();
        for (t, (te, corner)) in tris.iter().zip(&terms) {
            e += te;
            scatter(g, t, corner);
        }
    }
    // The scale depends on the map too: with h the gradient at k held fixed and A the UV
    // area, ∇E = h − (h·uv) ∇A / (2A) (A grows as the square of the map, so ∇A·uv = 2A and
    // ∇E·uv = 0: scaling the map is no direction of descent).
    let h_uv: f64 = g
        .iter()
        .zip(uv)
        .map(|(a, b)| a[0] * b[0] + a[1] * b[1])
        .sum();
    let c = h_uv / (2.0 * twice_uv);
    for t in tris {
        let [a, b, d] = t.v.map(|i| uv[i]);
        // ∂(2A)/∂ corner i = (y_{i+1} − y_{i+2}, x_{i+2} − x_{i+1}).
        let da = [
            [b[1] - d[1], d[0] - b[0]],
            [d[1] - a[1], a[0] - d[0]],
            [a[1] - b[1], b[0] - a[0]],
        ];
        for (corner, &v) in da.iter().zip(&t.v) {
            g[v][0] -= c * corner[0];
            g[v][1] -= c * corner[1];
        }
    }
    e
}

/// The largest step along `dir` before some triangle's orientation flips (∞ if none).
fn max_step(tris: &[Tri], uv: &[[f64; 2]], dir: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for t in tris {
        let [a, b, c] = t.v.map(|i| uv[i]);
        let [da, db, dc] = t.v.map(|i| dir[i]);
        // det(Q + s dQ) = A s² + B s + C, Q the UV edge matrix (orientation ∝ det Q).
        let (q00, q01, q10, q11) = (b[0] - a[0], c[0] - a[0], b[1] - a[1], c[1] - a[1]);
        let (d00, d01, d10, d11) = (db[0] - da[0], dc[0] - da[0], db[1] - da[1], dc[1] - da[1]);
        let aa = d00 * d11 - d01 * d10;
        let bb = q00 * d11 + d00 * q11 - q01 * d10 - d01 * q10;
        let cc = q00 * q11 - q01 * q10;
        let root = if aa.abs() < 1e-300 {
            if bb < 0.0 { -cc / bb } else { f64::INFINITY }
        } else {
            let disc = bb * bb - 4.0 * aa * cc;
            if disc < 0.0 {
                f64::INFINITY
            } else {
                let sq = disc.sqrt();
                let (r1, r2) = ((-bb - sq) / (2.0 * aa), (-bb + sq) / (2.0 * aa));
                [r1, r2]
                    .into_iter()
                    .filter(|&r| r > 0.0)
                    .fold(f64::INFINITY, f64::min)
            }
        };
        best = best.min(root);
    }
    best
}

/// Minimises eq. (9) from `uv` (which must be flip-free and counter-clockwise) for
/// `iterations` L-BFGS steps, more while they are fast (see [`EXTEND`]); returns the refined
/// UVs, never worse in energy than the start. `portable` as for [`Refiner::new`].
pub fn refine(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    uv: &[[f64; 2]],
    eps: f64,
    iterations: u32,
    portable: bool,
) -> Option<Vec<[f64; 2]>> {
    Refiner::new(positions, faces, portable)?.run(uv, eps, iterations)
}

/// One chart's refinement problem. Its triangle constants and factorised preconditioner
/// depend on the 3D triangles alone, so a chart refined in two passes (a few iterations to
/// judge the chart, the rest once it is kept) sets up and factorises once; and only when an
/// iteration needs it, so a chart that lies flat (whose map is already a minimum) never does.
pub struct Refiner {
    tris: Vec<Tri>,
    vertices: usize,
    precond: std::sync::OnceLock<Option<Precond>>,
    /// The preconditioner's factorisation does not depend on the CPU (see `sparse`).
    portable: bool,
}

impl Refiner {
    /// `None` when a triangle has no area. `portable`: the preconditioner's factorisation does
    /// not depend on the CPU (`[param] portable_solves`).
    pub fn new(positions: &[[f64; 3]], faces: &[[u32; 3]], portable: bool) -> Option<Refiner> {
        let tris = setup(positions, faces)?;
        Some(Refiner {
            tris,
            vertices: positions.len(),
            precond: std::sync::OnceLock::new(),
            portable,
        })
    }

    /// [`refine`] on this chart, `uv` over its vertices.
    pub fn run(&self, uv: &[[f64; 2]], eps: f64, iterations: u32) -> Option<Vec<[f64; 2]>> {
        let precond = || {
            self.precond
                .get_or_init(|| Precond::new(&self.tris, self.vertices, self.portable))
                .as_ref()
        };
        lbfgs(&self.tris, precond, uv, eps, iterations)
    }
}

/// An L-BFGS curvature pair: step s, gradient change y, and ρ = 1 / yᵀs.
type Pair = (Vec<[f64; 2]>, Vec<[f64; 2]>, f64);

/// Energy per unit of area below which a map is as good as optimal: angles within about 1e-6
/// of conformal, areas within 1e-6 of their 3D size.
const NEGLIGIBLE: f64 = 1e-12;

/// An iteration that lowers the energy by more than this share is fast: the refinement goes
/// on past its iterations while they are, up to [`EXTEND`] times as many.
const FAST: f64 = 0.01;

/// How many times its iterations a refinement may run while they are fast. A chart LSCM
/// leaves far from area-preserving (a large curved patch: a terrain, a scan's side) is still
/// losing a tenth of its energy per iteration after 20, where the corpus's charts have long
/// converged: a 45k-face terrain tile's map has L2 stretch 1.066 after 20 iterations and 1.004
/// after 60, so it was split into 6 charts; taken on while fast, it stays whole at 1.005
/// (utilization 0.72 -> 0.82).
const EXTEND: u32 = 4;

fn lbfgs<'p>(
    tris: &[Tri],
    precond: impl Fn() -> Option<&'p Precond>,
    uv: &[[f64; 2]],
    eps: f64,
    iterations: u32,
) -> Option<Vec<[f64; 2]>> {
    let n = uv.len();
    let mut x: Vec<[f64; 2]> = uv.to_vec();
    let mut g = vec![[0.0; 2]; n];
    let mut fx = gradient(tris, &x, eps, &mut g);
    if !fx.is_finite() {
        return None;
    }
    // The energy is an area-weighted sum of terms that vanish on an isometry, so this is as
    // good as zero: a chart that lies flat (a planar face, a developable patch) is done, where
    // its iterations went on halving noise, and on a 100k-face plane cost 600 ms.
    let negligible = NEGLIGIBLE * tris.iter().map(|t| t.area).sum::<f64>();
    if fx <= negligible {
        return Some(x);
    }
    let precond = precond();
    const M: usize = 8;
    // Curvature pairs (s, y) with ρ = 1 / yᵀs, oldest first. A pair's vectors are reused
    // once it leaves the history, as are the direction, trial point and new gradient: a
    // large chart's iteration would otherwise allocate (and the kernel zero) several
    // chart-sized vectors.
    let mut hist: std::collections::VecDeque<Pair> = std::collections::VecDeque::with_capacity(M);
    let (mut spare_s, mut spare_y) = (Vec::new(), Vec::new());
    let (mut q, mut trial, mut gn) = (Vec::new(), Vec::new(), vec![[0.0; 2]; n]);
    let mut alpha = [0.0; M];
    let dotv = |a: &[[f64; 2]], b: &[[f64; 2]]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| p[0] * q[0] + p[1] * q[1])
            .sum::<f64>()
    };
    let f0 = fx;
    let mut done = 0u32;
    while done < iterations.saturating_mul(EXTEND) {
        done += 1;
        // Two-loop recursion for the L-BFGS direction.
        q.clone_from(&g);
        let k = hist.len();
        for i in (0..k).rev() {
            let (s_i, y_i, rho) = &hist[i];
            alpha[i] = rho * dotv(s_i, &q);
            for (qj, yj) in q.iter_mut().zip(y_i) {
                qj[0] -= alpha[i] * yj[0];
                qj[1] -= alpha[i] * yj[1];
            }
        }
        // Initial inverse Hessian: γ K⁻¹ (or γ I without the Laplacian), γ from the newest
        // curvature pair (the secant condition sᵀ(K/γ)s = sᵀy); the first step is K⁻¹ times
        // the gradient as it is. Both scale with the chart (the energy grows with its area,
        // K does not), so a model in centimetres refines exactly as in metres. A first step
        // of unit length did not: it was a length in model units, a step past the whole
        // chart for a small model and a nudge for a large one, and spot scaled by 8 made
        // 28 charts where spot made 29.
        let newest = hist.back();
        match precond {
            Some(p) => {
                p.apply(&mut q);
                if let Some((s_j, y_j, _)) = newest {
                    let gamma = p.quadratic(s_j) / dotv(s_j, y_j);
                    q.iter_mut().for_each(|v| *v = [v[0] * gamma, v[1] * gamma]);
                }
            }
            None => {
                if let Some((s_j, y_j, _)) = newest {
                    let gamma = dotv(s_j, y_j) / dotv(y_j, y_j);
                    q.iter_mut().for_each(|v| *v = [v[0] * gamma, v[1] * gamma]);
                }
            }
        }
        for (i, (s_i, y_i, rho)) in hist.iter().enumerate() {
            let beta = rho * dotv(y_i, &q);
            for (qj, sj) in q.iter_mut().zip(s_i) {
                qj[0] += sj[0] * (alpha[i] - beta);
                qj[1] += sj[1] * (alpha[i] - beta);
            }
        }
        // The direction is −q.
        q.iter_mut().for_each(|v| *v = [-v[0], -v[1]]);
        let dir = &q;
        let slope = dotv(&g, dir);
        if slope >= 0.0 {
            // Not a descent direction: restart from steepest descent.
            hist.clear();
            continue;
        }
        // Step: at most 90% of the way to the first flip, then Armijo backtracking.
        let mut step = (0.9 * max_step(tris, &x, dir)).min(1.0);
        let mut accepted = false;
        for _ in 0..30 {
            trial.clear();
            trial.extend(
                x.iter()
                    .zip(dir)
                    .map(|(p, d)| [p[0] + step * d[0], p[1] + step * d[1]]),
            );
            let ft = energy(tris, &trial, eps);
            if ft.is_finite() && ft <= fx + 1e-4 * step * slope {
                accepted = true;
                break;
            }
            step *= 0.5;
        }
        if !accepted {
            break;
        }
        let fn_ = gradient(tris, &trial, eps, &mut gn);
        let (mut s, mut y) = (std::mem::take(&mut spare_s), std::mem::take(&mut spare_y));
        s.clear();
        s.extend(
            trial
                .iter()
                .zip(&x)
                .map(|(a, b)| [a[0] - b[0], a[1] - b[1]]),
        );
        y.clear();
        y.extend(gn.iter().zip(&g).map(|(a, b)| [a[0] - b[0], a[1] - b[1]]));
        let converged = (fx - fn_).abs() <= 1e-9 * fx.abs().max(negligible) || fn_ <= negligible;
        let sy = dotv(&s, &y);
        if sy > 1e-300 {
            if hist.len() == M
                && let Some((old_s, old_y, _)) = hist.pop_front()
            {
                (spare_s, spare_y) = (old_s, old_y);
            }
            hist.push_back((s, y, 1.0 / sy));
        } else {
            (spare_s, spare_y) = (s, y);
        }
        std::mem::swap(&mut x, &mut trial);
        std::mem::swap(&mut g, &mut gn);
        let slow = fx - fn_ < FAST * fx;
        fx = fn_;
        if converged || (done >= iterations && slow) {
            break;
        }
    }
    (fx <= f0).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gradient_matches_finite_differences() {
        let pos = [
            [0.0, 0.0, 0.0],
            [1.0, 0.1, 0.2],
            [0.2, 1.0, 0.4],
            [1.1, 1.2, -0.3],
        ];
        let faces = [[0, 1, 2], [1, 3, 2]];
        let uv = [[0.0, 0.0], [0.9, 0.1], [0.1, 1.1], [1.0, 1.3]];
        let tris = setup(&pos, &faces).unwrap();
        for eps in [0.0, 0.5, 1.0] {
            let mut g = vec![[0.0; 2]; 4];
            gradient(&tris, &uv, eps, &mut g);
            for v in 0..4 {
                for c in 0..2 {
                    let h = 1e-6;
                    let (mut a, mut b) = (uv, uv);
                    a[v][c] += h;
                    b[v][c] -= h;
                    let fd = (energy(&tris, &a, eps) - energy(&tris, &b, eps)) / (2.0 * h);
                    assert!(
                        (fd - g[v][c]).abs() < 1e-5 * fd.abs().max(1.0),
                        "eps {eps} v{v} c{c}: {fd} vs {}",
                        g[v][c]
                    );
                }
            }
        }
    }

    #[test]
    fn an_isometric_map_is_a_minimum_and_stays_put() {
        let pos = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let faces = [[0, 1, 2]];
        let uv = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let tris = setup(&pos, &faces).unwrap();
        assert!(energy(&tris, &uv, 0.5) < 1e-24);
        let r = refine(&pos, &faces, &uv, 0.5, 10, true).unwrap();
        for (a, b) in r.iter().zip(&uv) {
            assert!((a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12);
        }
        // A planar grid laid flat and turned, off by noise a solver leaves (1e-10 of its
        // size): nothing worth gaining, so the map comes back as it went in, not nudged by
        // iterations over rounding noise.
        let (pos, faces, _) = crate::param::tests::grid_surface(30, |u, v| [u, v * 1.3, 0.0]);
        let (c, s) = (0.6f64, 0.8f64);
        let mut noise = crate::pack::tests::rng(7);
        let uv: Vec<[f64; 2]> = pos
            .iter()
            .map(|p| {
                let (dx, dy) = (1e-10 * (noise() - 0.5), 1e-10 * (noise() - 0.5));
                [
                    c * p[0] - s * p[1] + 2.0 + dx,
                    s * p[0] + c * p[1] - 1.0 + dy,
                ]
            })
            .collect();
        assert_eq!(refine(&pos, &faces, &uv, 0.98, 20, true).unwrap(), uv);
    }

    /// On a curved chart the preconditioned iteration gets most of the way in a few steps:
    /// 20 iterations remove at least 95% of the energy above what 400 reach. (Plain L-BFGS
    /// leaves about a sixth: its corrections spread a ring of triangles per step.)
    #[test]
    fn refinement_converges_in_few_iterations() {
        let n = 40u32;
        let (pos, faces, _) = crate::param::tests::grid_surface(n, |u, v| {
            let (x, y) = (((u - 0.5) * 2.4).tan(), ((v - 0.5) * 2.4).tan());
            let l = (1.0 + x * x + y * y).sqrt();
            [x / l, y / l, 1.0 / l]
        });
        // Start: the planar grid, scaled to the cap's area (far from the optimum).
        let tris = setup(&pos, &faces).unwrap();
        let area: f64 = tris.iter().map(|t| t.area).sum();
        let k = area.sqrt();
        let start: Vec<[f64; 2]> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| [i as f64 / n as f64 * k, j as f64 / n as f64 * k]))
            .collect();
        let eps = 0.98;
        let e = |uv: &[[f64; 2]]| energy(&tris, uv, eps);
        let e0 = e(&start);
        let best = e(&refine(&pos, &faces, &start, eps, 400, true).unwrap());
        let few = e(&refine(&pos, &faces, &start, eps, 20, true).unwrap());
        assert!(best < e0, "{best} vs {e0}");
        let left = (few - best) / (e0 - best);
        assert!(
            left < 0.05,
            "20 iterations leave {left:.3} of the reducible energy"
        );
    }
}
