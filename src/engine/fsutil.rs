//! File helpers: atomic saves that never leave a broken file behind.
//!
//! [`write_atomic`] writes to a temporary file beside the target, flushes it to disk, keeps
//! the previous version as `<name>.bak`, then renames the temporary file over the target.
//! A crash at any moment leaves either the old file or the new one, never half of one.
//! [`relative_path`] is how a project stores a path next to it.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, thiserror::Error)]
pub enum FsError {
    #[error("cannot write {path}: {io}; check that the folder exists and is writable")]
    Write { path: PathBuf, io: std::io::Error },
    #[error("cannot read {path}: {io}; check the path")]
    Read { path: PathBuf, io: std::io::Error },
}

/// The backup path kept by [`write_atomic`]: `project.json` -> `project.json.bak`.
pub fn backup_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".bak");
    path.with_file_name(name)
}

/// Writes `bytes` to `path` atomically (temp file + rename), keeping one backup.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), FsError> {
    write_atomic_with(path, |file| file.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by `fill` (which may fail half-way:
/// then the target is untouched and the temporary file is removed).
pub fn write_atomic_with(
    path: &Path,
    fill: impl FnOnce(&mut fs::File) -> std::io::Result<()>,
) -> Result<(), FsError> {
    let err = |io| FsError::Write {
        path: path.to_path_buf(),
        io,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(path.file_name().unwrap_or_default());
    tmp_name.push(format!(".{}.tmp", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut file = fs::File::create(&tmp)?;
        fill(&mut file)?;
        file.sync_all()?;
        drop(file);
        if path.exists() {
            fs::copy(path, backup_path(path))?;
        }
        fs::rename(&tmp, path)?;
        // Make the rename itself durable where the platform allows it.
        if let Ok(d) = fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result.map_err(err)
}

/// The path from the folder `from_dir` to `to`, both absolute and canonical (no `.`, `..` or
/// symbolic links; `..` then means the real parent), going up with `..` as far as needed:
/// from `/a/b` to `/a/c/x.png` is `../c/x.png`. `None` when they share no root (another
/// drive on Windows) or one is relative.
pub fn relative_path(from_dir: &Path, to: &Path) -> Option<PathBuf> {
    use std::path::Component;
    if !from_dir.is_absolute() || !to.is_absolute() {
        return None;
    }
    let from: Vec<Component> = from_dir.components().collect();
    let target: Vec<Component> = to.components().collect();
    let root = from
        .iter()
        .take_while(|c| matches!(c, Component::Prefix(_) | Component::RootDir))
        .count();
    let common = from.iter().zip(&target).take_while(|(a, b)| a == b).count();
    if common < root {
        return None;
    }
    let mut out = PathBuf::new();
    for _ in common..from.len() {
        out.push("..");
    }
    for c in &target[common..] {
        out.push(c.as_os_str());
    }
    Some(out)
}

/// Reads a file to a string with an error that names it.
pub fn read_to_string(path: &Path) -> Result<String, FsError> {
    fs::read_to_string(path).map_err(|io| FsError::Read {
        path: path.to_path_buf(),
        io,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_paths_go_up_as_far_as_needed() {
        let rel = |a: &str, b: &str| relative_path(Path::new(a), Path::new(b));
        assert_eq!(
            rel("/a/b", "/a/b/img/x.png"),
            Some(PathBuf::from("img/x.png"))
        );
        assert_eq!(rel("/a/b", "/a/c/x.png"), Some(PathBuf::from("../c/x.png")));
        assert_eq!(
            rel("/a/b/c", "/x.png"),
            Some(PathBuf::from("../../../x.png"))
        );
        assert_eq!(rel("/a/b", "/a/b"), Some(PathBuf::new()));
        assert_eq!(rel("a/b", "/a/x.png"), None);
    }

    #[test]
    fn a_failing_write_leaves_the_old_file_and_no_temp() {
        let dir = std::env::temp_dir().join(format!("voxarm-fsutil-{}", std::process::id()));
        fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.json");
        write_atomic(&path, b"old").unwrap();
        let failed = write_atomic_with(&path, |f| {
            f.write_all(b"half")?;
            Err(std::io::Error::other("disk full"))
        });
        assert!(failed.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        let leftovers: Vec<_> = fs::read_dir(&dir)
            .unwrap()
            .filter_map(Result::ok)
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty());
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(fs::read(backup_path(&path)).unwrap(), b"old");
        fs::remove_dir_all(&dir).unwrap();
    }
}
