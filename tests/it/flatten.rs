//! Flattening: LSCM on every chart, validation and repair, and metrics that agree with the
//! independent checker.

use std::path::Path;

use crate::common::*;
use unfold::geom::{cross, norm, sub};
use unfold::mesh::clean::{CleanConfig, CleanupReport, Surface, clean};
use unfold::mesh::topology::Topology;
use unfold::mesh::{self, Asset};
use unfold::param::{self, Flattened};
use unfold::segment::{self, SegmentConfig};

pub fn flatten_asset(a: &unfold::mesh::Asset) -> (Surface, CleanupReport, Flattened) {
    let (s, r) = clean(&a.mesh, &CleanConfig::default()).unwrap();
    let t = Topology::build(&s.faces, s.positions.len()).unwrap();
    let cfg = SegmentConfig::default();
    let charts = segment::segment(&a.mesh, &s, &t, &cfg);
    let flat = param::flatten(&a.mesh, &s, &t, &charts, &cfg, &Default::default())
        .unwrap_or_else(|e| panic!("{}: {e}", a.path.display()));
    (s, r, flat)
}

/// Charts side by side along u with a gap, scaled into [0,1]²: a valid, overlap-free layout
/// (not a packing) for checking the flattening on its own.
pub fn strip_layout(flat: &Flattened) -> Vec<Vec<[f64; 2]>> {
    let mut x = 0.0;
    let mut placed = Vec::new();
    let mut height: f64 = 0.0;
    for uv in &flat.uv {
        let w = uv.iter().map(|t| t[0]).fold(0.0, f64::max);
        height = height.max(uv.iter().map(|t| t[1]).fold(0.0, f64::max));
        placed.push(uv.iter().map(|t| [t[0] + x, t[1]]).collect::<Vec<_>>());
        x += w * 1.05 + 1e-9;
    }
    let s = 1.0 / x.max(height).max(1e-300);
    for p in &mut placed {
        for t in p.iter_mut() {
            *t = [t[0] * s, t[1] * s];
        }
    }
    placed
}

#[test]
fn every_corpus_mesh_and_sample_flattens_without_flips_or_boundary_crossings() {
    let mut paths = all_corpus_meshes();
    for e in std::fs::read_dir(samples_dir()).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "obj") {
            paths.push(p);
        }
    }
    for p in paths {
        let a = load(&p);
        let (_, _, flat) = flatten_asset(&a);
        for (c, chk) in flat.checks.iter().enumerate() {
            assert!(chk.is_valid(), "{} chart {c}: {chk:?}", p.display());
            assert!(!chk.mirrored, "{} chart {c} is mirrored", p.display());
        }
        // Repair adds at most a few charts per repaired chart.
        assert!(
            flat.added_charts <= 6 * flat.repaired_charts,
            "{}: {} charts added for {} repaired",
            p.display(),
            flat.added_charts,
            flat.repaired_charts
        );
    }
}

/// The evaluation venv's Python (`../shared/tools/setup_eval_env.sh` makes it; made here on
/// first use if missing, so this test runs the same on a fresh machine).
fn eval_python() -> std::path::PathBuf {
    let env = std::env::var_os("UNFOLD_EVAL_ENV")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| {
            Path::new(&std::env::var_os("HOME").expect("HOME")).join(".cache/unfold-eval")
        });
    let py = env.join("bin/python");
    if !py.exists() {
        let script = meshes_dir().join("../tools/setup_eval_env.sh");
        let st = std::process::Command::new("bash")
            .arg(&script)
            .arg(&env)
            .status()
            .expect("run setup_eval_env.sh");
        assert!(st.success(), "setup_eval_env.sh failed");
    }
    py
}

#[test]
fn metrics_agree_with_atlas_eval_and_lscm_is_near_conformal() {
    let py = eval_python();
    let tool = meshes_dir().join("../tools/atlas_eval.py");
    let dir = temp_dir("metrics");
    for name in ["cow.obj", "spot.obj", "rocker-arm.obj", "fandisk.obj"] {
        let a = load(&corpus(name));
        let (s, r, flat) = flatten_asset(&a);
        let placed = strip_layout(&flat);
        let out = param::output_mesh(&a.mesh, &s, &r.set_aside, &flat, &placed, false);
        let path = dir.join(name);
        unfold::mesh::write(&path, &a, &out, Default::default()).unwrap();
        // Our metrics on exactly what was written, with the text's numbers read as f64 as the
        // checker reads them (our loader keeps UVs as f32, which differs in the last digits).
        let (xyz, uv) = read_obj_f64(&path);
        let mut chart = vec![0u32; a.mesh.faces.len()];
        for (c, ch) in flat.cut.charts.iter().enumerate() {
            for &sf in &ch.face_surface {
                chart[s.face_source[sf as usize] as usize] = c as u32;
            }
        }
        let ours = unfold::metrics::distortion(&xyz, &uv, &chart);
        let o = std::process::Command::new(&py)
            .arg(&tool)
            .arg(corpus(name))
            .arg(&path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let theirs: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let cmp = |key: &str, v: Option<f64>| {
            let t = theirs[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{name}: {key} missing: {theirs}"));
            let v = v.unwrap();
            assert!(
                (v - t).abs() <= 1e-6 * t.abs().max(1e-12),
                "{name}: {key} ours {v} theirs {t}"
            );
        };
        eprintln!("{name}: ours {ours:?}");
        cmp("stretch_l2", ours.stretch_l2);
        cmp("stretch_linf", ours.stretch_linf);
        cmp("stretch_l2_per_chart", ours.stretch_l2_per_chart);
        cmp("conformal_mean", ours.conformal_mean);
        cmp("conformal_max", ours.conformal_max);
        cmp("area_l2", ours.area_l2);
        cmp("angle_l2", ours.angle_l2);
        cmp("seed_l2_area", ours.seed_l2_area);
        cmp("seed_linf_area", ours.seed_linf_area);
        cmp("seed_l2_angle", ours.seed_l2_angle);
        cmp("seed_linf_angle", ours.seed_linf_angle);
        assert_eq!(theirs["flipped_faces"], 0, "{name}");
        assert_eq!(theirs["overlapping_face_pairs"], 0, "{name}");
        assert_eq!(theirs["non_disk_charts"], 0, "{name}");
        assert_eq!(ours.flipped_faces, 0);
        eprintln!(
            "{name}: charts {} theirs {}",
            flat.cut.charts.len(),
            theirs["charts"]
        );
    }
}

/// Per face 3D and UV triangles of an `f v/vt` OBJ, numbers parsed as f64.
type Triangles = (Vec<[[f64; 3]; 3]>, Vec<[[f64; 2]; 3]>);

fn read_obj_f64(path: &Path) -> Triangles {
    let text = std::fs::read_to_string(path).unwrap();
    let (mut v, mut vt, mut xyz, mut uv) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for line in text.lines() {
        let t: Vec<&str> = line.split_whitespace().collect();
        match t.first() {
            Some(&"v") => v.push([0, 1, 2].map(|k| t[k + 1].parse::<f64>().unwrap())),
            Some(&"vt") => vt.push([0, 1].map(|k| t[k + 1].parse::<f64>().unwrap())),
            Some(&"f") => {
                let c: Vec<(usize, usize)> = t[1..]
                    .iter()
                    .map(|s| {
                        let mut p = s.split('/');
                        let a: usize = p.next().unwrap().parse().unwrap();
                        let b: usize = p.next().unwrap().parse().unwrap();
                        (a - 1, b - 1)
                    })
                    .collect();
                xyz.push([0, 1, 2].map(|k| v[c[k].0]));
                uv.push([0, 1, 2].map(|k| vt[c[k].1]));
            }
            _ => {}
        }
    }
    (xyz, uv)
}

/// The independent checker's verdict on `out` (unwrapped from `src`), as a lookup of its keys
/// (top-level or one block down).
fn checker(py: &Path, tool: &Path, src: &Path, out: &Path) -> impl Fn(&str) -> serde_json::Value {
    let e = std::process::Command::new(py)
        .args([tool.as_os_str(), src.as_os_str(), out.as_os_str()])
        .args(["--resolution", "1024", "--padding", "2"])
        .output()
        .unwrap();
    assert!(e.status.success(), "{}", String::from_utf8_lossy(&e.stderr));
    let ev: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    move |k: &str| -> serde_json::Value {
        if !ev[k].is_null() {
            return ev[k].clone();
        }
        ev.as_object()
            .unwrap()
            .values()
            .find_map(|v| v.get(k).cloned())
            .unwrap_or_else(|| panic!("{k} missing in {ev}"))
    }
}

/// No flips, overlaps, padding violations, UVs outside the square, non-disk or mirrored charts,
/// and no error: among them, the output's triangles must be the original's (a quad cut along
/// its other diagonal is a face the original does not have).
fn assert_checker_finds_nothing_wrong(find: &impl Fn(&str) -> serde_json::Value, name: &str) {
    assert_eq!(
        find("errors"),
        serde_json::json!([]),
        "{name}: checker errors"
    );
    for k in [
        "flipped_faces",
        "overlapping_face_pairs",
        "padding_violations",
        "out_of_bounds_uvs",
        "non_disk_charts",
        "mirrored_charts",
    ] {
        assert_eq!(find(k), 0, "{name}: {k}");
    }
}

#[test]
fn charts_whose_slits_close_up_flat_are_split_until_every_chart_is_a_disk() {
    // A cut that opens a hole leaves a slit to the border, and a flat map lays its two sides
    // onto each other: written as f32 they coincide, and the chart has its hole back. A
    // perforated sheet (225 square holes) made 28 charts, 6 of them with the mean-value
    // fallback (per-chart stretch 87); DamagedHelmet had 10 charts with holes by the checker.
    let py = eval_python();
    let tool = meshes_dir().join("../tools/atlas_eval.py");
    let dir = temp_dir("unwrap-slits");
    let n = 60;
    let mut text = String::new();
    for j in 0..=n {
        for i in 0..=n {
            text += &format!("v {} {} 0\n", i as f64 / n as f64, j as f64 / n as f64);
        }
    }
    for j in 0..n {
        for i in 0..n {
            if matches!(i % 4, 1 | 2) && matches!(j % 4, 1 | 2) {
                continue;
            }
            let a = j * (n + 1) + i + 1;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            text += &format!("f {a} {b} {d}\nf {a} {d} {c}\n");
        }
    }
    let sheet = dir.join("sheet.obj");
    std::fs::write(&sheet, text).unwrap();
    let (_, out, r) = unwrap_with_report(&sheet, &dir);
    assert_eq!(r["fallback_charts"], 0, "{}", r["charts"]);
    let l2 = r["distortion"]["stretch_l2_per_chart"].as_f64().unwrap();
    assert!(l2 < 1.0 + 1e-6, "a flat sheet stretched: {l2}");
    assert_checker_finds_nothing_wrong(&checker(&py, &tool, &sheet, &out), "sheet");
    let helmet = dir.join("helmet.obj");
    let o = unfold(&[
        "unwrap",
        corpus("damaged-helmet/DamagedHelmet.gltf")
            .to_str()
            .unwrap(),
        "-o",
        helmet.to_str().unwrap(),
    ]);
    assert_success(&o);
    // The output's own faces are the checker's original: it measures the output alone.
    let find = checker(&py, &tool, &helmet, &helmet);
    assert_eq!(find("non_disk_charts"), 0, "DamagedHelmet");
}

/// `unfold unwrap` end to end, judged by the independent checker: no flips, no overlaps, no
/// padding violations, every UV in [0,1]², every chart a disk, no mirrored chart, UV area on
/// every face with 3D area (a double-sided plane's back included); and the report's distortion
/// is the checker's.
#[test]
fn unwrap_outputs_pass_the_independent_checker() {
    let py = eval_python();
    let tool = meshes_dir().join("../tools/atlas_eval.py");
    let dir = temp_dir("unwrap-eval");
    // The footprint packer fills 0.58-0.76 of the square on the corpus (the shelf packer it
    // replaced reached 0.35-0.55); the floors hold it above the old level. Two equal squares
    // (a double-sided plane's two sides) fill at most half of a square.
    for (name, floor) in [
        ("suzanne.obj", 0.55),
        ("teapot.obj", 0.55),
        ("xatlas-edge-cases/gazebo.obj", 0.55),
        ("xatlas-edge-cases/double_sided.obj", 0.45),
        ("fandisk.obj", 0.55),
    ] {
        let src = corpus(name);
        let (_, out, r) = unwrap_with_report(&src, &dir);
        let find = checker(&py, &tool, &src, &out);
        assert_checker_finds_nothing_wrong(&find, name);
        assert_eq!(
            find("degenerate_uv_faces"),
            find("degenerate_3d_faces"),
            "{name}: faces with 3D area but none in UV"
        );
        assert_eq!(r["distortion"]["flipped_faces"], 0);
        // The report measures f32 UVs in memory; the checker reads their decimal text. Both
        // round the same values, so they agree far below any meaningful difference (values near
        // zero, as on the boxy gazebo, are rounding noise themselves: hence the absolute term).
        for k in [
            "stretch_l2",
            "stretch_l2_per_chart",
            "conformal_mean",
            "seed_l2_area",
            "seed_l2_angle",
        ] {
            let (a, b) = (
                r["distortion"][k].as_f64().unwrap(),
                find(k).as_f64().unwrap(),
            );
            assert!(
                (a - b).abs() <= 1e-4 * b.abs() + 1e-5,
                "{name}: {k} report {a} checker {b}"
            );
        }
        // Utilization: ours counts texels whose cell a triangle touches, the checker counts
        // PIL's fill and outline on a grid half a texel off; they are different rasterisers
        // of the same coverage and agree to about one percent.
        let (ours, theirs) = (
            r["utilization"].as_f64().unwrap(),
            find("utilization").as_f64().unwrap(),
        );
        assert!(
            (ours - theirs).abs() < 0.02,
            "{name}: utilization {ours} vs {theirs}"
        );
        assert!(theirs > floor, "{name}: utilization {theirs}");
    }
}

#[test]
fn unwrap_to_glb_keeps_every_face_and_puts_uvs_in_the_unit_square() {
    let dir = temp_dir("unwrap-glb");
    let src = corpus("damaged-helmet/DamagedHelmet.gltf");
    let out = dir.join("helmet.glb");
    let o = unfold(&[
        "unwrap",
        src.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
        "--resolution",
        "2048",
    ]);
    assert_success(&o);
    let a = load(&src);
    let b = load(&out);
    assert_eq!(b.mesh.faces.len(), a.mesh.faces.len());
    let uv = &b.mesh.uv_sets[0];
    assert!(
        uv.iter()
            .all(|t| (0.0..=1.0).contains(&t[0]) && (0.0..=1.0).contains(&t[1]))
    );
    for (fa, fb) in a.mesh.faces.iter().zip(&b.mesh.faces) {
        for k in 0..3 {
            assert_eq!(
                a.mesh.positions[fa[k] as usize],
                b.mesh.positions[fb[k] as usize]
            );
        }
    }
}

/// A narrow helical ramp of `turns` turns with a small pitch, run in from a straight ramp
/// `tail` long: intrinsically almost a flat annulus sector of `turns` × 360° with a strip on
/// its tangent, so any conformal flattening of more than one turn laps over itself. Flattened
/// as one chart, with splits of long bands for packing off (only repair splits): the repaired
/// charts, after asserting that LSCM folds the whole.
fn flatten_ramp(turns: f64, tail: f64) -> Flattened {
    let mut m = unfold::mesh::Mesh::default();
    let (n, pitch) = (160, 0.05);
    let tail_steps = (tail * 4.0).ceil() as usize;
    for i in 0..tail_steps {
        let y = -tail * (1.0 - i as f64 / tail_steps as f64);
        for w in [1.0, 1.3] {
            m.positions.push([w, y, pitch * y]);
        }
    }
    for i in 0..=n {
        let t = i as f64 / n as f64 * turns * std::f64::consts::TAU;
        for w in [1.0, 1.3] {
            m.positions.push([w * t.cos(), w * t.sin(), pitch * t]);
        }
    }
    for i in 0..(m.positions.len() / 2 - 1) as u32 {
        let (a, b, c, d) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
        m.faces.push([a, c, b]);
        m.faces.push([b, c, d]);
    }
    let asset = asset_of(
        "ramp.obj",
        unfold::mesh::Mesh::from_triangles(m.positions, m.faces, ""),
    );
    let (s, _, t) = clean_and_build(&asset);
    let one = unfold::segment::Charts {
        face_chart: vec![0; s.faces.len()],
        count: 1,
    };
    let c = unfold::cut::cut(&s, &t, &one).unwrap();
    let ch = &c.charts[0];
    let pos = param::chart_positions(&s, ch);
    let b = &ch.boundary;
    let raw = param::lscm::lscm(&pos, &ch.faces, b, true).unwrap();
    let check = unfold::validate::check_chart(&ch.faces, &raw, b);
    assert!(
        !check.is_valid(),
        "the construction no longer folds under LSCM: {check:?}"
    );
    let flat = param::flatten(
        &asset.mesh,
        &s,
        &t,
        &one,
        &SegmentConfig::default(),
        &param::ParamConfig {
            sprawl_fill: 0.0,
            sprawl_pocket: 0.0,
            max_chart_length: 0.0,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(flat.checks.iter().all(|c| c.is_valid()));
    assert!(flat.repaired_charts == 1 && flat.cut.charts.len() > 1);
    assert!(
        flat.method.iter().all(|&m| m == param::Method::Lscm),
        "LSCM pieces, no fallback"
    );
    flat
}

#[test]
fn a_chart_that_lscm_folds_is_caught_and_repaired() {
    // Each piece can hold at most one turn: three pieces at least.
    let flat = flatten_ramp(2.6, 0.0);
    assert!(
        flat.cut.charts.len() <= 5,
        "{} charts",
        flat.cut.charts.len()
    );
}

#[test]
fn a_folding_chart_is_split_where_it_folds() {
    // The fold is in the spiral at one end of a long chart: a split across the middle leaves
    // it whole in one half, which folds again; one split between the edges that cross
    // separates it.
    let flat = flatten_ramp(1.4, 40.0);
    assert!(
        flat.cut.charts.len() == 2,
        "{} charts",
        flat.cut.charts.len()
    );
}

#[test]
fn unwrap_output_is_byte_identical_for_any_thread_count() {
    let dir = temp_dir("threads");
    let src = corpus("spot.obj");
    let mut outputs = Vec::new();
    for threads in ["1", "2", "3"] {
        let out = dir.join(format!("spot-{threads}.glb"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_unfold"))
            .env("RAYON_NUM_THREADS", threads)
            .args(["unwrap", src.to_str().unwrap(), "-o", out.to_str().unwrap()])
            .output()
            .unwrap();
        assert_success(&o);
        outputs.push(std::fs::read(&out).unwrap());
    }
    assert!(
        outputs.windows(2).all(|w| w[0] == w[1]),
        "outputs differ between thread counts"
    );
}

#[test]
fn refinement_lowers_stretch_and_keeps_every_chart_valid() {
    for name in ["spot.obj", "stanford-bunny.obj"] {
        let a = load(&corpus(name));
        let (s, _) = clean(&a.mesh, &CleanConfig::default()).unwrap();
        let t = Topology::build(&s.faces, s.positions.len()).unwrap();
        let seg = SegmentConfig::default();
        let charts = segment::segment(&a.mesh, &s, &t, &seg);
        let stretch = |cfg: &param::ParamConfig| {
            let f = param::flatten(&a.mesh, &s, &t, &charts, &seg, cfg).unwrap();
            assert!(f.checks.iter().all(|c| c.is_valid()));
            let (mut num, mut den) = (0.0, 0.0);
            for (c, ch) in f.cut.charts.iter().enumerate() {
                assert!(
                    unfold::validate::check_chart(&ch.faces, &f.uv[c], &ch.boundary).is_valid()
                );
                let area: f64 = ch.face_surface.len() as f64;
                num += param::chart_stretch(&s, ch, &f.uv[c]).powi(2) * area;
                den += area;
            }
            (num / den).sqrt()
        };
        let off = param::ParamConfig {
            refine_iterations: 0,
            ..Default::default()
        };
        let (before, after) = (stretch(&off), stretch(&param::ParamConfig::default()));
        assert!(
            after < before && after < 1.01,
            "{name}: stretch {before} -> {after}"
        );
    }
}

/// Our overlap counter against the checker's on an atlas that has overlaps: xatlas's own
/// teapot (the checker finds 105 overlapping pairs there).
#[test]
fn overlap_counter_finds_what_the_checker_finds_on_an_overlapping_atlas() {
    let py = eval_python();
    let tools = meshes_dir().join("../tools");
    let dir = temp_dir("xatlas-overlap");
    let out = dir.join("teapot-xatlas.obj");
    let o = std::process::Command::new(&py)
        .arg(tools.join("xatlas_run.py"))
        .arg(corpus("teapot.obj"))
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (_, uv) = read_obj_f64(&out);
    let ours = unfold::validate::overlapping_pairs(&uv);
    let e = std::process::Command::new(&py)
        .arg(tools.join("atlas_eval.py"))
        .arg(corpus("teapot.obj"))
        .arg(&out)
        .output()
        .unwrap();
    let ev: serde_json::Value = serde_json::from_slice(&e.stdout).unwrap();
    let theirs = ev["overlapping_face_pairs"]
        .as_u64()
        .or_else(|| {
            ev.as_object()
                .unwrap()
                .values()
                .find_map(|v| v.get("overlapping_face_pairs")?.as_u64())
        })
        .unwrap() as usize;
    assert!(theirs > 0, "the reference atlas no longer overlaps");
    assert_eq!(ours, theirs);
}

#[test]
fn duplicate_faces_set_aside_on_other_charts_keep_the_atlas_valid() {
    // Faces cleanup sets aside sit on a point of their host; the padding check must see them
    // as part of the host's chart, not as a neighbour closer than the padding.
    let dir = temp_dir("unwrap-duplicates");
    let torus = samples_dir().join("torus.obj");
    let text = std::fs::read_to_string(torus).unwrap();
    let faces: Vec<&str> = text.lines().filter(|l| l.starts_with("f ")).collect();
    let extra = [
        faces[faces.len() / 3],
        faces[faces.len() / 2],
        faces[faces.len() - 1],
    ];
    let src = dir.join("torus_dup.obj");
    std::fs::write(&src, format!("{text}{}\n", extra.join("\n"))).unwrap();
    let out = dir.join("out.obj");
    let o = unfold(&["unwrap", src.to_str().unwrap(), "-o", out.to_str().unwrap()]);
    assert_success(&o);
}

/// A flat washer between radii `r0` and `r1` of `n` quads, as OBJ text: one chart, which
/// cutting opens into a C.
fn washer(n: u32, r0: f64, r1: f64) -> String {
    // Dished (a band of a cone), so the cut that opens it opens in the flat map too: a flat
    // washer's cut closes up and the ring would be split for that alone.
    let mut text = String::new();
    for i in 0..n {
        let a = i as f64 / n as f64 * std::f64::consts::TAU;
        for r in [r0, r1] {
            let z = r - r0;
            text.push_str(&format!("v {} {} {z}\n", r * a.cos(), r * a.sin()));
        }
    }
    for i in 0..n {
        let (a, b) = (2 * i + 1, 2 * ((i + 1) % n) + 1);
        text.push_str(&format!(
            "f {} {} {}\nf {} {} {}\n",
            a,
            b,
            b + 1,
            a,
            b + 1,
            a + 1
        ));
    }
    text
}

/// Unwraps `asset` with the default config changed by `set`.
fn unwrap_with(
    asset: &Asset,
    set: impl Fn(&mut unfold::config::Config),
) -> unfold::pipeline::UnwrapSummary {
    let mut cfg = unfold::config::Config::default();
    set(&mut cfg);
    unfold::pipeline::unwrap(asset, &cfg)
        .expect("unwraps")
        .summary
}

/// `split`'s charts fill the atlas by at least `by` more than `whole`'s.
fn assert_packs_denser(
    split: &unfold::pipeline::UnwrapSummary,
    whole: &unfold::pipeline::UnwrapSummary,
    by: f64,
) {
    assert!(
        split.utilization > whole.utilization + by,
        "utilization {} split vs {} whole",
        split.utilization,
        whole.utilization
    );
}

#[test]
fn charts_cut_for_packing_keep_their_maps_and_fill_the_atlas_better() {
    // A cut is kept only where the pieces pack denser, and the pieces keep their UVs: the
    // atlas fills better and every distortion measure stays what it was (to the f32
    // rounding of the written UVs, which the new placement changes).
    let mut gained = 0;
    for name in ["fandisk.obj", "teapot.obj", "beetle-alt.obj"] {
        let asset = load(&corpus(name));
        let run = |halve: u32, max_charts: u32| {
            unwrap_with(&asset, |cfg| {
                cfg.pack.halve_charts = halve;
                cfg.segment.max_charts = max_charts;
            })
        };
        let (whole, halved) = (run(0, 0), run(4, 0));
        assert_eq!(whole.halved_charts, 0);
        assert_eq!(
            halved.charts.charts,
            whole.charts.charts + halved.halved_charts,
            "{name}"
        );
        assert!(halved.utilization >= whole.utilization, "{name}");
        if halved.halved_charts > 0 {
            gained += 1;
            assert!(halved.utilization > whole.utilization, "{name}");
            assert!(
                halved.charts.seam_length > whole.charts.seam_length,
                "{name}"
            );
        }
        let (a, b) = (&whole.distortion, &halved.distortion);
        for (m, x, y) in [
            ("L2", a.stretch_l2_per_chart, b.stretch_l2_per_chart),
            ("conformal", a.conformal_mean, b.conformal_mean),
        ] {
            let (x, y) = (x.expect("measured"), y.expect("measured"));
            assert!(
                (x - y).abs() < 1e-5 * x,
                "{name} {m}: {x} whole, {y} halved"
            );
        }
        assert_eq!(b.flipped_faces, 0, "{name}");
        // A cap on the chart count holds against the cuts.
        let cap = whole.charts.charts as u32;
        let capped = run(4, cap);
        assert!(capped.charts.charts <= cap as usize, "{name}");
    }
    assert!(gained > 0, "no cut kept on any of three meshes");
}

#[test]
fn a_sprawling_ring_is_split_so_the_atlas_fills_better() {
    // A thin dished washer, opened by a cut into a C that fills little of its bounding square.
    // Split, its pieces pack far more densely; without the rule it stays whole.
    let dir = temp_dir("sprawl");
    let path = dir.join("washer.obj");
    std::fs::write(&path, washer(96, 1.0, 1.12)).unwrap();
    let asset = load(&path);
    // The ring also wraps around a hole: the pocket rule is off, and so are the packer's
    // cuts (which find the C too); this is the fill rule's test.
    let run = |fill: f64| {
        unwrap_with(&asset, |cfg| {
            cfg.param.sprawl_fill = fill;
            cfg.param.sprawl_pocket = 0.0;
            cfg.pack.halve_charts = 0;
        })
    };
    let (whole, split) = (run(0.0), run(0.4));
    assert_eq!(whole.charts.charts, 1);
    assert!(
        (2..=16).contains(&split.charts.charts),
        "{} charts",
        split.charts.charts
    );
    assert_packs_denser(&split, &whole, 0.15);
}

#[test]
fn rings_around_holes_are_split_though_they_fill_their_squares() {
    // A torus's top and bottom caps flatten into thick C-shaped rings that fill 0.5 of their
    // bounding squares, too much for sprawl_fill, but wrap around holes of two thirds of
    // their area that only smaller charts can use. Split, they pack denser; with
    // sprawl_pocket off they stay whole.
    let asset = asset_of(
        "torus.obj",
        unfold::mesh::primitives::torus(1.0, 0.35, 48, 24),
    );
    // The packer's cuts, which find the rings too, are off: this is the pocket rule's test.
    let run = |pocket: f64| {
        unwrap_with(&asset, |cfg| {
            cfg.param.sprawl_pocket = pocket;
            cfg.pack.halve_charts = 0;
        })
    };
    let (whole, split) = (run(0.0), run(0.25));
    assert!(
        (whole.charts.charts + 1..=whole.charts.charts + 6).contains(&split.charts.charts),
        "{} charts split, {} whole",
        split.charts.charts,
        whole.charts.charts
    );
    assert_packs_denser(&split, &whole, 0.05);
}

#[test]
fn a_strip_longer_than_the_page_is_wide_is_cut_into_pieces_that_stack() {
    // A flat 40:1 strip (a cable's or a pole's chart): one chart, which in a square atlas
    // covers at most a fortieth of it. Cut into pieces no longer than the page is wide, the
    // pieces stack; without the rule the strip stays whole.
    let (nx, ny, len, wid) = (160u32, 4u32, 20.0, 0.5);
    let mut text = String::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f64 / nx as f64 * len, j as f64 / ny as f64 * wid);
            text.push_str(&format!("v {x} {y} 0\n"));
        }
    }
    let at = |i: u32, j: u32| j * (nx + 1) + i + 1;
    for j in 0..ny {
        for i in 0..nx {
            let (a, b, c, d) = (at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
            text.push_str(&format!("f {a} {b} {c}\nf {a} {c} {d}\n"));
        }
    }
    let dir = temp_dir("strip");
    let path = dir.join("strip.obj");
    std::fs::write(&path, text).unwrap();
    let asset = load(&path);
    // The packer's cuts, which shorten the strip too, are off: this is the length rule's test.
    let run = |max_len: f64| {
        let mut cfg = unfold::config::Config::default();
        cfg.param.max_chart_length = max_len;
        cfg.pack.halve_charts = 0;
        unfold::pipeline::unwrap(&asset, &cfg)
            .expect("unwraps")
            .summary
    };
    let (whole, cut) = (run(0.0), run(1.12));
    assert_eq!(whole.charts.charts, 1);
    assert!(
        whole.utilization < 0.05,
        "utilization {}",
        whole.utilization
    );
    // 40:1 halved until no piece is longer than 1.12 √(20 · 0.5) = 3.5: 8 pieces of about
    // 2.5 (a short cut need not fall exactly across the middle).
    assert!(
        (6..=12).contains(&cut.charts.charts),
        "{} charts",
        cut.charts.charts
    );
    assert!(cut.utilization > 0.6, "utilization {}", cut.utilization);
    assert_eq!(cut.distortion.flipped_faces, 0);
}

#[test]
fn a_strip_that_can_only_be_cut_lengthwise_is_not_sliced_into_slivers() {
    // A 20:1 open cylinder of one ring of full-height triangles (a pipe exported with no rows
    // in between): its charts are too long for the page, but every cut runs along them, so
    // halves come out as long as before. Cutting on would slice them into ever thinner strips,
    // doubling the chart count at every depth (192 charts); one cut shows it, then they stay.
    let asset = asset_of(
        "pipe.obj",
        unfold::mesh::primitives::open_cylinder(0.5, 10.0, 2000, 1),
    );
    let s = unwrap_with(&asset, |_| {});
    let initial = s.charts.charts - s.added_charts;
    assert!(
        s.added_charts <= 2 * initial && s.charts.charts <= 12,
        "{} charts, {} added to {initial}",
        s.charts.charts,
        s.added_charts
    );
    assert_eq!(s.distortion.flipped_faces, 0);
}

/// A right cone of height `h` over the unit circle as one chart: `n` rulings, `rings` rings.
/// Its trapezoids are planar, so all of its curvature sits at the apex (surface vertex 0).
fn cone(
    n: u32,
    rings: u32,
    h: f64,
) -> (
    unfold::mesh::Asset,
    Surface,
    Topology,
    unfold::segment::Charts,
) {
    let mut pos = vec![[0.0, 0.0, h]];
    for k in 1..=rings {
        let r = k as f64 / rings as f64;
        for i in 0..n {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            pos.push([r * a.cos(), r * a.sin(), h * (1.0 - r)]);
        }
    }
    let at = |k: u32, i: u32| if k == 0 { 0 } else { 1 + (k - 1) * n + i % n };
    let mut faces = Vec::new();
    for i in 0..n {
        faces.push([0, at(1, i), at(1, i + 1)]);
        for k in 1..rings {
            faces.push([at(k, i), at(k + 1, i), at(k + 1, i + 1)]);
            faces.push([at(k, i), at(k + 1, i + 1), at(k, i + 1)]);
        }
    }
    let asset = asset_of(
        "cone.obj",
        unfold::mesh::Mesh::from_triangles(pos, faces, ""),
    );
    let (s, _, t) = clean_and_build(&asset);
    let one = unfold::segment::Charts {
        face_chart: vec![0; s.faces.len()],
        count: 1,
    };
    (asset, s, t, one)
}

#[test]
fn a_cone_point_is_slit_open_and_the_cone_then_unrolls_isometrically() {
    // A shallow cone (an apex deficit of about 0.3 rad): no flat map can keep the apex inside
    // the chart without bending the angles around it. Cut from the rim to the apex along a
    // ruling, it unrolls exactly.
    let (asset, s, t, one) = cone(12, 5, 0.35);
    // Splits off, so the chart stays whole and only a slit can help it.
    let cfg = |slit_conformal| param::ParamConfig {
        max_chart_stretch: 0.0,
        sprawl_fill: 0.0,
        sprawl_pocket: 0.0,
        slit_conformal,
        ..Default::default()
    };
    let seg = SegmentConfig::default();
    let run = |slit| {
        let f = param::flatten(&asset.mesh, &s, &t, &one, &seg, &cfg(slit)).unwrap();
        assert_eq!(f.cut.charts.len(), 1);
        assert!(f.checks[0].is_valid());
        let ch = &f.cut.charts[0];
        let d = param::chart_distortion(&s, ch, &f.uv[0]);
        (f.cut.interior_cuts, ch.clone(), d.conformal_mean.unwrap())
    };
    let (cuts_off, _, bent) = run(-1.0);
    assert_eq!(cuts_off, 0);
    assert!(bent > 1.005, "the apex no longer bends the map: {bent}");
    let (cuts, ch, straight) = run(0.005);
    assert!(straight < 1.0 + 1e-6, "slit cone: conformal {straight}");
    assert!((1..=5).contains(&cuts), "{cuts} slit edges");
    // The apex is on the boundary now, and the chart is still one disk.
    assert!(
        ch.boundary
            .iter()
            .any(|&v| ch.vertex_surface[v as usize] == 0)
    );
    let topo = Topology::build(&ch.faces, ch.vertex_surface.len()).unwrap();
    assert!(topo.components.len() == 1 && topo.components[0].is_disk());
}

#[test]
fn a_chart_stretched_by_its_cone_point_is_slit_instead_of_split() {
    // A steep cone (apex deficit about 1.8 rad) stretches its LSCM map far beyond the default
    // limit. Split, it takes several charts; slit to the apex, it is one isometric chart.
    let (asset, s, t, one) = cone(16, 6, 1.0);
    let seg = SegmentConfig::default();
    let charts = |slit_conformal| {
        let cfg = param::ParamConfig {
            slit_conformal,
            ..Default::default()
        };
        let f = param::flatten(&asset.mesh, &s, &t, &one, &seg, &cfg).unwrap();
        assert!(f.checks.iter().all(|c| c.is_valid()));
        let worst = (0..f.cut.charts.len())
            .map(|c| param::chart_stretch(&s, &f.cut.charts[c], &f.uv[c]))
            .fold(1.0, f64::max);
        (f.cut.charts.len(), f.added_charts, worst)
    };
    let (split, added, _) = charts(-1.0);
    assert!(
        split > 1 && added > 0,
        "the cone no longer needs repair: {split} charts"
    );
    let (slit, added, worst) = charts(0.005);
    assert_eq!((slit, added), (1, 0));
    assert!(worst < 1.0 + 1e-6, "slit cone: stretch {worst}");
}

#[test]
fn a_small_chart_joins_its_neighbour_unless_a_seam_constraint_parts_them() {
    // A cylinder patch (developable: any union flattens without distortion) as one chart,
    // less two single faces given charts of their own: one in a corner, one in the middle of
    // the far edge with a material of its own (a border segmentation never crosses).
    let n = 20u32;
    let mut mesh = unfold::mesh::primitives::patch(n, |u, v| {
        let t = u * 1.5;
        [t.cos(), t.sin(), v * 1.5]
    });
    // The walled face has an edge on the far border (a face touching it at a corner only
    // would leave the patch pinched there, which is split whatever absorption does).
    let corner = 0usize;
    let walled = (2 * (n * (n - 1) + n / 2) + 1) as usize;
    mesh.materials.push("other".into());
    mesh.face_material[walled] = 1;
    let asset = asset_of("patch.obj", mesh);
    let (s, _, t) = clean_and_build(&asset);
    let face_chart: Vec<u32> = s
        .face_source
        .iter()
        .map(|&f| match f as usize {
            f if f == corner => 1,
            f if f == walled => 2,
            _ => 0,
        })
        .collect();
    let charts = unfold::segment::Charts {
        face_chart,
        count: 3,
    };
    let seg = SegmentConfig::default();
    let run = |absorb_share: f64| {
        let cfg = param::ParamConfig {
            absorb_share,
            ..Default::default()
        };
        let f = param::flatten(&asset.mesh, &s, &t, &charts, &seg, &cfg).unwrap();
        assert!(f.checks.iter().all(|c| c.is_valid()));
        for (c, ch) in f.cut.charts.iter().enumerate() {
            assert!(unfold::validate::check_chart(&ch.faces, &f.uv[c], &ch.boundary).is_valid());
        }
        f
    };
    let off = run(0.0);
    assert_eq!(off.cut.charts.len(), 3);
    let on = run(0.003);
    assert_eq!(on.cut.charts.len(), 2, "the corner face joins the patch");
    assert_eq!((on.absorbed_charts, on.added_charts), (1, 0));
    assert_eq!((off.absorbed_charts, off.added_charts), (0, 0));
    let sizes: Vec<usize> = on.cut.charts.iter().map(|c| c.faces.len()).collect();
    assert!(sizes.contains(&1), "the walled face stays alone: {sizes:?}");
    let walled_surface = s.face_source.iter().position(|&f| f as usize == walled);
    let alone = on.cut.charts.iter().find(|c| c.faces.len() == 1).unwrap();
    assert_eq!(Some(alone.face_surface[0] as usize), walled_surface);
}

#[test]
fn faces_wound_backwards_are_rewound_and_unwrap_as_the_consistent_mesh_does() {
    // The torus sample with every seventh face written backwards: re-wound by cleanup, it is
    // the sample again, and so is the output, byte for byte. Kept as written (orient =
    // "keep"), those faces are charted apart from their neighbours.
    let dir = temp_dir("unwrap-rewound");
    let torus = samples_dir().join("torus.obj");
    let text = std::fs::read_to_string(&torus).unwrap();
    let mut k = 0;
    let mixed: String = text
        .lines()
        .map(|l| {
            let t: Vec<&str> = l.split_whitespace().collect();
            if t.first() == Some(&"f") {
                k += 1;
                if k % 7 == 0 {
                    return format!("f {} {} {}\n", t[1], t[3], t[2]);
                }
            }
            format!("{l}\n")
        })
        .collect();
    let src = dir.join("torus.obj");
    std::fs::write(&src, mixed).unwrap();
    let (o, out, r) = unwrap_with_report(&src, &dir);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("re-wound"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(r["cleanup"]["rewound_faces"], (k / 7) as u64);
    let clean_dir = temp_dir("unwrap-rewound-ref");
    let (_, reference, r0) = unwrap_with_report(&torus, &clean_dir);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        std::fs::read(&reference).unwrap()
    );
    let keep = dir.join("keep.toml");
    std::fs::write(&keep, "[cleanup]\norient = \"keep\"\n").unwrap();
    let rep = dir.join("keep.json");
    let o = unfold(&[
        "unwrap",
        src.to_str().unwrap(),
        "-o",
        dir.join("keep.obj").to_str().unwrap(),
        "--config",
        keep.to_str().unwrap(),
        "--report",
        rep.to_str().unwrap(),
    ]);
    assert_success(&o);
    let kept: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    assert_eq!(kept["cleanup"]["rewound_faces"], 0);
    assert!(kept["charts"]["charts"].as_u64() > r0["charts"]["charts"].as_u64());
}

#[test]
fn the_same_model_in_other_units_unwraps_to_the_same_atlas() {
    // spot in its own units and scaled by powers of two (exact in floating point, so every
    // step of the pipeline sees the same numbers, scaled): the atlas must not depend on
    // whether the model was exported in metres or centimetres. With the refinement's first
    // step a fixed length in model units, spot scaled by 8 made 28 charts instead of 29.
    let asset = mesh::load(&corpus("spot.obj")).expect("spot loads");
    let cfg = unfold::config::Config::default();
    let uv_at = |scale: f64| {
        let mut a = asset.clone();
        for p in &mut a.mesh.positions {
            *p = p.map(|x| x * scale);
        }
        let done = unfold::pipeline::unwrap(&a, &cfg).expect("unwraps");
        (done.summary.charts.charts, done.mesh.uv.expect("has UVs"))
    };
    let (charts, uv) = uv_at(1.0);
    for scale in [1.0 / 256.0, 8.0, 4096.0] {
        let (c, u) = uv_at(scale);
        assert_eq!(c, charts, "charts at scale {scale}");
        assert!(u == uv, "UVs differ at scale {scale}");
    }
}

#[test]
fn max_charts_caps_the_unwrapped_atlas_not_just_the_segmentation() {
    // Splits for the stretch, sprawl and length limits came after the segmentation's cap:
    // rocker-arm asked for 27 charts got 44. Over the cap, charts merge into neighbours where
    // the union's map is valid, the cheapest merges first (rocker-arm: per-chart stretch
    // 1.0014 at 27 charts, where merging the first valid unions ran it to 1.06).
    let rocker = load(&corpus("rocker-arm.obj"));
    let free = unwrap_with(&rocker, |_| {}).charts.charts;
    for cap in [27u32, 40] {
        assert!((cap as usize) < free, "cap {cap} must bind (free: {free})");
        let s = unwrap_with(&rocker, |c| c.segment.max_charts = cap);
        assert!(
            s.charts.charts <= cap as usize,
            "{} charts",
            s.charts.charts
        );
        assert_eq!(s.charts.disk_charts, s.charts.charts);
        assert_eq!(s.distortion.flipped_faces, 0);
        assert_eq!(s.overlapping_pairs, 0);
        assert_eq!(s.fallback_charts, 0);
        let l2 = s.distortion.stretch_l2_per_chart.unwrap_or(f64::INFINITY);
        assert!(l2 < 1.005, "cap {cap}: per-chart stretch {l2}");
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    }
    // Separate components never merge: a cap below their count is reported, not met.
    let suzanne = load(&corpus("suzanne.obj"));
    let s = unwrap_with(&suzanne, |c| c.segment.max_charts = 1);
    assert!(s.charts.charts > 1);
    assert!(
        s.warnings.iter().any(|w| w.contains("max_charts = 1")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn material_density_gives_a_material_more_texels_and_names_unknown_materials() {
    // The crate's lid (faces facing +z) as material "lid" at twice the texel density: its
    // UV area per unit of 3D area must be four times the sides', and the atlas stay valid
    // (unwrap verifies overlaps, padding and bounds).
    let mut a = load(&samples_dir().join("crate.obj"));
    a.mesh.materials = vec!["side".into(), "lid".into()];
    let m = &mut a.mesh;
    let mut lid_faces = 0;
    for (f, t) in m.faces.iter().enumerate() {
        let [p, q, r] = t.map(|v| m.positions[v as usize]);
        let nz = (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]);
        let top = p[2].max(q[2]).max(r[2]) == p[2].min(q[2]).min(r[2]);
        if top && nz > 0.0 && p[2] > 0.0 {
            m.face_material[f] = 1;
            lid_faces += 1;
        }
    }
    assert!(lid_faces > 0, "the crate has a lid");
    // UV area per 3D area, per material.
    let density = |u: &unfold::pipeline::Unwrapped| {
        let uv = u.mesh.uv.as_ref().expect("new UVs");
        let mut sums = [[0.0f64; 2]; 2];
        for (t, &src) in u.mesh.faces.iter().zip(&u.mesh.face_source) {
            let p = t.map(|v| a.mesh.positions[u.mesh.vertex_source[v as usize] as usize]);
            let w = t.map(|v| uv[v as usize].map(f64::from));
            let a3 = norm(cross(sub(p[1], p[0]), sub(p[2], p[0])));
            let auv = ((w[1][0] - w[0][0]) * (w[2][1] - w[0][1])
                - (w[1][1] - w[0][1]) * (w[2][0] - w[0][0]))
                .abs();
            let k = a.mesh.face_material[src as usize] as usize;
            sums[k][0] += auv;
            sums[k][1] += a3;
        }
        sums.map(|[uv, xyz]| uv / xyz)
    };
    let mut cfg = unfold::config::Config::default();
    let plain = unfold::pipeline::unwrap(&a, &cfg).expect("unwraps");
    let [side, lid] = density(&plain);
    assert!(
        (lid / side - 1.0).abs() < 1e-3,
        "uniform: lid/side {}",
        lid / side
    );
    cfg.pack.material_density.insert("lid".into(), 2.0);
    cfg.pack.material_density.insert("lod".into(), 3.0);
    let weighted = unfold::pipeline::unwrap(&a, &cfg).expect("unwraps");
    let [side, lid] = density(&weighted);
    assert!(
        (lid / side - 4.0).abs() < 4e-3,
        "weighted: lid/side {}",
        lid / side
    );
    let w = &weighted.summary.warnings;
    assert!(
        w.iter()
            .any(|w| w.contains("\"lod\"") && !w.contains("\"lid\"")),
        "{w:?}"
    );
    assert!(
        plain.summary.warnings.is_empty(),
        "{:?}",
        plain.summary.warnings
    );
}

#[test]
fn the_chart_table_places_every_chart_where_its_uvs_are_and_sums_to_the_atlas_measures() {
    let a = load(&samples_dir().join("genus2.obj"));
    let cfg = unfold::config::Config::default();
    let u = unfold::pipeline::unwrap(&a, &cfg).expect("unwraps");
    let s = &u.summary;
    let table = &s.chart_table;
    assert_eq!(table.len(), s.charts.charts);
    let share: f64 = table.iter().map(|r| r.area_share).sum();
    assert!((share - 1.0).abs() < 1e-9, "area shares sum to {share}");
    // The atlas's per-chart L2 and mean σ1/σ2 are the charts' own, weighted by area.
    let conf: f64 = table
        .iter()
        .map(|r| r.area_share * r.conformal_mean.unwrap())
        .sum();
    let l2: f64 = table
        .iter()
        .map(|r| r.area_share * r.stretch_l2.unwrap().powi(2))
        .sum::<f64>()
        .sqrt();
    let d = &s.distortion;
    assert!((conf - d.conformal_mean.unwrap()).abs() < 1e-9, "{conf}");
    assert!((l2 - d.stretch_l2_per_chart.unwrap()).abs() < 1e-9, "{l2}");
    // Each chart's written UVs lie inside its footprint rectangle, at the atlas's density.
    let uv = u.mesh.uv.as_ref().expect("new UVs");
    let res = s.resolution as f64;
    let mut lo = vec![[f64::INFINITY; 2]; table.len()];
    let mut hi = vec![[f64::NEG_INFINITY; 2]; table.len()];
    for (t, &c) in u.mesh.faces.iter().zip(&u.face_chart) {
        for &v in t {
            let p = uv[v as usize].map(|x| f64::from(x) * res);
            for k in 0..2 {
                lo[c as usize][k] = lo[c as usize][k].min(p[k]);
                hi[c as usize][k] = hi[c as usize][k].max(p[k]);
            }
        }
    }
    for (c, r) in table.iter().enumerate() {
        let (x0, y0) = (r.x as f64, r.y as f64);
        let (x1, y1) = (x0 + r.width as f64, y0 + r.height as f64);
        assert!(
            lo[c][0] >= x0 - 1e-3 && hi[c][0] <= x1 + 1e-3,
            "chart {c}: u {:?}..{:?} outside {x0}..{x1}",
            lo[c][0],
            hi[c][0]
        );
        assert!(
            lo[c][1] >= y0 - 1e-3 && hi[c][1] <= y1 + 1e-3,
            "chart {c}: v {:?}..{:?} outside {y0}..{y1}",
            lo[c][1],
            hi[c][1]
        );
        // The footprint is the chart's box grown by at most the bilinear reach and a texel.
        assert!(
            lo[c][0] - x0 < 2.0 && x1 - hi[c][0] < 2.0,
            "chart {c} box too wide"
        );
        assert!(
            lo[c][1] - y0 < 2.0 && y1 - hi[c][1] < 2.0,
            "chart {c} box too tall"
        );
        assert_eq!(r.texels_per_unit, s.texels_per_unit);
        assert!((0.0..360.0).contains(&r.rotation_degrees));
        assert_eq!(
            (r.flipped_faces, r.boundary_intersections),
            (0, 0),
            "chart {c}"
        );
    }
}

/// A sphere whose radius swirls with the longitude, `(23θ + 3φ)`: smooth almost everywhere,
/// but at the poles the longitude turns a full circle within a ring of triangles, so the
/// surface pleats at the triangle scale there, as a noisy scan's spike does.
fn pleated_sphere(n: u32) -> Asset {
    let mut m = unfold::mesh::primitives::cube_sphere(n, 0.0);
    for p in &mut m.positions {
        let (theta, phi) = (p[1].atan2(p[0]), p[2].clamp(-1.0, 1.0).acos());
        let r = 1.0
            + 0.05 * (7.0 * theta).sin() * (5.0 * phi).sin()
            + 0.02 * (23.0 * theta + 3.0 * phi).sin();
        *p = p.map(|x| x * r);
    }
    m.normals = None;
    asset_of("pleated-sphere.obj", m)
}

#[test]
fn small_pieces_of_a_pleated_pole_are_split_until_they_flatten_within_the_limit() {
    // Six halvings bring the charts at the poles down to a few dozen faces that still
    // stretch: kept as they were, the worst was stretched 1.058 times here (1.042 at n = 56).
    // Pieces that small split on.
    let s = unwrap_with(&pleated_sphere(44), |_| {});
    assert_eq!(s.fallback_charts, 0);
    let limit = unfold::param::ParamConfig::default().max_chart_stretch;
    for (c, row) in s.chart_table.iter().enumerate() {
        let stretch = row.stretch_l2.expect("every chart has area");
        assert!(
            stretch <= limit + 1e-3,
            "chart {c} ({} faces) stretch {stretch}",
            row.faces
        );
    }
    // A few charts more than the depth-limited repair made (64; now 65), not slivers.
    assert!(s.chart_table.len() <= 70, "{} charts", s.chart_table.len());
}

#[test]
fn no_chart_holds_more_than_the_conformal_share_of_the_angle_distortion() {
    // A bumpy sphere's charts bend angles unevenly: with the share limit off, one chart
    // holds more of the mesh's mean angle distortion than the limit allows; with it on, that
    // chart is split (or slit) until none does, and the mesh's mean distortion falls.
    let asset = asset_of(
        "bumpy-sphere.obj",
        unfold::mesh::primitives::cube_sphere(24, 0.15),
    );
    let share = 0.004;
    let held = |s: &unfold::pipeline::UnwrapSummary| {
        s.chart_table
            .iter()
            .map(|row| (row.conformal_mean.expect("every chart has area") - 1.0) * row.area_share)
            .fold(0.0, f64::max)
    };
    let off = unwrap_with(&asset, |_| {});
    let on = unwrap_with(&asset, |c| c.param.max_chart_conformal_share = share);
    let mean = |s: &unfold::pipeline::UnwrapSummary| s.distortion.conformal_mean.unwrap();
    assert!(
        held(&off) > share,
        "off: the worst chart holds {}",
        held(&off)
    );
    assert!(
        held(&on) <= share,
        "on: the worst chart holds {}",
        held(&on)
    );
    assert_eq!(on.fallback_charts, 0);
    assert!(mean(&on) < mean(&off), "{} vs {}", mean(&on), mean(&off));
    // Splits go where the distortion is: a few charts more, not every bent piece split.
    assert!(
        on.chart_table.len() <= off.chart_table.len() + 8,
        "{} charts for {}",
        on.chart_table.len(),
        off.chart_table.len()
    );
}

#[test]
fn the_low_distortion_preset_bends_and_stretches_less_than_the_defaults() {
    let preset =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/low-distortion.toml");
    let low = unfold::config::Config::load(&preset).expect("the preset parses");
    let asset = asset_of(
        "bumpy-sphere.obj",
        unfold::mesh::primitives::cube_sphere(24, 0.15),
    );
    let default = unwrap_with(&asset, |_| {});
    let lower = unwrap_with(&asset, |c| *c = low.clone());
    let d = |s: &unfold::pipeline::UnwrapSummary| {
        (
            s.distortion.conformal_mean.unwrap(),
            s.distortion.stretch_l2_per_chart.unwrap(),
        )
    };
    let ((c0, l0), (c1, l1)) = (d(&default), d(&lower));
    assert!(
        c1 < c0,
        "angle distortion {c1} with the preset, {c0} without"
    );
    assert!(l1 <= l0, "stretch {l1} with the preset, {l0} without");
    assert!(lower.chart_table.len() > default.chart_table.len());
    assert_eq!(lower.fallback_charts, 0);
}

#[test]
fn the_dense_packing_preset_packs_denser_and_keeps_the_maps() {
    let preset =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dense-packing.toml");
    let dense = unfold::config::Config::load(&preset).expect("the preset parses");
    // The genus-2 sample: more charts worth a cut than the default tries.
    let asset = asset_of("genus2.obj", unfold::mesh::primitives::genus2(36));
    let default = unwrap_with(&asset, |_| {});
    let denser = unwrap_with(&asset, |c| *c = dense.clone());
    // Its first tries are the default's and later cuts stay only when they pack denser, so
    // the density can only rise; here it does, by the charts the extra tries cut.
    assert!(
        denser.texels_per_unit > default.texels_per_unit,
        "{} texels per unit with the preset, {} without",
        denser.texels_per_unit,
        default.texels_per_unit
    );
    assert!(denser.halved_charts > default.halved_charts);
    assert!(denser.utilization > default.utilization);
    // Cut pieces keep their maps: angle distortion moves only by the f32 rounding of the
    // written UVs.
    let conformal = |s: &unfold::pipeline::UnwrapSummary| s.distortion.conformal_mean.unwrap();
    assert!((conformal(&denser) - conformal(&default)).abs() < 1e-6);
    assert_eq!(denser.fallback_charts, 0);
}
