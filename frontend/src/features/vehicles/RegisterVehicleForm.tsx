// Register a machine on the site's CAN bus. The answer carries the vehicle's key once; the page shows it
// until the site manager dismisses it, with a sentence saying to keep it.
import { useState } from "react";
import type { Schemas } from "../../api/client";
import { FieldError, FormError } from "../../components/FieldError";
import { freeCanAddress } from "../../lib/vehicleTelemetry";
import { useMachines, useRegisterVehicle } from "./useVehicles";

const DEFAULT_MACHINE = "reference-midsize";

export function RegisterVehicleForm({ siteId, takenAddresses }: { siteId: number; takenAddresses: number[] }) {
  const machines = useMachines();
  const register = useRegisterVehicle(siteId);
  const [name, setName] = useState("");
  const [address, setAddress] = useState<string>("");
  const [machine, setMachine] = useState("");
  const [created, setCreated] = useState<Schemas["VehicleCreated"] | null>(null);
  const suggested = freeCanAddress(takenAddresses);
  // The API's own default, the report's reference machine, unless the site manager picks another.
  const machineId = machine || DEFAULT_MACHINE;
  return (
    <section aria-labelledby="register-title" className="card">
      <h2 id="register-title">Register a vehicle</h2>
      <form
        onSubmit={(event) => {
          event.preventDefault();
          register.mutate(
            { site_id: siteId, name: name.trim(), can_address: Number(address || suggested || 0), machine: machineId },
            {
              onSuccess: (vehicle) => {
                setCreated(vehicle);
                setName("");
                setAddress("");
              },
            },
          );
        }}
      >
        <label htmlFor="vehicle-name">Name</label>
        <input id="vehicle-name" required maxLength={200} value={name} onChange={(event) => setName(event.target.value)} />
        <FieldError error={register.error} field="name" />
        <label htmlFor="vehicle-address">CAN address (129–247)</label>
        <input
          id="vehicle-address"
          type="number"
          min={129}
          max={247}
          placeholder={suggested === null ? "all taken" : String(suggested)}
          value={address}
          onChange={(event) => setAddress(event.target.value)}
        />
        <FieldError error={register.error} field="can_address" />
        <label htmlFor="vehicle-machine">Machine</label>
        <select id="vehicle-machine" value={machineId} onChange={(event) => setMachine(event.target.value)}>
          {(machines.data?.data ?? []).map((model) => (
            <option key={model.id} value={model.id}>
              {model.id}: {model.description}
            </option>
          ))}
        </select>
        <FieldError error={register.error} field="machine" />
        <div className="actions" style={{ marginTop: "0.8rem" }}>
          <button type="submit" disabled={register.isPending || !name.trim()}>
            Register vehicle
          </button>
        </div>
      </form>
      <FormError error={register.error} fields={["name", "can_address", "machine"]} />
      {created ? (
        <div data-testid="vehicle-key" role="status">
          <p>
            <strong>{created.name}</strong> is vehicle {created.id} at CAN address {created.can_address}. Its key:
          </p>
          <p>
            <code className="key">{created.key_hex}</code>
          </p>
          <p>
            Keep this key: write it into the vehicle's key file (<code>worksite vehicle --key-file …</code>). The
            service will not show it again, and the vehicle refuses plans not made with it.
          </p>
          <button type="button" onClick={() => setCreated(null)}>
            I have kept the key
          </button>
        </div>
      ) : null}
    </section>
  );
}
