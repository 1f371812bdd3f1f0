// The map's scale bar: the longest round length (1, 2 or 5 × 10^k m) that fits in the space given.

export interface ScaleBar {
  length_m: number;
  width_px: number;
  label: string;
}

/** With `metresPerPixel` on screen, the bar of at most `maxWidth_px` pixels. */
export function scaleBar(metresPerPixel: number, maxWidth_px = 120): ScaleBar {
  const maxLength_m = metresPerPixel * maxWidth_px;
  const power = 10 ** Math.floor(Math.log10(maxLength_m));
  const length_m = [5, 2, 1].map((step) => step * power).find((length) => length <= maxLength_m) ?? power;
  const label = length_m >= 1000 ? `${length_m / 1000} km` : length_m >= 1 ? `${length_m} m` : `${length_m * 100} cm`;
  return { length_m, width_px: length_m / metresPerPixel, label };
}
