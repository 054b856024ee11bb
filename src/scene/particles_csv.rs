//! Particles from a CSV file (`[initial] particles`): a header naming the columns, then one
//! particle per row, streamed. Columns by name: `x`, `y` (and `z` in 3D; a `z` column in 2D must
//! hold 0), `r` (m); optional `vx`, `vy`, `vz` (m/s), `wx`, `wy`, `wz` (rad/s; 2D reads `wz`),
//! `material` (a material's name; default the first), and `id`, which must number the rows 0, 1,
//! 2, … as sable's own frames do. Other columns (the frames' forces) are ignored. So a frame
//! written with `--frames csv` starts another scene.

use crate::math::Dim;
use std::path::Path;

/// One particle as the file gives it.
pub struct Row<D: Dim> {
    pub position: D::Vector,
    pub radius: f64,
    pub velocity: D::Vector,
    pub angular_velocity: D::AngVector,
    pub material: u32,
    /// The file's line (1: the header).
    pub line: u64,
}

/// The particles of the file at `path`, with `materials` naming the materials; an error says
/// the line and the column.
pub fn read<D: Dim>(path: &Path, materials: &[String]) -> Result<Vec<Row<D>>, String> {
    let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).from_path(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let header = reader.headers().map_err(|e| format!("{}: {e}", path.display()))?.clone();
    let column = |name: &str| header.iter().position(|h| h == name);
    let required = |name: &str| column(name).ok_or_else(|| format!("{}: no column '{name}' in the header (line 1)", path.display()));
    let axes: Vec<usize> = ["x", "y", "z"][..D::DIM].iter().map(|a| required(a)).collect::<Result<_, _>>()?;
    let radius = required("r")?;
    let velocity: Vec<Option<usize>> = ["vx", "vy", "vz"][..D::DIM].iter().map(|a| column(a)).collect();
    let spin: Vec<Option<usize>> = if D::ANG_DIM == 1 { vec![column("wz")] } else { ["wx", "wy", "wz"].iter().map(|a| column(a)).collect() };
    let (flat_z, material, id) = (if D::DIM == 2 { column("z") } else { None }, column("material"), column("id"));
    let mut rows = vec![];
    let mut record = csv::StringRecord::new();
    loop {
        match reader.read_record(&mut record) {
            Ok(false) => break,
            Ok(true) => {}
            Err(e) => return Err(format!("{}: {e}", path.display())),
        }
        let line = record.position().map_or(0, |p| p.line());
        let at = |c: usize| format!("{}: line {line}, column '{}'", path.display(), &header[c]);
        let number = |c: usize| -> Result<f64, String> {
            let text = record.get(c).unwrap_or("");
            match text.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(format!("{}: '{text}' is not a finite number", at(c))),
            }
        };
        let optional = |c: Option<usize>| c.map_or(Ok(0.0), number);
        let mut position = D::zero();
        let mut v = D::zero();
        for a in 0..D::DIM {
            position[a] = number(axes[a])?;
            v[a] = optional(velocity[a])?;
        }
        if let Some(c) = flat_z {
            if number(c)? != 0.0 {
                return Err(format!("{}: a 2D scene's particles lie in z = 0", at(c)));
            }
        }
        let r = number(radius)?;
        if r <= 0.0 {
            return Err(format!("{}: the radius must be > 0, got {r}", at(radius)));
        }
        let w: Vec<f64> = spin.iter().map(|&c| optional(c)).collect::<Result<_, _>>()?;
        let m = match material {
            None => 0,
            Some(c) => {
                let name = record.get(c).unwrap_or("");
                materials.iter().position(|n| n == name).ok_or_else(|| format!("{}: no material named '{name}'", at(c)))? as u32
            }
        };
        if let Some(c) = id {
            let expected = rows.len();
            if record.get(c).and_then(|t| t.parse::<usize>().ok()) != Some(expected) {
                return Err(format!("{}: ids must number the rows 0, 1, 2, … (expected {expected})", at(c)));
            }
        }
        rows.push(Row {
            position,
            radius: r,
            velocity: v,
            angular_velocity: D::ang_from_slice(&w).expect("ANG_DIM components"),
            material: m,
            line,
        });
    }
    Ok(rows)
}
