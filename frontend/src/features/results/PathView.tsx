// The cycle's path in site metres, coloured by stage, with a marker at the time slider's instant.
import { PathLayer } from "@deck.gl/layers";
import { useMemo } from "react";
import { MapCanvas } from "../../components/MapCanvas";
import { pointLayer } from "../../components/pointLayer";
import { categoricalColour, cssColour } from "../../lib/colourScales";
import type { Extent } from "../../lib/mapView";
import { type Columns, numericColumn, positionAtTime } from "../../lib/trajectory";

interface StageRun {
  stage: string;
  path: [number, number][];
}

function stageRuns(columns: Columns): StageRun[] {
  const x = numericColumn(columns, "x_m") ?? [];
  const y = numericColumn(columns, "y_m") ?? [];
  const stages = (columns.stage ?? []) as string[];
  const runs: StageRun[] = [];
  x.forEach((xi, i) => {
    const stage = stages[i] ?? "";
    const last = runs.at(-1);
    if (!last || last.stage !== stage) runs.push({ stage, path: last ? [last.path[last.path.length - 1], [xi, y[i]]] : [[xi, y[i]]] });
    else last.path.push([xi, y[i]]);
  });
  return runs;
}

export function PathView({ columns, time_s }: { columns: Columns; time_s: number }) {
  const runs = useMemo(() => stageRuns(columns), [columns]);
  const stageNames = useMemo(() => [...new Set(runs.map((run) => run.stage))], [runs]);
  const t = numericColumn(columns, "t_s") ?? [];
  const x = numericColumn(columns, "x_m") ?? [];
  const y = numericColumn(columns, "y_m") ?? [];
  const marker = positionAtTime(t, x, y, time_s);
  const extent = useMemo((): Extent | null => {
    if (x.length === 0) return null;
    const pad_m = 3;
    return [Math.min(...x) - pad_m, Math.min(...y) - pad_m, Math.max(...x) + pad_m, Math.max(...y) + pad_m];
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [columns]);
  const layers = [
    new PathLayer<StageRun>({
      id: "path",
      data: runs,
      getPath: (run) => run.path,
      getColor: (run) => categoricalColour(stageNames.indexOf(run.stage)),
      widthUnits: "pixels",
      getWidth: 3,
    }),
    pointLayer("marker", [marker], (position) => position, [200, 0, 0, 255]),
  ];
  const legend = (
    <ul className="legend-items" aria-label="stages">
      {stageNames.map((stage, i) => (
        <li key={stage}>
          <span className="swatch" style={{ background: cssColour(categoricalColour(i)) }} aria-hidden="true" /> {stage.replaceAll("_", " ")}
        </li>
      ))}
      <li>
        <span className="swatch round" style={{ background: "rgb(200, 0, 0)" }} aria-hidden="true" /> the loader at the slider's time
      </li>
    </ul>
  );
  return <MapCanvas layers={layers} extent={extent} label="The cycle's path in site metres" legend={legend} height_px={360} />;
}
