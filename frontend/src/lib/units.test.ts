import { describe, expect, it } from "vitest";
import { formatDuration, formatFuelMass, formatMass, formatMoney, formatNumber, formatPercent, formatVolume } from "./units";

describe("unit formatting", () => {
  it("groups thousands and marks missing values", () => {
    expect(formatNumber(1240.4)).toBe("1,240");
    expect(formatNumber(3.14159, 2)).toBe("3.14");
    expect(formatNumber(null)).toBe("–");
    expect(formatNumber(Number.NaN)).toBe("–");
    expect(formatVolume(3538.056)).toBe("3,538 m³");
  });
  it("switches kg to t and g to kg at a thousand", () => {
    expect(formatMass(1500)).toBe("1.5 t");
    expect(formatMass(950)).toBe("950.0 kg");
    expect(formatFuelMass(115.94)).toBe("115.9 g");
    expect(formatFuelMass(2500)).toBe("2.50 kg");
  });
  it("writes durations in s, min and h", () => {
    expect(formatDuration(42.34)).toBe("42.3 s");
    expect(formatDuration(725)).toBe("12 min 05 s");
    expect(formatDuration(12000)).toBe("3 h 20 min");
    expect(formatDuration(undefined)).toBe("–");
  });
  it("formats money in a known currency, and an unknown code after the number", () => {
    expect(formatMoney(1234.5, "EUR")).toBe("€1,235");
    expect(formatMoney(10, "credits")).toBe("10 credits");
  });
  it("writes shares as percentages", () => {
    expect(formatPercent(0.973, 1)).toBe("97.3 %");
  });
});
