//! VTU frames (ASCII `UnstructuredGrid` of vertex cells) and their `.pvd` index, which ParaView
//! opens as a time series. Positions and velocities are written as 3-vectors (a 2D run gets
//! `z = 0`).

use super::write_atomic;
use crate::Real;
use std::fmt::Write as _;
use std::io;
use std::path::Path;

/// The particle arrays of one VTU frame (dimension `D ≤ 3`).
#[derive(Clone, Copy, Debug)]
pub struct Frame<'a, T, const D: usize> {
    /// Positions (m).
    pub pos: &'a [[T; D]],
    /// Velocities (m/s).
    pub vel: &'a [[T; D]],
    /// Densities (kg/m³).
    pub rho: &'a [T],
    /// Pressures (Pa), one per particle.
    pub pressure: &'a [T],
    /// Particle ids.
    pub id: &'a [u32],
}

fn vector<T: Real, const D: usize>(x: &mut String, v: &[T; D]) {
    for c in 0..3 {
        if c > 0 {
            x.push(' ');
        }
        if c < D {
            let _ = write!(x, "{:e}", v[c].f64());
        } else {
            x.push('0');
        }
    }
    x.push('\n');
}

/// Writes one VTU frame (ASCII): positions, velocity, density, pressure and id.
pub fn write_vtu<T: Real, const D: usize>(path: &Path, f: &Frame<'_, T, D>) -> io::Result<()> {
    let n = f.pos.len();
    let mut x = String::with_capacity(n * 100);
    x.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(x, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    x.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in f.pos {
        vector(&mut x, p);
    }
    x.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(x, "{k} ");
    }
    x.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(x, "{} ", k + 1);
    }
    x.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        x.push_str("1 ");
    }
    x.push_str("\n</DataArray>\n</Cells>\n<PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    x.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for v in f.vel {
        vector(&mut x, v);
    }
    x.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"density\" format=\"ascii\">\n");
    for r in f.rho {
        let _ = writeln!(x, "{:e}", r.f64());
    }
    x.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"pressure\" format=\"ascii\">\n");
    for p in f.pressure {
        let _ = writeln!(x, "{:e}", p.f64());
    }
    x.push_str("</DataArray>\n<DataArray type=\"UInt32\" Name=\"id\" format=\"ascii\">\n");
    for i in f.id {
        let _ = write!(x, "{i} ");
    }
    x.push_str("\n</DataArray>\n</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, x.as_bytes())
}

/// Writes the `.pvd` index of a VTU series: `(time, file relative to the .pvd)` per frame.
pub fn write_pvd(path: &Path, frames: &[(f64, String)]) -> io::Result<()> {
    let mut x = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in frames {
        let _ = writeln!(
            x,
            "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        );
    }
    x.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, x.as_bytes())
}
