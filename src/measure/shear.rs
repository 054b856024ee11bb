//! The peak and the steady state of a triaxial (2D: biaxial) test, from its series (seed:
//! "Constitutive framework": the internal angle of friction φ, the dilation angle ψ, the steady
//! state φ*, ψ* = 0). φ = asin(sin φ) of each row; sin ψ = −(dε_v/dε₁)/(2 − dε_v/dε₁) (2D: the
//! Mohr circle of the strain increments, −(dε₁ + dε₃)/(dε₁ − dε₃); 3D axisymmetric: Bolton's),
//! with dε_v/dε₁ the slope of a least-squares line over a window of rows. The
//! steady state is the last third of the test's ε_q; it is reached where the running mean of
//! sin φ over five rows enters the band of twice the steady state's spread and stays in it, and
//! it holds when the two halves of that third differ in mean sin φ by less than its spread.

/// What a test reports (angles in degrees).
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    pub phi_peak: f64,
    pub eps_q_peak: f64,
    pub psi_peak: f64,
    pub phi_steady: f64,
    /// The spread (standard deviation) of φ over the steady state's rows.
    pub phi_steady_spread: f64,
    /// ε_q where the steady state is reached.
    pub eps_q_steady: f64,
    pub psi_end: f64,
    /// The last third is steady (its two halves agree within the spread).
    pub steady: bool,
    pub eps_q_end: f64,
}

fn degrees(sin: f64) -> f64 {
    sin.clamp(-1.0, 1.0).asin().to_degrees()
}

/// The least-squares slope of y against x, NaN with fewer than two distinct x.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    if sxx > 0.0 { sxy / sxx } else { f64::NAN }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

fn spread(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt()
}

/// The summary of rows (ε₁, ε₃, ε_v, sin φ) in the order of the test, ε_q = ε₁ − ε₃ growing;
/// none with fewer than 12 rows or no strain.
pub fn summarize(eps_1: &[f64], eps_3: &[f64], eps_v: &[f64], sin_phi: &[f64]) -> Option<Summary> {
    let n = eps_1.len();
    let q: Vec<f64> = eps_1.iter().zip(eps_3).map(|(a, b)| a - b).collect();
    if n < 12 || !(q[n - 1] > q[0]) {
        return None;
    }
    let range = q[n - 1] - q[0];
    // ψ over some rows.
    let psi = |rows: &[usize]| {
        let a = slope(&rows.iter().map(|&k| eps_1[k]).collect::<Vec<_>>(), &rows.iter().map(|&k| eps_v[k]).collect::<Vec<_>>());
        degrees(-a / (2.0 - a))
    };
    let peak = (0..n).max_by(|&a, &b| sin_phi[a].total_cmp(&sin_phi[b]))?;
    let near_peak: Vec<usize> = (0..n).filter(|&k| (q[k] - q[peak]).abs() <= 0.05 * range).collect();
    let near_peak = if near_peak.len() >= 3 { near_peak } else { (peak.saturating_sub(1)..(peak + 2).min(n)).collect() };
    let last: Vec<usize> = (0..n).filter(|&k| q[k] >= q[0] + 2.0 * range / 3.0).collect();
    let values: Vec<f64> = last.iter().map(|&k| sin_phi[k]).collect();
    let (m, s) = (mean(&values), spread(&values));
    let (first, second) = values.split_at(values.len() / 2);
    let steady = !first.is_empty() && (mean(first) - mean(second)).abs() < s;
    // The running mean over five rows, from the peak on: where it enters the band for good.
    let running: Vec<f64> = (0..n).map(|k| mean(&sin_phi[k.saturating_sub(2)..(k + 3).min(n)])).collect();
    let reached = (peak..n).rev().take_while(|&k| (running[k] - m).abs() <= 2.0 * s).last().unwrap_or(n - 1);
    let phi: Vec<f64> = values.iter().map(|&x| degrees(x)).collect();
    Some(Summary {
        phi_peak: degrees(sin_phi[peak]),
        eps_q_peak: q[peak],
        psi_peak: psi(&near_peak),
        phi_steady: degrees(m),
        phi_steady_spread: spread(&phi),
        eps_q_steady: q[reached],
        psi_end: psi(&last),
        steady,
        eps_q_end: q[n - 1],
    })
}

/// The rows of a summary as `quantity,value` CSV lines (after a header).
pub fn csv(s: &Summary) -> String {
    let rows = [
        ("phi_peak_deg", s.phi_peak),
        ("eps_q_peak", s.eps_q_peak),
        ("psi_peak_deg", s.psi_peak),
        ("phi_steady_deg", s.phi_steady),
        ("phi_steady_spread_deg", s.phi_steady_spread),
        ("eps_q_steady", s.eps_q_steady),
        ("psi_end_deg", s.psi_end),
        ("steady", if s.steady { 1.0 } else { 0.0 }),
        ("eps_q_end", s.eps_q_end),
    ];
    let mut out = String::from("quantity,value\n");
    for (name, value) in rows {
        out += &format!("{name},{value}\n");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A made-up test: sin φ rises to 0.6 at ε_q = 0.05, then relaxes to 0.4, with a ±0.005
    /// ripple; the volume dilates at sin ψ = 0.3 up to ε_q = 0.2 and stays constant from there.
    #[test]
    fn the_peak_and_the_steady_state_of_a_made_up_test() {
        let q: Vec<f64> = (0..=300).map(|k| k as f64 * 0.001).collect();
        let ripple = |k: usize| 0.005 * (1.7 * k as f64).sin();
        let sin_phi: Vec<f64> =
            q.iter().enumerate().map(|(k, &e)| ripple(k) + if e <= 0.05 { 0.6 * e / 0.05 } else { 0.4 + 0.2 * (-(e - 0.05) / 0.02).exp() }).collect();
        // ε₁ + ε₃ = −0.3 ε_q up to 0.2, then constant.
        let sum: Vec<f64> = q.iter().map(|&e| -0.3 * e.min(0.2)).collect();
        let eps_1: Vec<f64> = q.iter().zip(&sum).map(|(a, b)| 0.5 * (a + b)).collect();
        let eps_3: Vec<f64> = q.iter().zip(&sum).map(|(a, b)| 0.5 * (b - a)).collect();
        let s = summarize(&eps_1, &eps_3, &sum, &sin_phi).unwrap();
        assert!((s.phi_peak - 0.6f64.asin().to_degrees()).abs() < 0.5 && (s.eps_q_peak - 0.05).abs() < 0.004, "{s:?}");
        assert!((s.psi_peak - 0.3f64.asin().to_degrees()).abs() < 1e-9, "ψ at the peak {}", s.psi_peak);
        assert!(s.psi_end.abs() < 1e-9, "ψ* = 0: {}", s.psi_end);
        assert!((s.phi_steady - 0.4f64.asin().to_degrees()).abs() < 0.1 && s.steady, "{s:?}");
        assert!(s.eps_q_steady > 0.08 && s.eps_q_steady < 0.15, "reached at {}", s.eps_q_steady);
        // Still falling at the end: not steady.
        let falling: Vec<f64> = q.iter().map(|&e| 0.6 - e).collect();
        assert!(!summarize(&eps_1, &eps_3, &sum, &falling).unwrap().steady);
        // 3D, axisymmetric at constant volume (ε_v = ε₁ + 2ε₃ = 0): ψ = 0.
        let e3: Vec<f64> = eps_1.iter().map(|e| -0.5 * e).collect();
        let flat = vec![0.0; eps_1.len()];
        assert!(summarize(&eps_1, &e3, &flat, &sin_phi).unwrap().psi_end.abs() < 1e-12);
    }
}
