import { ApiError } from "../api/client";

/** The service's sentence, shown next to the field it names (`field` may be a dotted path: "pile.x_m"). */
export function FieldError({ error, field, id }: { error: unknown; field: string; id?: string }) {
  if (!(error instanceof ApiError) || error.field === null) return null;
  const named = error.field === field || error.field.endsWith(`.${field}`) || error.field.startsWith(`${field}.`);
  if (!named) return null;
  return (
    <p className="error field-error" role="alert" id={id}>
      {error.message}
    </p>
  );
}

/** The sentence of an error that names no field this form shows. */
export function FormError({ error, fields }: { error: unknown; fields: readonly string[] }) {
  if (!error) return null;
  if (error instanceof ApiError && error.field !== null) {
    const field = error.field;
    if (fields.some((name) => field === name || field.endsWith(`.${name}`) || field.startsWith(`${name}.`))) return null;
  }
  return (
    <p className="error" role="alert">
      {error instanceof Error ? error.message : String(error)}
    </p>
  );
}
