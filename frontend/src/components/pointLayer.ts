// Round markers with a white rim, in pixels whatever the zoom: faces, dumps, poses, the time marker.
import { ScatterplotLayer } from "@deck.gl/layers";
import type { Rgba } from "../lib/colourScales";

export function pointLayer<T>(id: string, data: T[], getPosition: (item: T) => [number, number], colour: Rgba | ((item: T) => Rgba), radius_px = 7) {
  return new ScatterplotLayer<T>({
    id,
    data,
    getPosition,
    getFillColor: colour,
    radiusUnits: "pixels",
    getRadius: radius_px,
    stroked: true,
    getLineColor: [255, 255, 255, 255],
    lineWidthUnits: "pixels",
    updateTriggers: { getPosition: data },
  });
}
