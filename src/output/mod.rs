//! Files written by `rheosweep run --out DIR`: the result (JSON), the series (CSV), one pair of
//! legacy VTK files per snapshot (fields on the lattice, membranes as poly-lines; ParaView opens
//! both), and an SVG picture of the vesicles in the channel over the pressure field.
pub mod csv;
pub mod plot;
pub mod svg;
pub mod vtk;

use std::path::{Path, PathBuf};
use vesicle_lbm::Outcome;

/// Writes `body` to `path` through a temporary file and a rename, so that a crash never leaves
/// a torn file (checkpoints, cached results).
pub fn write_atomic(path: &Path, body: &[u8]) -> std::io::Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, body)?;
    std::fs::rename(tmp, path)
}

/// Writes everything into `dir` (created) and returns the files written.
pub fn write_all(dir: &Path, out: &Outcome) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let mut files = Vec::new();
    let mut put = |name: String, body: String| -> anyhow::Result<()> {
        let p = dir.join(name);
        std::fs::write(&p, body)?;
        files.push(p);
        Ok(())
    };
    put("result.json".into(), serde_json::to_string_pretty(&out.result)?)?;
    put("series.csv".into(), csv::series(&out.series))?;
    for (i, s) in out.snapshots.iter().enumerate() {
        let tag = format!("{i:03}_strain_{:.2}", s.strain);
        if let Some(f) = vtk::fields(s) {
            put(format!("fields_{tag}.vtk"), f)?;
        }
        put(format!("membranes_{tag}.vtk"), vtk::membranes(s))?;
    }
    if let Some(last) = out.snapshots.last() {
        put("vesicles.svg".into(), svg::snapshot(last, 800.0))?;
    }
    Ok(files)
}
