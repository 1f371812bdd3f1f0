import { describe, expect, it } from "vitest";
import { landXmlSurfaceNames } from "./landxml";

describe("landXmlSurfaceNames", () => {
  it("lists each Surface's name, and numbers unnamed ones as the service does", () => {
    const text = `<LandXML><Surfaces><Surface name="EG" desc="x"><Definition/></Surface>
      <Surface name='FG'></Surface><Surface></Surface></Surfaces></LandXML>`;
    expect(landXmlSurfaceNames(text)).toEqual(["EG", "FG", "surface 3"]);
  });
  it("does not take <Surfaces> for a surface", () => {
    expect(landXmlSurfaceNames("<Surfaces></Surfaces>")).toEqual([]);
  });
});
