//! Particle frames and their contact networks: VTK XML unstructured grids (`.vtu`, binary or
//! ASCII arrays, [`super::vtk`]) for ParaView, or CSV (`id,x,y,z,r,vx,vy,vz,wx,wy,wz,fx,fy,fz`,
//! zeros for the missing 2D components; the network as its own CSV). The `.vtu` frames carry
//! their time (field data `TimeValue`) and are listed with it, particles and contacts, in the
//! collection `frames.pvd`, which ParaView opens as one time series.

use super::vtk::{Array, Cells, Encoding, Grid, Values};
use super::write_atomic;
use crate::contacts::Record;
use crate::math::Dim;
use crate::state::Particles;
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
    /// VTK XML, binary arrays.
    Vtu,
    /// VTK XML, ASCII arrays.
    VtuAscii,
    Csv,
    None,
}

impl FrameFormat {
    /// The `.vtu` encoding of the format (none for CSV and no frames).
    pub fn vtu(self) -> Option<Encoding> {
        match self {
            FrameFormat::Vtu => Some(Encoding::Binary),
            FrameFormat::VtuAscii => Some(Encoding::Ascii),
            FrameFormat::Csv | FrameFormat::None => None,
        }
    }
}

impl<D: Dim> Frame<'_, D> {
    pub fn write(&self, format: FrameFormat, path_stem: &Path) -> std::io::Result<()> {
        match (format, format.vtu()) {
            (_, Some(encoding)) => write_atomic(&path_stem.with_extension("vtu"), |w| self.grid().write(w, encoding)),
            (FrameFormat::Csv, _) => write_atomic(&path_stem.with_extension("csv"), |w| self.write_csv(w)),
            _ => Ok(()),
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
        let written = match (format, format.vtu()) {
            (_, Some(encoding)) => self.grid().write(&mut count, encoding),
            (FrameFormat::Csv, _) => self.write_csv(&mut count),
            _ => Ok(()),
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

    /// The particles as vertices with their radius, id, velocity, angular velocity and force.
    fn grid(&self) -> Grid {
        Grid {
            time: self.time,
            points: self.position.iter().map(|&x| D::to_xyz(x)).collect(),
            cells: Cells::Vertices,
            point_data: vec![
                Array::scalars("radius", Values::F64(self.radius.to_vec())),
                Array::scalars("id", Values::U32(self.id.to_vec())),
                Array::vectors("velocity", self.velocity.iter().map(|&v| D::to_xyz(v))),
                Array::vectors("angular_velocity", self.angular_velocity.iter().map(|&v| D::ang_to_xyz(v))),
                Array::vectors("force", self.force.iter().map(|&v| D::to_xyz(v))),
            ],
            cell_data: vec![],
        }
    }
}

/// The collection of a run's `.vtu` frames, beside `frames/`.
pub const COLLECTION: &str = "frames.pvd";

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

/// The contact network of a frame for ParaView, from [`crate::contacts::records`] of particles
/// `p` at `time` (s): a line cell per contact from the first grain's centre along the branch
/// vector (to the partner, its periodic image across a periodic boundary, or the contact point on
/// a wall), with f_n, the force on the first grain, its tangential part (N) and `wall` (1 for a
/// wall contact) as cell data.
pub fn write_network_vtu<D: Dim>(path: &Path, p: &Particles<D>, records: &[Record<D>], time: f64, encoding: Encoding) -> std::io::Result<()> {
    let slot: std::collections::HashMap<u32, usize> = p.id.iter().enumerate().map(|(i, &id)| (id, i)).collect();
    let mut points: Vec<[f64; 3]> = p.position.iter().map(|&x| D::to_xyz(x)).collect();
    let mut lines = Vec::with_capacity(records.len());
    for r in records {
        let i = slot[&r.first];
        let end = p.position[i] + r.branch;
        let partner = (!r.wall).then(|| slot[&r.second]).filter(|&j| p.position[j] == end);
        lines.push([
            i,
            partner.unwrap_or_else(|| {
                points.push(D::to_xyz(end));
                points.len() - 1
            }),
        ]);
    }
    let vectors = |name, f: &dyn Fn(&Record<D>) -> D::Vector| Array::vectors(name, records.iter().map(|r| D::to_xyz(f(r))));
    let grid = Grid {
        time,
        points,
        cells: Cells::Lines(lines),
        point_data: vec![],
        cell_data: vec![
            Array::scalars("normal_force", Values::F64(records.iter().map(|r| r.normal_force).collect())),
            vectors("force", &|r| r.force),
            vectors("tangential_force", &|r| r.tangential_force()),
            Array::scalars("wall", Values::U8(records.iter().map(|r| r.wall as u8).collect())),
        ],
    };
    write_atomic(path, |w| grid.write(w, encoding))
}

/// The contact network of a frame as CSV (`--frames csv`), a row per contact of
/// [`crate::contacts::records`]: `first,second,wall` (ids; `second` a wall's index where `wall`
/// is 1), the branch vector `lx,ly,lz` (m), `fn` (N, positive in compression) and the tangential
/// force `ftx,fty,ftz` (N); zeros for the missing 2D components.
pub fn write_network_csv<D: Dim>(path: &Path, records: &[Record<D>]) -> std::io::Result<()> {
    write_atomic(path, |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(["first", "second", "wall", "lx", "ly", "lz", "fn", "ftx", "fty", "ftz"])?;
        for r in records {
            let mut row = vec![r.first.to_string(), r.second.to_string(), (r.wall as u8).to_string()];
            row.extend(D::to_xyz(r.branch).iter().map(|x| x.to_string()));
            row.push(r.normal_force.to_string());
            row.extend(D::to_xyz(r.tangential_force()).iter().map(|x| x.to_string()));
            c.write_record(&row)?;
        }
        c.flush()
    })
}
