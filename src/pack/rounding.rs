//! Placed UVs rounded to the `f32` every output format stores, without turning a triangle over.
//!
//! A valid chart can hold a cap: a triangle whose apex lies within a millionth of its length
//! of the opposite edge (a scan's or a CAD export's sliver, above cleanup's needle threshold).
//! Its map is a sliver too, positive in `f64` but by less than the rounding to `f32` moves its
//! corners: written as it rounds, it may come out backwards, folded over its neighbours. On
//! one of CGAL's demo meshes (triceratops, a face of 179.9996°) this made the final check
//! find 1 flipped face and 13 overlapping pairs, and the unwrap failed. Here each such
//! triangle's corners are moved a few `f32` steps (about 1e-7 of the atlas) until it and every
//! triangle around the moved corner keep their orientation.

use rayon::prelude::*;

use crate::validate::orient;

/// Rounds every chart's placed UVs (`uv[c]`, over `faces[c]`) to `f32` values, nudging the
/// corners of triangles the rounding would turn over or flatten; returns how many corners
/// moved. A triangle degenerate or backwards before rounding is left as it is.
pub fn round_to_f32(faces: &[&[[u32; 3]]], uv: &mut [Vec<[f64; 2]>]) -> usize {
    uv.par_iter_mut()
        .zip(faces.par_iter())
        .map(|(uv, faces)| round_chart(faces, uv))
        .sum()
}

/// How many `f32` steps a corner may move, per axis: a sliver's corner needs one or two.
const MAX_STEPS: i32 = 4;

fn round_chart(faces: &[[u32; 3]], uv: &mut [[f64; 2]]) -> usize {
    let exact: Vec<[f64; 2]> = uv.to_vec();
    for p in uv.iter_mut() {
        *p = p.map(|x| f64::from(x as f32));
    }
    let area = |uv: &[[f64; 2]], f: &[u32; 3]| {
        orient(uv[f[0] as usize], uv[f[1] as usize], uv[f[2] as usize])
    };
    // A triangle is kept when it is as it was: positive, or not positive to begin with.
    let kept = |uv: &[[f64; 2]], f: &[u32; 3]| area(uv, f) > 0.0 || area(&exact, f) <= 0.0;
    let turned: Vec<usize> = (0..faces.len()).filter(|&i| !kept(uv, &faces[i])).collect();
    if turned.is_empty() {
        return 0;
    }
    // The triangles around each corner of those, which a move of that corner must keep.
    let mut around: crate::hash::FastMap<u32, Vec<usize>> = turned
        .iter()
        .flat_map(|&i| faces[i])
        .map(|v| (v, Vec::new()))
        .collect();
    for (i, f) in faces.iter().enumerate() {
        for v in f {
            if let Some(list) = around.get_mut(v) {
                list.push(i);
            }
        }
    }
    let mut moved = 0;
    for &i in &turned {
        if kept(uv, &faces[i]) {
            // An earlier move fixed it too.
            continue;
        }
        'search: for steps in 1..=MAX_STEPS {
            for &v in &faces[i] {
                let at = uv[v as usize];
                for (dx, dy) in [
                    (1, 0),
                    (-1, 0),
                    (0, 1),
                    (0, -1),
                    (1, 1),
                    (1, -1),
                    (-1, 1),
                    (-1, -1),
                ] {
                    let to = [step(at[0], dx * steps), step(at[1], dy * steps)];
                    if !(to[0] >= 0.0 && (0.0..=1.0).contains(&to[1])) {
                        continue;
                    }
                    uv[v as usize] = to;
                    if around[&v].iter().all(|&g| kept(uv, &faces[g])) {
                        moved += 1;
                        break 'search;
                    }
                    uv[v as usize] = at;
                }
            }
        }
    }
    moved
}

/// `x` (an `f32` value) moved `k` representable `f32` values up (`k > 0`) or down.
fn step(x: f64, k: i32) -> f64 {
    let mut f = x as f32;
    for _ in 0..k.unsigned_abs() {
        f = if k > 0 { f.next_up() } else { f.next_down() };
    }
    f64::from(f)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cap: corner `m` a hair left of the segment a→b (positive, counter-clockwise), with a
    /// triangle on either side of the long edge's line sharing `m`, and one across a→b.
    fn cap(offset: f64) -> (Vec<[u32; 3]>, Vec<[f64; 2]>) {
        let (a, b): ([f64; 2], [f64; 2]) = ([0.3182, 0.6837], [0.3517, 0.6835]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        let mid = [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let m = [mid[0] - dy / len * offset, mid[1] + dx / len * offset];
        let top = [mid[0], mid[1] + 0.01];
        let bottom = [mid[0], mid[1] - 0.01];
        // 0 a, 1 b, 2 m, 3 top, 4 bottom.
        let uv = vec![a, b, m, top, bottom];
        let faces = vec![[0, 1, 2], [0, 2, 3], [2, 1, 3], [0, 4, 1]];
        (faces, uv)
    }

    #[test]
    fn a_cap_that_plain_rounding_turns_over_keeps_its_orientation() {
        // The first offset at which the cap is positive in f64 and turned over (or flat) once
        // its corners are rounded to f32.
        let plain = |uv: &[[f64; 2]]| -> Vec<[f64; 2]> {
            uv.iter().map(|p| p.map(|x| f64::from(x as f32))).collect()
        };
        let (faces, uv) = (0..2000)
            .map(|k| cap(k as f64 * 1e-11))
            .find(|(faces, uv)| {
                let f = faces[0];
                let r = plain(uv);
                orient(uv[0], uv[1], uv[2]) > 0.0
                    && orient(r[f[0] as usize], r[f[1] as usize], r[f[2] as usize]) <= 0.0
            })
            .expect("some offset is below the f32 rounding");
        for f in &faces {
            assert!(orient(uv[f[0] as usize], uv[f[1] as usize], uv[f[2] as usize]) > 0.0);
        }
        let mut rounded = vec![uv.clone()];
        let moved = round_to_f32(&[&faces], &mut rounded);
        assert!(moved >= 1);
        let r = &rounded[0];
        for f in &faces {
            let a = orient(r[f[0] as usize], r[f[1] as usize], r[f[2] as usize]);
            assert!(a > 0.0, "face {f:?} has orientation {a} after rounding");
        }
        for (p, q) in r.iter().zip(&uv) {
            // f32 values, within a few f32 steps of where they were.
            assert_eq!(p.map(|x| f64::from(x as f32)), *p);
            assert!((p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6);
        }
    }

    #[test]
    fn charts_rounding_keeps_alone_are_rounded_plainly() {
        let (faces, uv) = cap(1e-4);
        let mut rounded = vec![uv.clone()];
        assert_eq!(round_to_f32(&[&faces], &mut rounded), 0);
        for (p, q) in rounded[0].iter().zip(&uv) {
            assert_eq!(*p, q.map(|x| f64::from(x as f32)));
        }
    }
}
