//! The sweep service API (issue "The sweep service, API"): curves, series, snapshots, dry
//! runs, pagination, DELETE, limits, OpenAPI, metrics. Real SQLite file, real HTTP.
mod common;

use common::*;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Duration;

fn submit(url: &str, body: &Value) -> Value {
    let (status, v) = post(url, "/api/sweeps", body);
    assert_eq!(status, 201, "{v}");
    v
}

fn two_by_three(url: &str) -> String {
    let v = submit(url, &json!({"name": "2x3", "base": tiny_base(3.0), "axes": {"ca": [5, 10], "lambda": [1, 2, 4]}}));
    let id = v["id"].as_str().unwrap().to_string();
    wait_sweep_done(url, &id, Duration::from_secs(120));
    id
}

#[test]
fn curves_series_and_snapshots_of_a_finished_sweep() {
    let s = spawn_app(2);
    let id = two_by_three(&s.url);
    let (st, c) = get(&s.url, &format!("/api/sweeps/{id}/curve?x=lambda&y=eta"));
    assert_eq!(st, 200, "{c}");
    let series = c["series"].as_array().unwrap();
    assert_eq!(series.len(), 2, "one series per Ca");
    for sr in series {
        assert!(sr["fixed"]["ca"].is_number() && sr["fixed"]["r0"] == 6, "{sr}");
        let xs: Vec<f64> = sr["points"].as_array().unwrap().iter().map(|p| p["x"].as_f64().unwrap()).collect();
        assert_eq!(xs, vec![1.0, 2.0, 4.0], "sorted by x");
        for p in sr["points"].as_array().unwrap() {
            assert!(p["y"].as_f64().unwrap().is_finite() && p["y_err"].as_f64().unwrap().is_finite(), "{p}");
            assert!(p["regime"].is_string() && p["state"] == "succeeded" && p["job_id"].is_string());
        }
    }
    let (st, by_ca) = get(&s.url, &format!("/api/sweeps/{id}/curve?x=ca&y=eta_star"));
    assert_eq!(st, 200);
    assert_eq!(by_ca["series"].as_array().unwrap().len(), 3);
    assert!(by_ca["series"].as_array().unwrap().iter().all(|s| s["points"].as_array().unwrap().len() == 2));
    let (st, bad) = get(&s.url, &format!("/api/sweeps/{id}/curve?x=nonsense"));
    assert_eq!((st, bad["field"].as_str()), (422, Some("x")), "{bad}");
    // CSV with the documented columns: the fixed parameters, x, y, y_err, regime, state, job_id.
    let csv = ureq::get(format!("{}/api/sweeps/{id}/curve?x=lambda&y=eta&format=csv", s.url))
        .call()
        .unwrap()
        .body_mut()
        .read_to_string()
        .unwrap();
    let header = csv.lines().next().unwrap();
    assert!(header.ends_with("x,y,y_err,regime,state,job_id"), "{header}");
    assert!(header.starts_with("ca,"), "{header}");
    assert_eq!(csv.lines().count(), 1 + 6);
    // Series and snapshot of one job.
    let job = get(&s.url, &format!("/api/sweeps/{id}")).1["jobs"][0].as_str().unwrap().to_string();
    let (st, ser) = get(&s.url, &format!("/api/jobs/{job}/series"));
    assert_eq!(st, 200);
    let n = ser["strain"].as_array().unwrap().len();
    assert!(n > 10);
    for k in ["eta_star", "eta", "theta"] {
        assert_eq!(ser[k].as_array().unwrap().len(), n, "{k}");
    }
    assert_eq!(ser["theta"][0].as_array().unwrap().len(), 1, "one angle per vesicle");
    let (st, snap) = get(&s.url, &format!("/api/jobs/{job}/snapshot?fields=pressure"));
    assert_eq!(st, 200, "{snap}");
    for k in ["strain", "lx", "ly", "vesicles", "fields"] {
        assert!(snap.get(k).is_some(), "{k}");
    }
    let (nx, ny) = (snap["lx"].as_u64().unwrap(), snap["ly"].as_u64().unwrap());
    let p = &snap["fields"]["pressure"];
    assert_eq!(p["data"].as_array().unwrap().len() as u64, nx * ny);
    assert!(snap["fields"].get("velocity").is_none(), "only the requested fields");
    assert_eq!(snap["vesicles"][0]["x"].as_array().unwrap().len(), snap["vesicles"][0]["y"].as_array().unwrap().len());
    let (st, e) = get(&s.url, &format!("/api/jobs/{job}/snapshot?fields=vorticity"));
    assert_eq!((st, e["field"].as_str()), (422, Some("fields")));
}

#[test]
fn dry_run_stores_nothing_and_counts_like_the_real_submission() {
    let s = spawn_app(1);
    let body = json!({"name": "dry", "base": tiny_base(2.0), "axes": {"lambda": [1, 2], "ca": [1, 5, 10]}});
    let (st, d) = post(&s.url, "/api/sweeps?dry_run=true", &body);
    assert_eq!(st, 200, "{d}");
    assert_eq!(d["jobs"], 6);
    assert_eq!(d["points"].as_array().unwrap().len(), 6);
    assert!(d["points"][0]["derived"]["ly"].as_u64().unwrap() > 0);
    assert!(d["estimated_cpu_seconds"].as_f64().unwrap() > 0.0);
    assert_eq!(get(&s.url, "/api/sweeps").1["total"], 0, "nothing stored");
    let real = submit(&s.url, &body);
    assert_eq!(real["jobs"], d["jobs"]);
}

#[test]
fn pagination_delete_and_limits() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = test_config(dir.path(), 0); // no workers: jobs stay queued
    cfg.max_jobs_per_sweep = 5;
    cfg.max_cells = 5000;
    cfg.max_body_bytes = 4096;
    let s = spawn_app_with(cfg, Arc::new(rheosweep::worker::SimulationRunner), Some(dir));
    let mut ids = Vec::new();
    for i in 0..3 {
        ids.push(
            submit(&s.url, &json!({"name": format!("s{i}"), "base": tiny_base(2.0), "axes": {"lambda": [1, 2 + i]}}))
                ["id"]
                .as_str()
                .unwrap()
                .to_string(),
        );
    }
    let (st, page) = get(&s.url, "/api/sweeps?limit=2&offset=0");
    assert_eq!(st, 200);
    assert_eq!((page["total"].as_u64(), page["sweeps"].as_array().unwrap().len()), (Some(3), 2));
    let page2 = get(&s.url, "/api/sweeps?limit=2&offset=2").1;
    assert_eq!(page2["sweeps"].as_array().unwrap().len(), 1);
    let first = &page["sweeps"][0];
    for k in ["id", "name", "created_at", "counts", "progress"] {
        assert!(first.get(k).is_some(), "{k}");
    }
    assert_eq!(get(&s.url, "/api/sweeps?limit=0").0, 422);
    // DELETE: λ = 1 is shared by all three sweeps and survives; s0's own λ = 2 goes.
    let jobs0 = get(&s.url, &format!("/api/sweeps/{}", ids[0])).1["jobs"].clone();
    let resp = ureq::Agent::config_builder()
        .http_status_as_error(false)
        .build()
        .new_agent()
        .delete(format!("{}/api/sweeps/{}", s.url, ids[0]))
        .call()
        .unwrap();
    assert_eq!(resp.status().as_u16(), 200);
    assert_eq!(get(&s.url, &format!("/api/sweeps/{}", ids[0])).0, 404);
    assert_eq!(get(&s.url, &format!("/api/jobs/{}", jobs0[0].as_str().unwrap())).0, 200, "shared job kept");
    assert_eq!(get(&s.url, &format!("/api/jobs/{}", jobs0[1].as_str().unwrap())).0, 404, "own job deleted");
    // Limits: jobs per sweep, lattice size, body size — each with the limit in the message.
    let (st, e) =
        post(&s.url, "/api/sweeps", &json!({"base": tiny_base(2.0), "axes": {"lambda": [1, 2, 3], "ca": [1, 2]}}));
    assert_eq!(st, 422, "{e}");
    assert!(e["message"].as_str().unwrap().contains('5'), "{e}");
    let (st, e) = post(&s.url, "/api/sweeps", &json!({"base": {"r0": 10}}));
    assert_eq!(st, 422, "{e}");
    assert_eq!(e["field"], "base.r0");
    assert!(e["message"].as_str().unwrap().contains("5000"), "{e}");
    let big = json!({"name": "x".repeat(5000)});
    let (st, e) = post(&s.url, "/api/sweeps", &big);
    assert_eq!(st, 413, "{e}");
    assert!(e["message"].as_str().unwrap().contains("4096"), "{e}");
}

/// Checks `value` against an OpenAPI schema: required keys present, no keys the schema lacks,
/// and the JSON types of typed properties (objects recurse, `$ref`s resolve).
fn conforms(value: &Value, schema: &Value, doc: &Value, path: &str) -> Result<(), String> {
    let schema = match schema.get("$ref").and_then(|r| r.as_str()) {
        Some(r) => doc.pointer(r.trim_start_matches('#')).ok_or(format!("{path}: unresolved {r}"))?,
        None => schema,
    };
    if let Some(any) = schema.get("oneOf").or_else(|| schema.get("anyOf")).and_then(|a| a.as_array()) {
        return if any.iter().any(|s| conforms(value, s, doc, path).is_ok()) {
            Ok(())
        } else {
            Err(format!("{path}: matches no alternative"))
        };
    }
    let types: Vec<&str> = match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts.iter().filter_map(|t| t.as_str()).collect(),
        _ => return Ok(()),
    };
    let ok = types.iter().any(|t| match *t {
        "null" => value.is_null(),
        "object" => value.is_object(),
        "array" => value.is_array(),
        "string" => value.is_string(),
        "integer" => value.is_i64() || value.is_u64(),
        "number" => value.is_number(),
        "boolean" => value.is_boolean(),
        _ => true,
    });
    if !ok {
        return Err(format!("{path}: {value} is not {types:?}"));
    }
    if let (Some(obj), Some(props)) = (value.as_object(), schema.get("properties").and_then(|p| p.as_object())) {
        for req in schema.get("required").and_then(|r| r.as_array()).into_iter().flatten() {
            let k = req.as_str().unwrap();
            if !obj.contains_key(k) {
                return Err(format!("{path}: missing required {k}"));
            }
        }
        for (k, v) in obj {
            let sub = props.get(k).ok_or(format!("{path}: {k} is not in the schema"))?;
            conforms(v, sub, doc, &format!("{path}.{k}"))?;
        }
    }
    if let (Some(items), Some(arr)) = (schema.get("items"), value.as_array()) {
        for (i, v) in arr.iter().enumerate().take(5) {
            conforms(v, items, doc, &format!("{path}[{i}]"))?;
        }
    }
    Ok(())
}

fn response_schema<'a>(doc: &'a Value, path: &str, method: &str, status: &str) -> &'a Value {
    &doc["paths"][path][method]["responses"][status]["content"]["application/json"]["schema"]
}

#[test]
fn the_openapi_document_describes_what_the_server_answers() {
    let s = spawn_app(2);
    let (st, doc) = get(&s.url, "/api/openapi.json");
    assert_eq!(st, 200);
    assert!(doc["openapi"].as_str().unwrap().starts_with("3."));
    let created = submit(&s.url, &json!({"name": "oa", "base": tiny_base(2.0), "axes": {"lambda": [1, 3]}}));
    conforms(&created, response_schema(&doc, "/api/sweeps", "post", "201"), &doc, "created").unwrap();
    let id = created["id"].as_str().unwrap();
    wait_sweep_done(&s.url, id, Duration::from_secs(60));
    let cases = [
        ("/health".to_string(), "/health"),
        (format!("/api/sweeps/{id}"), "/api/sweeps/{id}"),
        ("/api/sweeps".to_string(), "/api/sweeps"),
        (format!("/api/sweeps/{id}/curve?x=lambda"), "/api/sweeps/{id}/curve"),
    ];
    for (url, templ) in cases {
        let (st, v) = get(&s.url, &url);
        assert_eq!(st, 200);
        conforms(&v, response_schema(&doc, templ, "get", "200"), &doc, templ).unwrap();
    }
    let job = get(&s.url, &format!("/api/sweeps/{id}")).1["jobs"][0].as_str().unwrap().to_string();
    let (_, jv) = get(&s.url, &format!("/api/jobs/{job}"));
    conforms(&jv, response_schema(&doc, "/api/jobs/{id}", "get", "200"), &doc, "job").unwrap();
    let (_, e) = get(&s.url, "/api/jobs/nope");
    conforms(&e, response_schema(&doc, "/api/jobs/{id}", "get", "404"), &doc, "error").unwrap();
    // The checker can fail: a response with an extra key does not conform.
    let mut extra = jv.clone();
    extra["surprise"] = json!(1);
    assert!(conforms(&extra, response_schema(&doc, "/api/jobs/{id}", "get", "200"), &doc, "job").is_err());
}

#[test]
fn metrics_expose_jobs_queue_throughput_and_http_statuses() {
    let s = spawn_app(1);
    let v = submit(&s.url, &json!({"base": tiny_base(2.0)}));
    wait_sweep_done(&s.url, v["id"].as_str().unwrap(), Duration::from_secs(60));
    let _ = get(&s.url, "/api/jobs/nope");
    let text = ureq::get(format!("{}/metrics", s.url)).call().unwrap().body_mut().read_to_string().unwrap();
    assert!(text.contains("rheosweep_jobs{state=\"succeeded\"} 1"), "{text}");
    assert!(text.contains("rheosweep_queue_depth 0"));
    let updates: f64 = text
        .lines()
        .find(|l| l.starts_with("rheosweep_lattice_updates_total"))
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert!(updates > 1e5, "lattice updates counted: {updates}");
    assert!(text.contains("rheosweep_http_responses_total{status=\"404\"} 1"), "{text}");
    assert!(text.contains("rheosweep_lattice_updates_per_second"));
}
