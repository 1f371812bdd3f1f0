// The shift, money, weather and the planner's options of a plan request.
import type { Schemas } from "../../../api/client";
import { type Refusal, refusalsAt } from "../../../lib/refusals";
import { NumberField, Refusals } from "./fields";

type Shift = Schemas["ShiftSpec"];
type Weather = Schemas["WeatherSpec"];
type Options = Schemas["PlanOptions"];
const MOISTURES = ["dry", "moist", "wet", "saturated"] as const;
type Moisture = (typeof MOISTURES)[number];
const MATERIALS = ["gravel", "sand", "silty_sand", "clayey_sand", "lean_clay", "fat_clay"] as const;

export function ShiftFields({
  shift,
  weather,
  options,
  soilClasses,
  onShift,
  onWeather,
  onOptions,
  refusals,
}: {
  shift: Shift;
  weather: Weather;
  options: Options;
  soilClasses: readonly string[];
  onShift: (shift: Shift) => void;
  onWeather: (weather: Weather) => void;
  onOptions: (options: Options) => void;
  refusals: readonly Refusal[];
}) {
  const byClass = weather.moisture_by_class ?? {};
  return (
    <>
      <fieldset>
        <legend>Shift and money</legend>
        <NumberField id="plan-shift" label="Shift length (h)" value={shift.shift_length_h ?? 10} onChange={(v) => onShift({ ...shift, shift_length_h: v ?? Number.NaN })} />
        <NumberField id="plan-block" label="Allocation block (h)" value={shift.block_length_h ?? 1} onChange={(v) => onShift({ ...shift, block_length_h: v ?? Number.NaN })} />
        <NumberField id="plan-max-cost" label="Maximum operating cost (empty: none)" optional value={shift.max_operating_cost} onChange={(v) => onShift({ ...shift, max_operating_cost: v })} />
        <NumberField id="plan-fuel-price" label="Fuel price per litre" value={shift.fuel_price_per_l ?? 1.5} onChange={(v) => onShift({ ...shift, fuel_price_per_l: v ?? Number.NaN })} />
        <label htmlFor="plan-currency">Currency</label>
        <input id="plan-currency" required value={shift.currency ?? "EUR"} onChange={(e) => onShift({ ...shift, currency: e.target.value })} />
        <Refusals refusals={refusalsAt(refusals, "shift")} testId="shift-refusal" />
      </fieldset>
      <fieldset>
        <legend>Weather</legend>
        <label htmlFor="plan-moisture">Ground moisture after the weather</label>
        <select id="plan-moisture" value={weather.moisture ?? "moist"} onChange={(e) => onWeather({ ...weather, moisture: e.target.value as Moisture })}>
          {MOISTURES.map((m) => (
            <option key={m}>{m}</option>
          ))}
        </select>
        {[...new Set([...soilClasses, ...Object.keys(byClass)])].map((soil) => (
          <label key={soil}>
            {soil.replaceAll("_", " ")}
            <select
              value={byClass[soil] ?? ""}
              onChange={(e) => {
                const next = { ...byClass };
                if (e.target.value === "") delete next[soil];
                else next[soil] = e.target.value as Moisture;
                onWeather({ ...weather, moisture_by_class: next });
              }}
            >
              <option value="">as the site</option>
              {MOISTURES.map((m) => (
                <option key={m}>{m}</option>
              ))}
            </select>
          </label>
        ))}
        <Refusals refusals={refusalsAt(refusals, "weather")} />
      </fieldset>
      <details>
        <summary>Planner options</summary>
        <NumberField id="plan-cell" label="Cut/fill cell size (m)" value={options.cell_size_m ?? 1} onChange={(v) => onOptions({ ...options, cell_size_m: v ?? Number.NaN })} />
        <NumberField id="plan-tolerance" label="On-grade tolerance (m)" value={options.tolerance_m ?? 0.05} onChange={(v) => onOptions({ ...options, tolerance_m: v ?? Number.NaN })} />
        <NumberField id="plan-advance" label="Face-advance points solved (2–9)" value={options.advance_points ?? 4} onChange={(v) => onOptions({ ...options, advance_points: v ?? Number.NaN })} />
        <label htmlFor="plan-material">Soil where the material map has none</label>
        <select id="plan-material" value={options.default_material ?? "gravel"} onChange={(e) => onOptions({ ...options, default_material: e.target.value })}>
          {[...new Set([options.default_material ?? "gravel", ...MATERIALS])].map((m) => (
            <option key={m} value={m}>
              {m.replaceAll("_", " ")}
            </option>
          ))}
        </select>
        <NumberField id="plan-seed" label="Simulation seed" value={options.seed ?? 1} onChange={(v) => onOptions({ ...options, seed: v ?? Number.NaN })} />
        <NumberField id="plan-cv" label="Cycle-time variation (coefficient)" value={options.cycle_time_cv ?? 0.1} onChange={(v) => onOptions({ ...options, cycle_time_cv: v ?? Number.NaN })} />
        <Refusals refusals={refusalsAt(refusals, "options")} />
      </details>
    </>
  );
}
