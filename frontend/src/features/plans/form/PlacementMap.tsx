// The plan form's map: the terrain and cut/fill, the faces and dump points with their headings; a click moves the
// chosen one or places a new one.
import { useMemo } from "react";
import type { Schemas } from "../../../api/client";
import type { CutFillDocument } from "../../../api/siteQueries";
import { MapCanvas, type MapZoom } from "../../../components/MapCanvas";
import { gridBitmap, labelLayer, pathLayer, pointLayer } from "../../../components/mapLayers";
import { cutFillColour, paintElevation, paintGrid, type Rgba } from "../../../lib/colourScales";
import { type Extent, gridExtent, unionExtent } from "../../../lib/mapView";
import type { DraftDump, DraftFace } from "../../../lib/planDraft";
import { frameOfExtent } from "../../../lib/siteFrame";

const FACE_COLOUR: Rgba = [120, 72, 0, 255];
const DUMP_COLOUR: Rgba = [20, 20, 20, 255];
const HEADING_LENGTH_M = 6;

/** What a click on the map does: move face i or dump i, or place a new face or dump point. */
export type PlaceTarget = `face:${number}` | `dump:${number}` | "new-face" | "new-dump";

interface Marker {
  text: string;
  x_m: number;
  y_m: number;
  heading_rad: number | null | undefined;
  colour: Rgba;
}

export function PlacementMap({
  rasters,
  cutFill,
  faces,
  dumps,
  target,
  onTarget,
  onPlace,
}: {
  rasters: Schemas["SiteRastersPublic"] | null;
  cutFill: CutFillDocument | null;
  faces: DraftFace[];
  dumps: DraftDump[];
  target: PlaceTarget;
  onTarget: (target: PlaceTarget) => void;
  onPlace: (x_m: number, y_m: number) => void;
}) {
  const extent: Extent | null = unionExtent([rasters ? gridExtent(rasters) : null, cutFill ? gridExtent(cutFill.heatmap) : null]);
  const extentKey = extent?.join(",") ?? "";
  // eslint-disable-next-line react-hooks/exhaustive-deps
  const frame = useMemo(() => frameOfExtent(extent), [extentKey]);
  const ground = useMemo(() => {
    const pixels = rasters ? paintElevation(rasters) : null;
    return rasters && pixels ? gridBitmap("elevation", frame, rasters, pixels) : null;
  }, [rasters, frame]);
  const cutFillLayers = useMemo(() => {
    if (!cutFill) return [];
    const { heatmap } = cutFill;
    const pixels = paintGrid(heatmap.depth_m, (depth) => cutFillColour(depth, heatmap.colour_range_m[1], heatmap.tolerance_m));
    return [
      gridBitmap("cutfill", frame, heatmap, pixels, 0.6),
      pathLayer("regions", frame, cutFill.regions.filter((region) => region.kind === "cut"), ({ extent_m: [x0, y0, x1, y1] }) => [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], [60, 60, 60, 255], 1, true),
    ];
  }, [cutFill, frame]);
  const markers: Marker[] = useMemo(
    () => [
      ...faces.map((f) => ({ text: f.face_id, x_m: f.x_m, y_m: f.y_m, heading_rad: f.heading_rad, colour: FACE_COLOUR })),
      ...dumps.map((d) => ({ text: d.dump_id, x_m: d.x_m, y_m: d.y_m, heading_rad: d.heading_rad, colour: DUMP_COLOUR })),
    ].filter((m) => Number.isFinite(m.x_m) && Number.isFinite(m.y_m)),
    [faces, dumps],
  );
  const layers = useMemo(
    () =>
      ({ pixelsPerMetre }: MapZoom) => [
        ...(ground ? [ground] : []),
        ...cutFillLayers,
        pathLayer(
          "headings",
          frame,
          markers.filter((m) => typeof m.heading_rad === "number" && Number.isFinite(m.heading_rad)),
          (m) => [[m.x_m, m.y_m], [m.x_m + HEADING_LENGTH_M * Math.cos(m.heading_rad ?? 0), m.y_m + HEADING_LENGTH_M * Math.sin(m.heading_rad ?? 0)]],
          (m) => m.colour,
          2,
        ),
        pointLayer("markers", frame, markers, (m) => [m.x_m, m.y_m], (m) => m.colour),
        labelLayer("labels", frame, markers.map((m) => ({ text: m.text, position: [m.x_m, m.y_m] })), pixelsPerMetre),
      ],
    [ground, cutFillLayers, markers, frame],
  );
  const choices: [PlaceTarget, string][] = [
    ...faces.map((f, i) => [`face:${i}`, `face ${f.face_id}`] as [PlaceTarget, string]),
    ...dumps.map((d, i) => [`dump:${i}`, `dump point ${d.dump_id}`] as [PlaceTarget, string]),
    ["new-face", "a new face"],
    ["new-dump", "a new truck stand"],
  ];
  if (!extent) return <p className="muted">Upload a terrain and a design to place faces and dump points on the map.</p>;
  return (
    <>
      <fieldset>
        <legend>A click on the map places</legend>
        {choices.map(([value, label]) => (
          <label className="toggle" key={value}>
            <input type="radio" name="place" checked={target === value} onChange={() => onTarget(value)} /> {label}
          </label>
        ))}
      </fieldset>
      <MapCanvas
        label="Faces and dump points on the site map, in site metres"
        layers={layers}
        extent={extent}
        frame={frame}
        height_px={420}
        onPick={onPlace}
        legend={
          <ul className="legend-items inline" aria-label="points">
            <li>
              <span className="swatch round" style={{ background: "rgb(120, 72, 0)" }} aria-hidden="true" /> dig face (toe), with its heading
            </li>
            <li>
              <span className="swatch round" style={{ background: "rgb(20, 20, 20)" }} aria-hidden="true" /> dump point
            </li>
          </ul>
        }
      />
    </>
  );
}
