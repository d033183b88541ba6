//! Wavefront OBJ reading and writing.
//!
//! Our own parser rather than `tobj`: a build step needs errors that name the line
//! (`cow.obj:812: face refers to vertex 3001 but only 2903 are defined`), tolerance for the
//! keywords real exporters emit, vertex colours after `v`, and exact knowledge of how OBJ's
//! separate position/uv/normal indices became unified vertices. `tobj` reports a bare enum
//! without a line and silently reindexes, so the cleanup report could not point at the file.

use std::fmt::Write as _;
use std::path::Path;

use super::{Asset, Mesh, MeshError, Origin, OutputMesh};
use crate::hash::FastMap;

/// A face corner as written: 0-based indices into positions, texcoords and normals.
type Corner = (u32, Option<u32>, Option<u32>);

/// What an OBJ writer needs to reproduce the file's own indexing.
#[derive(Debug, Clone, Default)]
pub struct ObjSource {
    /// Material library paths as the file named them (relative to the file's folder).
    pub mtllibs: Vec<String>,
    /// The file's arrays and index triples; `None` for meshes made in code.
    pub indexing: Option<ObjIndexing>,
}

/// An OBJ file's `v`/`vt`/`vn` arrays in file order, and the `(v, vt, vn)` triple each loaded
/// vertex was made from, so a mesh read from OBJ is written back with the same indices.
#[derive(Debug, Clone, Default)]
pub struct ObjIndexing {
    /// `v` positions, unused ones included.
    pub positions: Vec<[f64; 3]>,
    /// Colours after `v`, if any position had them.
    pub colors: Option<Vec<[f32; 4]>>,
    /// `vt` values.
    pub texcoords: Vec<[f32; 2]>,
    /// `vn` values.
    pub normals: Vec<[f32; 3]>,
    /// 0-based `(v, vt, vn)` per loaded vertex.
    pub corners: Vec<(u32, Option<u32>, Option<u32>)>,
}

struct RawFace {
    line: usize,
    /// The face's range of the parser's corner list.
    corners: std::ops::Range<usize>,
    material: u32,
    group: u32,
}

/// Parses OBJ text. Polygons are triangulated (ear clipping in their best-fit plane, so concave
/// n-gons come out right); faces keep file order; `o`/`g` become groups, `usemtl` materials.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Asset, MeshError> {
    let err = |line: usize, message: String| MeshError::Obj {
        path: path.to_path_buf(),
        line,
        message,
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        err(line, "not a text OBJ file (invalid UTF-8)".into())
    })?;

    let mut positions: Vec<[f64; 3]> = Vec::new();
    let mut colors: Vec<[f32; 4]> = Vec::new();
    let mut texcoords: Vec<[f32; 2]> = Vec::new();
    let mut normals: Vec<[f32; 3]> = Vec::new();
    let mut faces: Vec<RawFace> = Vec::new();
    let mut materials: Vec<String> = vec![String::new()];
    let mut groups: Vec<String> = vec![String::new()];
    let mut material = 0u32;
    let mut group = 0u32;
    let mut mtllibs = Vec::new();
    let mut any_color = false;

    let mut logical = String::new();
    let mut start_line = 0;
    // Reused per statement: a scan's million lines should not cost a million allocations.
    let mut nums: Vec<f64> = Vec::new();
    let mut corners: Vec<Corner> = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let raw = raw.strip_suffix('\r').unwrap_or(raw);
        if logical.is_empty() {
            start_line = i + 1;
        }
        // A trailing backslash continues the statement on the next line.
        if let Some(cont) = raw.strip_suffix('\\') {
            logical.push_str(cont);
            logical.push(' ');
            continue;
        }
        let line_no = start_line;
        let joined;
        let stmt = if logical.is_empty() {
            raw
        } else {
            logical.push_str(raw);
            joined = std::mem::take(&mut logical);
            joined.as_str()
        };
        let stmt = stmt.split('#').next().unwrap_or("").trim();
        if stmt.is_empty() {
            continue;
        }
        let mut tokens = stmt.split_ascii_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => {
                parse_floats(tokens, &mut nums).map_err(|m| err(line_no, m))?;
                match nums.len() {
                    3 | 4 => positions.push([nums[0], nums[1], nums[2]]),
                    6 | 7 => {
                        positions.push([nums[0], nums[1], nums[2]]);
                        // Colours pad back to the vertex index; missing ones are white.
                        colors.resize(positions.len() - 1, [1.0; 4]);
                        colors.push([nums[3] as f32, nums[4] as f32, nums[5] as f32, 1.0]);
                        any_color = true;
                    }
                    n => {
                        return Err(err(
                            line_no,
                            format!("vertex has {n} numbers (expected 3, 4 or 6)"),
                        ));
                    }
                }
            }
            "vt" => {
                parse_floats(tokens, &mut nums).map_err(|m| err(line_no, m))?;
                match nums.len() {
                    1..=3 => texcoords.push([nums[0] as f32, *nums.get(1).unwrap_or(&0.0) as f32]),
                    n => {
                        return Err(err(
                            line_no,
                            format!("texture coordinate has {n} numbers (expected 1 to 3)"),
                        ));
                    }
                }
            }
            "vn" => {
                parse_floats(tokens, &mut nums).map_err(|m| err(line_no, m))?;
                if nums.len() != 3 {
                    return Err(err(
                        line_no,
                        format!("normal has {} numbers (expected 3)", nums.len()),
                    ));
                }
                normals.push([nums[0] as f32, nums[1] as f32, nums[2] as f32]);
            }
            "f" | "fo" => {
                let count = tokens.clone().count();
                if count < 3 {
                    return Err(err(
                        line_no,
                        format!("face has {count} corners (at least 3 needed)"),
                    ));
                }
                let counts = [positions.len(), texcoords.len(), normals.len()];
                let first = corners.len();
                for t in tokens {
                    corners.push(parse_corner(t, counts).map_err(|m| err(line_no, m))?);
                }
                faces.push(RawFace {
                    line: line_no,
                    corners: first..corners.len(),
                    material,
                    group,
                });
            }
            "o" | "g" => {
                let name = tokens.collect::<Vec<_>>().join(" ");
                group = intern(&mut groups, name);
            }
            "usemtl" => {
                let name = tokens.collect::<Vec<_>>().join(" ");
                material = intern(&mut materials, name);
            }
            "mtllib" => mtllibs.extend(tokens.map(|s| s.to_string())),
            // Smoothing groups, lines, points, free-form geometry and the rest carry nothing
            // the triangle stages use; real exporters emit them, so they are not errors.
            _ => {}
        }
    }

    // Indices were checked against the counts at the face's line for relative indices; forward
    // references are invalid OBJ, so check absolute ones against the final counts here too.
    for f in &faces {
        for &(v, t, n) in &corners[f.corners.clone()] {
            if v as usize >= positions.len() {
                return Err(err(
                    f.line,
                    format!(
                        "face refers to vertex {} but only {} are defined",
                        v as u64 + 1,
                        positions.len()
                    ),
                ));
            }
            if let Some(t) = t.filter(|&t| t as usize >= texcoords.len()) {
                return Err(err(
                    f.line,
                    format!(
                        "face refers to texture coordinate {} but only {} are defined",
                        t as u64 + 1,
                        texcoords.len()
                    ),
                ));
            }
            if let Some(n) = n.filter(|&n| n as usize >= normals.len()) {
                return Err(err(
                    f.line,
                    format!(
                        "face refers to normal {} but only {} are defined",
                        n as u64 + 1,
                        normals.len()
                    ),
                ));
            }
        }
    }
    if any_color {
        colors.resize(positions.len(), [1.0; 4]);
    }

    let any_uv = corners.iter().any(|c| c.1.is_some());
    let any_normal = corners.iter().any(|c| c.2.is_some());
    let mut mesh = Mesh {
        materials,
        groups,
        ..Mesh::default()
    };
    let mut uv0 = Vec::new();
    let mut nrm = Vec::new();
    let mut col = Vec::new();
    let mut unified: FastMap<Corner, u32> = FastMap::default();
    let mut vertex_corner: Vec<Corner> = Vec::new();
    let mut tri_scratch = Vec::new();
    let (mut ids, mut pts) = (Vec::new(), Vec::new());
    for f in &faces {
        let face = &corners[f.corners.clone()];
        ids.clear();
        ids.extend(face.iter().map(|&c| {
            *unified.entry(c).or_insert_with(|| {
                let id = mesh.positions.len() as u32;
                vertex_corner.push(c);
                mesh.positions.push(positions[c.0 as usize]);
                if any_uv {
                    uv0.push(c.1.map_or([0.0; 2], |t| texcoords[t as usize]));
                }
                if any_normal {
                    nrm.push(c.2.map_or([0.0; 3], |n| normals[n as usize]));
                }
                if any_color {
                    col.push(colors[c.0 as usize]);
                }
                id
            })
        }));
        pts.clear();
        pts.extend(face.iter().map(|c| positions[c.0 as usize]));
        tri_scratch.clear();
        triangulate(&pts, &mut tri_scratch);
        for t in &tri_scratch {
            mesh.faces.push([ids[t[0]], ids[t[1]], ids[t[2]]]);
            mesh.face_material.push(f.material);
            mesh.face_group.push(f.group);
        }
    }
    if any_uv {
        mesh.uv_sets.push(uv0);
    }
    mesh.normals = any_normal.then_some(nrm);
    mesh.colors = any_color.then_some(col);
    Ok(Asset {
        path: path.to_path_buf(),
        mesh,
        origin: Origin::Obj(ObjSource {
            mtllibs,
            indexing: Some(ObjIndexing {
                positions,
                colors: any_color.then_some(colors),
                texcoords,
                normals,
                corners: vertex_corner,
            }),
        }),
    })
}

fn intern(names: &mut Vec<String>, name: String) -> u32 {
    match names.iter().position(|n| *n == name) {
        Some(i) => i as u32,
        None => {
            names.push(name);
            (names.len() - 1) as u32
        }
    }
}

/// Parses every token as a number into `out` (cleared first).
fn parse_floats<'a>(
    tokens: impl Iterator<Item = &'a str>,
    out: &mut Vec<f64>,
) -> Result<(), String> {
    out.clear();
    for t in tokens {
        out.push(
            t.parse::<f64>()
                .map_err(|_| format!("`{t}` is not a number"))?,
        );
    }
    Ok(())
}

/// Parses `v`, `v/vt`, `v//vn` or `v/vt/vn`, resolving negative (relative) indices against the
/// counts defined so far.
fn parse_corner(token: &str, counts: [usize; 3]) -> Result<Corner, String> {
    let mut parts = token.split('/');
    let mut idx = |k: usize, required: bool| -> Result<Option<u32>, String> {
        match parts.next() {
            None | Some("") if !required => Ok(None),
            None | Some("") => Err(format!("face corner `{token}` has no vertex index")),
            Some(s) => {
                let i: i64 = s
                    .parse()
                    .map_err(|_| format!("face corner `{token}`: `{s}` is not an index"))?;
                let resolved = if i > 0 {
                    i - 1
                } else if i < 0 {
                    counts[k] as i64 + i
                } else {
                    return Err(format!("face corner `{token}`: index 0 is invalid in OBJ"));
                };
                if resolved < 0 || resolved > u32::MAX as i64 - 1 {
                    return Err(format!(
                        "face corner `{token}`: index {i} is out of range ({} defined)",
                        counts[k]
                    ));
                }
                Ok(Some(resolved as u32))
            }
        }
    };
    let v = idx(0, true)?.unwrap_or(0);
    let t = idx(1, false)?;
    let n = idx(2, false)?;
    if parts.next().is_some() {
        return Err(format!("face corner `{token}` has more than three indices"));
    }
    Ok((v, t, n))
}

/// Triangulates a simple polygon given by its corner positions, appending index triples.
///
/// Ear clipping in the plane of the polygon's Newell normal, which handles concave quads and
/// n-gons that a fan would fold over. If no ear can be found (self-intersecting or degenerate
/// polygon) the remainder is fanned, so every corner still ends up in a triangle.
///
/// Ears are tried from the second corner on, so a convex polygon comes out as the fan from its
/// first corner: the triangles tinyobjloader, Assimp and three.js make of it, and a quad is
/// cut along the diagonal from its first corner as the file's author saw it shaded. (Trying
/// the first corner first cut every convex quad along the other diagonal.)
fn triangulate(pts: &[[f64; 3]], out: &mut Vec<[usize; 3]>) {
    let n = pts.len();
    if n == 3 {
        out.push([0, 1, 2]);
        return;
    }
    // Newell normal and a 2D frame in its plane.
    let mut nrm = [0.0f64; 3];
    for i in 0..n {
        let (a, b) = (pts[i], pts[(i + 1) % n]);
        nrm[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nrm[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nrm[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    let axis = (0..3)
        .max_by(|&a, &b| nrm[a].abs().total_cmp(&nrm[b].abs()))
        .unwrap_or(2);
    let (ax, ay) = ((axis + 1) % 3, (axis + 2) % 3);
    let sign = if nrm[axis] >= 0.0 { 1.0 } else { -1.0 };
    let p2: Vec<[f64; 2]> = pts.iter().map(|p| [p[ax], p[ay] * sign]).collect();
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut ring: Vec<usize> = (0..n).collect();
    while ring.len() > 3 {
        let m = ring.len();
        let ear = (1..m).chain(0..1).find(|&i| {
            let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
            if cross(p2[a], p2[b], p2[c]) <= 0.0 {
                return false;
            }
            ring.iter().all(|&q| {
                q == a
                    || q == b
                    || q == c
                    || !(cross(p2[a], p2[b], p2[q]) >= 0.0
                        && cross(p2[b], p2[c], p2[q]) >= 0.0
                        && cross(p2[c], p2[a], p2[q]) >= 0.0)
            })
        });
        match ear {
            Some(i) => {
                let (a, b, c) = (ring[(i + m - 1) % m], ring[i], ring[(i + 1) % m]);
                out.push([a, b, c]);
                ring.remove(i);
            }
            None => break,
        }
    }
    for i in 1..ring.len() - 1 {
        out.push([ring[0], ring[i], ring[i + 1]]);
    }
}

/// Writes an OBJ with `v`, `vt`, `vn` and `f v/vt/vn`.
///
/// A mesh read from OBJ is written with the file's own `v`/`vt`/`vn` arrays and indices (a new
/// UV set replaces `vt`), so an identity round trip reproduces the file's indexing. Anything
/// else has positions, UVs and normals each de-duplicated by exact value, so seam copies of a
/// vertex share their `v` line and differ only in `vt`.
pub fn write(path: &Path, asset: &Asset, out: &OutputMesh) -> Result<(), MeshError> {
    let mesh = &asset.mesh;
    let mut text = String::with_capacity(out.faces.len() * 64);
    let _ = writeln!(text, "# written by unfold {}", env!("CARGO_PKG_VERSION"));
    let indexing = match &asset.origin {
        Origin::Obj(src) => {
            let src_dir = asset.path.parent().unwrap_or(Path::new(""));
            let dst_dir = path.parent().unwrap_or(Path::new(""));
            for lib in &src.mtllibs {
                let rel = crate::fsutil::relative_to(&src_dir.join(lib), dst_dir);
                let _ = writeln!(text, "mtllib {}", crate::fsutil::as_uri_path(&rel));
            }
            src.indexing.as_ref()
        }
        Origin::Gltf(_) => None,
    };

    let mut corner_ids: Vec<Corner> = Vec::with_capacity(out.vertex_source.len());
    let mut pos_ids: FastMap<[u64; 3], u32> = FastMap::default();
    let mut uv_ids: FastMap<[u32; 2], u32> = FastMap::default();
    let mut nrm_ids: FastMap<[u32; 3], u32> = FastMap::default();
    let (mut vlines, mut vtlines, mut vnlines) = (String::new(), String::new(), String::new());
    // Texture coordinates in order of first use, written out once all are known.
    let mut unique_uv: Vec<[f32; 2]> = Vec::new();
    let mut dedup_uv = |t: [f32; 2]| {
        let next = uv_ids.len() as u32;
        *uv_ids.entry(t.map(f32::to_bits)).or_insert_with(|| {
            unique_uv.push(t);
            next
        })
    };
    if let Some(ix) = indexing {
        vlines = lines(ix.positions.len(), |k, text| {
            let p = ix.positions[k];
            let _ = write!(text, "v {} {} {}", p[0], p[1], p[2]);
            if let Some(c) = &ix.colors {
                let _ = write!(text, " {} {} {}", c[k][0], c[k][1], c[k][2]);
            }
            text.push('\n');
        });
        if out.uv.is_none() {
            vtlines = vt_lines(&ix.texcoords);
        }
        vnlines = lines(ix.normals.len(), |k, text| {
            let n = ix.normals[k];
            let _ = writeln!(text, "vn {} {} {}", n[0], n[1], n[2]);
        });
        for (o, &src) in out.vertex_source.iter().enumerate() {
            let (p, t, n) = ix.corners[src as usize];
            let t = match &out.uv {
                Some(uv) => Some(dedup_uv(uv[o])),
                None => t,
            };
            corner_ids.push((p, t, n));
        }
    } else {
        for (o, &src) in out.vertex_source.iter().enumerate() {
            let src = src as usize;
            let p = mesh.positions[src];
            let next = pos_ids.len() as u32;
            let pid = *pos_ids.entry(p.map(f64::to_bits)).or_insert_with(|| {
                let _ = write!(vlines, "v {} {} {}", p[0], p[1], p[2]);
                if let Some(c) = &mesh.colors {
                    let c = c[src];
                    let _ = write!(vlines, " {} {} {}", c[0], c[1], c[2]);
                }
                vlines.push('\n');
                next
            });
            let t = match &out.uv {
                Some(uv) => Some(uv[o]),
                None => mesh.uv_sets.first().map(|set| set[src]),
            };
            let tid = t.map(&mut dedup_uv);
            let nid = mesh.normals.as_ref().map(|nr| {
                let n = nr[src];
                let next = nrm_ids.len() as u32;
                *nrm_ids.entry(n.map(f32::to_bits)).or_insert_with(|| {
                    let _ = writeln!(vnlines, "vn {} {} {}", n[0], n[1], n[2]);
                    next
                })
            });
            corner_ids.push((pid, tid, nid));
        }
    }
    if !unique_uv.is_empty() {
        vtlines = vt_lines(&unique_uv);
    }
    text.push_str(&vlines);
    text.push_str(&vtlines);
    text.push_str(&vnlines);

    // A face line is preceded by `g` or `usemtl` where its group or material differs from the
    // previous face's, so each face can be written on its own.
    let face_lines = lines(out.faces.len(), |i, text| {
        let f = &out.faces[i];
        let src_face = out.face_source[i];
        let (cur_group, cur_mat) = match i.checked_sub(1) {
            Some(prev) => {
                let s = out.face_source[prev] as usize;
                (mesh.face_group[s], mesh.face_material[s])
            }
            None => (u32::MAX, u32::MAX),
        };
        let g = mesh.face_group[src_face as usize];
        if g != cur_group {
            let name = mesh.groups.get(g as usize).map_or("", String::as_str);
            let _ = writeln!(text, "g {}", if name.is_empty() { "default" } else { name });
        }
        let m = mesh.face_material[src_face as usize];
        if m != cur_mat
            && let Some(name) = mesh.materials.get(m as usize).filter(|n| !n.is_empty())
        {
            let _ = writeln!(text, "usemtl {name}");
        }
        // A face writes texture or normal indices only if all three corners have them.
        let c = f.map(|v| corner_ids[v as usize]);
        let has_t = c.iter().all(|x| x.1.is_some());
        let has_n = c.iter().all(|x| x.2.is_some());
        text.push('f');
        for (p, t, n) in c {
            let (t, n) = (t.unwrap_or(0) + 1, n.unwrap_or(0) + 1);
            let _ = match (has_t, has_n) {
                (true, true) => write!(text, " {}/{t}/{n}", p + 1),
                (true, false) => write!(text, " {}/{t}", p + 1),
                (false, true) => write!(text, " {}//{n}", p + 1),
                (false, false) => write!(text, " {}", p + 1),
            };
        }
        text.push('\n');
    });
    text.push_str(&face_lines);
    super::write_atomically(path, text.as_bytes())
}

/// Items per parallel block of [`lines`]: fixed, so the blocks never depend on the thread
/// count (the text does not either way).
const LINES_BLOCK: usize = 4096;

/// The text `line` writes for items `0..n`, in order, written in parallel blocks: formatting
/// numbers is most of an OBJ writer's time.
fn lines(n: usize, line: impl Fn(usize, &mut String) + Sync) -> String {
    use rayon::prelude::*;
    let blocks: Vec<String> = (0..n.div_ceil(LINES_BLOCK))
        .into_par_iter()
        .map(|b| {
            let mut text = String::with_capacity(LINES_BLOCK * 32);
            for i in b * LINES_BLOCK..((b + 1) * LINES_BLOCK).min(n) {
                line(i, &mut text);
            }
            text
        })
        .collect();
    blocks.concat()
}

/// `vt` lines for texture coordinates, in order.
fn vt_lines(uv: &[[f32; 2]]) -> String {
    lines(uv.len(), |k, text| {
        let _ = writeln!(text, "vt {} {}", uv[k][0], uv[k][1]);
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(s: &str) -> Result<Asset, MeshError> {
        parse(Path::new("t.obj"), s.as_bytes())
    }

    #[test]
    fn concave_quad_is_triangulated_inside_the_polygon() {
        // An arrow-head quad: a fan from corner 0 would produce a triangle outside it.
        let a = parse_str("v 0 0 0\nv 2 1 0\nv 0 2 0\nv 0.5 1 0\nf 2 3 4 1\n").unwrap();
        let area: f64 = a
            .mesh
            .faces
            .iter()
            .map(|f| {
                let [p, q, r] = f.map(|i| a.mesh.positions[i as usize]);
                ((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])) / 2.0
            })
            .sum();
        // Polygon area by shoelace is 1.5; all triangles positive and summing to it.
        assert!((area - 1.5).abs() < 1e-12, "area {area}");
        assert_eq!(a.mesh.faces.len(), 2);
    }

    #[test]
    fn convex_polygons_are_fanned_from_their_first_corner() {
        let quad = parse_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n").unwrap();
        assert_eq!(quad.mesh.faces, vec![[0, 1, 2], [0, 2, 3]]);
        // A convex pentagon, not in the xy plane.
        let penta =
            parse_str("v 0 0 0\nv 0 2 0\nv 0 3 1\nv 0 2 2\nv 0 0 2\nf 1 2 3 4 5\n").unwrap();
        assert_eq!(penta.mesh.faces, vec![[0, 1, 2], [0, 2, 3], [0, 3, 4]]);
    }

    #[test]
    fn negative_indices_and_mixed_corners_resolve() {
        let a =
            parse_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf -3/-3 -2/-2 -1/-1\n")
                .unwrap();
        assert_eq!(a.mesh.faces, vec![[0, 1, 2]]);
        assert_eq!(a.mesh.uv_sets[0][2], [0.0, 1.0]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse_str("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.obj:3:") && e.contains("vertex 3"), "{e}");
        let e = parse_str("v 0 0\n").unwrap_err().to_string();
        assert!(e.contains("t.obj:1:"), "{e}");
        let e = parse_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("index 0"), "{e}");
    }

    #[test]
    fn written_faces_keep_their_groups_and_materials() {
        // Groups and materials switching at irregular faces, across the writer's parallel
        // blocks, with UVs per vertex: reading the written file back gives every face its
        // own group, material, corners and UVs.
        let n = 3 * LINES_BLOCK + 17;
        let mut src = String::new();
        for i in 0..n + 2 {
            let _ = writeln!(src, "v {i} {} 0", i % 7);
        }
        for i in 0..n {
            if i % 1000 == 0 || i == LINES_BLOCK {
                let _ = writeln!(src, "g part{}", i / 1000);
            }
            if i % 777 == 0 || i == 2 * LINES_BLOCK - 1 {
                let _ = writeln!(src, "usemtl m{}", (i / 777) % 3);
            }
            let _ = writeln!(src, "f {} {} {}", i + 1, i + 2, i + 3);
        }
        let a = parse_str(&src).unwrap();
        let uv: Vec<[f32; 2]> = (0..a.mesh.positions.len())
            .map(|v| [v as f32 / 8.0, (v % 5) as f32])
            .collect();
        let out = OutputMesh {
            uv: Some(uv.clone()),
            ..OutputMesh::identity(&a.mesh)
        };
        let path =
            std::env::temp_dir().join(format!("unfold-obj-groups-{}.obj", std::process::id()));
        write(&path, &a, &out).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let b = parse(&path, &bytes).unwrap();
        assert_eq!(b.mesh.faces.len(), n);
        let names = |m: &Mesh, f: usize| {
            (
                m.groups[m.face_group[f] as usize].clone(),
                m.materials[m.face_material[f] as usize].clone(),
            )
        };
        for f in 0..n {
            assert_eq!(names(&b.mesh, f), names(&a.mesh, f), "face {f}");
            let corner = |m: &Mesh, k: usize| m.positions[m.faces[f][k] as usize];
            let tex = |m: &Mesh, k: usize| m.uv_sets[0][m.faces[f][k] as usize];
            for k in 0..3 {
                assert_eq!(corner(&b.mesh, k), corner(&a.mesh, k), "face {f}");
                assert_eq!(tex(&b.mesh, k), uv[a.mesh.faces[f][k] as usize], "face {f}");
            }
        }
    }
}
