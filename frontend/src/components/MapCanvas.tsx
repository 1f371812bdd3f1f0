// A site-metre map: deck.gl's OrthographicView with y north, fitted to an extent, with a scale bar.
import { type LayersList, OrthographicView, type OrthographicViewState } from "@deck.gl/core";
import DeckGL from "@deck.gl/react";
import { type ReactNode, useEffect, useMemo, useRef, useState } from "react";
import { type Extent, fitExtent } from "../lib/mapView";
import { scaleBar } from "../lib/scaleBar";

const VIEW = new OrthographicView({ id: "site", flipY: false, controller: true });

export function MapCanvas({
  layers,
  extent,
  label,
  legend,
  height_px = 460,
  onPick,
}: {
  layers: LayersList;
  onPick?: (x_m: number, y_m: number) => void;
  extent: Extent | null;
  label: string;
  legend?: ReactNode;
  height_px?: number;
}) {
  const box = useRef<HTMLDivElement>(null);
  const [width_px, setWidth] = useState(800);
  const [viewState, setViewState] = useState<OrthographicViewState | null>(null);
  const extentKey = extent?.join(",") ?? "";

  useEffect(() => {
    const element = box.current;
    if (!element) return;
    const observer = new ResizeObserver(([entry]) => setWidth(Math.max(entry.contentRect.width, 100)));
    observer.observe(element);
    return () => observer.disconnect();
  }, []);

  const fitted = useMemo(
    () => (extent ? fitExtent(extent, width_px, height_px) : { target: [0, 0, 0] as [number, number, number], zoom: 0 }),
    // Refit when the extent changes, not on every resize after the user has panned.
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [extentKey],
  );
  useEffect(() => setViewState(null), [extentKey]);
  const view = viewState ?? fitted;
  const zoom = typeof view.zoom === "number" ? view.zoom : 0;
  const bar = scaleBar(1 / 2 ** zoom);

  return (
    <figure className="map" aria-label={label}>
      <div ref={box} className="map-canvas" style={{ height: height_px }} data-testid="map-canvas">
        <DeckGL
          views={VIEW}
          viewState={view}
          onViewStateChange={({ viewState: next }) => setViewState(next as OrthographicViewState)}
          layers={layers}
          width="100%"
          height={height_px}
          getCursor={() => (onPick ? "crosshair" : "grab")}
          // Marks the box once deck.gl has drawn its layers: what tests and the load benchmark wait for.
          onAfterRender={() => {
            if (layers.length > 0 && box.current && !box.current.hasAttribute("data-drawn")) {
              box.current.setAttribute("data-drawn", "yes");
              performance.mark(`worksite:map-drawn:${label}`);
            }
          }}
          onClick={(info) => {
            if (onPick && info.coordinate) onPick(info.coordinate[0], info.coordinate[1]);
          }}
        />
        <div className="scale-bar" aria-label={`scale bar: ${bar.label}`}>
          <div className="scale-bar-line" style={{ width: bar.width_px }} />
          <span>{bar.label}</span>
        </div>
      </div>
      {legend ? <figcaption className="legend">{legend}</figcaption> : null}
    </figure>
  );
}

/** A canvas holding `pixels` (RGBA, width × height), as deck.gl's BitmapLayer takes an image. */
export function pixelsToCanvas(pixels: Uint8ClampedArray, width: number, height: number): HTMLCanvasElement {
  const canvas = document.createElement("canvas");
  canvas.width = width;
  canvas.height = height;
  const context = canvas.getContext("2d");
  if (context && width > 0 && height > 0) context.putImageData(new ImageData(new Uint8ClampedArray(pixels), width, height), 0, 0);
  return canvas;
}
