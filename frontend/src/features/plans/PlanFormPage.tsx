// Ask for a shift plan: goals per cut region, the fleet and its rates, dump points, the shift and the weather.
// The form starts from the site's latest plan where there is one, so a site manager edits rather than retypes.
import { useMutation, useQuery } from "@tanstack/react-query";
import { type FormEvent, useEffect, useState } from "react";
import { useNavigate, useParams } from "react-router";
import { api, type Schemas, unwrap } from "../../api/client";
import { useCutFill, usePlan, usePlanVehicles } from "../../api/siteQueries";
import { useMe } from "../../api/useMe";
import { FieldError, FormError } from "../../components/FieldError";

type Request = Schemas["PlanRequest"];
type Goal = Schemas["GoalSpec"];
type Fleet = Schemas["FleetEntry"];
type Dump = Schemas["DumpPointSpec"];
const MOISTURES = ["dry", "moist", "wet", "saturated"] as const;
const DEGREES_PER_RAD = 180 / Math.PI;

function numberOf(text: string): number {
  return text.trim() === "" ? Number.NaN : Number(text);
}

export function PlanFormPage() {
  const siteId = Number(useParams().siteId);
  const navigate = useNavigate();
  const { canWrite } = useMe();
  const machines = useQuery({ queryKey: ["machines"], queryFn: async () => unwrap(await api.GET("/api/v1/machines")) });
  const cutFill = useCutFill(siteId, true);
  const plans = useQuery({
    queryKey: ["plans", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}/plans", { params: { path: { site_id: siteId } } })),
  });
  const latestId = plans.data?.data.filter((plan) => plan.summary !== null).at(-1)?.id ?? null;
  const latest = usePlan(latestId);
  const latestVehicles = usePlanVehicles(latestId, latest.data?.summary != null);

  const [name, setName] = useState("shift plan");
  const [goals, setGoals] = useState<Goal[]>([]);
  const [fleet, setFleet] = useState<Fleet[]>([{ machine_model: "reference-midsize", count: 2, machine_rate_per_h: 95, operator_rate_per_h: 45 }]);
  const [dumps, setDumps] = useState<Dump[]>([]);
  const [faces, setFaces] = useState<Schemas["FacePlacement"][]>([]);
  const [shift_h, setShift] = useState(10);
  const [maxCost, setMaxCost] = useState("");
  const [fuelPrice, setFuelPrice] = useState(1.5);
  const [currency, setCurrency] = useState("EUR");
  const [moisture, setMoisture] = useState<(typeof MOISTURES)[number]>("moist");
  const [prefilled, setPrefilled] = useState(false);

  useEffect(() => {
    const document = latest.data?.summary;
    if (prefilled || !document || !latestVehicles.data) return;
    setName(`${document.name} (again)`);
    setFaces(document.faces.map((face) => ({ face_id: face.face_id, x_m: face.toe.x_m, y_m: face.toe.y_m, heading_rad: face.toe.heading_rad, region_id: face.region_id })));
    setDumps(
      document.dumps.map((dump) => ({
        dump_id: dump.dump_id,
        kind: dump.kind === "fill" ? "fill" : "truck",
        x_m: dump.pose.x_m,
        y_m: dump.pose.y_m,
        heading_rad: dump.pose.heading_rad,
        truck_count: dump.truck_count,
        haul_rate_t_per_h: dump.haul_rate_t_per_h,
        capacity_bank_m3: dump.capacity_bank_m3,
      })),
    );
    const firstDump = document.dumps[0]?.dump_id ?? "T1";
    setGoals(document.goals.map((goal) => ({ goal_id: goal.goal_id, region_id: goal.region_id, dump_ids: [firstDump], tonnes: goal.tonnes_asked })));
    const counts = new Map<string, number>();
    for (const vehicle of latestVehicles.data.data) counts.set(vehicle.machine_model, (counts.get(vehicle.machine_model) ?? 0) + 1);
    setFleet([...counts].map(([machine_model, count]) => ({ machine_model, count, machine_rate_per_h: 95, operator_rate_per_h: 45 })));
    setShift(document.shift_length_h);
    setCurrency(document.currency);
    setPrefilled(true);
  }, [latest.data, latestVehicles.data, prefilled]);

  const create = useMutation({
    mutationFn: async () => {
      const body: Request = {
        name,
        goals,
        fleet,
        dumps,
        faces,
        shift: { shift_length_h: shift_h, fuel_price_per_l: fuelPrice, currency, max_operating_cost: maxCost.trim() === "" ? null : numberOf(maxCost) },
        weather: { moisture },
      };
      return unwrap(await api.POST("/api/v1/sites/{site_id}/plans", { params: { path: { site_id: siteId } }, body }));
    },
    onSuccess: (plan) => navigate(`/sites/${siteId}/plans/${plan.id}`),
  });

  if (!canWrite) return <p role="alert">This key is read-only: it cannot ask for plans.</p>;
  const regions = (cutFill.data?.regions ?? []).filter((region) => region.kind === "cut");
  const update = <T,>(rows: T[], set: (rows: T[]) => void, index: number, change: Partial<T>) =>
    set(rows.map((row, i) => (i === index ? { ...row, ...change } : row)));

  function submit(event: FormEvent) {
    event.preventDefault();
    create.mutate();
  }

  return (
    <section>
      <h1>New shift plan</h1>
      <form className="card wide" onSubmit={submit}>
        <label htmlFor="plan-name">Name</label>
        <input id="plan-name" value={name} onChange={(e) => setName(e.target.value)} />
        <fieldset>
          <legend>Goals: tonnes from each cut region</legend>
          {goals.map((goal, i) => (
            <div className="row" key={i}>
              <label>
                id <input value={goal.goal_id} onChange={(e) => update(goals, setGoals, i, { goal_id: e.target.value })} />
              </label>
              <label>
                region
                <select value={goal.region_id} onChange={(e) => update(goals, setGoals, i, { region_id: e.target.value })}>
                  {[...new Set([goal.region_id, ...regions.map((region) => region.region_id)])].map((id) => (
                    <option key={id}>{id}</option>
                  ))}
                </select>
              </label>
              <label>
                to dumps (comma-separated)
                <input value={goal.dump_ids.join(", ")} onChange={(e) => update(goals, setGoals, i, { dump_ids: e.target.value.split(",").map((s) => s.trim()).filter(Boolean) })} />
              </label>
              <label>
                tonnes <input type="number" value={goal.tonnes} onChange={(e) => update(goals, setGoals, i, { tonnes: numberOf(e.target.value) })} />
              </label>
              <button type="button" onClick={() => setGoals(goals.filter((_goal, j) => j !== i))}>
                Remove goal {goal.goal_id}
              </button>
            </div>
          ))}
          <button type="button" onClick={() => setGoals([...goals, { goal_id: `goal ${goals.length + 1}`, region_id: regions[0]?.region_id ?? "C1", dump_ids: [dumps[0]?.dump_id ?? "T1"], tonnes: 500 }])}>
            Add a goal
          </button>
          <FieldError error={create.error} field="goals" />
        </fieldset>
        <fieldset>
          <legend>Fleet</legend>
          {fleet.map((entry, i) => (
            <div className="row" key={i}>
              <label>
                machine
                <select value={entry.machine_model} onChange={(e) => update(fleet, setFleet, i, { machine_model: e.target.value })}>
                  {[...new Set([entry.machine_model, ...(machines.data?.data ?? []).map((m) => m.id)])].map((id) => (
                    <option key={id}>{id}</option>
                  ))}
                </select>
              </label>
              <label>
                count <input type="number" min={1} value={entry.count} onChange={(e) => update(fleet, setFleet, i, { count: numberOf(e.target.value) })} />
              </label>
              <label>
                machine rate per h
                <input type="number" value={entry.machine_rate_per_h} onChange={(e) => update(fleet, setFleet, i, { machine_rate_per_h: numberOf(e.target.value) })} />
              </label>
              <label>
                operator rate per h
                <input type="number" value={entry.operator_rate_per_h ?? 0} onChange={(e) => update(fleet, setFleet, i, { operator_rate_per_h: numberOf(e.target.value) })} />
              </label>
              <button type="button" onClick={() => setFleet(fleet.filter((_entry, j) => j !== i))}>
                Remove {entry.machine_model}
              </button>
            </div>
          ))}
          <button type="button" onClick={() => setFleet([...fleet, { machine_model: "reference-midsize", count: 1, machine_rate_per_h: 95, operator_rate_per_h: 45 }])}>
            Add machines
          </button>
          <FieldError error={create.error} field="fleet" />
        </fieldset>
        <fieldset>
          <legend>Dump points (the loader's pose as it dumps)</legend>
          {dumps.map((dump, i) => (
            <div className="row" key={i}>
              <label>
                id <input value={dump.dump_id} onChange={(e) => update(dumps, setDumps, i, { dump_id: e.target.value })} />
              </label>
              <label>
                kind
                <select value={dump.kind} onChange={(e) => update(dumps, setDumps, i, { kind: e.target.value as Dump["kind"] })}>
                  <option value="truck">truck stand</option>
                  <option value="fill">fill zone</option>
                </select>
              </label>
              <label>
                x (m) <input type="number" value={dump.x_m} onChange={(e) => update(dumps, setDumps, i, { x_m: numberOf(e.target.value) })} />
              </label>
              <label>
                y (m) <input type="number" value={dump.y_m} onChange={(e) => update(dumps, setDumps, i, { y_m: numberOf(e.target.value) })} />
              </label>
              <label>
                heading (°)
                <input type="number" value={Math.round(dump.heading_rad * DEGREES_PER_RAD)} onChange={(e) => update(dumps, setDumps, i, { heading_rad: numberOf(e.target.value) / DEGREES_PER_RAD })} />
              </label>
              <label>
                trucks <input type="number" value={dump.truck_count ?? ""} onChange={(e) => update(dumps, setDumps, i, { truck_count: e.target.value === "" ? null : numberOf(e.target.value) })} />
              </label>
              <button type="button" onClick={() => setDumps(dumps.filter((_dump, j) => j !== i))}>
                Remove {dump.dump_id}
              </button>
            </div>
          ))}
          <button type="button" onClick={() => setDumps([...dumps, { dump_id: `T${dumps.length + 1}`, kind: "truck", x_m: 0, y_m: 0, heading_rad: 0, truck_count: 2 }])}>
            Add a dump point
          </button>
          <FieldError error={create.error} field="dumps" />
        </fieldset>
        <fieldset>
          <legend>Shift, money and weather</legend>
          <label htmlFor="plan-shift">Shift length (h)</label>
          <input id="plan-shift" type="number" step="0.5" value={shift_h} onChange={(e) => setShift(numberOf(e.target.value))} />
          <label htmlFor="plan-max-cost">Maximum operating cost (empty: none)</label>
          <input id="plan-max-cost" type="number" value={maxCost} onChange={(e) => setMaxCost(e.target.value)} />
          <label htmlFor="plan-fuel-price">Fuel price per litre</label>
          <input id="plan-fuel-price" type="number" step="0.01" value={fuelPrice} onChange={(e) => setFuelPrice(numberOf(e.target.value))} />
          <label htmlFor="plan-currency">Currency</label>
          <input id="plan-currency" value={currency} onChange={(e) => setCurrency(e.target.value)} />
          <label htmlFor="plan-moisture">Ground moisture after the weather</label>
          <select id="plan-moisture" value={moisture} onChange={(e) => setMoisture(e.target.value as (typeof MOISTURES)[number])}>
            {MOISTURES.map((m) => (
              <option key={m}>{m}</option>
            ))}
          </select>
          <FieldError error={create.error} field="shift" />
        </fieldset>
        <p className="help">
          {faces.length > 0 ? `Dig faces: ${faces.map((face) => face.face_id).join(", ")} (from the latest plan).` : "Dig faces: one is proposed per cut region."}
        </p>
        <FormError error={create.error} fields={["goals", "fleet", "dumps", "shift"]} />
        <button type="submit" disabled={create.isPending}>
          Make the plan
        </button>
      </form>
    </section>
  );
}
