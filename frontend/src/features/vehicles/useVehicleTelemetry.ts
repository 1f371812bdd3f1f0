// A vehicle's latest telemetry, live from its Server-Sent Events. The browser's EventSource cannot send the
// Bearer key, so the `eventsource` package's fetch hook adds it, as the job page does.
import { EventSource } from "eventsource";
import { useEffect, useState } from "react";
import type { Schemas } from "../../api/client";
import { storedKey } from "../../api/session";

type Telemetry = Schemas["VehicleTelemetry"];
// The service closes each stream after 10 minutes (`end`); open a new one after this pause.
const REOPEN_AFTER_END_MS = 1_000;
// A busy service (503) or this key's stream limit (429) refuses a stream with Retry-After: try again later.
const REOPEN_AFTER_REFUSAL_MS = 5_000;

export interface TelemetryStream {
  telemetry: Telemetry | null;
  // True once the service said `waiting`: the vehicle has sent nothing yet.
  waiting: boolean;
  error: string | null;
}

export function useVehicleTelemetry(vehicleId: number, initial: Telemetry | null): TelemetryStream {
  const [state, setState] = useState<TelemetryStream>({ telemetry: initial, waiting: false, error: null });
  const [generation, setGeneration] = useState(0);
  useEffect(() => {
    const key = storedKey();
    let reopen: ReturnType<typeof setTimeout> | undefined;
    const source = new EventSource(`${window.location.origin}/api/v1/vehicles/${vehicleId}/telemetry/events`, {
      fetch: (input, init) =>
        fetch(input, { ...init, headers: { ...(init?.headers ?? {}), Authorization: `Bearer ${key ?? ""}` } }),
    });
    source.addEventListener("telemetry", (event) => {
      setState({ telemetry: JSON.parse(event.data) as Telemetry, waiting: false, error: null });
    });
    source.addEventListener("waiting", () => setState((previous) => ({ ...previous, waiting: true })));
    source.addEventListener("end", () => {
      source.close();
      reopen = setTimeout(() => setGeneration((n) => n + 1), REOPEN_AFTER_END_MS);
    });
    source.onerror = (event) => {
      const code = "code" in event ? (event as { code?: number }).code : undefined;
      if (code === 404 || code === 401 || code === 403) {
        source.close();
        setState((previous) => ({ ...previous, error: code === 404 ? "the vehicle is gone" : "the key was refused" }));
      } else if (code === 429 || code === 503) {
        source.close();
        reopen = setTimeout(() => setGeneration((n) => n + 1), REOPEN_AFTER_REFUSAL_MS);
      }
    };
    return () => {
      clearTimeout(reopen);
      source.close();
    };
  }, [vehicleId, generation]);
  return state;
}
