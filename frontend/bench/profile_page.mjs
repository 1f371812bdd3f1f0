// Profile one dashboard page in Debian's Chromium: its long tasks until the main thread is quiet, and the
// JavaScript functions that took the most self time (CDP's sampling profiler). A tool for finding what keeps
// a page busy; benchmarks/dashboard_load.py prints the timings that matter.
//   node bench/profile_page.mjs URL KEY PATH [READY_SELECTOR]
import { chromium } from "@playwright/test";

const [url, key, path, ready = "[data-testid=map-canvas][data-drawn=yes]"] = process.argv.slice(2);
const ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM_PATH ?? "/usr/bin/chromium", args: ARGS });
const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
await context.addInitScript((secret) => {
  sessionStorage.setItem("worksite.apiKey", secret);
  window.__longTasks = [];
  new PerformanceObserver((list) => {
    for (const entry of list.getEntries()) window.__longTasks.push([entry.startTime / 1000, entry.duration / 1000]);
  }).observe({ type: "longtask", buffered: true });
}, key);
if (process.env.GL_CALLS) await context.addInitScript({ path: new URL("./gl_calls.js", import.meta.url).pathname });
const page = await context.newPage();
const cdp = await context.newCDPSession(page);
await cdp.send("Profiler.enable");
await cdp.send("Profiler.setSamplingInterval", { interval: 1000 });
await cdp.send("Profiler.start");
await page.goto(url + path);
await page.waitForSelector(ready, { timeout: 60_000 });
await page.waitForTimeout(Number(process.env.SETTLE_MS ?? 12000));
const { profile } = await cdp.send("Profiler.stop");
const tasks = await page.evaluate(() => window.__longTasks);
const self = new Map();
const byId = new Map(profile.nodes.map((node) => [node.id, node]));
profile.samples.forEach((id, i) => {
  const node = byId.get(id);
  const name = `${node.callFrame.functionName || "(anon)"} ${node.callFrame.url.split("/").pop()}:${node.callFrame.lineNumber}`;
  self.set(name, (self.get(name) ?? 0) + (profile.timeDeltas[i] ?? 0) / 1000);
});
if (process.env.GL_CALLS) console.log((await page.evaluate(() => window.__glCalls)).map(([what, ms, at]) => `${at} ms: ${ms} ms ${what}`).join("\n"));
console.log("long tasks (start+duration s):", tasks.map(([s, d]) => `${s.toFixed(2)}+${d.toFixed(2)}`).join(", "));
console.log([...self].sort((a, b) => b[1] - a[1]).slice(0, Number(process.env.TOP ?? 30)).map(([k, v]) => `${v.toFixed(0)} ms ${k}`).join("\n"));
await browser.close();
