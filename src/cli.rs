//! Command-line front end. Parses arguments (clap), resolves them with the config file into the
//! library's typed settings, runs, and turns errors into one clear line and an exit code:
//! 0 success, 1 failure, 2 usage error (clap's own).

mod progress;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};

use unfold::config::Config;
use unfold::mesh;
use unfold::report::{self, InspectReport};

#[derive(Parser, Debug)]
#[command(
    name = "unfold",
    version,
    about = "Texture-atlas batch pipeline: unwrap, pack and bake triangle meshes"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Report a mesh's topology (components, boundary loops, genus) and what cleanup does to it.
    Inspect {
        /// Mesh file (.obj, .gltf, .glb).
        mesh: PathBuf,
        /// Print the report as JSON (stable field names, see `schema_version`).
        #[arg(long)]
        json: bool,
        /// Config file whose `[cleanup]` (and, with --charts, `[segment]`) section to apply.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Also segment the surface and cut seams; report charts, disks and seam length.
        #[arg(long)]
        charts: bool,
    },
    /// Unwrap a mesh: segment, cut, flatten (LSCM), pack, and write it with the new UV set.
    Unwrap {
        /// Mesh file (.obj, .gltf, .glb).
        mesh: PathBuf,
        /// Output mesh (.obj, .gltf, .glb); the extension picks the format.
        #[arg(short, long)]
        output: PathBuf,
        /// Atlas side in texels (overrides `[pack] resolution`; default 1024).
        #[arg(long)]
        resolution: Option<u32>,
        /// Padding in texels (overrides `[pack] padding`; default 2).
        #[arg(long)]
        padding: Option<u32>,
        /// Config file.
        #[arg(long)]
        config: Option<PathBuf>,
        /// Write a JSON report of charts, seams and distortion here.
        #[arg(long)]
        report: Option<PathBuf>,
        /// Write a PNG of the atlas layout here (charts in colours, outlined).
        #[arg(long)]
        preview: Option<PathBuf>,
        /// Write a PNG of the mesh rendered with a checkerboard through its new UVs here.
        #[arg(long)]
        checker: Option<PathBuf>,
    },
    /// Run a batch file: every job's inputs unwrapped, written, previewed and reported, in
    /// parallel; unchanged assets are skipped. Exit 1 if any asset failed.
    Run {
        /// Batch file (TOML: `[run]`, global stage sections, `[[job]]` entries).
        config: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Process only shard K of N (1-based), a stable subset by asset name.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<(u32, u32)>,
    },
    /// Batch reports.
    Report {
        #[command(subcommand)]
        action: ReportAction,
    },
    /// Write the procedurally generated sample meshes (torus, genus-2, cylinder, crate, spheres).
    Samples {
        /// Output folder.
        #[arg(long, short, default_value = "samples")]
        out: PathBuf,
        /// Also write the ~100k-face bumpy sphere used as a bake source (not committed).
        #[arg(long)]
        high: bool,
    },
}

#[derive(Subcommand, Debug)]
enum ReportAction {
    /// Combine shard reports (`report-shard-K-of-N.json`) into one report.json and
    /// report.html.
    Merge {
        /// Shard reports.
        #[arg(required = true)]
        reports: Vec<PathBuf>,
        /// Merged JSON report; the HTML goes next to it.
        #[arg(short, long)]
        output: PathBuf,
    },
}

fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let (k, n) = s
        .split_once('/')
        .ok_or_else(|| format!("`{s}`: expected K/N, e.g. 1/4"))?;
    let k: u32 = k
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: K is not a number"))?;
    let n: u32 = n
        .trim()
        .parse()
        .map_err(|_| format!("`{s}`: N is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("`{s}`: need 1 ≤ K ≤ N"));
    }
    Ok((k, n))
}

/// Writes a batch report as JSON and its HTML page next to it (`.html` for `.json`).
fn write_batch_report(path: &Path, rep: &unfold::pipeline::batch::BatchReport) -> Result<()> {
    let json = serde_json::to_vec_pretty(rep)?;
    unfold::fsutil::write_atomically(path, &json)
        .with_context(|| format!("{}: cannot write report", path.display()))?;
    let html = path.with_extension("html");
    unfold::fsutil::write_atomically(&html, report::batch_html(rep).as_bytes())
        .with_context(|| format!("{}: cannot write report", html.display()))?;
    Ok(())
}

pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("unfold: error: {}", unfold::report::error_chain(e.chain()));
            ExitCode::from(1)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Inspect {
            mesh,
            json,
            config,
            charts,
        } => {
            let cfg = load_config(config.as_deref())?;
            let asset = mesh::load(&mesh)?;
            let rep = report::inspect(&asset, &cfg.cleanup, charts.then_some(&cfg.segment))
                .with_context(|| format!("{}", mesh.display()))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&rep)?);
            } else {
                print!("{}", inspect_text(&rep));
            }
            Ok(())
        }
        Command::Unwrap {
            mesh,
            output,
            resolution,
            padding,
            config,
            report,
            preview,
            checker,
        } => {
            let mut cfg = load_config(config.as_deref())?;
            if let Some(r) = resolution {
                cfg.pack.resolution = r;
            }
            if let Some(p) = padding {
                cfg.pack.padding = p;
            }
            if cfg.pack.resolution == 0 || cfg.pack.padding >= cfg.pack.resolution / 2 {
                anyhow::bail!(
                    "--resolution {} with --padding {}: padding must be less than half the resolution",
                    cfg.pack.resolution,
                    cfg.pack.padding
                );
            }
            if mesh::Format::from_path(&output).is_none() {
                anyhow::bail!(
                    "{}: unsupported output format (expected .obj, .gltf or .glb)",
                    output.display()
                );
            }
            let asset = mesh::load(&mesh)?;
            if let Some(dir) = output.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("{}: cannot create output folder", dir.display()))?;
            }
            let done = unfold::pipeline::unwrap(&asset, &cfg)
                .with_context(|| format!("{}", mesh.display()))?;
            let opts = mesh::WriteOptions {
                keep_original_uvs: cfg.output.keep_original_uvs,
            };
            mesh::write(&output, &asset, &done.mesh, opts)?;
            if let Some(png) = &preview {
                unfold::preview::write_png(png, &done.atlas_image())?;
            }
            if let Some(png) = &checker {
                let img = unfold::preview::checker_render_output(
                    &asset.mesh,
                    &done.mesh,
                    unfold::preview::CHECKER_SIZE,
                );
                unfold::preview::write_png(png, &img)?;
            }
            let s = &done.summary;
            // Metrics are absent when no face has area (a mesh of degenerate faces only).
            let f = |v: Option<f64>| v.map_or_else(|| "n/a".to_string(), |x| format!("{x:.4}"));
            println!(
                "{} -> {}: {} charts, {} seam edges, stretch L2 {} (per chart {}), conformal {}, {} flipped, utilization {:.3}",
                mesh.display(),
                output.display(),
                s.charts.charts,
                s.charts.seam_edges,
                f(s.distortion.stretch_l2),
                f(s.distortion.stretch_l2_per_chart),
                f(s.distortion.conformal_mean),
                s.distortion.flipped_faces,
                s.utilization
            );
            for w in &s.warnings {
                eprintln!("warning: {}: {w}", mesh.display());
            }
            if let Some(rp) = report {
                let rep = report::UnwrapReport {
                    schema_version: report::SCHEMA_VERSION,
                    input: mesh.display().to_string(),
                    output: output.display().to_string(),
                    summary: done.summary,
                };
                let text = serde_json::to_vec_pretty(&rep)?;
                unfold::fsutil::write_atomically(&rp, &text)
                    .with_context(|| format!("{}: cannot write report", rp.display()))?;
            }
            Ok(())
        }
        Command::Run {
            config,
            jobs,
            shard,
        } => {
            use unfold::pipeline::batch::{self, Status};
            let cfg = unfold::config::BatchConfig::load(&config)?;
            let jobs =
                jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
            let progress = progress::BatchProgress::for_stderr();
            let observe = |p: batch::Progress<'_>| progress.observe(p);
            let rep = batch::run(&config, &cfg, batch::RunOptions { jobs, shard }, &observe)
                .with_context(|| config.display().to_string())?;
            progress.finish();
            let name = match shard {
                Some((k, n)) => format!("report-shard-{k}-of-{n}.json"),
                None => "report.json".into(),
            };
            let path = cfg.run.output.join(name);
            write_batch_report(&path, &rep)?;
            let failed: Vec<&str> = rep.failed().map(|a| a.name.as_str()).collect();
            println!(
                "{} assets: {} ok, {} up to date, {} failed; report {}",
                rep.assets.len(),
                rep.assets.iter().filter(|a| a.status == Status::Ok).count(),
                rep.assets
                    .iter()
                    .filter(|a| a.status == Status::UpToDate)
                    .count(),
                failed.len(),
                path.display()
            );
            if !failed.is_empty() {
                anyhow::bail!("{} asset(s) failed: {}", failed.len(), failed.join(", "));
            }
            Ok(())
        }
        Command::Report {
            action: ReportAction::Merge { reports, output },
        } => {
            let mut parsed = Vec::with_capacity(reports.len());
            for p in &reports {
                let bytes = std::fs::read(p).with_context(|| p.display().to_string())?;
                let r: unfold::pipeline::batch::BatchReport = serde_json::from_slice(&bytes)
                    .with_context(|| format!("{}: not an unfold batch report", p.display()))?;
                parsed.push(r);
            }
            let merged = unfold::pipeline::batch::merge(parsed);
            write_batch_report(&output, &merged)?;
            println!(
                "{}: {} assets from {} reports",
                output.display(),
                merged.assets.len(),
                reports.len()
            );
            Ok(())
        }
        Command::Samples { out, high } => {
            std::fs::create_dir_all(&out)
                .with_context(|| format!("{}: cannot create folder", out.display()))?;
            for s in mesh::primitives::samples(high) {
                let path = out.join(s.file);
                let asset = mesh::Asset {
                    path: path.clone(),
                    mesh: s.mesh,
                    origin: mesh::Origin::Obj(Default::default()),
                };
                let identity = mesh::OutputMesh::identity(&asset.mesh);
                mesh::write(&path, &asset, &identity, mesh::WriteOptions::default())?;
                println!(
                    "{}: {} faces ({})",
                    path.display(),
                    asset.mesh.faces.len(),
                    s.about
                );
            }
            Ok(())
        }
    }
}

fn load_config(path: Option<&Path>) -> Result<Config> {
    Ok(match path {
        Some(p) => Config::load(p)?,
        None => Config::default(),
    })
}

/// Material names `inspect` prints before cutting the list short.
const SHOWN_MATERIALS: usize = 8;

fn inspect_text(r: &InspectReport) -> String {
    let mut s = String::new();
    let i = &r.input;
    let attrs: Vec<&str> = [
        (i.uv_sets > 0, "uv"),
        (i.normals, "normals"),
        (i.tangents, "tangents"),
        (i.colors, "colors"),
    ]
    .iter()
    .filter(|(on, _)| *on)
    .map(|(_, n)| *n)
    .collect();
    let _ = writeln!(s, "{}", r.file);
    let _ = writeln!(
        s,
        "  input    {} vertices, {} faces, {} material(s){}, {} group(s), attributes: {}",
        i.vertices,
        i.faces,
        i.materials,
        if i.material_names.iter().all(String::is_empty) {
            String::new()
        } else {
            // The names `[pack] material_density` takes; a long list is cut (the JSON has all).
            let mut names: Vec<String> = i
                .material_names
                .iter()
                .take(SHOWN_MATERIALS)
                .map(|n| format!("\"{n}\""))
                .collect();
            if i.material_names.len() > SHOWN_MATERIALS {
                names.push(format!("{} more", i.material_names.len() - SHOWN_MATERIALS));
            }
            format!(" ({})", names.join(", "))
        },
        i.groups,
        if attrs.is_empty() {
            "none".to_string()
        } else {
            attrs.join(", ")
        }
    );
    let _ = writeln!(
        s,
        "           index-based V-E+F = {} (before welding and repair)",
        i.index_euler
    );
    let c = &r.cleanup;
    let _ = writeln!(
        s,
        "  cleanup  welded {} vertices (distance {:.3e}); set aside: {} collapsed, {} zero-area, {} duplicate, {} non-finite; {} double-sided (back layer)",
        c.welded_vertices,
        c.weld_distance,
        c.collapsed_faces,
        c.zero_area_faces,
        c.duplicate_faces,
        c.non_finite_faces,
        c.double_sided_faces
    );
    let _ = writeln!(
        s,
        "           V-E+F after welding = {} (before non-manifold repair)",
        c.welded_euler
    );
    let _ = writeln!(
        s,
        "           {} faces re-wound to match their neighbours; {} non-manifold edges split, {} vertices split into {} extra",
        c.rewound_faces, c.non_manifold_edges, c.split_vertices, c.added_vertices
    );
    let sf = &r.surface;
    let _ = writeln!(
        s,
        "  surface  {} vertices, {} faces, {} component(s) ({} closed), {} boundary loop(s), χ = {}, genus = {}",
        sf.vertices,
        sf.faces,
        sf.components,
        sf.closed_components,
        sf.boundary_loops,
        sf.euler,
        sf.genus
    );
    let _ = writeln!(
        s,
        "  {:>5} {:>8} {:>8} {:>8} {:>6} {:>6} {:>6}",
        "comp", "faces", "verts", "edges", "loops", "euler", "genus"
    );
    if let Some(c) = &r.charts {
        let _ = writeln!(
            s,
            "  charts   {} charts ({} disks), {} seam edges ({} interior cuts), seam length {:.4} ({:.3} × sqrt(area)), largest chart {:.1}% of area, projected L2 stretch {:.4}; {:.1} ms segment, {:.1} ms cut",
            c.charts,
            c.disk_charts,
            c.seam_edges,
            c.interior_cuts,
            c.seam_length,
            c.seam_length_relative,
            c.largest_chart_share * 100.0,
            c.projected_stretch_mean,
            c.milliseconds[0],
            c.milliseconds[1]
        );
    }
    for e in &r.components {
        let st = &e.stats;
        let _ = writeln!(
            s,
            "  {:>5} {:>8} {:>8} {:>8} {:>6} {:>6} {:>6}",
            e.index, st.faces, st.vertices, st.edges, st.boundary_loops, st.euler, st.genus
        );
    }
    s
}
