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
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Config::parse(path, &text)
    }

    /// Parses and validates config text; `path` is only used in messages.
    pub fn parse(path: &Path, text: &str) -> Result<Config, ConfigError> {
        let cfg: Config = toml::from_str(text).map_err(|e| {
            let (line, column) = e.span().map_or((1, 1), |s| line_col(text, s.start));
            ConfigError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message: e.message().trim().to_string(),
            }
        })?;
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
        let s = self.param.max_chart_stretch;
        if !s.is_finite() || (s != 0.0 && s < 1.0) {
            return Err(invalid(
                "param.max_chart_stretch",
                "must be 0 (off) or at least 1 (Sander stretch is never below 1)",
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
        if self.pack.max_atlases == 0 {
            return Err(invalid("pack.max_atlases", "must be at least 1"));
        }
        Ok(())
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
