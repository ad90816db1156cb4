//! The stability map as a table (Markdown) and a picture (SVG, PNG): docs/stability.md.
use super::stability::{full_grid, Record, StabilityCase, Verdict};
use std::collections::BTreeMap;
use std::fmt::Write;
use vesicle_lbm::DeltaKernel;

const KERNELS: [DeltaKernel; 2] = [DeltaKernel::Peskin4, DeltaKernel::Linear2];
const PHIS: [f64; 3] = [0.025, 0.15, 0.30];
const TAUS: [f64; 4] = [0.51, 0.6, 1.0, 2.0];
const RES: [f64; 3] = [0.05, 0.5, 5.0];
const CAS: [f64; 5] = [0.05, 0.5, 10.0, 100.0, 1000.0];
const LAMBDAS: [f64; 5] = [0.1, 1.0, 20.0, 50.0, 100.0];

fn find<'a>(records: &'a [Record], c: &StabilityCase) -> Option<&'a Record> {
    records.iter().rev().find(|r| r.case == *c)
}

/// A rejection or instability reason with its numbers replaced by `#` (not the digits of
/// names such as R0 or peskin4), to group alike reasons.
fn reason_class(reason: &str) -> String {
    let mut out = String::new();
    let mut in_num = false;
    let mut prev = ' ';
    for ch in reason.chars() {
        let starts = ch.is_ascii_digit() && !(prev.is_alphanumeric() || prev == '_');
        if starts || (in_num && (ch.is_ascii_digit() || ch == '.' || ch == 'e' || ch == '-')) {
            if !in_num {
                out.push('#');
            }
            in_num = true;
        } else {
            in_num = false;
            out.push(ch);
        }
        prev = ch;
    }
    out
}

/// The separate checks of a rejection: the joined messages are `field: message` parts separated
/// by "; ", and a message may itself hold "; " (its advice), which stays with its part.
fn rejection_parts(reason: &str) -> Vec<String> {
    let mut parts: Vec<String> = Vec::new();
    for frag in reason.split("; ") {
        let is_field = frag
            .split_once(": ")
            .is_some_and(|(f, _)| !f.is_empty() && f.chars().all(|c| c.is_ascii_alphanumeric() || "_.[]".contains(c)));
        match parts.last_mut() {
            Some(last) if !is_field => {
                last.push_str("; ");
                last.push_str(frag);
            }
            _ => parts.push(frag.to_string()),
        }
    }
    parts
}

/// Markdown: totals, outcomes per (kernel, φ) × τ_out, every unstable case, rejection reasons.
pub fn table(records: &[Record]) -> String {
    let grid = full_grid();
    let done: Vec<&Record> = grid.iter().filter_map(|c| find(records, c)).collect();
    let count = |name: &str| done.iter().filter(|r| r.verdict.name() == name).count();
    let mut s = String::new();
    let cpu: f64 = done.iter().map(|r| r.seconds).sum();
    let _ = writeln!(
        s,
        "{} of {} cases finished ({:.1} CPU h): {} completed, {} rejected, {} unstable; {} not run yet.\n",
        done.len(),
        grid.len(),
        cpu / 3600.0,
        count("completed"),
        count("rejected"),
        count("unstable"),
        grid.len() - done.len()
    );
    let _ = writeln!(s, "Completed / rejected / unstable (of 75 cases each: Λ × Ca × Re):\n");
    let _ = write!(s, "| kernel | φ |");
    for t in TAUS {
        let _ = write!(s, " τ_out = {t} |");
    }
    let _ = writeln!(s, "\n|---|---|---|---|---|---|");
    for k in KERNELS {
        for phi in PHIS {
            let _ = write!(s, "| {} | {:.1} % |", k.name(), phi * 100.0);
            for tau in TAUS {
                let cell: Vec<&&Record> =
                    done.iter().filter(|r| r.case.kernel == k && r.case.phi == phi && r.case.tau_out == tau).collect();
                let n = |name: &str| cell.iter().filter(|r| r.verdict.name() == name).count();
                let missing = 75 - cell.len();
                let extra = if missing > 0 { format!(" ({missing} to run)") } else { String::new() };
                let _ = write!(s, " {} / {} / {}{extra} |", n("completed"), n("rejected"), n("unstable"));
            }
            let _ = writeln!(s);
        }
    }
    let unstable: Vec<&&Record> = done.iter().filter(|r| r.verdict.name() == "unstable").collect();
    let _ = writeln!(s, "\nUnstable cases ({}):\n", unstable.len());
    if !unstable.is_empty() {
        let _ = writeln!(s, "| Λ | Ca | Re | τ_out | φ | kernel | reason | step |\n|---|---|---|---|---|---|---|---|");
        for r in &unstable {
            if let Verdict::Unstable { reason, step } = &r.verdict {
                let c = r.case;
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {reason} | {step} |",
                    c.lambda,
                    c.ca,
                    c.re,
                    c.tau_out,
                    c.phi,
                    c.kernel.name()
                );
            }
        }
    }
    let mut reasons: BTreeMap<String, usize> = BTreeMap::new();
    for r in &done {
        if let Verdict::Rejected { reason } = &r.verdict {
            for part in rejection_parts(reason) {
                *reasons.entry(reason_class(&part)).or_default() += 1;
            }
        }
    }
    let _ = writeln!(s, "\nRejection reasons (a case may have several; numbers shown as #):\n");
    let _ = writeln!(s, "| reason | cases |\n|---|---|");
    let mut by_count: Vec<(String, usize)> = reasons.into_iter().collect();
    by_count.sort_by_key(|b| std::cmp::Reverse(b.1));
    for (reason, n) in by_count {
        let _ = writeln!(s, "| {} | {n} |", reason.replace('|', "\\|"));
    }
    s
}

/// The map: one panel per (kernel, φ) row and τ_out column; in a panel, Re upwards and
/// Ca × Λ across (Λ varies fastest). Green completed, grey rejected, red unstable, white not
/// run yet.
pub fn map_svg(records: &[Record]) -> String {
    const CELL: f64 = 11.0;
    const LEFT: f64 = 190.0;
    const TOP: f64 = 70.0;
    const GAP_X: f64 = 22.0;
    const GAP_Y: f64 = 26.0;
    let pw = CELL * (CAS.len() * LAMBDAS.len()) as f64;
    let ph = CELL * RES.len() as f64;
    let width = LEFT + TAUS.len() as f64 * (pw + GAP_X) + 20.0;
    let height = TOP + (KERNELS.len() * PHIS.len()) as f64 * (ph + GAP_Y) + 90.0;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" viewBox="0 0 {width} {height}" font-family="DejaVu Sans, sans-serif" font-size="11">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{LEFT}" y="22" font-size="15">Stability map at R0 = 10: each case capped at 30 strain units or 2·10⁵ steps</text>"#
    );
    for (j, tau) in TAUS.iter().enumerate() {
        let x = LEFT + j as f64 * (pw + GAP_X);
        let _ = writeln!(
            s,
            r#"<text x="{}" y="{}" text-anchor="middle" font-size="12">τ_out = {tau}</text>"#,
            x + pw / 2.0,
            TOP - 24.0
        );
    }
    for (ki, k) in KERNELS.iter().enumerate() {
        for (pi, phi) in PHIS.iter().enumerate() {
            let row = ki * PHIS.len() + pi;
            let y0 = TOP + row as f64 * (ph + GAP_Y);
            let _ = writeln!(
                s,
                r#"<text x="8" y="{}" font-size="12">{}, φ = {:.1} %</text>"#,
                y0 + ph / 2.0 + 4.0,
                k.name(),
                phi * 100.0
            );
            for (j, tau) in TAUS.iter().enumerate() {
                let x0 = LEFT + j as f64 * (pw + GAP_X);
                if j == 0 {
                    for (ri, re) in RES.iter().enumerate() {
                        let y = y0 + (RES.len() - 1 - ri) as f64 * CELL + CELL - 2.0;
                        let _ = writeln!(
                            s,
                            r#"<text x="{}" y="{y}" text-anchor="end" font-size="8">Re {re}</text>"#,
                            x0 - 3.0
                        );
                    }
                }
                for (ri, re) in RES.iter().enumerate() {
                    for (ci, ca) in CAS.iter().enumerate() {
                        for (li, lambda) in LAMBDAS.iter().enumerate() {
                            let c = StabilityCase {
                                lambda: *lambda,
                                ca: *ca,
                                re: *re,
                                tau_out: *tau,
                                phi: *phi,
                                kernel: *k,
                            };
                            let (fill, title) = match find(records, &c).map(|r| &r.verdict) {
                                Some(Verdict::Completed { .. }) => ("#2ca02c", "completed".to_string()),
                                Some(Verdict::Rejected { reason }) => ("#c7c7c7", format!("rejected: {reason}")),
                                Some(Verdict::Unstable { reason, step }) => {
                                    ("#d62728", format!("unstable: {reason} at step {step}"))
                                }
                                None => ("#ffffff", "not run yet".to_string()),
                            };
                            let x = x0 + (ci * LAMBDAS.len() + li) as f64 * CELL;
                            let y = y0 + (RES.len() - 1 - ri) as f64 * CELL;
                            let _ = writeln!(
                                s,
                                r##"<rect x="{x}" y="{y}" width="{w}" height="{w}" fill="{fill}" stroke="#888" stroke-width="0.3"><title>Λ {lambda}, Ca {ca}, Re {re}, τ {tau}, φ {phi}, {}: {}</title></rect>"##,
                                k.name(),
                                title.replace('<', "&lt;").replace('&', "&amp;"),
                                w = CELL - 1.0
                            );
                        }
                    }
                }
                // Ca group separators and labels under the bottom row.
                for ci in 1..CAS.len() {
                    let x = x0 + (ci * LAMBDAS.len()) as f64 * CELL - 0.5;
                    let _ = writeln!(
                        s,
                        r#"<line x1="{x}" y1="{y0}" x2="{x}" y2="{}" stroke="black" stroke-width="0.8"/>"#,
                        y0 + ph
                    );
                }
                if row == KERNELS.len() * PHIS.len() - 1 {
                    for (ci, ca) in CAS.iter().enumerate() {
                        let x = x0 + (ci * LAMBDAS.len()) as f64 * CELL + CELL * LAMBDAS.len() as f64 / 2.0;
                        let _ = writeln!(
                            s,
                            r#"<text x="{x}" y="{}" text-anchor="middle" font-size="9">Ca {ca}</text>"#,
                            y0 + ph + 13.0
                        );
                    }
                }
            }
        }
    }
    let ly = height - 40.0;
    let _ = writeln!(
        s,
        r#"<text x="{LEFT}" y="{}" font-size="10">In each panel: Re upwards (0.05, 0.5, 5); across, Ca (0.05 … 1000) and within each Ca block Λ = 0.1, 1, 20, 50, 100.</text>"#,
        ly - 12.0
    );
    for (i, (fill, label)) in [
        ("#2ca02c", "completed"),
        ("#c7c7c7", "rejected before running"),
        ("#d62728", "unstable"),
        ("#ffffff", "not run yet"),
    ]
    .iter()
    .enumerate()
    {
        let x = LEFT + i as f64 * 190.0;
        let _ = writeln!(
            s,
            r##"<rect x="{x}" y="{ly}" width="12" height="12" fill="{fill}" stroke="#888"/><text x="{}" y="{}" font-size="11">{label}</text>"##,
            x + 17.0,
            ly + 10.0
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_reasons_are_grouped_and_names_kept() {
        assert_eq!(reason_class("Mach 0.35 > 0.3 at Re 5"), reason_class("Mach 0.52 > 0.3 at Re 50"));
        assert_ne!(reason_class("Mach 0.35 > 0.3"), reason_class("kappa 4 > 3"));
        assert_eq!(reason_class("raise r0 (peskin4): 1.5e-3"), "raise r0 (peskin4): #");
    }

    #[test]
    fn rejections_split_into_their_checks_with_their_advice() {
        let r = "re: Mach 1.4 exceeds 0.3; lower re or tau_out, or raise r0; ca: gives κ = 27, above 3; raise ca";
        assert_eq!(
            rejection_parts(r),
            vec!["re: Mach 1.4 exceeds 0.3; lower re or tau_out, or raise r0", "ca: gives κ = 27, above 3; raise ca"]
        );
    }

    #[test]
    fn the_table_counts_what_the_records_say() {
        let grid = full_grid();
        let records = vec![
            Record { case: grid[0], verdict: Verdict::Rejected { reason: "Mach 0.4 > 0.3".into() }, seconds: 0.0 },
            Record { case: grid[1], verdict: Verdict::Unstable { reason: "non_finite".into(), step: 9 }, seconds: 1.0 },
        ];
        let t = table(&records);
        assert!(t.starts_with("2 of 1800 cases finished"), "{t}");
        assert!(t.contains("0 completed, 1 rejected, 1 unstable; 1798 not run yet"), "{t}");
        assert!(t.contains("| non_finite | 9 |"), "{t}");
        let svg = map_svg(&records);
        assert_eq!(svg.matches("<rect x=").count(), 1800 + 4, "one square per case plus the legend");
        assert_eq!(svg.matches("#d62728").count(), 1 + 1);
    }
}
