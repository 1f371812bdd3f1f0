import { useQuery, useQueryClient } from "@tanstack/react-query";
import { useEffect } from "react";
import { Link, useParams } from "react-router";
import { api, type Schemas, unwrap } from "../../api/client";
import { usePlan, usePlanVehicles } from "../../api/siteQueries";
import { useJobEvents } from "../../api/useJobEvents";
import { DataTable } from "../../components/DataTable";
import { DownloadButton } from "../../components/DownloadButton";
import { ErrorBanner } from "../../components/ErrorBanner";
import { KpiTile } from "../../components/KpiTile";
import { NotFound } from "../../components/NotFound";
import { ProgressBar } from "../../components/ProgressBar";
import { formatMoney, formatNumber, formatRate } from "../../lib/units";
import { Gantt } from "./Gantt";
import { ProductionCurve } from "./ProductionCurve";

// CO2 per litre of diesel, as the plan document states it (api_schemas/plan_document.py).
const CO2_KG_PER_L = 2.68;

function PlanProgress({ jobId }: { jobId: number }) {
  const stream = useJobEvents(jobId);
  const queryClient = useQueryClient();
  const status = stream.job?.status;
  useEffect(() => {
    if (status === "succeeded" || status === "failed" || status === "cancelled") void queryClient.invalidateQueries({ queryKey: ["plan"] });
  }, [status, queryClient]);
  if (!stream.job) return <p>Connecting to the plan's job…</p>;
  return (
    <>
      <p>
        <strong>{stream.job.status}</strong>: {stream.job.message}
      </p>
      <ProgressBar share={stream.job.progress} label="planning progress" />
    </>
  );
}

export function PlanPage() {
  const params = useParams();
  const siteId = Number(params.siteId);
  const planId = Number(params.planId);
  const plan = usePlan(planId);
  const summary = plan.data?.summary ?? null;
  const belongs = plan.data !== undefined && plan.data.site_id === siteId;
  const vehicles = usePlanVehicles(planId, belongs && summary !== null);
  const cycles = useQuery({
    queryKey: ["plan-cycles", planId],
    enabled: belongs && summary !== null,
    queryFn: async () => unwrap(await api.GET("/api/v1/plans/{plan_id}/cycles", { params: { path: { plan_id: planId } } })),
  });

  if (plan.error) return <ErrorBanner error={plan.error} what={`Plan ${planId}`} />;
  if (!plan.data) return <p>Loading the plan…</p>;
  if (!belongs) return <NotFound what={`Plan ${planId} of site ${siteId}`} />;
  const p = plan.data;
  return (
    <section data-testid="plan-page">
      <h1>{p.name || `Plan ${p.id}`}</h1>
      {!summary ? <PlanProgress jobId={p.job_id} /> : <PlanSummary plan={p} summary={summary} vehicles={vehicles.data ?? null} cycles={cycles.data && typeof cycles.data !== "string" ? cycles.data.data : null} />}
      <p>
        <Link to={`/sites/${siteId}`}>Back to the site</Link>
      </p>
    </section>
  );
}

function PlanSummary({
  plan,
  summary,
  vehicles,
  cycles,
}: {
  plan: Schemas["PlanPublic"];
  summary: Schemas["PlanDocument"];
  vehicles: Schemas["PlanVehiclesPublic"] | null;
  cycles: Schemas["PlanCyclesPublic"]["data"] | null;
}) {
  const money = (amount: number) => formatMoney(amount, summary.currency);
  const totals = summary.totals;
  const goal_t = summary.goals.reduce((sum, goal) => sum + goal.tonnes_asked, 0);
  return (
    <>
      {/* An infeasible plan's message is its infeasibility sentence: shown once, as the alert (decision #765). */}
      {summary.infeasibility ? (
        <p className="error" role="alert" data-testid="plan-status">
          <strong>{summary.status}</strong>: <span data-testid="infeasibility">{summary.infeasibility.sentence}</span>
          {summary.message !== summary.infeasibility.sentence ? ` (${summary.message})` : null}
        </p>
      ) : (
        <p data-testid="plan-status">
          <strong>{summary.status}</strong>: {summary.message}
        </p>
      )}
      {totals ? (
        <div className="kpis">
          <KpiTile label="Production" value={`${formatNumber(totals.tonnes)} t`} detail={`${formatNumber(totals.bank_m3)} m³ bank`} />
          <KpiTile label="Rate" value={formatRate(totals.tonnes / summary.shift_length_h, "t/h")} detail={`${formatNumber(summary.shift_length_h, 1)} h shift`} />
          <KpiTile label="Cycles" value={formatNumber(totals.cycle_count)} />
          <KpiTile label="Cost" value={money(totals.cost)} detail={`cycles ${money(totals.cycle_cost)}, moves ${money(totals.move_cost)}`} />
          <KpiTile label="Fuel" value={`${formatNumber(totals.fuel_l, 1)} L`} detail={`${formatNumber(totals.fuel_l / Math.max(totals.tonnes, 1e-9), 3)} L/t`} />
          <KpiTile label="CO₂" value={`${formatNumber(totals.co2_kg)} kg`} />
        </div>
      ) : null}
      <p className="muted">{summary.fuel_note}</p>
      <h2>Goals</h2>
      <DataTable
        columns={["goal", "region", "asked", "planned", "simulated"]}
        rows={summary.goals.map((goal) => ({
          key: goal.goal_id,
          cells: [
            goal.goal_id,
            goal.region_id,
            `${formatNumber(goal.tonnes_asked)} t`,
            `${formatNumber(goal.tonnes_planned)} t`,
            goal.tonnes_simulated == null ? "–" : `${formatNumber(goal.tonnes_simulated)} t`,
          ],
        }))}
      />
      {summary.binding_constraints.length > 0 ? (
        <>
          <h2>What limits the plan</h2>
          <ul>
            {summary.binding_constraints.map((constraint) => (
              <li key={`${constraint.kind}-${constraint.name}`}>{constraint.sentence}</li>
            ))}
          </ul>
        </>
      ) : null}
      {vehicles ? (
        <>
          <h2>Each vehicle's shift</h2>
          <Gantt vehicles={vehicles.data} shift_h={summary.shift_length_h} />
          <h2>Cost, fuel and CO₂ per vehicle</h2>
          <DataTable
            testId="vehicle-costs"
            columns={["vehicle", "cycles", "tonnes", "machine", "operator", "fuel cost", "total", "fuel", "CO₂", "trajectory"]}
            rows={vehicles.data.map((vehicle) => ({
              key: vehicle.vehicle_id,
              cells: [
                vehicle.vehicle_id,
                vehicle.cycle_count,
                `${formatNumber(vehicle.tonnes)} t`,
                money(vehicle.machine_cost),
                money(vehicle.operator_cost),
                money(vehicle.fuel_cost),
                money(vehicle.cost),
                `${formatNumber(vehicle.fuel_l, 1)} L`,
                `${formatNumber(vehicle.fuel_l * CO2_KG_PER_L)} kg`,
                <DownloadButton
                  key="csv"
                  url={`/api/v1/plans/${plan.id}/vehicles/${encodeURIComponent(vehicle.vehicle_id)}/trajectory?format=csv`}
                  label={`CSV of ${vehicle.vehicle_id}`}
                  fallbackName={`${vehicle.vehicle_id}.csv`}
                />,
              ],
            }))}
          />
        </>
      ) : null}
      {cycles ? (
        <>
          <h2>Production against the goal</h2>
          <ProductionCurve cycles={cycles} goal_t={goal_t} shift_h={summary.shift_length_h} />
        </>
      ) : null}
      <h2>Downloads</h2>
      <p className="actions">
        <DownloadButton url={`/api/v1/plans/${plan.id}/cycles?format=csv`} label="Cycle table (CSV)" fallbackName={`plan-${plan.id}-cycles.csv`} />
        <DownloadButton url={`/api/v1/plans/${plan.id}/paths`} label="Paths (GeoJSON)" fallbackName={`plan-${plan.id}-paths.geojson`} />
      </p>
    </>
  );
}
