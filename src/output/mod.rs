//! Output: the time series ([`series`]), particle frames ([`frames`]), checkpoints
//! ([`checkpoint`]), grading curves ([`grading`]), force distributions ([`forces`]), pictures
//! of packings ([`render`]) and line plots ([`plot`]). Whole files are written under a temporary
//! name and renamed into place.

pub mod checkpoint;
pub mod forces;
pub mod frames;
pub mod grading;
pub mod plot;
pub mod render;
pub mod series;

use std::io::Write;
use std::path::Path;

/// Writes `path` atomically: to `path.tmp` first, then renamed, so a reader (or an interrupted
/// run) never sees half a file.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> std::io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    {
        let mut f = std::io::BufWriter::new(std::fs::File::create(&tmp)?);
        write(&mut f)?;
        f.flush()?;
        f.into_inner().map_err(|e| e.into_error())?.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}
