// The fleet: per machine model its count, its own hourly rates, and where it starts the shift (default: the first face).
import { DEFAULT_MACHINE_RATE_PER_H, DEFAULT_OPERATOR_RATE_PER_H, type DraftFleet, updateRow } from "../../../lib/planDraft";
import { type Refusal, refusalsAt } from "../../../lib/refusals";
import { NumberField, Refusals } from "./fields";

export function FleetRows({
  fleet,
  onChange,
  machineIds,
  refusals,
}: {
  fleet: DraftFleet[];
  onChange: (fleet: DraftFleet[]) => void;
  machineIds: readonly string[];
  refusals: readonly Refusal[];
}) {
  const set = (i: number, change: Partial<DraftFleet>) => onChange(updateRow(fleet, i, change));
  const unused = machineIds.find((id) => !fleet.some((entry) => entry.machine_model === id));
  return (
    <fieldset>
      <legend>Fleet</legend>
      {fleet.map((entry, i) => (
        <div className="row" role="group" aria-label={`Machines ${entry.machine_model}`} key={i}>
          <label>
            machine
            <select value={entry.machine_model} onChange={(e) => set(i, { machine_model: e.target.value })}>
              {[...new Set([entry.machine_model, ...machineIds])].map((id) => (
                <option key={id}>{id}</option>
              ))}
            </select>
          </label>
          <NumberField label="count" min={1} value={entry.count} onChange={(v) => set(i, { count: v ?? Number.NaN })} />
          <NumberField label="machine rate per h" min={0} value={entry.machine_rate_per_h} onChange={(v) => set(i, { machine_rate_per_h: v ?? Number.NaN })} />
          <NumberField label="operator rate per h" min={0} value={entry.operator_rate_per_h ?? 0} onChange={(v) => set(i, { operator_rate_per_h: v ?? Number.NaN })} />
          <NumberField label="start x (m, empty: first face)" optional value={entry.start_x_m} onChange={(v) => set(i, { start_x_m: v })} />
          <NumberField label="start y (m)" optional value={entry.start_y_m} onChange={(v) => set(i, { start_y_m: v })} />
          <button type="button" onClick={() => onChange(fleet.filter((_entry, j) => j !== i))}>
            Remove {entry.machine_model}
          </button>
          <Refusals refusals={refusalsAt(refusals, `fleet.${i}`)} testId={`fleet-refusal-${i}`} />
        </div>
      ))}
      {unused ? (
        <button
          type="button"
          onClick={() => onChange([...fleet, { machine_model: unused, count: 1, machine_rate_per_h: DEFAULT_MACHINE_RATE_PER_H, operator_rate_per_h: DEFAULT_OPERATOR_RATE_PER_H }])}
        >
          Add machines
        </button>
      ) : null}
      <Refusals refusals={refusals.filter((r) => r.field === "fleet")} />
    </fieldset>
  );
}
