// Where a new scenario or plan starts on a site: at a proposed face with a dump point beside it, inside the terrain.

export interface Pose {
  x_m: number;
  y_m: number;
  heading_rad: number;
}

export interface HeightGrid {
  x0_m: number;
  y0_m: number;
  cell_size_m: number;
  row_count: number;
  column_count: number;
  elevation_m: (number | null)[][]; // rows north first
}

// The report's scene (sec. 4.2.2): pile toe at (0, 0) facing -x, the truck at (14, -4) facing +y. In the pile's
// frame the truck stands 14 m behind the toe and 4 m to the loader's left, turned a quarter right: a geometry
// that solves. The same offset is put beside any face; the mirrored side is tried when the first is off the survey.
const DUMP_BACK_M = 14;
const DUMP_SIDE_M = 4;

/** The grid's height at (x, y) in site metres; null off the grid or on a no-data cell. */
export function heightAt(grid: HeightGrid, x_m: number, y_m: number): number | null {
  const col = Math.floor((x_m - grid.x0_m) / grid.cell_size_m);
  const rowFromSouth = Math.floor((y_m - grid.y0_m) / grid.cell_size_m);
  if (col < 0 || col >= grid.column_count || rowFromSouth < 0 || rowFromSouth >= grid.row_count) return null;
  return grid.elevation_m[grid.row_count - 1 - rowFromSouth]?.[col] ?? null;
}

export function onSurvey(grid: HeightGrid | null, x_m: number, y_m: number): boolean {
  return grid === null || heightAt(grid, x_m, y_m) !== null;
}

/** A dump pose beside a face's toe, as the report's truck stands beside its pile; on the survey when either side is. */
export function dumpBeside(toe: Pose, grid: HeightGrid | null = null): Pose {
  const forward: [number, number] = [Math.cos(toe.heading_rad), Math.sin(toe.heading_rad)];
  const left: [number, number] = [-forward[1], forward[0]];
  const options = [1, -1].map((side) => ({
    x_m: toe.x_m - DUMP_BACK_M * forward[0] + side * DUMP_SIDE_M * left[0],
    y_m: toe.y_m - DUMP_BACK_M * forward[1] + side * DUMP_SIDE_M * left[1],
    heading_rad: normalAngle(toe.heading_rad - (side * Math.PI) / 2),
  }));
  return options.find((pose) => onSurvey(grid, pose.x_m, pose.y_m)) ?? options[0];
}

/** An angle in (-π, π]. */
export function normalAngle(rad: number): number {
  const turned = rad - 2 * Math.PI * Math.floor((rad + Math.PI) / (2 * Math.PI));
  return turned === -Math.PI ? Math.PI : turned;
}

/** The surveyed cell nearest the grid's centre (the centre itself when surveyed): where a pose starts without a face. */
export function surveyedCentre(grid: HeightGrid): [number, number] {
  const cx = grid.x0_m + (grid.column_count * grid.cell_size_m) / 2;
  const cy = grid.y0_m + (grid.row_count * grid.cell_size_m) / 2;
  let best: [number, number] = [cx, cy];
  let bestDistance = Number.POSITIVE_INFINITY;
  grid.elevation_m.forEach((row, r) =>
    row.forEach((z, c) => {
      if (z === null) return;
      const x = grid.x0_m + (c + 0.5) * grid.cell_size_m;
      const y = grid.y0_m + (grid.row_count - 0.5 - r) * grid.cell_size_m;
      const distance = (x - cx) ** 2 + (y - cy) ** 2;
      if (distance < bestDistance) {
        bestDistance = distance;
        best = [x, y];
      }
    }),
  );
  return best;
}

/** Round to a millimetre: what a form shows and sends of a picked or proposed position. */
export function toMillimetre(value_m: number): number {
  return Math.round(value_m * 1000) / 1000;
}
