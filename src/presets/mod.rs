//! Looks as RON presets: the shipped ones (embedded, so the app runs from anywhere), loading into the
//! current look without touching it on error, and saving through a temporary file and a rename.

use std::path::{Path, PathBuf};

use crate::fiber::{FiberFileError, FiberParams};

/// The shipped looks, embedded: (name, RON text).
pub const SHIPPED: [(&str, &str); 9] = [
    ("blond", include_str!("../../assets/presets/blond.fiber.ron")),
    ("brown", include_str!("../../assets/presets/brown.fiber.ron")),
    ("black", include_str!("../../assets/presets/black.fiber.ron")),
    ("platinum", include_str!("../../assets/presets/platinum.fiber.ron")),
    ("white", include_str!("../../assets/presets/white.fiber.ron")),
    ("paper_a1", include_str!("../../assets/presets/paper_a1.fiber.ron")),
    ("paper_a2", include_str!("../../assets/presets/paper_a2.fiber.ron")),
    ("paper_a3", include_str!("../../assets/presets/paper_a3.fiber.ron")),
    ("paper_a4", include_str!("../../assets/presets/paper_a4.fiber.ron")),
];

/// A shipped look by name.
pub fn shipped(name: &str) -> Option<FiberParams> {
    SHIPPED
        .iter()
        .find(|(n, _)| *n == name)
        .and_then(|(n, text)| FiberParams::from_ron(text, Path::new(&format!("{n}.fiber.ron"))).ok())
}

/// Loads a preset into `current`; on any error `current` is left exactly as it was.
pub fn load_into(path: &Path, current: &mut FiberParams) -> Result<(), FiberFileError> {
    *current = FiberParams::load(path)?;
    Ok(())
}

/// Saves a look (validated first) through `<path>.tmp` and a rename, so a failure never leaves a half file
/// and never replaces a good one with garbage.
pub fn save(path: &Path, look: &FiberParams) -> Result<(), FiberFileError> {
    let invalid = |error| FiberFileError::Invalid {
        path: path.to_owned(),
        error,
    };
    look.validate().map_err(invalid)?;
    write_atomically(path, look.to_ron().as_bytes()).map_err(|source| FiberFileError::Io {
        path: path.to_owned(),
        source,
    })
}

/// Writes `bytes` to `<path>.tmp`, then renames it over `path`: a failed write never leaves a half file,
/// never replaces a good one, and leaves no temporary file behind.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() && tmp.is_file() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_preset_parses() {
        for (name, _) in SHIPPED {
            assert!(shipped(name).is_some(), "{name}");
        }
    }

    /// A write that fails (the temporary path is taken by a folder) or a rename that fails (the target is a
    /// non-empty folder) gives an error, leaves the old bytes as they were and no temporary file.
    #[test]
    fn failed_saves_keep_the_old_file_and_leave_no_temporary() {
        let dir = std::env::temp_dir().join(format!("hair-lookdev-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let look = shipped("blond").unwrap();
        let path = dir.join("keep.fiber.ron");
        std::fs::write(&path, b"old bytes").unwrap();
        std::fs::create_dir_all(dir.join("keep.fiber.ron.tmp/x")).unwrap();
        assert!(save(&path, &look).is_err(), "write into a folder");
        assert_eq!(std::fs::read(&path).unwrap(), b"old bytes");
        std::fs::remove_dir_all(dir.join("keep.fiber.ron.tmp")).unwrap();
        let folder = dir.join("folder.fiber.ron");
        std::fs::create_dir_all(folder.join("inside")).unwrap();
        let e = save(&folder, &look).unwrap_err().to_string();
        assert!(e.contains("folder.fiber.ron"), "{e}");
        assert!(folder.join("inside").is_dir(), "the target is untouched");
        assert!(!dir.join("folder.fiber.ron.tmp").exists(), "no temporary left behind");
    }

    #[test]
    fn round_trip_and_bad_presets_change_nothing() {
        let dir = std::env::temp_dir().join(format!("hair-lookdev-presets-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("mine.fiber.ron");
        let look = shipped("brown").unwrap();
        save(&path, &look).unwrap();
        let mut loaded = FiberParams::default();
        load_into(&path, &mut loaded).unwrap();
        assert_eq!(loaded, look);
        // A NaN in a preset: an error naming the field, and the current look untouched.
        let bad = dir.join("bad.fiber.ron");
        std::fs::write(&bad, look.to_ron().replace("beta_m: 0.3", "beta_m: NaN")).unwrap();
        let before = loaded.clone();
        let e = load_into(&bad, &mut loaded).unwrap_err().to_string();
        assert!(e.contains("model.beta_m") && e.contains("bad.fiber.ron"), "{e}");
        assert_eq!(loaded, before);
        // Saving an invalid look fails and leaves the good file as it was.
        let mut invalid = look.clone();
        invalid.d_b = f32::NAN;
        assert!(save(&path, &invalid).is_err());
        let mut again = FiberParams::default();
        load_into(&path, &mut again).unwrap();
        assert_eq!(again, look);
    }
}
