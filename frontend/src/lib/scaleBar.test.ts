import { describe, expect, it } from "vitest";
import { scaleBar } from "./scaleBar";

describe("scaleBar", () => {
  it("picks the longest 1-2-5 length that fits", () => {
    expect(scaleBar(0.5, 120)).toEqual({ length_m: 50, width_px: 100, label: "50 m" });
    expect(scaleBar(1, 120).length_m).toBe(100);
    expect(scaleBar(3, 120).length_m).toBe(200);
  });
  it("labels kilometres and centimetres", () => {
    expect(scaleBar(20, 120).label).toBe("2 km");
    expect(scaleBar(0.002, 120).label).toBe("20 cm");
  });
});
