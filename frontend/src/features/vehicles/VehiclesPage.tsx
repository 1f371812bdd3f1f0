// The Vehicles page of a site: what each machine got (deliveries of the plans pushed) and what it does now
// (live telemetry). A write-capable key also registers vehicles and sends results; a fleet key only reads.
import { useQuery } from "@tanstack/react-query";
import { Link, useParams } from "react-router";
import { api, unwrap } from "../../api/client";
import { useMe } from "../../api/useMe";
import { ErrorBanner } from "../../components/ErrorBanner";
import { RegisterVehicleForm } from "./RegisterVehicleForm";
import { VehicleCard } from "./VehicleCard";
import { useSendableJobs, useSiteDeliveries, useSiteVehicles } from "./useVehicles";

export function VehiclesPage() {
  const siteId = Number(useParams().siteId);
  const site = useQuery({
    queryKey: ["site", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}", { params: { path: { site_id: siteId } } })),
  });
  const vehicles = useSiteVehicles(siteId);
  const { sendable, error: jobsError } = useSendableJobs(siteId);
  const deliveries = useSiteDeliveries(sendable.map((item) => item.job.id));
  const { canWrite } = useMe();

  if (site.error) return <ErrorBanner error={site.error} what={`Site ${siteId}`} />;
  if (!site.data) return <p>Loading the site…</p>;
  const list = vehicles.data?.data ?? [];
  return (
    <div data-testid="vehicles-page">
      <header className="page-header">
        <p>
          <Link to={`/sites/${siteId}`}>← {site.data.name}</Link>
        </p>
        <h1>Vehicles</h1>
        <p className="muted">
          The machines on this site's CAN bus: their latest telemetry, live, and the results sent to them.
        </p>
        {canWrite ? null : <p className="muted">This key is read-only: it cannot register vehicles or send results.</p>}
      </header>
      {vehicles.error ? <ErrorBanner error={vehicles.error} what="The vehicles" /> : null}
      {jobsError ? <ErrorBanner error={jobsError} what="The jobs" /> : null}
      {deliveries.error ? <ErrorBanner error={deliveries.error} what="The deliveries" /> : null}
      {canWrite ? <RegisterVehicleForm siteId={siteId} takenAddresses={list.map((vehicle) => vehicle.can_address)} /> : null}
      {vehicles.isLoading ? <p>Loading the vehicles…</p> : null}
      {vehicles.data && list.length === 0 ? <p className="muted">No vehicles registered on this site yet.</p> : null}
      {list.map((vehicle) => (
        <VehicleCard
          key={vehicle.id}
          siteId={siteId}
          vehicle={vehicle}
          deliveries={deliveries.byVehicle.get(vehicle.id) ?? []}
          sendable={sendable}
          canWrite={canWrite}
        />
      ))}
    </div>
  );
}
