import { describe, expect, it } from "vitest";
import { dumpBeside, heightAt, normalAngle, surveyedCentre, toMillimetre } from "./sitePlacement";

// 3 x 2 cells of 3 m, south-west corner at (559705, 4380220); rows north first; the north-east cell has no data.
const GRID = {
  x0_m: 559705,
  y0_m: 4380220,
  cell_size_m: 3,
  row_count: 2,
  column_count: 3,
  elevation_m: [
    [1, 2, null],
    [4, 5, 6],
  ],
};

describe("site placement", () => {
  it("reads heights north first, and null off the grid or on no-data", () => {
    expect(heightAt(GRID, 559706, 4380221)).toBe(4); // south-west cell
    expect(heightAt(GRID, 559706, 4380224)).toBe(1); // north-west cell
    expect(heightAt(GRID, 559713, 4380224)).toBeNull(); // no data
    expect(heightAt(GRID, 559700, 4380221)).toBeNull(); // west of the grid
  });

  it("puts the dump beside a face as the report's truck stands beside its pile", () => {
    // The report's scene: toe (0, 0) facing -x gives the truck at (14, -4) facing +y.
    const dump = dumpBeside({ x_m: 0, y_m: 0, heading_rad: Math.PI });
    expect(dump.x_m).toBeCloseTo(14, 9);
    expect(dump.y_m).toBeCloseTo(-4, 9);
    expect(dump.heading_rad).toBeCloseTo(Math.PI / 2, 9);
    // Translated and turned with the face: the same distance, 14 m back and 4 m aside.
    const turned = dumpBeside({ x_m: 559790, y_m: 4380350, heading_rad: Math.PI / 2 });
    expect(Math.hypot(turned.x_m - 559790, turned.y_m - 4380350)).toBeCloseTo(Math.hypot(14, 4), 6);
    expect(turned.y_m).toBeCloseTo(4380336, 6);
  });

  it("tries the other side when the first is off the survey", () => {
    const grid = { x0_m: 0, y0_m: 0, cell_size_m: 1, row_count: 30, column_count: 30, elevation_m: Array.from({ length: 30 }, (_, r) => Array.from({ length: 30 }, (_c, c) => (c < 15 && r > 0 ? 1 : null))) };
    // Facing south from (12, 10): the dump is 14 m north; its first side (x = 16) is off the survey, the other (x = 8) on it.
    const dump = dumpBeside({ x_m: 12, y_m: 10, heading_rad: -Math.PI / 2 }, grid);
    expect(heightAt(grid, dump.x_m, dump.y_m)).not.toBeNull();
    expect(dump.x_m).toBeCloseTo(8, 6);
  });

  it("finds the surveyed cell nearest the centre", () => {
    expect(surveyedCentre(GRID)).toEqual([559709.5, 4380224.5]);
    expect(normalAngle(3 * Math.PI)).toBeCloseTo(Math.PI, 12);
    expect(normalAngle(-Math.PI / 2)).toBeCloseTo(-Math.PI / 2, 12);
    expect(toMillimetre(4380330.12345)).toBe(4380330.123);
  });
});
