//! Single-run presets: TOML files in configs/presets/runs/, embedded in the binary so it works
//! from any directory (and in the container); a file of the same name under
//! `./configs/presets/runs/` takes precedence, so presets can be edited without rebuilding.
use serde_json::{Map, Value};
use std::path::Path;

/// (name, embedded TOML).
pub const RUN_PRESETS: &[(&str, &str)] = &[
    ("couette", include_str!("../configs/presets/runs/couette.toml")),
    ("paper-tb", include_str!("../configs/presets/runs/paper-tb.toml")),
    ("paper-tt", include_str!("../configs/presets/runs/paper-tt.toml")),
    ("quick", include_str!("../configs/presets/runs/quick.toml")),
    ("six-vesicles", include_str!("../configs/presets/runs/six-vesicles.toml")),
];

/// The text of a preset (disk first, then embedded).
pub fn run_preset_text(name: &str) -> Option<String> {
    let disk = Path::new("configs/presets/runs").join(format!("{name}.toml"));
    if let Ok(t) = std::fs::read_to_string(&disk) {
        return Some(t);
    }
    RUN_PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| t.to_string())
}

/// A preset's parameters.
pub fn run_preset(name: &str) -> anyhow::Result<Map<String, Value>> {
    let text = run_preset_text(name).ok_or_else(|| {
        anyhow::anyhow!(
            "no preset {name:?}; known: {}",
            RUN_PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        )
    })?;
    crate::input::parse_text(&text, false)
}

/// The first comment line of a preset, as its description.
pub fn description(text: &str) -> String {
    text.lines().find_map(|l| l.strip_prefix('#')).map(|s| s.trim().to_string()).unwrap_or_default()
}
