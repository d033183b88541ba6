//! File-system helpers shared by every writer: atomic replacement and relative references.

use std::io::Write;
use std::path::{Component, Path, PathBuf};

/// Writes `bytes` to a temporary file beside `path`, flushes it to disk, and renames it over
/// `path`. A crash or Ctrl-C leaves either the old file or the new one, never a torn one; the
/// temporary name carries the process id so parallel writers in one folder do not collide.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// `target` expressed relative to the folder `from_dir`, when both can be made absolute;
/// otherwise `target` as given. Used to keep texture and material-library references valid when
/// an output is written to a different folder than its source.
pub fn relative_to(target: &Path, from_dir: &Path) -> PathBuf {
    let (Ok(t), Ok(f)) = (absolute_clean(target), absolute_clean(from_dir)) else {
        return target.to_path_buf();
    };
    let tc: Vec<Component> = t.components().collect();
    let fc: Vec<Component> = f.components().collect();
    let common = tc.iter().zip(&fc).take_while(|(a, b)| a == b).count();
    if common == 0 {
        return t;
    }
    let mut rel = PathBuf::new();
    for _ in common..fc.len() {
        rel.push("..");
    }
    for c in &tc[common..] {
        rel.push(c.as_os_str());
    }
    rel
}

/// An absolute path with `.` and `..` resolved lexically (the target need not exist yet).
fn absolute_clean(p: &Path) -> std::io::Result<PathBuf> {
    let abs = std::path::absolute(p)?;
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::ParentDir => {
                out.pop();
            }
            Component::CurDir => {}
            other => out.push(other.as_os_str()),
        }
    }
    Ok(out)
}

/// A relative reference as it should appear inside a file: forward slashes on every platform.
pub fn as_uri_path(p: &Path) -> String {
    p.components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_walk_up_and_down() {
        assert_eq!(
            relative_to(Path::new("/a/b/tex.png"), Path::new("/a/c/d")),
            PathBuf::from("../../b/tex.png")
        );
        assert_eq!(
            relative_to(Path::new("/a/b/tex.png"), Path::new("/a/b")),
            PathBuf::from("tex.png")
        );
    }

    #[test]
    fn atomic_write_replaces_and_leaves_no_temp() {
        let dir = std::env::temp_dir().join(format!("unfold-fsutil-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.txt");
        write_atomically(&p, b"one").unwrap();
        write_atomically(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(&dir).unwrap().collect();
        assert_eq!(names.len(), 1, "temporary file left behind");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
