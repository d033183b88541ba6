//! Helpers shared by the integration tests.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use unfold::mesh::clean::{CleanConfig, CleanupReport, Surface, clean};
use unfold::mesh::topology::Topology;
use unfold::mesh::{self, Asset};

/// The project's own sample meshes.
pub fn samples_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("samples")
}

/// The shared corpus folder: `UNFOLD_MESHES` if set, else `../shared/meshes` beside the repo.
pub fn meshes_dir() -> PathBuf {
    std::env::var_os("UNFOLD_MESHES")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/meshes"))
}

/// A corpus file; panics with a clear message if the corpus is missing, since every corpus test
/// would otherwise pass vacuously.
pub fn corpus(rel: &str) -> PathBuf {
    let p = meshes_dir().join(rel);
    assert!(
        p.exists(),
        "corpus file {} missing (set UNFOLD_MESHES to the shared meshes folder)",
        p.display()
    );
    p
}

/// Every corpus mesh file (OBJ and glTF), sorted.
pub fn all_corpus_meshes() -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![meshes_dir()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).expect("corpus folder readable") {
            let p = e.expect("dir entry").path();
            if p.is_dir() {
                stack.push(p);
            } else if mesh::Format::from_path(&p).is_some() {
                out.push(p);
            }
        }
    }
    out.sort();
    assert!(
        out.len() >= 15,
        "corpus looks incomplete: {} meshes",
        out.len()
    );
    out
}

/// A mesh made in code as an asset read from an OBJ file at `path` (no file of its own).
pub fn asset_of(path: impl Into<PathBuf>, mesh: mesh::Mesh) -> Asset {
    Asset {
        path: path.into(),
        mesh,
        origin: mesh::Origin::Obj(Default::default()),
    }
}

pub fn load(path: &Path) -> Asset {
    mesh::load(path).unwrap_or_else(|e| panic!("loading {}: {e}", path.display()))
}

/// Cleans with defaults and builds topology, which must succeed: cleanup promises a manifold.
pub fn clean_and_build(asset: &Asset) -> (Surface, CleanupReport, Topology) {
    let (s, r) = clean(&asset.mesh, &CleanConfig::default())
        .unwrap_or_else(|e| panic!("cleaning {}: {e}", asset.path.display()));
    let t = Topology::build(&s.faces, s.positions.len()).unwrap_or_else(|e| {
        panic!(
            "{}: cleaned surface not manifold: {e}",
            asset.path.display()
        )
    });
    (s, r, t)
}

/// A fresh temporary folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("unfold-it-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Fails the test, showing the command's stderr, unless it exited with 0.
pub fn assert_success(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `unfold unwrap INPUT -o DIR/out.obj --report DIR/report.json`, asserted to exit 0: the
/// run's output (for its stderr), the written mesh and the parsed report.
pub fn unwrap_with_report(input: &Path, dir: &Path) -> (Output, PathBuf, serde_json::Value) {
    let (out, rep) = (dir.join("out.obj"), dir.join("report.json"));
    let o = unfold(&[
        "unwrap",
        input.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ]);
    assert_success(&o);
    let report = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    (o, out, report)
}

pub fn unfold(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_unfold"))
        .args(args)
        .output()
        .expect("run unfold")
}

pub fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            s.push(if k <= c.len() {
                T[(n >> (18 - 6 * k) & 63) as usize] as char
            } else {
                '='
            });
        }
    }
    s
}

/// A minimal glTF with one triangle primitive whose POSITION and index data are given, embedded
/// as a data URI. Used to build valid and deliberately broken documents.
pub fn tiny_gltf(positions: &[[f32; 3]], indices: &[u16]) -> String {
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let pos_len = bin.len();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let (lo, hi) = positions.iter().fold(
        ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]),
        |(mut lo, mut hi), p| {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
            (lo, hi)
        },
    );
    serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "buffers": [{"byteLength": bin.len(), "uri": format!("data:application/octet-stream;base64,{}", base64(&bin))}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": pos_len},
            {"buffer": 0, "byteOffset": pos_len, "byteLength": indices.len() * 2}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": positions.len(), "type": "VEC3", "min": lo, "max": hi},
            {"bufferView": 1, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}
        ]
    })
    .to_string()
}
