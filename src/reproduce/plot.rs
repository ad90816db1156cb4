//! Writing a figure: `<fig>.json` (points and results), `<fig>.csv`, `<fig>.svg` and `<fig>.png`
//! (series figures add `<fig>-theta.*`, snapshot figures one panel per strain in one picture).
use super::{Figure, Kind, PointOut};
use crate::output::plot::{svg_to_png, write_chart, Chart, Series, Style, VLine};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// How a key is written in legends.
fn symbol(key: &str) -> &str {
    match key {
        "lambda" => "Λ",
        "n_vesicles" => "N",
        "ca" => "Ca",
        "swelling" => "Δ",
        "eta" => "η",
        "free_layer" => "δ/R0",
        "phi" => "φ",
        "confinement" => "χ",
        "theta_mean" => "θ (degrees)",
        other => other,
    }
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn label_value(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x.fract() == 0.0 => format!("{x:.0}"),
        Some(x) => format!("{x}"),
        None => v.to_string(),
    }
}

/// A string that sorts like the number (IEEE total order: flip all bits of negatives, the sign
/// bit of the rest), so that legends list 0.5 before 1 before 10.
fn numeric_key(x: f64) -> String {
    let b = x.to_bits();
    let k = if b >> 63 == 1 { !b } else { b | (1 << 63) };
    format!("{k:016x}")
}

/// A curve figure's series: one per (sweep, group value), points sorted by x, with the x of
/// each minimum.
pub fn curves(fig: &Figure, points: &[PointOut]) -> Vec<(Series, Option<f64>)> {
    let x = fig.x.as_deref().unwrap_or("lambda");
    let y = fig.y.as_deref().unwrap_or("eta");
    // (sort key, legend name) → (x, y, y_err) points.
    type Groups = BTreeMap<(String, String), Vec<(f64, f64, f64)>>;
    let mut groups: Groups = BTreeMap::new();
    let multi = fig.sweep.len() > 1;
    for p in points {
        let g = match &fig.group {
            Some(k) => {
                let v = p.coords.get(k).cloned().unwrap_or(Value::Null);
                (numeric_key(num(&v)), format!("{} = {}", symbol(k), label_value(&v)))
            }
            None => (String::new(), p.sweep.clone()),
        };
        let key = if multi && fig.group.is_some() {
            (format!("{} {}", p.sweep, g.0), format!("{} {}", p.sweep, g.1))
        } else {
            g
        };
        let err = num(&p.result[format!("{y}_stderr")]);
        // `Map[...]` would panic on a missing key; a preset whose x is not an axis gets NaN.
        let xv = p.coords.get(x).map(num).unwrap_or(f64::NAN);
        groups.entry(key).or_default().push((xv, num(&p.result[y]), err));
    }
    groups
        .into_iter()
        .map(|((_, name), mut pts)| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let min = pts.iter().filter(|p| p.1.is_finite()).min_by(|a, b| a.1.total_cmp(&b.1)).map(|p| p.0);
            let s = Series {
                name,
                points: pts.iter().map(|p| (p.0, p.1)).collect(),
                y_err: pts.iter().map(|p| p.2).collect(),
                style: Style::LineMarkers,
                colour: None,
            };
            (s, min)
        })
        .collect()
}

/// Writes every file of the figure into `dir`; returns the files written.
pub fn write(name: &str, fig: &Figure, points: &[PointOut], meta: &Value, dir: &Path) -> anyhow::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let stem = dir.join(name);
    let mut files = Vec::new();
    let r0 = points.first().map(|p| num(&p.params["r0"])).unwrap_or(f64::NAN);
    let title = format!("{} (R0 = {r0})", fig.title);
    match fig.kind {
        Kind::Curve => {
            let cs = curves(fig, points);
            let vlines = if fig.mark_minimum {
                cs.iter()
                    .enumerate()
                    .filter_map(|(i, (s, m))| {
                        m.map(|x| VLine {
                            x,
                            label: format!("min {}: {} = {x}", s.name, symbol(fig.x.as_deref().unwrap_or("lambda"))),
                            series: i,
                        })
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let chart = Chart {
                title,
                x_label: symbol(fig.x.as_deref().unwrap_or("lambda")).to_string(),
                y_label: symbol(fig.y.as_deref().unwrap_or("eta")).to_string(),
                series: cs.into_iter().map(|(s, _)| s).collect(),
                vlines,
                ..Default::default()
            };
            write_chart(&chart, &stem)?;
        }
        Kind::Series => {
            let mut eta = Vec::new();
            let mut theta = Vec::new();
            for p in points {
                let Some(s) = &p.series else { continue };
                let lab = p
                    .coords
                    .iter()
                    .map(|(k, v)| format!("{} = {}", symbol(k), label_value(v)))
                    .collect::<Vec<_>>()
                    .join(", ");
                if let Some(e) = &s.eta {
                    eta.push(Series::new(
                        lab.clone(),
                        s.strain.iter().copied().zip(e.iter().copied()).collect(),
                        Style::Line,
                    ));
                }
                // θ of the first vesicle (θ is stored per sample, one value per vesicle).
                let th: Vec<(f64, f64)> =
                    s.strain.iter().zip(&s.theta).filter_map(|(t, v)| v.first().map(|a| (*t, *a))).collect();
                if !th.is_empty() {
                    theta.push(Series::new(lab, th, Style::Line));
                }
            }
            let chart = Chart {
                title: title.clone(),
                x_label: "γt".into(),
                y_label: "η(t)".into(),
                series: eta,
                ..Default::default()
            };
            write_chart(&chart, &stem)?;
            let chart = Chart {
                title,
                x_label: "γt".into(),
                y_label: "θ of vesicle 1 (degrees)".into(),
                series: theta,
                ..Default::default()
            };
            let tstem = dir.join(format!("{name}-theta"));
            write_chart(&chart, &tstem)?;
            files.push(tstem.with_extension("svg"));
            files.push(tstem.with_extension("png"));
        }
        Kind::Snapshots => {
            let svg = snapshot_panels(&title, points);
            std::fs::write(stem.with_extension("svg"), &svg)?;
            std::fs::write(stem.with_extension("png"), svg_to_png(&svg)?)?;
        }
    }
    files.push(stem.with_extension("svg"));
    files.push(stem.with_extension("png"));
    // JSON: everything but the lattice fields of snapshots (outlines stay).
    let pts: Vec<Value> = points
        .iter()
        .map(|p| {
            let mut v = serde_json::to_value(p).unwrap_or(Value::Null);
            if fig.kind != Kind::Series {
                v.as_object_mut().map(|o| o.remove("series"));
            }
            if let Some(snaps) = v.get_mut("snapshots").and_then(|s| s.as_array_mut()) {
                for s in snaps {
                    s.as_object_mut().map(|o| o.remove("fields"));
                }
            }
            v
        })
        .collect();
    let doc = json!({ "figure": name, "title": fig.title, "kind": fig.kind, "paper": fig.paper, "meta": meta, "points": pts });
    // Compact: the series of a series figure are thousands of numbers (25 000 lines pretty).
    std::fs::write(stem.with_extension("json"), serde_json::to_string(&doc)?)?;
    files.push(stem.with_extension("json"));
    std::fs::write(stem.with_extension("csv"), csv(points))?;
    files.push(stem.with_extension("csv"));
    Ok(files)
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180): sweep
/// labels such as "Δ = 1, Λ = 1" do.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// One row per point: sweep, axis values, the main observables.
fn csv(points: &[PointOut]) -> String {
    let keys: Vec<String> = points.first().map(|p| p.coords.keys().cloned().collect()).unwrap_or_default();
    let obs = [
        "eta",
        "eta_stderr",
        "eta_star",
        "theta_mean",
        "free_layer",
        "tumbling_fraction",
        "regime",
        "steps",
        "wall_seconds",
    ];
    let mut s = String::new();
    let _ = writeln!(s, "sweep,r0,{},{}", keys.join(","), obs.join(","));
    for p in points {
        let c: Vec<String> = keys.iter().map(|k| p.coords.get(k).map(|v| v.to_string()).unwrap_or_default()).collect();
        let o: Vec<String> = obs
            .iter()
            .map(|k| match &p.result[*k] {
                Value::Null => String::new(),
                Value::String(t) => field(t),
                v => v.to_string(),
            })
            .collect();
        let _ = writeln!(s, "{},{},{},{}", field(&p.sweep), p.params["r0"], c.join(","), o.join(","));
    }
    s
}

/// The snapshots of every point stacked into one picture, each panel titled with its strain.
fn snapshot_panels(title: &str, points: &[PointOut]) -> String {
    let width = 720.0;
    let mut body = String::new();
    let mut y = 36.0;
    for p in points {
        for s in &p.snapshots {
            let inner = crate::output::svg::snapshot(s, width);
            let h = crate::output::svg::snapshot_height(s, width);
            let _ = writeln!(body, r#"<text x="8" y="{:.0}" font-size="14">γt = {:.1}</text>"#, y + 14.0, s.strain);
            body.push_str(&inner.replacen("<svg ", &format!(r#"<svg x="0" y="{:.0}" "#, y + 20.0), 1));
            y += h + 28.0;
        }
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{y:.0}" viewBox="0 0 {width} {y:.0}" font-family="DejaVu Sans, sans-serif">
<rect width="100%" height="100%" fill="white"/>
<text x="8" y="22" font-size="16">{}</text>
{body}</svg>
"#,
        title.replace('&', "&amp;").replace('<', "&lt;")
    )
}

#[cfg(test)]
mod tests {
    use super::{field, numeric_key};

    #[test]
    fn group_keys_sort_numerically() {
        let xs = [-3.0, -0.5, 0.0, 0.5, 1.0, 5.0, 10.0, 100.0];
        let keys: Vec<String> = xs.iter().map(|&x| numeric_key(x)).collect();
        let mut sorted = keys.clone();
        sorted.sort();
        assert_eq!(keys, sorted);
    }

    #[test]
    fn csv_fields_with_commas_or_quotes_are_quoted() {
        assert_eq!(field("TRT"), "TRT");
        assert_eq!(field("Δ = 1, Λ = 1"), "\"Δ = 1, Λ = 1\"");
        assert_eq!(field("a\"b"), "\"a\"\"b\"");
    }
}
