//! Convex-combination maps (Tutte 1963; Floater's mean-value coordinates, 2003): the bijective
//! fallback. The boundary loop goes on a circle, spaced by chord length; every interior vertex
//! is a convex combination of its neighbours with mean-value weights (positive for any
//! triangle, so the map of a disk onto a convex polygon is one-to-one, Floater 2003).

use faer::prelude::*;
use faer::sparse::{SparseColMat, Triplet};

use super::ParamError;
use crate::geom::{dot, norm, sub};

/// Flattens a disk onto the unit circle's interior; `boundary` is its loop in order (counter-
/// clockwise with respect to the faces' winding), which goes on the circle counter-clockwise.
/// `portable`: the solve does not depend on the CPU (`[param] portable_solves`).
pub fn mean_value(
    positions: &[[f64; 3]],
    faces: &[[u32; 3]],
    boundary: &[u32],
    portable: bool,
) -> Result<Vec<[f64; 2]>, ParamError> {
    let n = positions.len();
    if boundary.len() < 3 {
        return Err(ParamError::Degenerate(
            "chart has fewer than three boundary vertices",
        ));
    }
    let mut uv = vec![[0.0f64; 2]; n];
    let mut on_boundary = vec![false; n];
    let len = |a: u32, b: u32| norm(sub(positions[a as usize], positions[b as usize]));
    let total: f64 = (0..boundary.len())
        .map(|i| len(boundary[i], boundary[(i + 1) % boundary.len()]))
        .sum();
    let mut acc = 0.0;
    for (i, &v) in boundary.iter().enumerate() {
        let t = if total > 0.0 {
            acc / total
        } else {
            i as f64 / boundary.len() as f64
        };
        let a = t * std::f64::consts::TAU;
        uv[v as usize] = [a.cos(), a.sin()];
        on_boundary[v as usize] = true;
        acc += len(v, boundary[(i + 1) % boundary.len()]);
    }
    let mut idx = vec![u32::MAX; n];
    let mut m = 0usize;
    for v in 0..n {
        if !on_boundary[v] {
            idx[v] = m as u32;
            m += 1;
        }
    }
    if m == 0 {
        return Ok(uv);
    }
    // w_ij = (tan(α/2) + tan(β/2)) / |p_i − p_j|, accumulated per corner: at corner i of a
    // face, the angle between edges to j and k contributes tan(θ/2) to both w_ij and w_ik.
    let mut trip: Vec<Triplet<usize, usize, f64>> = Vec::with_capacity(faces.len() * 9);
    let mut rhs = vec![[0.0f64; 2]; m];
    for f in faces {
        for c in 0..3 {
            let (i, j, k) = (f[c], f[(c + 1) % 3], f[(c + 2) % 3]);
            if on_boundary[i as usize] {
                continue;
            }
            let pi = positions[i as usize];
            let (dj, dk) = (
                sub(positions[j as usize], pi),
                sub(positions[k as usize], pi),
            );
            let (lj, lk) = (norm(dj), norm(dk));
            if lj <= 0.0 || lk <= 0.0 {
                return Err(ParamError::Degenerate("zero-length edge in chart"));
            }
            let cos = (dot(dj, dk) / (lj * lk)).clamp(-1.0, 1.0);
            let half_tan = ((1.0 - cos) / (1.0 + cos).max(1e-300)).sqrt();
            let row = idx[i as usize] as usize;
            for (nb, l) in [(j, lj), (k, lk)] {
                let w = half_tan / l;
                trip.push(Triplet::new(row, row, w));
                if on_boundary[nb as usize] {
                    rhs[row][0] += w * uv[nb as usize][0];
                    rhs[row][1] += w * uv[nb as usize][1];
                } else {
                    trip.push(Triplet::new(row, idx[nb as usize] as usize, -w));
                }
            }
        }
    }
    let a = SparseColMat::<usize, f64>::try_new_from_triplets(m, m, &trip)
        .map_err(|_| ParamError::Solve("could not assemble the mean-value system"))?;
    let mut x = Mat::<f64>::zeros(m, 2);
    for (r, v) in rhs.iter().enumerate() {
        x[(r, 0)] = v[0];
        x[(r, 1)] = v[1];
    }
    super::sparse::lu_solve(a.as_ref(), x.as_mut(), portable)
        .ok_or(ParamError::Solve("mean-value system is singular"))?;
    for v in 0..n {
        if idx[v] != u32::MAX {
            uv[v] = [x[(idx[v] as usize, 0)], x[(idx[v] as usize, 1)]];
        }
    }
    if uv.iter().any(|t| !t[0].is_finite() || !t[1].is_finite()) {
        return Err(ParamError::Solve("mean-value map produced non-finite UVs"));
    }
    Ok(uv)
}
