//! What `unfold run` shows while it works: on a terminal, one bar per stage (how many of
//! the assets that need the stage have passed it) and one over assets, with failures printed
//! above the bars as they happen; elsewhere (CI logs, pipes), one plain line per asset.

use std::collections::HashMap;
use std::sync::Mutex;

use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use unfold::pipeline::Stage;
use unfold::pipeline::batch::{AssetEntry, Progress, Status};

/// The batch's progress display; `observe` is what [`unfold::pipeline::batch::run`] calls.
pub enum BatchProgress {
    /// Bars redrawn in place.
    Bars(Bars),
    /// One line per finished asset.
    Lines,
}

pub struct Bars {
    multi: MultiProgress,
    stages: Vec<ProgressBar>,
    assets: ProgressBar,
    /// Stages each asset in flight has passed, so that an asset that fails, or needs no
    /// work, leaves the bars of the stages it never reaches.
    reached: Mutex<HashMap<String, usize>>,
}

impl BatchProgress {
    /// Bars when stderr is a terminal, lines otherwise.
    pub fn for_stderr() -> BatchProgress {
        if !std::io::IsTerminal::is_terminal(&std::io::stderr()) {
            return BatchProgress::Lines;
        }
        let multi = MultiProgress::with_draw_target(ProgressDrawTarget::stderr());
        let style = ProgressStyle::with_template("{prefix:>8} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("#>-");
        let bar = |name: &str| {
            let b = multi.add(ProgressBar::new(0));
            b.set_style(style.clone());
            b.set_prefix(name.to_string());
            b
        };
        let stages = Stage::ALL.iter().map(|s| bar(s.name())).collect();
        let assets = bar("assets");
        BatchProgress::Bars(Bars {
            multi,
            stages,
            assets,
            reached: Mutex::new(HashMap::new()),
        })
    }

    pub fn observe(&self, p: Progress<'_>) {
        match (self, p) {
            (BatchProgress::Lines, Progress::Asset { entry, done, total }) => {
                eprintln!("[{done}/{total}] {}: {}", entry.name, outcome(entry));
            }
            (BatchProgress::Lines, _) => {}
            (BatchProgress::Bars(b), Progress::Planned { total }) => {
                for bar in b.stages.iter().chain([&b.assets]) {
                    bar.set_length(total as u64);
                }
            }
            (BatchProgress::Bars(b), Progress::Stage { asset, stage }) => {
                let i = Stage::ALL.iter().position(|&s| s == stage).unwrap_or(0);
                b.stages[i].inc(1);
                b.stages[i].set_message(asset.to_string());
                if let Ok(mut r) = b.reached.lock() {
                    r.insert(asset.to_string(), i + 1);
                }
            }
            (BatchProgress::Bars(b), Progress::Asset { entry, .. }) => {
                let passed = b
                    .reached
                    .lock()
                    .ok()
                    .and_then(|mut r| r.remove(&entry.name))
                    .unwrap_or(0);
                for bar in &b.stages[passed..] {
                    bar.set_length(bar.length().unwrap_or(1).saturating_sub(1));
                }
                if entry.status == Status::Failed {
                    b.multi
                        .println(format!("{}: {}", entry.name, outcome(entry)))
                        .ok();
                }
                b.assets.inc(1);
                b.assets.set_message(entry.name.clone());
            }
        }
    }

    /// Leaves the finished bars on screen.
    pub fn finish(&self) {
        if let BatchProgress::Bars(b) = self {
            for bar in b.stages.iter().chain([&b.assets]) {
                bar.finish_with_message("");
            }
        }
    }
}

fn outcome(e: &AssetEntry) -> String {
    match e.status {
        Status::Ok => {
            let warnings = e
                .summary
                .as_ref()
                .and_then(|s| s["warnings"].as_array())
                .map_or(0, |w| w.len());
            match warnings {
                0 => format!("ok ({:.0} ms)", e.milliseconds),
                n => format!(
                    "ok ({:.0} ms, {n} warning(s) in the report)",
                    e.milliseconds
                ),
            }
        }
        Status::UpToDate => "up to date".into(),
        Status::Failed => format!("FAILED: {}", e.error.as_deref().unwrap_or("")),
    }
}
