import { Link, useNavigate } from "react-router";
import { useMutation, useQueryClient } from "@tanstack/react-query";
import { api, type Schemas, unwrap } from "../../api/client";
import type { CutFillDocument } from "../../api/siteQueries";
import { useMe } from "../../api/useMe";
import { ErrorBanner } from "../../components/ErrorBanner";
import { KpiTile } from "../../components/KpiTile";
import { siteKpis } from "../../lib/siteKpis";
import { formatMoney, formatNumber, formatPercent, formatRate, formatVolume } from "../../lib/units";
import { cutFillFacts, materialFacts, summaryNotes, surfaceFacts } from "../../lib/uploadSummary";
import { useJobs, useScenarios } from "./useSites";

type FileSummary = Schemas["SiteFilePublic"]["summary"];

export function SiteHeader({ site }: { site: Schemas["SitePublic"] }) {
  const { canWrite } = useMe();
  return (
    <header className="page-header">
      <h1>{site.name}</h1>
      <p className="muted">{site.crs_description}</p>
      {site.notes ? <p>{site.notes}</p> : null}
      <p>
        <Link to={`/sites/${site.id}/vehicles`}>Vehicles on this site</Link>: deliveries and live telemetry
      </p>
      {canWrite ? (
        <div className="actions" data-testid="site-actions">
          <Link className="button" to={`/sites/${site.id}/upload`}>
            Upload terrain, materials or design
          </Link>
          <Link className="button" to={`/sites/${site.id}/scenarios/new`}>
            New cycle scenario
          </Link>
          {site.terrain_file_id && site.design_file_id ? (
            <Link className="button" to={`/sites/${site.id}/plans/new`}>
              New shift plan
            </Link>
          ) : null}
        </div>
      ) : null}
    </header>
  );
}

function volumesAtDesign(summary: FileSummary | null): { cut_bank_m3: number; fill_m3: number } | null {
  const cutFill = summary?.cut_fill as { cut_bank_m3?: number; fill_m3?: number } | undefined;
  if (typeof cutFill?.cut_bank_m3 !== "number" || typeof cutFill.fill_m3 !== "number") return null;
  return { cut_bank_m3: cutFill.cut_bank_m3, fill_m3: cutFill.fill_m3 };
}

export function SiteKpiTiles({
  designSummary,
  cutFill,
  plan,
  vehicleCount,
}: {
  designSummary: FileSummary | null;
  cutFill: CutFillDocument | null;
  plan: Schemas["PlanDocument"] | null;
  vehicleCount: number | null;
}) {
  const kpis = siteKpis(volumesAtDesign(designSummary), cutFill?.volumes ?? null, plan, vehicleCount);
  return (
    <section className="kpis" aria-label="key figures">
      <KpiTile label="Progress against the design" value={formatPercent(kpis.progress_share)} detail="earthworks done since the design was compared" />
      <KpiTile label="Cut moved / remaining" value={`${formatVolume(kpis.cut_moved_m3)} / ${formatVolume(kpis.cut_remaining_m3)}`} detail="bank volume" />
      <KpiTile label="Fill placed / remaining" value={`${formatVolume(kpis.fill_moved_m3)} / ${formatVolume(kpis.fill_remaining_m3)}`} />
      <KpiTile label="Planned production" value={formatRate(kpis.planned_t_per_h, "t/h")} detail={plan ? `latest planned plan, ${formatNumber(plan.shift_length_h, 1)} h shift` : "no planned plan yet"} />
      <KpiTile label="Cycles per vehicle" value={formatNumber(kpis.cycles_per_vehicle, 1)} />
      <KpiTile label="Fuel" value={formatRate(kpis.fuel_l_per_h, "L/h", 1)} detail={`${formatNumber(kpis.fuel_l_per_t, 3)} L/t`} />
      <KpiTile label="CO₂" value={`${formatNumber(kpis.co2_kg)} kg`} detail="2.68 kg per litre of diesel" />
      <KpiTile label="Cost" value={kpis.currency ? formatMoney(kpis.cost, kpis.currency) : "–"} detail="the latest planned plan's shift" />
    </section>
  );
}

/** The figures of an upload's summary a site manager checks first (lib/uploadSummary). */
function fileFacts(file: Schemas["SiteFilePublic"]): string {
  const s = file.summary as Record<string, unknown>;
  if (file.kind === "materials") return materialFacts(s).join(", ") || "soil classes mapped";
  // A design's notes say how much of the survey it covers; the upload wizard shows every note.
  return [...surfaceFacts(s), ...cutFillFacts(s), ...(file.kind === "design" ? summaryNotes(s) : [])].join(" · ");
}

export function SiteLists({
  siteId,
  files,
  plans,
}: {
  siteId: number;
  files: Schemas["SiteFilePublic"][];
  plans: Schemas["PlanPublic"][];
}) {
  const scenarios = useScenarios(siteId);
  const jobs = useJobs(siteId);
  const { canWrite } = useMe();
  const navigate = useNavigate();
  const queryClient = useQueryClient();
  const run = useMutation({
    mutationFn: async (scenarioId: number) => unwrap(await api.POST("/api/v1/jobs", { body: { scenario_id: scenarioId } })),
    onSuccess: (job) => {
      void queryClient.invalidateQueries({ queryKey: ["jobs", siteId] });
      navigate(`/sites/${siteId}/jobs/${job.id}`);
    },
  });
  const cycleJobs = (jobs.data?.data ?? []).filter((job) => job.scenario_id !== null);
  return (
    <div className="lists">
      <section aria-labelledby="files-title">
        <h2 id="files-title">Uploads</h2>
        {files.length === 0 ? <p className="muted">No uploads yet.</p> : null}
        <ul data-testid="file-summaries">
          {files.map((file) => (
            <li key={file.id}>
              <strong>{file.kind}</strong> {file.filename}: {fileFacts(file)}
            </li>
          ))}
        </ul>
      </section>
      <section aria-labelledby="scenarios-title">
        <h2 id="scenarios-title">Scenarios</h2>
        {run.error ? <ErrorBanner error={run.error} what="The scenario" /> : null}
        <ul>
          {(scenarios.data?.data ?? []).map((scenario) => (
            <li key={scenario.id}>
              {scenario.name} <span className="muted">({scenario.kind})</span>{" "}
              {canWrite ? (
                <button type="button" onClick={() => run.mutate(scenario.id)} disabled={run.isPending}>
                  Run {scenario.name}
                </button>
              ) : null}
            </li>
          ))}
        </ul>
      </section>
      <section aria-labelledby="jobs-title">
        <h2 id="jobs-title">Optimization jobs</h2>
        <ul>
          {cycleJobs.map((job) => (
            <li key={job.id}>
              <Link to={job.status === "succeeded" ? `/sites/${siteId}/results/${job.id}` : `/sites/${siteId}/jobs/${job.id}`}>
                Job {job.id}
              </Link>{" "}
              <span className="muted">
                {job.status}: {job.message}
              </span>
            </li>
          ))}
        </ul>
      </section>
      <section aria-labelledby="plans-title">
        <h2 id="plans-title">Shift plans</h2>
        <ul>
          {plans.map((plan) => (
            <li key={plan.id}>
              <Link to={`/sites/${siteId}/plans/${plan.id}`}>{plan.name || `Plan ${plan.id}`}</Link>{" "}
              <span className="muted">
                {plan.status}: {plan.message}
              </span>
            </li>
          ))}
        </ul>
      </section>
    </div>
  );
}
