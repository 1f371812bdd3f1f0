// The site maps' scene and view, drawn on a 2-D canvas (components/MapCanvas.tsx). Positions are in a local frame
// (lib/siteFrame: site metres minus an origin, in float64), y north; the view maps them to CSS pixels.
//
// Why not WebGL: with no GPU (this machine's headless Chromium, a site office's thin client) WebGL runs in
// SwiftShader, whose frames cost seconds here (3 full-canvas textured quads: 160 ms; the demo site's map: 2-7 s a
// frame, each blocking the main thread at the compositor's read-back). A 2-D canvas draws the same map in tens of
// milliseconds on the CPU (decision #770).
import type { Rgba } from "./colourScales";
import type { PlacedLabel } from "./labelLayout";
import type { Extent } from "./mapView";
import type { Point } from "./siteFrame";

export type MapLayer =
  | { kind: "image"; id: string; image: CanvasImageSource; bounds: Extent; opacity: number }
  | { kind: "paths"; id: string; paths: { points: Point[]; colour: Rgba; closed?: boolean }[]; width_px: number }
  | { kind: "points"; id: string; points: { at: Point; colour: Rgba }[]; radius_px: number }
  | { kind: "labels"; id: string; labels: PlacedLabel[] };

export interface MapView {
  centre: Point; // local metres at the box's centre
  pixelsPerMetre: number;
}

/** The view that shows `extent` (local metres) in a width × height box with a margin on each side. */
export function fitView(extent: Extent, width_px: number, height_px: number, margin = 0.05): MapView {
  const width_m = Math.max(extent[2] - extent[0], 1e-6);
  const height_m = Math.max(extent[3] - extent[1], 1e-6);
  return {
    centre: [(extent[0] + extent[2]) / 2, (extent[1] + extent[3]) / 2],
    pixelsPerMetre: Math.min(width_px / width_m, height_px / height_m) * (1 - 2 * margin),
  };
}

/** A local position on screen (CSS pixels from the box's top-left). */
export function toScreen(view: MapView, width_px: number, height_px: number, [x, y]: Point): Point {
  return [width_px / 2 + (x - view.centre[0]) * view.pixelsPerMetre, height_px / 2 - (y - view.centre[1]) * view.pixelsPerMetre];
}

/** A screen position back in local metres. */
export function fromScreen(view: MapView, width_px: number, height_px: number, [sx, sy]: Point): Point {
  return [view.centre[0] + (sx - width_px / 2) / view.pixelsPerMetre, view.centre[1] - (sy - height_px / 2) / view.pixelsPerMetre];
}

/** Zoom by `factor` keeping the point under (sx, sy) where it is. */
export function zoomAt(view: MapView, width_px: number, height_px: number, at: Point, factor: number): MapView {
  const anchor = fromScreen(view, width_px, height_px, at);
  const pixelsPerMetre = view.pixelsPerMetre * factor;
  return {
    pixelsPerMetre,
    centre: [anchor[0] - (at[0] - width_px / 2) / pixelsPerMetre, anchor[1] + (at[1] - height_px / 2) / pixelsPerMetre],
  };
}

/** Move the view by a drag of (dx, dy) pixels: the map follows the pointer. */
export function panBy(view: MapView, dx_px: number, dy_px: number): MapView {
  return { ...view, centre: [view.centre[0] - dx_px / view.pixelsPerMetre, view.centre[1] + dy_px / view.pixelsPerMetre] };
}
