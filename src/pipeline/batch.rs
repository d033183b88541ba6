//! `unfold run`: the asset-build step. A batch file names jobs; every input becomes an asset
//! that is unwrapped, written and reported on its own, in parallel, so one bad asset never
//! stops the others.
//!
//! Build-step behaviour: an asset whose input bytes (and the files a `.gltf` references) and
//! effective config are unchanged since the last run is skipped, its key kept in
//! `OUT/.unfold/`; outputs are written atomically and depend on nothing but the inputs, so
//! they are byte-identical for any thread count; `--shard K/N` takes a stable subset by a hash
//! of the asset's name, so a scheduler's array job covers every asset exactly once.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{BatchConfig, Config};
use crate::mesh::{self, Format};
use crate::pipeline::{Stage, UnwrapSummary};

/// What [`run`] tells its caller while it works (for progress bars and log lines).
#[derive(Debug, Clone, Copy)]
pub enum Progress<'a> {
    /// The batch has `total` assets (after sharding); sent once, first.
    Planned {
        /// Assets to consider.
        total: usize,
    },
    /// `asset` finished `stage` (sent from worker threads, stages of one asset in order).
    Stage {
        /// Asset name.
        asset: &'a str,
        /// The stage it finished.
        stage: Stage,
    },
    /// An asset is done, whatever its status; `done` of `total` so far.
    Asset {
        /// Its report entry.
        entry: &'a AssetEntry,
        /// Assets done so far, this one included.
        done: usize,
        /// Assets in the batch.
        total: usize,
    },
}

/// The observer [`run`] calls; shared by the worker threads.
pub type Observer<'o> = dyn Fn(Progress<'_>) + Sync + 'o;

/// Why a batch could not start (per-asset failures are reported, not returned).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BatchError {
    /// A glob pattern is malformed.
    #[error("job {job}: bad input pattern `{pattern}`: {message}")]
    Pattern {
        /// 1-based job.
        job: usize,
        /// The pattern.
        pattern: String,
        /// What is wrong.
        message: String,
    },
    /// A pattern or path matched nothing.
    #[error("job {job}: `{pattern}` matches no file")]
    NoMatch {
        /// 1-based job.
        job: usize,
        /// The pattern.
        pattern: String,
    },
    /// Two inputs would write the same outputs.
    #[error("{} and {} would both write asset `{name}`", first.display(), second.display())]
    NameClash {
        /// The asset name (file stem).
        name: String,
        /// One input.
        first: PathBuf,
        /// The other.
        second: PathBuf,
    },
    /// The output folder cannot be created.
    #[error("{}: cannot create output folder: {source}", path.display())]
    Output {
        /// The folder.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

/// One input to process.
#[derive(Debug, Clone)]
pub struct PlannedAsset {
    /// Output name (the input's file stem).
    pub name: String,
    /// The input mesh.
    pub input: PathBuf,
    /// 1-based job it came from.
    pub job: usize,
    /// Its effective config.
    pub config: Config,
}

/// Expands every job's inputs into assets, sorted by name.
pub fn plan(batch: &BatchConfig) -> Result<Vec<PlannedAsset>, BatchError> {
    let mut assets: Vec<PlannedAsset> = Vec::new();
    for (j, job) in batch.jobs.iter().enumerate() {
        for pattern in &job.inputs {
            let paths = glob::glob(pattern).map_err(|e| BatchError::Pattern {
                job: j + 1,
                pattern: pattern.clone(),
                message: e.msg.to_string(),
            })?;
            let mut found: Vec<PathBuf> = paths
                .filter_map(Result::ok)
                .filter(|p| p.is_file())
                .collect();
            found.sort();
            // A plain path that does not exist is still an asset, so it fails with the
            // loader's own message, in the report, like any other bad input.
            if found.is_empty() {
                if glob::Pattern::escape(pattern) == *pattern {
                    found.push(PathBuf::from(pattern));
                } else {
                    return Err(BatchError::NoMatch {
                        job: j + 1,
                        pattern: pattern.clone(),
                    });
                }
            }
            for input in found {
                let name = input
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "asset".into());
                assets.push(PlannedAsset {
                    name,
                    input,
                    job: j + 1,
                    config: job.config.clone(),
                });
            }
        }
    }
    assets.sort_by(|a, b| a.name.cmp(&b.name).then(a.input.cmp(&b.input)));
    for w in assets.windows(2) {
        if w[0].name == w[1].name {
            return Err(BatchError::NameClash {
                name: w[0].name.clone(),
                first: w[0].input.clone(),
                second: w[1].input.clone(),
            });
        }
    }
    Ok(assets)
}

/// Stable 64-bit FNV-1a: shard assignment and content keys must not change between runs,
/// machines or Rust versions (the std hasher promises none of that).
fn fnv(bytes: &[u8], mut h: u64) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

const FNV_SEED: u64 = 0xcbf2_9ce4_8422_2325;

/// Whether `name` belongs to shard `k` of `n` (1-based; a `k` outside 1..=n holds nothing).
pub fn in_shard(name: &str, k: u32, n: u32) -> bool {
    n <= 1 || (1..=n).contains(&k) && fnv(name.as_bytes(), FNV_SEED) % n as u64 == (k - 1) as u64
}

/// Raised whenever what an asset writes or reports changes within one crate version (a new
/// output file, a different encoding, a new report field), so outputs recorded by an older
/// build are not taken as up to date. 4: straightened chart borders and compacted glTF buffers.
/// 5: double-sided copies get charts of their own. 6: charts slit open at cone points.
/// 7: stretched charts slit open instead of split where that removes their distortion.
/// 8: charts that touch themselves are split at the pinch. 9: charts split above 1 % stretch,
/// not 2 %. 10: packing attempts on by default. 11: charts whose boundary crosses itself
/// are split between the crossing edges. 12: charts go to the lowest bottom edge, not top.
/// 13: LSCM leaves out the u-v couplings that cancel (last-digit changes in UVs). 14: a chart
/// no quarter turn fits tries finer turns. 15: charts too long for the page are split
/// (`max_chart_length`). 16: packing attempts stop after 8 failures in a row. 17: small charts
/// are absorbed into a neighbour (`absorb_share`); flat-shaded inputs' split normals are not
/// seams. 18: charts wrapped around a hole are split (`sprawl_pocket`); 19: pockets half as
/// deep as wide count. 20: the scale search starts from a padding-aware estimate. 21: faces
/// wound against their neighbours are re-wound (`orient`). 22: refinement stops at negligible
/// energy (flat charts' last digits). 23: refinement's first step scales with the chart (the
/// atlas no longer depends on the model's units). 24: welding never joins vertices closer than
/// the weld distance but far apart for the triangles at them (small parts of large scenes).
/// 25: a boundary touching itself within rounding is invalid; charts with holes past the
/// split depth are split across a hole instead of falling back. 26: `max_charts` caps the
/// flattened atlas (charts split for the limits are merged back down to it). 27: the summary's
/// chart table. 28: LSCM and the refinement's Laplacian summed in another order (UVs differ
/// in the last bits). 29: pieces of up to 64 faces are split past the split depth. 30: the
/// refinement's energy is taken at the map scaled to the chart's area. 31: the refinement goes
/// on while its iterations are fast. 32: invalid maps past the split depth are split at a
/// pinch or crossing too, and splits for the limits and for repair count apart. 33: packing
/// attempts double their step after a success. 34: a boundary vertex a rounding error from
/// another boundary edge makes the map invalid. 35: UVs are rounded to f32 without turning a
/// sliver over; a closed tetrahedral chart is cut open; a piece no map flattens past the split
/// depth is split on (assets that failed with these now succeed). 36: charts are cut in two
/// where the pieces pack denser (`[pack] halve_charts`). 37: charts that faer factorised
/// supernodally are factorised simplicially (`[param] portable_solves`: last bits of their UVs).
/// 38: segmentation whose growth stalls seeds the rest from one sweep (configs whose costs
/// barely let charts grow; the defaults' outputs are unchanged). 39: convex OBJ polygons are
/// triangulated as the fan from their first corner (quads were cut along the other diagonal).
const OUTPUT_REVISION: u32 = 39;

/// The asset's content key: unfold's version, the run settings, the effective config, the
/// input's bytes and those of the files a `.gltf` references. `None` if the input cannot be
/// read (the asset will fail and report why).
fn content_key(
    asset: &PlannedAsset,
    run: &crate::config::RunConfig,
    bytes: &[u8],
) -> Option<String> {
    let mut h = fnv(env!("CARGO_PKG_VERSION").as_bytes(), FNV_SEED);
    h = fnv(&OUTPUT_REVISION.to_le_bytes(), h);
    h = fnv(serde_json::to_string(run).ok()?.as_bytes(), h);
    h = fnv(serde_json::to_string(&asset.config).ok()?.as_bytes(), h);
    h = fnv(bytes, h);
    if Format::from_path(&asset.input) == Some(Format::Gltf)
        && let Ok(json) = serde_json::from_slice::<serde_json::Value>(bytes)
    {
        let dir = asset.input.parent().unwrap_or(Path::new("."));
        for list in ["buffers", "images"] {
            for item in json[list].as_array().into_iter().flatten() {
                if let Some(uri) = item["uri"].as_str().filter(|u| !u.starts_with("data:")) {
                    let referenced = std::fs::read(dir.join(uri)).unwrap_or_default();
                    h = fnv(uri.as_bytes(), h);
                    h = fnv(&referenced, h);
                }
            }
        }
    }
    Some(format!("{h:016x}"))
}

/// What happened to one asset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Unwrapped and written.
    Ok,
    /// Unchanged since the last run; outputs kept.
    UpToDate,
    /// Failed; see `error`.
    Failed,
}

/// One asset's line in the batch report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct AssetEntry {
    /// Output name.
    pub name: String,
    /// The input as given.
    pub input: String,
    /// 1-based job.
    pub job: usize,
    /// What happened.
    pub status: Status,
    /// Why it failed.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub error: Option<String>,
    /// Files written, relative to the output folder.
    #[serde(default)]
    pub outputs: Vec<String>,
    /// Topology, cleanup, charts, distortion, utilization, timings (from the run that
    /// produced the outputs).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub summary: Option<serde_json::Value>,
    /// Wall time of this run for the asset, ms (zero when up to date).
    #[serde(default)]
    pub milliseconds: f64,
}

/// What the state folder keeps per asset.
#[derive(Serialize, Deserialize)]
struct State {
    key: String,
    entry: AssetEntry,
}

/// Runs one asset, never panicking out: a panic in a stage becomes this asset's error.
fn run_asset(
    asset: &PlannedAsset,
    batch: &BatchConfig,
    out: &Path,
    observe: &Observer<'_>,
) -> AssetEntry {
    let t0 = Instant::now();
    let state_path = out.join(".unfold").join(format!("{}.json", asset.name));
    // The input is read once: hashed for the key here, parsed from the same bytes below.
    let input = std::fs::read(&asset.input);
    let key = input
        .as_ref()
        .ok()
        .and_then(|bytes| content_key(asset, &batch.run, bytes));
    if let (Some(key), Ok(text)) = (&key, std::fs::read(&state_path))
        && let Ok(state) = serde_json::from_slice::<State>(&text)
        && state.key == *key
        && state.entry.status == Status::Ok
        && state.entry.outputs.iter().all(|o| out.join(o).is_file())
    {
        return AssetEntry {
            status: Status::UpToDate,
            milliseconds: 0.0,
            ..state.entry
        };
    }
    let work = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        process(asset, batch, out, input, &|stage| {
            observe(Progress::Stage {
                asset: &asset.name,
                stage,
            })
        })
    }));
    let result = match work {
        Ok(r) => r,
        Err(p) => {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown".into());
            Err(format!("internal error (panic): {msg}"))
        }
    };
    let mut entry = AssetEntry {
        name: asset.name.clone(),
        input: asset.input.display().to_string(),
        job: asset.job,
        status: Status::Ok,
        error: None,
        outputs: Vec::new(),
        summary: None,
        milliseconds: 0.0,
    };
    match result {
        Ok((outputs, summary)) => {
            entry.outputs = outputs;
            entry.summary = serde_json::to_value(&summary).ok();
        }
        Err(e) => {
            entry.status = Status::Failed;
            entry.error = Some(e);
        }
    }
    entry.milliseconds = t0.elapsed().as_secs_f64() * 1e3;
    if let (Some(key), Status::Ok) = (key, entry.status) {
        let state = State {
            key,
            entry: entry.clone(),
        };
        // The key is written after the outputs: a crash in between re-runs the asset.
        let ok = std::fs::create_dir_all(out.join(".unfold")).is_ok()
            && serde_json::to_vec_pretty(&state)
                .ok()
                .is_some_and(|b| crate::fsutil::write_atomically(&state_path, &b).is_ok());
        if !ok {
            entry.error = Some(format!(
                "{}: could not record the content key (the asset will re-run)",
                state_path.display()
            ));
        }
    }
    entry
}

/// Load, unwrap, write: the outputs (relative names) and the summary, or the error with
/// its whole cause chain.
fn process(
    asset: &PlannedAsset,
    batch: &BatchConfig,
    out: &Path,
    input: std::io::Result<Vec<u8>>,
    stage_done: &dyn Fn(Stage),
) -> Result<(Vec<String>, UnwrapSummary), String> {
    let chain = |e: &(dyn std::error::Error + 'static)| {
        crate::report::error_chain(crate::report::causes(e))
    };
    let bytes = input.map_err(|e| chain(&mesh::MeshError::io(&asset.input, e)))?;
    let loaded = mesh::load_bytes(&asset.input, &bytes).map_err(|e| chain(&e))?;
    drop(bytes);
    stage_done(Stage::Load);
    let done = crate::pipeline::unwrap_observed(&loaded, &asset.config, stage_done)
        .map_err(|e| format!("{}: {}", asset.input.display(), chain(&e)))?;
    let mesh_name = format!("{}.{}", asset.name, batch.run.format);
    let opts = mesh::WriteOptions {
        keep_original_uvs: asset.config.output.keep_original_uvs,
    };
    mesh::write(&out.join(&mesh_name), &loaded, &done.mesh, opts).map_err(|e| chain(&e))?;
    let mut outputs = vec![mesh_name];
    if batch.run.preview {
        let png = format!("{}_atlas.png", asset.name);
        crate::preview::write_png(&out.join(&png), &done.atlas_image()).map_err(|e| chain(&e))?;
        outputs.push(png);
        let checker = format!("{}_checker.png", asset.name);
        let img = crate::preview::checker_render_output(
            &loaded.mesh,
            &done.mesh,
            crate::preview::CHECKER_SIZE,
        );
        crate::preview::write_png(&out.join(&checker), &img).map_err(|e| chain(&e))?;
        outputs.push(checker);
    }
    stage_done(Stage::Write);
    Ok((outputs, done.summary))
}

/// The whole batch: every asset's entry, in name order.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BatchReport {
    /// Layout version of this JSON.
    pub schema_version: u32,
    /// unfold's version.
    pub unfold_version: String,
    /// The batch file.
    pub config: String,
    /// Shards this report covers, as `K/N` each (empty: all assets).
    #[serde(default)]
    pub shards: Vec<String>,
    /// Per asset.
    pub assets: Vec<AssetEntry>,
}

impl BatchReport {
    /// Assets that failed.
    pub fn failed(&self) -> impl Iterator<Item = &AssetEntry> {
        self.assets.iter().filter(|a| a.status == Status::Failed)
    }
}

/// How to run a batch.
#[derive(Debug, Clone, Copy)]
pub struct RunOptions {
    /// Worker threads (assets and, inside them, charts share this pool).
    pub jobs: usize,
    /// `(k, n)`: run only shard k of n (1-based).
    pub shard: Option<(u32, u32)>,
}

/// Runs the batch, telling `observe` what it does as it goes.
pub fn run(
    config_path: &Path,
    batch: &BatchConfig,
    opts: RunOptions,
    observe: &Observer<'_>,
) -> Result<BatchReport, BatchError> {
    let mut assets = plan(batch)?;
    if let Some((k, n)) = opts.shard {
        assets.retain(|a| in_shard(&a.name, k, n));
    }
    let out = batch.run.output.clone();
    std::fs::create_dir_all(&out).map_err(|source| BatchError::Output {
        path: out.clone(),
        source,
    })?;
    let total = assets.len();
    observe(Progress::Planned { total });
    let done = std::sync::atomic::AtomicUsize::new(0);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.jobs.max(1))
        .build()
        .map_err(|e| BatchError::Output {
            path: out.clone(),
            source: std::io::Error::other(e),
        })?;
    let entries: Vec<AssetEntry> = pool.install(|| {
        assets
            .par_iter()
            .map(|a| {
                let e = run_asset(a, batch, &out, observe);
                let i = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                observe(Progress::Asset {
                    entry: &e,
                    done: i,
                    total,
                });
                e
            })
            .collect()
    });
    Ok(BatchReport {
        schema_version: crate::report::SCHEMA_VERSION,
        unfold_version: env!("CARGO_PKG_VERSION").into(),
        config: config_path.display().to_string(),
        shards: opts
            .shard
            .map(|(k, n)| vec![format!("{k}/{n}")])
            .unwrap_or_default(),
        assets: entries,
    })
}

/// Combines shard reports: assets from all, in name order; an asset in two reports is kept
/// once (the later report's entry).
pub fn merge(reports: Vec<BatchReport>) -> BatchReport {
    let mut by_name: std::collections::BTreeMap<String, AssetEntry> = Default::default();
    let mut shards = Vec::new();
    let mut config = String::new();
    for r in reports {
        shards.extend(r.shards);
        config = r.config;
        for a in r.assets {
            by_name.insert(a.name.clone(), a);
        }
    }
    shards.sort();
    shards.dedup();
    BatchReport {
        schema_version: crate::report::SCHEMA_VERSION,
        unfold_version: env!("CARGO_PKG_VERSION").into(),
        config,
        shards,
        assets: by_name.into_values().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_names() {
        let names: Vec<String> = (0..200).map(|i| format!("asset_{i}")).collect();
        for n in 1..5 {
            for name in &names {
                let owners = (1..=n).filter(|&k| in_shard(name, k, n)).count();
                assert_eq!(owners, 1, "{name} in {owners} of {n} shards");
            }
        }
        // And the split is not degenerate.
        let first = names.iter().filter(|s| in_shard(s, 1, 2)).count();
        assert!((60..140).contains(&first), "{first}");
    }
}
