//! The TOML configuration: one typed section per stage that exists, unknown keys rejected.
//!
//! Errors name the file, the line and column, and the key, because a build step's config is
//! edited by people who will not read our source to find a typo. Sections appear here only when
//! the stage they configure exists: no option is accepted that does nothing.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::mesh::clean::CleanConfig;

/// The whole configuration file.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[cleanup]`: welding, degenerate faces, non-finite coordinates.
    pub cleanup: CleanConfig,
    /// `[segment]`: how the surface is divided into charts.
    pub segment: crate::segment::SegmentConfig,
    /// `[param]`: flattening.
    pub param: crate::param::ParamConfig,
    /// `[pack]`: atlas resolution, padding, rotations, density, pages, block alignment.
    pub pack: crate::pack::PackConfig,
    /// `[output]`: how meshes are written.
    pub output: OutputConfig,
}

/// `[output]` section.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputConfig {
    /// glTF: keep the source UV sets after the new `TEXCOORD_0` (as `TEXCOORD_1`, …), with
    /// materials re-pointed at them.
    pub keep_original_uvs: bool,
}

/// A configuration problem, located in its file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The config file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// TOML syntax error, unknown key or wrong type.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Parse {
        /// The config file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message, which names the key.
        message: String,
    },
    /// A value that parses but makes no sense.
    #[error("{}: `{key}`: {message}", path.display())]
    Invalid {
        /// The config file.
        path: PathBuf,
        /// Dotted key, e.g. `cleanup.weld_tolerance`.
        key: String,
        /// What is wrong with it.
        message: String,
    },
}

impl Config {
    /// Reads and validates a config file.
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        Config::parse(path, &read_text(path)?)
    }

    /// Parses and validates config text; `path` is only used in messages.
    pub fn parse(path: &Path, text: &str) -> Result<Config, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| located(path, text, e))?;
        cfg.validate(path)?;
        Ok(cfg)
    }

    fn validate(&self, path: &Path) -> Result<(), ConfigError> {
        let invalid = |key: &str, message: &str| ConfigError::Invalid {
            path: path.to_path_buf(),
            key: key.into(),
            message: message.into(),
        };
        let t = self.cleanup.weld_tolerance;
        if !t.is_finite() || !(0.0..=0.1).contains(&t) {
            return Err(invalid(
                "cleanup.weld_tolerance",
                "must be between 0 and 0.1 (a fraction of the bounding-box diagonal)",
            ));
        }
        let g = &self.segment;
        if !(g.max_angle > 0.0 && g.max_angle <= 180.0) {
            return Err(invalid(
                "segment.max_angle",
                "must be above 0 and at most 180 degrees",
            ));
        }
        if !(0.0..=180.0).contains(&g.crease_angle) {
            return Err(invalid(
                "segment.crease_angle",
                "must be between 0 (off) and 180 degrees",
            ));
        }
        for (key, w) in [
            ("segment.normal_weight", g.normal_weight),
            ("segment.roundness_weight", g.roundness_weight),
            ("segment.seam_weight", g.seam_weight),
        ] {
            if !(w.is_finite() && w >= 0.0) {
                return Err(invalid(key, "must be 0 or a positive weight"));
            }
        }
        if g.max_cost.is_nan() || g.max_cost <= 0.0 {
            return Err(invalid(
                "segment.max_cost",
                "must be above 0 (a chart takes only neighbours costing at most this)",
            ));
        }
        if g.lloyd_iterations > MAX_LLOYD_ITERATIONS {
            return Err(invalid(
                "segment.lloyd_iterations",
                &format!(
                    "must be at most {MAX_LLOYD_ITERATIONS} (each regrows every chart of the mesh)"
                ),
            ));
        }
        for (key, s) in [
            ("segment.max_stretch", g.max_stretch),
            ("param.max_chart_stretch", self.param.max_chart_stretch),
        ] {
            if !s.is_finite() || (s != 0.0 && s < 1.0) {
                return Err(invalid(
                    key,
                    "must be 0 (off) or at least 1 (Sander stretch is never below 1)",
                ));
            }
        }
        let c = self.param.max_chart_conformal;
        if !c.is_finite() || (c != 0.0 && c < 1.0) {
            return Err(invalid(
                "param.max_chart_conformal",
                "must be 0 (off) or at least 1 (σ1/σ2 is never below 1)",
            ));
        }
        for (key, v) in [
            (
                "param.max_chart_conformal_share",
                self.param.max_chart_conformal_share,
            ),
            ("param.sprawl_fill", self.param.sprawl_fill),
            ("param.sprawl_share", self.param.sprawl_share),
            ("param.absorb_share", self.param.absorb_share),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(invalid(key, "must be between 0 and 1"));
            }
        }
        let p = self.param.sprawl_pocket;
        if !(p.is_finite() && p >= 0.0) {
            return Err(invalid(
                "param.sprawl_pocket",
                "must be 0 (off) or a positive fraction of the chart's area",
            ));
        }
        let l = self.param.max_chart_length;
        if !(l.is_finite() && l >= 0.0) {
            return Err(invalid(
                "param.max_chart_length",
                "must be 0 (off) or a positive multiple of the surface's square side",
            ));
        }
        if self.param.slit_conformal.is_nan() {
            return Err(invalid(
                "param.slit_conformal",
                "must be a number (negative turns slits off)",
            ));
        }
        let e = self.param.angle_area_weight;
        if !(0.0..=1.0).contains(&e) {
            return Err(invalid(
                "param.angle_area_weight",
                "must be between 0 and 1",
            ));
        }
        if self.pack.resolution == 0 || self.pack.resolution > 65536 {
            return Err(invalid(
                "pack.resolution",
                "must be between 1 and 65536 texels",
            ));
        }
        if self.pack.padding >= self.pack.resolution / 2 {
            return Err(invalid(
                "pack.padding",
                "must be less than half the resolution",
            ));
        }
        if let Some(t) = self.pack.texels_per_unit
            && !(t.is_finite() && t > 0.0)
        {
            return Err(invalid(
                "pack.texels_per_unit",
                "must be a positive number of texels per model unit",
            ));
        }
        if let Some((name, _)) = self
            .pack
            .material_density
            .iter()
            .find(|(_, d)| !(d.is_finite() && **d > 0.0))
        {
            return Err(invalid(
                &format!("pack.material_density.{name}"),
                "must be a positive multiple of the atlas's texel density",
            ));
        }
        if self.pack.max_atlases == 0 {
            return Err(invalid("pack.max_atlases", "must be at least 1"));
        }
        if self.pack.attempts > MAX_PACK_ATTEMPTS {
            return Err(invalid(
                "pack.attempts",
                &format!(
                    "must be at most {MAX_PACK_ATTEMPTS} (each attempt can cost up to one more packing of every chart)"
                ),
            ));
        }
        if self.pack.halve_charts > MAX_PACK_ATTEMPTS {
            return Err(invalid(
                "pack.halve_charts",
                &format!(
                    "must be at most {MAX_PACK_ATTEMPTS} (each try can cost a packing of every chart)"
                ),
            ));
        }
        Ok(())
    }
}

/// Beyond this many, Lloyd rounds cost seconds on a large asset (each is a segmentation) and
/// have long stopped moving the charts' seeds.
const MAX_LLOYD_ITERATIONS: u32 = 100;

/// Beyond this many, packing attempts cost minutes on a large asset and have long stopped
/// finding anything.
const MAX_PACK_ATTEMPTS: u32 = 1000;

/// A batch file (`unfold run`): `[run]` settings, global stage sections (the same as a
/// single-asset config, defaults for every job) and `[[job]]` entries with per-job overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct BatchConfig {
    /// `[run]`.
    pub run: RunConfig,
    /// The jobs, each with its effective config (global sections with its overrides applied).
    pub jobs: Vec<JobConfig>,
}

/// `[run]` section of a batch file.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Output folder, relative to the working directory.
    pub output: PathBuf,
    /// Mesh format written: `obj`, `gltf` or `glb`.
    pub format: String,
    /// Write each asset's atlas layout as `<name>_atlas.png`.
    pub preview: bool,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            output: PathBuf::from("out"),
            format: "glb".into(),
            preview: true,
        }
    }
}

/// One `[[job]]`: inputs and the config they run with.
#[derive(Debug, Clone, PartialEq)]
pub struct JobConfig {
    /// Input paths or glob patterns, relative to the working directory.
    pub inputs: Vec<String>,
    /// Global sections with this job's overrides applied, validated.
    pub config: Config,
}

/// The raw file: stage sections kept as tables so jobs can override single keys. (No
/// `deny_unknown_fields` here: serde ignores it next to `flatten`. Unknown sections are caught
/// when the sections are parsed as a [`Config`], which denies them.)
#[derive(Deserialize)]
struct RawBatch {
    #[serde(default)]
    run: RunConfig,
    #[serde(default)]
    job: Vec<RawJob>,
    #[serde(flatten)]
    sections: toml::Table,
}

#[derive(Deserialize)]
struct RawJob {
    inputs: Vec<String>,
    #[serde(flatten)]
    sections: toml::Table,
}

impl BatchConfig {
    /// Reads and validates a batch file.
    pub fn load(path: &Path) -> Result<BatchConfig, ConfigError> {
        BatchConfig::parse(path, &read_text(path)?)
    }

    /// Parses and validates batch text; `path` is only used in messages.
    pub fn parse(path: &Path, text: &str) -> Result<BatchConfig, ConfigError> {
        let located = |e| located(path, text, e);
        let raw: RawBatch = toml::from_str(text).map_err(located)?;
        // The global sections on their own, parsed from the text so errors keep their line.
        let global: Config = toml::from_str(&strip_batch_keys(text)).map_err(located)?;
        global.validate(path)?;
        if !["obj", "gltf", "glb"].contains(&raw.run.format.as_str()) {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                key: "run.format".into(),
                message: format!(
                    "`{}`: expected \"obj\", \"gltf\" or \"glb\"",
                    raw.run.format
                ),
            });
        }
        if raw.job.is_empty() {
            return Err(ConfigError::Invalid {
                path: path.to_path_buf(),
                key: "job".into(),
                message: "no [[job]] entries: nothing to run".into(),
            });
        }
        let mut jobs = Vec::with_capacity(raw.job.len());
        for (i, job) in raw.job.into_iter().enumerate() {
            let mut merged = raw.sections.clone();
            for (section, over) in job.sections {
                let Some(over) = over.as_table() else {
                    return Err(ConfigError::Invalid {
                        path: path.to_path_buf(),
                        key: format!("job[{}].{section}", i + 1),
                        message: "expected a table of overrides".into(),
                    });
                };
                let base = merged
                    .entry(section.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()));
                if let Some(t) = base.as_table_mut() {
                    for (k, v) in over {
                        t.insert(k.clone(), v.clone());
                    }
                }
            }
            let config: Config =
                toml::Value::Table(merged)
                    .try_into()
                    .map_err(|e: toml::de::Error| ConfigError::Invalid {
                        path: path.to_path_buf(),
                        key: format!("job[{}]", i + 1),
                        message: e.message().trim().to_string(),
                    })?;
            config.validate(path).map_err(|e| match e {
                ConfigError::Invalid { path, key, message } => ConfigError::Invalid {
                    path,
                    key: format!("job[{}].{key}", i + 1),
                    message,
                },
                other => other,
            })?;
            if job.inputs.is_empty() {
                return Err(ConfigError::Invalid {
                    path: path.to_path_buf(),
                    key: format!("job[{}].inputs", i + 1),
                    message: "no inputs".into(),
                });
            }
            jobs.push(JobConfig {
                inputs: job.inputs,
                config,
            });
        }
        Ok(BatchConfig { run: raw.run, jobs })
    }
}

/// The batch text with `[run]` and `[[job]]` blanked out line for line (so line numbers of the
/// global sections stay true), for parsing the global sections as a [`Config`].
fn strip_batch_keys(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut skipping = false;
    for line in text.lines() {
        let t = line.trim_start();
        if t.starts_with('[') {
            let name = t
                .trim_start_matches('[')
                .split([']', '.'])
                .next()
                .unwrap_or("")
                .trim();
            skipping = name == "run" || name == "job";
        }
        if !skipping {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// A TOML error with its file, line and column.
fn located(path: &Path, text: &str, e: toml::de::Error) -> ConfigError {
    let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
    ConfigError::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message: e.message().trim().to_string(),
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        Config::parse(Path::new("c.toml"), text)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn unknown_key_names_file_line_and_key() {
        let e = err("[cleanup]\nweld_tolerance = 1e-6\nwled = true\n");
        assert!(e.starts_with("c.toml:3:1:"), "{e}");
        assert!(e.contains("wled"), "{e}");
    }

    #[test]
    fn wrong_type_and_unknown_section_are_errors() {
        let e = err("[cleanup]\nweld_tolerance = \"small\"\n");
        assert!(e.starts_with("c.toml:2:"), "{e}");
        let e = err("[segmentt]\n");
        assert!(e.contains("segmentt"), "{e}");
    }

    #[test]
    fn out_of_range_value_names_the_key() {
        let e = err("[cleanup]\nweld_tolerance = -1.0\n");
        assert!(e.contains("cleanup.weld_tolerance"), "{e}");
        for (section, key, bad) in [
            ("param", "max_chart_stretch", "0.5"),
            ("param", "max_chart_conformal", "0.99"),
            ("param", "max_chart_conformal_share", "-0.001"),
            ("param", "angle_area_weight", "1.5"),
            ("param", "sprawl_fill", "-0.1"),
            ("param", "sprawl_share", "2"),
            ("param", "max_chart_length", "-1"),
            ("param", "sprawl_pocket", "-0.5"),
            ("param", "absorb_share", "1.5"),
            ("segment", "max_angle", "0.0"),
            ("segment", "max_angle", "500.0"),
            ("segment", "max_angle", "nan"),
            ("segment", "crease_angle", "-1.0"),
            ("segment", "crease_angle", "181.0"),
            ("segment", "normal_weight", "-1.0"),
            ("segment", "roundness_weight", "inf"),
            ("segment", "seam_weight", "nan"),
            ("segment", "max_cost", "0.0"),
            ("segment", "max_cost", "-1.0"),
            ("segment", "max_cost", "nan"),
            ("segment", "lloyd_iterations", "101"),
            ("segment", "max_stretch", "0.5"),
            ("pack", "attempts", "1001"),
            ("pack", "halve_charts", "1001"),
        ] {
            let e = err(&format!("[{section}]\n{key} = {bad}\n"));
            assert!(
                e.contains(&format!("{section}.{key}")),
                "{key} = {bad}: {e}"
            );
        }
        // The limits' own ends are fine: a cone of 180°, no cost limit, no stretch limit.
        let ok =
            "[segment]\nmax_angle = 180.0\nmax_cost = inf\nmax_stretch = 0.0\nseam_weight = 0.0\n";
        assert!(Config::parse(Path::new("c.toml"), ok).is_ok());
        // 0 is "off" for both limits.
        let ok = "[param]\nmax_chart_stretch = 0.0\nmax_chart_conformal = 0.0\n";
        assert!(Config::parse(Path::new("c.toml"), ok).is_ok());
    }

    #[test]
    fn material_densities_parse_by_name_and_must_be_positive() {
        let ok = "[pack.material_density]\nVisor = 2.0\n\"Car Paint\" = 0.5\n";
        let cfg = Config::parse(Path::new("c.toml"), ok).unwrap();
        assert_eq!(cfg.pack.material_density.get("Visor"), Some(&2.0));
        assert_eq!(cfg.pack.material_density.get("Car Paint"), Some(&0.5));
        for bad in ["0.0", "-1.0", "nan", "inf"] {
            let e = err(&format!("[pack.material_density]\nVisor = {bad}\n"));
            assert!(e.contains("pack.material_density.Visor"), "{bad}: {e}");
        }
        let e = err("[pack]\nmaterial_density = { Visor = \"big\" }\n");
        assert!(e.contains("c.toml:2:"), "{e}");
    }

    #[test]
    fn the_low_distortion_preset_only_narrows_the_normal_cone() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/low-distortion.toml");
        let cfg = Config::load(&path).unwrap();
        assert_eq!(cfg.segment.max_angle, 60.0);
        let mut expected = Config::default();
        expected.segment.max_angle = 60.0;
        assert_eq!(cfg, expected);
    }

    #[test]
    fn the_dense_packing_preset_only_raises_the_halving_tries() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/dense-packing.toml");
        let cfg = Config::load(&path).unwrap();
        let mut expected = Config::default();
        assert!(cfg.pack.halve_charts > expected.pack.halve_charts);
        expected.pack.halve_charts = cfg.pack.halve_charts;
        assert_eq!(cfg, expected);
    }

    #[test]
    fn the_shipped_example_parses_and_matches_defaults() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/default.toml");
        let cfg = Config::load(&path).unwrap();
        assert_eq!(
            cfg,
            Config::default(),
            "configs/default.toml drifted from the defaults"
        );
    }
}
