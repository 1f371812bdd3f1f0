// Who sees what: a fleet key gets no upload or run controls, another site's URLs show "not found" and no
// data, and every control can be reached by keyboard.
import type { Page } from "@playwright/test";
import { expect, expectAccessible, service, signIn, test } from "./fixtures";

test("a fleet key sees its site read-only, and nothing of the others", async ({ page, watch }) => {
  // The refused reads below are the point of the test; Chromium logs each as a console error.
  watch.allow(/status of 404 .*\/api\/v1\/(plans\/1|jobs\/1\/result|sites\/2(\/\w+)?)\)$/);
  await signIn(page, service().fleet);
  await expect(page.getByTestId("role")).toContainText("fleet");
  await expect(page.getByRole("link", { name: "Demo: the report's loading scene" })).toBeVisible();
  await expect(page.getByRole("link", { name: "Demo: clearing two spoil mounds" })).toHaveCount(0);
  await expect(page.getByRole("heading", { name: "Create a site" })).toHaveCount(0);

  await page.getByRole("link", { name: "Demo: the report's loading scene" }).click();
  await expect(page.getByRole("heading", { name: "Scenarios" })).toBeVisible();
  await expect(page.getByText("cycle_reference")).toBeVisible();
  await expect(page.getByTestId("site-actions")).toHaveCount(0);
  await expect(page.getByRole("button", { name: /^Run / })).toHaveCount(0);
  await expect(page.getByRole("link", { name: /Upload/ })).toHaveCount(0);
  await expectAccessible(page, "a fleet key's site page");

  // Typed URLs of another site: the plan and its job exist (the demo seed), but not for this key.
  for (const path of ["/sites/2", "/sites/2/plans/1", "/sites/2/results/1"]) {
    await page.goto(path);
    await expect(page.getByTestId("not-found")).toBeVisible();
    await expect(page.getByText("demo: two spoil mounds")).toHaveCount(0);
  }
  await page.goto("/sites/1/upload");
  await expect(page.getByRole("alert")).toContainText("read-only");
  await expect(page.locator("input[type=file]")).toHaveCount(0);
});

test("a result or plan under another site's URL is not found, even for an admin", async ({ page, watch }) => {
  watch.allow(/status of 404 .*\/api\/v1\/jobs\/999999\/result\)$/);
  await signIn(page, service().admin);
  await page.goto("/sites/1/plans/1"); // plan 1 belongs to site 2
  await expect(page.getByTestId("not-found")).toBeVisible();
  await expect(page.getByTestId("plan-page")).toHaveCount(0);
  await page.goto("/sites/1/results/999999");
  await expect(page.getByTestId("not-found")).toBeVisible();
  await page.goto("/sites/1/no/such/page");
  await expect(page.getByTestId("not-found")).toBeVisible();
});

/** Press Tab until focus comes back round; every visible control must have been focused once. */
async function expectKeyboardReachable(page: Page, what: string): Promise<void> {
  const controls = await page.evaluate(() => {
    // A radio group is one Tab stop (arrow keys move within it): only its checked radio is expected.
    const selector =
      "a[href], button:not([disabled]), input:not([disabled]):not([type=radio]), input[type=radio]:checked, select:not([disabled]), textarea, summary";
    // Rendered controls only: those in a closed <details> are reached once its summary opens it.
    const visible = [...document.querySelectorAll<HTMLElement>(selector)].filter((element) =>
      element.checkVisibility({ visibilityProperty: true, contentVisibilityAuto: true }),
    );
    document.querySelectorAll("[data-kb]").forEach((element) => element.removeAttribute("data-kb"));
    visible.forEach((element, i) => element.setAttribute("data-kb", String(i)));
    return visible.length;
  });
  const reached = new Set<string>();
  for (let press = 0; press < controls + 10; press++) {
    await page.keyboard.press("Tab");
    const index = await page.evaluate(() => document.activeElement?.getAttribute("data-kb") ?? null);
    if (index !== null) reached.add(index);
  }
  const missed = await page.evaluate(
    (seen) =>
      [...document.querySelectorAll<HTMLElement>("[data-kb]")]
        .filter((element) => !seen.includes(element.getAttribute("data-kb") ?? ""))
        .map((element) => element.outerHTML.slice(0, 120)),
    [...reached],
  );
  expect(missed, `controls of ${what} that Tab never reached`).toEqual([]);
  expect(reached.size).toBe(controls);
}

test("every control can be reached by keyboard", async ({ page, watch }) => {
  void watch;
  await page.goto("/signin");
  await expectKeyboardReachable(page, "sign-in");
  await page.getByLabel("API key").focus();
  await page.keyboard.type(service().admin);
  await page.keyboard.press("Enter"); // submit by keyboard
  await expect(page.getByRole("heading", { name: "Sites", level: 1 })).toBeVisible();
  await expectKeyboardReachable(page, "sites");
  await page.goto("/sites/1");
  await expect(page.getByRole("button", { name: "Run cycle_reference" })).toBeVisible();
  await expectKeyboardReachable(page, "site page");
  await page.goto("/sites/1/scenarios/new");
  await expect(page.getByRole("button", { name: "Save and run" })).toBeVisible();
  await expectKeyboardReachable(page, "scenario form");
  await page.goto("/sites/1/upload");
  await expectKeyboardReachable(page, "upload wizard");
  // Each step's options open from the keyboard, and then every option is reachable too.
  for (const summary of await page.locator("summary").all()) {
    await summary.focus();
    await page.keyboard.press("Enter");
  }
  await expect(page.locator("#design-crs")).toBeVisible();
  await expectKeyboardReachable(page, "upload wizard with its options open");
});
