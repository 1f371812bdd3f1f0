// The Vehicles page's server state: the site's vehicles, its jobs and scenarios, the deliveries pushed, and
// the two writes (register a vehicle, send a job's result to one). All of it lives in TanStack Query.
import { useMutation, useQueries, useQuery, useQueryClient } from "@tanstack/react-query";
import { api, type Schemas, unwrap } from "../../api/client";
import { deliveryInFlight } from "../../lib/vehicleTelemetry";

type Delivery = Schemas["DeliveryPublic"];
const DELIVERY_POLL_MS = 1_000; // the gateway updates chunks acked as it goes; a second is what a person follows

export function useSiteVehicles(siteId: number) {
  return useQuery({
    queryKey: ["vehicles", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/vehicles", { params: { query: { site_id: siteId, limit: 200 } } })),
  });
}

export function useMachines() {
  return useQuery({
    queryKey: ["machines"],
    queryFn: async () => unwrap(await api.GET("/api/v1/machines")),
    staleTime: 600_000,
  });
}

/** The site's finished optimization jobs (those with a scenario: what has a trajectory to send), newest first. */
export function useSendableJobs(siteId: number) {
  const jobs = useQuery({
    // Its own key: the site page's list is the first page only; this is every job (up to the API's 500).
    queryKey: ["jobs", siteId, "all"],
    queryFn: async () => unwrap(await api.GET("/api/v1/jobs", { params: { query: { site_id: siteId, limit: 500 } } })),
  });
  const scenarios = useQuery({
    queryKey: ["scenarios", siteId],
    queryFn: async () =>
      unwrap(await api.GET("/api/v1/sites/{site_id}/scenarios", { params: { path: { site_id: siteId } } })),
  });
  const names = new Map((scenarios.data?.data ?? []).map((scenario) => [scenario.id, scenario] as const));
  const sendable = (jobs.data?.data ?? [])
    .filter((job) => job.status === "succeeded" && job.scenario_id !== null)
    .map((job) => ({ job, scenario: names.get(job.scenario_id ?? 0) ?? null }))
    .reverse();
  return { sendable, isLoading: jobs.isLoading || scenarios.isLoading, error: jobs.error ?? scenarios.error };
}

/**
 * Every delivery of the site's results, grouped by vehicle. The API lists deliveries per job (decision #214),
 * so this asks each succeeded job once and polls the ones still queued or sending.
 */
export function useSiteDeliveries(jobIds: number[]) {
  const answers = useQueries({
    queries: jobIds.map((jobId) => ({
      queryKey: ["deliveries", jobId],
      queryFn: async () =>
        unwrap(
          await api.GET("/api/v1/jobs/{job_id}/result/deliveries", {
            params: { path: { job_id: jobId }, query: { limit: 200 } },
          }),
        ),
      refetchInterval: (query: { state: { data?: Schemas["DeliveriesPublic"] } }) =>
        query.state.data?.data.some((delivery) => deliveryInFlight(delivery.status)) ? DELIVERY_POLL_MS : false,
    })),
  });
  const byVehicle = new Map<number, Delivery[]>();
  for (const answer of answers) {
    for (const delivery of answer.data?.data ?? []) {
      byVehicle.set(delivery.vehicle_id, [...(byVehicle.get(delivery.vehicle_id) ?? []), delivery]);
    }
  }
  for (const list of byVehicle.values()) list.sort((a, b) => b.id - a.id);
  return { byVehicle, error: answers.find((answer) => answer.error)?.error ?? null };
}

export function useRegisterVehicle(siteId: number) {
  const queryClient = useQueryClient();
  return useMutation({
    gcTime: 0, // the answer holds the vehicle's key: keep it no longer than the page shows it
    mutationFn: async (body: Schemas["VehicleCreate"]) => unwrap(await api.POST("/api/v1/vehicles", { body })),
    onSuccess: () => queryClient.invalidateQueries({ queryKey: ["vehicles", siteId] }),
  });
}

export function useSendToVehicle() {
  const queryClient = useQueryClient();
  return useMutation({
    mutationFn: async ({ jobId, vehicleId }: { jobId: number; vehicleId: number }) =>
      unwrap(
        await api.POST("/api/v1/jobs/{job_id}/result/deliveries", {
          params: { path: { job_id: jobId } },
          body: { vehicle_id: vehicleId },
        }),
      ),
    onSuccess: (delivery) => queryClient.invalidateQueries({ queryKey: ["deliveries", delivery.job_id] }),
  });
}
