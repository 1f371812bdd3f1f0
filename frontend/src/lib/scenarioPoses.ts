// The poses a scenario document names, as the result page marks them: the pile (or the start) and the truck.

export interface ScenarioMarker {
  what: "pile" | "truck" | "start";
  x_m: number;
  y_m: number;
}

function pose(value: unknown): { x_m: number; y_m: number } | null {
  if (typeof value !== "object" || value === null) return null;
  const { x_m, y_m } = value as { x_m?: unknown; y_m?: unknown };
  return typeof x_m === "number" && typeof y_m === "number" ? { x_m, y_m } : null;
}

/** A cycle scenario's pile and dump (the truck's side), or a transport scenario's start and end (the truck). */
export function scenarioMarkers(document: Record<string, unknown>): ScenarioMarker[] {
  const pairs: [ScenarioMarker["what"], unknown][] =
    document.kind === "transport"
      ? [
          ["start", document.start],
          ["truck", document.end],
        ]
      : [
          ["pile", document.pile],
          ["truck", document.dump],
        ];
  return pairs.flatMap(([what, value]) => {
    const at = pose(value);
    return at ? [{ what, ...at }] : [];
  });
}
