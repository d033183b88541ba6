//! Distortion metrics of a parameterisation, defined exactly as the independent checker
//! `../shared/tools/atlas_eval.py` defines them (and tested to agree with it):
//!
//! - Sander et al. 2001 texture stretch: L2 and L∞ after one global scale that makes total UV
//!   area equal total 3D area; and L2 with each chart scaled to its own area.
//! - Conformal distortion σ1/σ2 (area-weighted mean, max).
//! - Singular-value area and angle terms L²_A, L∞_A, L²_B, L∞_B.
//! - The seed paper's own eq. (14)–(17): deviations of relative face areas and of corner
//!   angles / 2π between the mesh and its parameterisation.
//!
//! Faces with (near) zero area in 3D or UV are left out of the distortion sums, as there.

use serde::Serialize;

use crate::geom::{cross, norm, sub};

/// All distortion measures of one atlas. `None` when no face has area in both spaces.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Distortion {
    /// Faces whose UV orientation is opposite to their chart's majority.
    pub flipped_faces: usize,
    /// Faces with UV area ≤ 1e-12 of their chart's.
    pub degenerate_uv_faces: usize,
    /// Sander L2 stretch, global normalisation (1 is isometric up to scale).
    pub stretch_l2: Option<f64>,
    /// Sander L∞ stretch, global normalisation.
    pub stretch_linf: Option<f64>,
    /// Sander L2 with each chart normalised to its own area.
    pub stretch_l2_per_chart: Option<f64>,
    /// Area-weighted mean of σ1/σ2.
    pub conformal_mean: Option<f64>,
    /// Max σ1/σ2.
    pub conformal_max: Option<f64>,
    /// L²_A of the area term (s1 s2 + 1/(s1 s2))/2 − 1.
    pub area_l2: Option<f64>,
    /// L∞_A.
    pub area_linf: Option<f64>,
    /// L²_B of the angle term (s1/s2 + s2/s1)/2 − 1.
    pub angle_l2: Option<f64>,
    /// L∞_B.
    pub angle_linf: Option<f64>,
    /// Seed paper eq. (14).
    pub seed_l2_area: Option<f64>,
    /// Seed paper eq. (15).
    pub seed_linf_area: Option<f64>,
    /// Seed paper eq. (16).
    pub seed_l2_angle: Option<f64>,
    /// Seed paper eq. (17).
    pub seed_linf_angle: Option<f64>,
}

/// A 3D triangle's corner angles (atan2 of sine and cosine: accurate near 0 and π).
pub(crate) fn corner_angles3(t: &[[f64; 3]; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| {
        let u = sub(t[(i + 1) % 3], t[i]);
        let v = sub(t[(i + 2) % 3], t[i]);
        norm(cross(u, v)).atan2(u[0] * v[0] + u[1] * v[1] + u[2] * v[2])
    })
}

fn corner_angles2(t: &[[f64; 2]; 3]) -> [f64; 3] {
    [0, 1, 2].map(|i| {
        let u = [t[(i + 1) % 3][0] - t[i][0], t[(i + 1) % 3][1] - t[i][1]];
        let v = [t[(i + 2) % 3][0] - t[i][0], t[(i + 2) % 3][1] - t[i][1]];
        (u[0] * v[1] - u[1] * v[0])
            .abs()
            .atan2(u[0] * v[0] + u[1] * v[1])
    })
}

/// The faces a map can be measured on (area in 3D and in UV), with their Sander singular
/// values (of UV → 3D), the flip and degeneracy counts, and per-face areas.
struct Measured {
    counts: Distortion,
    /// Flipped faces per chart.
    chart_flipped: Vec<usize>,
    /// Good faces.
    idx: Vec<usize>,
    /// Γ and γ per good face.
    gam_big: Vec<f64>,
    gam_small: Vec<f64>,
    /// 3D and UV area per face.
    a3: Vec<f64>,
    auv: Vec<f64>,
}

fn measure(xyz: &[[[f64; 3]; 3]], uv: &[[[f64; 2]; 3]], chart: &[u32], nc: usize) -> Measured {
    let nf = xyz.len();
    let a3: Vec<f64> = xyz
        .iter()
        .map(|t| 0.5 * norm(cross(sub(t[1], t[0]), sub(t[2], t[0]))))
        .collect();
    let auv: Vec<f64> = uv
        .iter()
        .map(|t| {
            let (d1, d2) = (
                [t[1][0] - t[0][0], t[1][1] - t[0][1]],
                [t[2][0] - t[0][0], t[2][1] - t[0][1]],
            );
            0.5 * (d1[0] * d2[1] - d1[1] * d2[0])
        })
        .collect();
    let mut chart_auv = vec![0.0; nc];
    let mut chart_signed = vec![0.0; nc];
    for f in 0..nf {
        chart_auv[chart[f] as usize] += auv[f].abs();
        chart_signed[chart[f] as usize] += auv[f];
    }
    let mean_a3 = if nf > 0 {
        a3.iter().sum::<f64>() / nf as f64
    } else {
        0.0
    };
    let mut out = Distortion::default();
    let mut chart_flipped = vec![0; nc];
    let mut good = vec![false; nf];
    for f in 0..nf {
        let c = chart[f] as usize;
        let degen_uv = auv[f].abs() <= 1e-12 * chart_auv[c];
        let degen_3d = a3[f] <= 1e-12 * mean_a3;
        let major = if chart_signed[c] < 0.0 { -1.0 } else { 1.0 };
        if degen_uv {
            out.degenerate_uv_faces += 1;
        } else if auv[f].signum() != major {
            out.flipped_faces += 1;
            chart_flipped[c] += 1;
        }
        good[f] = !degen_uv && !degen_3d;
    }
    let idx: Vec<usize> = (0..nf).filter(|&f| good[f]).collect();
    // Γ (largest singular value of UV → 3D) per good face.
    let mut gam_big = Vec::with_capacity(idx.len());
    let mut gam_small = Vec::with_capacity(idx.len());
    for &f in &idx {
        let (x, t) = (&xyz[f], &uv[f]);
        let (e1, e2) = (sub(x[1], x[0]), sub(x[2], x[0]));
        let (d1, d2) = (
            [t[1][0] - t[0][0], t[1][1] - t[0][1]],
            [t[2][0] - t[0][0], t[2][1] - t[0][1]],
        );
        let inv = 1.0 / (d1[0] * d2[1] - d1[1] * d2[0]);
        let ss = [0, 1, 2].map(|k| (e1[k] * d2[1] - e2[k] * d1[1]) * inv);
        let st = [0, 1, 2].map(|k| (e2[k] * d1[0] - e1[k] * d2[0]) * inv);
        let a: f64 = ss.iter().map(|v| v * v).sum();
        let b: f64 = ss.iter().zip(&st).map(|(p, q)| p * q).sum();
        let c: f64 = st.iter().map(|v| v * v).sum();
        let g2 = 0.5 * ((a + c) + ((a - c).powi(2) + 4.0 * b * b).sqrt());
        let g = g2.sqrt();
        gam_big.push(g);
        gam_small.push((a3[f] / auv[f].abs()) / g);
    }
    Measured {
        counts: out,
        chart_flipped,
        idx,
        gam_big,
        gam_small,
        a3,
        auv,
    }
}

/// One chart's Sander L2 stretch and area-weighted mean σ1/σ2, exactly as [`distortion`]
/// reports them for that chart alone, without the rest: what flattening decides by.
pub fn stretch_and_conformal(
    xyz: &[[[f64; 3]; 3]],
    uv: &[[[f64; 2]; 3]],
) -> (Option<f64>, Option<f64>) {
    let m = measure(xyz, uv, &vec![0; xyz.len()], 1);
    if m.idx.is_empty() {
        return (None, None);
    }
    let w: Vec<f64> = m.idx.iter().map(|&f| m.a3[f]).collect();
    let wsum: f64 = w.iter().sum();
    let agsum: f64 = m.idx.iter().map(|&f| m.auv[f].abs()).sum();
    let k = (agsum / wsum).sqrt();
    let (mut l2, mut conf_mean) = (0.0, 0.0);
    for ((&g, &s), &w) in m.gam_big.iter().zip(&m.gam_small).zip(&w) {
        let l2t = ((g * g + s * s) / 2.0).sqrt() * k;
        l2 += l2t * l2t * w;
        conf_mean += g / s * w;
    }
    (Some((l2 / wsum).sqrt()), Some(conf_mean / wsum))
}

/// One chart's share of an atlas's distortion, each chart normalised to its own area: the
/// terms [`Distortion::stretch_l2_per_chart`] and [`Distortion::conformal_mean`] sum over
/// it, so a report can say which charts carry them. `None` for a chart with no face that has
/// area in both spaces.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ChartDistortion {
    /// Faces whose UV orientation is opposite to the chart's majority.
    pub flipped_faces: usize,
    /// Sander L2 stretch of the chart alone, normalised to its own area.
    pub stretch_l2: Option<f64>,
    /// Its area-weighted mean σ1/σ2.
    pub conformal_mean: Option<f64>,
}

/// Measures the map from 3D triangles `xyz` to UV triangles `uv`, `chart` per face.
pub fn distortion(xyz: &[[[f64; 3]; 3]], uv: &[[[f64; 2]; 3]], chart: &[u32]) -> Distortion {
    distortion_by_chart(xyz, uv, chart).0
}

/// [`distortion`], and each chart's own stretch and angle distortion (charts `0..` the
/// largest id in `chart`).
pub fn distortion_by_chart(
    xyz: &[[[f64; 3]; 3]],
    uv: &[[[f64; 2]; 3]],
    chart: &[u32],
) -> (Distortion, Vec<ChartDistortion>) {
    let nc = chart.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
    let Measured {
        counts: mut out,
        chart_flipped,
        idx,
        gam_big,
        gam_small,
        a3,
        auv,
    } = measure(xyz, uv, chart, nc);
    let mut charts: Vec<ChartDistortion> = chart_flipped
        .iter()
        .map(|&flipped_faces| ChartDistortion {
            flipped_faces,
            ..ChartDistortion::default()
        })
        .collect();
    if idx.is_empty() {
        return (out, charts);
    }
    let w: Vec<f64> = idx.iter().map(|&f| a3[f]).collect();
    let ag: Vec<f64> = idx.iter().map(|&f| auv[f].abs()).collect();
    let wsum: f64 = w.iter().sum();
    let agsum: f64 = ag.iter().sum();
    let k = (agsum / wsum).sqrt();
    let mut l2 = 0.0;
    let mut linf: f64 = 0.0;
    let mut conf_mean = 0.0;
    let mut conf_max: f64 = 0.0;
    let (mut at2, mut atmax, mut bt2, mut btmax) = (0.0, f64::NEG_INFINITY, 0.0, f64::NEG_INFINITY);
    let mut ca = vec![0.0; nc];
    let mut c3 = vec![0.0; nc];
    for (i, &f) in idx.iter().enumerate() {
        ca[chart[f] as usize] += ag[i];
        c3[chart[f] as usize] += w[i];
    }
    let mut l2c = 0.0;
    // Per chart: Σ L2² · w and Σ σ1/σ2 · w.
    let mut by_chart = vec![(0.0f64, 0.0f64); nc];
    let (mut seed_a2, mut seed_amax) = (0.0, 0.0f64);
    let (mut seed_b2, mut seed_bmax) = (0.0, 0.0f64);
    for (i, &f) in idx.iter().enumerate() {
        let (g, s) = (gam_big[i], gam_small[i]);
        let l2t = ((g * g + s * s) / 2.0).sqrt() * k;
        l2 += l2t * l2t * w[i];
        linf = linf.max(g * k);
        let cidx = chart[f] as usize;
        let l2ct = ((g * g + s * s) / 2.0) * (ca[cidx] / c3[cidx]) * w[i];
        l2c += l2ct;
        let conf = g / s;
        conf_mean += conf * w[i];
        by_chart[cidx].0 += l2ct;
        by_chart[cidx].1 += conf * w[i];
        conf_max = conf_max.max(conf);
        let (s1, s2) = (1.0 / (s * k), 1.0 / (g * k));
        let det = s1 * s2;
        let at = 0.5 * (det + 1.0 / det) - 1.0;
        let bt = 0.5 * (s1 / s2 + s2 / s1) - 1.0;
        at2 += at * at * w[i];
        atmax = atmax.max(at);
        bt2 += bt * bt * w[i];
        btmax = btmax.max(bt);
        let rel = w[i] / wsum - ag[i] / agsum;
        seed_a2 += rel * rel;
        seed_amax = seed_amax.max(rel.abs());
        let (t3, t2) = (corner_angles3(&xyz[f]), corner_angles2(&uv[f]));
        let d: f64 = (0..3)
            .map(|j| ((t3[j] - t2[j]) / std::f64::consts::TAU).powi(2))
            .sum();
        seed_b2 += d;
        seed_bmax = seed_bmax.max(d);
    }
    out.stretch_l2 = Some((l2 / wsum).sqrt());
    out.stretch_linf = Some(linf);
    out.stretch_l2_per_chart = Some((l2c / wsum).sqrt());
    out.conformal_mean = Some(conf_mean / wsum);
    out.conformal_max = Some(conf_max);
    out.area_l2 = Some((at2 / wsum).sqrt());
    out.area_linf = Some(atmax);
    out.angle_l2 = Some((bt2 / wsum).sqrt());
    out.angle_linf = Some(btmax);
    out.seed_l2_area = Some(seed_a2.sqrt());
    out.seed_linf_area = Some(seed_amax);
    out.seed_l2_angle = Some(seed_b2.sqrt());
    out.seed_linf_angle = Some(seed_bmax);
    for ((c, &(l2, conf)), &w) in charts.iter_mut().zip(&by_chart).zip(&c3) {
        if w > 0.0 {
            c.stretch_l2 = Some((l2 / w).sqrt());
            c.conformal_mean = Some(conf / w);
        }
    }
    (out, charts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_decision_measures_are_the_reported_ones() {
        // A bumpy 6×6 grid mapped to a sheared, unevenly scaled one, with one degenerate UV
        // face: flattening's decisions and the report must read the same two numbers.
        let mut xyz = Vec::new();
        let mut uv = Vec::new();
        let p = |i: usize, j: usize| {
            let (x, y) = (i as f64, j as f64);
            [x, y, 0.3 * (x * 1.7).sin() * (y * 0.9).cos()]
        };
        let q = |i: usize, j: usize| {
            let (x, y) = (i as f64, j as f64);
            [x * (1.0 + 0.05 * y) + 0.2 * y, y * (0.8 + 0.03 * x * x)]
        };
        for i in 0..6 {
            for j in 0..6 {
                xyz.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                uv.push([q(i, j), q(i + 1, j), q(i + 1, j + 1)]);
                xyz.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
                uv.push([q(i, j), q(i + 1, j + 1), q(i, j + 1)]);
            }
        }
        uv[7] = [[2.0, 2.0]; 3];
        let d = distortion(&xyz, &uv, &vec![0; xyz.len()]);
        let (l2, conformal) = stretch_and_conformal(&xyz, &uv);
        assert!(d.stretch_l2.unwrap() > 1.001 && d.conformal_mean.unwrap() > 1.001);
        assert_eq!(l2, d.stretch_l2);
        assert_eq!(conformal, d.conformal_mean);
        // Split into two charts (one scaled up in UV): each chart's own measures are the
        // single-chart ones, whatever the other chart does.
        let half = xyz.len() / 2;
        let mut uv2 = uv.clone();
        for t in &mut uv2[half..] {
            *t = t.map(|p| [3.0 * p[0] + 40.0, 3.0 * p[1]]);
        }
        // One triangle of the second chart turned over (its UV corners swapped).
        uv2[half + 3].swap(1, 2);
        let chart: Vec<u32> = (0..xyz.len()).map(|f| (f >= half) as u32).collect();
        let (d2, per) = distortion_by_chart(&xyz, &uv2, &chart);
        assert_eq!(d2.flipped_faces, 1);
        assert_eq!((per[0].flipped_faces, per[1].flipped_faces), (0, 1));
        for (c, range) in [(0, 0..half), (1, half..xyz.len())] {
            let (l2, conformal) = stretch_and_conformal(&xyz[range.clone()], &uv2[range]);
            let close = |a: Option<f64>, b: Option<f64>| (a.unwrap() - b.unwrap()).abs() < 1e-12;
            assert!(close(per[c].stretch_l2, l2), "chart {c}");
            assert!(close(per[c].conformal_mean, conformal), "chart {c}");
        }
    }
}
