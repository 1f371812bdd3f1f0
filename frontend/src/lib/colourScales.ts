// Colour scales for the site map. Colours are [r, g, b, a] bytes, as ImageData takes them.
export type Rgba = [number, number, number, number];

// Cut (ground above design) in brown-red, fill (ground below design) in blue: the convention of
// earthworks cut/fill maps (ColorBrewer's RdBu diverging scheme, end colours).
const CUT_RGB: [number, number, number] = [178, 24, 43];
const FILL_RGB: [number, number, number] = [33, 102, 172];
const ON_GRADE_RGB: [number, number, number] = [247, 247, 247];

function mix(a: readonly number[], b: readonly number[], t: number): [number, number, number] {
  return [0, 1, 2].map((i) => Math.round(a[i] + (b[i] - a[i]) * t)) as [number, number, number];
}

function clamp01(t: number): number {
  return Math.min(1, Math.max(0, t));
}

/**
 * The cut/fill colour of a cell: depth_m > 0 is cut, < 0 fill. Within ±tolerance_m the cell is on grade
 * (one neutral colour, the tolerance band); beyond it the colour deepens linearly to full at ±range_m.
 */
export function cutFillColour(depth_m: number, range_m: number, tolerance_m: number): Rgba {
  if (!Number.isFinite(depth_m)) return [0, 0, 0, 0];
  const magnitude = Math.abs(depth_m);
  if (magnitude <= tolerance_m) return [...ON_GRADE_RGB, 110]; // see-through: the terrain shows under on-grade ground
  const span = Math.max(range_m - tolerance_m, 1e-9);
  const t = clamp01((magnitude - tolerance_m) / span);
  const end = depth_m > 0 ? CUT_RGB : FILL_RGB;
  return [...mix(ON_GRADE_RGB, end, 0.25 + 0.75 * t), 230];
}

// A hypsometric ramp, low green through tan to high white-brown (the usual topographic tints).
const ELEVATION_STOPS: [number, number, number][] = [
  [26, 150, 65],
  [166, 217, 106],
  [255, 255, 191],
  [253, 174, 97],
  [165, 110, 70],
];

/** The elevation colour at t in 0..1 of the site's elevation range. */
export function elevationColour(t: number): Rgba {
  const u = clamp01(t) * (ELEVATION_STOPS.length - 1);
  const i = Math.min(Math.floor(u), ELEVATION_STOPS.length - 2);
  return [...mix(ELEVATION_STOPS[i], ELEVATION_STOPS[i + 1], u - i), 255];
}

// Okabe-Ito: eight colours told apart by readers with each common colour-vision deficiency.
const CATEGORICAL: [number, number, number][] = [
  [0, 114, 178],
  [230, 159, 0],
  [0, 158, 115],
  [204, 121, 167],
  [86, 180, 233],
  [213, 94, 0],
  [240, 228, 66],
  [0, 0, 0],
];

/** The colour of category `index` (a vehicle, a soil class); repeats after eight. */
export function categoricalColour(index: number, alpha = 255): Rgba {
  const n = CATEGORICAL.length;
  return [...CATEGORICAL[((index % n) + n) % n], alpha];
}

/** A CSS colour string for an Rgba. */
export function cssColour([r, g, b, a]: Rgba): string {
  return `rgba(${r}, ${g}, ${b}, ${(a / 255).toFixed(3)})`;
}

/**
 * Paint a grid of values (rows north first, as the service sends them) into RGBA pixels, one per cell,
 * for an ImageData drawn as the map's image. NaN or null cells are transparent.
 */
export function paintGrid(rows: readonly (readonly (number | null)[])[], colour: (value: number) => Rgba): Uint8ClampedArray {
  const height = rows.length;
  const width = height > 0 ? rows[0].length : 0;
  const pixels = new Uint8ClampedArray(width * height * 4);
  for (let r = 0; r < height; r++) {
    const row = rows[r];
    for (let c = 0; c < width; c++) {
      const value = row[c];
      const rgba: Rgba = value === null || !Number.isFinite(value) ? [0, 0, 0, 0] : colour(value);
      pixels.set(rgba, (r * width + c) * 4);
    }
  }
  return pixels;
}

/** The terrain's heights painted on the elevation ramp over its own range; null when it has no surveyed cell. */
export function paintElevation(grid: { elevation_m: (number | null)[][]; elevation_range_m: number[] | null }): Uint8ClampedArray | null {
  if (!grid.elevation_range_m) return null;
  const [low, high] = grid.elevation_range_m;
  return paintGrid(grid.elevation_m, (z) => elevationColour((z - low) / Math.max(high - low, 1e-9)));
}
