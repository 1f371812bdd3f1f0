// Reading a trajectory's columns (the service's JSON: name -> values on the time grid).

export type Columns = Record<string, (number | string)[]>;

/** A numeric column, or null when absent or not numeric. */
export function numericColumn(columns: Columns, name: string): number[] | null {
  const values = columns[name];
  if (!values || values.length === 0 || typeof values[0] !== "number") return null;
  return values as number[];
}

/** [t, value] pairs of a column against t_s, for a time plot. */
export function seriesAgainstTime(columns: Columns, name: string, scale = 1): [number, number][] {
  const t = numericColumn(columns, "t_s");
  const values = numericColumn(columns, name);
  if (!t || !values) return [];
  return t.map((time, i) => [time, values[i] * scale]);
}

/** The index of the last sample at or before t_s (binary search on the sorted time grid). */
export function indexAtTime(t_s: readonly number[], time_s: number): number {
  if (t_s.length === 0) return -1;
  let low = 0;
  let high = t_s.length - 1;
  if (time_s <= t_s[0]) return 0;
  if (time_s >= t_s[high]) return high;
  while (high - low > 1) {
    const middle = (low + high) >> 1;
    if (t_s[middle] <= time_s) low = middle;
    else high = middle;
  }
  return low;
}

/** The position at time_s, linearly between the samples around it. */
export function positionAtTime(t_s: readonly number[], x_m: readonly number[], y_m: readonly number[], time_s: number): [number, number] {
  const i = indexAtTime(t_s, time_s);
  if (i < 0) return [Number.NaN, Number.NaN];
  if (i >= t_s.length - 1) return [x_m[i], y_m[i]];
  const span = t_s[i + 1] - t_s[i];
  const f = span > 0 ? Math.min(Math.max((time_s - t_s[i]) / span, 0), 1) : 0;
  return [x_m[i] + (x_m[i + 1] - x_m[i]) * f, y_m[i] + (y_m[i + 1] - y_m[i]) * f];
}

/** Parse the service's trajectory CSV (a header row, then numbers or stage names) into columns. */
export function parseTrajectoryCsv(text: string): Columns {
  const lines = text.trim().split(/\r?\n/);
  const header = lines[0].split(",");
  const columns: Columns = Object.fromEntries(header.map((name) => [name, []]));
  for (const line of lines.slice(1)) {
    line.split(",").forEach((cell, i) => {
      const value = Number(cell);
      columns[header[i]].push(cell !== "" && Number.isFinite(value) ? value : cell);
    });
  }
  return columns;
}

/**
 * Where time_s falls, in pixels from the chart's left edge, on a time axis spanning [t0_s, t1_s] zoomed to
 * [start%, end%] of it, drawn between `left_px` and `width_px - right_px`; null outside the zoomed span.
 */
export function timeToPixel(
  time_s: number,
  span: { t0_s: number; t1_s: number; startPercent: number; endPercent: number },
  layout: { width_px: number; left_px: number; right_px: number },
): number | null {
  const full_s = span.t1_s - span.t0_s;
  const from_s = span.t0_s + (full_s * span.startPercent) / 100;
  const to_s = span.t0_s + (full_s * span.endPercent) / 100;
  if (!(to_s > from_s) || time_s < from_s || time_s > to_s) return null;
  const plot_px = layout.width_px - layout.left_px - layout.right_px;
  return layout.left_px + ((time_s - from_s) / (to_s - from_s)) * plot_px;
}
