// A plan request the form starts from on a site with no plan yet: the proposed faces, a truck stand beside the
// first, one goal per face's region to it, one loader. Every figure is one a site manager then edits.
import { dumpBeside, type HeightGrid, toMillimetre } from "./sitePlacement";

export interface ProposedFace {
  region_id: string;
  face_id: string;
  region_volume_m3: number;
  x_m: number | null;
  y_m: number | null;
  heading_rad: number | null;
}

// A truck stand of two 28 t trucks (api_schemas/plan_request.py's default payload) that are away about 34 min
// each (haul, tip, return): 2 x 28 t / 0.56 h = 100 t/h.
export const DEFAULT_TRUCK_COUNT = 2;
export const DEFAULT_TRUCK_PAYLOAD_KG = 28_000;
export const DEFAULT_HAUL_RATE_T_PER_H = 100;
// Half a region's material at 1.5 t per bank m³ (below the lightest shipped soil's bank density, so the goal fits
// the region whatever its class), at most 500 t: a first goal, not a plan of the whole region.
const GOAL_SHARE = 0.5;
const GOAL_DENSITY_T_PER_M3 = 1.5;
const MAX_FIRST_GOAL_T = 500;
// A mid-size loader's ownership, maintenance and tyres, and its operator, per hour (the form's figures since issue 16).
export const DEFAULT_MACHINE_RATE_PER_H = 95;
export const DEFAULT_OPERATOR_RATE_PER_H = 45;

export interface DraftFace {
  face_id: string;
  x_m: number;
  y_m: number;
  heading_rad?: number | null;
  region_id?: string | null;
}

export interface DraftDump {
  dump_id: string;
  kind: "truck" | "fill";
  x_m: number;
  y_m: number;
  heading_rad: number;
  truck_count?: number | null;
  haul_rate_t_per_h?: number | null;
  truck_payload_kg?: number | null;
  capacity_bank_m3?: number | null;
}

export interface DraftGoal {
  goal_id: string;
  region_id: string;
  dump_ids: string[];
  tonnes: number;
}

export interface DraftFleet {
  machine_model: string;
  count: number;
  machine_rate_per_h: number;
  operator_rate_per_h?: number;
  start_x_m?: number | null;
  start_y_m?: number | null;
}

export interface NewSiteDraft {
  faces: DraftFace[];
  dumps: DraftDump[];
  goals: DraftGoal[];
  fleet: DraftFleet[];
}

/** A first goal's tonnes for a region of `volume_m3` bank. */
export function firstGoalTonnes(volume_m3: number): number {
  return Math.max(1, Math.min(MAX_FIRST_GOAL_T, Math.floor(GOAL_SHARE * GOAL_DENSITY_T_PER_M3 * volume_m3)));
}

/** A truck stand beside a pose (the report's truck beside its pile), with the default trucks. */
export function truckStandBeside(dump_id: string, toe: { x_m: number; y_m: number; heading_rad: number }, grid: HeightGrid | null): DraftDump {
  const pose = dumpBeside(toe, grid);
  return {
    dump_id,
    kind: "truck",
    x_m: toMillimetre(pose.x_m),
    y_m: toMillimetre(pose.y_m),
    heading_rad: pose.heading_rad,
    truck_count: DEFAULT_TRUCK_COUNT,
    haul_rate_t_per_h: DEFAULT_HAUL_RATE_T_PER_H,
    truck_payload_kg: DEFAULT_TRUCK_PAYLOAD_KG,
  };
}

/** The draft for a site with no plan: its proposed faces (those with a pose), a truck stand, goals, one loader. */
export function newSiteDraft(proposals: readonly ProposedFace[], grid: HeightGrid | null, machine_model: string): NewSiteDraft {
  const placed = proposals.filter((p) => p.x_m !== null && p.y_m !== null && p.heading_rad !== null);
  const faces = placed.map((p) => ({ face_id: p.face_id, x_m: p.x_m ?? 0, y_m: p.y_m ?? 0, heading_rad: p.heading_rad, region_id: p.region_id }));
  const first = faces[0];
  const dumps = first ? [truckStandBeside("T1", { x_m: first.x_m, y_m: first.y_m, heading_rad: first.heading_rad ?? 0 }, grid)] : [];
  const goals = placed.map((p) => ({ goal_id: `${p.region_id} out`, region_id: p.region_id, dump_ids: dumps.map((d) => d.dump_id), tonnes: firstGoalTonnes(p.region_volume_m3) }));
  const fleet = [{ machine_model, count: 1, machine_rate_per_h: DEFAULT_MACHINE_RATE_PER_H, operator_rate_per_h: DEFAULT_OPERATOR_RATE_PER_H }];
  return { faces, dumps, goals: dumps.length ? goals : [], fleet };
}

/** The rows with row `index` changed. */
export function updateRow<T>(rows: readonly T[], index: number, change: Partial<T>): T[] {
  return rows.map((row, i) => (i === index ? { ...row, ...change } : row));
}

/** An id not yet taken: prefix and the first free number from 1. */
export function freeId(prefix: string, taken: readonly string[]): string {
  for (let n = 1; ; n++) if (!taken.includes(`${prefix}${n}`)) return `${prefix}${n}`;
}
