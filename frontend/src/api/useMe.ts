import { useQuery } from "@tanstack/react-query";
import { api, unwrap } from "./client";
import { storedKey } from "./session";

/** The calling key's role and sites; `canWrite` is false for a fleet key (no upload or run controls). */
export function useMe() {
  const key = storedKey();
  const query = useQuery({
    queryKey: ["me", key],
    queryFn: async () => unwrap(await api.GET("/api/v1/me")),
    enabled: key !== null,
    staleTime: 60_000,
  });
  return { ...query, canWrite: query.data?.can_write === true };
}
