import { ApiError } from "../api/client";
import { NotFound } from "./NotFound";

/** A failed request, said as the service said it; a 404 becomes the "not found" page. */
export function ErrorBanner({ error, what }: { error: unknown; what: string }) {
  if (error instanceof ApiError && error.status === 404) return <NotFound what={what} />;
  const text = error instanceof Error ? error.message : String(error);
  return (
    <p className="error" role="alert">
      {text}
    </p>
  );
}
