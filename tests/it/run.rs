//! `unfold run`: the batch pipeline as a build step.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::common::{assert_success, corpus, temp_dir, unfold};

fn report(dir: &Path, name: &str) -> serde_json::Value {
    let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    serde_json::from_slice(&bytes).expect("report is JSON")
}

/// Status per asset name.
fn statuses(rep: &serde_json::Value) -> BTreeMap<String, String> {
    rep["assets"]
        .as_array()
        .expect("assets")
        .iter()
        .map(|a| {
            (
                a["name"].as_str().unwrap().to_string(),
                a["status"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

/// A batch file over the committed samples writing to `out`.
fn samples_batch(dir: &Path, out: &Path) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let list: Vec<String> = [
        "torus",
        "genus2",
        "cylinder_open",
        "bumpy_sphere_low",
        "crate",
    ]
    .iter()
    .map(|n| format!("{:?}", root.join("samples").join(format!("{n}.obj"))))
    .collect();
    let text = format!(
        "[run]\noutput = {:?}\n\n[[job]]\ninputs = [{}]\n[job.pack]\nresolution = 256\n",
        out,
        list.join(", ")
    );
    let path = dir.join(format!(
        "batch-{}.toml",
        out.file_name().unwrap().to_string_lossy()
    ));
    std::fs::write(&path, text).unwrap();
    path
}

/// Every file of a folder (but the state and the reports, which hold timings), by name.
fn outputs(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with("report"))
        .map(|n| {
            let b = std::fs::read(dir.join(&n)).unwrap();
            (n, b)
        })
        .collect()
}

#[test]
fn the_samples_config_runs_end_to_end() {
    // The README's main command, from the repository root, as a user runs it.
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_unfold"))
        .current_dir(root)
        .args(["run", "configs/samples.toml"])
        .output()
        .expect("run unfold");
    assert_success(&o);
    let out = root.join("out/samples");
    let rep = report(&out, "report.json");
    let st = statuses(&rep);
    assert_eq!(st.len(), 5, "{st:?}");
    for (name, s) in &st {
        assert!(s == "ok" || s == "up_to_date", "{name}: {s}");
        for f in [
            format!("{name}.glb"),
            format!("{name}_atlas.png"),
            format!("{name}_checker.png"),
        ] {
            assert!(out.join(&f).is_file(), "{f} missing");
        }
        // The written mesh loads, and every UV is in the unit square.
        let asset = unfold::mesh::load(&out.join(format!("{name}.glb"))).unwrap();
        let uv = asset.mesh.uv_sets.first().expect("new UVs");
        assert!(
            uv.iter().flatten().all(|t| (0.0..=1.0).contains(t)),
            "{name}"
        );
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    for name in st.keys() {
        assert!(
            html.contains(&format!("<td>{name}</td>")),
            "{name} row missing"
        );
        assert!(
            html.contains(&format!("src=\"{name}_atlas.png\"")),
            "{name} preview"
        );
    }
}

#[test]
fn a_broken_asset_fails_alone_and_is_named() {
    let dir = temp_dir("run-broken");
    std::fs::write(dir.join("broken.obj"), "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let out = dir.join("out");
    let text = format!(
        "[run]\noutput = {out:?}\nformat = \"obj\"\n\n[[job]]\ninputs = [{:?}, {:?}, {:?}, {:?}]\n",
        corpus("fandisk.obj"),
        corpus("spot.obj"),
        dir.join("broken.obj"),
        dir.join("missing.obj"),
    );
    let cfg = dir.join("batch.toml");
    std::fs::write(&cfg, text).unwrap();
    let o = unfold(&["run", cfg.to_str().unwrap(), "--jobs", "2"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("broken") && err.contains("missing"), "{err}");
    let rep = report(&out, "report.json");
    let st = statuses(&rep);
    assert_eq!(st["fandisk"], "ok");
    assert_eq!(st["spot"], "ok");
    assert_eq!(st["broken"], "failed");
    assert_eq!(st["missing"], "failed");
    for a in rep["assets"].as_array().unwrap() {
        if a["status"] == "failed" {
            let e = a["error"].as_str().unwrap();
            let name = a["name"].as_str().unwrap();
            assert!(
                e.contains(&format!("{name}.obj")),
                "error names the file: {e}"
            );
            assert!(e.matches("os error").count() <= 1, "cause repeated: {e}");
            assert!(!out.join(format!("{name}.obj")).exists());
        }
    }
    assert!(out.join("fandisk.obj").is_file() && out.join("spot.obj").is_file());
}

#[test]
fn reruns_skip_unchanged_assets_and_redo_changed_ones() {
    let dir = temp_dir("run-incremental");
    let out = dir.join("out");
    let cfg = samples_batch(&dir, &out);
    let o = unfold(&["run", cfg.to_str().unwrap()]);
    assert_success(&o);
    let first = outputs(&out);
    let o = unfold(&["run", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let st = statuses(&report(&out, "report.json"));
    assert!(st.values().all(|s| s == "up_to_date"), "{st:?}");
    assert_eq!(outputs(&out), first);
    // A changed config re-runs every asset; a deleted output re-runs its asset.
    std::fs::remove_file(out.join("torus.glb")).unwrap();
    let o = unfold(&["run", cfg.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0));
    let st = statuses(&report(&out, "report.json"));
    assert_eq!(st["torus"], "ok");
    assert_eq!(st["crate"], "up_to_date");
    // Only the resolution key: the paths hold the test's PID, which may contain "256".
    let before = std::fs::read_to_string(&cfg).unwrap();
    let text = before.replace("resolution = 256", "resolution = 128");
    assert_ne!(text, before);
    std::fs::write(&cfg, text).unwrap();
    let o = unfold(&["run", cfg.to_str().unwrap()]);
    assert_success(&o);
    let st = statuses(&report(&out, "report.json"));
    assert!(st.values().all(|s| s == "ok"), "{st:?}");
}

#[test]
fn outputs_match_for_any_jobs_and_shards_cover_every_asset_once() {
    let dir = temp_dir("run-jobs");
    let (a, b, c) = (dir.join("one"), dir.join("two"), dir.join("sharded"));
    let ca = samples_batch(&dir, &a);
    let cb = samples_batch(&dir, &b);
    assert_eq!(
        unfold(&["run", ca.to_str().unwrap(), "--jobs", "1"])
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        unfold(&["run", cb.to_str().unwrap(), "--jobs", "2"])
            .status
            .code(),
        Some(0)
    );
    let (oa, ob) = (outputs(&a), outputs(&b));
    assert_eq!(oa.len(), 15, "mesh, atlas and checker per asset");
    for (name, bytes) in &oa {
        assert!(
            ob.get(name) == Some(bytes),
            "{name} differs between --jobs 1 and 2"
        );
    }
    let cc = samples_batch(&dir, &c);
    for s in ["1/2", "2/2"] {
        let o = unfold(&["run", cc.to_str().unwrap(), "--shard", s]);
        assert_success(&o);
    }
    let s1 = statuses(&report(&c, "report-shard-1-of-2.json"));
    let s2 = statuses(&report(&c, "report-shard-2-of-2.json"));
    assert!(s1.keys().all(|k| !s2.contains_key(k)), "{s1:?} {s2:?}");
    assert_eq!(s1.len() + s2.len(), 5);
    let merged = c.join("report.json");
    let o = unfold(&[
        "report",
        "merge",
        c.join("report-shard-1-of-2.json").to_str().unwrap(),
        c.join("report-shard-2-of-2.json").to_str().unwrap(),
        "-o",
        merged.to_str().unwrap(),
    ]);
    assert_success(&o);
    assert_eq!(statuses(&report(&c, "report.json")).len(), 5);
    assert!(c.join("report.html").is_file());
    // Sharded outputs are the same bytes as unsharded ones.
    for (name, bytes) in outputs(&c) {
        assert!(oa.get(&name) == Some(&bytes), "{name} differs when sharded");
    }
}

#[test]
fn batch_config_errors_name_the_file_line_and_key() {
    let dir = temp_dir("run-config");
    let cases = [
        (
            "[pack]\nresolutin = 5\n[[job]]\ninputs = [\"x.obj\"]\n",
            "2:1",
        ),
        (
            "[run]\nformat = \"fbx\"\n[[job]]\ninputs = [\"x.obj\"]\n",
            "run.format",
        ),
        (
            "[[job]]\ninputs = [\"x.obj\"]\n[job.pack]\npadding = 9999\n",
            "job[1].pack.padding",
        ),
        ("[run]\noutput = \"o\"\n", "no [[job]]"),
    ];
    for (i, (text, want)) in cases.iter().enumerate() {
        let p = dir.join(format!("bad{i}.toml"));
        std::fs::write(&p, text).unwrap();
        let o = unfold(&["run", p.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{text}: {err}");
        assert!(
            err.contains(&format!("bad{i}.toml")) && err.contains(want),
            "{text}: {err}"
        );
        assert!(!err.contains("panicked"));
    }
}

/// The browser for the report check: `UNFOLD_CHROMIUM`, else Debian's chromium.
fn chromium() -> Option<PathBuf> {
    std::env::var_os("UNFOLD_CHROMIUM")
        .map(PathBuf::from)
        .or_else(|| Some(PathBuf::from("/usr/bin/chromium")))
        .filter(|p| p.is_file())
}

#[test]
fn the_report_renders_in_headless_chromium() {
    let Some(browser) = chromium() else {
        // CI installs chromium and sets UNFOLD_REQUIRE_BROWSER, so there this cannot pass
        // by skipping; on a developer machine without it, say so.
        assert!(
            std::env::var_os("UNFOLD_REQUIRE_BROWSER").is_none(),
            "UNFOLD_REQUIRE_BROWSER is set but no chromium was found (UNFOLD_CHROMIUM or /usr/bin/chromium)"
        );
        eprintln!("skipped: no chromium (apt-get install chromium, or set UNFOLD_CHROMIUM)");
        return;
    };
    let dir = temp_dir("report_chromium");
    let out = dir.join("out");
    let batch = samples_batch(&dir, &out);
    let o = unfold(&["run", batch.to_str().unwrap()]);
    assert_success(&o);
    let page = format!("file://{}", out.join("report.html").display());
    let flags = [
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--hide-scrollbars",
    ];
    let profile = format!("--user-data-dir={}", dir.join("profile").display());
    let browse = |extra: &[&str]| {
        let o = std::process::Command::new(&browser)
            .args(flags)
            .arg(&profile)
            .args(extra)
            .arg(&page)
            .output()
            .expect("start chromium");
        assert!(
            o.status.success(),
            "chromium: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o.stdout
    };
    // The table as the browser built it: a header and a row per asset, with both pictures.
    let dom = String::from_utf8(browse(&["--dump-dom"])).expect("DOM is text");
    assert_eq!(dom.matches("<tr").count(), 6, "{dom}");
    for name in [
        "torus",
        "genus2",
        "cylinder_open",
        "bumpy_sphere_low",
        "crate",
    ] {
        assert!(dom.contains(&format!("src=\"{name}_atlas.png\"")), "{name}");
        assert!(
            dom.contains(&format!("src=\"{name}_checker.png\"")),
            "{name}"
        );
    }
    // The page as drawn: not blank, and the pictures really loaded (their near-black
    // background covers a good share of the table; a broken image shows only alt text).
    let shot = dir.join("shot.png");
    browse(&[
        &format!("--screenshot={}", shot.display()),
        "--window-size=1600,1000",
    ]);
    let img = image::open(&shot).expect("screenshot is a PNG").to_rgb8();
    let dark = img
        .pixels()
        .filter(|p| {
            p.0.iter()
                .zip([24u8, 24, 28])
                .all(|(&a, b)| a.abs_diff(b) <= 4)
        })
        .count();
    let light = img
        .pixels()
        .filter(|p| p.0.iter().all(|&c| c > 200))
        .count();
    let total = (img.width() * img.height()) as usize;
    assert!(
        dark > total / 50,
        "{dark} of {total} pixels are picture background"
    );
    assert!(
        light > total / 4,
        "{light} of {total} pixels are page background"
    );
}
