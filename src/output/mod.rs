//! Output: the time series ([`series`]), particle frames ([`frames`]), checkpoints
//! ([`checkpoint`]), grading curves ([`grading`]), force distributions ([`forces`]), pictures
//! of packings ([`render`]) and line plots ([`plot`]), into an output directory one run holds
//! ([`directory`]). Whole files are written under a temporary name and renamed into place.

pub mod checkpoint;
pub mod directory;
pub mod forces;
pub mod frames;
pub mod grading;
pub mod plot;
pub mod render;
pub mod series;
pub mod vtk;

use std::io::Write;
use std::path::Path;

/// The prefix of sable's temporary files. Each has a unique name (`tempfile`) beside its target
/// and is removed on every exit path that unwinds; one left by a killed run is removed when the
/// next run takes the directory ([`directory::OutputDir`]).
pub const TEMPORARY_PREFIX: &str = ".sable-";

/// Writes `path` atomically: to a uniquely named temporary file beside it first, synced, then
/// renamed over `path`, so a reader (or an interrupted run) never sees half a file and concurrent
/// writers never share one. On an error the temporary file is removed and `path` is as it was.
pub fn write_atomic(path: &Path, write: impl FnOnce(&mut dyn Write) -> std::io::Result<()>) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut builder = tempfile::Builder::new();
    builder.prefix(TEMPORARY_PREFIX).suffix(".tmp");
    // The permissions any new file gets (the umask applies), not tempfile's private 0600.
    #[cfg(unix)]
    builder.permissions(std::os::unix::fs::PermissionsExt::from_mode(0o666));
    let tmp = builder.tempfile_in(dir)?;
    let mut f = std::io::BufWriter::new(tmp);
    write(&mut f)?;
    f.flush()?;
    let tmp = f.into_inner().map_err(|e| e.into_error())?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map(drop).map_err(|e| e.error)
}

/// Writes an 8-bit RGB image as a PNG at `path`, atomically.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> std::io::Result<()> {
    write_atomic(path, |w| {
        let mut e = png::Encoder::new(w, width, height);
        e.set_color(png::ColorType::Rgb);
        e.set_depth(png::BitDepth::Eight);
        e.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        let mut writer = e.write_header().map_err(std::io::Error::other)?;
        writer.write_image_data(rgb).map_err(std::io::Error::other)?;
        writer.finish().map_err(std::io::Error::other)
    })
}
