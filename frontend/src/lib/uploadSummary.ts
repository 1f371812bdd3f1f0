// The figures of an upload's summary a site manager checks first, as the upload wizard and the site page show them.
import { formatNumber, formatPercent } from "./units";

type Summary = Record<string, unknown>;

function numberIn(summary: Summary | undefined, key: string): number | null {
  const value = summary?.[key];
  return typeof value === "number" ? value : null;
}

const squareMetres = (area_m2: number | null) => (area_m2 === null ? "–" : `${formatNumber(area_m2)} m²`);

/** A terrain's or design's size: its points and faces for a mesh, its surveyed and no-data cells for a grid. */
export function surfaceFacts(summary: Summary): string[] {
  const cells = numberIn(summary, "valid_cell_count");
  const nodata = numberIn(summary, "nodata_cell_count");
  const isGrid = (cells ?? 0) > 0 || (nodata ?? 0) > 0;
  const size = isGrid
    ? `${formatNumber(cells)} cells surveyed${nodata ? `, ${formatNumber(nodata)} no-data` : ""}`
    : `${formatNumber(numberIn(summary, "point_count"))} points, ${formatNumber(numberIn(summary, "face_count"))} faces`;
  const area_m2 = numberIn(summary, "planimetric_area_m2");
  const facts = [
    size,
    `area ${formatNumber((area_m2 ?? 0) / 1e4, 2)} ha${isGrid ? ` (${squareMetres(area_m2)} surveyed)` : ""}`,
    `elevation ${formatNumber(numberIn(summary, "elevation_min_m"), 2)}–${formatNumber(numberIn(summary, "elevation_max_m"), 2)} m`,
  ];
  if (typeof summary.source_linear_unit === "string") facts.push(`read in ${summary.source_linear_unit}`);
  if (typeof summary.surface_name === "string") facts.push(`surface “${summary.surface_name}”`);
  return facts;
}

/**
 * A design's cut/fill against the terrain: volumes, and the area compared beside each surface's surveyed area
 * (terrain_surveyed_area_m2 / design_surveyed_area_m2 where the service gives them).
 */
export function cutFillFacts(summary: Summary): string[] {
  const cutFill = summary.cut_fill as Summary | undefined;
  if (!cutFill) return [];
  const facts = [`cut ${formatNumber(numberIn(cutFill, "cut_bank_m3"))} m³, fill ${formatNumber(numberIn(cutFill, "fill_m3"))} m³`];
  const compared = numberIn(cutFill, "compared_area_m2");
  if (compared !== null) {
    const terrain = numberIn(cutFill, "terrain_surveyed_area_m2");
    const design = numberIn(cutFill, "design_surveyed_area_m2");
    const beside = [terrain === null ? null : `terrain surveyed ${squareMetres(terrain)}`, design === null ? null : `design ${squareMetres(design)}`].filter(Boolean);
    facts.push(`compared on ${squareMetres(compared)}${beside.length ? ` (${beside.join(", ")})` : ""}`);
  }
  return facts;
}

/** The notes a summary carries (a design covering part of the survey says so here). */
export function summaryNotes(summary: Summary): string[] {
  return Array.isArray(summary.notes) ? summary.notes.filter((note): note is string => typeof note === "string") : [];
}

/** A material map's classes and their shares. */
export function materialFacts(summary: Summary, digits = 0): string[] {
  const shares = (summary.share_by_class ?? {}) as Record<string, number>;
  return Object.entries(shares).map(([soil, share]) => `${soil.replaceAll("_", " ")} ${formatPercent(share, digits)}`);
}
