import { describe, expect, it } from "vitest";
import { fitView, fromScreen, panBy, toScreen, zoomAt } from "./mapScene";

describe("map scene view", () => {
  it("fits an extent and centres it", () => {
    const view = fitView([0, 0, 160, 120], 800, 400, 0);
    expect(view.centre).toEqual([80, 60]);
    expect(view.pixelsPerMetre).toBeCloseTo(400 / 120, 12);
    // North up: the extent's north-west corner is at the top, its middle at the box's middle.
    expect(toScreen(view, 800, 400, [80, 60])).toEqual([400, 200]);
    expect(toScreen(view, 800, 400, [80, 120])[1]).toBeCloseTo(0, 9);
  });

  it("maps screen to map and back", () => {
    const view = { centre: [12.5, -3] as [number, number], pixelsPerMetre: 7 };
    const back = fromScreen(view, 640, 360, toScreen(view, 640, 360, [33.25, 8.5]));
    expect(back[0]).toBeCloseTo(33.25, 9);
    expect(back[1]).toBeCloseTo(8.5, 9);
  });

  it("zooms about the pointer and pans with the drag", () => {
    const view = fitView([0, 0, 100, 100], 400, 400, 0);
    const zoomed = zoomAt(view, 400, 400, [100, 100], 2);
    expect(zoomed.pixelsPerMetre).toBeCloseTo(8, 9);
    const kept = fromScreen(zoomed, 400, 400, [100, 100]);
    const before = fromScreen(view, 400, 400, [100, 100]);
    expect(kept[0]).toBeCloseTo(before[0], 9);
    expect(kept[1]).toBeCloseTo(before[1], 9);
    const moved = panBy(view, 40, 0);
    expect(toScreen(moved, 400, 400, [50, 50])[0]).toBeCloseTo(240, 9);
  });
});
