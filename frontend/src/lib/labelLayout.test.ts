import { describe, expect, it } from "vitest";
import { anyOverlap, placeLabels } from "./labelLayout";

describe("label layout", () => {
  it("keeps one label above its point when nothing is near", () => {
    const [label] = placeLabels([{ x: 10, y: 10, text: "C1-face" }], 4);
    expect(label.offset_px).toEqual([0, -16]);
  });

  it("moves labels of nearby points apart so that none overlap", () => {
    // A face and its truck stand 1 m apart, at 4 px per metre: their labels would share a line.
    const labels = [
      { x: 0, y: 0, text: "C1-face" },
      { x: 1, y: 0.5, text: "T1 (2 trucks)" },
      { x: 0.5, y: -0.5, text: "C2-face" },
    ];
    const naive = labels.map((label) => ({ ...label, offset_px: [0, -14] as [number, number] }));
    expect(anyOverlap(naive, 4)).toBe(true);
    const placed = placeLabels(labels, 4);
    expect(placed).toHaveLength(3);
    expect(anyOverlap(placed, 4)).toBe(false);
  });

  it("leaves out a label with no clear place rather than overlap", () => {
    const crowd = Array.from({ length: 40 }, (_, i) => ({ x: 0, y: i * 0.01, text: `face ${i}` }));
    const placed = placeLabels(crowd, 1);
    expect(placed.length).toBeLessThan(40);
    expect(anyOverlap(placed, 1)).toBe(false);
  });
});
