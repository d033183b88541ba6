//! Procedural meshes with known topology: the committed `samples/`, test fixtures and bench
//! inputs. Each generator builds an indexed mesh with shared vertices, so its topology is the
//! surface's, not an artefact of duplicated corners.

use std::collections::HashMap;

use super::Mesh;
use crate::geom::{cross, dot, normalize, sub};

fn finish(mut m: Mesh, group: &str) -> Mesh {
    // Six decimals: exact in OBJ text and compact, far below any weld tolerance we use.
    for p in &mut m.positions {
        *p = p.map(|c| (c * 1e6).round() / 1e6);
    }
    Mesh {
        normals: m.normals,
        tangents: m.tangents,
        uv_sets: m.uv_sets,
        colors: m.colors,
        ..Mesh::from_triangles(m.positions, m.faces, group)
    }
}

/// An `n`×`n`-quad patch: the unit (u, v) square mapped through `f`, two triangles a quad,
/// counter-clockwise in (u, v), vertex `j·(n+1) + i` at `(i/n, j/n)`. Positions are `f`'s
/// exactly (not rounded like the samples'), so a planar `f` gives an exactly planar patch.
pub fn patch(n: u32, f: impl Fn(f64, f64) -> [f64; 3]) -> Mesh {
    let mut positions = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            positions.push(f(i as f64 / n as f64, j as f64 / n as f64));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut faces = Vec::new();
    for j in 0..n {
        for i in 0..n {
            faces.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            faces.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    Mesh::from_triangles(positions, faces, "patch")
}

/// A torus around the y axis: genus 1, closed. `major`/`minor` radii, `nu` segments around the
/// axis, `nv` around the tube.
pub fn torus(major: f64, minor: f64, nu: u32, nv: u32) -> Mesh {
    let mut m = Mesh::default();
    let mut normals = Vec::new();
    for i in 0..nu {
        let u = i as f64 / nu as f64 * std::f64::consts::TAU;
        for j in 0..nv {
            let v = j as f64 / nv as f64 * std::f64::consts::TAU;
            let (cu, su, cv, sv) = (u.cos(), u.sin(), v.cos(), v.sin());
            m.positions.push([
                (major + minor * cv) * cu,
                minor * sv,
                (major + minor * cv) * su,
            ]);
            normals.push([(cv * cu) as f32, sv as f32, (cv * su) as f32]);
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    for i in 0..nu {
        for j in 0..nv {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            m.faces.push([a, c, b]);
            m.faces.push([a, d, c]);
        }
    }
    m.normals = Some(normals);
    finish(m, "torus")
}

/// An open cylinder around the y axis: genus 0 with two boundary loops.
pub fn open_cylinder(radius: f64, height: f64, nu: u32, nv: u32) -> Mesh {
    let mut m = Mesh::default();
    let mut normals = Vec::new();
    for j in 0..=nv {
        let y = height * (j as f64 / nv as f64 - 0.5);
        for i in 0..nu {
            let a = i as f64 / nu as f64 * std::f64::consts::TAU;
            m.positions.push([radius * a.cos(), y, radius * a.sin()]);
            normals.push([a.cos() as f32, 0.0, a.sin() as f32]);
        }
    }
    let id = |i: u32, j: u32| j * nu + (i % nu);
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            m.faces.push([a, c, b]);
            m.faces.push([a, d, c]);
        }
    }
    m.normals = Some(normals);
    finish(m, "cylinder")
}

/// A cube subdivided `n`×`n` per side, projected to a sphere and displaced by `bump` × a smooth
/// pattern: the high/low bake pair is `cube_sphere(91, 0.04)` (≈100k faces) and
/// `cube_sphere(12, 0.0)`. Closed, genus 0, with no pole singularities.
pub fn cube_sphere(n: u32, bump: f64) -> Mesh {
    let mut m = Mesh::default();
    let mut normals = Vec::new();
    let mut ids: HashMap<[u32; 3], u32> = HashMap::new();
    // Each cube face: a fixed axis at 0 or n, two free axes, oriented so normals point out.
    let faces: [(usize, u32, usize, usize); 6] = [
        (0, 1, 1, 2),
        (0, 0, 2, 1),
        (1, 1, 2, 0),
        (1, 0, 0, 2),
        (2, 1, 0, 1),
        (2, 0, 1, 0),
    ];
    for &(axis, side, ua, va) in &faces {
        let mut grid = vec![0u32; ((n + 1) * (n + 1)) as usize];
        for j in 0..=n {
            for i in 0..=n {
                let mut lat = [0u32; 3];
                lat[axis] = side * n;
                lat[ua] = i;
                lat[va] = j;
                let next = m.positions.len() as u32;
                let id = *ids.entry(lat).or_insert_with(|| {
                    let c = lat.map(|x| 2.0 * x as f64 / n as f64 - 1.0);
                    let d = normalize(c);
                    let r = 1.0
                        + bump
                            * ((7.0 * d[0]).sin() * (7.0 * d[1]).sin() * (7.0 * d[2]).sin()
                                + 0.5 * (13.0 * d[0] + 3.0 * d[2]).cos() * (11.0 * d[1]).sin());
                    m.positions.push(d.map(|x| x * r));
                    normals.push(d.map(|x| x as f32));
                    next
                });
                grid[(j * (n + 1) + i) as usize] = id;
            }
        }
        let g = |i: u32, j: u32| grid[(j * (n + 1) + i) as usize];
        for j in 0..n {
            for i in 0..n {
                let (a, b, c, d) = (g(i, j), g(i + 1, j), g(i + 1, j + 1), g(i, j + 1));
                m.faces.push([a, b, c]);
                m.faces.push([a, c, d]);
            }
        }
    }
    // Orient every face outwards (the face table above fixes the axes, this fixes the sign).
    for f in &mut m.faces {
        let [a, b, c] = f.map(|v| m.positions[v as usize]);
        let nrm = cross(sub(b, a), sub(c, a));
        if dot(nrm, a) < 0.0 {
            f.swap(1, 2);
        }
    }
    m.normals = (bump == 0.0).then_some(normals);
    finish(m, "sphere")
}

/// A hard-edged crate: a box `size` wide, each side an `n`×`n` grid with its own flat normal,
/// so vertices are split at the edges the way exporters write hard edges.
pub fn crate_box(size: [f64; 3], n: u32) -> Mesh {
    let mut m = Mesh::default();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    for axis in 0..3 {
        for side in [1.0f64, -1.0] {
            let (ua, va) = ((axis + 1) % 3, (axis + 2) % 3);
            let base = m.positions.len() as u32;
            for j in 0..=n {
                for i in 0..=n {
                    let mut p = [0.0; 3];
                    p[axis] = side * size[axis] / 2.0;
                    p[ua] = (i as f64 / n as f64 - 0.5) * size[ua];
                    p[va] = (j as f64 / n as f64 - 0.5) * size[va];
                    m.positions.push(p);
                    let mut nr = [0.0f32; 3];
                    nr[axis] = side as f32;
                    normals.push(nr);
                    uvs.push([i as f32 / n as f32, j as f32 / n as f32]);
                }
            }
            let g = |i: u32, j: u32| base + j * (n + 1) + i;
            for j in 0..n {
                for i in 0..n {
                    let (a, b, c, d) = (g(i, j), g(i + 1, j), g(i + 1, j + 1), g(i, j + 1));
                    if side > 0.0 {
                        m.faces.push([a, b, c]);
                        m.faces.push([a, c, d]);
                    } else {
                        m.faces.push([a, c, b]);
                        m.faces.push([a, d, c]);
                    }
                }
            }
        }
    }
    m.normals = Some(normals);
    m.uv_sets = vec![uvs];
    finish(m, "crate")
}

/// A smooth genus-2 surface: the smooth union of two tori whose tubes merge in one region,
/// extracted by marching tetrahedra on a `res`³ grid.
pub fn genus2(res: u32) -> Mesh {
    let torus = |p: [f64; 3], cx: f64| {
        let q = [p[0] - cx, p[1], p[2]];
        let ring = (q[0] * q[0] + q[2] * q[2]).sqrt() - 1.0;
        (ring * ring + q[1] * q[1]).sqrt() - 0.35
    };
    let field = |p: [f64; 3]| {
        let (a, b) = (torus(p, -1.2), torus(p, 1.2));
        // Polynomial smooth minimum (k = 0.25) rounds the junction.
        let k = 0.25;
        let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
        b * (1.0 - h) + a * h - k * h * (1.0 - h)
    };
    let mut m = marching_tetrahedra(field, [-2.6, -0.6, -1.5], [2.6, 0.6, 1.5], res);
    let normals: Vec<[f32; 3]> = m
        .positions
        .iter()
        .map(|&p| {
            let e = 1e-5;
            let g = [0, 1, 2].map(|k| {
                let (mut a, mut b) = (p, p);
                a[k] += e;
                b[k] -= e;
                field(a) - field(b)
            });
            normalize(g).map(|x| x as f32)
        })
        .collect();
    m.normals = Some(normals);
    finish(m, "genus2")
}

/// Extracts the zero level set of `f` (negative inside) over the box `lo`–`hi` sampled on a
/// grid of `res` cells along its longest side. Each cube is split into six tetrahedra around
/// its main diagonal; vertices on grid edges are shared, so the result is a closed manifold
/// wherever the surface stays inside the box.
pub fn marching_tetrahedra(
    f: impl Fn([f64; 3]) -> f64,
    lo: [f64; 3],
    hi: [f64; 3],
    res: u32,
) -> Mesh {
    let ext = [hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]];
    let h = ext.iter().fold(0.0f64, |a, &b| a.max(b)) / res as f64;
    let n = ext.map(|e| (e / h).ceil() as u32 + 1);
    let idx = |x: u32, y: u32, z: u32| ((z * n[1] + y) * n[0] + x) as usize;
    let pos = |x: u32, y: u32, z: u32| {
        [
            lo[0] + x as f64 * h,
            lo[1] + y as f64 * h,
            lo[2] + z as f64 * h,
        ]
    };
    let mut vals = vec![0.0; (n[0] * n[1] * n[2]) as usize];
    for z in 0..n[2] {
        for y in 0..n[1] {
            for x in 0..n[0] {
                let v = f(pos(x, y, z));
                // Keep samples off the level set so no output vertex lands on a grid point.
                vals[idx(x, y, z)] = if v.abs() < 1e-9 { 1e-9 } else { v };
            }
        }
    }
    let corner = [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],
    ];
    let tets = [
        [0, 5, 1, 6],
        [0, 1, 2, 6],
        [0, 2, 3, 6],
        [0, 3, 7, 6],
        [0, 7, 4, 6],
        [0, 4, 5, 6],
    ];
    let mut m = Mesh::default();
    let mut edge_vertex: HashMap<(usize, usize), u32> = HashMap::new();
    for z in 0..n[2] - 1 {
        for y in 0..n[1] - 1 {
            for x in 0..n[0] - 1 {
                let g: Vec<(usize, [f64; 3])> = corner
                    .iter()
                    .map(|c| {
                        let (a, b, cc) = (x + c[0], y + c[1], z + c[2]);
                        (idx(a, b, cc), pos(a, b, cc))
                    })
                    .collect();
                for t in &tets {
                    let vs: Vec<(usize, [f64; 3], f64)> =
                        t.iter().map(|&k| (g[k].0, g[k].1, vals[g[k].0])).collect();
                    let inside: Vec<usize> = (0..4).filter(|&i| vs[i].2 < 0.0).collect();
                    let outside: Vec<usize> = (0..4).filter(|&i| vs[i].2 >= 0.0).collect();
                    let mut vert = |i: usize, o: usize| -> u32 {
                        let (a, b) = (vs[i], vs[o]);
                        let key = (a.0.min(b.0), a.0.max(b.0));
                        *edge_vertex.entry(key).or_insert_with(|| {
                            let s = a.2 / (a.2 - b.2);
                            m.positions.push([
                                a.1[0] + s * (b.1[0] - a.1[0]),
                                a.1[1] + s * (b.1[1] - a.1[1]),
                                a.1[2] + s * (b.1[2] - a.1[2]),
                            ]);
                            (m.positions.len() - 1) as u32
                        })
                    };
                    let mut tris: Vec<([u32; 3], [f64; 3])> = Vec::new();
                    match (inside.len(), outside.len()) {
                        (1, 3) | (3, 1) => {
                            let (lone, others) = if inside.len() == 1 {
                                (inside[0], outside.clone())
                            } else {
                                (outside[0], inside.clone())
                            };
                            let tri = [
                                vert(lone, others[0]),
                                vert(lone, others[1]),
                                vert(lone, others[2]),
                            ];
                            let (i0, o0) = if inside.len() == 1 {
                                (lone, others[0])
                            } else {
                                (others[0], lone)
                            };
                            tris.push((tri, sub(vs[o0].1, vs[i0].1)));
                        }
                        (2, 2) => {
                            let (i0, i1, o0, o1) = (inside[0], inside[1], outside[0], outside[1]);
                            let q = [vert(i0, o0), vert(i0, o1), vert(i1, o1), vert(i1, o0)];
                            let d = sub(vs[o0].1, vs[i0].1);
                            tris.push(([q[0], q[1], q[2]], d));
                            tris.push(([q[0], q[2], q[3]], d));
                        }
                        _ => {}
                    }
                    for (mut tri, out_dir) in tris {
                        let [a, b, c] = tri.map(|v| m.positions[v as usize]);
                        if dot(cross(sub(b, a), sub(c, a)), out_dir) < 0.0 {
                            tri.swap(1, 2);
                        }
                        m.faces.push(tri);
                    }
                }
            }
        }
    }
    finish(m, "implicit")
}

/// A named sample mesh and the file it is written to under `samples/`.
pub struct Sample {
    /// File name, e.g. `torus.obj`.
    pub file: &'static str,
    /// What it exercises.
    pub about: &'static str,
    /// The mesh.
    pub mesh: Mesh,
}

/// The committed samples. `with_high` adds the ≈100k-face bumpy sphere, which is generated on
/// demand rather than committed.
pub fn samples(with_high: bool) -> Vec<Sample> {
    let mut v = vec![
        Sample {
            file: "torus.obj",
            about: "closed, genus 1",
            mesh: torus(1.0, 0.35, 48, 24),
        },
        Sample {
            file: "genus2.obj",
            about: "closed, genus 2 (two merged tori)",
            mesh: genus2(36),
        },
        Sample {
            file: "cylinder_open.obj",
            about: "open, genus 0, two boundary loops",
            mesh: open_cylinder(0.5, 2.0, 32, 16),
        },
        Sample {
            file: "bumpy_sphere_low.obj",
            about: "closed, genus 0: low-poly bake target for bumpy_sphere_high",
            mesh: cube_sphere(12, 0.0),
        },
        Sample {
            file: "crate.obj",
            about: "closed box with hard edges (split normals) and per-side UVs",
            mesh: crate_box([1.0, 0.8, 0.6], 4),
        },
    ];
    if with_high {
        v.push(Sample {
            file: "bumpy_sphere_high.obj",
            about: "closed, genus 0, ~100k faces: high-poly bake source (not committed)",
            mesh: cube_sphere(91, 0.04),
        });
    }
    v
}
