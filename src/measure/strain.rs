//! The strains of the walls' box against its extents at the start, compression positive (the
//! seed's "Constitutive framework": the flow rule's dilation angle ψ relates the volume change to
//! the shear strain): logarithmic, ε_a = ln(L_a⁰/L_a) along each axis, so that they add up at
//! large strain; ε₁ along the axial direction, ε₃ the mean of the others, ε_v = ln(V⁰/V) (their
//! sum) and ε_q = ε₁ − ε₃. Axes without a pair of walls keep the domain's length: their strain
//! is 0.

/// The box the strains are measured from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reference {
    /// The box's edge lengths at the start, m (`servo::box_extent`).
    pub extent: [f64; 3],
    /// The axial direction: `[triaxial] axis`, else the last axis.
    pub axis: usize,
    /// The scene is a triaxial (2D: biaxial) test, whose peak and steady state are reported.
    pub test: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strain {
    pub axial: f64,
    pub lateral: f64,
    pub volumetric: f64,
    pub deviatoric: f64,
}

/// The strains of the box of edge lengths `extent` (m) in `dim` dimensions.
pub fn strain(r: &Reference, extent: &[f64; 3], dim: usize) -> Strain {
    let along = |a: usize| (r.extent[a] / extent[a]).ln();
    let axial = along(r.axis);
    let others: Vec<f64> = (0..dim).filter(|&a| a != r.axis).map(along).collect();
    let lateral = others.iter().sum::<f64>() / others.len().max(1) as f64;
    Strain { axial, lateral, volumetric: axial + others.iter().sum::<f64>(), deviatoric: axial - lateral }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strains_of_a_box() {
        let r = Reference { extent: [2.0, 4.0, 1.0], axis: 1, test: true };
        // Shortened by 10 % along the axis, widened by 5 % across it.
        let s = strain(&r, &[2.1, 3.6, 1.0], 2);
        assert!((s.axial - (1.0f64 / 0.9).ln()).abs() < 1e-15 && (s.lateral - (1.0f64 / 1.05).ln()).abs() < 1e-15);
        assert!((s.volumetric - (1.0 / (1.05 * 0.9f64)).ln()).abs() < 1e-15, "ln V⁰/V");
        assert!((s.deviatoric - (1.05f64 / 0.9).ln()).abs() < 1e-15);
        let r3 = Reference { extent: [1.0, 1.0, 1.0], axis: 2, test: true };
        let s = strain(&r3, &[1.1, 0.9, 0.8], 3);
        assert!((s.lateral - 0.5 * (1.0 / (1.1 * 0.9f64)).ln()).abs() < 1e-15 && (s.axial - 1.25f64.ln()).abs() < 1e-15);
        assert!((s.volumetric - (1.0 / (1.1 * 0.9 * 0.8f64)).ln()).abs() < 1e-15);
    }
}
