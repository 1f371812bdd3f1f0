import { describe, expect, it } from "vitest";
import { asFloat32, extentToLocal, frameAt, frameOfExtent, toLocal, toSite } from "./siteFrame";

describe("site frame", () => {
  it("keeps a millimetre at UTM northings once local, where float32 of the site value does not", () => {
    const frame = frameOfExtent([559705, 4380220, 559900, 4380500]);
    const y_m = 4380330.1234;
    const [, local] = toLocal(frame, 559740.0, y_m);
    // The GPU's float32 of the local value is within a micrometre-scale error; of the site value, tens of cm.
    expect(Math.abs(asFloat32(local) - (y_m - 4380220))).toBeLessThan(1e-5);
    expect(Math.abs(asFloat32(y_m) - y_m)).toBeGreaterThan(0.01);
  });

  it("round-trips site coordinates exactly through the local frame", () => {
    const frame = frameAt([559705.6, 4380220.2]);
    expect(frame.origin_m).toEqual([559705, 4380220]);
    const [lx, ly] = toLocal(frame, 559786.5, 4380350.5);
    expect(toSite(frame, lx, ly)).toEqual([559786.5, 4380350.5]);
  });

  it("moves an extent with its corner", () => {
    const frame = frameAt([100, 200]);
    expect(extentToLocal(frame, [100, 200, 130, 260])).toEqual([0, 0, 30, 60]);
    expect(frameOfExtent(null).origin_m).toEqual([0, 0]);
  });
});
