// Goals: tonnes from a cut region to the dump points the site manager ticks.
import { type DraftGoal, freeId, updateRow } from "../../../lib/planDraft";
import { type Refusal, refusalsAt } from "../../../lib/refusals";
import { formatVolume } from "../../../lib/units";
import { NumberField, Refusals } from "./fields";

export interface RegionChoice {
  region_id: string;
  volume_m3: number;
}

export function GoalRows({
  goals,
  onChange,
  regions,
  dumpIds,
  refusals,
}: {
  goals: DraftGoal[];
  onChange: (goals: DraftGoal[]) => void;
  regions: readonly RegionChoice[];
  dumpIds: readonly string[];
  refusals: readonly Refusal[];
}) {
  const set = (i: number, change: Partial<DraftGoal>) => onChange(updateRow(goals, i, change));
  return (
    <fieldset>
      <legend>Goals: tonnes from each cut region</legend>
      {goals.map((goal, i) => (
        <div className="row" role="group" aria-label={`Goal ${goal.goal_id}`} key={i}>
          <label>
            id <input required value={goal.goal_id} onChange={(e) => set(i, { goal_id: e.target.value })} />
          </label>
          <label>
            region
            <select value={goal.region_id} onChange={(e) => set(i, { region_id: e.target.value })}>
              {[...new Set([goal.region_id, ...regions.map((region) => region.region_id)])].map((id) => {
                const region = regions.find((r) => r.region_id === id);
                return (
                  <option key={id} value={id}>
                    {region ? `${id} (${formatVolume(region.volume_m3)} cut)` : id}
                  </option>
                );
              })}
            </select>
          </label>
          <fieldset className="inline-choices">
            <legend>to dump points</legend>
            {[...new Set([...dumpIds, ...goal.dump_ids])].map((id) => (
              <label className="toggle" key={id}>
                <input
                  type="checkbox"
                  checked={goal.dump_ids.includes(id)}
                  onChange={(e) => set(i, { dump_ids: e.target.checked ? [...goal.dump_ids, id] : goal.dump_ids.filter((d) => d !== id) })}
                />
                {id}
              </label>
            ))}
          </fieldset>
          <NumberField label="tonnes" min={1} value={goal.tonnes} onChange={(v) => set(i, { tonnes: v ?? Number.NaN })} />
          <button type="button" onClick={() => onChange(goals.filter((_goal, j) => j !== i))}>
            Remove goal {goal.goal_id}
          </button>
          <Refusals refusals={refusalsAt(refusals, `goals.${i}`)} testId={`goal-refusal-${i}`} />
        </div>
      ))}
      <button
        type="button"
        onClick={() =>
          onChange([...goals, { goal_id: freeId("goal ", goals.map((g) => g.goal_id)), region_id: regions[0]?.region_id ?? "C1", dump_ids: dumpIds.slice(0, 1), tonnes: 500 }])
        }
      >
        Add a goal
      </button>
      <Refusals refusals={refusals.filter((r) => r.field === "goals")} />
    </fieldset>
  );
}
