//! `series.csv`: one row per output interval.

use crate::cd::Totals;
use crate::observation::Observation;
use crate::measure::anisotropy::Anisotropy;
use crate::measure::strain::Strain;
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
/// reached the iteration cap): 0, nan, nan, 0 for MD; then in the box of `[measure] region`
/// (nan without one) `p_region,q_region,sin_phi_region` of the stress of the branch segments in
/// it and `z_region`, the contacts per grain of the grains whose centres lie in it; last the
/// strains of the walls' box from its start, compression positive (`measure::strain`):
/// `eps_1,eps_3,eps_v,eps_q`, and the contact, normal and tangential force anisotropies along
/// the same axial direction (`measure::anisotropy`): `a_c,a_n,a_t`, and on each tensor's
/// principal axes: `a_c_principal,a_n_principal,a_t_principal`.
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
    h.extend(["p_region", "q_region", "sin_phi_region", "z_region"].map(String::from));
    h.extend(["eps_1", "eps_3", "eps_v", "eps_q", "a_c", "a_n", "a_t", "a_c_principal", "a_n_principal", "a_t_principal"].map(String::from));
    h
}

/// Appends rows to `series.csv`. Each row goes out in one write call, and a failed write is cut
/// off again, so the file holds whole rows only.
pub struct SeriesWriter {
    file: File,
    /// The file's length: whole rows.
    length: u64,
    /// The time of each row written, by this run and (resumed) the one before, s: frame k is
    /// row k's.
    pub times: Vec<f64>,
    /// The CD totals at the previous row.
    previous: Totals,
    /// CD totals since the previous row that a resumed run takes over from its checkpoint.
    carried: Totals,
}

impl SeriesWriter {
    /// A new file with its header.
    pub fn create<D: Dim>(path: &Path, n_walls: usize) -> std::io::Result<Self> {
        let mut w = Self { file: File::create(path)?, length: 0, times: vec![], previous: Default::default(), carried: Default::default() };
        w.append(record(&header::<D>(n_walls)).as_bytes())?;
        Ok(w)
    }

    /// The series of a run resumed at `step`, cut back to its rows before that step (rows a
    /// killed run wrote after its checkpoint go, and so does a half-written last line); a new
    /// file where there is none. `carried`: the CD totals since the last row, from the checkpoint.
    pub fn resume<D: Dim>(path: &Path, n_walls: usize, step: u64, carried: Totals) -> std::io::Result<Self> {
        let text = match std::fs::read(path) {
            Ok(t) => t,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let mut w = Self::create::<D>(path, n_walls)?;
                w.carried = carried;
                return Ok(w);
            }
            Err(e) => return Err(e),
        };
        let head = record(&header::<D>(n_walls));
        if !text.starts_with(head.as_bytes()) {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "its header is not this scene's: it is not the series of the checkpoint's run",
            ));
        }
        let (mut length, mut times) = (head.len(), vec![]);
        for line in text[head.len()..].split_inclusive(|&b| b == b'\n') {
            let row = std::str::from_utf8(line).ok().and_then(|l| l.strip_suffix('\n')).and_then(|l| {
                let mut fields = l.split(',');
                Some((fields.next()?.parse::<u64>().ok()?, fields.next()?.parse::<f64>().ok()?))
            });
            match row {
                Some((s, t)) if s < step => {
                    length += line.len();
                    times.push(t);
                }
                _ => break,
            }
        }
        let mut file = OpenOptions::new().write(true).open(path)?;
        file.set_len(length as u64)?;
        std::io::Seek::seek(&mut file, std::io::SeekFrom::End(0))?;
        Ok(Self { file, length: length as u64, times, previous: Default::default(), carried })
    }

    /// The CD totals since the previous row, for a checkpoint, given the engine's totals now.
    pub fn since_row(&self, now: Option<Totals>) -> Totals {
        now.map_or_else(Default::default, |t| self.difference(t))
    }

    fn difference(&self, t: Totals) -> Totals {
        Totals {
            steps: t.steps - self.previous.steps + self.carried.steps,
            iterations: t.iterations - self.previous.iterations + self.carried.iterations,
            capped: t.capped - self.previous.capped + self.carried.capped,
            last: t.last,
        }
    }

    /// Appends whole bytes, or on failure cuts the file back to its previous length.
    fn append(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        match self.file.write_all(bytes).and_then(|()| self.file.flush()) {
            Ok(()) => {
                self.length += bytes.len() as u64;
                Ok(())
            }
            Err(e) => {
                // Best effort: the disk that refused the row can still shorten the file.
                let _ = self.file.set_len(self.length);
                let _ = std::io::Seek::seek(&mut self.file, std::io::SeekFrom::Start(self.length));
                Err(e)
            }
        }
    }

    /// Appends the row of `o` and `m`; `cd`: the run's CD solve totals so far (None for MD).
    pub fn write<D: Dim>(&mut self, o: &Observation<D>, m: &Measurements, (strain, a, q): (&Strain, &Anisotropy, &Anisotropy), cd: Option<Totals>) -> std::io::Result<()> {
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
        row.push(m.region.as_ref().map_or("nan".into(), |r| (r.packing_fraction + 0.0).to_string()));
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
        match cd {
            Some(t) => {
                let d = self.difference(t);
                row.push(if d.steps > 0 { (d.iterations as f64 / d.steps as f64).to_string() } else { "0".into() });
                row.push(t.last.residual.to_string());
                row.push(t.last.error.to_string());
                row.push(d.capped.to_string());
            }
            None => row.extend(["0", "nan", "nan", "0"].map(String::from)),
        }
        match &m.region {
            Some(r) => row.extend([r.pressure, r.deviator, r.sin_phi, r.coordination].map(|x| (x + 0.0).to_string())),
            None => row.extend(["nan"; 4].map(String::from)),
        }
        row.extend([strain.axial, strain.lateral, strain.volumetric, strain.deviatoric, a.contact, a.normal, a.tangential].map(|x| (x + 0.0).to_string()));
        row.extend([q.contact, q.normal, q.tangential].map(|x| (x + 0.0).to_string()));
        self.append(record(&row).as_bytes())?;
        if let Some(t) = cd {
            (self.previous, self.carried) = (t, Totals::default());
        }
        self.times.push(o.time);
        Ok(())
    }

    /// Rows written, by this run and (resumed) the one before.
    pub fn rows(&self) -> u64 {
        self.times.len() as u64
    }
}

/// One CSV record with its newline.
fn record(fields: &[String]) -> String {
    let mut w = csv::Writer::from_writer(vec![]);
    w.write_record(fields).expect("writing to memory");
    String::from_utf8(w.into_inner().expect("writing to memory")).expect("CSV of UTF-8 fields")
}
