//! Legacy ASCII VTK (the format ParaView and VisIt read without plugins).
use std::fmt::Write;
use vesicle_lbm::simulation::Snapshot;

/// Lattice fields as STRUCTURED_POINTS: node (x, y) at (x, y, 0), pressure and velocity.
pub fn fields(s: &Snapshot) -> Option<String> {
    let f = s.fields.as_ref()?;
    let (nx, ny) = (s.lx, s.ly);
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# vtk DataFile Version 3.0\nrheosweep fields at strain {}\nASCII\nDATASET STRUCTURED_POINTS",
        s.strain
    );
    let _ = writeln!(o, "DIMENSIONS {nx} {ny} 1\nORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA {}", nx * ny);
    if let Some(p) = &f.pressure {
        o.push_str("SCALARS pressure double 1\nLOOKUP_TABLE default\n");
        for v in &p.data {
            let _ = writeln!(o, "{v:e}");
        }
    }
    if let Some(v) = &f.velocity {
        o.push_str("VECTORS velocity double\n");
        for (a, b) in v.x.iter().zip(&v.y) {
            let _ = writeln!(o, "{a:e} {b:e} 0");
        }
    }
    Some(o)
}

/// Membranes as closed poly-lines (POLYDATA), one cell per vesicle, with a `vesicle` id.
pub fn membranes(s: &Snapshot) -> String {
    let npts: usize = s.vesicles.iter().map(|v| v.x.len()).sum();
    let mut o = String::new();
    let _ =
        writeln!(o, "# vtk DataFile Version 3.0\nrheosweep membranes at strain {}\nASCII\nDATASET POLYDATA", s.strain);
    let _ = writeln!(o, "POINTS {npts} double");
    for v in &s.vesicles {
        for (x, y) in v.x.iter().zip(&v.y) {
            let _ = writeln!(o, "{x} {y} 0");
        }
    }
    let size: usize = s.vesicles.iter().map(|v| v.x.len() + 2).sum();
    let _ = writeln!(o, "LINES {} {size}", s.vesicles.len());
    let mut base = 0;
    for v in &s.vesicles {
        let n = v.x.len();
        let _ = write!(o, "{}", n + 1);
        for i in 0..n {
            let _ = write!(o, " {}", base + i);
        }
        let _ = writeln!(o, " {base}");
        base += n;
    }
    let _ = writeln!(o, "CELL_DATA {}\nSCALARS vesicle int 1\nLOOKUP_TABLE default", s.vesicles.len());
    for i in 0..s.vesicles.len() {
        let _ = writeln!(o, "{i}");
    }
    o
}
