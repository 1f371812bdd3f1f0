// The per-vehicle Gantt's layout: one row per vehicle, one bar per event, in hours from the shift start.
export type GanttKind = "cycle" | "move" | "wait" | "other";

export interface GanttEventIn {
  kind: string;
  start_s: number;
  end_s: number;
  candidate_id?: string | null;
}

export interface GanttVehicleIn {
  vehicle_id: string;
  events: readonly GanttEventIn[];
}

export interface GanttBar {
  row: number;
  vehicle_id: string;
  kind: GanttKind;
  start_h: number;
  end_h: number;
  label: string;
}

export interface GanttLayout {
  rows: string[];
  bars: GanttBar[];
  // Hours of each kind per vehicle, in row order: what the bars add up to.
  hoursByKind: Record<GanttKind, number>[];
  end_h: number;
}

function kindOf(kind: string): GanttKind {
  return kind === "cycle" || kind === "move" || kind === "wait" ? kind : "other";
}

/**
 * Lay out vehicles' timelines. Events are sorted by start; zero-length ones are dropped (they draw
 * nothing); an event that starts before the previous one ends is clipped to start there, so bars never
 * overlap in a row. Consecutive cycles stay separate bars (each is one bucket cycle).
 */
export function layoutGantt(vehicles: readonly GanttVehicleIn[]): GanttLayout {
  const rows = vehicles.map((vehicle) => vehicle.vehicle_id);
  const bars: GanttBar[] = [];
  const hoursByKind: Record<GanttKind, number>[] = [];
  let end_h = 0;
  vehicles.forEach((vehicle, row) => {
    const totals: Record<GanttKind, number> = { cycle: 0, move: 0, wait: 0, other: 0 };
    const events = [...vehicle.events].sort((a, b) => a.start_s - b.start_s);
    let cursor_s = -Infinity;
    for (const event of events) {
      const start_s = Math.max(event.start_s, cursor_s);
      if (event.end_s <= start_s) continue;
      const kind = kindOf(event.kind);
      const bar: GanttBar = {
        row,
        vehicle_id: vehicle.vehicle_id,
        kind,
        start_h: start_s / 3600,
        end_h: event.end_s / 3600,
        label: event.candidate_id ?? event.kind,
      };
      bars.push(bar);
      totals[kind] += bar.end_h - bar.start_h;
      cursor_s = event.end_s;
      end_h = Math.max(end_h, bar.end_h);
    }
    hoursByKind.push(totals);
  });
  return { rows, bars, hoursByKind, end_h };
}

/**
 * Tonnes delivered by time t: the production curve, a step at the end of each cycle, summed over vehicles.
 * Returns points [hours, cumulative tonnes], starting at [0, 0].
 */
export function productionCurve(cycles: readonly { end_s: number; tonnes: number }[]): [number, number][] {
  const sorted = [...cycles].sort((a, b) => a.end_s - b.end_s);
  const points: [number, number][] = [[0, 0]];
  let total = 0;
  for (const cycle of sorted) {
    total += cycle.tonnes;
    points.push([cycle.end_s / 3600, total]);
  }
  return points;
}
