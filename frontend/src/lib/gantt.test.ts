import { describe, expect, it } from "vitest";
import { layoutGantt, productionCurve } from "./gantt";

describe("layoutGantt", () => {
  const vehicles = [
    {
      vehicle_id: "L1",
      events: [
        { kind: "move", start_s: 0, end_s: 360 },
        { kind: "cycle", start_s: 360, end_s: 405, candidate_id: "F1-D1" },
        { kind: "wait", start_s: 405, end_s: 405 },
        { kind: "cycle", start_s: 400, end_s: 450, candidate_id: "F1-D1" },
      ],
    },
    { vehicle_id: "L2", events: [{ kind: "refuel", start_s: 3600, end_s: 7200 }] },
  ];
  const layout = layoutGantt(vehicles);

  it("gives one row per vehicle in order", () => {
    expect(layout.rows).toEqual(["L1", "L2"]);
  });
  it("drops empty events and clips overlaps so bars never overlap in a row", () => {
    const l1 = layout.bars.filter((bar) => bar.row === 0);
    expect(l1.map((bar) => bar.kind)).toEqual(["move", "cycle", "cycle"]);
    for (let i = 1; i < l1.length; i++) expect(l1[i].start_h).toBeGreaterThanOrEqual(l1[i - 1].end_h);
    expect(l1[2].start_h).toBeCloseTo(405 / 3600, 12);
  });
  it("sums hours by kind and maps unknown kinds to other", () => {
    expect(layout.hoursByKind[0].move).toBeCloseTo(0.1, 12);
    expect(layout.hoursByKind[0].cycle).toBeCloseTo((45 + 45) / 3600, 12);
    expect(layout.hoursByKind[1].other).toBeCloseTo(1, 12);
    expect(layout.end_h).toBeCloseTo(2, 12);
  });
});

describe("productionCurve", () => {
  it("steps up by each cycle's tonnes at its end, in time order", () => {
    expect(productionCurve([{ end_s: 7200, tonnes: 2 }, { end_s: 3600, tonnes: 1.5 }])).toEqual([
      [0, 0],
      [1, 1.5],
      [2, 3.5],
    ]);
  });
});
