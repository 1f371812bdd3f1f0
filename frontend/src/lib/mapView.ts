// Fitting the site map's orthographic view (site metres, y north) to an extent.

export type Extent = [number, number, number, number]; // min_x, min_y, max_x, max_y in m

/** The union of extents, ignoring missing ones; null when there are none. */
export function unionExtent(extents: readonly (Extent | null | undefined)[]): Extent | null {
  const present = extents.filter((extent): extent is Extent => Boolean(extent));
  if (present.length === 0) return null;
  return [
    Math.min(...present.map((e) => e[0])),
    Math.min(...present.map((e) => e[1])),
    Math.max(...present.map((e) => e[2])),
    Math.max(...present.map((e) => e[3])),
  ];
}

/** Centre and zoom (2^zoom pixels per metre) that show `extent` in a width × height box with a margin. */
export function fitExtent(extent: Extent, width_px: number, height_px: number, margin = 0.05) {
  const width_m = Math.max(extent[2] - extent[0], 1e-6);
  const height_m = Math.max(extent[3] - extent[1], 1e-6);
  const pixelsPerMetre = Math.min(width_px / width_m, height_px / height_m) * (1 - 2 * margin);
  return {
    target: [(extent[0] + extent[2]) / 2, (extent[1] + extent[3]) / 2, 0] as [number, number, number],
    zoom: Math.log2(pixelsPerMetre),
  };
}

/** The extent of a JSON grid the service sends (x0, y0 the south-west corner). */
export function gridExtent(grid: { x0_m: number; y0_m: number; cell_size_m: number; row_count: number; column_count: number }): Extent {
  return [grid.x0_m, grid.y0_m, grid.x0_m + grid.column_count * grid.cell_size_m, grid.y0_m + grid.row_count * grid.cell_size_m];
}
