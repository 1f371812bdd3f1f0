// What every spec shares: the service's URL and keys, signing in, the console-error watch, axe, screenshots.
import AxeBuilder from "@axe-core/playwright";
import { expect, type Page, test as base } from "@playwright/test";
import { mkdirSync } from "node:fs";
import { join, resolve } from "node:path";

// Screenshots go to frontend/test-results/screenshots (ignored by git), so a test run changes no tracked
// file; E2E_SCREENSHOTS=docs refreshes the documentation's own copies in docs/screenshots.
export const SCREENSHOTS =
  process.env.E2E_SCREENSHOTS === "docs"
    ? resolve(import.meta.dirname, "..", "..", "docs", "screenshots")
    : resolve(import.meta.dirname, "..", "test-results", "screenshots");
export const TERRAIN = resolve(import.meta.dirname, "..", "..", "tests", "data", "terrain");

export function service() {
  const url = process.env.E2E_BASE_URL;
  const admin = process.env.E2E_ADMIN_KEY;
  const fleet = process.env.E2E_FLEET_KEY;
  if (!url || !admin || !fleet) throw new Error("e2e/global-setup.ts did not start the service");
  return { url, admin, fleet };
}

interface Watch {
  // Console errors and uncaught exceptions seen so far; a spec may allow some by a pattern.
  errors: string[];
  allow: (pattern: RegExp) => void;
}

export const test = base.extend<{ watch: Watch }>({
  baseURL: async ({}, use) => use(service().url),
  watch: async ({ page }, use) => {
    const errors: string[] = [];
    const allowed: RegExp[] = [];
    page.on("console", (message) => {
      if (message.type() === "error") errors.push(`console: ${message.text()} (${message.location().url})`);
    });
    page.on("pageerror", (error) => errors.push(`page error: ${error.message}`));
    await use({ errors, allow: (pattern) => allowed.push(pattern) });
    expect(errors.filter((text) => !allowed.some((pattern) => pattern.test(text)))).toEqual([]);
  },
});
export { expect };

export async function signIn(page: Page, key: string): Promise<void> {
  await page.goto("/signin");
  await page.getByLabel("API key").fill(key);
  await page.getByRole("button", { name: "Sign in" }).click();
  await expect(page.getByRole("heading", { name: "Sites", level: 1 })).toBeVisible();
}

/** axe-core on the page as it stands: no serious or critical violations. */
export async function expectAccessible(page: Page, what: string): Promise<void> {
  const results = await new AxeBuilder({ page }).withTags(["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]).analyze();
  const bad = results.violations
    .filter((violation) => violation.impact === "serious" || violation.impact === "critical")
    .map((violation) => `${violation.id} (${violation.impact}): ${violation.help} at ${violation.nodes.map((n) => n.target.join(" ")).join("; ")}`);
  expect(bad, `accessibility of ${what}`).toEqual([]);
}

export async function screenshot(page: Page, name: string): Promise<void> {
  mkdirSync(SCREENSHOTS, { recursive: true });
  await page.screenshot({ path: join(SCREENSHOTS, `${name}.png`), fullPage: true });
}

/**
 * Sample the map's WebGL canvas (copied onto a 2-D canvas) on a grid of points: how many distinct colours
 * it shows. A blank or uniform map shows one.
 */
export async function mapColourCount(page: Page): Promise<number> {
  return page.evaluate(() => {
    const canvas = document.querySelector<HTMLCanvasElement>("[data-testid=map-canvas] canvas");
    if (!canvas) return 0;
    const copy = document.createElement("canvas");
    copy.width = canvas.width;
    copy.height = canvas.height;
    const context = copy.getContext("2d");
    if (!context) return 0;
    context.drawImage(canvas, 0, 0);
    const colours = new Set<string>();
    for (let i = 1; i < 20; i++) {
      for (let j = 1; j < 20; j++) {
        const pixel = context.getImageData(Math.floor((copy.width * i) / 20), Math.floor((copy.height * j) / 20), 1, 1).data;
        colours.add(`${pixel[0]},${pixel[1]},${pixel[2]},${pixel[3]}`);
      }
    }
    return colours.size;
  });
}
