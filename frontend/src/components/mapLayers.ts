// The layers every map draws (lib/mapScene), built from site coordinates into the map's local frame.
import type { Rgba } from "../lib/colourScales";
import { placeLabels } from "../lib/labelLayout";
import type { MapLayer } from "../lib/mapScene";
import { gridExtent } from "../lib/mapView";
import { type Point, type SiteFrame, toLocal } from "../lib/siteFrame";
import { pixelsToCanvas } from "./MapCanvas";

/** Round markers with a white rim, in pixels whatever the zoom: faces, dumps, poses, the time marker. */
export function pointLayer<T>(
  id: string,
  frame: SiteFrame,
  data: readonly T[],
  getPosition: (item: T) => Point,
  colour: Rgba | ((item: T) => Rgba),
  radius_px = 7,
): MapLayer {
  return {
    kind: "points",
    id,
    radius_px,
    points: data.map((item) => ({ at: toLocal(frame, ...getPosition(item)), colour: typeof colour === "function" ? colour(item) : colour })),
  };
}

/** Polylines (site metres) of one width; `closed` ones are outlines. */
export function pathLayer<T>(
  id: string,
  frame: SiteFrame,
  data: readonly T[],
  getPath: (item: T) => readonly Point[],
  colour: Rgba | ((item: T) => Rgba),
  width_px = 2,
  closed = false,
): MapLayer {
  return {
    kind: "paths",
    id,
    width_px,
    paths: data.map((item) => ({
      points: getPath(item).map(([x, y]) => toLocal(frame, x, y)),
      colour: typeof colour === "function" ? colour(item) : colour,
      closed,
    })),
  };
}

type Grid = Parameters<typeof gridExtent>[0];

/** A grid the service sends (rows north first) as an image over its cells. */
export function gridBitmap(id: string, frame: SiteFrame, grid: Grid, pixels: Uint8ClampedArray, opacity = 1): MapLayer {
  const [minX, minY, maxX, maxY] = gridExtent(grid);
  const [x0, y0] = toLocal(frame, minX, minY);
  const [x1, y1] = toLocal(frame, maxX, maxY);
  return { kind: "image", id, image: pixelsToCanvas(pixels, grid.column_count, grid.row_count), bounds: [x0, y0, x1, y1], opacity };
}

export interface MapLabel {
  text: string;
  position: Point; // site metres
}

/** Labels laid out so that none overlaps another or a marker at this zoom (lib/labelLayout). */
export function labelLayer(id: string, frame: SiteFrame, labels: readonly MapLabel[], pixelsPerMetre: number): MapLayer {
  const local = labels.map((label) => {
    const [x, y] = toLocal(frame, ...label.position);
    return { x, y, text: label.text };
  });
  return { kind: "labels", id, labels: placeLabels(local, pixelsPerMetre) };
}
