//! Particle frames: VTK XML unstructured grids (`.vtu`, one vertex per particle, for ParaView)
//! or CSV (`id,x,y,z,r,vx,vy,vz,wx,wy,wz,fx,fy,fz`, zeros for the missing 2D components). The
//! `.vtu` frames carry their time (field data `TimeValue`) and are listed with it, particles and
//! contacts, in the collection `frames.pvd`, which ParaView opens as one time series.

use super::write_atomic;
use crate::math::Dim;
use std::io::Write;
use std::path::Path;

/// What a frame shows of each particle, at the frame's time.
pub struct Frame<'a, D: Dim> {
    /// s.
    pub time: f64,
    pub id: &'a [u32],
    pub position: &'a [D::Vector],
    pub radius: &'a [f64],
    pub velocity: &'a [D::Vector],
    pub angular_velocity: &'a [D::AngVector],
    /// Resultant contact force, N.
    pub force: &'a [D::Vector],
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FrameFormat {
    Vtu,
    Csv,
    None,
}

impl<D: Dim> Frame<'_, D> {
    pub fn write(&self, format: FrameFormat, path_stem: &Path) -> std::io::Result<()> {
        match format {
            FrameFormat::Vtu => write_atomic(&path_stem.with_extension("vtu"), |w| self.write_vtu(w)),
            FrameFormat::Csv => write_atomic(&path_stem.with_extension("csv"), |w| self.write_csv(w)),
            FrameFormat::None => Ok(()),
        }
    }

    /// The bytes the frame takes in `format`.
    pub fn bytes(&self, format: FrameFormat) -> u64 {
        struct Count(u64);
        impl Write for Count {
            fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
                self.0 += b.len() as u64;
                Ok(b.len())
            }
            fn flush(&mut self) -> std::io::Result<()> {
                Ok(())
            }
        }
        let mut count = Count(0);
        let written = match format {
            FrameFormat::Vtu => self.write_vtu(&mut count),
            FrameFormat::Csv => self.write_csv(&mut count),
            FrameFormat::None => Ok(()),
        };
        written.map_or(0, |()| count.0)
    }

    fn write_csv(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(["id", "x", "y", "z", "r", "vx", "vy", "vz", "wx", "wy", "wz", "fx", "fy", "fz"])?;
        for i in 0..self.id.len() {
            let mut row = vec![self.id[i].to_string()];
            row.extend(D::to_xyz(self.position[i]).iter().map(|x| x.to_string()));
            row.push(self.radius[i].to_string());
            row.extend(D::to_xyz(self.velocity[i]).iter().map(|x| x.to_string()));
            row.extend(D::ang_to_xyz(self.angular_velocity[i]).iter().map(|x| x.to_string()));
            row.extend(D::to_xyz(self.force[i]).iter().map(|x| x.to_string()));
            c.write_record(&row)?;
        }
        c.flush()
    }

    fn write_vtu(&self, w: &mut dyn Write) -> std::io::Result<()> {
        let n = self.id.len();
        let vectors = |w: &mut dyn Write, name: &str, v: &mut dyn Iterator<Item = [f64; 3]>| -> std::io::Result<()> {
            writeln!(w, r#"<DataArray type="Float64" Name="{name}" NumberOfComponents="3" format="ascii">"#)?;
            for x in v {
                writeln!(w, "{} {} {}", x[0], x[1], x[2])?;
            }
            writeln!(w, "</DataArray>")
        };
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">"#)?;
        writeln!(w, "<UnstructuredGrid>")?;
        time_value(w, self.time)?;
        writeln!(w, r#"<Piece NumberOfPoints="{n}" NumberOfCells="{n}">"#)?;
        writeln!(w, r#"<PointData Scalars="radius" Vectors="velocity">"#)?;
        writeln!(w, r#"<DataArray type="Float64" Name="radius" format="ascii">"#)?;
        for r in self.radius {
            writeln!(w, "{r}")?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, r#"<DataArray type="UInt32" Name="id" format="ascii">"#)?;
        for id in self.id {
            writeln!(w, "{id}")?;
        }
        writeln!(w, "</DataArray>")?;
        vectors(w, "velocity", &mut self.velocity.iter().map(|&v| D::to_xyz(v)))?;
        vectors(w, "angular_velocity", &mut self.angular_velocity.iter().map(|&v| D::ang_to_xyz(v)))?;
        vectors(w, "force", &mut self.force.iter().map(|&v| D::to_xyz(v)))?;
        writeln!(w, "</PointData>")?;
        writeln!(w, "<Points>")?;
        vectors(w, "position", &mut self.position.iter().map(|&v| D::to_xyz(v)))?;
        writeln!(w, "</Points>")?;
        writeln!(w, "<Cells>")?;
        let ints = |w: &mut dyn Write, name: &str, f: &dyn Fn(usize) -> usize| -> std::io::Result<()> {
            writeln!(w, r#"<DataArray type="Int64" Name="{name}" format="ascii">"#)?;
            for i in 0..n {
                writeln!(w, "{}", f(i))?;
            }
            writeln!(w, "</DataArray>")
        };
        ints(w, "connectivity", &|i| i)?;
        ints(w, "offsets", &|i| i + 1)?;
        writeln!(w, r#"<DataArray type="UInt8" Name="types" format="ascii">"#)?;
        for _ in 0..n {
            writeln!(w, "1")?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, "</Cells>")?;
        writeln!(w, "</Piece>")?;
        writeln!(w, "</UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    }
}

/// The collection of a run's `.vtu` frames, beside `frames/`.
pub const COLLECTION: &str = "frames.pvd";

/// A frame's time as the field data ParaView reads for it.
fn time_value(w: &mut dyn Write, time: f64) -> std::io::Result<()> {
    writeln!(w, r#"<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{time:?}</DataArray></FieldData>"#)
}

/// The collection (`.pvd`) of frames 0..`times.len()`: frame k, its particles (part 0) and its
/// contacts (part 1), at time `times[k]` (s).
pub fn write_collection(path: &Path, times: &[f64]) -> std::io::Result<()> {
    write_atomic(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(w, r#"<VTKFile type="Collection" version="1.0" byte_order="LittleEndian">"#)?;
        writeln!(w, "<Collection>")?;
        for (k, t) in times.iter().enumerate() {
            writeln!(w, r#"<DataSet timestep="{t:?}" part="0" file="frames/{k:06}.vtu"/>"#)?;
            writeln!(w, r#"<DataSet timestep="{t:?}" part="1" file="frames/{k:06}_contacts.vtu"/>"#)?;
        }
        writeln!(w, "</Collection>")?;
        writeln!(w, "</VTKFile>")
    })
}

/// The contact network of a frame for ParaView: one line cell per touching particle pair (each
/// pair once) from centre to centre, the partner's periodic image where the pair crosses a
/// periodic boundary, with f_n (N) and |f| (N) as cell data, at `time` (s).
pub fn write_network_vtu<D: Dim>(
    path: &Path,
    p: &crate::state::Particles<D>,
    domain: &crate::boundary::Domain<D>,
    c: &crate::contacts::ContactState<D>,
    time: f64,
) -> std::io::Result<()> {
    let mut points: Vec<[f64; 3]> = p.position.iter().map(|&x| D::to_xyz(x)).collect();
    let mut lines: Vec<(usize, usize, f64, f64)> = vec![];
    for (i, j, l, f) in c.touching_pairs(p, domain) {
        let n = l * (1.0 / D::norm(l));
        let end = if D::norm(p.position[j] - p.position[i] - l) > 0.0 {
            points.push(D::to_xyz(p.position[i] + l));
            points.len() - 1
        } else {
            j
        };
        lines.push((i, end, -D::dot(f, n), D::norm(f)));
    }
    write_atomic(path, |w| {
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian">"#)?;
        writeln!(w, "<UnstructuredGrid>")?;
        time_value(w, time)?;
        writeln!(w, r#"<Piece NumberOfPoints="{}" NumberOfCells="{}">"#, points.len(), lines.len())?;
        writeln!(w, r#"<CellData Scalars="normal_force">"#)?;
        for (name, pick) in [("normal_force", 2usize), ("force_magnitude", 3)] {
            writeln!(w, r#"<DataArray type="Float64" Name="{name}" format="ascii">"#)?;
            for l in &lines {
                writeln!(w, "{}", if pick == 2 { l.2 } else { l.3 })?;
            }
            writeln!(w, "</DataArray>")?;
        }
        writeln!(w, "</CellData>")?;
        writeln!(w, "<Points>")?;
        writeln!(w, r#"<DataArray type="Float64" NumberOfComponents="3" format="ascii">"#)?;
        for x in &points {
            writeln!(w, "{} {} {}", x[0], x[1], x[2])?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, "</Points>")?;
        writeln!(w, "<Cells>")?;
        writeln!(w, r#"<DataArray type="Int64" Name="connectivity" format="ascii">"#)?;
        for l in &lines {
            writeln!(w, "{} {}", l.0, l.1)?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, r#"<DataArray type="Int64" Name="offsets" format="ascii">"#)?;
        for k in 0..lines.len() {
            writeln!(w, "{}", 2 * (k + 1))?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, r#"<DataArray type="UInt8" Name="types" format="ascii">"#)?;
        for _ in &lines {
            writeln!(w, "3")?;
        }
        writeln!(w, "</DataArray>")?;
        writeln!(w, "</Cells>")?;
        writeln!(w, "</Piece>")?;
        writeln!(w, "</UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    })
}
