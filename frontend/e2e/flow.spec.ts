// The whole flow, clicked through: sign in, the demo site, a new site with real uploads, the map drawn,
// a cycle scenario run with live progress, its plots and downloads.
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { expect, expectAccessible, mapColourCount, screenshot, service, signIn, TERRAIN, test } from "./fixtures";

const US_SURVEY_FOOT_M = 1200 / 3937;

test("a site manager's day: sign in, upload, map, run, plots, downloads", async ({ page, watch }) => {
  // The two refusals below are provoked on purpose; Chromium logs each refused request as a console error.
  watch.allow(/status of 422 .*\/api\/v1\/sites\/\d+\/(materials|terrain)\)$/);
  await page.goto("/signin");
  await expectAccessible(page, "sign-in");
  await screenshot(page, "sign-in");
  await signIn(page, service().admin);
  await expectAccessible(page, "sites");

  // The demo site: its scenarios are listed.
  await page.getByRole("link", { name: "Demo: the report's loading scene" }).click();
  await expect(page.getByRole("button", { name: "Run cycle_reference" })).toBeVisible();
  await page.getByRole("link", { name: "Sites" }).click();

  // A new site on a projected CRS (NAD83 / Conus Albers), then its uploads.
  await page.getByLabel("Name").fill("Bridgeton survey");
  await page.getByLabel(/CRS \(EPSG code/).fill("5070");
  await page.getByRole("button", { name: "Create site" }).click();
  await expect(page.getByRole("heading", { name: "Bridgeton survey", level: 1 })).toBeVisible();
  await screenshot(page, "sites");
  await page.getByRole("link", { name: "Upload terrain, materials or design" }).click();
  await expectAccessible(page, "upload wizard");

  // The material map first, without saying which property holds the soil class: the API's sentence
  // appears next to that field.
  const materials = page.getByTestId("upload-materials");
  await materials.getByLabel("File", { exact: true }).setInputFiles(join(TERRAIN, "mainehackerclub_bangor_surficialGeology.geojson"));
  await materials.getByRole("button", { name: "Upload the material map" }).click();
  const classField = materials.locator("#materials-class_property").locator("..");
  await expect(classField.getByRole("alert")).toContainText("Choose the property that holds it");
  await materials.getByLabel("GeoJSON: the property naming the soil class").fill("CODE");
  await materials
    .getByLabel("GeoJSON: file values to soil classes (JSON)")
    .fill('{"t": "silty_sand", "m": "lean_clay", "s": "fat_clay", "ge": "gravel", "wa": null}');
  await materials.getByRole("button", { name: "Upload the material map" }).click();
  // README of the sample data: silty sand 5,773 ha of 8,852 ha mapped (65.2 %).
  await expect(materials.getByTestId("upload-materials-summary")).toContainText("silty sand 65.2 %");

  // The LandXML in US survey feet: first without its CRS (the sentence names the crs field), then with it.
  const terrain = page.getByTestId("upload-terrain");
  await terrain.getByLabel("File", { exact: true }).setInputFiles(join(TERRAIN, "abrman_landxml_S5.xml"));
  await terrain.getByRole("button", { name: "Upload the terrain" }).click();
  await expect(terrain.locator("#terrain-crs").locator("..").getByRole("alert")).toContainText("coordinate reference system");
  await terrain.getByLabel("CRS of the file, where it declares none").fill("ESRI:102696");
  await terrain.getByRole("button", { name: "Upload the terrain" }).click();
  const summary = terrain.getByTestId("upload-terrain-summary");
  // README: 7,747 points, 15,246 visible faces; z 447.391–549.370 ft.
  await expect(summary).toContainText("7,747 points, 15,246 faces");
  await expect(summary).toContainText(`elevation ${(447.391 * US_SURVEY_FOOT_M).toFixed(2)}–${(549.37 * US_SURVEY_FOOT_M).toFixed(2)} m`);
  await expect(summary).toContainText("read in USSurveyFoot");
  await screenshot(page, "upload");

  // The site page shows both uploads' summaries and draws the map.
  await page.getByRole("link", { name: "Back to the site" }).click();
  await expect(page.getByTestId("file-summaries")).toContainText("abrman_landxml_S5.xml");
  await expect(page.getByTestId("file-summaries")).toContainText("silty sand");
  await expect(page.getByText("Drawing the map…")).toHaveCount(0);
  await expect.poll(() => mapColourCount(page), { message: "the map is drawn, not blank or uniform" }).toBeGreaterThan(5);
  await expectAccessible(page, "new site");

  // A cycle scenario on the demo site, run with live progress.
  await page.getByRole("link", { name: "Sites" }).click();
  await page.getByRole("link", { name: "Demo: the report's loading scene" }).click();
  await page.getByRole("link", { name: "New cycle scenario" }).click();
  await page.getByLabel("Name").fill("e2e cycle");
  await expectAccessible(page, "scenario form");
  await screenshot(page, "scenario");
  await page.getByRole("button", { name: "Save and run" }).click();
  await expect(page.getByRole("progressbar")).toBeVisible();
  await expect(page.getByTestId("job-status")).toContainText("succeeded", { timeout: 200_000 });
  const seen = (await page.getByTestId("progress-seen").getAttribute("data-values"))?.split(",").map(Number) ?? [];
  const intermediate = seen.filter((share) => share > 0 && share < 1);
  expect(intermediate.length, `progress values seen: ${seen.join(", ")}`).toBeGreaterThanOrEqual(2);
  expect([...seen].sort((a, b) => a - b)).toEqual(seen); // never backwards
  await expectAccessible(page, "job");
  await screenshot(page, "job");

  // The result: plots with every point of the trajectory, and the downloads agree with the JSON.
  await page.getByRole("link", { name: "Open the result" }).click();
  await page.waitForURL(/\/results\/\d+$/);
  const resultUrl = page.url();
  const jobId = Number(/results\/(\d+)/.exec(resultUrl)?.[1]);
  const api = await page.request.get(`/api/v1/jobs/${jobId}/result`, { headers: { Authorization: `Bearer ${service().admin}` } });
  const pointCount = (await api.json()).point_count as number;
  expect(pointCount).toBeGreaterThan(50);
  await expect(page.getByTestId("time-plots")).toHaveAttribute("data-points", String(pointCount));
  await expect(page.getByTestId("time-plots")).toHaveAttribute("data-signals", "5");
  await expect(page.getByTestId("point-count")).toContainText(`${pointCount} points`);
  await expect(page.getByTestId("result-page")).toHaveAttribute("data-ready", "yes");
  await page.getByLabel(/^Time:/).fill("5");
  await expectAccessible(page, "result");
  await screenshot(page, "result");

  const csvDownload = page.waitForEvent("download");
  await page.getByRole("button", { name: "Download CSV" }).click();
  const csvPath = await (await csvDownload).path();
  const jsonDownload = page.waitForEvent("download");
  await page.getByRole("button", { name: "Download JSON" }).click();
  const jsonPath = await (await jsonDownload).path();
  const csv = readFileSync(csvPath, "utf-8").trim().split("\n");
  const solution = JSON.parse(readFileSync(jsonPath, "utf-8")) as { trajectory: Record<string, (number | string)[]> };
  const header = csv[0].split(",");
  expect(csv.length - 1).toBe(pointCount);
  expect(new Set(header)).toEqual(new Set(Object.keys(solution.trajectory)));
  for (const [row, line] of csv.slice(1).entries()) {
    line.split(",").forEach((cell, column) => {
      const expected = solution.trajectory[header[column]][row];
      if (typeof expected === "string") expect(cell).toBe(expected);
      // The CSV writes 6 significant digits (%g): each cell is the JSON value rounded so.
      else expect(Math.abs(Number(cell) - expected)).toBeLessThanOrEqual(Math.abs(expected) * 5e-6 + 1e-12);
    });
  }
});
