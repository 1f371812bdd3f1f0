import { describe, expect, it } from "vitest";
import { placeRefusal, refusalsAt, refusalsOf, unplacedRefusals } from "./refusals";

const ROWS = { goals: ["g1"], dumps: ["T1", "F1"], faces: ["C1-face"], fleet: ["reference-midsize"] };

describe("refusals", () => {
  it("splits a validation sentence by location and says it in the form's words", () => {
    const detail =
      "the request is not valid: body.dumps.0: Value error, truck stand T1 needs truck_count and haul_rate_t_per_h; " +
      "body.fleet.0.count: Input should be greater than or equal to 1; body.goals: List should have at least 1 item after validation, not 0";
    const refusals = refusalsOf(detail, "body.dumps.0");
    expect(refusals).toEqual([
      { field: "dumps.0", sentence: "truck stand T1 needs truck count and haul rate (t/h)" },
      { field: "fleet.0.count", sentence: "count must be at least 1" },
      { field: "goals", sentence: "goals: at least one is needed" },
    ]);
    expect(refusalsAt(refusals, "dumps.0")).toHaveLength(1);
    expect(refusalsAt(refusals, "dumps.1")).toHaveLength(0);
    expect(refusalsAt(refusals, "fleet.0")).toHaveLength(1);
  });

  it("keeps an engine sentence whole, with its field", () => {
    const refusals = refusalsOf("machine model tiny is not known: the machines are reference-midsize", "fleet.0.machine_model");
    expect(refusals).toEqual([{ field: "fleet.0.machine_model", sentence: "machine model tiny is not known: the machines are reference-midsize" }]);
  });

  it("puts a sentence that names a row beside that row", () => {
    const [face] = refusalsOf("face C1-face's toe (559786.5, 4380350.5) m is off the surveyed terrain", null);
    expect(placeRefusal(face, ROWS).field).toBe("faces.0");
    const [fill] = refusalsOf("fill zone F1 needs more room", null);
    expect(placeRefusal(fill, ROWS).field).toBe("dumps.1");
    const [other] = refusalsOf("the site has no design yet", null);
    expect(placeRefusal(other, ROWS).field).toBe("");
    expect(unplacedRefusals([other, placeRefusal(face, ROWS)], ["faces", "goals"])).toEqual([other]);
  });
});
