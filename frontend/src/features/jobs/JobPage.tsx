import { useMutation, useQueryClient } from "@tanstack/react-query";
import { useEffect } from "react";
import { Link, useParams } from "react-router";
import { api, unwrap } from "../../api/client";
import { useMe } from "../../api/useMe";
import { ErrorBanner } from "../../components/ErrorBanner";
import { NotFound } from "../../components/NotFound";
import { ProgressBar } from "../../components/ProgressBar";
import { useJobEvents } from "../../api/useJobEvents";

export function JobPage() {
  const params = useParams();
  const siteId = Number(params.siteId);
  const jobId = Number(params.jobId);
  const stream = useJobEvents(jobId);
  const { canWrite } = useMe();
  const queryClient = useQueryClient();
  const cancel = useMutation({
    mutationFn: async () => unwrap(await api.POST("/api/v1/jobs/{job_id}/cancel", { params: { path: { job_id: jobId } } })),
  });
  const job = stream.job;
  const finished = job !== null && ["succeeded", "failed", "cancelled"].includes(job.status);

  useEffect(() => {
    if (finished) void queryClient.invalidateQueries({ queryKey: ["jobs", siteId] });
  }, [finished, siteId, queryClient]);

  if (stream.error === "not-found" || (job !== null && job.site_id !== siteId)) return <NotFound what={`Job ${jobId}`} />;
  return (
    <section>
      <h1>Job {jobId}</h1>
      {stream.error ? <p role="alert">{stream.error}</p> : null}
      {job ? (
        <>
          <p data-testid="job-status">
            <strong>{job.status}</strong>: <span data-testid="job-message">{job.message}</span>
          </p>
          <ProgressBar share={job.progress} label="optimization progress" />
          <p className="muted" data-testid="progress-seen" data-values={stream.progressSeen.join(",")}>
            {stream.progressSeen.length} progress updates received
          </p>
          {job.status === "succeeded" ? (
            <p>
              <Link className="button" to={`/sites/${siteId}/results/${jobId}`}>
                Open the result
              </Link>
            </p>
          ) : null}
          {!finished && canWrite ? (
            <button type="button" onClick={() => cancel.mutate()} disabled={cancel.isPending}>
              Cancel the job
            </button>
          ) : null}
          {cancel.error ? <ErrorBanner error={cancel.error} what={`Job ${jobId}`} /> : null}
          {job.status === "failed" ? (
            <p>
              <Link to={`/sites/${siteId}/results/${jobId}`}>See why it failed</Link>
            </p>
          ) : null}
        </>
      ) : (
        <p>Connecting to the job…</p>
      )}
      <p>
        <Link to={`/sites/${siteId}`}>Back to the site</Link>
      </p>
    </section>
  );
}
