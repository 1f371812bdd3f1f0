// The site map: elevation, soil classes, cut/fill, regions, faces and dumps, and each vehicle's planned paths.
import { useMemo, useState } from "react";
import type { Schemas } from "../../api/client";
import { MapCanvas, type MapZoom } from "../../components/MapCanvas";
import { gridBitmap, labelLayer, pathLayer, pointLayer } from "../../components/mapLayers";
import { categoricalColour, cssColour, cutFillColour, elevationColour, paintGrid, type Rgba } from "../../lib/colourScales";
import { type Extent, gridExtent, unionExtent } from "../../lib/mapView";
import type { MapLayer } from "../../lib/mapScene";
import { frameOfExtent } from "../../lib/siteFrame";
import { formatNumber } from "../../lib/units";
import type { CutFillDocument, PathFeature } from "../../api/siteQueries";

type Rasters = Schemas["SiteRastersPublic"];
type Plan = Schemas["PlanDocument"];
const FACE_COLOUR: Rgba = [120, 72, 0, 255];
const DUMP_COLOUR: Rgba = [20, 20, 20, 255];

interface LayerToggles {
  elevation: boolean;
  soil: boolean;
  cutfill: boolean;
  sites: boolean;
}

export function SiteMap({
  rasters,
  cutFill,
  plan,
  paths,
}: {
  rasters: Rasters | null;
  cutFill: CutFillDocument | null;
  plan: Plan | null;
  paths: PathFeature[] | null;
}) {
  const [shown, setShown] = useState<LayerToggles>({ elevation: true, soil: false, cutfill: true, sites: true });
  const vehicles = useMemo(() => [...new Set((paths ?? []).map((path) => path.properties.vehicle_id))].sort(), [paths]);
  const [hiddenVehicles, setHiddenVehicles] = useState<Set<string>>(new Set());

  const elevationPixels = useMemo(() => {
    if (!rasters?.elevation_range_m) return null;
    const [low, high] = rasters.elevation_range_m;
    return paintGrid(rasters.elevation_m, (z) => elevationColour((z - low) / Math.max(high - low, 1e-9)));
  }, [rasters]);
  const soilPixels = useMemo(() => {
    if (!rasters || rasters.soil_classes.length === 0) return null;
    return paintGrid(
      rasters.soil_class_index.map((row) => row.map((index) => (index < 0 ? null : index))),
      (index) => categoricalColour(index, 200),
    );
  }, [rasters]);
  const cutFillPixels = useMemo(() => {
    if (!cutFill) return null;
    const { heatmap } = cutFill;
    return paintGrid(heatmap.depth_m, (depth) => cutFillColour(depth, heatmap.colour_range_m[1], heatmap.tolerance_m));
  }, [cutFill]);

  const extent: Extent | null = unionExtent([
    rasters ? gridExtent(rasters) : null,
    cutFill ? gridExtent(cutFill.heatmap) : null,
  ]);
  const extentKey = extent?.join(",") ?? "";
  // eslint-disable-next-line react-hooks/exhaustive-deps
  const frame = useMemo(() => frameOfExtent(extent), [extentKey]);

  // Built once per input, not per render: a new BitmapLayer image is a new texture upload.
  const elevationLayer = useMemo(
    () => (rasters && elevationPixels ? gridBitmap("elevation", frame, rasters, elevationPixels) : null),
    [rasters, elevationPixels, frame],
  );
  const soilLayer = useMemo(() => (rasters && soilPixels ? gridBitmap("soil", frame, rasters, soilPixels, 0.75) : null), [rasters, soilPixels, frame]);
  const cutFillLayer = useMemo(
    () => (cutFill && cutFillPixels ? gridBitmap("cutfill", frame, cutFill.heatmap, cutFillPixels, 0.85) : null),
    [cutFill, cutFillPixels, frame],
  );

  // The planned paths (tens of thousands of points) are moved into the frame once per toggle, not per redraw.
  const pathsLayer = useMemo(() => {
    const pathsShown = (paths ?? []).filter((path) => !hiddenVehicles.has(path.properties.vehicle_id));
    if (pathsShown.length === 0) return null;
    return pathLayer("paths", frame, pathsShown, (path) => path.geometry.coordinates, (path) => categoricalColour(vehicles.indexOf(path.properties.vehicle_id)), 2);
  }, [paths, hiddenVehicles, frame, vehicles]);
  const regionsLayer = useMemo(
    () => (cutFill ? pathLayer("regions", frame, cutFill.regions, ({ extent_m: [x0, y0, x1, y1] }) => [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], [60, 60, 60, 255], 1, true) : null),
    [cutFill, frame],
  );

  const layers = useMemo(() => {
    return ({ pixelsPerMetre }: MapZoom): MapLayer[] => {
      const out: MapLayer[] = [];
      if (elevationLayer && shown.elevation) out.push(elevationLayer);
      if (soilLayer && shown.soil) out.push(soilLayer);
      if (cutFillLayer && shown.cutfill) out.push(cutFillLayer);
      if (regionsLayer && shown.cutfill) out.push(regionsLayer);
      if (pathsLayer) out.push(pathsLayer);
      if (plan && shown.sites) {
        out.push(
          pointLayer("faces", frame, plan.faces, (face) => [face.toe.x_m, face.toe.y_m], FACE_COLOUR),
          pointLayer("dumps", frame, plan.dumps, (dump) => [dump.pose.x_m, dump.pose.y_m], DUMP_COLOUR),
          labelLayer(
            "labels",
            frame,
            [
              ...plan.faces.map((face) => ({ text: face.face_id, position: [face.toe.x_m, face.toe.y_m] as [number, number] })),
              ...plan.dumps.map((dump) => ({
                text: dump.truck_count ? `${dump.dump_id} (${dump.truck_count} trucks)` : dump.dump_id,
                position: [dump.pose.x_m, dump.pose.y_m] as [number, number],
              })),
            ],
            pixelsPerMetre,
          ),
        );
      }
      return out;
    };
  }, [elevationLayer, soilLayer, cutFillLayer, regionsLayer, pathsLayer, plan, shown, frame]);

  const toggle = (name: keyof LayerToggles, label: string, available: boolean) =>
    available ? (
      <label className="toggle">
        <input type="checkbox" checked={shown[name]} onChange={() => setShown({ ...shown, [name]: !shown[name] })} />
        {label}
      </label>
    ) : null;

  const legend = (
    <>
      <fieldset className="layer-toggles">
        <legend>Layers</legend>
        {toggle("elevation", "Elevation", elevationPixels !== null)}
        {toggle("soil", "Soil classes", soilPixels !== null)}
        {toggle("cutfill", "Cut / fill", cutFillPixels !== null)}
        {toggle("sites", "Faces and dumps", plan !== null)}
        {vehicles.map((vehicle, index) => (
          <label className="toggle" key={vehicle}>
            <input
              type="checkbox"
              checked={!hiddenVehicles.has(vehicle)}
              onChange={() => {
                const next = new Set(hiddenVehicles);
                if (next.has(vehicle)) next.delete(vehicle);
                else next.add(vehicle);
                setHiddenVehicles(next);
              }}
            />
            <Swatch colour={categoricalColour(index)} /> {vehicle}
          </label>
        ))}
      </fieldset>
      {rasters?.elevation_range_m && shown.elevation ? (
        <Ramp
          title="Elevation"
          low={`${formatNumber(rasters.elevation_range_m[0], 1)} m`}
          high={`${formatNumber(rasters.elevation_range_m[1], 1)} m`}
          colours={[0, 0.25, 0.5, 0.75, 1].map(elevationColour)}
        />
      ) : null}
      {cutFill && shown.cutfill ? (
        <Ramp
          title={`Cut / fill (on grade within ±${formatNumber(cutFill.heatmap.tolerance_m * 100)} cm)`}
          low={`fill ${formatNumber(-cutFill.heatmap.colour_range_m[0], 2)} m`}
          high={`cut ${formatNumber(cutFill.heatmap.colour_range_m[1], 2)} m`}
          colours={[-1, -0.5, 0, 0.5, 1].map((t) => cutFillColour(t * cutFill.heatmap.colour_range_m[1], cutFill.heatmap.colour_range_m[1], cutFill.heatmap.tolerance_m))}
        />
      ) : null}
      {rasters && soilPixels && shown.soil ? (
        <ul className="legend-items" aria-label="soil classes">
          {rasters.soil_classes.map((soil, index) => (
            <li key={soil}>
              <Swatch colour={categoricalColour(index)} /> {soil.replaceAll("_", " ")}
            </li>
          ))}
        </ul>
      ) : null}
      {plan && shown.sites ? (
        <ul className="legend-items" aria-label="points">
          <li>
            <Swatch colour={FACE_COLOUR} round /> dig face (toe)
          </li>
          <li>
            <Swatch colour={DUMP_COLOUR} round /> dump point / truck stand
          </li>
        </ul>
      ) : null}
    </>
  );

  if (!extent) return <p className="muted">No terrain or cut/fill to draw yet: upload a terrain to see the site map.</p>;
  return <MapCanvas layers={layers} extent={extent} frame={frame} label="Site map in site metres" legend={legend} />;
}

function Swatch({ colour, round = false }: { colour: Rgba; round?: boolean }) {
  return <span className={round ? "swatch round" : "swatch"} style={{ background: cssColour(colour) }} aria-hidden="true" />;
}

function Ramp({ title, low, high, colours }: { title: string; low: string; high: string; colours: Rgba[] }) {
  return (
    <div className="ramp">
      <div>{title}</div>
      <div className="ramp-bar" style={{ background: `linear-gradient(to right, ${colours.map(cssColour).join(", ")})` }} aria-hidden="true" />
      <div className="ramp-ends">
        <span>{low}</span>
        <span>{high}</span>
      </div>
    </div>
  );
}
