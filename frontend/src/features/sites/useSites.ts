import { useMutation, useQuery, useQueryClient } from "@tanstack/react-query";
import { api, type Schemas, unwrap } from "../../api/client";

export function useSites() {
  return useQuery({ queryKey: ["sites"], queryFn: async () => unwrap(await api.GET("/api/v1/sites")) });
}

export function useSite(siteId: number) {
  return useQuery({
    queryKey: ["site", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}", { params: { path: { site_id: siteId } } })),
  });
}

export function useCreateSite() {
  const queryClient = useQueryClient();
  return useMutation({
    mutationFn: async (body: Schemas["SiteCreate"]) => unwrap(await api.POST("/api/v1/sites", { body })),
    onSuccess: () => queryClient.invalidateQueries({ queryKey: ["sites"] }),
  });
}

export function useSiteFiles(siteId: number) {
  return useQuery({
    queryKey: ["site-files", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}/files", { params: { path: { site_id: siteId } } })),
  });
}

export function useScenarios(siteId: number) {
  return useQuery({
    queryKey: ["scenarios", siteId],
    queryFn: async () =>
      unwrap(await api.GET("/api/v1/sites/{site_id}/scenarios", { params: { path: { site_id: siteId } } })),
  });
}

export function useJobs(siteId: number) {
  return useQuery({
    queryKey: ["jobs", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/jobs", { params: { query: { site_id: siteId } } })),
  });
}

export function usePlans(siteId: number) {
  return useQuery({
    queryKey: ["plans", siteId],
    queryFn: async () => unwrap(await api.GET("/api/v1/sites/{site_id}/plans", { params: { path: { site_id: siteId } } })),
  });
}
