// Drawing in a local frame: a renderer holds positions in float32 (24-bit mantissa: WebGL on the GPU, Skia's
// paths on a 2-D canvas), so a northing of 4,380,330 m keeps only 0.25-0.5 m there. Every map subtracts a reference
// point (the terrain's south-west corner, or the first point drawn) in float64 before anything is drawn, and adds
// it back on a click.

export type Point = [number, number];

export interface SiteFrame {
  // The reference point in site metres (float64): local (0, 0).
  origin_m: Point;
}

/** A frame whose origin is `origin_m`, rounded to whole metres so that labels and scale read cleanly. */
export function frameAt(origin_m: Point): SiteFrame {
  return { origin_m: [Math.floor(origin_m[0]), Math.floor(origin_m[1])] };
}

/** The frame for an extent (min x, min y, max x, max y): its south-west corner. */
export function frameOfExtent(extent: readonly [number, number, number, number] | null): SiteFrame {
  return extent ? frameAt([extent[0], extent[1]]) : frameAt([0, 0]);
}

export function toLocal(frame: SiteFrame, x_m: number, y_m: number): Point {
  return [x_m - frame.origin_m[0], y_m - frame.origin_m[1]];
}

export function toSite(frame: SiteFrame, local_x_m: number, local_y_m: number): Point {
  return [local_x_m + frame.origin_m[0], local_y_m + frame.origin_m[1]];
}

export function extentToLocal(
  frame: SiteFrame,
  extent: readonly [number, number, number, number],
): [number, number, number, number] {
  const [x0, y0] = toLocal(frame, extent[0], extent[1]);
  const [x1, y1] = toLocal(frame, extent[2], extent[3]);
  return [x0, y0, x1, y1];
}

/** Float32 rounding, as the GPU stores a coordinate: what a local frame avoids. */
export function asFloat32(value: number): number {
  return Math.fround(value);
}
