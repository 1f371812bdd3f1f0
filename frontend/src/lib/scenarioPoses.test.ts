import { describe, expect, it } from "vitest";
import { scenarioMarkers } from "./scenarioPoses";

describe("scenario markers", () => {
  it("marks a cycle's pile and truck, and a transport's start and truck", () => {
    expect(scenarioMarkers({ kind: "cycle", pile: { x_m: 559790.5, y_m: 4380350.25, heading_rad: 1 }, dump: { x_m: 559800, y_m: 4380340, heading_rad: 0 } })).toEqual([
      { what: "pile", x_m: 559790.5, y_m: 4380350.25 },
      { what: "truck", x_m: 559800, y_m: 4380340 },
    ]);
    expect(scenarioMarkers({ kind: "transport", start: { x_m: 0, y_m: 0 }, end: { x_m: 14, y_m: -4 } }).map((m) => m.what)).toEqual(["start", "truck"]);
    expect(scenarioMarkers({ kind: "cycle", pile: null })).toEqual([]);
  });
});
