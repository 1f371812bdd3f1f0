// Telemetry and delivery figures as a site manager reads them: km/h, rpm, L/h, site metres, "chunks acked".
import { formatNumber } from "./units";

// 1 m/s = 3.6 km/h (exact); 1 rad/s = 60 / (2π) rpm (exact): the units the machine's own display uses.
const KM_H_PER_M_S = 3.6;
const RPM_PER_RAD_S = 60 / (2 * Math.PI);

/** Ground speed in km/h, one decimal (CCVS1 resolves 1/256 km/h; a tenth is what a driver reads). */
export function formatSpeed(speed_m_s: number | null | undefined): string {
  if (speed_m_s === null || speed_m_s === undefined || !Number.isFinite(speed_m_s)) return "–";
  return `${formatNumber(speed_m_s * KM_H_PER_M_S, 1)} km/h`;
}

/** Engine speed in rpm, whole (EEC1 resolves 0.125 rpm). */
export function formatEngineSpeed(engine_speed_rad_s: number | null | undefined): string {
  if (engine_speed_rad_s === null || engine_speed_rad_s === undefined || !Number.isFinite(engine_speed_rad_s)) return "–";
  return `${formatNumber(engine_speed_rad_s * RPM_PER_RAD_S)} rpm`;
}

/** Fuel rate in L/h, one decimal (LFE1 resolves 0.05 L/h). */
export function formatFuelRate(fuel_rate_l_h: number | null | undefined): string {
  if (fuel_rate_l_h === null || fuel_rate_l_h === undefined || !Number.isFinite(fuel_rate_l_h)) return "–";
  return `${formatNumber(fuel_rate_l_h, 1)} L/h`;
}

/** Site-frame position, to the centimetre (the bridge carries millimetres; centimetres are what a site survey checks). */
export function formatPosition(x_m: number, y_m: number): string {
  return `x ${formatNumber(x_m, 2)} m, y ${formatNumber(y_m, 2)} m`;
}

/** The plan a vehicle runs and how far it is, or that it runs none (plan id 0 is "no plan" on the bus). */
export function formatPlanProgress(plan_id: number, progress_percent: number): string {
  if (plan_id === 0) return "no plan";
  return `plan ${plan_id}, ${formatNumber(progress_percent, 1)} %`;
}

/** "430 of 1,221 chunks acked"; "not started" before the gateway has counted the chunks (total 0). */
export function formatChunks(chunks_acked: number, chunks_total: number): string {
  if (chunks_total === 0) return "not started";
  return `${formatNumber(chunks_acked)} of ${formatNumber(chunks_total)} chunks acked`;
}

/** How old a reading is: "2 s ago", "5 min ago", "3 h ago"; "just now" for under a second or a clock ahead of ours. */
export function formatAge(received_at: string, now_ms: number): string {
  const age_s = (now_ms - Date.parse(received_at)) / 1000;
  if (!Number.isFinite(age_s)) return "–";
  if (age_s < 1) return "just now";
  if (age_s < 60) return `${Math.floor(age_s)} s ago`;
  if (age_s < 3600) return `${Math.floor(age_s / 60)} min ago`;
  return `${Math.floor(age_s / 3600)} h ago`;
}

/** A delivery still moving (the page polls until none is). */
export function deliveryInFlight(status: string): boolean {
  return status === "queued" || status === "sending";
}

/** The lowest CAN address 0x81–0xF7 (129–247, J1939's self-configurable range) no vehicle uses yet, or null when all are taken. */
export function freeCanAddress(taken: readonly number[]): number | null {
  const used = new Set(taken);
  for (let address = 0x81; address <= 0xf7; address++) if (!used.has(address)) return address;
  return null;
}
