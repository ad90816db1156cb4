//! Sweeps: a spec (base parameters × axes) becomes points, each a canonical parameter set
//! with its identity (DESIGN.md §5: a hash of the canonical parameters and the core version).
pub mod curve;

use crate::input::{params_checked, Accuracy, Fault, FieldError};
use serde_json::{Map, Value};
use sha2::{Digest, Sha256};
use uuid::Uuid;
use vesicle_lbm::params::Derived;
use vesicle_lbm::simulation::CORE_VERSION;
use vesicle_lbm::Params;

/// Limits a spec must respect (from the server configuration).
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Jobs per sweep.
    pub max_jobs_per_sweep: usize,
    /// Lattice nodes per job.
    pub max_cells: usize,
}

/// A parsed sweep submission.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepSpec {
    /// Display name.
    pub name: String,
    /// Parameters shared by all points.
    pub base: Map<String, Value>,
    /// Axes: parameter key → values (key order is the object's sorted order).
    pub axes: Vec<(String, Vec<Value>)>,
    /// Queue priority (higher first).
    pub priority: i64,
    /// Accuracy preset for points without `r0`.
    pub accuracy: Option<Accuracy>,
}

/// One point of a sweep, ready to become a job.
#[derive(Debug, Clone)]
pub struct Point {
    /// Index in the sweep (row-major over the axes).
    pub index: usize,
    /// The values of the axes at this point.
    pub coords: Map<String, Value>,
    /// Canonical parameters (defaults and accuracy applied, φ resolved to N).
    pub params: Params,
    /// Lattice values.
    pub derived: Derived,
    /// Warnings of this point.
    pub warnings: Vec<String>,
    /// sha256 hex of the identity string.
    pub identity: String,
    /// Job id (UUID v5 of the identity).
    pub job_id: Uuid,
    /// Lattice updates of the whole run.
    pub cost: f64,
}

const SPEC_KEYS: [&str; 5] = ["name", "base", "axes", "priority", "accuracy"];
/// Namespace of job ids (UUID v5).
const JOB_NAMESPACE: Uuid = Uuid::from_u128(0x5e1c_a7e0_9a11_4c0d_8b6e_72d1_4e0f_b3a5);
/// At most this many point errors are reported.
const MAX_REPORTED: usize = 20;

fn malformed(field: &str, msg: impl Into<String>) -> FieldError {
    FieldError::new(field, msg, Fault::Malformed)
}

fn invalid(field: &str, msg: impl Into<String>) -> FieldError {
    FieldError::new(field, msg, Fault::Invalid)
}

/// Parses and checks the shape of a submission (not yet the values of every point).
pub fn parse_spec(body: &Value, limits: &Limits) -> Result<SweepSpec, Vec<FieldError>> {
    let obj = body.as_object().ok_or_else(|| vec![malformed("", "the body must be a JSON object")])?;
    let mut errors = Vec::new();
    for k in obj.keys() {
        if !SPEC_KEYS.contains(&k.as_str()) {
            errors.push(invalid(k, format!("unknown key (known: {})", SPEC_KEYS.join(", "))));
        }
    }
    let name = match obj.get("name") {
        None | Some(Value::Null) => "sweep".to_string(),
        Some(Value::String(s)) if s.chars().count() > 200 => {
            errors.push(invalid("name", format!("at most 200 characters, got {}", s.chars().count())));
            String::new()
        }
        Some(Value::String(s)) if s.chars().any(|c| c.is_control()) => {
            errors.push(invalid("name", "must not contain control characters"));
            String::new()
        }
        Some(Value::String(s)) => s.clone(),
        Some(_) => {
            errors.push(malformed("name", "must be a string"));
            String::new()
        }
    };
    let base = match obj.get("base") {
        None | Some(Value::Null) => Map::new(),
        Some(Value::Object(m)) => m.clone(),
        Some(_) => {
            errors.push(malformed("base", "must be an object of parameters"));
            Map::new()
        }
    };
    let mut axes = Vec::new();
    match obj.get("axes") {
        None | Some(Value::Null) => {}
        Some(Value::Object(m)) => {
            for (k, v) in m {
                let field = format!("axes.{k}");
                if !vesicle_lbm::params::KEYS.contains(&k.as_str()) {
                    errors.push(invalid(&field, "unknown parameter"));
                    continue;
                }
                match v {
                    Value::Array(vals) if vals.is_empty() => {
                        errors.push(invalid(&field, "an axis needs at least one value"))
                    }
                    Value::Array(vals) if vals.len() > limits.max_jobs_per_sweep => errors.push(invalid(
                        &field,
                        format!(
                            "{} values exceed the limit of {} jobs per sweep",
                            vals.len(),
                            limits.max_jobs_per_sweep
                        ),
                    )),
                    Value::Array(vals) => axes.push((k.clone(), vals.clone())),
                    _ => errors.push(malformed(&field, "an axis must be an array of values")),
                }
            }
        }
        Some(_) => errors.push(malformed("axes", "must be an object mapping parameters to arrays of values")),
    }
    let priority = match obj.get("priority") {
        None | Some(Value::Null) => 0,
        Some(v) => match v.as_i64() {
            Some(p) if (-1000..=1000).contains(&p) => p,
            Some(p) => {
                errors.push(invalid("priority", format!("must be in [-1000, 1000], got {p}")));
                0
            }
            None => {
                errors.push(malformed("priority", "must be an integer"));
                0
            }
        },
    };
    let accuracy = match obj.get("accuracy") {
        None | Some(Value::Null) => None,
        Some(Value::String(s)) => match Accuracy::parse(s) {
            Some(a) => Some(a),
            None => {
                errors.push(invalid("accuracy", format!("must be draft, standard or paper, got {s:?}")));
                None
            }
        },
        Some(_) => {
            errors.push(malformed("accuracy", "must be a string"));
            None
        }
    };
    let jobs = axes.iter().fold(1usize, |n, (_, v)| n.saturating_mul(v.len()));
    if jobs > limits.max_jobs_per_sweep {
        errors.push(invalid(
            "axes",
            format!("{jobs} jobs exceed the limit of {} jobs per sweep", limits.max_jobs_per_sweep),
        ));
    }
    if errors.is_empty() {
        Ok(SweepSpec { name, base, axes, priority, accuracy })
    } else {
        Err(errors)
    }
}

/// The canonical parameters of a point: φ resolved to N, so `phi` and `n_vesicles` that give the
/// same vesicles are the same job.
fn canonical(mut p: Params, d: &Derived) -> Params {
    p.n_vesicles = Some(d.n_vesicles as u32);
    p.phi = None;
    p
}

/// sha256 hex of "vesicle-lbm VERSION" and the canonical JSON without `threads` (threads do not
/// change results: the determinism promise of DESIGN.md §4).
pub fn identity(p: &Params) -> String {
    let mut q = p.clone();
    q.threads = 1;
    let text = format!("vesicle-lbm {CORE_VERSION}\n{}", serde_json::to_string(&q).expect("params serialise"));
    let digest = Sha256::digest(text.as_bytes());
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The job id of an identity.
pub fn job_id(identity: &str) -> Uuid {
    Uuid::new_v5(&JOB_NAMESPACE, identity.as_bytes())
}

/// Indices along each axis of point `index` (row-major: the last axis varies fastest).
fn axis_indices(lens: &[usize], index: usize) -> Vec<usize> {
    let mut rem = index;
    let mut idx = vec![0; lens.len()];
    for (a, &n) in lens.iter().enumerate().rev() {
        idx[a] = rem % n.max(1);
        rem /= n.max(1);
    }
    idx
}

/// The axis values of point `index` of a sweep whose axes are `axes` (as stored).
pub fn coords_of(axes: &Map<String, Value>, index: usize) -> Map<String, Value> {
    let lens: Vec<usize> = axes.values().map(|v| v.as_array().map_or(1, |a| a.len())).collect();
    let idx = axis_indices(&lens, index);
    axes.iter()
        .zip(idx)
        .map(|((k, v), i)| (k.clone(), v.as_array().and_then(|a| a.get(i)).cloned().unwrap_or(Value::Null)))
        .collect()
}

/// Every point of the sweep, validated (values, derived limits, placement).
pub fn expand(spec: &SweepSpec, limits: &Limits) -> Result<Vec<Point>, Vec<FieldError>> {
    let mut points = Vec::new();
    let mut errors: Vec<FieldError> = Vec::new();
    let total = spec.axes.iter().map(|(_, v)| v.len()).product::<usize>();
    for index in 0..total {
        if errors.len() >= MAX_REPORTED {
            break;
        }
        let lens: Vec<usize> = spec.axes.iter().map(|(_, v)| v.len()).collect();
        let idx = axis_indices(&lens, index);
        let mut map = spec.base.clone();
        let mut coords = Map::new();
        for (a, (k, vals)) in spec.axes.iter().enumerate() {
            map.insert(k.clone(), vals[idx[a]].clone());
            coords.insert(k.clone(), vals[idx[a]].clone());
        }
        if let Some(acc) = spec.accuracy {
            acc.apply(&mut map);
        }
        // Field names point at where the value came from.
        let locate = |key: &str| -> String {
            let root = key.split('[').next().unwrap_or(key);
            match spec.axes.iter().position(|(k, _)| k == root) {
                Some(a) => format!("axes.{root}[{}]", idx[a]),
                None => format!("base.{key}"),
            }
        };
        let p = match params_checked(&map, "") {
            Ok(p) => p,
            Err(es) => {
                errors.extend(es.into_iter().map(|e| FieldError { field: locate(&e.field), ..e }));
                continue;
            }
        };
        let d = match p.derive() {
            Ok(d) => d,
            Err(es) => {
                errors.extend(es.into_iter().map(|e| invalid(&locate(&e.field), e.message)));
                continue;
            }
        };
        if d.lx * d.ly > limits.max_cells {
            errors.push(invalid(
                &locate("r0"),
                format!(
                    "the grid {}×{} = {} nodes exceeds the server's limit of {} nodes per job",
                    d.lx,
                    d.ly,
                    d.lx * d.ly,
                    limits.max_cells
                ),
            ));
            continue;
        }
        if let Err(e) = vesicle_lbm::placement::place(&p, &d) {
            errors.push(invalid(&locate(&e.field), e.message));
            continue;
        }
        let warnings = p.warnings(&d);
        let p = canonical(p, &d);
        let id = identity(&p);
        points.push(Point {
            index,
            coords,
            job_id: job_id(&id),
            identity: id,
            cost: (d.lx * d.ly) as f64 * d.steps_total as f64,
            params: p,
            derived: d,
            warnings,
        });
    }
    if errors.is_empty() {
        Ok(points)
    } else {
        Err(errors)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    const LIMITS: Limits = Limits { max_jobs_per_sweep: 100, max_cells: 1_000_000 };

    #[test]
    fn axes_expand_row_major_and_identities_are_canonical() {
        let spec = parse_spec(
            &json!({"name": "t", "base": {"r0": 10}, "axes": {"lambda": [1, 2, 4], "ca": [1, 10]}}),
            &LIMITS,
        )
        .unwrap();
        let pts = expand(&spec, &LIMITS).unwrap();
        assert_eq!(pts.len(), 6);
        // Keys are sorted (ca, lambda): lambda varies fastest.
        assert_eq!(pts[1].coords["lambda"], json!(2));
        assert_eq!(pts[3].coords["ca"], json!(10));
        // The stored axes give back the same coordinates.
        let stored = json!({"lambda": [1, 2, 4], "ca": [1, 10]});
        for p in &pts {
            assert_eq!(coords_of(stored.as_object().unwrap(), p.index), p.coords);
        }
        // phi = 2.5 % and n_vesicles = 1 are the same job; threads do not matter.
        let a = expand(&parse_spec(&json!({"base": {"r0": 10, "phi": 0.0251}}), &LIMITS).unwrap(), &LIMITS).unwrap();
        let b =
            expand(&parse_spec(&json!({"base": {"r0": 10, "n_vesicles": 1, "threads": 2}}), &LIMITS).unwrap(), &LIMITS)
                .unwrap();
        assert_eq!(a[0].job_id, b[0].job_id);
        assert_ne!(pts[0].job_id, pts[1].job_id);
    }

    #[test]
    fn errors_point_at_the_axis_value_or_base_key() {
        let e = expand(&parse_spec(&json!({"axes": {"lambda": [1, -1]}}), &LIMITS).unwrap(), &LIMITS).unwrap_err();
        assert_eq!(e[0].field, "axes.lambda[1]");
        let e = expand(&parse_spec(&json!({"base": {"swelling": 2}}), &LIMITS).unwrap(), &LIMITS).unwrap_err();
        assert_eq!(e[0].field, "base.swelling");
        let e = parse_spec(&json!({"axes": {"lambda": []}}), &LIMITS).unwrap_err();
        assert_eq!(e[0].field, "axes.lambda");
        let e = parse_spec(
            &json!({"axes": {"lambda": (0..11).collect::<Vec<_>>(), "ca": (0..10).collect::<Vec<_>>()}}),
            &LIMITS,
        )
        .unwrap_err();
        assert!(e[0].message.contains("100"), "{}", e[0].message);
        let e = parse_spec(&json!({"base": {"lambda": "x"}}), &LIMITS).map(|s| expand(&s, &LIMITS));
        assert_eq!(e.unwrap().unwrap_err()[0].fault, Fault::Malformed);
    }
}
