// Driven by benchmarks/dashboard_load.py: load dashboard pages in Debian's Chromium on a cold cache and print,
// as one JSON line, how long each took to be ready, when its main thread was free, and which JavaScript files
// each route loaded.
//   node bench/dashboard_load.mjs URL KEY SITE_ID JOB_ID REPEATS [SITE_PAGES]
// SITE_PAGES: name=id pairs joined by commas ("demo=3,utm=4"): site pages whose main-thread free time is measured.
import { chromium } from "@playwright/test";

const [url, key, siteId, jobId, repeatsText] = process.argv.slice(2);
const repeats = Number(repeatsText ?? "5");
const ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync"];
const browser = await chromium.launch({ executablePath: process.env.CHROMIUM_PATH ?? "/usr/bin/chromium", args: ARGS });

// The main thread is free once no long task (50 ms or more) has run for QUIET_S after the page was ready; the
// free time is the end of the last long task, or ready when there was none after it. Observed for at most MAX_S.
const QUIET_S = 3;
const MAX_S = 40;

async function freeAt(page, ready_s) {
  const started = Date.now();
  for (;;) {
    await page.waitForTimeout(500);
    const { now_s, last_end_s } = await page.evaluate(() => ({
      now_s: performance.now() / 1000,
      last_end_s: Math.max(0, ...window.__longTasks.map(([start, duration]) => start + duration)),
    }));
    const free_s = Math.max(ready_s, last_end_s);
    if (now_s - free_s >= QUIET_S || (Date.now() - started) / 1000 > MAX_S) return free_s;
  }
}

async function load(path, ready) {
  // A fresh context each time: nothing cached, the key in session storage as sign-in leaves it.
  const context = await browser.newContext({ viewport: { width: 1280, height: 900 } });
  await context.addInitScript(
    ({ secret, selectors }) => {
      sessionStorage.setItem("worksite.apiKey", secret);
      // The page's own clock (ms since navigation start) at the moment every ready selector matches: under load,
      // Playwright's polling over CDP notices seconds later, which is the harness's latency, not the page's.
      const observer = new MutationObserver(() => {
        if (selectors.every((selector) => document.querySelector(selector))) {
          window.__readyAt = performance.now();
          observer.disconnect();
        }
      });
      observer.observe(document, { subtree: true, attributes: true, childList: true });
      window.__longTasks = [];
      new PerformanceObserver((list) => {
        for (const entry of list.getEntries()) window.__longTasks.push([entry.startTime / 1000, entry.duration / 1000]);
      }).observe({ type: "longtask", buffered: true });
    },
    { secret: key, selectors: ready.selectors },
  );
  const page = await context.newPage();
  const scripts = new Set();
  page.on("response", (response) => {
    const name = new URL(response.url()).pathname;
    if (name.endsWith(".js")) scripts.add(name);
  });
  const errors = [];
  page.on("pageerror", (error) => errors.push(error.message));
  const profiling = process.env.PROFILE && path.includes("/results/");
  const cdp = profiling ? await context.newCDPSession(page) : null;
  if (cdp) {
    await cdp.send("Profiler.enable");
    await cdp.send("Profiler.start");
  }
  const start = Date.now();
  await page.goto(url + path);
  for (const selector of ready.selectors) await page.waitForSelector(selector, { timeout: 60_000 });
  const observed_s = (Date.now() - start) / 1000;
  if (cdp) {
    const { profile } = await cdp.send("Profiler.stop");
    const self = new Map();
    const byId = new Map(profile.nodes.map((node) => [node.id, node]));
    const dt = profile.timeDeltas;
    profile.samples.forEach((id, i) => {
      const node = byId.get(id);
      const key = `${node.callFrame.functionName || "(anon)"} ${node.callFrame.url.split("/").pop()}:${node.callFrame.lineNumber}:${node.callFrame.columnNumber}`;
      self.set(key, (self.get(key) ?? 0) + (dt[i] ?? 0) / 1000);
    });
    console.error([...self].sort((a, b) => b[1] - a[1]).slice(0, 25).map(([k, v]) => `${v.toFixed(0)} ms ${k}`).join("\n"));
  }
  const ready_s = (await page.evaluate(() => window.__readyAt)) / 1000;
  const free_s = ready.free ? await freeAt(page, ready_s) : null;
  // Tasks of 50 ms or more before ready (or before free): [start, duration] in s, what kept the page from answering input.
  const long_tasks = await page.evaluate((end) => window.__longTasks.filter(([start]) => start <= end), free_s ?? ready_s);
  // The page's own milestones (performance.mark), in s from navigation start.
  const marks = await page.evaluate(() =>
    Object.fromEntries(performance.getEntriesByType("mark").map((mark) => [mark.name, mark.startTime / 1000])),
  );
  let slider_s = null;
  if (path.includes("/results/")) {
    // Interactive: the slider moves the marker and the plots' cursor; time one move to its next frame.
    slider_s = await page.evaluate(async () => {
      const slider = document.querySelector("#time-slider");
      const t0 = performance.now();
      const setter = Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, "value").set;
      setter.call(slider, String(Number(slider.max) / 2));
      slider.dispatchEvent(new Event("input", { bubbles: true }));
      await new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)));
      return (performance.now() - t0) / 1000;
    });
  }
  await context.close();
  return { ready_s, free_s, observed_s, long_tasks, slider_s, marks, scripts: [...scripts], errors };
}

// What "ready" means for each page: every selector matches.
const resultReady = { selectors: ["[data-testid=result-page][data-ready=yes]", "[data-testid=map-canvas][data-drawn=yes]"] };
const sitesReady = { selectors: ["ul.site-list li a"], free: true };
const siteReady = { selectors: ["[data-testid=map-canvas][data-drawn=yes]"], free: true };
const sitePages = (process.argv[7] ?? "")
  .split(",")
  .filter(Boolean)
  .map((pair) => pair.split("="));
const signInReady = { selectors: ["#api-key"] };

const runs = { result: [], sites: [], site_pages: Object.fromEntries(sitePages.map(([name]) => [name, []])) };
await load(`/sites/${siteId}/results/${jobId}`, resultReady); // warm the service's caches once, unmeasured
for (let i = 0; i < repeats; i++) {
  // Interleaved, so machine load affects both alike.
  runs.sites.push(await load("/sites", sitesReady));
  runs.result.push(await load(`/sites/${siteId}/results/${jobId}`, resultReady));
  for (const [name, id] of sitePages) runs.site_pages[name].push(await load(`/sites/${id}`, siteReady));
}
const routes = {
  "sign-in": (await load("/signin", signInReady)).scripts,
  sites: runs.sites[0].scripts,
  result: runs.result[0].scripts,
};
if (sitePages.length > 0) routes.site = runs.site_pages[sitePages[0][0]][0].scripts;
await browser.close();
console.log(JSON.stringify({ runs, routes }));
