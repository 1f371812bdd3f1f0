// The demo's shift plan: the site page with its KPIs and map, the plan page, and the plan form.
import { expect, expectAccessible, mapColourCount, screenshot, service, signIn, test } from "./fixtures";

async function waitForDemoPlan(): Promise<void> {
  const { url, admin } = service();
  // The demo plan solves its candidate cycles at the service's start: minutes on a cold solver cache and a busy machine.
  const deadline = Date.now() + 600_000;
  while (Date.now() < deadline) {
    const plan = (await (await fetch(`${url}/api/v1/plans/1`, { headers: { Authorization: `Bearer ${admin}` } })).json()) as {
      status: string;
      message: string;
    };
    if (plan.status === "succeeded") return;
    if (plan.status === "failed" || plan.status === "cancelled") throw new Error(`the demo plan ${plan.status}: ${plan.message}`);
    await new Promise((wait) => setTimeout(wait, 1000));
  }
  throw new Error("the demo plan did not finish in time");
}

test("the demo plan: KPIs and map on the site page, then Gantt, costs and production", async ({ page, watch }) => {
  void watch;
  test.setTimeout(720_000);
  await waitForDemoPlan();
  await signIn(page, service().admin);
  await page.getByRole("link", { name: "Demo: clearing two spoil mounds" }).click();
  await expect(page.getByRole("group", { name: "Planned production" })).toContainText("t/h");
  await expect(page.getByRole("group", { name: "Cost" })).toContainText("€");
  await expect(page.getByText("Drawing the map…")).toHaveCount(0);
  // One path toggle per vehicle the plan's paths name (the plan chooses which of the fleet work).
  const { url: base, admin: key } = service();
  const paths = (await (await fetch(`${base}/api/v1/plans/1/paths`, { headers: { Authorization: `Bearer ${key}` } })).json()) as {
    features: { properties: { vehicle_id: string } }[];
  };
  const pathVehicles = [...new Set(paths.features.map((path) => path.properties.vehicle_id))];
  expect(pathVehicles.length).toBeGreaterThan(0);
  for (const vehicle of pathVehicles) await expect(page.getByRole("checkbox", { name: vehicle, exact: true })).toBeVisible();
  await expect.poll(() => mapColourCount(page)).toBeGreaterThan(5);
  // Hiding a vehicle's paths redraws the map without them.
  const before = await mapColourCount(page);
  await page.getByRole("checkbox", { name: "Cut / fill" }).uncheck();
  await expect.poll(() => mapColourCount(page)).not.toBe(before);
  await page.getByRole("checkbox", { name: "Cut / fill" }).check();
  await expectAccessible(page, "demo site");
  await screenshot(page, "site");

  await page.getByRole("link", { name: "demo: two spoil mounds to clear" }).click();
  await expect(page.getByTestId("plan-status")).toContainText("planned");
  const { url, admin } = service();
  const vehicles = (await (await fetch(`${url}/api/v1/plans/1/vehicles`, { headers: { Authorization: `Bearer ${admin}` } })).json()) as {
    data: { vehicle_id: string; events: { start_s: number; end_s: number }[] }[];
  };
  const events = vehicles.data.flatMap((vehicle) => vehicle.events.filter((event) => event.end_s > event.start_s));
  await expect(page.getByTestId("gantt")).toHaveAttribute("data-bars", String(events.length));
  await expect(page.getByTestId("vehicle-costs").locator("tbody tr")).toHaveCount(vehicles.data.length);
  await expect(page.getByTestId("production-curve")).toBeVisible();
  await expectAccessible(page, "plan");
  await screenshot(page, "plan");

  await page.goto("/sites/2/plans/new");
  await expect(page.getByLabel("Name")).toHaveValue(/\(again\)$/);
  await expect(page.getByRole("button", { name: "Remove T1" })).toBeVisible();
  await expectAccessible(page, "plan form");
  await screenshot(page, "plan-form");
});
