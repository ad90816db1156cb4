//! η(Λ)-style curves from a sweep (DESIGN.md §5): points grouped into series by the values of
//! the other axes (and the base), sorted by x; string axes (e.g. `collision`) only group.
//! With `aggregate=seed` replicate seeds collapse into one point: their mean and the standard
//! error of that mean.
use serde::Serialize;
use serde_json::{Map, Value};
use std::collections::BTreeMap;

/// Quantities a curve can plot.
pub const Y_KEYS: [&str; 5] = ["eta", "eta_star", "theta_mean", "free_layer", "tumbling_fraction"];

/// One job of the sweep, as the curve needs it.
#[derive(Debug, Clone)]
pub struct PointInput {
    /// Values of the axes at this point.
    pub coords: Map<String, Value>,
    /// Job state (`succeeded`, …).
    pub state: String,
    /// The job's result, when succeeded.
    pub result: Option<Value>,
    /// Job id.
    pub job_id: String,
}

/// One plotted point.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct CurvePoint {
    /// Abscissa (the value of the x axis).
    pub x: f64,
    /// Ordinate (null until the job succeeded).
    pub y: Option<f64>,
    /// Its standard error (null when not known).
    pub y_err: Option<f64>,
    /// Regime of the run (null until known).
    pub regime: Option<String>,
    /// Job state (aggregated points: the least advanced one).
    pub state: String,
    /// Job id (null for aggregated points).
    pub job_id: Option<String>,
    /// Replicates averaged (1 without aggregation).
    pub n: usize,
}

/// Points sharing the values of all other parameters.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct CurveSeries {
    /// The parameters held fixed along this series (base and the other axes).
    #[schema(value_type = Object)]
    pub fixed: Map<String, Value>,
    /// Points sorted by x.
    pub points: Vec<CurvePoint>,
}

/// A curve.
#[derive(Debug, Clone, PartialEq, Serialize, utoipa::ToSchema)]
pub struct Curve {
    /// The x axis.
    pub x: String,
    /// The plotted quantity.
    pub y: String,
    /// Aggregation applied (`seed`), if any.
    pub aggregate: Option<String>,
    /// The series.
    pub series: Vec<CurveSeries>,
}

/// Why a curve cannot be built (the field at fault and the message).
#[derive(Debug, Clone, PartialEq)]
pub struct CurveError {
    /// `x`, `y` or `aggregate`.
    pub field: &'static str,
    /// Why.
    pub message: String,
}

fn y_err_key(y: &str) -> Option<&'static str> {
    match y {
        "eta" => Some("eta_stderr"),
        "eta_star" => Some("eta_star_stderr"),
        _ => None,
    }
}

fn state_rank(s: &str) -> u8 {
    match s {
        "failed" => 0,
        "cancelled" => 1,
        "queued" => 2,
        "running" => 3,
        _ => 4,
    }
}

/// A series being built: its fixed parameters and its (x, point) pairs.
type Group<'a> = (Map<String, Value>, Vec<(f64, &'a PointInput)>);

/// Builds the curve of `y` against `x`. `axes` are the sweep's axes, `base` its base.
pub fn build(
    axes: &Map<String, Value>,
    base: &Map<String, Value>,
    points: &[PointInput],
    x: &str,
    y: &str,
    aggregate: Option<&str>,
) -> Result<Curve, CurveError> {
    let axis = axes.get(x).and_then(|v| v.as_array()).ok_or_else(|| CurveError {
        field: "x",
        message: format!("x must be one of the sweep's axes ({})", axes.keys().cloned().collect::<Vec<_>>().join(", ")),
    })?;
    if axis.iter().any(|v| !v.is_number()) {
        return Err(CurveError {
            field: "x",
            message: format!("axis {x:?} is not numeric; string axes only group series"),
        });
    }
    if !Y_KEYS.contains(&y) {
        return Err(CurveError { field: "y", message: format!("y must be one of {}", Y_KEYS.join(", ")) });
    }
    match aggregate {
        None => {}
        Some("seed") if axes.contains_key("seed") && x != "seed" => {}
        Some("seed") => {
            return Err(CurveError {
                field: "aggregate",
                message: "aggregate=seed needs a seed axis other than x".into(),
            })
        }
        Some(a) => {
            return Err(CurveError { field: "aggregate", message: format!("unknown aggregation {a:?} (known: seed)") })
        }
    }
    // Group by the fixed parameters (as canonical JSON text) and then by x.
    let mut groups: BTreeMap<String, Group> = BTreeMap::new();
    for p in points {
        let mut fixed = base.clone();
        for (k, v) in &p.coords {
            if k != x && !(aggregate == Some("seed") && k == "seed") {
                fixed.insert(k.clone(), v.clone());
            }
        }
        let xv = p.coords.get(x).and_then(|v| v.as_f64()).unwrap_or(f64::NAN);
        let key = Value::Object(fixed.clone()).to_string();
        groups.entry(key).or_insert_with(|| (fixed, Vec::new())).1.push((xv, p));
    }
    let series = groups
        .into_values()
        .map(|(fixed, mut pts)| {
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut out: Vec<CurvePoint> = Vec::new();
            let mut i = 0;
            while i < pts.len() {
                let mut j = i + 1;
                while aggregate.is_some() && j < pts.len() && pts[j].0 == pts[i].0 {
                    j += 1;
                }
                out.push(point(pts[i].0, &pts[i..j], y));
                i = j;
            }
            CurveSeries { fixed, points: out }
        })
        .collect();
    Ok(Curve { x: x.into(), y: y.into(), aggregate: aggregate.map(String::from), series })
}

fn point(x: f64, reps: &[(f64, &PointInput)], y: &str) -> CurvePoint {
    let value = |p: &PointInput, k: &str| p.result.as_ref().and_then(|r| r.get(k)).and_then(|v| v.as_f64());
    let state =
        reps.iter().map(|(_, p)| p.state.as_str()).min_by_key(|s| state_rank(s)).unwrap_or("queued").to_string();
    let regimes: Vec<String> =
        reps.iter().filter_map(|(_, p)| p.result.as_ref()?.get("regime")?.as_str().map(String::from)).collect();
    let regime = match regimes.first() {
        Some(r) if regimes.iter().all(|q| q == r) => Some(r.clone()),
        Some(_) => Some("mixed".to_string()),
        None => None,
    };
    if reps.len() == 1 {
        let p = reps[0].1;
        let done = p.state == "succeeded";
        return CurvePoint {
            x,
            y: if done { value(p, y) } else { None },
            y_err: if done { y_err_key(y).and_then(|k| value(p, k)) } else { None },
            regime,
            state,
            job_id: Some(p.job_id.clone()),
            n: 1,
        };
    }
    // Mean over the replicates that are done; standard error of the mean from their spread.
    let ys: Vec<f64> = reps.iter().filter(|(_, p)| p.state == "succeeded").filter_map(|(_, p)| value(p, y)).collect();
    let (mean, sem) = if ys.is_empty() {
        (None, None)
    } else {
        let m = ys.iter().sum::<f64>() / ys.len() as f64;
        let sem = (ys.len() > 1).then(|| {
            (ys.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (ys.len() as f64 - 1.0) / ys.len() as f64).sqrt()
        });
        (Some(m), sem)
    };
    CurvePoint { x, y: mean, y_err: sem, regime, state, job_id: None, n: reps.len() }
}

/// CSV: the fixed parameters (union of keys, sorted), x, y, y_err, regime, state, job_id.
pub fn to_csv(c: &Curve) -> String {
    let mut keys: Vec<String> = c.series.iter().flat_map(|s| s.fixed.keys().cloned()).collect();
    keys.sort();
    keys.dedup();
    let cell = |v: Option<&Value>| match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) => s.clone(),
        Some(v) => v.to_string(),
    };
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    let mut out = keys
        .iter()
        .map(|k| k.as_str())
        .chain(["x", "y", "y_err", "regime", "state", "job_id"])
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for s in &c.series {
        for p in &s.points {
            let mut row: Vec<String> = keys.iter().map(|k| cell(s.fixed.get(k))).collect();
            row.extend([
                p.x.to_string(),
                opt(p.y),
                opt(p.y_err),
                p.regime.clone().unwrap_or_default(),
                p.state.clone(),
                p.job_id.clone().unwrap_or_default(),
            ]);
            out.push_str(&row.join(","));
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn pt(ca: f64, lambda: f64, seed: u64, eta: Option<f64>) -> PointInput {
        let coords = json!({"ca": ca, "lambda": lambda, "seed": seed}).as_object().unwrap().clone();
        PointInput {
            coords,
            state: if eta.is_some() { "succeeded".into() } else { "queued".into() },
            result: eta.map(|e| json!({"eta": e, "eta_stderr": 0.01, "regime": "tank_treading"})),
            job_id: format!("{ca}-{lambda}-{seed}"),
        }
    }

    fn axes() -> Map<String, Value> {
        json!({"ca": [1.0, 10.0], "lambda": [4.0, 1.0, 2.0], "seed": [1, 2]}).as_object().unwrap().clone()
    }

    #[test]
    fn series_group_by_the_other_axes_and_sort_by_x() {
        let pts: Vec<PointInput> =
            [1.0, 10.0].iter().flat_map(|&ca| [4.0, 1.0, 2.0].map(move |l| pt(ca, l, 1, Some(ca + l)))).collect();
        let base = json!({"n_vesicles": 1}).as_object().unwrap().clone();
        let c = build(&axes(), &base, &pts, "lambda", "eta", None).unwrap();
        assert_eq!(c.series.len(), 2);
        assert_eq!(c.series[0].fixed["n_vesicles"], 1);
        let xs: Vec<f64> = c.series[0].points.iter().map(|p| p.x).collect();
        assert_eq!(xs, vec![1.0, 2.0, 4.0]);
        assert_eq!(c.series[0].points[0].y_err, Some(0.01));
        let by_ca = build(&axes(), &base, &pts, "ca", "eta", None).unwrap();
        assert_eq!((by_ca.series.len(), by_ca.series[0].points.len()), (3, 2));
        assert_eq!(build(&axes(), &base, &pts, "nonsense", "eta", None).unwrap_err().field, "x");
        assert_eq!(build(&axes(), &base, &pts, "lambda", "speed", None).unwrap_err().field, "y");
    }

    #[test]
    fn unfinished_points_have_null_y_and_their_state() {
        let pts = vec![pt(1.0, 1.0, 1, None), pt(1.0, 2.0, 1, Some(2.5))];
        let c = build(&axes(), &Map::new(), &pts, "lambda", "eta", None).unwrap();
        assert_eq!(c.series[0].points[0].y, None);
        assert_eq!(c.series[0].points[0].state, "queued");
        assert_eq!(c.series[0].points[1].y, Some(2.5));
    }

    #[test]
    fn aggregating_seeds_gives_the_mean_and_its_standard_error() {
        let pts = vec![pt(1.0, 1.0, 1, Some(2.0)), pt(1.0, 1.0, 2, Some(3.0)), pt(1.0, 2.0, 1, Some(5.0))];
        let c = build(&axes(), &Map::new(), &pts, "lambda", "eta", Some("seed")).unwrap();
        let p = &c.series[0].points[0];
        assert_eq!((p.y, p.n), (Some(2.5), 2));
        // sd of {2, 3} is 1/√2; sem = sd/√2 = 0.5.
        assert!((p.y_err.unwrap() - 0.5).abs() < 1e-12);
        // A single replicate keeps the run's own standard error.
        assert_eq!(c.series[0].points[1].y_err, Some(0.01));
        let csv = to_csv(&c);
        assert!(csv.starts_with("ca,x,y,y_err,regime,state,job_id\n"), "{csv}");
    }
}
