import { describe, expect, it } from "vitest";
import { categoricalColour, cutFillColour, elevationColour, paintGrid } from "./colourScales";

describe("cutFillColour", () => {
  it("is one neutral colour inside the tolerance band, on both sides", () => {
    expect(cutFillColour(0.04, 3, 0.05)).toEqual(cutFillColour(-0.05, 3, 0.05));
    expect(cutFillColour(0, 3, 0.05)).toEqual([247, 247, 247, 110]);
  });
  it("turns red for cut and blue for fill, deepening with depth", () => {
    const cutShallow = cutFillColour(0.5, 3, 0.05);
    const cutDeep = cutFillColour(3, 3, 0.05);
    const fillDeep = cutFillColour(-3, 3, 0.05);
    expect(cutDeep.slice(0, 3)).toEqual([178, 24, 43]);
    expect(fillDeep.slice(0, 3)).toEqual([33, 102, 172]);
    expect(cutShallow[1]).toBeGreaterThan(cutDeep[1]); // less saturated nearer the band
  });
  it("clamps beyond the range and hides non-finite cells", () => {
    expect(cutFillColour(9, 3, 0.05)).toEqual(cutFillColour(3, 3, 0.05));
    expect(cutFillColour(Number.NaN, 3, 0.05)[3]).toBe(0);
  });
});

describe("elevationColour", () => {
  it("runs from the low stop to the high stop and clamps", () => {
    expect(elevationColour(0)).toEqual([26, 150, 65, 255]);
    expect(elevationColour(1)).toEqual([165, 110, 70, 255]);
    expect(elevationColour(-1)).toEqual(elevationColour(0));
    expect(elevationColour(0.5)).toEqual([255, 255, 191, 255]);
  });
});

describe("categoricalColour", () => {
  it("repeats after eight and takes negative indices", () => {
    expect(categoricalColour(8)).toEqual(categoricalColour(0));
    expect(categoricalColour(-1)).toEqual(categoricalColour(7));
  });
});

describe("paintGrid", () => {
  it("writes one RGBA pixel per cell, row by row, transparent for missing cells", () => {
    const pixels = paintGrid([[1, null], [2, 3]], (v) => [v, v, v, 255]);
    expect(Array.from(pixels)).toEqual([1, 1, 1, 255, 0, 0, 0, 0, 2, 2, 2, 255, 3, 3, 3, 255]);
  });
});
