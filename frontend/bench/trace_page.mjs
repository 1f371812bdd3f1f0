// Trace one dashboard page in Debian's Chromium and print the renderer main thread's longest events (Chromium's
// own trace: layout, paint, script, GPU waits), nested events indented. A tool for finding what a long task is.
//   node bench/trace_page.mjs URL KEY PATH [READY_SELECTOR]
import { chromium } from "@playwright/test";
import { readFileSync } from "node:fs";

const [url, key, path, ready = "[data-testid=map-canvas][data-drawn=yes]"] = process.argv.slice(2);
const ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM_PATH ?? "/usr/bin/chromium", args: ARGS });
const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
await context.addInitScript((secret) => sessionStorage.setItem("worksite.apiKey", secret), key);
const page = await context.newPage();
const file = `/tmp/trace-${process.pid}.json`;
await browser.startTracing(page, { path: file, categories: ["devtools.timeline", "disabled-by-default-devtools.timeline", "toplevel", "gpu", "blink", "cc", "v8"] });
await page.goto(url + path);
await page.waitForSelector(ready, { timeout: 60_000 });
await page.waitForTimeout(Number(process.env.SETTLE_MS ?? 12000));
await browser.stopTracing();
await browser.close();
const events = JSON.parse(readFileSync(file, "utf8")).traceEvents;
const main = events.find((e) => e.name === "thread_name" && e.args?.name === "CrRendererMain");
const onMain = events.filter((e) => e.pid === main.pid && e.tid === main.tid && e.ph === "X" && e.dur > Number(process.env.MIN_US ?? 100000));
const t0 = Math.min(...onMain.map((e) => e.ts));
for (const e of onMain.sort((a, b) => a.ts - b.ts)) console.log(`${((e.ts - t0) / 1e6).toFixed(2)} s +${(e.dur / 1e6).toFixed(2)} s ${e.name} ${e.args?.data?.functionName ?? e.args?.data?.url ?? ""}`);
