//! Least Squares Conformal Maps (Lévy, Petitjean, Ray & Maillot, SIGGRAPH 2002).
//!
//! Each triangle is laid out isometrically in its own plane; the map to UV is conformal on it
//! when ∂U/∂x + i ∂U/∂y = 0 with U = u + iv. The energy Σ_T |Σ_j c_j U_j|² / (2 · 2A_T) (c_j
//! the rotated opposite edge of corner j) is minimised with two boundary vertices pinned (the
//! far ends of the boundary), so the normal equations are symmetric positive definite and a
//! sparse Cholesky factorisation (faer) solves u and v together. A holomorphic map keeps
//! orientation, so triangles wound counter-clockwise come out with positive UV area.

use faer::Side;
use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};

use super::ParamError;
use crate::geom::{cross, dot, norm, normalize, sub};

/// Flattens a disk-shaped triangle mesh; `boundary` is its boundary loop (vertex ids, in
/// order). Returns a UV per vertex at about the 3D scale.
pub fn lscm(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    boundary: &[u32],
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
    let rim: crate::hash::FastSet<(u32, u32)> = (0..boundary.len())
        .map(|k| {
            let (a, b) = (boundary[k], boundary[(k + 1) % boundary.len()]);
            (a.min(b), a.max(b))
        })
        .collect();
    let mut on_rim = vec![false; n];
    for &v in boundary {
        on_rim[v as usize] = true;
    }
    let couples = |a: u32, b: u32| {
        a != b && on_rim[a as usize] && on_rim[b as usize] && rim.contains(&(a.min(b), a.max(b)))
    };
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(faces.len() * 12);
    let mut rhs = vec![0.0f64; 2 * m];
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
        // Two real rows: Re and Im of Σ c_j U_j, c_j = (y_{j+1} − y_{j+2}) + i (x_{j+2} − x_{j+1}).
        // Columns: (vertex, component) with component 0 = u, 1 = v.
        let mut rows = [[(0u32, 0u8, 0.0f64); 6]; 2];
        for j in 0..3 {
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            let a = (q[j1][1] - q[j2][1]) * w;
            let b = (q[j2][0] - q[j1][0]) * w;
            rows[0][2 * j] = (f[j], 0, a);
            rows[0][2 * j + 1] = (f[j], 1, -b);
            rows[1][2 * j] = (f[j], 0, b);
            rows[1][2 * j + 1] = (f[j], 1, a);
        }
        let col = |v: u32, c: u8| free[v as usize] as usize + c as usize * m;
        let pin_value = |v: u32, c: u8| {
            pinned
                .iter()
                .find(|(pv, _)| *pv == v)
                .map(|(_, p)| p[c as usize])
                .unwrap_or(0.0)
        };
        // Local 6×6 block rowsᵀ·rows; only the lower triangle (global row ≥ column) is
        // stored, which is all the Cholesky factorisation reads: a third of the triplets.
        let vars: [(u32, u8); 6] = [0, 1, 2, 3, 4, 5].map(|i| (f[i / 2], (i % 2) as u8));
        let coef = |row: &[(u32, u8, f64); 6], i: usize| {
            let (v, c) = vars[i];
            row.iter()
                .find(|e| e.0 == v && e.1 == c)
                .map_or(0.0, |e| e.2)
        };
        let mut local = [[0.0f64; 6]; 6];
        for row in &rows {
            let r: [f64; 6] = std::array::from_fn(|i| coef(row, i));
            for (i, li) in local.iter_mut().enumerate() {
                for (j, lij) in li.iter_mut().enumerate() {
                    *lij += r[i] * r[j];
                }
            }
        }
        for i in 0..6 {
            let (vi, ci) = vars[i];
            if free[vi as usize] == u32::MAX {
                continue;
            }
            let gi = col(vi, ci);
            for j in 0..6 {
                let (vj, cj) = vars[j];
                if ci != cj && !couples(vi, vj) {
                    continue;
                }
                if free[vj as usize] == u32::MAX {
                    rhs[gi] -= local[i][j] * pin_value(vj, cj);
                } else {
                    let gj = col(vj, cj);
                    if gi >= gj {
                        trip.push(Triplet::new(gi, gj, local[i][j]));
                    }
                }
            }
        }
    }
    let k = SparseColMat::<usize, f64>::try_new_from_triplets(2 * m, 2 * m, &trip)
        .map_err(|_| ParamError::Solve("could not assemble the LSCM system"))?;
    let llt = k
        .sp_cholesky(Side::Lower)
        .map_err(|_| ParamError::Solve("LSCM normal equations are not positive definite"))?;
    let b = Col::<f64>::from_fn(2 * m, |i| rhs[i]);
    let x = llt.solve(&b);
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
