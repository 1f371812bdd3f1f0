// The site map: elevation, soil classes, cut/fill, regions, faces and dumps, and each vehicle's planned paths.
import type { LayersList } from "@deck.gl/core";
import { BitmapLayer, PathLayer, PolygonLayer, TextLayer } from "@deck.gl/layers";
import { useMemo, useState } from "react";
import type { Schemas } from "../../api/client";
import { MapCanvas, pixelsToCanvas } from "../../components/MapCanvas";
import { pointLayer } from "../../components/pointLayer";
import { categoricalColour, cssColour, cutFillColour, elevationColour, paintGrid, type Rgba } from "../../lib/colourScales";
import { type Extent, gridExtent, unionExtent } from "../../lib/mapView";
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

function bitmap(id: string, grid: Parameters<typeof gridExtent>[0], pixels: Uint8ClampedArray, opacity = 1) {
  const [minX, minY, maxX, maxY] = gridExtent(grid);
  return new BitmapLayer({
    id,
    image: pixelsToCanvas(pixels, grid.column_count, grid.row_count),
    bounds: [minX, minY, maxX, maxY],
    opacity,
    textureParameters: { minFilter: "nearest", magFilter: "nearest" },
  });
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

  const layers: LayersList = [];
  if (rasters && elevationPixels && shown.elevation) layers.push(bitmap("elevation", rasters, elevationPixels));
  if (rasters && soilPixels && shown.soil) layers.push(bitmap("soil", rasters, soilPixels, 0.75));
  if (cutFill && cutFillPixels && shown.cutfill) layers.push(bitmap("cutfill", cutFill.heatmap, cutFillPixels, 0.85));
  if (cutFill && shown.cutfill) {
    layers.push(
      new PolygonLayer<CutFillDocument["regions"][number]>({
        id: "regions",
        data: cutFill.regions,
        getPolygon: (region) => {
          const [x0, y0, x1, y1] = region.extent_m;
          return [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
        },
        filled: false,
        stroked: true,
        getLineColor: [60, 60, 60, 255],
        lineWidthUnits: "pixels",
        getLineWidth: 1,
      }),
    );
  }
  const pathsByVehicle = (paths ?? []).filter((path) => !hiddenVehicles.has(path.properties.vehicle_id));
  if (pathsByVehicle.length > 0) {
    layers.push(
      new PathLayer<PathFeature>({
        id: "paths",
        data: pathsByVehicle,
        getPath: (path) => path.geometry.coordinates,
        getColor: (path) => categoricalColour(vehicles.indexOf(path.properties.vehicle_id)),
        widthUnits: "pixels",
        getWidth: 2,
      }),
    );
  }
  if (plan && shown.sites) {
    layers.push(
      pointLayer("faces", plan.faces, (face) => [face.toe.x_m, face.toe.y_m], FACE_COLOUR),
      pointLayer("dumps", plan.dumps, (dump) => [dump.pose.x_m, dump.pose.y_m], DUMP_COLOUR),
      new TextLayer<{ label: string; position: [number, number] }>({
        id: "labels",
        data: [
          ...plan.faces.map((face) => ({ label: face.face_id, position: [face.toe.x_m, face.toe.y_m] as [number, number] })),
          ...plan.dumps.map((dump) => ({
            label: dump.truck_count ? `${dump.dump_id} (${dump.truck_count} trucks)` : dump.dump_id,
            position: [dump.pose.x_m, dump.pose.y_m] as [number, number],
          })),
        ],
        getPosition: (item) => item.position,
        getText: (item) => item.label,
        getSize: 12,
        getPixelOffset: [0, -14],
        getColor: [20, 20, 20, 255],
      }),
    );
  }

  const extent: Extent | null = unionExtent([
    rasters ? gridExtent(rasters) : null,
    cutFill ? gridExtent(cutFill.heatmap) : null,
  ]);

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
  return <MapCanvas layers={layers} extent={extent} label="Site map in site metres" legend={legend} />;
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
