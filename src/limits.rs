//! What sable refuses before it allocates or starts: particle counts beyond the machine's memory
//! or the 32-bit ids, step counts beyond [`MAX_STEPS`], images beyond [`MAX_IMAGE_PIXELS`].

use crate::math::Dim;
use crate::state::Particles;

/// The most steps a run may plan (about 1.1·10¹²): a week at 2·10⁶ steps a second, and far
/// inside f64's exact integers, so step × δt stays exact in the step count.
pub const MAX_STEPS: u64 = 1 << 40;

/// The largest picture `sable render` draws, in pixels (3 bytes each).
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;

/// The machine's physical memory in bytes (Linux: `MemTotal` of /proc/meminfo), if known.
pub fn machine_memory() -> Option<u64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let kib: u64 = info.lines().find_map(|l| l.strip_prefix("MemTotal:"))?.trim().strip_suffix("kB")?.trim().parse().ok()?;
    Some(kib * 1024)
}

/// The memory a run of `n` particles needs on the CPU path, bytes: the state, twice (the scene's
/// copy and the engine's), and a neighbour list with its springs of 12 (2D) or 24 (3D) partners a
/// particle, twice a dense packing's coordination.
pub fn run_memory<D: Dim>(n: u64) -> u64 {
    let slots = if D::DIM == 2 { 12 } else { 24 };
    n.saturating_mul(2 * Particles::<D>::bytes_per_particle() as u64 + slots * (4 + 8 + 8 * D::DIM as u64))
}

/// Whether `n` particles can be run here: ids fit in 32 bits and [`run_memory`] in the machine's
/// memory; else what is wrong, with the estimate.
pub fn check_particles<D: Dim>(n: u64) -> Result<(), String> {
    if n >= u32::MAX as u64 {
        return Err(format!("{n} particles: sable numbers particles with 32 bits, at most {}", u32::MAX - 1));
    }
    let need = run_memory::<D>(n);
    match machine_memory() {
        Some(have) if need > have => Err(format!(
            "{n} particles need about {:.1} GiB, more than this machine's {:.1} GiB",
            need as f64 / (1u64 << 30) as f64,
            have as f64 / (1u64 << 30) as f64
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::D3;

    #[test]
    fn counts_beyond_memory_or_ids_are_refused() {
        assert!(machine_memory().is_some_and(|m| m > 1 << 20), "/proc/meminfo read");
        assert!(check_particles::<D3>(1000).is_ok());
        let e = check_particles::<D3>(4_300_000_000).unwrap_err();
        assert!(e.contains("32 bits"), "{e}");
        let e = check_particles::<D3>(3_000_000_000).unwrap_err();
        assert!(e.contains("GiB, more than this machine's"), "{e}");
    }
}
