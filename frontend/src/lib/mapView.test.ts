import { describe, expect, it } from "vitest";
import { fitExtent, gridExtent, unionExtent } from "./mapView";

describe("map view", () => {
  it("unions extents and skips missing ones", () => {
    expect(unionExtent([[0, 0, 10, 5], null, [-5, 2, 3, 20]])).toEqual([-5, 0, 10, 20]);
    expect(unionExtent([undefined])).toBeNull();
  });
  it("fits the extent's longer side with its margin and centres it", () => {
    const view = fitExtent([0, 0, 160, 120], 800, 400, 0);
    expect(view.target).toEqual([80, 60, 0]);
    expect(2 ** view.zoom).toBeCloseTo(400 / 120, 12);
  });
  it("places a grid from its south-west corner", () => {
    expect(gridExtent({ x0_m: 10, y0_m: 20, cell_size_m: 2, row_count: 3, column_count: 4 })).toEqual([10, 20, 18, 26]);
  });
});
