// Formatting numbers with their units for people: one place, so every page writes "1,240 m³" alike.
const GROUPED = new Intl.NumberFormat("en-GB", { maximumFractionDigits: 0 });

/** A number with `digits` decimals and thousands grouped; an en dash for a missing value. */
export function formatNumber(value: number | null | undefined, digits = 0): string {
  if (value === null || value === undefined || !Number.isFinite(value)) return "–";
  if (digits === 0) return GROUPED.format(value);
  return new Intl.NumberFormat("en-GB", { minimumFractionDigits: digits, maximumFractionDigits: digits }).format(value);
}

export function formatVolume(volume_m3: number | null | undefined): string {
  return `${formatNumber(volume_m3)} m³`;
}

/** Kilograms shown as tonnes at and above one tonne. */
export function formatMass(mass_kg: number | null | undefined): string {
  if (mass_kg !== null && mass_kg !== undefined && Math.abs(mass_kg) >= 1000) return `${formatNumber(mass_kg / 1000, 1)} t`;
  return `${formatNumber(mass_kg, 1)} kg`;
}

/** Grams of fuel: g below a kilogram, kg above. */
export function formatFuelMass(fuel_g: number | null | undefined): string {
  if (fuel_g !== null && fuel_g !== undefined && Math.abs(fuel_g) >= 1000) return `${formatNumber(fuel_g / 1000, 2)} kg`;
  return `${formatNumber(fuel_g, 1)} g`;
}

/** Seconds as "42.3 s", "12 min 05 s" or "3 h 20 min". */
export function formatDuration(duration_s: number | null | undefined): string {
  if (duration_s === null || duration_s === undefined || !Number.isFinite(duration_s)) return "–";
  if (Math.abs(duration_s) < 60) return `${formatNumber(duration_s, 1)} s`;
  const total_s = Math.round(duration_s);
  if (Math.abs(total_s) < 3600) {
    const minutes = Math.floor(total_s / 60);
    return `${minutes} min ${String(total_s % 60).padStart(2, "0")} s`;
  }
  const hours = Math.floor(total_s / 3600);
  return `${hours} h ${String(Math.round((total_s % 3600) / 60)).padStart(2, "0")} min`;
}

/** Money in the plan's currency code (ISO 4217 when it is one, else the code after the number). */
export function formatMoney(amount: number | null | undefined, currency: string): string {
  if (amount === null || amount === undefined || !Number.isFinite(amount)) return "–";
  try {
    return new Intl.NumberFormat("en-GB", { style: "currency", currency, maximumFractionDigits: 0 }).format(amount);
  } catch {
    return `${formatNumber(amount)} ${currency}`;
  }
}

/** A share 0..1 as a percentage. */
export function formatPercent(share: number | null | undefined, digits = 0): string {
  if (share === null || share === undefined || !Number.isFinite(share)) return "–";
  return `${formatNumber(share * 100, digits)} %`;
}

/** A ratio per hour, e.g. "412 t/h". */
export function formatRate(value: number | null | undefined, unit: string, digits = 0): string {
  return `${formatNumber(value, digits)} ${unit}`;
}
