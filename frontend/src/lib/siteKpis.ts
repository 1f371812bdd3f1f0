// The site page's KPI figures, from the cut/fill now, the design's cut/fill at its upload, and the latest plan.

export interface CutFillVolumes {
  cut_bank_m3: number;
  fill_m3: number;
}

export interface PlanFigures {
  shift_length_h: number;
  currency: string;
  totals: { tonnes: number; bank_m3: number; cycle_count: number; cost: number; fuel_l: number; co2_kg: number } | null;
}

export interface SiteKpis {
  // Share of the design's earthworks (cut + fill, bank m³) done since the design was compared with the terrain.
  progress_share: number | null;
  cut_moved_m3: number | null;
  cut_remaining_m3: number | null;
  fill_moved_m3: number | null;
  fill_remaining_m3: number | null;
  planned_t_per_h: number | null;
  cycles_per_vehicle: number | null;
  fuel_l_per_h: number | null;
  fuel_l_per_t: number | null;
  co2_kg: number | null;
  cost: number | null;
  currency: string;
}

/**
 * `atDesign` is the cut/fill the service measured when the design was uploaded (the site before work);
 * `now` is the latest terrain against the design. Moved = then − now, never below zero (a newer survey
 * that shows more cut than the first, e.g. spoil dumped on a cut region, counts as no progress there).
 */
export function siteKpis(
  atDesign: CutFillVolumes | null,
  now: CutFillVolumes | null,
  plan: PlanFigures | null,
  vehicleCount: number | null,
): SiteKpis {
  const moved = (then: number | undefined, left: number | undefined) =>
    then === undefined || left === undefined ? null : Math.max(then - left, 0);
  const cutMoved = moved(atDesign?.cut_bank_m3, now?.cut_bank_m3);
  const fillMoved = moved(atDesign?.fill_m3, now?.fill_m3);
  const total = atDesign ? atDesign.cut_bank_m3 + atDesign.fill_m3 : null;
  const progress = total && cutMoved !== null && fillMoved !== null ? (cutMoved + fillMoved) / total : total === 0 ? 1 : null;
  const totals = plan?.totals ?? null;
  const hours = plan && plan.shift_length_h > 0 ? plan.shift_length_h : null;
  return {
    progress_share: progress,
    cut_moved_m3: cutMoved,
    cut_remaining_m3: now?.cut_bank_m3 ?? null,
    fill_moved_m3: fillMoved,
    fill_remaining_m3: now?.fill_m3 ?? null,
    planned_t_per_h: totals && hours ? totals.tonnes / hours : null,
    cycles_per_vehicle: totals && vehicleCount ? totals.cycle_count / vehicleCount : null,
    fuel_l_per_h: totals && hours ? totals.fuel_l / hours : null,
    fuel_l_per_t: totals && totals.tonnes > 0 ? totals.fuel_l / totals.tonnes : null,
    co2_kg: totals?.co2_kg ?? null,
    cost: totals?.cost ?? null,
    currency: plan?.currency ?? "",
  };
}

/** The plan the KPI tiles and the map show: the latest whose plan is `planned` (an infeasible one has no totals). */
export function latestPlannedPlanId(plans: readonly { id: number; summary: { status: string } | null }[]): number | null {
  return plans.filter((plan) => plan.summary?.status === "planned").at(-1)?.id ?? null;
}
