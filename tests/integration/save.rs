//! Interrupted saves: a save that fails half-way must leave the previous project file
//! byte-identical and loadable, leave no temporary file behind, and keep exactly one backup
//! (`<name>.bak`, the version before the last successful save).

use std::io::Write as _;
use std::path::{Path, PathBuf};

use voxarm::engine::fsutil::{self, FsError};
use voxarm::engine::project::{Project, ProjectCamera};

/// A fresh, empty folder for one test.
fn folder(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("save")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn project(name: &str) -> Project {
    let camera: ProjectCamera = serde_json::from_str(
        r#"{"name": "front", "image_size_px": [640, 480],
            "correspondences": [{"point": "corner_000", "pixel_px": [312.5, 288.25]}]}"#,
    )
    .unwrap();
    Project::new(name, vec![camera])
}

/// Names of the files in `dir`, sorted.
fn listing(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_fill_that_fails_half_way_leaves_the_old_project_and_its_backup() {
    let dir = folder("half_way");
    let path = dir.join("project.json");
    let first = project("first");
    let second = project("second");
    first.save(&path).unwrap();
    second.save(&path).unwrap();
    let before = std::fs::read(&path).unwrap();
    let backup_before = std::fs::read(fsutil::backup_path(&path)).unwrap();
    assert_eq!(backup_before, first.to_json().as_bytes());

    let third = project("third").to_json();
    let half = &third.as_bytes()[..third.len() / 2];
    let result = fsutil::write_atomic_with(&path, |file| {
        file.write_all(half)?;
        Err(std::io::Error::other("disk full"))
    });
    let Err(FsError::Write { path: named, io }) = result else {
        panic!("a failing fill must give FsError::Write, got {result:?}");
    };
    assert_eq!(named, path);
    assert_eq!(io.to_string(), "disk full");

    assert_eq!(std::fs::read(&path).unwrap(), before, "the project changed");
    assert_eq!(Project::load(&path).unwrap(), second);
    assert_eq!(
        std::fs::read(fsutil::backup_path(&path)).unwrap(),
        backup_before,
        "a failed save must not touch the backup"
    );
    assert_eq!(listing(&dir), ["project.json", "project.json.bak"]);
}

#[test]
fn saving_into_a_missing_folder_fails_with_a_message_and_writes_nothing() {
    let dir = folder("missing_folder");
    let path = dir.join("not/there/project.json");
    let err = project("p").save(&path).unwrap_err();
    let message = err.to_string();
    assert!(message.contains("not/there/project.json"), "{message}");
    assert!(
        message.contains("check that the folder exists and is writable"),
        "{message}"
    );
    assert!(listing(&dir).is_empty(), "{:?}", listing(&dir));
}

#[test]
fn a_save_whose_last_step_fails_leaves_no_temp_file() {
    // The target is a folder: creating and filling the temporary file works, the backup
    // copy (then the rename) cannot, even for root, whom a read-only folder does not stop.
    let dir = folder("last_step");
    let path = dir.join("project.json");
    std::fs::create_dir(&path).unwrap();
    let err = project("p").save(&path).unwrap_err();
    assert!(err.to_string().contains("project.json"), "{err}");
    assert!(path.is_dir(), "the folder in the way was replaced");
    assert_eq!(listing(&dir), ["project.json"]);
}

#[test]
fn a_folder_that_refuses_the_temporary_file_keeps_the_old_project() {
    // A read-only folder refuses the temporary file, but not to root (CI runs as root): a
    // folder standing where the temporary file goes refuses it to everyone, and the save
    // must fail the same way, the old project kept whole.
    let dir = folder("refused_temp");
    let path = dir.join("project.json");
    let old = project("old");
    old.save(&path).unwrap();
    let before = std::fs::read(&path).unwrap();
    let blocker = dir.join(format!(".project.json.{}.tmp", std::process::id()));
    std::fs::create_dir(&blocker).unwrap();
    let err = project("new").save(&path).unwrap_err();
    assert!(err.to_string().contains("project.json"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
    assert_eq!(Project::load(&path).unwrap(), old);
    assert!(blocker.is_dir(), "what stood in the way is left alone");
    std::fs::remove_dir(&blocker).unwrap();
    let mut left = listing(&dir);
    left.retain(|n| !n.ends_with(".bak"));
    assert_eq!(left, ["project.json"], "nothing else written");
}

#[test]
fn project_save_keeps_exactly_one_backup_of_the_previous_version() {
    let dir = folder("one_backup");
    let path = dir.join("project.json");
    let versions: Vec<Project> = (0..4).map(|i| project(&format!("v{i}"))).collect();
    for (i, version) in versions.iter().enumerate() {
        version.save(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), version.to_json().as_bytes());
        assert_eq!(&Project::load(&path).unwrap(), version);
        if i == 0 {
            assert_eq!(listing(&dir), ["project.json"]);
        } else {
            assert_eq!(listing(&dir), ["project.json", "project.json.bak"]);
            let backup = Project::load(&fsutil::backup_path(&path)).unwrap();
            assert_eq!(backup, versions[i - 1]);
        }
    }
}
