// The site page: what the site is like (KPIs, map, uploads) and what runs on it (scenarios, jobs, plans).
import { useParams } from "react-router";
import { useCutFill, usePlanPaths, usePlanVehicles, useRasters } from "../api/siteQueries";
import { ErrorBanner } from "../components/ErrorBanner";
import { SiteMap } from "../features/map/SiteMap";
import { SiteHeader, SiteKpiTiles, SiteLists } from "../features/sites/SiteOverview";
import { usePlans, useSite, useSiteFiles } from "../features/sites/useSites";
import { latestPlannedPlanId } from "../lib/siteKpis";

export function SiteRoute() {
  const siteId = Number(useParams().siteId);
  const site = useSite(siteId);
  const files = useSiteFiles(siteId);
  const plans = usePlans(siteId);
  // An infeasible plan has no totals: the tiles and the map show the latest planned one (decision #766).
  const latestPlanId = latestPlannedPlanId(plans.data?.data ?? []);
  // The list carries each plan's summary: no second round trip before the plan's vehicles and paths are asked.
  const planSummary = plans.data?.data.find((p) => p.id === latestPlanId)?.summary ?? null;
  const vehicles = usePlanVehicles(latestPlanId, planSummary !== null);
  const hasTerrain = Boolean(site.data?.terrain_file_id);
  const hasDesign = Boolean(site.data?.design_file_id);
  const rasters = useRasters(siteId, hasTerrain);
  const cutFill = useCutFill(siteId, hasTerrain && hasDesign);
  const paths = usePlanPaths(planSummary ? latestPlanId : null);

  if (!Number.isInteger(siteId) || siteId < 1) return <ErrorBanner error={new Error("not a site id")} what={`Site ${siteId}`} />;
  if (site.error) return <ErrorBanner error={site.error} what={`Site ${siteId}`} />;
  if (!site.data) return <p>Loading the site…</p>;
  const designFile = files.data?.data.filter((file) => file.kind === "design").at(-1);
  return (
    <>
      <SiteHeader site={site.data} />
      <SiteKpiTiles
        designSummary={designFile?.summary ?? null}
        cutFill={cutFill.data ?? null}
        plan={planSummary}
        vehicleCount={vehicles.data?.data.length ?? null}
      />
      <section aria-labelledby="map-title">
        <h2 id="map-title">Site map</h2>
        {rasters.error ? <ErrorBanner error={rasters.error} what="The site's grids" /> : null}
        {cutFill.error ? <ErrorBanner error={cutFill.error} what="The cut/fill" /> : null}
        {rasters.isFetching || cutFill.isFetching ? <p className="muted">Drawing the map…</p> : null}
        <SiteMap
          rasters={rasters.data ?? null}
          cutFill={cutFill.data ?? null}
          plan={planSummary}
          paths={paths.data ?? null}
        />
      </section>
      <SiteLists siteId={siteId} files={files.data?.data ?? []} plans={plans.data?.data ?? []} />
    </>
  );
}
