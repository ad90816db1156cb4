//! `rheosweep reproduce fig1…fig9|all`: the study's figures as preset sweeps
//! (configs/presets/figures/), run through a server or in-process, written as JSON, CSV and a
//! plot (SVG and PNG) into the output directory (docs/reproduction/ by default).
//!
//! A figure preset names its kind (`curve`: a y observable against an axis, grouped by another;
//! `series`: η(t) and θ(t) of each point; `snapshots`: membranes over the pressure field at
//! given strains) and one or more sweeps (fig2 has a BGK and a TRT sweep). Both paths produce
//! the same `PointOut` records, so plotting does not know where the numbers came from.
pub mod plot;
pub mod run;

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::path::Path;

/// The figures, embedded (a file of the same name under ./configs/presets/figures/ wins).
pub const FIGURES: &[(&str, &str)] = &[
    ("fig1", include_str!("../../configs/presets/figures/fig1.toml")),
    ("fig2", include_str!("../../configs/presets/figures/fig2.toml")),
    ("fig3", include_str!("../../configs/presets/figures/fig3.toml")),
    ("fig4", include_str!("../../configs/presets/figures/fig4.toml")),
    ("fig5", include_str!("../../configs/presets/figures/fig5.toml")),
    ("fig6", include_str!("../../configs/presets/figures/fig6.toml")),
    ("fig7", include_str!("../../configs/presets/figures/fig7.toml")),
    ("fig8", include_str!("../../configs/presets/figures/fig8.toml")),
    ("fig9", include_str!("../../configs/presets/figures/fig9.toml")),
    // Validation (issue "Reproduce"): not figures of the study.
    ("einstein", include_str!("../../configs/presets/figures/einstein.toml")),
    ("tt-angle", include_str!("../../configs/presets/figures/tt-angle.toml")),
];

/// What a figure shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// y against x per group.
    Curve,
    /// η(t) and θ(t) per point.
    Series,
    /// Membranes over the pressure field.
    Snapshots,
}

/// One sweep of a figure.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FigureSweep {
    /// Legend label.
    pub label: String,
    /// Shared parameters.
    #[serde(default)]
    pub base: Map<String, Value>,
    /// Axes.
    pub axes: Map<String, Value>,
}

/// A figure preset.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Figure {
    /// Title.
    pub title: String,
    /// Kind.
    pub kind: Kind,
    /// x key (curve).
    #[serde(default)]
    pub x: Option<String>,
    /// y key (curve).
    #[serde(default)]
    pub y: Option<String>,
    /// Group key (curve).
    #[serde(default)]
    pub group: Option<String>,
    /// Mark the minimum of each group (curve).
    #[serde(default)]
    pub mark_minimum: bool,
    /// Strains to draw (snapshots).
    #[serde(default)]
    pub snapshots: Vec<f64>,
    /// What the study reports.
    pub paper: String,
    /// The sweeps.
    pub sweep: Vec<FigureSweep>,
}

impl Figure {
    /// The figure's name list.
    pub fn names() -> Vec<&'static str> {
        FIGURES.iter().map(|(n, _)| *n).collect()
    }

    /// Loads a figure (disk first, then embedded).
    pub fn load(name: &str) -> anyhow::Result<Figure> {
        let disk = Path::new("configs/presets/figures").join(format!("{name}.toml"));
        let text = match std::fs::read_to_string(&disk) {
            Ok(t) => t,
            Err(_) => FIGURES.iter().find(|(n, _)| *n == name).map(|(_, t)| t.to_string()).ok_or_else(|| {
                anyhow::anyhow!("figure: no figure {name:?}; known: {}, all", Self::names().join(", "))
            })?,
        };
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("figure {name}: {e}"))
    }

    /// The sweep submission of sweep `i` (the server's JSON body).
    pub fn spec(&self, fig: &str, i: usize, accuracy: &str) -> Value {
        let s = &self.sweep[i];
        serde_json::json!({
            "name": format!("{fig}: {}", s.label),
            "base": s.base,
            "axes": s.axes,
            "accuracy": accuracy,
        })
    }
}

/// One computed point, whichever path computed it.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointOut {
    /// Label of its sweep.
    pub sweep: String,
    /// Axis values.
    pub coords: Map<String, Value>,
    /// Canonical parameters.
    pub params: Value,
    /// The run's result (RunResult as JSON).
    pub result: Value,
    /// The series (series figures only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub series: Option<vesicle_lbm::simulation::Series>,
    /// Snapshots nearest the figure's strains (snapshot figures only).
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub snapshots: Vec<vesicle_lbm::simulation::Snapshot>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_figure_preset_parses_and_its_sweeps_expand() {
        let limits = crate::sweep::Limits { max_jobs_per_sweep: 1000, max_cells: 4_000_000 };
        for name in Figure::names() {
            let f = Figure::load(name).unwrap();
            assert!(!f.sweep.is_empty(), "{name}");
            for i in 0..f.sweep.len() {
                let spec = crate::sweep::parse_spec(&f.spec(name, i, "draft"), &limits)
                    .unwrap_or_else(|e| panic!("{name}: {e:?}"));
                let pts = crate::sweep::expand(&spec, &limits).unwrap_or_else(|e| panic!("{name}: {e:?}"));
                assert!(!pts.is_empty());
                assert!(pts.iter().all(|p| p.params.r0 == 10.0), "{name}: draft sets R0 = 10 (einstein sets it)");
            }
        }
        // fig2's two schemes, at least 10 Λ each (issue "Reproduce").
        let f2 = Figure::load("fig2").unwrap();
        assert_eq!(f2.sweep.len(), 2);
        assert!(f2.sweep.iter().all(|s| s.axes["lambda"].as_array().unwrap().len() >= 10));
    }
}
