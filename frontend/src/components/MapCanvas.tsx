// A site-metre map on a 2-D canvas, north up, fitted to an extent, with a scale bar; drag to pan, wheel or the
// buttons to zoom, a click answered in site metres. Layers are in a local frame (lib/siteFrame) so that every
// position keeps its millimetres whatever the site's coordinates; lib/mapScene says why this is not WebGL.
import { type ReactNode, useEffect, useLayoutEffect, useMemo, useRef, useState } from "react";
import { cssColour } from "../lib/colourScales";
import { fitView, fromScreen, type MapLayer, type MapView, panBy, toScreen, zoomAt } from "../lib/mapScene";
import type { Extent } from "../lib/mapView";
import { scaleBar } from "../lib/scaleBar";
import { extentToLocal, type SiteFrame, toSite } from "../lib/siteFrame";

/** What layer builders may depend on: the map's zoom, as pixels per metre (labels are laid out at it). */
export interface MapZoom {
  pixelsPerMetre: number;
}

const CLICK_SLOP_PX = 4; // a press that moves less than this is a click, not a drag
const WHEEL_STEP = 1.2;

function draw(canvas: HTMLCanvasElement, layers: MapLayer[], view: MapView, width: number, height: number): void {
  const ratio = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(width * ratio) || canvas.height !== Math.round(height * ratio)) {
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
  }
  const context = canvas.getContext("2d");
  if (!context) return;
  context.setTransform(ratio, 0, 0, ratio, 0, 0);
  context.clearRect(0, 0, width, height);
  const at = (point: [number, number]) => toScreen(view, width, height, point);
  for (const layer of layers) {
    context.globalAlpha = 1;
    if (layer.kind === "image") {
      const [x0, y0, x1, y1] = layer.bounds;
      const [left, top] = at([x0, y1]);
      const [right, bottom] = at([x1, y0]);
      context.globalAlpha = layer.opacity;
      context.imageSmoothingEnabled = false;
      context.drawImage(layer.image, left, top, right - left, bottom - top);
    } else if (layer.kind === "paths") {
      context.lineWidth = layer.width_px;
      context.lineJoin = "round";
      context.lineCap = "round";
      // One stroke per colour: a plan's hundreds of paths are a few vehicles' colours.
      const byColour = new Map<string, typeof layer.paths>();
      for (const path of layer.paths) {
        const colour = cssColour(path.colour);
        const same = byColour.get(colour);
        if (same) same.push(path);
        else byColour.set(colour, [path]);
      }
      for (const [colour, paths] of byColour) {
        context.strokeStyle = colour;
        context.beginPath();
        for (const path of paths) {
          path.points.forEach((point, i) => {
            const [sx, sy] = at(point);
            if (i === 0) context.moveTo(sx, sy);
            else context.lineTo(sx, sy);
          });
          if (path.closed && path.points.length > 0) context.closePath();
        }
        context.stroke();
      }
    } else if (layer.kind === "points") {
      context.lineWidth = 1.5;
      context.strokeStyle = "#fff";
      for (const point of layer.points) {
        const [sx, sy] = at(point.at);
        context.fillStyle = cssColour(point.colour);
        context.beginPath();
        context.arc(sx, sy, layer.radius_px, 0, 2 * Math.PI);
        context.fill();
        context.stroke();
      }
    } else {
      context.font = "12px system-ui, sans-serif";
      context.textAlign = "center";
      context.textBaseline = "middle";
      for (const label of layer.labels) {
        const [sx, sy] = at([label.x, label.y]);
        const x = sx + label.offset_px[0];
        const y = sy + label.offset_px[1];
        const width_px = context.measureText(label.text).width + 6;
        context.fillStyle = "rgba(255, 255, 255, 0.8)";
        context.fillRect(x - width_px / 2, y - 8, width_px, 16);
        context.fillStyle = "#141414";
        context.fillText(label.text, x, y);
      }
    }
  }
  context.globalAlpha = 1;
}

export function MapCanvas({
  layers,
  extent,
  frame,
  label,
  legend,
  height_px = 460,
  onPick,
}: {
  layers: MapLayer[] | ((zoom: MapZoom) => MapLayer[]);
  onPick?: (x_m: number, y_m: number) => void;
  extent: Extent | null;
  frame: SiteFrame;
  label: string;
  legend?: ReactNode;
  height_px?: number;
}) {
  const box = useRef<HTMLDivElement>(null);
  const canvas = useRef<HTMLCanvasElement>(null);
  const [width_px, setWidth] = useState(0);
  const [viewState, setViewState] = useState<MapView | null>(null);
  const extentKey = `${extent?.join(",") ?? ""}@${frame.origin_m.join(",")}`;

  useLayoutEffect(() => {
    const element = box.current;
    if (!element) return;
    setWidth(Math.max(element.clientWidth, 100));
    const observer = new ResizeObserver(([entry]) => setWidth(Math.max(entry.contentRect.width, 100)));
    observer.observe(element);
    return () => observer.disconnect();
  }, []);

  const fitted = useMemo(
    () => (extent && width_px > 0 ? fitView(extentToLocal(frame, extent), width_px, height_px) : { centre: [0, 0] as [number, number], pixelsPerMetre: 1 }),
    // The fit follows the extent and the box's size; once the user has panned or zoomed, their view is kept.
    // eslint-disable-next-line react-hooks/exhaustive-deps
    [extentKey, width_px, height_px],
  );
  useEffect(() => setViewState(null), [extentKey]);
  const view = viewState ?? fitted;
  // Labels are laid out again only when the zoom changes by a tenth of a doubling, not on every pan.
  const zoomStep = Math.round(Math.log2(view.pixelsPerMetre) * 10) / 10;
  const drawn = useMemo(() => (typeof layers === "function" ? layers({ pixelsPerMetre: 2 ** zoomStep }) : layers), [layers, zoomStep]);

  useEffect(() => {
    const element = canvas.current;
    if (!element || width_px === 0) return;
    const frameRequest = requestAnimationFrame(() => {
      draw(element, drawn, view, width_px, height_px);
      if (drawn.length > 0 && box.current && !box.current.hasAttribute("data-drawn")) {
        // Marks the box once the map has drawn its layers: what tests and the load benchmark wait for.
        box.current.setAttribute("data-drawn", "yes");
        performance.mark(`worksite:map-drawn:${label}`);
      }
    });
    return () => cancelAnimationFrame(frameRequest);
  }, [drawn, view, width_px, height_px, label]);

  // The wheel zooms about the pointer; a non-passive listener, so that the page does not scroll instead.
  const viewRef = useRef(view);
  viewRef.current = view;
  useEffect(() => {
    const element = canvas.current;
    if (!element) return;
    const onWheel = (event: WheelEvent) => {
      event.preventDefault();
      const rect = element.getBoundingClientRect();
      const factor = WHEEL_STEP ** (-event.deltaY / 100);
      setViewState(zoomAt(viewRef.current, rect.width, rect.height, [event.clientX - rect.left, event.clientY - rect.top], factor));
    };
    element.addEventListener("wheel", onWheel, { passive: false });
    return () => element.removeEventListener("wheel", onWheel);
  }, []);

  const press = useRef<{ x: number; y: number; moved: boolean; view: MapView } | null>(null);
  const bar = scaleBar(1 / view.pixelsPerMetre);
  const zoomBy = (factor: number) => setViewState(zoomAt(view, width_px, height_px, [width_px / 2, height_px / 2], factor));

  return (
    <figure className="map" aria-label={label}>
      <div ref={box} className="map-canvas" style={{ height: height_px }} data-testid="map-canvas">
        <canvas
          ref={canvas}
          style={{ width: "100%", height: height_px, cursor: onPick ? "crosshair" : "grab", touchAction: "none" }}
          onPointerDown={(event) => {
            event.currentTarget.setPointerCapture(event.pointerId);
            press.current = { x: event.clientX, y: event.clientY, moved: false, view };
          }}
          onPointerMove={(event) => {
            const start = press.current;
            if (!start) return;
            const dx = event.clientX - start.x;
            const dy = event.clientY - start.y;
            if (!start.moved && Math.hypot(dx, dy) < CLICK_SLOP_PX) return;
            start.moved = true;
            setViewState(panBy(start.view, dx, dy));
          }}
          onPointerUp={(event) => {
            const start = press.current;
            press.current = null;
            if (!start || start.moved || !onPick) return;
            const rect = event.currentTarget.getBoundingClientRect();
            const [x, y] = fromScreen(view, rect.width, rect.height, [event.clientX - rect.left, event.clientY - rect.top]);
            onPick(...toSite(frame, x, y));
          }}
        />
        <div className="map-zoom">
          <button type="button" aria-label="Zoom in" onClick={() => zoomBy(1.5)}>
            +
          </button>
          <button type="button" aria-label="Zoom out" onClick={() => zoomBy(1 / 1.5)}>
            −
          </button>
          <button type="button" aria-label="Fit the map" onClick={() => setViewState(null)}>
            ⤢
          </button>
        </div>
        <div className="scale-bar" aria-label={`scale bar: ${bar.label}`}>
          <div className="scale-bar-line" style={{ width: bar.width_px }} />
          <span>{bar.label}</span>
        </div>
      </div>
      {legend ? <figcaption className="legend">{legend}</figcaption> : null}
    </figure>
  );
}

/** A canvas holding `pixels` (RGBA, width × height): a grid's image. */
export function pixelsToCanvas(pixels: Uint8ClampedArray, width: number, height: number): HTMLCanvasElement {
  const image = document.createElement("canvas");
  image.width = width;
  image.height = height;
  const context = image.getContext("2d");
  if (context && width > 0 && height > 0) context.putImageData(new ImageData(new Uint8ClampedArray(pixels), width, height), 0, 0);
  return image;
}
