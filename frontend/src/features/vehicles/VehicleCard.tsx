// One vehicle: its machine and CAN address, its latest telemetry (live), the deliveries pushed to it, and
// for a write-capable key, "Send to vehicle" for one of the site's finished job results.
import { useEffect, useState } from "react";
import { Link } from "react-router";
import type { Schemas } from "../../api/client";
import { DataTable } from "../../components/DataTable";
import { FormError } from "../../components/FieldError";
import {
  formatAge,
  formatChunks,
  formatEngineSpeed,
  formatFuelRate,
  formatPlanProgress,
  formatPosition,
  formatSpeed,
} from "../../lib/vehicleTelemetry";
import { useVehicleTelemetry } from "./useVehicleTelemetry";
import { useSendToVehicle } from "./useVehicles";

export interface SendableJob {
  job: Schemas["JobPublic"];
  scenario: Schemas["ScenarioPublic"] | null;
}

const AGE_TICK_MS = 1_000; // "3 s ago" moves on by itself

function jobLabel({ job, scenario }: SendableJob): string {
  return scenario ? `Job ${job.id}: ${scenario.name} (${scenario.kind})` : `Job ${job.id}`;
}

function TelemetryFacts({ vehicle }: { vehicle: Schemas["VehiclePublic"] }) {
  const stream = useVehicleTelemetry(vehicle.id, vehicle.telemetry);
  const [now_ms, setNow] = useState(() => Date.now());
  useEffect(() => {
    const timer = setInterval(() => setNow(Date.now()), AGE_TICK_MS);
    return () => clearInterval(timer);
  }, []);
  const t = stream.telemetry;
  if (stream.error) return <p className="error">Telemetry: {stream.error}.</p>;
  if (!t) {
    return (
      <p className="muted" data-testid="telemetry">
        No telemetry yet: is the vehicle on the gateway's bus?
      </p>
    );
  }
  return (
    <dl className="facts" data-testid="telemetry">
      <dt>Speed</dt>
      <dd>{formatSpeed(t.speed_m_s)}</dd>
      <dt>Engine speed</dt>
      <dd>{formatEngineSpeed(t.engine_speed_rad_s)}</dd>
      <dt>Fuel rate</dt>
      <dd>{formatFuelRate(t.fuel_rate_l_h)}</dd>
      <dt>Position</dt>
      <dd>{formatPosition(t.x_m, t.y_m)}</dd>
      <dt>Plan</dt>
      <dd>
        {formatPlanProgress(t.plan_id, t.progress_percent)} · {t.state.replaceAll("_", " ")}
      </dd>
      <dt>Received</dt>
      <dd>{formatAge(t.received_at, now_ms)}</dd>
    </dl>
  );
}

function SendForm({ vehicle, sendable }: { vehicle: Schemas["VehiclePublic"]; sendable: SendableJob[] }) {
  const send = useSendToVehicle();
  const [chosen, setChosen] = useState<string>("");
  const jobId = Number(chosen || sendable[0]?.job.id || 0);
  const selectId = `send-job-${vehicle.id}`;
  if (sendable.length === 0) return <p className="muted">No finished job result on this site to send yet.</p>;
  return (
    <form
      className="actions"
      onSubmit={(event) => {
        event.preventDefault();
        send.mutate({ jobId, vehicleId: vehicle.id });
      }}
    >
      <label htmlFor={selectId}>Result to send</label>
      <select id={selectId} value={String(jobId)} onChange={(event) => setChosen(event.target.value)}>
        {sendable.map((item) => (
          <option key={item.job.id} value={item.job.id}>
            {jobLabel(item)}
          </option>
        ))}
      </select>
      <button type="submit" disabled={send.isPending}>
        Send to vehicle
      </button>
      <FormError error={send.error} fields={[]} />
    </form>
  );
}

export function VehicleCard({
  siteId,
  vehicle,
  deliveries,
  sendable,
  canWrite,
}: {
  siteId: number;
  vehicle: Schemas["VehiclePublic"];
  deliveries: Schemas["DeliveryPublic"][];
  sendable: SendableJob[];
  canWrite: boolean;
}) {
  const titleId = `vehicle-${vehicle.id}-title`;
  const address = `0x${vehicle.can_address.toString(16).toUpperCase().padStart(2, "0")}`;
  return (
    <section className="card wide" aria-labelledby={titleId} data-testid={`vehicle-${vehicle.id}`}>
      <h2 id={titleId}>{vehicle.name}</h2>
      <p className="muted">
        Vehicle {vehicle.id} · {vehicle.machine} · CAN address {address} ({vehicle.can_address})
      </p>
      <h3>Latest telemetry</h3>
      <TelemetryFacts vehicle={vehicle} />
      <h3>Deliveries</h3>
      {deliveries.length === 0 ? (
        <p className="muted">Nothing sent to this vehicle yet.</p>
      ) : (
        <DataTable
          testId={`deliveries-${vehicle.id}`}
          caption={`Deliveries to ${vehicle.name}`}
          columns={["Delivery", "Result", "Status", "Chunks", "Attempts", "Reason"]}
          rows={deliveries.map((delivery) => ({
            key: String(delivery.id),
            cells: [
              `${delivery.id} (sequence ${delivery.sequence})`,
              <Link to={`/sites/${siteId}/results/${delivery.job_id}`}>Job {delivery.job_id}</Link>,
              <span data-testid="delivery-status">{delivery.status}</span>,
              formatChunks(delivery.chunks_acked, delivery.chunks_total),
              String(delivery.attempts),
              delivery.reason || "–",
            ],
          }))}
        />
      )}
      {canWrite ? <SendForm vehicle={vehicle} sendable={sendable} /> : null}
    </section>
  );
}
