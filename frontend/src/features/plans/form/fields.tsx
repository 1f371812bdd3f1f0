// The plan form's small parts: a number input that keeps "empty" apart from zero, and the refusals beside a field.
import type { Refusal } from "../../../lib/refusals";

/** A number input; empty is `null` for an optional field, NaN (refused by the service, beside it) for a required one. */
export function NumberField({
  label,
  value,
  onChange,
  optional = false,
  min,
  max,
  id,
}: {
  label: string;
  value: number | null | undefined;
  onChange: (value: number | null) => void;
  optional?: boolean;
  min?: number;
  max?: number;
  id?: string;
}) {
  const shown = value === null || value === undefined || Number.isNaN(value) ? "" : String(value);
  const input = (
    <input
      id={id}
      type="number"
      step="any"
      min={min}
      max={max}
      required={!optional}
      value={shown}
      onChange={(event) => {
        const text = event.target.value.trim();
        onChange(text === "" ? (optional ? null : Number.NaN) : Number(text));
      }}
    />
  );
  if (id) {
    return (
      <>
        <label htmlFor={id}>{label}</label>
        {input}
      </>
    );
  }
  return (
    <label>
      {label} {input}
    </label>
  );
}

/** The service's refusals about one field or row, in the site manager's words. */
export function Refusals({ refusals, testId }: { refusals: readonly Refusal[]; testId?: string }) {
  if (refusals.length === 0) return null;
  return (
    <div className="field-error" role="alert" data-testid={testId}>
      {refusals.map((refusal, i) => (
        <p className="error" key={`${refusal.field}-${i}`}>
          {refusal.sentence}
        </p>
      ))}
    </div>
  );
}

export const DEGREES_PER_RAD = 180 / Math.PI;

/** Degrees shown for a heading in radians, to a tenth. */
export function degreesOf(heading_rad: number | null | undefined): number | null {
  return heading_rad === null || heading_rad === undefined ? null : Math.round(heading_rad * DEGREES_PER_RAD * 10) / 10;
}
