//! The output directory of one run. A run holds an exclusive lock on it for its lifetime (the
//! file `.sable.lock`, which stays), so a second run into it is refused at once. A fresh run
//! refuses a directory that holds anything, unless asked to clear it (`--overwrite`), and then
//! removes exactly the files sable writes; a resumed run keeps its own output and cuts it back
//! to the checkpoint's step itself (`SeriesWriter::resume`, [`OutputDir::cut_frames`]).

use super::TEMPORARY_PREFIX;
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

/// The lock file's name.
pub const LOCK: &str = ".sable.lock";

/// The files sable writes at the top of an output directory (frames go in `frames/`).
const TOP_LEVEL: [&str; 8] = [
    "series.csv",
    "checkpoint.bin",
    "forces.csv",
    "forces.png",
    "grading.csv",
    "grading_summary.csv",
    "grading.png",
    super::frames::COLLECTION,
];

/// How a run takes its directory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Claim {
    /// A new run: the directory must be empty or absent.
    Fresh,
    /// A new run that first removes sable's files from the directory (other files stay).
    Overwrite,
    /// A resumed run: the directory holds this run's output (or nothing).
    Resume,
}

#[derive(Debug, thiserror::Error)]
pub enum DirError {
    #[error("{path}: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("{0}: another sable run holds this output directory (lock {LOCK}); wait for it to end or choose another --out")]
    Held(String),
    #[error(
        "{path} already holds {found}: choose another --out, continue that run with --resume {path}/checkpoint.bin, \
         or clear sable's files from it with --overwrite"
    )]
    Occupied { path: String, found: String },
}

/// A run's output directory, locked until it is dropped.
#[derive(Debug)]
pub struct OutputDir {
    path: PathBuf,
    _lock: File,
}

/// The index of a frame file `NNNNNN.vtu`, `NNNNNN.csv`, `NNNNNN_contacts.vtu` or
/// `NNNNNN_contacts.csv`.
pub fn frame_index(name: &str) -> Option<u64> {
    let digits = name.bytes().take_while(u8::is_ascii_digit).count();
    let rest = &name[digits..];
    (digits >= 6 && [".vtu", ".csv", "_contacts.vtu", "_contacts.csv"].contains(&rest)).then(|| name[..digits].parse().ok()).flatten()
}

fn is_temporary(name: &str) -> bool {
    name.starts_with(TEMPORARY_PREFIX) && name.ends_with(".tmp")
}

impl OutputDir {
    /// Creates (if need be) and locks `path`, removes temporary files a killed run left, and
    /// checks or clears its contents as `claim` says.
    pub fn claim(path: &Path, claim: Claim) -> Result<Self, DirError> {
        let io = |p: &Path| {
            let path = p.display().to_string();
            move |source| DirError::Io { path, source }
        };
        std::fs::create_dir_all(path).map_err(io(path))?;
        let lock_path = path.join(LOCK);
        let lock = OpenOptions::new().create(true).truncate(false).write(true).open(&lock_path).map_err(io(&lock_path))?;
        match lock.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => return Err(DirError::Held(path.display().to_string())),
            Err(TryLockError::Error(e)) => return Err(io(&lock_path)(e)),
        }
        let frames = path.join("frames");
        // What is there, besides the lock and the frames folder itself: sable's files and others.
        let (mut ours, mut others) = (vec![], vec![]);
        for (dir, top) in [(path, true), (frames.as_path(), false)] {
            let entries = match std::fs::read_dir(dir) {
                Ok(e) => e,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound && !top => continue,
                Err(e) => return Err(io(dir)(e)),
            };
            for entry in entries {
                let entry = entry.map_err(io(dir))?;
                let name = entry.file_name().to_string_lossy().into_owned();
                let is_file = entry.file_type().map_err(io(dir))?.is_file();
                if top && (name == LOCK || (name == "frames" && !is_file)) {
                    continue;
                }
                if is_file && is_temporary(&name) {
                    // A temporary file is only ever open in the run holding the lock: this one's
                    // writer was killed.
                    std::fs::remove_file(entry.path()).map_err(io(&entry.path()))?;
                } else if is_file && (if top { TOP_LEVEL.contains(&name.as_str()) } else { frame_index(&name).is_some() }) {
                    ours.push(entry.path());
                } else {
                    others.push(entry.path());
                }
            }
        }
        match claim {
            Claim::Fresh if !(ours.is_empty() && others.is_empty()) => {
                let mut found: Vec<String> = ours.iter().chain(&others).take(3).map(|p| p.display().to_string()).collect();
                let more = ours.len() + others.len() - found.len();
                if more > 0 {
                    found.push(format!("{more} more"));
                }
                return Err(DirError::Occupied { path: path.display().to_string(), found: found.join(", ") });
            }
            Claim::Overwrite => {
                for p in &ours {
                    std::fs::remove_file(p).map_err(io(p))?;
                }
            }
            _ => {}
        }
        std::fs::create_dir_all(&frames).map_err(io(&frames))?;
        Ok(Self { path: path.to_path_buf(), _lock: lock })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    pub fn frames(&self) -> PathBuf {
        self.path.join("frames")
    }

    /// Removes the frames numbered `first` and above: a resumed run writes them again.
    pub fn cut_frames(&self, first: u64) -> std::io::Result<()> {
        for entry in std::fs::read_dir(self.frames())? {
            let entry = entry?;
            if frame_index(&entry.file_name().to_string_lossy()).is_some_and(|k| k >= first) {
                std::fs::remove_file(entry.path())?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names() {
        assert_eq!(frame_index("000012.vtu"), Some(12));
        assert_eq!(frame_index("1234567_contacts.vtu"), Some(1234567));
        assert_eq!(frame_index("000003_contacts.csv"), Some(3));
        assert_eq!(frame_index("000012.csv"), Some(12));
        assert_eq!(frame_index("00012.vtu"), None);
        assert_eq!(frame_index("000012.vtu.bak"), None);
        assert_eq!(frame_index("notes.txt"), None);
    }

    #[test]
    fn a_second_claim_is_refused_while_the_first_holds() {
        let dir = tempfile::tempdir().unwrap();
        let a = OutputDir::claim(dir.path(), Claim::Fresh).unwrap();
        assert!(matches!(OutputDir::claim(dir.path(), Claim::Resume), Err(DirError::Held(_))));
        drop(a);
        OutputDir::claim(dir.path(), Claim::Resume).unwrap();
    }

    #[test]
    fn overwrite_removes_exactly_sables_files() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path();
        std::fs::create_dir_all(p.join("frames")).unwrap();
        for f in ["series.csv", "grading.png", "notes.txt", "frames/000003.vtu", "frames/000003_contacts.vtu", "frames/mine.vtu", ".sable-x1.tmp"] {
            std::fs::write(p.join(f), "x").unwrap();
        }
        let refused = OutputDir::claim(p, Claim::Fresh).unwrap_err().to_string();
        assert!(refused.contains("already holds") && refused.contains("--overwrite"), "{refused}");
        assert!(!p.join(".sable-x1.tmp").exists(), "a killed run's temporary file is removed");
        drop(OutputDir::claim(p, Claim::Overwrite).unwrap());
        let left: Vec<bool> = ["series.csv", "grading.png", "notes.txt", "frames/000003.vtu", "frames/000003_contacts.vtu", "frames/mine.vtu"]
            .iter()
            .map(|f| p.join(f).exists())
            .collect();
        assert_eq!(left, [false, false, true, false, false, true]);
    }
}
