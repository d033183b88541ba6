//! glTF 2.0 / GLB reading and writing.
//!
//! **Transforms.** The stages need one consistent metric over the whole asset (texel density is
//! per world unit), so positions, normals and tangents are loaded in world space: each mesh of
//! the default scene is loaded once, with the world transform of the first node (depth-first,
//! scene order) that instances it. Further instances share its UVs, as they share its vertex
//! data in the file. Meshes not reachable from the scene are left alone and written back as
//! they were.
//!
//! **Writing preserves the asset.** The writer edits the source JSON document itself
//! (`serde_json::Value`, so unknown extensions and extras survive) and re-emits only the vertex
//! data of the primitives it loaded: every attribute (including joints, weights, morph targets
//! and any custom `_ATTRIBUTE`) is gathered through [`OutputMesh::vertex_source`], so seams
//! duplicate all of a vertex's data, not just its position. Materials, textures, nodes, skins
//! and animations are untouched; external images are embedded in a GLB or re-pointed relative
//! to a `.gltf` output's folder.

use std::collections::HashMap;
use std::path::Path;

use gltf::accessor::{DataType, Dimensions};
use gltf::mesh::Mode;
use serde_json::{Value, json};

use super::{Asset, Format, Mesh, MeshError, Origin, OutputMesh, WriteOptions};

/// Extensions that change how geometry is stored; we cannot read those buffers.
const UNSUPPORTED_REQUIRED: &[&str] = &["KHR_draco_mesh_compression", "EXT_meshopt_compression"];

/// The parts of a glTF file the writer needs to reproduce it.
#[derive(Debug, Clone)]
pub struct GltfSource {
    /// The document as JSON, exactly as read.
    pub json: Value,
    /// Buffer contents, by buffer index.
    pub buffers: Vec<Vec<u8>>,
    /// The triangle primitives that were loaded into the [`Mesh`], in load order.
    pub primitives: Vec<PrimitiveSlot>,
}

/// Where one glTF primitive's vertices and faces sit in the loaded [`Mesh`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PrimitiveSlot {
    /// Index into the document's `meshes`.
    pub mesh: usize,
    /// Index into that mesh's `primitives`.
    pub primitive: usize,
    /// First loaded vertex of this primitive.
    pub vertex_offset: u32,
    /// Number of vertices (the primitive's `POSITION` count).
    pub vertex_count: u32,
    /// First loaded face of this primitive.
    pub face_offset: u32,
    /// Number of triangles.
    pub face_count: u32,
}

/// Parses a `.gltf` or `.glb` file's bytes; external buffers are read relative to `path`.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Asset, MeshError> {
    let gltf = gltf::Gltf::from_slice(bytes)
        .map_err(|e| MeshError::gltf(path, format!("invalid glTF: {e}")))?;
    let json_bytes: Vec<u8> = if bytes.starts_with(b"glTF") {
        let glb = gltf::binary::Glb::from_slice(bytes)
            .map_err(|e| MeshError::gltf(path, format!("invalid GLB: {e}")))?;
        glb.json.into_owned()
    } else {
        bytes.to_vec()
    };
    let json: Value = serde_json::from_slice(&json_bytes)
        .map_err(|e| MeshError::gltf(path, format!("invalid JSON: {e}")))?;
    let doc = &gltf.document;
    for ext in doc.extensions_required() {
        if UNSUPPORTED_REQUIRED.contains(&ext) {
            return Err(MeshError::gltf(
                path,
                format!(
                    "requires extension {ext}, which unfold cannot decode; export uncompressed"
                ),
            ));
        }
    }

    let base = path.parent().unwrap_or(Path::new(""));
    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let data = match b.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                MeshError::gltf(
                    path,
                    format!("buffer {} refers to a missing GLB BIN chunk", b.index()),
                )
            })?,
            gltf::buffer::Source::Uri(uri) => read_uri(path, base, uri)?,
        };
        if data.len() < b.length() {
            return Err(MeshError::gltf(
                path,
                format!(
                    "buffer {} has {} bytes but declares byteLength {}",
                    b.index(),
                    data.len(),
                    b.length()
                ),
            ));
        }
        buffers.push(data);
    }

    // Meshes in the default scene, each with the world transform of its first instance.
    let mut first_instance: Vec<Option<[[f64; 4]; 4]>> = vec![None; doc.meshes().len()];
    let scene = doc.default_scene().or_else(|| doc.scenes().next());
    match scene {
        Some(scene) => {
            let mut visited = vec![false; doc.nodes().len()];
            for node in scene.nodes() {
                visit_node(path, &node, IDENTITY, &mut first_instance, &mut visited)?;
            }
        }
        // A document without scenes is a library of meshes: load them untransformed.
        None => first_instance.iter_mut().for_each(|m| *m = Some(IDENTITY)),
    }

    let mut mesh = Mesh::default();
    let mut primitives = Vec::new();
    let mut has_normals = false;
    let mut has_tangents = false;
    let mut has_colors = false;
    let mut uv_count = 0usize;
    struct Loaded {
        normals: Option<Vec<[f32; 3]>>,
        tangents: Option<Vec<[f32; 4]>>,
        colors: Option<Vec<[f32; 4]>>,
        uvs: Vec<Vec<[f32; 2]>>,
        count: usize,
    }
    let mut loaded: Vec<Loaded> = Vec::new();
    for gm in doc.meshes() {
        let Some(xf) = first_instance[gm.index()] else {
            continue;
        };
        for prim in gm.primitives() {
            if !matches!(
                prim.mode(),
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                continue;
            }
            let what = |s: &str| format!("mesh {} primitive {}: {s}", gm.index(), prim.index());
            let pos_acc = prim
                .get(&gltf::Semantic::Positions)
                .ok_or_else(|| MeshError::gltf(path, what("no POSITION attribute")))?;
            let pos = read_f32(path, &pos_acc, &buffers, 3)?;
            let count = pos_acc.count();
            let read_attr =
                |sem: gltf::Semantic, dims: usize| -> Result<Option<Vec<f32>>, MeshError> {
                    match prim.get(&sem) {
                        Some(acc) if acc.count() != count => Err(MeshError::gltf(
                            path,
                            what(&format!(
                                "{sem:?} has {} elements but POSITION has {count}",
                                acc.count()
                            )),
                        )),
                        Some(acc) => read_f32(path, &acc, &buffers, dims).map(Some),
                        None => Ok(None),
                    }
                };
            let normals = read_attr(gltf::Semantic::Normals, 3)?;
            let tangents = read_attr(gltf::Semantic::Tangents, 4)?;
            let colors = match prim.get(&gltf::Semantic::Colors(0)) {
                Some(acc) => {
                    let dims = if acc.dimensions() == Dimensions::Vec3 {
                        3
                    } else {
                        4
                    };
                    read_attr(gltf::Semantic::Colors(0), dims)?.map(|c| {
                        c.chunks_exact(dims)
                            .map(|q| [q[0], q[1], q[2], if dims == 4 { q[3] } else { 1.0 }])
                            .collect::<Vec<_>>()
                    })
                }
                None => None,
            };
            let mut uvs = Vec::new();
            while let Some(t) = read_attr(gltf::Semantic::TexCoords(uvs.len() as u32), 2)? {
                uvs.push(
                    t.chunks_exact(2)
                        .map(|q| [q[0], 1.0 - q[1]])
                        .collect::<Vec<_>>(),
                );
            }
            let raw_indices: Vec<u32> = match prim.indices() {
                Some(acc) => read_u32(path, &acc, &buffers)?,
                None => (0..count as u32).collect(),
            };
            if let Some(&bad) = raw_indices.iter().find(|&&i| i as usize >= count) {
                return Err(MeshError::gltf(
                    path,
                    what(&format!("index {bad} is out of range ({count} vertices)")),
                ));
            }
            let tris = assemble_triangles(prim.mode(), &raw_indices);

            let vertex_offset = mesh.positions.len() as u32;
            let face_offset = mesh.faces.len() as u32;
            let (m3, nm) = (upper3(&xf), normal_matrix(&xf));
            mesh.positions.extend(pos.chunks_exact(3).map(|p| {
                let p = [p[0] as f64, p[1] as f64, p[2] as f64];
                let q = mul3(&m3, p);
                [q[0] + xf[3][0], q[1] + xf[3][1], q[2] + xf[3][2]]
            }));
            let material = prim.material().index().map_or(0, |m| m as u32 + 1);
            let group = mesh.groups.len() as u32;
            mesh.groups.push(match gm.name() {
                Some(n) => format!("{n}/{}", prim.index()),
                None => format!("mesh{}/{}", gm.index(), prim.index()),
            });
            for t in &tris {
                mesh.faces.push(t.map(|i| i + vertex_offset));
                mesh.face_material.push(material);
                mesh.face_group.push(group);
            }
            let normals = normals.map(|n| {
                n.chunks_exact(3)
                    .map(|v| normalize(mul3(&nm, [v[0] as f64, v[1] as f64, v[2] as f64])))
                    .collect::<Vec<_>>()
            });
            let det_sign = if det3(&m3) < 0.0 { -1.0 } else { 1.0 };
            let tangents = tangents.map(|t| {
                t.chunks_exact(4)
                    .map(|v| {
                        let d = normalize(mul3(&m3, [v[0] as f64, v[1] as f64, v[2] as f64]));
                        [d[0], d[1], d[2], v[3] * det_sign]
                    })
                    .collect::<Vec<_>>()
            });
            has_normals |= normals.is_some();
            has_tangents |= tangents.is_some();
            has_colors |= colors.is_some();
            uv_count = uv_count.max(uvs.len());
            loaded.push(Loaded {
                normals,
                tangents,
                colors,
                uvs,
                count,
            });
            primitives.push(PrimitiveSlot {
                mesh: gm.index(),
                primitive: prim.index(),
                vertex_offset,
                vertex_count: count as u32,
                face_offset,
                face_count: tris.len() as u32,
            });
        }
    }

    // Attributes some primitives lack are filled with neutral values so the vectors stay
    // per-vertex; the writer re-emits each primitive from its own accessors, not from these.
    let concat = |f: &dyn Fn(&Loaded) -> Option<Vec<[f32; 4]>>, fill: [f32; 4]| -> Vec<[f32; 4]> {
        loaded
            .iter()
            .flat_map(|l| f(l).unwrap_or_else(|| vec![fill; l.count]))
            .collect()
    };
    if has_normals {
        mesh.normals = Some(
            concat(
                &|l| {
                    l.normals
                        .as_ref()
                        .map(|n| n.iter().map(|v| [v[0], v[1], v[2], 0.0]).collect())
                },
                [0.0; 4],
            )
            .into_iter()
            .map(|v| [v[0], v[1], v[2]])
            .collect(),
        );
    }
    if has_tangents {
        mesh.tangents = Some(concat(&|l| l.tangents.clone(), [1.0, 0.0, 0.0, 1.0]));
    }
    if has_colors {
        mesh.colors = Some(concat(&|l| l.colors.clone(), [1.0; 4]));
    }
    for set in 0..uv_count {
        mesh.uv_sets.push(
            loaded
                .iter()
                .flat_map(|l| {
                    l.uvs
                        .get(set)
                        .cloned()
                        .unwrap_or_else(|| vec![[0.0; 2]; l.count])
                })
                .collect(),
        );
    }
    mesh.materials = std::iter::once(String::new())
        .chain(doc.materials().map(|m| {
            m.name().map_or_else(
                || format!("material{}", m.index().unwrap_or(0)),
                str::to_string,
            )
        }))
        .collect();
    if mesh.groups.is_empty() {
        mesh.groups.push(String::new());
    }
    Ok(Asset {
        path: path.to_path_buf(),
        mesh,
        origin: Origin::Gltf(Box::new(GltfSource {
            json,
            buffers,
            primitives,
        })),
    })
}

type Mat4 = [[f64; 4]; 4];
const IDENTITY: Mat4 = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
    [0.0, 0.0, 0.0, 1.0],
];

/// Column-major 4×4 product `a · b`, as glTF stores matrices.
fn mat_mul(a: &Mat4, b: &Mat4) -> Mat4 {
    let mut r = [[0.0; 4]; 4];
    for (c, col) in r.iter_mut().enumerate() {
        for (row, v) in col.iter_mut().enumerate() {
            *v = (0..4).map(|k| a[k][row] * b[c][k]).sum();
        }
    }
    r
}

fn visit_node(
    path: &Path,
    node: &gltf::Node,
    parent: Mat4,
    first: &mut [Option<Mat4>],
    visited: &mut [bool],
) -> Result<(), MeshError> {
    // The node graph must be a forest; a cycle would recurse forever.
    if std::mem::replace(&mut visited[node.index()], true) {
        return Err(MeshError::gltf(
            path,
            format!(
                "node {} appears twice in the scene graph (cycle or shared child)",
                node.index()
            ),
        ));
    }
    let local = node.transform().matrix().map(|c| c.map(f64::from));
    let world = mat_mul(&parent, &local);
    if let Some(m) = node.mesh() {
        first[m.index()].get_or_insert(world);
    }
    for child in node.children() {
        visit_node(path, &child, world, first, visited)?;
    }
    Ok(())
}

fn upper3(m: &Mat4) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|c| [m[c][0], m[c][1], m[c][2]])
}
fn mul3(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [0, 1, 2].map(|r| m[0][r] * v[0] + m[1][r] * v[1] + m[2][r] * v[2])
}
fn det3(m: &[[f64; 3]; 3]) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2])
        - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2])
        + m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2])
}
/// Inverse transpose of the upper 3×3 (scaled by the determinant, which normalisation removes).
fn normal_matrix(m: &Mat4) -> [[f64; 3]; 3] {
    let a = upper3(m);
    let c = |i: usize, j: usize| a[i % 3][j % 3];
    // Cofactor matrix, column-major: cof[col][row].
    let mut r = [[0.0; 3]; 3];
    for (col, rc) in r.iter_mut().enumerate() {
        for (row, v) in rc.iter_mut().enumerate() {
            *v = c(col + 1, row + 1) * c(col + 2, row + 2)
                - c(col + 2, row + 1) * c(col + 1, row + 2);
        }
    }
    r
}
fn normalize(v: [f64; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if l > 0.0 && l.is_finite() {
        [(v[0] / l) as f32, (v[1] / l) as f32, (v[2] / l) as f32]
    } else {
        [v[0] as f32, v[1] as f32, v[2] as f32]
    }
}

fn assemble_triangles(mode: Mode, idx: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        Mode::TriangleStrip => (2..idx.len())
            .map(|i| {
                if i % 2 == 0 {
                    [idx[i - 2], idx[i - 1], idx[i]]
                } else {
                    [idx[i - 1], idx[i - 2], idx[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..idx.len())
            .map(|i| [idx[0], idx[i - 1], idx[i]])
            .collect(),
        _ => idx.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
    }
}

/// Reads a buffer or image URI: a base64 `data:` URI or a file relative to the glTF's folder.
fn read_uri(path: &Path, base: &Path, uri: &str) -> Result<Vec<u8>, MeshError> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let (_, payload) = rest
            .split_once(";base64,")
            .ok_or_else(|| MeshError::gltf(path, "data URI is not base64-encoded"))?;
        return base64_decode(payload)
            .ok_or_else(|| MeshError::gltf(path, "data URI holds invalid base64"));
    }
    let file = base.join(percent_decode(uri));
    std::fs::read(&file).map_err(|e| {
        MeshError::gltf(
            path,
            format!("cannot read referenced file {}: {e}", file.display()),
        )
    })
}

fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if b[i] == b'%'
            && i + 2 < b.len()
            && let (Some(h), Some(l)) = (hex(b[i + 1]), hex(b[i + 2]))
        {
            out.push((h * 16 + l) as u8);
            i += 3;
            continue;
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn base64_decode(s: &str) -> Option<Vec<u8>> {
    let val = |c: u8| -> Option<u32> {
        Some(match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            _ => return None,
        } as u32)
    };
    let clean: Vec<u8> = s
        .bytes()
        .filter(|c| !c.is_ascii_whitespace() && *c != b'=')
        .collect();
    let mut out = Vec::with_capacity(clean.len() * 3 / 4);
    for chunk in clean.chunks(4) {
        let mut acc = 0u32;
        for (k, &c) in chunk.iter().enumerate() {
            acc |= val(c)? << (18 - 6 * k);
        }
        let n = match chunk.len() {
            4 => 3,
            3 => 2,
            2 => 1,
            _ => return None,
        };
        out.extend_from_slice(&acc.to_be_bytes()[1..1 + n]);
    }
    Some(out)
}

fn type_name(d: Dimensions) -> &'static str {
    match d {
        Dimensions::Scalar => "SCALAR",
        Dimensions::Vec2 => "VEC2",
        Dimensions::Vec3 => "VEC3",
        Dimensions::Vec4 => "VEC4",
        Dimensions::Mat2 => "MAT2",
        Dimensions::Mat3 => "MAT3",
        Dimensions::Mat4 => "MAT4",
    }
}

fn component_size(t: DataType) -> usize {
    match t {
        DataType::I8 | DataType::U8 => 1,
        DataType::I16 | DataType::U16 => 2,
        DataType::U32 | DataType::F32 => 4,
    }
}

/// The accessor's elements as tightly packed bytes: byte stride removed, sparse substitutions
/// applied, a view-less accessor materialised as zeros. Every range is checked against the
/// buffer, so a truncated or lying file is an error, not a panic.
fn accessor_bytes(
    path: &Path,
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
) -> Result<(Vec<u8>, usize), MeshError> {
    let comps = acc.dimensions().multiplicity();
    if matches!(
        acc.dimensions(),
        Dimensions::Mat2 | Dimensions::Mat3 | Dimensions::Mat4
    ) {
        return Err(MeshError::gltf(
            path,
            format!(
                "accessor {}: matrix accessors are not vertex data",
                acc.index()
            ),
        ));
    }
    let elem = component_size(acc.data_type()) * comps;
    let count = acc.count();
    let bad = |s: String| MeshError::gltf(path, format!("accessor {}: {s}", acc.index()));
    let view_slice = |view: &gltf::buffer::View| -> Result<&[u8], MeshError> {
        let buf = buffers
            .get(view.buffer().index())
            .ok_or_else(|| bad("buffer missing".into()))?;
        view.offset()
            .checked_add(view.length())
            .and_then(|end| buf.get(view.offset()..end))
            .ok_or_else(|| bad(format!("buffer view {} exceeds its buffer", view.index())))
    };
    let total = count
        .checked_mul(elem)
        .ok_or_else(|| bad("element count overflows".into()))?;
    let mut out = match acc.view() {
        None => vec![0u8; total],
        Some(view) => {
            let data = view_slice(&view)?;
            let stride = view.stride().unwrap_or(elem).max(elem);
            let needed = if count == 0 {
                0
            } else {
                (count - 1)
                    .checked_mul(stride)
                    .and_then(|v| v.checked_add(acc.offset() + elem))
                    .ok_or_else(|| bad("byte range overflows".into()))?
            };
            if needed > data.len() {
                return Err(bad(format!(
                    "needs {needed} bytes but its buffer view has {}",
                    data.len()
                )));
            }
            let mut out = Vec::with_capacity(total);
            for i in 0..count {
                let s = acc.offset() + i * stride;
                out.extend_from_slice(&data[s..s + elem]);
            }
            out
        }
    };
    if let Some(sparse) = acc.sparse() {
        let n = sparse.count();
        let iv = sparse.indices();
        let isz = match iv.index_type() {
            gltf::accessor::sparse::IndexType::U8 => 1,
            gltf::accessor::sparse::IndexType::U16 => 2,
            gltf::accessor::sparse::IndexType::U32 => 4,
        };
        let idata = view_slice(&iv.view())?;
        let vv = sparse.values();
        let vdata = view_slice(&vv.view())?;
        if iv.offset() + n * isz > idata.len() || vv.offset() + n * elem > vdata.len() {
            return Err(bad("sparse data exceeds its buffer view".into()));
        }
        for k in 0..n {
            let s = iv.offset() + k * isz;
            let i = match isz {
                1 => idata[s] as usize,
                2 => u16::from_le_bytes([idata[s], idata[s + 1]]) as usize,
                _ => u32::from_le_bytes([idata[s], idata[s + 1], idata[s + 2], idata[s + 3]])
                    as usize,
            };
            if i >= count {
                return Err(bad(format!(
                    "sparse index {i} out of range ({count} elements)"
                )));
            }
            let v = vv.offset() + k * elem;
            out[i * elem..(i + 1) * elem].copy_from_slice(&vdata[v..v + elem]);
        }
    }
    Ok((out, elem))
}

/// Decodes one component at `bytes[..]` as f64, applying glTF's normalisation rules.
fn decode_component(t: DataType, normalized: bool, b: &[u8]) -> f64 {
    match t {
        DataType::F32 => f32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
        DataType::U8 if normalized => b[0] as f64 / 255.0,
        DataType::U8 => b[0] as f64,
        DataType::I8 if normalized => (b[0] as i8 as f64 / 127.0).max(-1.0),
        DataType::I8 => b[0] as i8 as f64,
        DataType::U16 if normalized => u16::from_le_bytes([b[0], b[1]]) as f64 / 65535.0,
        DataType::U16 => u16::from_le_bytes([b[0], b[1]]) as f64,
        DataType::I16 if normalized => {
            (i16::from_le_bytes([b[0], b[1]]) as f64 / 32767.0).max(-1.0)
        }
        DataType::I16 => i16::from_le_bytes([b[0], b[1]]) as f64,
        DataType::U32 => u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f64,
    }
}

fn decode_all(acc: &gltf::Accessor, bytes: &[u8]) -> Vec<f64> {
    let cs = component_size(acc.data_type());
    bytes
        .chunks_exact(cs)
        .map(|c| decode_component(acc.data_type(), acc.normalized(), c))
        .collect()
}

fn read_f32(
    path: &Path,
    acc: &gltf::Accessor,
    buffers: &[Vec<u8>],
    dims: usize,
) -> Result<Vec<f32>, MeshError> {
    if acc.dimensions().multiplicity() != dims {
        return Err(MeshError::gltf(
            path,
            format!(
                "accessor {} has {:?} elements, expected {dims} components",
                acc.index(),
                acc.dimensions()
            ),
        ));
    }
    let (bytes, _) = accessor_bytes(path, acc, buffers)?;
    Ok(decode_all(acc, &bytes)
        .into_iter()
        .map(|v| v as f32)
        .collect())
}

fn read_u32(path: &Path, acc: &gltf::Accessor, buffers: &[Vec<u8>]) -> Result<Vec<u32>, MeshError> {
    if acc.dimensions() != Dimensions::Scalar || acc.data_type() == DataType::F32 {
        return Err(MeshError::gltf(
            path,
            format!(
                "index accessor {} is not an unsigned integer scalar",
                acc.index()
            ),
        ));
    }
    let (bytes, _) = accessor_bytes(path, acc, buffers)?;
    Ok(decode_all(acc, &bytes)
        .into_iter()
        .map(|v| v as u32)
        .collect())
}

/// Builds the output binary buffer and new accessors while editing the JSON document.
struct BinBuilder {
    bin: Vec<u8>,
}

impl BinBuilder {
    /// Appends `data` as a new buffer view (4-byte aligned) and returns its index.
    fn add_view(
        &mut self,
        root: &mut Value,
        data: &[u8],
        stride: Option<usize>,
        target: Option<u32>,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view =
            json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": data.len() });
        if let Some(s) = stride {
            view["byteStride"] = json!(s);
        }
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(data);
        push(root, "bufferViews", view)
    }
}

fn push(root: &mut Value, key: &str, v: Value) -> usize {
    if !root[key].is_array() {
        root[key] = json!([]);
    }
    let arr = root[key].as_array_mut().expect("just made an array");
    arr.push(v);
    arr.len() - 1
}

/// Writes `out` as glTF or GLB, preserving everything of `asset` that is not the loaded
/// primitives' vertex data (see the module docs). OBJ sources get a fresh minimal document.
pub fn write(
    path: &Path,
    asset: &Asset,
    out: &OutputMesh,
    options: WriteOptions,
    format: Format,
) -> Result<(), MeshError> {
    let out_err = |m: String| MeshError::Output {
        path: path.to_path_buf(),
        message: m,
    };
    let src: &GltfSource = match &asset.origin {
        Origin::Gltf(s) => s,
        Origin::Obj(_) => return write_fresh(path, &asset.mesh, out, options, format),
    };
    let mut root = src.json.clone();
    let gltf_doc =
        gltf::Gltf::from_slice(&serde_json::to_vec(&root).map_err(|e| out_err(e.to_string()))?)
            .map_err(|e| out_err(format!("source document no longer validates: {e}")))?;
    let doc = gltf_doc.document;

    // One output buffer: all source buffers (16-byte aligned, so their views keep their
    // alignment), then the new data.
    let mut b = BinBuilder { bin: Vec::new() };
    let mut base = Vec::new();
    for data in &src.buffers {
        while !b.bin.len().is_multiple_of(16) {
            b.bin.push(0);
        }
        base.push(b.bin.len());
        b.bin.extend_from_slice(data);
    }
    if let Some(views) = root["bufferViews"].as_array_mut() {
        for v in views {
            let bi = v["buffer"].as_u64().unwrap_or(0) as usize;
            let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
            v["buffer"] = json!(0);
            v["byteOffset"] = json!(off + base.get(bi).copied().unwrap_or(0));
        }
    }

    // Accessors referenced from one place only can be replaced in place; shared ones get a
    // new accessor so the other users keep their data.
    let mut uses: HashMap<usize, usize> = HashMap::new();
    for m in doc.meshes() {
        for p in m.primitives() {
            for (_, a) in p.attributes() {
                *uses.entry(a.index()).or_default() += 1;
            }
            if let Some(a) = p.indices() {
                *uses.entry(a.index()).or_default() += 1;
            }
            for t in p.morph_targets() {
                for a in [t.positions(), t.normals(), t.tangents()]
                    .into_iter()
                    .flatten()
                {
                    *uses.entry(a.index()).or_default() += 1;
                }
            }
        }
    }
    for s in doc.skins() {
        if let Some(a) = s.inverse_bind_matrices() {
            *uses.entry(a.index()).or_default() += 2;
        }
    }
    for an in doc.animations() {
        for s in an.samplers() {
            *uses.entry(s.input().index()).or_default() += 2;
            *uses.entry(s.output().index()).or_default() += 2;
        }
    }
    let place = |root: &mut Value, old: Option<usize>, acc: Value| -> usize {
        match old {
            Some(i) if uses.get(&i) == Some(&1) => {
                root["accessors"][i] = acc;
                i
            }
            _ => push(root, "accessors", acc),
        }
    };

    // Output faces grouped by the primitive their source face belongs to.
    let slot_of = |face: u32| -> Option<usize> {
        let i = src.primitives.partition_point(|s| s.face_offset <= face);
        (i > 0)
            .then(|| i - 1)
            .filter(|&i| face < src.primitives[i].face_offset + src.primitives[i].face_count)
    };
    let mut faces_of: Vec<Vec<usize>> = vec![Vec::new(); src.primitives.len()];
    for (of, &sf) in out.face_source.iter().enumerate() {
        let s = slot_of(sf)
            .ok_or_else(|| out_err(format!("face {sf} belongs to no loaded primitive")))?;
        faces_of[s].push(of);
    }

    let mut shifted_materials = Vec::new();
    for (slot, face_ids) in src.primitives.iter().zip(&faces_of) {
        if face_ids.is_empty() {
            continue;
        }
        let prim = doc
            .meshes()
            .nth(slot.mesh)
            .and_then(|m| m.primitives().nth(slot.primitive))
            .ok_or_else(|| out_err("primitive vanished from the document".into()))?;
        // Local vertex order: first use by the primitive's faces, so output is deterministic.
        let mut local: HashMap<u32, u32> = HashMap::new();
        let mut order: Vec<u32> = Vec::new();
        let mut indices: Vec<u32> = Vec::with_capacity(face_ids.len() * 3);
        for &of in face_ids {
            for &ov in &out.faces[of] {
                let id = *local.entry(ov).or_insert_with(|| {
                    order.push(ov);
                    (order.len() - 1) as u32
                });
                indices.push(id);
            }
        }
        let src_local: Vec<usize> = order
            .iter()
            .map(|&ov| {
                let sv = out.vertex_source[ov as usize];
                sv.checked_sub(slot.vertex_offset)
                    .filter(|&l| l < slot.vertex_count)
                    .map(|l| l as usize)
                    .ok_or_else(|| {
                        out_err(format!("output vertex {ov} comes from another primitive"))
                    })
            })
            .collect::<Result<_, _>>()?;

        let gather = |root: &mut Value,
                      b: &mut BinBuilder,
                      acc: &gltf::Accessor|
         -> Result<Value, MeshError> {
            let (bytes, elem) = accessor_bytes(path, acc, &src.buffers)?;
            let stride = elem.next_multiple_of(4);
            let mut data = vec![0u8; stride * src_local.len()];
            for (k, &l) in src_local.iter().enumerate() {
                data[k * stride..k * stride + elem]
                    .copy_from_slice(&bytes[l * elem..(l + 1) * elem]);
            }
            let view = b.add_view(root, &data, (stride != elem).then_some(stride), Some(34962));
            let mut a = json!({
                "bufferView": view,
                "componentType": acc.data_type().as_gl_enum(),
                "count": src_local.len(),
                "type": type_name(acc.dimensions()),
            });
            if acc.normalized() {
                a["normalized"] = json!(true);
            }
            let vals = decode_all(acc, &bytes);
            let comps = acc.dimensions().multiplicity();
            let mut lo = vec![f64::INFINITY; comps];
            let mut hi = vec![f64::NEG_INFINITY; comps];
            for &l in &src_local {
                for c in 0..comps {
                    lo[c] = lo[c].min(vals[l * comps + c]);
                    hi[c] = hi[c].max(vals[l * comps + c]);
                }
            }
            // Bounds in the component's own terms: glTF asks for un-normalised integers.
            let raw = |v: f64| -> Value {
                match (acc.data_type(), acc.normalized()) {
                    (DataType::F32, _) => json!(v as f32),
                    (t, true) => json!(
                        (v * match t {
                            DataType::U8 => 255.0,
                            DataType::I8 => 127.0,
                            DataType::U16 => 65535.0,
                            _ => 32767.0,
                        })
                        .round()
                    ),
                    _ => json!(v as i64),
                }
            };
            if acc.min().is_some()
                || acc.max().is_some()
                || src_local.is_empty()
                || lo.iter().all(|v| v.is_finite())
            {
                a["min"] = Value::Array(lo.into_iter().map(raw).collect());
                a["max"] = Value::Array(hi.into_iter().map(raw).collect());
            }
            Ok(a)
        };

        let mut attributes = serde_json::Map::new();
        let shift = usize::from(out.uv.is_some() && options.keep_original_uvs);
        for (sem, acc) in prim.attributes() {
            let name = match &sem {
                gltf::Semantic::TexCoords(n) if out.uv.is_some() => {
                    if shift == 0 {
                        continue;
                    }
                    format!("TEXCOORD_{}", *n as usize + shift)
                }
                other => other.to_string(),
            };
            let a = gather(&mut root, &mut b, &acc)?;
            let idx = place(&mut root, Some(acc.index()), a);
            attributes.insert(name, json!(idx));
        }
        if let Some(uv) = &out.uv {
            let mut data = Vec::with_capacity(order.len() * 8);
            let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
            for &ov in &order {
                let t = uv[ov as usize];
                let g = [t[0], 1.0 - t[1]];
                for c in 0..2 {
                    lo[c] = lo[c].min(g[c]);
                    hi[c] = hi[c].max(g[c]);
                    data.extend_from_slice(&g[c].to_le_bytes());
                }
            }
            let view = b.add_view(&mut root, &data, None, Some(34962));
            let a = json!({"bufferView": view, "componentType": 5126, "count": order.len(),
                "type": "VEC2", "min": lo, "max": hi});
            let old_uv0 = prim
                .get(&gltf::Semantic::TexCoords(0))
                .map(|a| a.index())
                .filter(|_| shift == 0);
            let idx = place(&mut root, old_uv0, a);
            attributes.insert("TEXCOORD_0".into(), json!(idx));
            if let Some(m) = prim.material().index().filter(|_| shift > 0) {
                shifted_materials.push(m);
            }
        }
        let mut targets = Vec::new();
        for t in prim.morph_targets() {
            let mut tm = serde_json::Map::new();
            for (name, acc) in [
                ("POSITION", t.positions()),
                ("NORMAL", t.normals()),
                ("TANGENT", t.tangents()),
            ] {
                if let Some(acc) = acc {
                    let a = gather(&mut root, &mut b, &acc)?;
                    tm.insert(name.into(), json!(place(&mut root, Some(acc.index()), a)));
                }
            }
            targets.push(Value::Object(tm));
        }
        let (ct, isz) = if order.len() <= u16::MAX as usize {
            (5123, 2)
        } else {
            (5125, 4)
        };
        let mut idata = Vec::with_capacity(indices.len() * isz);
        for &i in &indices {
            if isz == 2 {
                idata.extend_from_slice(&(i as u16).to_le_bytes());
            } else {
                idata.extend_from_slice(&i.to_le_bytes());
            }
        }
        let view = b.add_view(&mut root, &idata, None, Some(34963));
        let ia = json!({"bufferView": view, "componentType": ct, "count": indices.len(), "type": "SCALAR",
            "min": [indices.iter().min().copied().unwrap_or(0)], "max": [indices.iter().max().copied().unwrap_or(0)]});
        let iidx = place(&mut root, prim.indices().map(|a| a.index()), ia);

        let pj = &mut root["meshes"][slot.mesh]["primitives"][slot.primitive];
        pj["attributes"] = Value::Object(attributes);
        pj["indices"] = json!(iidx);
        pj["mode"] = json!(4);
        if !targets.is_empty() {
            pj["targets"] = Value::Array(targets);
        }
    }

    // Materials now see the original UVs one set further up.
    shifted_materials.sort_unstable();
    shifted_materials.dedup();
    for m in shifted_materials {
        shift_tex_coords(&mut root["materials"][m]);
    }

    // Images: embed external files in a GLB; re-point them from a .gltf in another folder.
    let src_dir = asset.path.parent().unwrap_or(Path::new("")).to_path_buf();
    let dst_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    if let Some(n) = root["images"].as_array().map(Vec::len) {
        for i in 0..n {
            let Some(uri) = root["images"][i]["uri"].as_str().map(str::to_string) else {
                continue;
            };
            if format == Format::Glb {
                let data = read_uri(&asset.path, &src_dir, &uri)?;
                let view = b.add_view(&mut root, &data, None, None);
                let img = &mut root["images"][i];
                img.as_object_mut().map(|o| o.remove("uri"));
                img["bufferView"] = json!(view);
                if img["mimeType"].is_null() {
                    img["mimeType"] = json!(guess_mime(&uri));
                }
            } else if !uri.starts_with("data:") {
                let rel = crate::fsutil::relative_to(&src_dir.join(percent_decode(&uri)), &dst_dir);
                root["images"][i]["uri"] =
                    json!(crate::fsutil::as_uri_path(&rel).replace(' ', "%20"));
            }
        }
    }
    let bin = drop_unreferenced_views(&mut root, &b.bin);
    emit(path, format, root, bin)
}

/// Every `"bufferView": index` anywhere in the document (accessors, sparse accessors, images,
/// and extensions such as Draco that name views the same way).
fn visit_view_refs(v: &mut Value, f: &mut impl FnMut(&mut Value)) {
    match v {
        Value::Object(o) => {
            for (k, child) in o.iter_mut() {
                if k == "bufferView" && child.is_u64() {
                    f(child);
                } else {
                    visit_view_refs(child, f);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|c| visit_view_refs(c, f)),
        _ => {}
    }
}

/// Rebuilds the single output buffer from the views something still refers to, renumbering
/// the references. The vertex data of replaced accessors would otherwise ride along in every
/// output, doubling a mesh's binary for nothing. Views keep 16-byte alignment.
fn drop_unreferenced_views(root: &mut Value, bin: &[u8]) -> Vec<u8> {
    let count = root["bufferViews"].as_array().map_or(0, Vec::len);
    let mut used = vec![false; count];
    visit_view_refs(root, &mut |r| {
        if let Some(i) = r.as_u64().map(|i| i as usize).filter(|&i| i < count) {
            used[i] = true;
        }
    });
    let mut new_index = vec![usize::MAX; count];
    let mut kept = Vec::new();
    let mut out = Vec::new();
    if let Some(views) = root["bufferViews"].as_array() {
        for (i, v) in views.iter().enumerate() {
            if !used[i] {
                continue;
            }
            let off = v["byteOffset"].as_u64().unwrap_or(0) as usize;
            let len = v["byteLength"].as_u64().unwrap_or(0) as usize;
            while !out.len().is_multiple_of(16) {
                out.push(0);
            }
            let mut v = v.clone();
            v["byteOffset"] = json!(out.len());
            out.extend_from_slice(bin.get(off..off + len).unwrap_or(&[]));
            new_index[i] = kept.len();
            kept.push(v);
        }
    }
    if count > 0 {
        root["bufferViews"] = Value::Array(kept);
    }
    visit_view_refs(root, &mut |r| {
        if let Some(&n) = r.as_u64().and_then(|i| new_index.get(i as usize)) {
            *r = json!(n);
        }
    });
    out
}

/// Writes the finished document and its single binary buffer as GLB or as `.gltf` + `.bin`.
fn emit(path: &Path, format: Format, mut root: Value, mut bin: Vec<u8>) -> Result<(), MeshError> {
    let out_err = |m: String| MeshError::Output {
        path: path.to_path_buf(),
        message: m,
    };
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let dst_dir = path.parent().unwrap_or(Path::new(""));
    let mut buffer = json!({ "byteLength": bin.len() });
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "mesh".into());
    let bin_name = format!("{stem}.bin");
    if format == Format::Gltf {
        buffer["uri"] = json!(bin_name.replace(' ', "%20"));
    }
    if bin.is_empty() {
        root.as_object_mut().map(|o| o.remove("buffers"));
    } else {
        root["buffers"] = json!([buffer]);
    }
    match format {
        Format::Glb => {
            let json_bytes = serde_json::to_vec(&root).map_err(|e| out_err(e.to_string()))?;
            let glb = gltf::binary::Glb {
                header: gltf::binary::Header {
                    magic: *b"glTF",
                    version: 2,
                    length: 0,
                },
                json: pad_json(json_bytes).into(),
                bin: (!bin.is_empty()).then(|| bin.as_slice().into()),
            };
            let bytes = glb
                .to_vec()
                .map_err(|e| out_err(format!("GLB encoding failed: {e}")))?;
            super::write_atomically(path, &bytes)
        }
        _ => {
            if !bin.is_empty() {
                super::write_atomically(&dst_dir.join(&bin_name), &bin)?;
            }
            let text = serde_json::to_vec_pretty(&root).map_err(|e| out_err(e.to_string()))?;
            super::write_atomically(path, &text)
        }
    }
}

fn pad_json(mut j: Vec<u8>) -> Vec<u8> {
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    j
}

fn guess_mime(uri: &str) -> &'static str {
    let lower = uri.to_ascii_lowercase();
    if lower.ends_with(".png") {
        "image/png"
    } else if lower.ends_with(".webp") {
        "image/webp"
    } else if lower.ends_with(".ktx2") {
        "image/ktx2"
    } else {
        "image/jpeg"
    }
}

/// Adds one to every `texCoord` of a material's texture references (and inserts `texCoord: 1`
/// where it was implicitly 0), recursing so extension textures follow too.
fn shift_tex_coords(v: &mut Value) {
    match v {
        Value::Object(o) => {
            if o.contains_key("index") && o.get("index").is_some_and(Value::is_u64) {
                let t = o.get("texCoord").and_then(Value::as_u64).unwrap_or(0);
                o.insert("texCoord".into(), json!(t + 1));
            }
            for (k, child) in o.iter_mut() {
                if k != "extras" {
                    shift_tex_coords(child);
                }
            }
        }
        Value::Array(a) => a.iter_mut().for_each(shift_tex_coords),
        _ => {}
    }
}

/// A new document for a mesh that did not come from glTF (an OBJ): one primitive per
/// material with positions, normals, colours and UVs, each primitive with its own vertices.
fn write_fresh(
    path: &Path,
    mesh: &Mesh,
    out: &OutputMesh,
    options: WriteOptions,
    format: Format,
) -> Result<(), MeshError> {
    let mut b = BinBuilder { bin: Vec::new() };
    let mut root = json!({ "asset": { "version": "2.0",
        "generator": concat!("unfold ", env!("CARGO_PKG_VERSION")) } });
    // Stable grouping: materials in order of first use by the output faces.
    let mut mat_order: Vec<u32> = Vec::new();
    let mut faces_of: HashMap<u32, Vec<usize>> = HashMap::new();
    for (of, &sf) in out.face_source.iter().enumerate() {
        let m = mesh.face_material[sf as usize];
        faces_of
            .entry(m)
            .or_insert_with(|| {
                mat_order.push(m);
                Vec::new()
            })
            .push(of);
    }
    let mut uv_sets: Vec<Vec<[f32; 2]>> = Vec::new();
    if let Some(uv) = &out.uv {
        uv_sets.push(uv.clone());
    }
    if out.uv.is_none() || options.keep_original_uvs {
        for set in &mesh.uv_sets {
            uv_sets.push(out.vertex_source.iter().map(|&v| set[v as usize]).collect());
        }
    }
    let mut primitives = Vec::new();
    for m in mat_order {
        let mut local: HashMap<u32, u32> = HashMap::new();
        let mut order: Vec<u32> = Vec::new();
        let mut idx: Vec<u8> = Vec::new();
        for &of in &faces_of[&m] {
            for &ov in &out.faces[of] {
                let id = *local.entry(ov).or_insert_with(|| {
                    order.push(ov);
                    (order.len() - 1) as u32
                });
                idx.extend_from_slice(&id.to_le_bytes());
            }
        }
        let float_attr = |root: &mut Value,
                          b: &mut BinBuilder,
                          ty: &str,
                          vals: Vec<Vec<f32>>,
                          bounds: bool| {
            let comps = vals.first().map_or(0, Vec::len);
            let data: Vec<u8> = vals
                .iter()
                .flatten()
                .flat_map(|x| x.to_le_bytes())
                .collect();
            let view = b.add_view(root, &data, None, Some(34962));
            let mut a =
                json!({"bufferView": view, "componentType": 5126, "count": vals.len(), "type": ty});
            if bounds {
                let lo: Vec<f32> = (0..comps)
                    .map(|c| vals.iter().map(|v| v[c]).fold(f32::INFINITY, f32::min))
                    .collect();
                let hi: Vec<f32> = (0..comps)
                    .map(|c| vals.iter().map(|v| v[c]).fold(f32::NEG_INFINITY, f32::max))
                    .collect();
                a["min"] = json!(lo);
                a["max"] = json!(hi);
            }
            push(root, "accessors", a)
        };
        let src = |ov: &u32| out.vertex_source[*ov as usize] as usize;
        let mut attrs = serde_json::Map::new();
        let pos = order
            .iter()
            .map(|ov| mesh.positions[src(ov)].iter().map(|&x| x as f32).collect())
            .collect();
        attrs.insert(
            "POSITION".into(),
            json!(float_attr(&mut root, &mut b, "VEC3", pos, true)),
        );
        if let Some(n) = &mesh.normals {
            let vals = order.iter().map(|ov| n[src(ov)].to_vec()).collect();
            attrs.insert(
                "NORMAL".into(),
                json!(float_attr(&mut root, &mut b, "VEC3", vals, false)),
            );
        }
        if let Some(c) = &mesh.colors {
            let vals = order.iter().map(|ov| c[src(ov)].to_vec()).collect();
            attrs.insert(
                "COLOR_0".into(),
                json!(float_attr(&mut root, &mut b, "VEC4", vals, false)),
            );
        }
        for (k, set) in uv_sets.iter().enumerate() {
            let vals = order
                .iter()
                .map(|&ov| vec![set[ov as usize][0], 1.0 - set[ov as usize][1]])
                .collect();
            attrs.insert(
                format!("TEXCOORD_{k}"),
                json!(float_attr(&mut root, &mut b, "VEC2", vals, true)),
            );
        }
        let view = b.add_view(&mut root, &idx, None, Some(34963));
        let ia = push(
            &mut root,
            "accessors",
            json!({"bufferView": view, "componentType": 5125,
            "count": idx.len() / 4, "type": "SCALAR"}),
        );
        let mut prim = json!({ "attributes": attrs, "indices": ia, "mode": 4 });
        if let Some(name) = mesh.materials.get(m as usize).filter(|n| !n.is_empty()) {
            prim["material"] = json!(push(&mut root, "materials", json!({ "name": name })));
        }
        primitives.push(prim);
    }
    root["meshes"] = json!([{ "primitives": primitives }]);
    root["nodes"] = json!([{ "mesh": 0 }]);
    root["scenes"] = json!([{ "nodes": [0] }]);
    root["scene"] = json!(0);
    emit(path, format, root, b.bin)
}
