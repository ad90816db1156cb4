#!/usr/bin/env python3
"""Re-analyse the stored fig2 series of tumbling runs with the vesicle-lbm 0.3.0 estimator.

The fig2 runs at R0 = 20 were computed with core 0.2.0, whose error for a periodic η(t) came
from block averaging with blocks of two periods (or one-sample blocks when two such blocks did
not fit). This script repeats the 0.3.0 estimate (observables/statistics.rs::period_average,
as called by Simulation::estimate) on the very samples each run stopped at: MSER-5 start after
γt = 10, period from the drift of θ (180°/|dθ/dγt|), the last k ≥ 4 whole periods, error from
the per-period means times 1 + 0.6/(k − 1), combined with the drift of the period means.

    python3 benches/reanalysis/fig2_periods.py DB.sqlite > docs/reproduction/fig2-periods.csv

DB is the server's SQLite file holding the fig2 jobs (tables jobs, series, results). numpy only.
"""
import json
import sqlite3
import sys

import numpy as np


def mser(x):
    y = [x[i * 5:(i + 1) * 5].mean() for i in range(len(x) // 5)]
    nb = len(y)
    if nb < 4:
        return 0
    best = (np.inf, 0)
    for d in range(nb // 2 + 1):
        t = np.array(y[d:])
        score = np.sum((t - t.mean()) ** 2) / (nb - d) ** 2
        if score < best[0]:
            best = (score, d)
    return best[1] * 5


def slope(x, y):
    mx = x.mean()
    return np.sum((x - mx) * (y - y.mean())) / np.sum((x - mx) ** 2)


def period_average(x, spp):
    k = int(np.floor(len(x) / spp))
    if k < 4:
        return None
    end = len(x)

    def bound(i):
        return int(max(0, round(end - (k - i) * spp)))

    pm = np.array([x[bound(i):min(bound(i + 1), end)].mean() for i in range(k)])
    mp = pm.mean()
    var = np.sum((pm - mp) ** 2) / (k - 1)
    idx = np.arange(k) - (k - 1) / 2
    drift = abs(np.sum(idx * (pm - mp)) / np.sum(idx ** 2)) / spp * (end - bound(0)) / 12 ** 0.5
    return x[bound(0):].mean(), np.hypot((1 + 0.6 / (k - 1)) * (var / k) ** 0.5, drift), k


def main(db):
    con = sqlite3.connect(db)
    rows = con.execute(
        "SELECT j.params, s.series, r.result FROM jobs j JOIN series s ON s.job_id = j.id "
        "JOIN results r ON r.job_id = j.id WHERE json_extract(j.params, '$.r0') = 20"
    ).fetchall()
    print("collision,lambda,periods,period,eta_0.2.0,eta_stderr_0.2.0,eta_0.3.0,eta_stderr_0.3.0")
    out = []
    for params, series, result in rows:
        p, s, r = json.loads(params), json.loads(series), json.loads(result)
        if r["regime"] != "tumbling":
            continue
        t, es = np.array(s["strain"]), np.array(s["eta_star"])
        # The series stores θ wrapped to (−90°, 90°]; unwrap with period 180°.
        th = np.degrees(np.unwrap(np.radians(np.array(s["theta"]).reshape(-1)) * 2) / 2)
        dt = p["sample_every"]
        i0 = int(np.argmax(t > 10.0))
        start = i0 + mser(es[i0:])
        period = 180.0 / -slope(t[start:], th[start:])
        est = period_average(es[start:], period / dt)
        phi = r["phi"]
        m, se, k = est if est else (np.nan, np.nan, 0)
        out.append((p["collision"], p["lambda"], k, period, r["eta"], r["eta_stderr"], (m - 1) / phi, se / phi))
    for row in sorted(out):
        print("%s,%g,%d,%.3f,%.6f,%.6f,%.6f,%.6f" % row)


if __name__ == "__main__":
    main(sys.argv[1])
