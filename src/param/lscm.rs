//! Least Squares Conformal Maps (Lévy, Petitjean, Ray & Maillot, SIGGRAPH 2002).
//!
//! Each triangle is laid out isometrically in its own plane; the map to UV is conformal on it
//! when ∂U/∂x + i ∂U/∂y = 0 with U = u + iv. The energy Σ_T |Σ_j c_j U_j|² / (2 · 2A_T) (c_j
//! the rotated opposite edge of corner j) is minimised with two boundary vertices pinned (the
//! far ends of the boundary), so the normal equations are symmetric positive definite and a
//! sparse Cholesky factorisation (faer) solves u and v together. A holomorphic map keeps
//! orientation, so triangles wound counter-clockwise come out with positive UV area.

use faer::prelude::*;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::ParamError;
use super::adjacency::Adjacency;
use super::sparse::Cholesky;
use crate::geom::{cross, dot, norm, normalize, sub};

/// Flattens a disk-shaped triangle mesh; `boundary` is its boundary loop (vertex ids, in
/// order). Returns a UV per vertex at about the 3D scale. `portable`: the solve does not
/// depend on the CPU (`[param] portable_solves`).
pub fn lscm(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    boundary: &[u32],
    portable: bool,
) -> Result<Vec<[f64; 2]>, ParamError> {
    let n = positions.len();
    if boundary.len() < 3 || n < 3 {
        return Err(ParamError::Degenerate(
            "chart has fewer than three boundary vertices",
        ));
    }
    let (pa, pb) = far_pair(positions, boundary);
    let dist = norm(sub(positions[pa as usize], positions[pb as usize]));
    if dist <= 0.0 {
        return Err(ParamError::Degenerate("pinned vertices coincide"));
    }
    let pinned: [(u32, [f64; 2]); 2] = [(pa, [0.0, 0.0]), (pb, [dist, 0.0])];
    // Free-variable numbering: pinned vertices get none.
    let mut free = vec![u32::MAX; n];
    let mut nfree = 0u32;
    for (v, slot) in free.iter_mut().enumerate() {
        if v as u32 != pa && v as u32 != pb {
            *slot = nfree;
            nfree += 1;
        }
    }
    if nfree == 0 {
        let mut uv = vec![[0.0; 2]; n];
        for (v, p) in pinned {
            uv[v as usize] = p;
        }
        return Ok(uv);
    }
    let m = nfree as usize;
    // The energy is the Dirichlet energy of u and of v less twice the map's signed area, and
    // the signed area of a piecewise-linear map is a sum over boundary edges: every u-v
    // coupling across an inner edge cancels between its two triangles (and a vertex's own u-v
    // term within each). Leaving them out of the matrix makes it two Laplacians joined only
    // along the boundary, which factorises with far less fill than the full 2×2-block pattern.
    //
    // Per vertex pair (a slot of the adjacency): `lap`, the entry of both Laplacians, and
    // `cpl`, the coupling K[(i, u), (j, v)] (K[(i, v), (j, u)] is its negative); `rim` marks
    // the boundary edges, the only pairs whose coupling is kept.
    let adj = Adjacency::new(n, faces);
    let mut lap = vec![0.0f64; adj.len()];
    let mut cpl = vec![0.0f64; adj.len()];
    let mut rim = vec![false; adj.len()];
    for k in 0..boundary.len() {
        let (a, b) = (boundary[k], boundary[(k + 1) % boundary.len()]);
        if a != b {
            rim[adj.slot(a, b)] = true;
            rim[adj.slot(b, a)] = true;
        }
    }
    for f in faces {
        let p = f.map(|v| positions[v as usize]);
        let e1 = sub(p[1], p[0]);
        let e2 = sub(p[2], p[0]);
        let nrm = cross(e1, e2);
        let d = norm(nrm); // twice the area
        if d <= 0.0 || !d.is_finite() {
            return Err(ParamError::Degenerate("zero-area triangle in chart"));
        }
        let x = normalize(e1);
        let y = normalize(cross(nrm, e1));
        let q = [[0.0, 0.0], [norm(e1), 0.0], [dot(e2, x), dot(e2, y)]];
        let w = 1.0 / d.sqrt();
        // Two real rows, Re and Im of Σ c_j U_j with c_j = a_j + i b_j,
        // a_j = y_{j+1} − y_{j+2}, b_j = x_{j+2} − x_{j+1}: u_j enters them with a_j and b_j,
        // v_j with −b_j and a_j. Their products give the triangle's share of each entry.
        let ab: [(f64, f64); 3] = std::array::from_fn(|j| {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            ((q[j1][1] - q[j2][1]) * w, (q[j2][0] - q[j1][0]) * w)
        });
        for i in 0..3 {
            let (ai, bi) = ab[i];
            for j in 0..3 {
                let (aj, bj) = ab[j];
                let s = adj.slot(f[i], f[j]);
                lap[s] += ai * aj + bi * bj;
                cpl[s] += aj * bi - ai * bj;
            }
        }
    }
    let pin_of = |v: u32| pinned.iter().find(|(pv, _)| *pv == v).map(|(_, p)| *p);
    let mut rhs = vec![0.0f64; 2 * m];
    // The lower triangle, column by column (all the Cholesky factorisation reads): u columns,
    // then v columns, each vertex's rows ascending, u rows before v rows.
    let mut col_ptr = Vec::with_capacity(2 * m + 1);
    let mut row_idx: Vec<usize> = Vec::with_capacity(adj.len() + 4 * boundary.len());
    let mut val: Vec<f64> = Vec::with_capacity(row_idx.capacity());
    col_ptr.push(0);
    for c in 0..2 {
        for j in 0..n as u32 {
            let fj = free[j as usize];
            if fj == u32::MAX {
                continue;
            }
            for (s, i) in adj.row(j) {
                if let Some(p) = pin_of(i) {
                    // A pinned neighbour's known value moves to the right-hand side.
                    let coupled = if rim[s] { cpl[s] } else { 0.0 };
                    let (own, other) = (p[c], p[1 - c]);
                    let sign = if c == 0 { 1.0 } else { -1.0 };
                    rhs[fj as usize + c * m] -= lap[s] * own + sign * coupled * other;
                } else if i >= j {
                    row_idx.push(free[i as usize] as usize + c * m);
                    val.push(lap[s]);
                }
            }
            if c == 0 {
                for (s, i) in adj.row(j) {
                    if rim[s] && free[i as usize] != u32::MAX {
                        // K[(i, v), (j, u)] = −K[(i, u), (j, v)] = K[(j, u), (i, v)].
                        row_idx.push(free[i as usize] as usize + m);
                        val.push(cpl[s]);
                    }
                }
            }
            col_ptr.push(row_idx.len());
        }
    }
    let symbolic = SymbolicSparseColMat::<usize>::new_checked(2 * m, 2 * m, col_ptr, None, row_idx);
    let k = SparseColMat::<usize, f64>::new(symbolic, val);
    let llt = Cholesky::new(k.as_ref(), portable).ok_or(ParamError::Solve(
        "LSCM normal equations are not positive definite",
    ))?;
    let mut x = Col::<f64>::from_fn(2 * m, |i| rhs[i]);
    llt.solve_in_place(x.as_mat_mut());
    let mut uv = vec![[0.0; 2]; n];
    for v in 0..n {
        match free[v] {
            u32::MAX => {}
            i => uv[v] = [x[i as usize], x[i as usize + m]],
        }
    }
    for (v, p) in pinned {
        uv[v as usize] = p;
    }
    if uv.iter().any(|t| !t[0].is_finite() || !t[1].is_finite()) {
        return Err(ParamError::Solve("LSCM produced non-finite UVs"));
    }
    Ok(uv)
}

/// Two boundary vertices far apart: the farthest from the first, then the farthest from that
/// (two sweeps approximate the diameter well on chart boundaries).
fn far_pair(positions: &[[f64; 3]], boundary: &[u32]) -> (u32, u32) {
    let far_from = |a: u32| {
        let pa = positions[a as usize];
        boundary
            .iter()
            .copied()
            .max_by(|&x, &y| {
                let dx = dot(
                    sub(positions[x as usize], pa),
                    sub(positions[x as usize], pa),
                );
                let dy = dot(
                    sub(positions[y as usize], pa),
                    sub(positions[y as usize], pa),
                );
                dx.total_cmp(&dy).then(y.cmp(&x))
            })
            .unwrap_or(a)
    };
    let a = far_from(boundary[0]);
    (a, far_from(a))
}
