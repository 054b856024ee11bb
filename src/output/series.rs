//! `series.csv`: one row per output interval.

use crate::cpu::Observation;
use crate::measure::Measurements;
use crate::math::Dim;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

/// Stress components written, by dimension.
fn stress_components<D: Dim>() -> &'static [(usize, usize, &'static str)] {
    if D::DIM == 2 {
        &[(0, 0, "sxx"), (1, 1, "syy"), (0, 1, "sxy")]
    } else {
        &[(0, 0, "sxx"), (1, 1, "syy"), (2, 2, "szz"), (0, 1, "sxy"), (0, 2, "sxz"), (1, 2, "syz")]
    }
}

/// The column names: `step,t,n_particles,n_contacts,ke_trans,ke_rot,elastic_energy,
/// max_overlap_ratio`, then `wall<i>_fx,wall<i>_fy[,wall<i>_fz]` per wall (N, force on the wall),
/// then the measurements: `p,q,sin_phi` (Pa; 2D: per metre of thickness, N/m²·1 m),
/// `packing_fraction,packing_fraction_region` (nan without `[measure] region`),
/// `z,z_non_rattlers,rattler_fraction,fabric_anisotropy,inertial_number`, the stress
/// components `sxx,syy[,szz],sxy[,sxz,syz]` (Pa, compression positive), and for contact dynamics
/// `cd_iterations` (mean per step since the previous row), `cd_residual` (Σ(|Δf| −
/// resolution)₊/Σ|f| at the last check of the row's step), `cd_error` (the estimated error bound
/// Σ|f − f*|/Σ|f| then, `cd::Convergence`) and `cd_capped` (steps since the previous row that
/// reached the iteration cap): 0, nan, nan, 0 for MD.
pub fn header<D: Dim>(n_walls: usize) -> Vec<String> {
    let mut h: Vec<String> =
        ["step", "t", "n_particles", "n_contacts", "ke_trans", "ke_rot", "elastic_energy", "max_overlap_ratio"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    for w in 0..n_walls {
        for c in ["fx", "fy", "fz"].iter().take(D::DIM) {
            h.push(format!("wall{w}_{c}"));
        }
    }
    for name in ["p", "q", "sin_phi", "packing_fraction", "packing_fraction_region", "z", "z_non_rattlers", "rattler_fraction", "fabric_anisotropy", "inertial_number"] {
        h.push(name.to_string());
    }
    h.extend(stress_components::<D>().iter().map(|c| c.2.to_string()));
    h.extend(["cd_iterations", "cd_residual", "cd_error", "cd_capped"].map(String::from));
    h
}

/// Appends rows to `series.csv`; each row goes out in one write call.
pub struct SeriesWriter {
    file: File,
    /// The CD totals at the previous row.
    previous: crate::cd::Totals,
}

impl SeriesWriter {
    /// A new file with its header, or (`append`) the end of an existing one.
    pub fn open<D: Dim>(path: &Path, n_walls: usize, append: bool) -> std::io::Result<Self> {
        let exists = path.exists();
        let mut file = OpenOptions::new().create(true).write(true).append(append).truncate(!append).open(path)?;
        if !(append && exists) {
            file.write_all(record(&header::<D>(n_walls)).as_bytes())?;
        }
        Ok(Self { file, previous: Default::default() })
    }

    pub fn write<D: Dim>(&mut self, o: &Observation<D>, m: &Measurements) -> std::io::Result<()> {
        let mut row = vec![
            o.step.to_string(),
            o.time.to_string(),
            o.n_particles.to_string(),
            o.n_contacts.to_string(),
            o.ke_trans.to_string(),
            o.ke_rot.to_string(),
            o.elastic_energy.to_string(),
            o.max_overlap_ratio.to_string(),
        ];
        for f in &o.wall_force {
            // + 0.0 turns −0 into 0.
            row.extend((0..D::DIM).map(|a| (f[a] + 0.0).to_string()));
        }
        let n = &m.network;
        for x in [
            m.pressure,
            m.deviator,
            m.sin_phi,
            m.packing_fraction,
        ] {
            row.push((x + 0.0).to_string());
        }
        row.push(m.region_packing_fraction.map_or("nan".into(), |x| (x + 0.0).to_string()));
        for x in [
            n.coordination,
            n.coordination_non_rattlers,
            n.rattler_fraction,
            n.fabric_anisotropy,
            m.inertial_number,
        ] {
            row.push((x + 0.0).to_string());
        }
        row.extend(stress_components::<D>().iter().map(|&(a, b, _)| (m.stress[a][b] + 0.0).to_string()));
        match o.cd {
            Some(t) => {
                let steps = t.steps.saturating_sub(self.previous.steps);
                let iterations = t.iterations.saturating_sub(self.previous.iterations);
                row.push(if steps > 0 { (iterations as f64 / steps as f64).to_string() } else { "0".into() });
                row.push(t.last.residual.to_string());
                row.push(t.last.error.to_string());
                row.push(t.capped.saturating_sub(self.previous.capped).to_string());
                self.previous = t;
            }
            None => row.extend(["0", "nan", "nan", "0"].map(String::from)),
        }
        self.file.write_all(record(&row).as_bytes())?;
        self.file.flush()
    }
}

/// One CSV record with its newline.
fn record(fields: &[String]) -> String {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(fields).expect("writing to memory");
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("CSV of UTF-8 fields")
}
