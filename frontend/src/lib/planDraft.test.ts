import { describe, expect, it } from "vitest";
import { DEFAULT_HAUL_RATE_T_PER_H, DEFAULT_TRUCK_COUNT, DEFAULT_TRUCK_PAYLOAD_KG, firstGoalTonnes, freeId, newSiteDraft, updateRow } from "./planDraft";

describe("plan draft", () => {
  it("starts a new site's plan from its proposed faces with a truck stand beside the first", () => {
    const draft = newSiteDraft(
      [
        { region_id: "C1", face_id: "C1-face", region_volume_m3: 4000, x_m: 559786.5, y_m: 4380350.5, heading_rad: Math.PI },
        { region_id: "C2", face_id: "C2-face", region_volume_m3: 100, x_m: null, y_m: null, heading_rad: null },
      ],
      null,
      "reference-midsize",
    );
    expect(draft.faces).toEqual([{ face_id: "C1-face", x_m: 559786.5, y_m: 4380350.5, heading_rad: Math.PI, region_id: "C1" }]);
    expect(draft.dumps).toHaveLength(1);
    const [stand] = draft.dumps;
    expect(stand.kind).toBe("truck");
    expect(stand.x_m).toBeCloseTo(559800.5, 6);
    expect(stand.y_m).toBeCloseTo(4380346.5, 6);
    expect([stand.truck_count, stand.haul_rate_t_per_h, stand.truck_payload_kg]).toEqual([DEFAULT_TRUCK_COUNT, DEFAULT_HAUL_RATE_T_PER_H, DEFAULT_TRUCK_PAYLOAD_KG]);
    expect(draft.goals).toEqual([{ goal_id: "C1 out", region_id: "C1", dump_ids: ["T1"], tonnes: 500 }]);
    expect(draft.fleet[0]).toMatchObject({ machine_model: "reference-midsize", count: 1 });
  });

  it("proposes nothing where nothing was proposed", () => {
    expect(newSiteDraft([], null, "reference-midsize")).toMatchObject({ faces: [], dumps: [], goals: [] });
  });

  it("keeps the haul rate consistent with its trucks: 2 x 28 t away 0.56 h", () => {
    expect((DEFAULT_TRUCK_COUNT * DEFAULT_TRUCK_PAYLOAD_KG) / 1000 / 0.56).toBeCloseTo(DEFAULT_HAUL_RATE_T_PER_H, 0);
  });

  it("sizes a first goal within half its region at a light density", () => {
    expect(firstGoalTonnes(100)).toBe(75);
    expect(firstGoalTonnes(1e6)).toBe(500);
    expect(firstGoalTonnes(0.1)).toBe(1);
  });

  it("updates one row and finds free ids", () => {
    expect(updateRow([{ a: 1 }, { a: 2 }], 1, { a: 5 })).toEqual([{ a: 1 }, { a: 5 }]);
    expect(freeId("T", ["T1", "T3"])).toBe("T2");
  });
});
