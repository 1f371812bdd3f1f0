// The Vehicles page: register a vehicle (its key shown once), see it with no telemetry (no gateway runs in
// e2e), send results to it: a transport result is refused with the API's sentence, a loading-cycle result
// (flow.spec's, when it ran first) is queued. A fleet key sees the page with no register or send controls.
import { expect, expectAccessible, screenshot, service, signIn, test } from "./fixtures";

const DEMO_SITE = "Demo: the report's loading scene";

test("register a vehicle, send it results, and a fleet key only reads", async ({ page, watch }) => {
  // The transport result's refusal is provoked on purpose; Chromium logs the 409 as a console error.
  watch.allow(/status of 409 .*\/api\/v1\/jobs\/\d+\/result\/deliveries\)$/);
  await signIn(page, service().admin);
  await page.getByRole("link", { name: DEMO_SITE }).click();

  // A transport result to send: quick to solve.
  await page.getByRole("button", { name: "Run transport_reference" }).click();
  await expect(page.getByTestId("job-status")).toContainText("succeeded", { timeout: 200_000 });
  const transportJob = /\/jobs\/(\d+)/.exec(page.url())?.[1];
  expect(transportJob).toBeTruthy();

  await page.goto("/sites/1");
  await page.getByRole("link", { name: "Vehicles on this site" }).click();
  await expect(page.getByRole("heading", { name: "Vehicles", level: 1 })).toBeVisible();
  await expect(page.getByRole("navigation", { name: "main" }).getByRole("link", { name: "Vehicles" })).toBeVisible();

  await page.getByLabel("Name").fill("Loader 5");
  await page.getByLabel("CAN address (129–247)").fill("133");
  await page.getByRole("button", { name: "Register vehicle" }).click();
  const key = page.getByTestId("vehicle-key");
  await expect(key).toContainText("Keep this key");
  await expect(key).toContainText("will not show it again");
  await expect(key.locator("code.key")).toHaveText(/^[0-9a-f]{64}$/);

  const card = page.getByRole("region", { name: "Loader 5", exact: true });
  await expect(card).toContainText("CAN address 0x85 (133)");
  await expect(card).toContainText("reference-midsize");
  await expect(card.getByTestId("telemetry")).toContainText("No telemetry yet");
  await expect(card).toContainText("Nothing sent to this vehicle yet.");

  // The same address again: the API's 409 sentence, and nothing new listed.
  await page.getByLabel("Name").fill("Loader 5 again");
  await page.getByLabel("CAN address (129–247)").fill("133");
  await page.getByRole("button", { name: "Register vehicle" }).click();
  await expect(page.getByRole("alert")).toContainText("CAN address 133 is already vehicle");
  await expect(page.getByRole("region", { name: "Loader 5 again" })).toHaveCount(0);
  watch.allow(/status of 409 .*\/api\/v1\/vehicles\)$/);

  // A transport-only result: refused with the API's sentence; no delivery is made.
  const chooser = card.getByLabel("Result to send");
  await chooser.selectOption({ label: `Job ${transportJob}: transport_reference (transport)` });
  await card.getByRole("button", { name: "Send to vehicle" }).click();
  await expect(card.getByRole("alert")).toContainText("a transport-only solution carries no bucket angle");
  await expect(card).toContainText("Nothing sent to this vehicle yet.");

  // A loading-cycle result, when one exists (flow.spec runs one on the demo site before this spec).
  const cycleOption = chooser.locator("option", { hasText: "(cycle)" }).first();
  if ((await cycleOption.count()) > 0) {
    await chooser.selectOption({ label: (await cycleOption.textContent()) ?? "" });
    await card.getByRole("button", { name: "Send to vehicle" }).click();
    const row = card.getByTestId(/^deliveries-\d+$/);
    await expect(row.getByTestId("delivery-status")).toHaveText("queued");
    await expect(row).toContainText("not started"); // no gateway runs: nothing counted, nothing acked
  } else {
    test.info().annotations.push({ type: "note", description: "no loading-cycle result on the demo site: queued not checked" });
  }
  await page.getByRole("button", { name: "I have kept the key" }).click();
  await expect(page.getByTestId("vehicle-key")).toHaveCount(0);
  await expectAccessible(page, "the vehicles page");
  await screenshot(page, "vehicles");

  // A fleet key: the same vehicle and deliveries, no register or send controls.
  await page.getByRole("button", { name: "Sign out" }).click();
  await signIn(page, service().fleet);
  await page.goto("/sites/1/vehicles");
  await expect(page.getByRole("region", { name: "Loader 5", exact: true })).toContainText("No telemetry yet");
  await expect(page.getByText("This key is read-only")).toBeVisible();
  await expect(page.getByRole("heading", { name: "Register a vehicle" })).toHaveCount(0);
  await expect(page.getByRole("button", { name: "Send to vehicle" })).toHaveCount(0);
  await expect(page.getByRole("button", { name: "Register vehicle" })).toHaveCount(0);
  await expectAccessible(page, "the vehicles page, read-only");
});
