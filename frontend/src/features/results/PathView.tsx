// The cycle's path over the site: the terrain, the pile and the truck, the path coloured by stage, and a marker
// at the time slider's instant. Drawn in a local frame (the terrain's corner, else the path's first point), so
// float32 on the GPU keeps millimetres at UTM coordinates.
import { useMemo } from "react";
import type { Schemas } from "../../api/client";
import { MapCanvas } from "../../components/MapCanvas";
import { gridBitmap, labelLayer, pointLayer } from "../../components/mapLayers";
import { categoricalColour, cssColour, paintElevation, type Rgba } from "../../lib/colourScales";
import { type Extent, gridExtent } from "../../lib/mapView";
import type { MapLayer } from "../../lib/mapScene";
import type { ScenarioMarker } from "../../lib/scenarioPoses";
import { frameAt, type SiteFrame, toLocal } from "../../lib/siteFrame";
import { type Columns, numericColumn, positionAtTime } from "../../lib/trajectory";

interface StageRun {
  stage: string;
  path: [number, number][]; // local metres
}

const MARKER_COLOURS: Record<ScenarioMarker["what"], Rgba> = { pile: [120, 72, 0, 255], truck: [20, 20, 20, 255], start: [90, 90, 90, 255] };
const PAD_M = 5;

function stageRuns(columns: Columns, frame: SiteFrame): StageRun[] {
  const x = numericColumn(columns, "x_m") ?? [];
  const y = numericColumn(columns, "y_m") ?? [];
  const stages = (columns.stage ?? []) as string[];
  const runs: StageRun[] = [];
  x.forEach((xi, i) => {
    const point = toLocal(frame, xi, y[i]);
    const stage = stages[i] ?? "";
    const last = runs.at(-1);
    if (!last || last.stage !== stage) runs.push({ stage, path: last ? [last.path[last.path.length - 1], point] : [point] });
    else last.path.push(point);
  });
  return runs;
}

export function PathView({
  columns,
  time_s,
  rasters,
  markers,
}: {
  columns: Columns;
  time_s: number;
  rasters: Schemas["SiteRastersPublic"] | null;
  markers: ScenarioMarker[];
}) {
  const t = numericColumn(columns, "t_s") ?? [];
  const x = numericColumn(columns, "x_m") ?? [];
  const y = numericColumn(columns, "y_m") ?? [];
  const frame = useMemo(
    () => (rasters ? frameAt([rasters.x0_m, rasters.y0_m]) : frameAt([x[0] ?? 0, y[0] ?? 0])),
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [rasters, columns],
  );
  const runs = useMemo(() => stageRuns(columns, frame), [columns, frame]);
  const stageNames = useMemo(() => [...new Set(runs.map((run) => run.stage))], [runs]);
  const terrain = useMemo(() => {
    const pixels = rasters ? paintElevation(rasters) : null;
    return rasters && pixels ? gridBitmap("terrain", frame, rasters, pixels) : null;
  }, [rasters, frame]);
  // The path and the scenario's poses with a margin; the terrain is drawn under them but does not set the view.
  const extent = useMemo((): Extent | null => {
    const xs = [...x, ...markers.map((m) => m.x_m)];
    const ys = [...y, ...markers.map((m) => m.y_m)];
    if (xs.length === 0) return rasters ? gridExtent(rasters) : null;
    let [x0, y0, x1, y1] = [xs[0], ys[0], xs[0], ys[0]];
    xs.forEach((value, i) => {
      x0 = Math.min(x0, value);
      x1 = Math.max(x1, value);
      y0 = Math.min(y0, ys[i]);
      y1 = Math.max(y1, ys[i]);
    });
    return [x0 - PAD_M, y0 - PAD_M, x1 + PAD_M, y1 + PAD_M];
    // eslint-disable-next-line react-hooks/exhaustive-deps
  }, [columns, markers, rasters]);
  const marker = positionAtTime(t, x, y, time_s);
  // Already local: the runs are built in the frame.
  const stagePaths = useMemo(
    (): MapLayer => ({ kind: "paths", id: "path", width_px: 3, paths: runs.map((run) => ({ points: run.path, colour: categoricalColour(stageNames.indexOf(run.stage)) })) }),
    [runs, stageNames],
  );
  const layers = useMemo(
    () =>
      ({ pixelsPerMetre }: { pixelsPerMetre: number }) => [
        ...(terrain ? [terrain] : []),
        stagePaths,
        pointLayer("poses", frame, markers, (m) => [m.x_m, m.y_m], (m) => MARKER_COLOURS[m.what], 8),
        labelLayer("pose-labels", frame, markers.map((m) => ({ text: m.what, position: [m.x_m, m.y_m] })), pixelsPerMetre),
      ],
    [terrain, stagePaths, frame, markers],
  );
  const drawn = useMemo(
    () => (zoom: { pixelsPerMetre: number }) => [...layers(zoom), pointLayer("marker", frame, [marker], (position) => position, [200, 0, 0, 255])],
    // The marker moves with the slider; the rest is built once.
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [layers, frame, marker[0], marker[1]],
  );
  const legend = (
    <ul className="legend-items" aria-label="stages">
      {stageNames.map((stage, i) => (
        <li key={stage}>
          <span className="swatch" style={{ background: cssColour(categoricalColour(i)) }} aria-hidden="true" /> {stage.replaceAll("_", " ")}
        </li>
      ))}
      {markers.map((m) => (
        <li key={m.what}>
          <span className="swatch round" style={{ background: cssColour(MARKER_COLOURS[m.what]) }} aria-hidden="true" /> the {m.what}
        </li>
      ))}
      <li>
        <span className="swatch round" style={{ background: "rgb(200, 0, 0)" }} aria-hidden="true" /> the loader at the slider's time
      </li>
      {rasters ? <li className="muted">under it: the site's terrain, by elevation</li> : null}
    </ul>
  );
  return <MapCanvas layers={drawn} extent={extent} frame={frame} label="The cycle's path over the site, in site metres" legend={legend} height_px={360} />;
}
