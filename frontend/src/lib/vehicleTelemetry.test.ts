import { describe, expect, it } from "vitest";
import { deliveryInFlight, formatAge, formatChunks, formatEngineSpeed, formatFuelRate, formatPlanProgress, formatPosition, formatSpeed, freeCanAddress } from "./vehicleTelemetry";

describe("vehicle telemetry formatting", () => {
  it("converts speeds to km/h and rpm", () => {
    expect(formatSpeed(2.5)).toBe("9.0 km/h");
    expect(formatSpeed(-1)).toBe("-3.6 km/h");
    expect(formatSpeed(null)).toBe("–");
    expect(formatEngineSpeed(Math.PI * 50)).toBe("1,500 rpm"); // 50π rad/s = 25 rev/s
    expect(formatEngineSpeed(Number.NaN)).toBe("–");
  });
  it("writes fuel, position and plan progress", () => {
    expect(formatFuelRate(12.34)).toBe("12.3 L/h");
    expect(formatPosition(14.004, -4.2)).toBe("x 14.00 m, y -4.20 m");
    expect(formatPlanProgress(0, 0)).toBe("no plan");
    expect(formatPlanProgress(7, 42.4)).toBe("plan 7, 42.4 %");
  });
  it("writes chunks and ages", () => {
    expect(formatChunks(430, 1221)).toBe("430 of 1,221 chunks acked");
    expect(formatChunks(0, 0)).toBe("not started");
    const now = Date.parse("2026-12-18T12:00:00Z");
    expect(formatAge("2026-12-18T12:00:00.400Z", now)).toBe("just now");
    expect(formatAge("2026-12-18T11:59:57Z", now)).toBe("3 s ago");
    expect(formatAge("2026-12-18T11:55:00Z", now)).toBe("5 min ago");
    expect(formatAge("2026-12-18T09:00:00Z", now)).toBe("3 h ago");
    expect(formatAge("not a time", now)).toBe("–");
  });
  it("knows which deliveries still move and which CAN address is free", () => {
    expect(["queued", "sending", "delivered", "failed"].map(deliveryInFlight)).toEqual([true, true, false, false]);
    expect(freeCanAddress([])).toBe(0x81);
    expect(freeCanAddress([0x81, 0x82, 0x84])).toBe(0x83);
    expect(freeCanAddress(Array.from({ length: 119 }, (_, i) => i + 0x81))).toBeNull();
  });
});
