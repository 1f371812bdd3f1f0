import { describe, expect, it } from "vitest";
import { latestPlannedPlanId, siteKpis } from "./siteKpis";

const plan = {
  shift_length_h: 10,
  currency: "EUR",
  totals: { tonnes: 2100, bank_m3: 1200, cycle_count: 240, cost: 490, fuel_l: 35, co2_kg: 93.8 },
};

describe("siteKpis", () => {
  it("measures progress as earthworks moved since the design's comparison", () => {
    const kpis = siteKpis({ cut_bank_m3: 3000, fill_m3: 1000 }, { cut_bank_m3: 2000, fill_m3: 1000 }, plan, 3);
    expect(kpis.cut_moved_m3).toBe(1000);
    expect(kpis.fill_moved_m3).toBe(0);
    expect(kpis.progress_share).toBeCloseTo(0.25, 12);
    expect(kpis.cut_remaining_m3).toBe(2000);
  });
  it("derives rates from the plan's totals and shift", () => {
    const kpis = siteKpis(null, null, plan, 3);
    expect(kpis.planned_t_per_h).toBeCloseTo(210, 12);
    expect(kpis.cycles_per_vehicle).toBeCloseTo(80, 12);
    expect(kpis.fuel_l_per_h).toBeCloseTo(3.5, 12);
    expect(kpis.fuel_l_per_t).toBeCloseTo(35 / 2100, 12);
    expect(kpis.progress_share).toBeNull();
  });
  it("never counts negative progress and leaves plan figures empty without a plan", () => {
    const kpis = siteKpis({ cut_bank_m3: 100, fill_m3: 0 }, { cut_bank_m3: 150, fill_m3: 0 }, null, null);
    expect(kpis.cut_moved_m3).toBe(0);
    expect(kpis.progress_share).toBe(0);
    expect(kpis.cost).toBeNull();
    expect(kpis.planned_t_per_h).toBeNull();
  });
});

describe("latest planned plan", () => {
  it("skips an infeasible plan and an unfinished one", () => {
    const plans = [
      { id: 1, summary: { status: "planned" } },
      { id: 2, summary: { status: "planned" } },
      { id: 3, summary: { status: "infeasible" } },
      { id: 4, summary: null },
    ];
    expect(latestPlannedPlanId(plans)).toBe(2);
    expect(latestPlannedPlanId(plans.slice(2))).toBeNull();
  });
});
