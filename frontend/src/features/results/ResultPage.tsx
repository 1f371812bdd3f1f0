import { useQuery } from "@tanstack/react-query";
import { useCallback, useMemo, useState } from "react";
import { Link, useParams } from "react-router";
import { api, authorizedFetch, unwrap } from "../../api/client";
import { useRasters } from "../../api/siteQueries";
import { DataTable } from "../../components/DataTable";
import { DownloadButton } from "../../components/DownloadButton";
import { ErrorBanner } from "../../components/ErrorBanner";
import { KpiTile } from "../../components/KpiTile";
import { NotFound } from "../../components/NotFound";
import { scenarioMarkers } from "../../lib/scenarioPoses";
import { type Columns, numericColumn } from "../../lib/trajectory";
import { formatDuration, formatFuelMass, formatNumber, formatPercent } from "../../lib/units";
import { PathView } from "./PathView";
import { TimePlots } from "./TimePlots";

export function ResultPage() {
  const params = useParams();
  const siteId = Number(params.siteId);
  const jobId = Number(params.jobId);
  const result = useQuery({
    queryKey: ["result", jobId],
    queryFn: async () => unwrap(await api.GET("/api/v1/jobs/{job_id}/result", { params: { path: { job_id: jobId } } })),
  });
  const belongs = result.data !== undefined && result.data.site_id === siteId;
  const showTrajectory = belongs && result.data?.trajectory_url != null;
  const trajectory = useQuery({
    queryKey: ["trajectory", jobId],
    // Only once the summary says the job is this site's and has a trajectory (a failed solve has none).
    enabled: showTrajectory,
    queryFn: async () => {
      const columns = ((await (await authorizedFetch(`/api/v1/jobs/${jobId}/result/trajectory`)).json()) as { columns: Columns }).columns;
      performance.mark("worksite:trajectory-loaded");
      return columns;
    },
  });
  // The site's terrain and the scenario's pile and truck, drawn under the path.
  const site = useQuery({
    queryKey: ["site", siteId],
    enabled: belongs,
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}", { params: { path: { site_id: siteId } } })),
  });
  const rasters = useRasters(siteId, Boolean(site.data?.terrain_file_id));
  const scenarioId = result.data?.scenario_id;
  const scenario = useQuery({
    queryKey: ["scenario", scenarioId],
    enabled: belongs && scenarioId !== undefined,
    queryFn: async () => unwrap(await api.GET("/api/v1/scenarios/{scenario_id}", { params: { path: { scenario_id: scenarioId ?? 0 } } })),
  });
  const markers = useMemo(() => (scenario.data ? scenarioMarkers(scenario.data.document) : []), [scenario.data]);
  const [time_s, setTime] = useState(0);
  const [plotted, setPlotted] = useState(false);
  const markPlotted = useCallback(() => {
    performance.mark("worksite:plots-rendered");
    setPlotted(true);
  }, []);

  if (result.error) return <ErrorBanner error={result.error} what={`The result of job ${jobId}`} />;
  if (!result.data) return <p>Loading the result…</p>;
  // A result of another site's job, reached by editing the URL: the same answer as a missing one.
  if (!belongs) return <NotFound what={`The result of job ${jobId} on site ${siteId}`} />;
  const r = result.data;
  const t = showTrajectory && trajectory.data ? (numericColumn(trajectory.data, "t_s") ?? []) : [];
  const end_s = t.at(-1) ?? 0;
  const verification = r.verification;
  return (
    <section data-testid="result-page" data-ready={plotted && trajectory.data ? "yes" : "no"}>
      <h1>Result of job {jobId}</h1>
      <p>
        <strong>{r.status}</strong>: {r.message}
      </p>
      <div className="kpis">
        <KpiTile label="Cycle time" value={formatDuration(r.cycle_time_s)} />
        <KpiTile label="Fuel" value={formatFuelMass(r.fuel_g)} />
        <KpiTile label="Cost (weighted)" value={formatNumber(r.cost, 3)} detail="the optimizer's objective" />
        <KpiTile label="Trajectory" value={`${formatNumber(r.point_count)} points`} />
      </div>
      <h2>Stages</h2>
      <DataTable
        caption="Each stage's duration, fuel and gear"
        columns={["stage", "duration", "fuel", "gear"]}
        rows={r.stages.map((stage) => ({
          key: stage.name,
          cells: [stage.name.replaceAll("_", " "), formatDuration(stage.duration_s), formatFuelMass(stage.fuel_g), stage.gear ?? "–"],
        }))}
      />
      <h2>Verification</h2>
      {verification ? (
        <p data-testid="verification">
          {verification.passed ? "Passed" : "Failed"}: replayed by {verification.method}; largest position error{" "}
          {formatNumber(verification.max_position_error_m, 3)} m (tolerance {formatNumber(verification.position_tolerance_m, 2)} m), fuel
          error {formatPercent(verification.fuel_error_fraction, 2)} (tolerance {formatPercent(verification.fuel_tolerance_fraction, 0)}).
        </p>
      ) : (
        <p>Not verified: {r.message}</p>
      )}
      <p className="muted">
        Solver: {r.solver.solver}, {r.solver.return_status}, {r.solver.iterations} iterations.
      </p>
      {r.csv_url && r.json_url ? (
        <p className="actions">
          <DownloadButton url={r.csv_url} label="Download CSV" fallbackName={`job-${jobId}.csv`} />
          <DownloadButton url={r.json_url} label="Download JSON" fallbackName={`job-${jobId}.json`} />
        </p>
      ) : null}
      {showTrajectory && trajectory.error ? <ErrorBanner error={trajectory.error} what="The trajectory" /> : null}
      {showTrajectory && trajectory.data ? (
        <>
          <h2>Signals against time</h2>
          <p data-testid="point-count">{formatNumber(t.length)} points plotted</p>
          <TimePlots columns={trajectory.data} cursor_s={time_s} onRendered={markPlotted} />
          <h2>Path</h2>
          <label htmlFor="time-slider">Time: {formatNumber(time_s, 1)} s</label>
          <input
            id="time-slider"
            type="range"
            min={0}
            max={end_s}
            step={end_s / 1000 || 0.01}
            value={time_s}
            onChange={(event) => setTime(Number(event.target.value))}
          />
          <PathView columns={trajectory.data} time_s={time_s} rasters={rasters.data ?? null} markers={markers} />
        </>
      ) : r.trajectory_url ? (
        <p>Loading the trajectory…</p>
      ) : null}
      <p>
        <Link to={`/sites/${siteId}`}>Back to the site</Link>
      </p>
    </section>
  );
}
