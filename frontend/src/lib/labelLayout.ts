// Map labels that do not overlap: each label tries offsets around its point, in screen pixels at the map's zoom,
// and takes the first whose box is clear of the labels and markers already placed. A label with no clear offset is
// left out (its marker stays; the legend and tables name it).

export interface LabelInput {
  x: number; // position in the map's (local) metres
  y: number;
  text: string;
}

export interface PlacedLabel extends LabelInput {
  offset_px: [number, number]; // pixels from the point: +x right, +y down
}

// Text boxes are estimated, not measured (12 px system font): about 7 px a character, 14 px a line.
const CHAR_WIDTH_PX = 7;
const LINE_HEIGHT_PX = 14;
const MARKER_RADIUS_PX = 8;
const GAP_PX = 16; // clears the marker (8 px) and half a line (7 px)
// Above, below, right, left, then the four diagonals, then twice as far above and below.
const OFFSETS: [number, number][] = [
  [0, -GAP_PX],
  [0, GAP_PX],
  [1, 0],
  [-1, 0],
  [1, -GAP_PX],
  [-1, -GAP_PX],
  [1, GAP_PX],
  [-1, GAP_PX],
  [0, -2.2 * GAP_PX],
  [0, 2.2 * GAP_PX],
];

interface Box {
  x0: number;
  y0: number;
  x1: number;
  y1: number;
}

function overlaps(a: Box, b: Box): boolean {
  return a.x0 < b.x1 && b.x0 < a.x1 && a.y0 < b.y1 && b.y0 < a.y1;
}

/** A box centred on (cx, cy) in pixels. */
function boxAt(cx: number, cy: number, width: number, height: number): Box {
  return { x0: cx - width / 2, y0: cy - height / 2, x1: cx + width / 2, y1: cy + height / 2 };
}

/**
 * Offsets for labels centred on their points, at `pixelsPerMetre` (2^zoom). The y axis is north up, so a point
 * at larger y is higher on screen.
 */
export function placeLabels(labels: readonly LabelInput[], pixelsPerMetre: number): PlacedLabel[] {
  const screen = labels.map((label) => [label.x * pixelsPerMetre, -label.y * pixelsPerMetre] as const);
  const taken: Box[] = screen.map(([sx, sy]) => boxAt(sx, sy, 2 * MARKER_RADIUS_PX, 2 * MARKER_RADIUS_PX));
  const placed: PlacedLabel[] = [];
  labels.forEach((label, i) => {
    const [sx, sy] = screen[i];
    const width = label.text.length * CHAR_WIDTH_PX;
    for (const [dx, dy] of OFFSETS) {
      // A sideways offset clears the marker by half the text's width.
      const ox = dx === 0 ? 0 : Math.sign(dx) * (width / 2 + MARKER_RADIUS_PX + 2);
      const box = boxAt(sx + ox, sy + dy, width, LINE_HEIGHT_PX);
      if (taken.some((other) => overlaps(box, other))) continue;
      taken.push(box);
      placed.push({ ...label, offset_px: [ox, dy] });
      return;
    }
  });
  return placed;
}

/** Whether any two placed labels overlap (the check the tests make). */
export function anyOverlap(labels: readonly PlacedLabel[], pixelsPerMetre: number): boolean {
  const boxes = labels.map((label) =>
    boxAt(label.x * pixelsPerMetre + label.offset_px[0], -label.y * pixelsPerMetre + label.offset_px[1], label.text.length * CHAR_WIDTH_PX, LINE_HEIGHT_PX),
  );
  return boxes.some((a, i) => boxes.slice(i + 1).some((b) => overlaps(a, b)));
}
