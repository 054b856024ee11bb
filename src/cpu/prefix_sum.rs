//! Exclusive prefix sum (CPU twin of the multi-pass scan kernel).

/// out[k] = Σ_{m<k} counts[m], with the total appended (so `out.len() == counts.len() + 1`).
pub fn prefix_sum(counts: &[u32]) -> Vec<u32> {
    let mut out = Vec::with_capacity(counts.len() + 1);
    let mut sum = 0u32;
    out.push(0);
    for &c in counts {
        sum += c;
        out.push(sum);
    }
    out
}
