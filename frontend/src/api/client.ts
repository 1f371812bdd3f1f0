// The typed client over the service's own OpenAPI (schema.d.ts is generated: scripts/gen_api_client.sh).
import createClient, { type Middleware } from "openapi-fetch";
import type { components, paths } from "./schema";
import { storedKey } from "./session";

export type Schemas = components["schemas"];

/** An API error: the service's sentence, and the field or line it names when it names one. */
export class ApiError extends Error {
  readonly status: number;
  readonly field: string | null;
  readonly line: number | null;

  constructor(status: number, detail: string, field: string | null = null, line: number | null = null) {
    super(detail);
    this.status = status;
    this.field = field;
    this.line = line;
  }
}

const bearer: Middleware = {
  onRequest({ request }) {
    const key = storedKey();
    if (key) request.headers.set("Authorization", `Bearer ${key}`);
    return request;
  },
};

export const api = createClient<paths>({ baseUrl: window.location.origin });
api.use(bearer);

interface ErrorBody {
  detail?: unknown;
  field?: string | null;
  line?: number | null;
}

/** Turn an openapi-fetch answer into its data, or throw the service's sentence as an ApiError. */
export function unwrap<T>(answer: { data?: T; error?: unknown; response: Response }): T {
  if (answer.error !== undefined || answer.data === undefined) {
    const body = (answer.error ?? {}) as ErrorBody;
    const detail = typeof body.detail === "string" ? body.detail : `the service answered ${answer.response.status}`;
    throw new ApiError(answer.response.status, detail, body.field ?? null, body.line ?? null);
  }
  return answer.data;
}

/** GET a path the schema types loosely (files, JSON objects) with the key, as text, JSON or a Blob. */
export async function authorizedFetch(path: string, init: RequestInit = {}): Promise<Response> {
  const headers = new Headers(init.headers);
  const key = storedKey();
  if (key) headers.set("Authorization", `Bearer ${key}`);
  const response = await fetch(path, { ...init, headers });
  if (!response.ok) {
    let body: ErrorBody = {};
    try {
      body = (await response.json()) as ErrorBody;
    } catch {
      body = {};
    }
    const detail = typeof body.detail === "string" ? body.detail : `the service answered ${response.status}`;
    throw new ApiError(response.status, detail, body.field ?? null, body.line ?? null);
  }
  return response;
}
