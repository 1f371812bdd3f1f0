import { describe, expect, it } from "vitest";
import { indexAtTime, numericColumn, parseTrajectoryCsv, positionAtTime, seriesAgainstTime, timeToPixel } from "./trajectory";

describe("trajectory columns", () => {
  const columns = { t_s: [0, 1, 2], x_m: [0, 10, 10], y_m: [0, 0, 5], stage: ["a", "a", "b"] };
  it("pairs a column with time, scaled", () => {
    expect(seriesAgainstTime(columns, "x_m", 2)).toEqual([[0, 0], [1, 20], [2, 20]]);
    expect(seriesAgainstTime(columns, "missing")).toEqual([]);
    expect(numericColumn(columns, "stage")).toBeNull();
  });
  it("finds the sample at or before a time and interpolates the position", () => {
    expect(indexAtTime(columns.t_s, 1.5)).toBe(1);
    expect(indexAtTime(columns.t_s, -1)).toBe(0);
    expect(indexAtTime(columns.t_s, 9)).toBe(2);
    expect(positionAtTime(columns.t_s, columns.x_m, columns.y_m, 0.25)).toEqual([2.5, 0]);
    expect(positionAtTime(columns.t_s, columns.x_m, columns.y_m, 1.5)).toEqual([10, 2.5]);
  });
  it("parses the CSV download into the same columns", () => {
    expect(parseTrajectoryCsv("t_s,stage,x_m\n0,a,1.5\n0.5,b,2\n")).toEqual({ t_s: [0, 0.5], stage: ["a", "b"], x_m: [1.5, 2] });
  });
});

describe("timeToPixel", () => {
  const layout = { width_px: 1080, left_px: 64, right_px: 16 };
  it("maps the axis span linearly onto the plot area", () => {
    const whole = { t0_s: 0, t1_s: 20, startPercent: 0, endPercent: 100 };
    expect(timeToPixel(0, whole, layout)).toBe(64);
    expect(timeToPixel(20, whole, layout)).toBe(1064);
    expect(timeToPixel(5, whole, layout)).toBe(314);
  });
  it("follows a zoom and hides the line outside it", () => {
    const zoomed = { t0_s: 0, t1_s: 20, startPercent: 50, endPercent: 100 };
    expect(timeToPixel(15, zoomed, layout)).toBe(564);
    expect(timeToPixel(5, zoomed, layout)).toBeNull();
  });
});
