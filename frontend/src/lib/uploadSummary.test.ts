import { describe, expect, it } from "vitest";
import { cutFillFacts, materialFacts, summaryNotes, surfaceFacts } from "./uploadSummary";

describe("upload summaries", () => {
  it("gives a grid's cells and area, not 0 points and 0 faces", () => {
    const facts = surfaceFacts({ point_count: 0, face_count: 0, valid_cell_count: 1088, nodata_cell_count: 412, planimetric_area_m2: 9792, elevation_min_m: 1595.1, elevation_max_m: 1610.2 });
    expect(facts[0]).toBe("1,088 cells surveyed, 412 no-data");
    expect(facts[1]).toBe("area 0.98 ha (9,792 m² surveyed)");
    expect(facts.join(" · ")).not.toContain("points");
  });

  it("gives a mesh's points and faces", () => {
    expect(surfaceFacts({ point_count: 7747, face_count: 15246, valid_cell_count: 0, nodata_cell_count: 0, planimetric_area_m2: 1e4 })[0]).toBe("7,747 points, 15,246 faces");
  });

  it("shows the compared area beside each surface's surveyed area, and copes without them", () => {
    const full = { cut_fill: { cut_bank_m3: 4896, fill_m3: 0, compared_area_m2: 9792, terrain_surveyed_area_m2: 9792, design_surveyed_area_m2: 9792 } };
    expect(cutFillFacts(full)).toEqual(["cut 4,896 m³, fill 0 m³", "compared on 9,792 m² (terrain surveyed 9,792 m², design 9,792 m²)"]);
    expect(cutFillFacts({ cut_fill: { cut_bank_m3: 1, fill_m3: 2, compared_area_m2: 50 } })[1]).toBe("compared on 50 m²");
    expect(cutFillFacts({})).toEqual([]);
  });

  it("reads notes and material shares", () => {
    expect(summaryNotes({ notes: ["the design covers 60 % of the survey", 3] })).toEqual(["the design covers 60 % of the survey"]);
    expect(materialFacts({ share_by_class: { silty_sand: 0.652 } }, 1)).toEqual(["silty sand 65.2 %"]);
  });
});
