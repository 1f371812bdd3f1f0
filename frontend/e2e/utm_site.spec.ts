// A new site on UTM zone 13N (EPSG:32613), end to end from the dashboard alone: the gully survey and a design 0.5 m
// below it (cut/fill against its closed form), a shift plan made from the form, a cycle scenario started inside the
// site and its result drawn over the terrain, and that cycle sent to a vehicle on a real udp_multicast bus (a
// `worksite gateway` and a `worksite vehicle` process) until the vehicle says `done` on the Vehicles page.
// Small on purpose: one face, one truck stand, a one-hour shift, two face-advance points (two cycle solves).
import { type ChildProcess, spawn } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import type { Page } from "@playwright/test";
import { expect, expectAccessible, mapColourCount, screenshot, service, signIn, TERRAIN, test } from "./fixtures";

const SURVEY = join(TERRAIN, "landlab_west_bijou_gully.asc");
const DEPTH_M = 0.5;
// tests/data/terrain/README.md: 1,088 valid cells of 3 m = 9,792 m²; a design DEPTH_M below: 4,896 m³ of cut.
const SURVEYED_AREA_M2 = 9792;
const CUT_M3 = DEPTH_M * SURVEYED_AREA_M2;
const TOLERANCE = 0.005;
const WORKSITE = process.env.WORKSITE_BIN ?? resolve(import.meta.dirname, "..", "..", ".venv", "bin", "worksite");
const PHONE_WIDTH_PX = 390;
// A control that never becomes actionable fails the step in a minute, not at the test's end.
test.use({ actionTimeout: 60_000 });

interface Grid {
  ncols: number;
  nrows: number;
  x0: number;
  y0: number;
  cell: number;
  nodata: number;
  z: number[][]; // rows north first
  header: string[];
}

function readGrid(path: string): Grid {
  const lines = readFileSync(path, "utf8").trim().split("\n");
  const value = (i: number) => Number(lines[i].trim().split(/\s+/)[1]);
  return {
    ncols: value(0),
    nrows: value(1),
    x0: value(2),
    y0: value(3),
    cell: value(4),
    nodata: value(5),
    header: lines.slice(0, 6),
    z: lines.slice(6).map((line) => line.trim().split(/\s+/).map(Number)),
  };
}

/** The survey with every valid height lowered by DEPTH_M, no-data cells kept: the design. */
function designBelow(grid: Grid): string {
  const rows = grid.z.map((row) => row.map((z) => (z === grid.nodata ? String(grid.nodata) : (z - DEPTH_M).toFixed(6))).join(" "));
  return `${[...grid.header, ...rows].join("\n")}\n`;
}

function heightAt(grid: Grid, x: number, y: number): number | null {
  const col = Math.floor((x - grid.x0) / grid.cell);
  const row = grid.nrows - 1 - Math.floor((y - grid.y0) / grid.cell);
  const z = grid.z[row]?.[col];
  return z === undefined || z === grid.nodata ? null : z;
}

/**
 * A face a loader can dig, found from the survey alone: a surveyed cell near the middle whose uphill direction
 * rises at least 1.2 m within 8 m on surveyed ground (the planner asks 0.8 m), with room behind it for a truck.
 */
function faceOnTheSurvey(grid: Grid): { x_m: number; y_m: number; heading_deg: number } {
  const candidates: { x_m: number; y_m: number; heading_deg: number; distance: number }[] = [];
  for (let r = 1; r < grid.nrows - 1; r++) {
    for (let c = 1; c < grid.ncols - 1; c++) {
      const x = grid.x0 + (c + 0.5) * grid.cell;
      const y = grid.y0 + (grid.nrows - 0.5 - r) * grid.cell;
      const [here, east, west, north, south] = [heightAt(grid, x, y), heightAt(grid, x + 3, y), heightAt(grid, x - 3, y), heightAt(grid, x, y + 3), heightAt(grid, x, y - 3)];
      if (here === null || east === null || west === null || north === null || south === null) continue;
      const heading = Math.atan2(north - south, east - west);
      const ahead = [2, 4, 6, 8].map((d) => heightAt(grid, x + d * Math.cos(heading), y + d * Math.sin(heading)));
      const behind = [4, 8, 12, 16].map((d) => heightAt(grid, x - d * Math.cos(heading), y - d * Math.sin(heading)));
      if (ahead.some((z) => z === null) || behind.some((z) => z === null)) continue;
      if ((ahead[3] as number) - here < 1.2) continue;
      const distance = Math.hypot(c - grid.ncols / 2, r - grid.nrows / 2);
      candidates.push({ x_m: x, y_m: y, heading_deg: Math.round((heading * 180) / Math.PI), distance });
    }
  }
  candidates.sort((a, b) => a.distance - b.distance);
  if (candidates.length === 0) throw new Error("no diggable face on the survey");
  return candidates[0];
}

/** At a phone's 390 px the page does not scroll sideways (wide tables scroll in their own box). */
async function expectPhoneWidth(page: Page, what: string): Promise<void> {
  await page.setViewportSize({ width: PHONE_WIDTH_PX, height: 844 });
  // Charts and maps follow their box on the next frames: the page settles to no sideways scroll.
  await expect.poll(() => page.evaluate(() => document.documentElement.scrollWidth), { message: `${what} at ${PHONE_WIDTH_PX} px` }).toBeLessThanOrEqual(PHONE_WIDTH_PX);
  await page.setViewportSize({ width: 1280, height: 900 });
}

function start(args: string[], env: Record<string, string>, log: string[]): ChildProcess {
  const child = spawn(WORKSITE, args, { env: { ...process.env, ...env }, stdio: ["ignore", "pipe", "pipe"] });
  child.stdout?.on("data", (chunk: Buffer) => log.push(chunk.toString()));
  child.stderr?.on("data", (chunk: Buffer) => log.push(chunk.toString()));
  return child;
}

test("a UTM site from the dashboard alone: surveys, cut/fill, a plan, a cycle on the site, and a vehicle that drives it", async ({ page, watch }) => {
  test.setTimeout(900_000);
  const folder = mkdtempSync(join(tmpdir(), "worksite-utm-e2e-"));
  const processes: ChildProcess[] = [];
  const log: string[] = [];
  const warnings: string[] = [];
  page.on("console", (message) => {
    if (message.type() === "warning" && /react router/i.test(message.text())) warnings.push(message.text());
  });
  try {
    const grid = readGrid(SURVEY);
    const designPath = join(folder, "gully-design-0.5m-below.asc");
    writeFileSync(designPath, designBelow(grid));

    // A new site on EPSG:32613. "/" redirects to the sites without React Router's warning.
    await signIn(page, service().admin);
    await page.goto("/");
    await expect(page.getByRole("heading", { name: "Sites", level: 1 })).toBeVisible();
    await page.getByLabel("Name").fill("West Bijou gully (UTM 13N)");
    await page.getByLabel(/CRS \(EPSG code/).fill("32613");
    await page.getByRole("button", { name: "Create site" }).click();
    await expect(page.getByRole("heading", { name: "West Bijou gully (UTM 13N)", level: 1 })).toBeVisible();
    const siteId = Number(/\/sites\/(\d+)/.exec(page.url())?.[1]);

    // The survey and the design, both in the site's CRS (the .asc files declare none).
    await page.getByRole("link", { name: "Upload terrain, materials or design" }).click();
    const terrain = page.getByTestId("upload-terrain");
    await terrain.getByLabel("File", { exact: true }).setInputFiles(SURVEY);
    await terrain.getByText("Options").click();
    await terrain.getByLabel("CRS of the file, where it declares none").fill("EPSG:32613");
    await terrain.getByRole("button", { name: "Upload the terrain" }).click();
    const terrainSummary = terrain.getByTestId("upload-terrain-summary");
    await expect(terrainSummary).toContainText("1,088 cells surveyed");
    await expect(terrainSummary).toContainText("9,792 m² surveyed");
    const design = page.getByTestId("upload-design");
    await design.getByLabel("File", { exact: true }).setInputFiles(designPath);
    await design.getByText("Options").click();
    await design.getByLabel("CRS of the file, where it declares none").fill("EPSG:32613");
    await design.getByRole("button", { name: "Upload the design" }).click();
    await expect(design.getByTestId("upload-design-summary")).toContainText("cut ");

    // The cut/fill against its closed form: DEPTH_M over the surveyed area, within 0.5 % (the API's and the page's).
    const { url, admin } = service();
    const headers = { Authorization: `Bearer ${admin}` };
    const cutFill = (await (await fetch(`${url}/api/v1/sites/${siteId}/cutfill`, { headers })).json()) as { volumes: { cut_bank_m3: number; fill_m3: number; compared_area_m2: number } };
    expect(Math.abs(cutFill.volumes.cut_bank_m3 - CUT_M3) / CUT_M3, `cut ${cutFill.volumes.cut_bank_m3} m³ against ${CUT_M3} m³`).toBeLessThanOrEqual(TOLERANCE);
    expect(Math.abs(cutFill.volumes.compared_area_m2 - SURVEYED_AREA_M2) / SURVEYED_AREA_M2, `compared on ${cutFill.volumes.compared_area_m2} m²`).toBeLessThanOrEqual(TOLERANCE);
    await page.getByRole("link", { name: "Back to the site" }).click();
    const summaries = page.getByTestId("file-summaries");
    await expect(summaries).toContainText("compared on");
    const shownCut = Number(/cut ([\d,]+) m³/.exec((await summaries.textContent()) ?? "")?.[1].replaceAll(",", ""));
    expect(Math.abs(shownCut - CUT_M3) / CUT_M3, `the page's cut ${shownCut} m³`).toBeLessThanOrEqual(TOLERANCE);
    await expect(page.getByText("Drawing the map…")).toHaveCount(0);
    await expect(page.getByTestId("map-canvas")).toHaveAttribute("data-drawn", "yes");
    await expect.poll(() => mapColourCount(page)).toBeGreaterThan(5);
    await expectAccessible(page, "the UTM site");
    await screenshot(page, "utm-site");

    // The plan form alone. With the planner's proposed face it starts filled; without one (the proposal refused), a
    // face is typed in from the survey, and the truck stand and the goal are added beside it.
    await page.getByRole("link", { name: "New shift plan" }).click();
    await expect(page.getByRole("heading", { name: "New shift plan" })).toBeVisible();
    await expect(page.getByRole("button", { name: "Make the plan" })).toBeEnabled();
    const faceRows = page.getByRole("group", { name: /^Face / });
    if ((await faceRows.count()) === 0) {
      const face = faceOnTheSurvey(grid);
      await page.getByRole("button", { name: "Add a face" }).click();
      const row = faceRows.first();
      await row.getByLabel("x (m)").fill(String(face.x_m));
      await row.getByLabel("y (m)").fill(String(face.y_m));
      await row.getByLabel(/heading/).fill(String(face.heading_deg));
    }
    await expect(faceRows).toHaveCount(1);
    const dumpRows = page.getByRole("group", { name: /^Dump point / });
    if ((await dumpRows.count()) === 0) await page.getByRole("button", { name: "Add a dump point" }).click();
    await expect(dumpRows).toHaveCount(1);
    await expect(dumpRows.first().getByLabel("trucks")).toHaveValue(/\d/);
    await expect(dumpRows.first().getByLabel("haul rate (t/h)")).toHaveValue(/\d/);
    const goalRows = page.getByRole("group", { name: /^Goal / });
    if ((await goalRows.count()) === 0) await page.getByRole("button", { name: "Add a goal" }).click();
    await expect(goalRows).toHaveCount(1);
    await goalRows.first().getByLabel("tonnes").fill("100");
    await expect(goalRows.first().getByRole("checkbox").first()).toBeChecked();
    await page.getByLabel("Shift length (h)").fill("1");
    await page.getByLabel("Allocation block (h)").fill("0.5");
    await page.getByText("Planner options").click();
    await page.getByLabel("Face-advance points solved (2–9)").fill("2");
    await expectPhoneWidth(page, "the plan form");
    await expectAccessible(page, "the plan form on the UTM site");
    await screenshot(page, "utm-plan-form");
    await page.getByRole("button", { name: "Make the plan" }).click();
    await expect(page.getByTestId("plan-page")).toBeVisible();
    await expect(page.getByTestId("plan-status")).toContainText(/planned|infeasible/, { timeout: 600_000 });
    await expectPhoneWidth(page, "the plan page");
    await expectAccessible(page, "the UTM plan");
    await screenshot(page, "utm-plan");

    // A cycle scenario: its form starts inside the site (at the proposed face, or the terrain's surveyed centre).
    await page.getByRole("link", { name: "Back to the site" }).click();
    await expectPhoneWidth(page, "the site page");
    await page.getByRole("link", { name: "New cycle scenario" }).click();
    const east = page.locator("#pile-x");
    await expect.poll(async () => Number(await east.inputValue())).toBeGreaterThan(grid.x0);
    for (const [key, low, high] of [
      ["#pile-x", grid.x0, grid.x0 + grid.ncols * grid.cell],
      ["#pile-y", grid.y0, grid.y0 + grid.nrows * grid.cell],
      ["#dump-x", grid.x0, grid.x0 + grid.ncols * grid.cell],
      ["#dump-y", grid.y0, grid.y0 + grid.nrows * grid.cell],
    ] as const) {
      const value = Number(await page.locator(key).inputValue());
      expect(value, `${key} inside the terrain`).toBeGreaterThan(low);
      expect(value, `${key} inside the terrain`).toBeLessThan(high);
    }
    const pile = [Number(await page.locator("#pile-x").inputValue()), Number(await page.locator("#pile-y").inputValue())];
    const truck = [Number(await page.locator("#dump-x").inputValue()), Number(await page.locator("#dump-y").inputValue())];
    expect(heightAt(grid, pile[0], pile[1]), "the pile on surveyed ground").not.toBeNull();
    expect(heightAt(grid, truck[0], truck[1]), "the truck on surveyed ground").not.toBeNull();
    await page.getByLabel("Name").fill("utm cycle");
    await page.getByRole("button", { name: "Save and run" }).click();
    await expect(page.getByTestId("job-status")).toContainText("succeeded", { timeout: 400_000 });
    await page.getByRole("link", { name: "Open the result" }).click();
    await expect(page.getByTestId("result-page")).toHaveAttribute("data-ready", "yes", { timeout: 60_000 });
    const pathMap = page.getByRole("figure", { name: "The cycle's path over the site, in site metres" });
    await expect(pathMap.getByTestId("map-canvas")).toHaveAttribute("data-drawn", "yes");
    await expect(pathMap).toContainText("the pile");
    await expect(pathMap).toContainText("the truck");
    await expect(pathMap).toContainText("the site's terrain");
    await expectAccessible(page, "the UTM cycle result");
    await screenshot(page, "utm-result");
    const jobId = Number(/\/results\/(\d+)/.exec(page.url())?.[1]);

    // A vehicle on the site's bus: register it, start the gateway and the vehicle on a udp_multicast group of this
    // run's own, send the cycle, and wait for the vehicle to have driven it.
    await page.goto(`/sites/${siteId}/vehicles`);
    await page.getByLabel("Name").fill("Gully loader");
    await page.getByLabel("CAN address (129–247)").fill("137");
    await page.getByRole("button", { name: "Register vehicle" }).click();
    const key = (await page.getByTestId("vehicle-key").locator("code.key").textContent())?.trim() ?? "";
    expect(key).toMatch(/^[0-9a-f]{64}$/);
    const keyFile = join(folder, "vehicle.key");
    writeFileSync(keyFile, `${key}\n`);
    const group = `239.${process.pid % 250}.${Math.floor(Math.random() * 250)}.${(process.pid >> 8) % 250 + 1}`;
    const dataDir = process.env.E2E_DATA_DIR;
    if (!dataDir) throw new Error("e2e/global-setup.ts did not say where the service's data is");
    processes.push(start(["vehicle", "--bus", `udp_multicast:${group}`, "--vehicle-id", "137", "--key-file", keyFile, "--state-file", join(folder, "vehicle.state")], {}, log));
    processes.push(
      start(["gateway"], { WORKSITE_DATA_DIR: dataDir, WORKSITE_CAN_INTERFACE: "udp_multicast", WORKSITE_CAN_CHANNEL: group, WORKSITE_CAN_SITE_ID: String(siteId) }, log),
    );
    await page.getByRole("button", { name: "I have kept the key" }).click();
    const card = page.getByRole("region", { name: "Gully loader", exact: true });
    await card.getByLabel("Result to send").selectOption({ label: `Job ${jobId}: utm cycle (cycle)` });
    await card.getByRole("button", { name: "Send to vehicle" }).click();
    const delivery = card.getByTestId(/^deliveries-\d+$/);
    // A refusal (a pose the CAN frames cannot carry, say) is the service's sentence in the card: fail with it.
    await expect(delivery.or(card.getByRole("alert")).first()).toBeVisible();
    expect(await card.getByRole("alert").allTextContents(), "the service refused the delivery").toEqual([]);
    await expect(delivery.getByTestId("delivery-status")).toHaveText("delivered", { timeout: 180_000 });
    await expect(card.getByTestId("telemetry")).toContainText("done", { timeout: 180_000 });
    await expectAccessible(page, "the UTM site's vehicles");
    await screenshot(page, "utm-vehicles");
    expect(warnings, "React Router's warnings").toEqual([]);
    void watch;
  } catch (error) {
    if (log.length > 0) console.log(`gateway and vehicle output:\n${log.join("").slice(-4000)}`);
    throw error;
  } finally {
    for (const child of processes) child.kill("SIGTERM");
    rmSync(folder, { recursive: true, force: true });
  }
});
