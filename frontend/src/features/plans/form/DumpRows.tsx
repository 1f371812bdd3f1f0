// Dump points: a truck stand (trucks, haul rate, payload) or a fill zone (capacity), each at the loader's dump pose.
import { type DraftDump, updateRow } from "../../../lib/planDraft";
import { type Refusal, refusalsAt } from "../../../lib/refusals";
import { DEGREES_PER_RAD, degreesOf, NumberField, Refusals } from "./fields";

export function DumpRows({
  dumps,
  onChange,
  refusals,
  onAdd,
}: {
  dumps: DraftDump[];
  onChange: (dumps: DraftDump[]) => void;
  refusals: readonly Refusal[];
  onAdd: () => void;
}) {
  const set = (i: number, change: Partial<DraftDump>) => onChange(updateRow(dumps, i, change));
  return (
    <fieldset>
      <legend>Dump points (the loader's pose as it dumps)</legend>
      {dumps.map((dump, i) => (
        <div className="row" role="group" aria-label={`Dump point ${dump.dump_id}`} key={i}>
          <label>
            id <input required value={dump.dump_id} onChange={(e) => set(i, { dump_id: e.target.value })} />
          </label>
          <label>
            kind
            <select
              value={dump.kind}
              onChange={(e) => {
                const kind = e.target.value as DraftDump["kind"];
                // The other kind's fields leave the request: the service refuses a truck count on a fill zone's reading.
                set(i, kind === "fill" ? { kind, truck_count: null, haul_rate_t_per_h: null, truck_payload_kg: null, capacity_bank_m3: dump.capacity_bank_m3 ?? 1000 } : { kind, capacity_bank_m3: null, truck_count: dump.truck_count ?? 2, haul_rate_t_per_h: dump.haul_rate_t_per_h ?? 100, truck_payload_kg: dump.truck_payload_kg ?? 28000 });
              }}
            >
              <option value="truck">truck stand</option>
              <option value="fill">fill zone</option>
            </select>
          </label>
          <NumberField label="x (m)" value={dump.x_m} onChange={(v) => set(i, { x_m: v ?? Number.NaN })} />
          <NumberField label="y (m)" value={dump.y_m} onChange={(v) => set(i, { y_m: v ?? Number.NaN })} />
          <NumberField label="heading (°)" value={degreesOf(dump.heading_rad)} onChange={(v) => set(i, { heading_rad: (v ?? Number.NaN) / DEGREES_PER_RAD })} />
          {dump.kind === "truck" ? (
            <>
              <NumberField label="trucks" min={1} value={dump.truck_count} onChange={(v) => set(i, { truck_count: v })} />
              <NumberField label="haul rate (t/h)" value={dump.haul_rate_t_per_h} onChange={(v) => set(i, { haul_rate_t_per_h: v })} />
              <NumberField
                label="truck payload (t)"
                optional
                value={dump.truck_payload_kg == null ? null : dump.truck_payload_kg / 1000}
                onChange={(v) => set(i, { truck_payload_kg: v === null ? null : v * 1000 })}
              />
            </>
          ) : (
            <NumberField label="fill capacity (bank m³)" value={dump.capacity_bank_m3} onChange={(v) => set(i, { capacity_bank_m3: v })} />
          )}
          <button type="button" onClick={() => onChange(dumps.filter((_dump, j) => j !== i))}>
            Remove {dump.dump_id}
          </button>
          <Refusals refusals={refusalsAt(refusals, `dumps.${i}`)} testId={`dump-refusal-${i}`} />
        </div>
      ))}
      <button type="button" onClick={onAdd}>
        Add a dump point
      </button>
      <Refusals refusals={refusals.filter((r) => r.field === "dumps")} />
    </fieldset>
  );
}
