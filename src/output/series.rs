//! `series.csv`: one row per output interval.

use crate::cpu::Observation;
use crate::math::Dim;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::Path;

/// The column names: `step,t,n_particles,n_contacts,ke_trans,ke_rot,elastic_energy,
/// max_overlap_ratio`, then `wall<i>_fx,wall<i>_fy[,wall<i>_fz]` per wall (N, force on the wall).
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
    h
}

/// Appends rows to `series.csv`; each row goes out in one write call.
pub struct SeriesWriter {
    file: File,
}

impl SeriesWriter {
    /// A new file with its header, or (`append`) the end of an existing one.
    pub fn open<D: Dim>(path: &Path, n_walls: usize, append: bool) -> std::io::Result<Self> {
        let exists = path.exists();
        let mut file = OpenOptions::new().create(true).write(true).append(append).truncate(!append).open(path)?;
        if !(append && exists) {
            file.write_all(record(&header::<D>(n_walls)).as_bytes())?;
        }
        Ok(Self { file })
    }

    pub fn write<D: Dim>(&mut self, o: &Observation<D>) -> std::io::Result<()> {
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
