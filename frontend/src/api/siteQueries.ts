import { useQuery } from "@tanstack/react-query";
import { api, ApiError, authorizedFetch, unwrap } from "./client";

export interface HeatmapGrid {
  x0_m: number;
  y0_m: number;
  cell_size_m: number;
  row_count: number;
  column_count: number;
  tolerance_m: number;
  colour_range_m: [number, number];
  depth_m: (number | null)[][];
}

export interface CutFillRegion {
  region_id: string;
  kind: string;
  volume_m3: number;
  extent_m: [number, number, number, number];
  centroid_m: [number, number];
}

export interface CutFillDocument {
  volumes: { cut_bank_m3: number; fill_m3: number; net_m3: number };
  regions: CutFillRegion[];
  heatmap: HeatmapGrid;
}

export interface PathFeature {
  geometry: { type: "LineString"; coordinates: [number, number][] };
  properties: { vehicle_id: string; order: number; face_id: string; dump_id: string };
}

/** null when the service says 409: the site lacks the upload this needs (not an error on the page). */
async function orNullOn409<T>(load: () => Promise<T>): Promise<T | null> {
  try {
    return await load();
  } catch (error) {
    if (error instanceof ApiError && error.status === 409) return null;
    throw error;
  }
}

export function useRasters(siteId: number, hasTerrain: boolean) {
  return useQuery({
    queryKey: ["rasters", siteId],
    enabled: hasTerrain,
    queryFn: () =>
      orNullOn409(async () =>
        unwrap(await api.GET("/api/v1/sites/{site_id}/rasters", { params: { path: { site_id: siteId } } })),
      ),
  });
}

export function useCutFill(siteId: number, hasDesign: boolean) {
  return useQuery({
    queryKey: ["cutfill", siteId],
    enabled: hasDesign,
    queryFn: () =>
      orNullOn409(async () => (await (await authorizedFetch(`/api/v1/sites/${siteId}/cutfill`)).json()) as CutFillDocument),
  });
}

export function usePlanPaths(planId: number | null) {
  return useQuery({
    queryKey: ["plan-paths", planId],
    enabled: planId !== null,
    queryFn: async () =>
      ((await (await authorizedFetch(`/api/v1/plans/${planId}/paths`)).json()) as { features: PathFeature[] }).features,
  });
}

export function usePlan(planId: number | null) {
  return useQuery({
    queryKey: ["plan", planId],
    enabled: planId !== null,
    queryFn: async () => unwrap(await api.GET("/api/v1/plans/{plan_id}", { params: { path: { plan_id: planId ?? 0 } } })),
  });
}

export function usePlanVehicles(planId: number | null, finished: boolean) {
  return useQuery({
    queryKey: ["plan-vehicles", planId],
    enabled: planId !== null && finished,
    queryFn: async () =>
      unwrap(await api.GET("/api/v1/plans/{plan_id}/vehicles", { params: { path: { plan_id: planId ?? 0 } } })),
  });
}

/** The faces a plan with no faces would propose, one per cut region (GET /sites/{id}/faces/proposed). */
export function useProposedFaces(siteId: number, hasDesign: boolean) {
  return useQuery({
    queryKey: ["proposed-faces", siteId],
    enabled: hasDesign,
    queryFn: () =>
      orNullOn409(async () =>
        unwrap(await api.GET("/api/v1/sites/{site_id}/faces/proposed", { params: { path: { site_id: siteId } } })),
      ),
  });
}

/** The request a plan was asked with (GET /plans/{id}/request): the plan form copies it. */
export function usePlanRequest(planId: number | null) {
  return useQuery({
    queryKey: ["plan-request", planId],
    enabled: planId !== null,
    queryFn: async () => unwrap(await api.GET("/api/v1/plans/{plan_id}/request", { params: { path: { plan_id: planId ?? 0 } } })),
  });
}
