// Dashboard test (issue "Dashboard"): starts `rheosweep serve` on a free port with a temporary
// database, submits a tiny sweep through the form, waits for it, checks the plot's point count
// and the job page's vesicle shapes, saves screenshots, and fails on any console error or failed
// request. Usage: node dashboard.mjs PATH_TO_RHEOSWEEP [ARTIFACTS_DIR]
import { chromium } from "playwright-core";
import { spawn } from "node:child_process";
import { mkdtempSync, mkdirSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { createInterface } from "node:readline";

const bin = process.argv[2];
const artifacts = process.argv[3] || "artifacts";
mkdirSync(artifacts, { recursive: true });
const dir = mkdtempSync(join(tmpdir(), "rheosweep-browser-"));
const problems = [];
let server;

function fail(msg) { throw new Error(msg); }

async function startServer() {
  server = spawn(bin, ["serve", "--bind", "127.0.0.1:0", "--workers", "2", "--database", `sqlite://${join(dir, "db.sqlite")}`],
    { stdio: ["ignore", "pipe", "inherit"], env: { ...process.env, RUST_LOG: "warn" } });
  const rl = createInterface({ input: server.stdout });
  return await new Promise((resolve, reject) => {
    const t = setTimeout(() => reject(new Error("server did not start")), 30000);
    rl.once("line", line => { clearTimeout(t); resolve(line.replace("listening on ", "").trim()); });
    server.once("exit", code => reject(new Error(`server exited with ${code}`)));
  });
}

async function main() {
  const url = await startServer();
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
      "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"],
  });
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 1000 } });
    page.on("console", m => { if (m.type() === "error") problems.push(`console: ${m.text()}`); });
    page.on("pageerror", e => problems.push(`page error: ${e.message}`));
    page.on("requestfailed", r => problems.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
    page.on("response", r => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });

    await page.goto(url + "/");
    await page.waitForSelector("#submit");
    // A tiny sweep: three Λ at R0 = 6 in a 48² channel, a few strain units.
    await page.fill("#f-name", "browser test");
    await page.fill("#f-r0", "6");
    await page.fill("#f-confinement", "0.25");
    await page.fill("#f-strain_skip", "1");
    await page.fill("#f-strain_end", "3");
    await page.fill("#axes .axisrow input", "1, 2, 4");
    // The server's validation message appears next to the field it names.
    await page.fill("#f-swelling", "1.5");
    await page.click("#check");
    await page.waitForSelector('[data-field="swelling"].bad');
    const msg = await page.textContent('[data-field="swelling"] .msg');
    if (!/swelling|\(0, 1\]/.test(msg)) fail(`no field message next to swelling: ${msg}`);
    await page.screenshot({ path: join(artifacts, "form-error.png"), fullPage: true });
    problems.length = 0; // the 422 of this deliberate mistake is expected
    await page.fill("#f-swelling", "");
    await page.click("#check");
    await page.waitForFunction(() => /3 jobs, 0 cached/.test(document.querySelector("#dryrun").textContent));
    await page.click("#go");
    await page.waitForURL(/#\/sweep\//);
    await page.waitForSelector('#curve[data-points="3"]', { timeout: 120000 });
    const series = await page.getAttribute("#curve", "data-series");
    if (series !== "1") fail(`expected one series, got ${series}`);
    const plotted = await page.evaluate(() => window.rheosweep.curveChart.data.datasets.filter(d => !d.isReference).reduce((n, d) => n + d.data.length, 0));
    if (plotted !== 3) fail(`the chart holds ${plotted} points, expected 3`);
    await page.screenshot({ path: join(artifacts, "sweep.png"), fullPage: true });
    await page.click("a.joblink");
    await page.waitForSelector('#shape[data-vesicles="1"]', { timeout: 30000 });
    const polys = await page.locator("#shape svg polygon.vesicle").count();
    if (polys !== 1) fail(`expected one vesicle outline, found ${polys}`);
    const hasField = await page.locator("#shape svg image").count();
    if (hasField !== 1) fail("no pressure field behind the shapes");
    await page.screenshot({ path: join(artifacts, "job.png"), fullPage: true });
    await page.goto(url + "/#/");
    await page.waitForSelector("#sweeps table");
    await page.screenshot({ path: join(artifacts, "sweeps.png"), fullPage: true });
    if (problems.length) fail("problems in the page:\n" + problems.join("\n"));
    console.log("dashboard: 1 passed, 0 failed");
  } finally {
    await browser.close();
  }
}

main().then(() => { server.kill(); rmSync(dir, { recursive: true, force: true }); process.exit(0); },
  e => { console.error(e.stack || String(e)); console.log("dashboard: 0 passed, 1 failed"); if (server) server.kill(); process.exit(1); });
