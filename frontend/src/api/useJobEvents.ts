// A job's live state from its Server-Sent Events. The browser's EventSource cannot send the Bearer key,
// so the `eventsource` package's fetch hook adds it.
import { EventSource } from "eventsource";
import { useEffect, useState } from "react";
import type { Schemas } from "./client";
import { storedKey } from "./session";

type Job = Schemas["JobPublic"];
const FINISHED: ReadonlyArray<Job["status"]> = ["succeeded", "failed", "cancelled"];
// The service ends a stream after 10 minutes (`end`) even for a running job: open a new one after this pause.
const REOPEN_AFTER_END_MS = 1_000;
// A busy service (503) or this key's stream limit (429) refuses a stream with Retry-After: try again later.
const REOPEN_AFTER_REFUSAL_MS = 5_000;

export interface JobStream {
  job: Job | null;
  // Every distinct progress value seen, in order: what the bar moved through.
  progressSeen: number[];
  error: string | null;
}

export function useJobEvents(jobId: number): JobStream {
  const [state, setState] = useState<JobStream>({ job: null, progressSeen: [], error: null });
  const [generation, setGeneration] = useState(0);
  useEffect(() => {
    const key = storedKey();
    let reopen: ReturnType<typeof setTimeout> | undefined;
    let finished = false;
    const source = new EventSource(`${window.location.origin}/api/v1/jobs/${jobId}/events`, {
      fetch: (input, init) =>
        fetch(input, { ...init, headers: { ...(init?.headers ?? {}), Authorization: `Bearer ${key ?? ""}` } }),
    });
    source.addEventListener("job", (event) => {
      const job = JSON.parse(event.data) as Job;
      finished = FINISHED.includes(job.status);
      setState((previous) => ({
        job,
        error: null,
        progressSeen: previous.progressSeen.at(-1) === job.progress ? previous.progressSeen : [...previous.progressSeen, job.progress],
      }));
    });
    // The service ends each stream with `end` (job finished, or the stream's time limit): close, or
    // reopen for a job still running.
    source.addEventListener("end", () => {
      source.close();
      if (!finished) reopen = setTimeout(() => setGeneration((n) => n + 1), REOPEN_AFTER_END_MS);
    });
    source.onerror = (event) => {
      const code = "code" in event ? (event as { code?: number }).code : undefined;
      if (code === 404 || code === 401) {
        source.close();
        setState((previous) => ({ ...previous, error: code === 404 ? "not-found" : "the key was refused" }));
      } else if (code === 429 || code === 503) {
        source.close();
        reopen = setTimeout(() => setGeneration((n) => n + 1), REOPEN_AFTER_REFUSAL_MS);
      }
    };
    return () => {
      clearTimeout(reopen);
      source.close();
    };
  }, [jobId, generation]);
  return state;
}
