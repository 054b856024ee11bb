//! VTK XML unstructured grids (`.vtu`), what ParaView reads for the particles (a vertex each) and
//! the contact network (a line each): the arrays in ASCII, or binary (VTK's inline "binary"
//! format: base64 of a UInt64 byte count followed by the little-endian values), and the grid's
//! time as the field data `TimeValue`.

use base64::Engine as _;
use std::io::Write;

/// How the arrays of a `.vtu` are written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    Ascii,
    Binary,
}

/// An array's values, of the VTK type named in [`Values::type_name`].
pub enum Values {
    F64(Vec<f64>),
    U32(Vec<u32>),
    I64(Vec<i64>),
    U8(Vec<u8>),
}

impl Values {
    fn type_name(&self) -> &'static str {
        match self {
            Values::F64(_) => "Float64",
            Values::U32(_) => "UInt32",
            Values::I64(_) => "Int64",
            Values::U8(_) => "UInt8",
        }
    }

    /// The values as text, one per entry (Rust's shortest round-trip form for floats).
    fn text(&self) -> Vec<String> {
        match self {
            Values::F64(v) => v.iter().map(f64::to_string).collect(),
            Values::U32(v) => v.iter().map(u32::to_string).collect(),
            Values::I64(v) => v.iter().map(i64::to_string).collect(),
            Values::U8(v) => v.iter().map(u8::to_string).collect(),
        }
    }

    fn little_endian(&self) -> Vec<u8> {
        match self {
            Values::F64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U32(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::I64(v) => v.iter().flat_map(|x| x.to_le_bytes()).collect(),
            Values::U8(v) => v.clone(),
        }
    }
}

/// A named array of tuples of `components` values each.
pub struct Array {
    pub name: &'static str,
    pub components: usize,
    pub values: Values,
}

impl Array {
    pub fn scalars(name: &'static str, values: Values) -> Self {
        Self { name, components: 1, values }
    }

    /// Three components a tuple (2D vectors with z = 0).
    pub fn vectors(name: &'static str, v: impl Iterator<Item = [f64; 3]>) -> Self {
        Self { name, components: 3, values: Values::F64(v.flatten().collect()) }
    }

    fn write(&self, w: &mut dyn Write, encoding: Encoding) -> std::io::Result<()> {
        let components = if self.components > 1 { format!(r#" NumberOfComponents="{}""#, self.components) } else { String::new() };
        let head = format!(r#"<DataArray type="{}" Name="{}"{components}"#, self.values.type_name(), self.name);
        match encoding {
            Encoding::Ascii => {
                writeln!(w, r#"{head} format="ascii">"#)?;
                for tuple in self.values.text().chunks(self.components) {
                    writeln!(w, "{}", tuple.join(" "))?;
                }
            }
            Encoding::Binary => {
                let raw = self.values.little_endian();
                let mut block = (raw.len() as u64).to_le_bytes().to_vec();
                block.extend(raw);
                writeln!(w, r#"{head} format="binary">"#)?;
                writeln!(w, "{}", base64::engine::general_purpose::STANDARD.encode(block))?;
            }
        }
        writeln!(w, "</DataArray>")
    }
}

/// The cells of a grid: a vertex per point, or line cells between pairs of points.
pub enum Cells {
    Vertices,
    Lines(Vec<[usize; 2]>),
}

/// An unstructured grid at `time` (s): its points (m), cells and the data on each.
pub struct Grid {
    pub time: f64,
    pub points: Vec<[f64; 3]>,
    pub cells: Cells,
    /// Point and cell arrays, the first of each the default scalars, the first of three
    /// components among the points' the default vectors.
    pub point_data: Vec<Array>,
    pub cell_data: Vec<Array>,
}

impl Grid {
    pub fn write(self, w: &mut dyn Write, encoding: Encoding) -> std::io::Result<()> {
        let n_points = self.points.len();
        let (connectivity, offsets, kind): (Vec<i64>, Vec<i64>, u8) = match &self.cells {
            Cells::Vertices => ((0..n_points as i64).collect(), (1..=n_points as i64).collect(), 1),
            Cells::Lines(lines) => (lines.iter().flat_map(|l| [l[0] as i64, l[1] as i64]).collect(), (1..=lines.len() as i64).map(|k| 2 * k).collect(), 3),
        };
        let n_cells = offsets.len();
        writeln!(w, r#"<?xml version="1.0"?>"#)?;
        writeln!(w, r#"<VTKFile type="UnstructuredGrid" version="1.0" byte_order="LittleEndian" header_type="UInt64">"#)?;
        writeln!(w, "<UnstructuredGrid>")?;
        writeln!(w, r#"<FieldData><DataArray type="Float64" Name="TimeValue" NumberOfTuples="1" format="ascii">{:?}</DataArray></FieldData>"#, self.time)?;
        writeln!(w, r#"<Piece NumberOfPoints="{n_points}" NumberOfCells="{n_cells}">"#)?;
        for (tag, data) in [("PointData", &self.point_data), ("CellData", &self.cell_data)] {
            if data.is_empty() {
                continue;
            }
            let vectors = match data.iter().find(|a| a.components == 3) {
                Some(a) if tag == "PointData" => format!(r#" Vectors="{}""#, a.name),
                _ => String::new(),
            };
            writeln!(w, r#"<{tag} Scalars="{}"{vectors}>"#, data[0].name)?;
            for a in data {
                a.write(w, encoding)?;
            }
            writeln!(w, "</{tag}>")?;
        }
        writeln!(w, "<Points>")?;
        Array::vectors("position", self.points.into_iter()).write(w, encoding)?;
        writeln!(w, "</Points>")?;
        writeln!(w, "<Cells>")?;
        Array::scalars("connectivity", Values::I64(connectivity)).write(w, encoding)?;
        Array::scalars("offsets", Values::I64(offsets)).write(w, encoding)?;
        Array::scalars("types", Values::U8(vec![kind; n_cells])).write(w, encoding)?;
        writeln!(w, "</Cells>")?;
        writeln!(w, "</Piece>")?;
        writeln!(w, "</UnstructuredGrid>")?;
        writeln!(w, "</VTKFile>")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The arrays of a grid written binary, decoded: (name, type, bytes after the count).
    fn decoded(text: &str) -> Vec<(String, String, Vec<u8>)> {
        let mut out = vec![];
        let mut lines = text.lines();
        while let Some(line) = lines.next() {
            if line.starts_with("<DataArray") && line.contains(r#"format="binary""#) {
                let attr = |key: &str| line.split(&format!(r#"{key}=""#)).nth(1).unwrap().split('"').next().unwrap().to_string();
                let block = base64::engine::general_purpose::STANDARD.decode(lines.next().unwrap()).unwrap();
                let count = u64::from_le_bytes(block[..8].try_into().unwrap()) as usize;
                assert_eq!(count, block.len() - 8, "the header counts the bytes that follow");
                out.push((attr("Name"), attr("type"), block[8..].to_vec()));
            }
        }
        out
    }

    fn grid() -> Grid {
        Grid {
            time: 0.25,
            points: vec![[0.0, 1.0, 2.0], [0.1, -3.5e-7, 2.5]],
            cells: Cells::Lines(vec![[0, 1]]),
            point_data: vec![Array::scalars("radius", Values::F64(vec![1e-3, 2e-3])), Array::vectors("velocity", [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]].into_iter())],
            cell_data: vec![Array::scalars("wall", Values::U8(vec![1]))],
        }
    }

    #[test]
    fn binary_arrays_hold_the_ascii_values_bit_for_bit() {
        let (mut ascii, mut binary) = (vec![], vec![]);
        grid().write(&mut ascii, Encoding::Ascii).unwrap();
        grid().write(&mut binary, Encoding::Binary).unwrap();
        let (ascii, binary) = (String::from_utf8(ascii).unwrap(), String::from_utf8(binary).unwrap());
        let arrays = decoded(&binary);
        let names: Vec<&str> = arrays.iter().map(|a| a.0.as_str()).collect();
        assert_eq!(names, ["radius", "velocity", "wall", "position", "connectivity", "offsets", "types"]);
        let f64s = |b: &[u8]| b.chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect::<Vec<_>>();
        assert_eq!(f64s(&arrays[3].2), [0.0, 1.0, 2.0, 0.1, -3.5e-7, 2.5]);
        assert_eq!(f64s(&arrays[0].2), [1e-3, 2e-3]);
        assert_eq!(arrays[4].2.chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect::<Vec<_>>(), [0, 1]);
        assert_eq!((arrays[6].1.as_str(), arrays[6].2.as_slice()), ("UInt8", &[3u8][..]));
        // The same values in ASCII, one tuple a line, and the same layout around them.
        assert!(ascii.contains("0.1 -0.00000035 2.5\n"), "{ascii}");
        let skeleton = |t: &str| t.lines().filter(|l| l.starts_with('<')).map(|l| l.replace(r#"format="binary""#, r#"format="ascii""#)).collect::<Vec<_>>();
        assert_eq!(skeleton(&ascii), skeleton(&binary));
        assert!(binary.contains(r#"<PointData Scalars="radius" Vectors="velocity">"#));
    }
}
